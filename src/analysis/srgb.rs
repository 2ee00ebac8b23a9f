//! The sRGB transfer functions (IEC 61966-2-1; E-Lumination Eq. 3) and their lookup tables:
//! the one place of these constants in the crate.
//!
//! - Decoding, encoded `C` in [0, 1] to linear light: `C / 12.92` for `C <= 0.04045`, else
//!   `((C + 0.055) / 1.055)^2.4`. Not clamped (a caller's out-of-range value stays visible).
//! - Encoding, linear `L` to encoded: `12.92 L` for `L <= 0.0031308`, else
//!   `1.055 L^(1/2.4) - 0.055`. `L` is clamped to [0, 1] first; not-a-number and infinities
//!   encode to 0.
//!
//! Both come in `f32` (the pixel paths of the analysis) and `f64` (scene and rig colours), made
//! from one definition. The tables: [`srgb8_lut`] (the 256 8-bit codes, exact),
//! [`srgb16_lut`] (the 65,536 16-bit codes) and [`encode_lut`] (linear light to the encoding,
//! 4096 intervals, linearly interpolated, within 1e-4).

/// Defines a decoding and an encoding function for one float type, so that both types share
/// the constants above.
macro_rules! transfer_functions {
    ($t:ty, $(#[$decode_doc:meta])* $decode:ident, $(#[$encode_doc:meta])* $encode:ident) => {
        $(#[$decode_doc])*
        pub fn $decode(c: $t) -> $t {
            if c > 0.04045 {
                ((c + 0.055) / 1.055).powf(2.4)
            } else {
                c / 12.92
            }
        }

        $(#[$encode_doc])*
        pub fn $encode(l: $t) -> $t {
            let l = if l.is_finite() { l.clamp(0.0, 1.0) } else { 0.0 };
            if l > 0.0031308 {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            } else {
                12.92 * l
            }
        }
    };
}

transfer_functions!(
    f32,
    /// sRGB-encoded value in [0, 1] to linear light (Eq. 3).
    srgb_to_linear,
    /// Linear light to the sRGB encoding (inverse of Eq. 3); input clamped to [0, 1],
    /// not-a-number and infinities to 0.
    linear_to_srgb
);

transfer_functions!(
    f64,
    /// [`srgb_to_linear`] in `f64`: an encoded grey level or colour channel in [0, 1] to
    /// linear light or reflectance.
    srgb_to_linear_f64,
    /// [`linear_to_srgb`] in `f64`.
    linear_to_srgb_f64
);

/// An 8-bit sRGB code value to linear light.
pub fn srgb8_to_linear(v: u8) -> f32 {
    srgb_to_linear(v as f32 / 255.0)
}

/// A 16-bit sRGB code value to linear light.
pub fn srgb16_to_linear(v: u16) -> f32 {
    srgb_to_linear(v as f32 / 65535.0)
}

/// Linear light to an 8-bit sRGB code value (rounded to the nearest code).
pub fn linear_to_srgb8(l: f32) -> u8 {
    (linear_to_srgb(l) * 255.0).round() as u8
}

/// The linear light of every 8-bit code: `srgb8_lut()[c] == srgb8_to_linear(c)`.
pub fn srgb8_lut() -> &'static [f32; 256] {
    static LUT: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        let mut t = [0.0f32; 256];
        for (i, v) in t.iter_mut().enumerate() {
            *v = srgb8_to_linear(i as u8);
        }
        t
    })
}

/// The linear light of every 16-bit code: `srgb16_lut()[c] == srgb16_to_linear(c)`.
pub fn srgb16_lut() -> &'static [f32] {
    static LUT: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| (0..=u16::MAX).map(srgb16_to_linear).collect())
}

const ENCODE_LUT_SIZE: usize = 4096;

/// The table behind [`linear_to_srgb_fast`]: for each of the `ENCODE_LUT_SIZE` intervals of
/// linear light, the exact encoding at its start `i / ENCODE_LUT_SIZE` and the difference to
/// the next sample, side by side so one 8-byte load fetches both. Loops over many pixels
/// fetch it once and call [`encode_with`]; its fixed size lets the compiler drop the bounds
/// checks.
pub type EncodeLut = [[f32; 2]; ENCODE_LUT_SIZE];

/// The shared [`EncodeLut`].
pub fn encode_lut() -> &'static EncodeLut {
    static LUT: std::sync::OnceLock<EncodeLut> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        let at = |i: usize| linear_to_srgb(i as f32 / ENCODE_LUT_SIZE as f32);
        let mut t = [[0.0f32; 2]; ENCODE_LUT_SIZE];
        for (i, v) in t.iter_mut().enumerate() {
            *v = [at(i), at(i + 1) - at(i)];
        }
        t
    })
}

/// `v` clipped to [0, 1], with NaN to 0. Unlike `f32::clamp` (which keeps NaN), the result
/// is always a number, which lets the compiler convert it to an integer without checks.
#[inline(always)]
#[allow(clippy::manual_clamp)]
pub(crate) fn clip_unit(v: f32) -> f32 {
    v.max(0.0).min(1.0)
}

/// [`linear_to_srgb`] by table look-up with linear interpolation (4096 intervals; the
/// table is exact on the linear segment and within 1e-4 elsewhere). Used where many pixels
/// are classified; averages and previews use the exact function.
#[cfg(test)]
#[inline]
pub fn linear_to_srgb_fast(l: f32) -> f32 {
    encode_with(encode_lut(), l)
}

/// [`linear_to_srgb_fast`] with the table ([`encode_lut`]) passed in. Not-a-number and
/// infinities encode to 0, like [`linear_to_srgb`].
#[inline(always)]
pub fn encode_with(lut: &EncodeLut, l: f32) -> f32 {
    let l = if l.is_finite() { l } else { 0.0 };
    let x = clip_unit(l) * ENCODE_LUT_SIZE as f32;
    // SAFETY: `x` is finite and in [0, ENCODE_LUT_SIZE] (`clip_unit` maps NaN to 0). The
    // unchecked conversion keeps loops over pixels vectorised.
    let i = unsafe { x.to_int_unchecked::<i32>() }.min(ENCODE_LUT_SIZE as i32 - 1);
    let t = x - i as f32;
    let [a, d] = lut[i as usize];
    a + d * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoding_matches_eq3_on_both_branches() {
        // Linear branch at and below 0.04045, power branch above; independent values.
        assert!((srgb_to_linear(0.04) - 0.04 / 12.92).abs() < 1e-7);
        assert!((srgb_to_linear_f64(0.04) - 0.04 / 12.92).abs() < 1e-15);
        assert!((srgb_to_linear_f64(0.04045) - 0.04045 / 12.92).abs() < 1e-15);
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert!((srgb_to_linear_f64(0.25) - 0.050_876_09).abs() < 1e-7);
        assert!((srgb_to_linear_f64(0.75) - 0.522_521_55).abs() < 1e-7);
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear_f64(1.0) - 1.0).abs() < 1e-15);
        // The two branches meet: continuous at the threshold.
        let below = srgb_to_linear_f64(0.04045);
        let above = srgb_to_linear_f64(0.04045 + 1e-12);
        assert!((above - below).abs() < 1e-7, "{below} {above}");
        // Asymmetric: half the code is far below half the light, and half the light far
        // above half the code.
        assert!(srgb8_to_linear(128) < 0.22);
        assert!(linear_to_srgb(0.5) > 0.73);
        assert!((linear_to_srgb_f64(0.5) - 0.735_356_98).abs() < 1e-7);
        assert!((linear_to_srgb_f64(0.002) - 12.92 * 0.002).abs() < 1e-15);
    }

    #[test]
    fn encoding_clamps_and_maps_non_numbers_to_zero() {
        assert_eq!(linear_to_srgb(-0.3), 0.0);
        assert!((linear_to_srgb(4.0) - 1.0).abs() < 1e-6);
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        assert_eq!(linear_to_srgb(f32::INFINITY), 0.0);
        assert_eq!(linear_to_srgb_f64(f64::NEG_INFINITY), 0.0);
        assert!((linear_to_srgb_f64(7.0) - 1.0).abs() < 1e-15);
        assert_eq!(linear_to_srgb8(2.0), 255);
        assert_eq!(linear_to_srgb8(-1.0), 0);
    }

    #[test]
    fn round_trips_are_exact() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb8_to_linear(v)), v);
            assert_eq!(srgb8_lut()[v as usize], srgb8_to_linear(v));
        }
        for i in 0..=1000 {
            let c = i as f64 / 1000.0;
            assert!(
                (linear_to_srgb_f64(srgb_to_linear_f64(c)) - c).abs() < 1e-12,
                "{c}"
            );
            assert!(
                (srgb_to_linear_f64(linear_to_srgb_f64(c)) - c).abs() < 1e-12,
                "{c}"
            );
            let c32 = c as f32;
            assert!(
                (linear_to_srgb(srgb_to_linear(c32)) - c32).abs() < 1e-5,
                "{c}"
            );
            // The f32 and f64 functions are the same function.
            assert!(
                (f64::from(srgb_to_linear(c32)) - srgb_to_linear_f64(f64::from(c32))).abs() < 1e-6
            );
        }
        for v in [0u16, 1, 257, 1000, 32768, 65534, 65535] {
            assert_eq!(srgb16_lut()[v as usize], srgb16_to_linear(v));
            let back = (linear_to_srgb(srgb16_to_linear(v)) * 65535.0).round() as u16;
            assert!(back.abs_diff(v) <= 4, "{v} -> {back}");
        }
        // An 8-bit code stored as 16 bits (x 257) is the same light.
        assert!((srgb16_to_linear(200 * 257) - srgb8_to_linear(200)).abs() < 1e-7);
    }

    #[test]
    fn fast_encoding_matches_the_exact_one() {
        let mut worst = 0.0f32;
        for i in 0..=100_000 {
            let l = i as f32 / 100_000.0;
            worst = worst.max((linear_to_srgb_fast(l) - linear_to_srgb(l)).abs());
        }
        assert!(worst < 1e-4, "{worst}");
        assert_eq!(linear_to_srgb_fast(-1.0), 0.0);
        assert!((linear_to_srgb_fast(7.0) - 1.0).abs() < 1e-6);
        assert_eq!(linear_to_srgb_fast(f32::NAN), 0.0);
    }
}
