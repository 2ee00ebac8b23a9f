//! Stage 3: grey-scale Y.
//!
//! The sRGB transfer function (E-Lumination Eq. 3, in [`super::srgb`]) turns encoded values C
//! in [0, 1] into linear ones; Y = 0.2126 R + 0.7152 G + 0.0722 B of the linear values (Eq. 2 with the
//! Rec. 709 weights: the paper's `0.722` is a typo for 0.0722, the weights must sum to 1).
//! The 8-bit Y used by the stencil and the entropy is **linear** Y, `round(255 x clamp(Y))`,
//! not re-encoded: that is the paper's pipeline (linearise, weight, quantise) and the scale the
//! field measurements of entropy refer to.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use rayon::prelude::*;

use super::srgb::{clip_unit, srgb8_lut};

/// Rec. 709 / sRGB luminance weights of linear R, G, B.
pub(crate) const Y_WEIGHTS: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Y of one linear RGB triple.
#[inline]
pub(crate) fn luminance(rgb: [f32; 3]) -> f32 {
    Y_WEIGHTS[0] * rgb[0] + Y_WEIGHTS[1] * rgb[1] + Y_WEIGHTS[2] * rgb[2]
}

/// Linear Y in [0, 1] to the 8-bit level: `round(255 x clamp(Y, 0, 1))`.
#[inline(always)]
pub(crate) fn quantise(y: f32) -> u8 {
    // Selects rather than branches, and an unchecked conversion of a value known to be in
    // [0.5, 255.5], so that loops over pixels vectorise (a checked float-to-u8 cast does not).
    let y = if y.is_finite() { y } else { 0.0 };
    let t = clip_unit(y) * 255.0 + 0.5;
    // SAFETY: `t` is finite and in [0.5, 255.5] (`clip_unit` maps NaN to 0), inside i32.
    unsafe { t.to_int_unchecked::<i32>() as u8 }
}

/// The Y plane of interleaved linear RGB.
pub fn y_plane(rgb: &[f32]) -> Vec<f32> {
    let mut y = vec![0.0f32; rgb.len() / 3];
    y.par_chunks_mut(4096)
        .zip(rgb.par_chunks(4096 * 3))
        .for_each(|(out, inp)| y_run(inp, out));
    y
}

/// The Y plane of interleaved 8-bit sRGB codes: the same values as [`y_plane`] of their
/// linear light, without storing the linear image.
pub(crate) fn y_plane_srgb8(codes: &[u8]) -> Vec<f32> {
    let lut = srgb8_lut();
    let mut y = vec![0.0f32; codes.len() / 3];
    y.par_chunks_mut(4096)
        .zip(codes.par_chunks(4096 * 3))
        .for_each(|(out, inp)| y_run_srgb8(inp, out, lut));
    y
}

crate::common::simd::wide_fn! {
/// [`y_plane_srgb8`] of one run of pixels.
fn y_run_srgb8(codes: &[u8], y: &mut [f32], lut: &[f32; 256]) -> () {
    for (o, p) in y.iter_mut().zip(codes.chunks_exact(3)) {
        *o = luminance([lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]]);
    }
}
}

crate::common::simd::wide_fn! {
/// [`y_plane`] of one run of pixels.
fn y_run(rgb: &[f32], y: &mut [f32]) -> () {
    for (o, p) in y.iter_mut().zip(rgb.chunks_exact(3)) {
        *o = luminance([p[0], p[1], p[2]]);
    }
}
}

/// The Y plane of interleaved linear RGB and its 8-bit levels, in one pass.
#[cfg(test)]
pub(crate) fn y_and_levels(rgb: &[f32]) -> (Vec<f32>, Vec<u8>) {
    let n = rgb.len() / 3;
    let mut y = vec![0.0f32; n];
    let mut y8 = vec![0u8; n];
    y.par_chunks_mut(4096)
        .zip(y8.par_chunks_mut(4096))
        .zip(rgb.par_chunks(4096 * 3))
        .for_each(|((out, out8), inp)| y_and_levels_run(inp, out, out8));
    (y, y8)
}

#[cfg(test)]
crate::common::simd::wide_fn! {
/// [`y_and_levels`] of one run of pixels.
fn y_and_levels_run(rgb: &[f32], y: &mut [f32], y8: &mut [u8]) -> () {
    for ((o, o8), p) in y.iter_mut().zip(y8.iter_mut()).zip(rgb.chunks_exact(3)) {
        *o = luminance([p[0], p[1], p[2]]);
        *o8 = quantise(*o);
    }
}
}

/// The 8-bit levels of a Y plane.
pub fn quantise_plane(y: &[f32]) -> Vec<u8> {
    let mut y8 = vec![0u8; y.len()];
    y8.par_chunks_mut(4096)
        .zip(y.par_chunks(4096))
        .for_each(|(out, inp)| quantise_run(inp, out));
    y8
}

crate::common::simd::wide_fn! {
/// [`quantise_plane`] of one run of levels.
fn quantise_run(y: &[f32], y8: &mut [u8]) -> () {
    for (o, &v) in y8.iter_mut().zip(y) {
        *o = quantise(v);
    }
}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::colour::srgb8_to_linear;

    #[test]
    fn y_of_codes_is_y_of_their_linear_light() {
        let codes: Vec<u8> = (0..3 * 5000)
            .map(|i| ((i * 37 + i / 7) % 256) as u8)
            .collect();
        let linear: Vec<f32> = codes.iter().map(|&c| srgb8_to_linear(c)).collect();
        assert_eq!(y_plane_srgb8(&codes), y_plane(&linear));
        // Asymmetric: pure 8-bit red, green and blue keep their Rec. 709 weights.
        assert_eq!(
            y_plane_srgb8(&[255, 0, 0, 0, 255, 0, 0, 0, 255]),
            [0.2126, 0.7152, 0.0722]
        );
    }

    #[test]
    fn primaries_have_rec709_luminance() {
        assert!((luminance([1.0, 0.0, 0.0]) - 0.2126).abs() < 1e-7);
        assert!((luminance([0.0, 1.0, 0.0]) - 0.7152).abs() < 1e-7);
        assert!((luminance([0.0, 0.0, 1.0]) - 0.0722).abs() < 1e-7);
        assert!((luminance([1.0, 1.0, 1.0]) - 1.0).abs() < 1e-6);
        assert_eq!(quantise(luminance([1.0, 0.0, 0.0])), 54);
        assert_eq!(quantise(luminance([0.0, 1.0, 0.0])), 182);
        assert_eq!(quantise(luminance([0.0, 0.0, 1.0])), 18);
    }

    #[test]
    fn fused_pass_equals_the_separate_ones() {
        let rgb: Vec<f32> = (0..3000).map(|i| (i % 97) as f32 / 80.0 - 0.1).collect();
        let (y, y8) = y_and_levels(&rgb);
        assert_eq!(y, y_plane(&rgb));
        assert_eq!(y8, quantise_plane(&y));
    }

    #[test]
    fn quantise_clamps_and_rounds() {
        assert_eq!(quantise(-1.0), 0);
        assert_eq!(quantise(2.0), 255);
        assert_eq!(quantise(f32::NAN), 0);
        assert_eq!(quantise(0.5), 128);
        assert_eq!(quantise(0.499 / 255.0), 0);
        assert_eq!(quantise(0.501 / 255.0), 1);
    }
}
