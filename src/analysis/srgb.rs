//! The lookup tables of the sRGB transfer function, built from the one definition in
//! [`crate::common::colour`]: [`srgb8_lut`] (the 256 8-bit codes, exact), [`srgb16_lut`] (the 65,536
//! 16-bit codes) and [`encode_lut`] (linear light to the encoding, 4096 intervals, linearly
//! interpolated, within 1e-4).

use crate::common::colour::{linear_to_srgb, srgb16_to_linear, srgb8_to_linear};

/// The linear light of every 8-bit code: `srgb8_lut()[c] == srgb8_to_linear(c)`.
pub(crate) fn srgb8_lut() -> &'static [f32; 256] {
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
pub(crate) fn srgb16_lut() -> &'static [f32] {
    static LUT: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| (0..=u16::MAX).map(srgb16_to_linear).collect())
}

const ENCODE_LUT_SIZE: usize = 4096;

/// The table behind [`linear_to_srgb_fast`]: for each of the `ENCODE_LUT_SIZE` intervals of
/// linear light, the exact encoding at its start `i / ENCODE_LUT_SIZE` and the difference to
/// the next sample, side by side so one 8-byte load fetches both. Loops over many pixels
/// fetch it once and call [`encode_with`]; its fixed size lets the compiler drop the bounds
/// checks.
pub(crate) type EncodeLut = [[f32; 2]; ENCODE_LUT_SIZE];

/// The shared [`EncodeLut`].
pub(crate) fn encode_lut() -> &'static EncodeLut {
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
pub(crate) fn linear_to_srgb_fast(l: f32) -> f32 {
    encode_with(encode_lut(), l)
}

/// [`linear_to_srgb_fast`] with the table ([`encode_lut`]) passed in. Not-a-number and
/// infinities encode to 0, like [`linear_to_srgb`].
#[inline(always)]
pub(crate) fn encode_with(lut: &EncodeLut, l: f32) -> f32 {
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
    fn the_tables_hold_the_exact_function() {
        for v in 0..=255u8 {
            assert_eq!(srgb8_lut()[v as usize], srgb8_to_linear(v));
        }
        for v in [0u16, 1, 257, 1000, 32768, 65534, 65535] {
            assert_eq!(srgb16_lut()[v as usize], srgb16_to_linear(v));
        }
        for i in [0, 1, 13, 2048, 4095] {
            let l = i as f32 / ENCODE_LUT_SIZE as f32;
            assert_eq!(encode_lut()[i][0], linear_to_srgb(l));
        }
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
