//! Colour leaves shared by every stage: the sRGB transfer function (IEC 61966-2-1;
//! E-Lumination Eq. 3) and `#rrggbb` text. The one place of these constants in the crate.
//!
//! - Decoding, encoded `C` in [0, 1] to linear light: `C / 12.92` for `C <= 0.04045`, else
//!   `((C + 0.055) / 1.055)^2.4`. Not clamped (a caller's out-of-range value stays visible).
//! - Encoding, linear `L` to encoded: `12.92 L` for `L <= 0.0031308`, else
//!   `1.055 L^(1/2.4) - 0.055`. [`linear_to_srgb`] clamps `L` to [0, 1] first and encodes
//!   not-a-number and infinities to 0; [`srgb_oetf`] (the renderer's display encoding)
//!   clamps, so +∞ encodes to 1, and keeps not-a-number.
//!
//! Both come in `f32` (the pixel paths) and `f64` (scene and rig colours), made from one
//! definition, with 8- and 16-bit code variants. The lookup tables built from them live with
//! the analysis (`analysis::srgb`).
//!
//! `#rrggbb`: [`format_hex`] writes lower-case digits; [`parse_hex`] and
//! [`parse_hex_digits`] read either case and refuse anything but six hex digits.

/// Defines the decoding and the two encodings for one float type, so that both types share
/// the constants above.
macro_rules! transfer_functions {
    (
        $t:ty,
        $(#[$decode_doc:meta])* $decode:ident,
        $(#[$encode_doc:meta])* $encode:ident,
        $formula:ident
    ) => {
        $(#[$decode_doc])*
        pub fn $decode(c: $t) -> $t {
            if c > 0.04045 {
                ((c + 0.055) / 1.055).powf(2.4)
            } else {
                c / 12.92
            }
        }

        /// The encoding's formula for `l` in [0, 1], without a policy for other values.
        fn $formula(l: $t) -> $t {
            if l > 0.0031308 {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            } else {
                12.92 * l
            }
        }

        $(#[$encode_doc])*
        pub fn $encode(l: $t) -> $t {
            $formula(if l.is_finite() { l.clamp(0.0, 1.0) } else { 0.0 })
        }
    };
}

transfer_functions!(
    f32,
    /// sRGB-encoded value in [0, 1] to linear light (Eq. 3).
    srgb_to_linear,
    /// Linear light to the sRGB encoding (inverse of Eq. 3); input clamped to [0, 1],
    /// not-a-number and infinities to 0.
    linear_to_srgb,
    encode_f32
);

transfer_functions!(
    f64,
    /// [`srgb_to_linear`] in `f64`: an encoded grey level or colour channel in [0, 1] to
    /// linear light or reflectance.
    srgb_to_linear_f64,
    /// [`linear_to_srgb`] in `f64`.
    linear_to_srgb_f64,
    encode_f64
);

/// The display encoding of the renderer: linear `c` clamped to [0, 1], then encoded. Unlike
/// [`linear_to_srgb`], +∞ encodes to 1 and not-a-number stays not-a-number.
pub fn srgb_oetf(c: f32) -> f32 {
    encode_f32(c.clamp(0.0, 1.0))
}

/// An 8-bit sRGB code value to linear light.
pub fn srgb8_to_linear(v: u8) -> f32 {
    srgb_to_linear(v as f32 / 255.0)
}

/// [`srgb8_to_linear`] in `f64`.
pub fn srgb8_to_linear_f64(v: u8) -> f64 {
    srgb_to_linear_f64(f64::from(v) / 255.0)
}

/// A 16-bit sRGB code value to linear light.
pub fn srgb16_to_linear(v: u16) -> f32 {
    srgb_to_linear(v as f32 / 65535.0)
}

/// Linear light to an 8-bit sRGB code value (rounded to the nearest code).
pub fn linear_to_srgb8(l: f32) -> u8 {
    (linear_to_srgb(l) * 255.0).round() as u8
}

/// An 8-bit sRGB colour to linear RGB in `f64`.
pub fn rgb8_to_linear(c: [u8; 3]) -> [f64; 3] {
    c.map(srgb8_to_linear_f64)
}

/// A linear RGB colour as 8-bit sRGB (rounded; values outside [0, 1] clamped, so +∞ is 255
/// and not-a-number 0).
pub fn linear_to_rgb8(c: [f64; 3]) -> [u8; 3] {
    c.map(|v| (linear_to_srgb_f64(v.clamp(0.0, 1.0)) * 255.0).round() as u8)
}

/// `#rrggbb` (lower-case digits) for an 8-bit sRGB colour.
pub fn format_hex(c: [u8; 3]) -> String {
    let [r, g, b] = c;
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// `#rrggbb` or `rrggbb` (digits in either case) as an 8-bit sRGB colour; `None` for any
/// other text.
pub fn parse_hex(text: &str) -> Option<[u8; 3]> {
    parse_hex_digits(text.strip_prefix('#').unwrap_or(text))
}

/// Exactly six hex digits `rrggbb` (either case, no `#`) as an 8-bit sRGB colour.
pub fn parse_hex_digits(digits: &str) -> Option<[u8; 3]> {
    if digits.len() != 6 || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let at = |i: usize| u8::from_str_radix(&digits[i..i + 2], 16).ok();
    Some([at(0)?, at(2)?, at(4)?])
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
    fn the_display_encoding_clamps_and_keeps_not_a_number() {
        assert!((srgb_oetf(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(srgb_oetf(0.002), 12.92 * 0.002);
        assert_eq!(srgb_oetf(-1.0), 0.0);
        assert_eq!(srgb_oetf(f32::INFINITY), srgb_oetf(1.0));
        assert!(srgb_oetf(f32::NAN).is_nan());
        // Within [0, 1] it is the analysis's encoding.
        for i in 0..=100 {
            let l = i as f32 / 100.0;
            assert_eq!(srgb_oetf(l).to_bits(), linear_to_srgb(l).to_bits());
        }
    }

    #[test]
    fn round_trips_are_exact() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb8_to_linear(v)), v);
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
            let back = (linear_to_srgb(srgb16_to_linear(v)) * 65535.0).round() as u16;
            assert!(back.abs_diff(v) <= 4, "{v} -> {back}");
        }
        // An 8-bit code stored as 16 bits (x 257) is the same light.
        assert!((srgb16_to_linear(200 * 257) - srgb8_to_linear(200)).abs() < 1e-7);
    }

    #[test]
    fn eight_bit_colours_in_f64_are_asymmetric_and_round_trip() {
        let l = rgb8_to_linear([255, 128, 0]);
        assert_eq!(l[0], 1.0);
        assert!((l[1] - 0.215_860_5).abs() < 1e-6, "{}", l[1]);
        assert_eq!(l[2], 0.0);
        assert_eq!(l[1], srgb8_to_linear_f64(128));
        assert_eq!(linear_to_rgb8([0.5, 0.0, 1.0]), [188, 0, 255]);
        assert_eq!(linear_to_rgb8([-2.0, f64::INFINITY, f64::NAN]), [0, 255, 0]);
        for v in 0..=255u8 {
            assert_eq!(linear_to_rgb8([srgb8_to_linear_f64(v); 3]), [v; 3]);
        }
    }

    #[test]
    fn hex_colours_are_written_lower_case() {
        assert_eq!(format_hex([255, 128, 0]), "#ff8000");
        assert_eq!(format_hex([0, 10, 171]), "#000aab");
    }

    #[test]
    fn hex_colours_are_read_in_either_case() {
        assert_eq!(parse_hex("#ff8000"), Some([255, 128, 0]));
        assert_eq!(parse_hex("#FF8000"), Some([255, 128, 0]));
        assert_eq!(parse_hex("Ff8000"), Some([255, 128, 0]));
        assert_eq!(parse_hex_digits("00aAbB"), Some([0, 170, 187]));
        for c in [[255, 128, 0], [0, 10, 171], [1, 2, 3]] {
            assert_eq!(parse_hex(&format_hex(c)), Some(c));
        }
    }

    #[test]
    fn bad_hex_colours_are_refused() {
        for bad in [
            "", "#", "#ff800", "#ff80000", "##ff8000", "#ff80g0", "#+f8000", "#ff 800", "ff8000 ",
            "#ff80é",
        ] {
            assert_eq!(parse_hex(bad), None, "{bad:?}");
        }
        assert_eq!(parse_hex_digits("#ff8000"), None);
    }
}
