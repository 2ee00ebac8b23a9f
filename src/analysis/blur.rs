//! Stage 2: Gaussian blur, in `f32`: of the Y plane in the analysis ([`blur_plane`]; equal to
//! Y of the blurred channels, as both are linear), or of every colour channel ([`blur_rgb`]).
//!
//! A separable filter: a horizontal pass over rows, then a vertical pass that combines whole
//! rows (so the inner loop runs over contiguous memory and vectorises); both passes run rows in
//! parallel with rayon. The kernel is sampled at integer offsets out to `ceil(3 sigma)` and
//! normalised to sum 1; the image edge is extended by repeating the border pixel, so a
//! constant image blurs to itself. sigma is in pixels of the image being blurred; sigma < 0.1
//! leaves the image unchanged.
//!
//! With a transparency mask the blur is a normalised convolution: value x opacity and opacity
//! are blurred alike and divided, so transparent pixels lend nothing to their neighbours.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use rayon::prelude::*;

/// The normalised 1-D kernel for `sigma`, offsets `-r..=r` with `r = ceil(3 sigma)`, at most
/// `max_radius` (a kernel wider than the image only repeats its border).
pub(crate) fn kernel(sigma: f64, max_radius: usize) -> Vec<f32> {
    if sigma.is_nan() || sigma < 0.1 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil().min(max_radius.max(1) as f64) as i64;
    let mut k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    for v in &mut k {
        *v /= s;
    }
    k.into_iter().map(|v| v as f32).collect()
}

/// Blurs a `channels`-interleaved `f32` image of `width x height` pixels.
pub fn gaussian_blur(
    data: &[f32],
    width: usize,
    height: usize,
    channels: usize,
    sigma: f64,
) -> Vec<f32> {
    let k = kernel(sigma, 2 * width.max(height));
    if k.len() == 1 || width == 0 || height == 0 {
        return data.to_vec();
    }
    let r = (k.len() / 2) as isize;
    let stride = width * channels;

    // Horizontal: each row padded by r border pixels on each side, then convolved.
    let mut tmp = vec![0.0f32; data.len()];
    tmp.par_chunks_mut(stride)
        .zip(data.par_chunks(stride))
        .with_min_len(super::MIN_ROWS_PER_TASK)
        .for_each_init(Vec::new, |padded: &mut Vec<f32>, (out, row)| {
            padded.clear();
            let first = &row[..channels];
            let last = &row[stride - channels..];
            for _ in 0..r {
                padded.extend_from_slice(first);
            }
            padded.extend_from_slice(row);
            for _ in 0..r {
                padded.extend_from_slice(last);
            }
            convolve_row(padded, out, &k, channels);
        });

    // Vertical: output row y is the weighted sum of rows y-r..=y+r (clamped).
    let mut out = vec![0.0f32; data.len()];
    let row = |y: isize| {
        let sy = y.clamp(0, height as isize - 1) as usize;
        &tmp[sy * stride..(sy + 1) * stride]
    };
    out.par_chunks_mut(stride)
        .enumerate()
        .with_min_len(super::MIN_ROWS_PER_TASK)
        .for_each(|(y, orow)| {
            let y = y as isize;
            combine_rows(orow, &k, |i| row(y + i));
        });
    out
}

crate::common::simd::wide_fn! {
/// One row of the horizontal pass: `padded` is the row with `r` border pixels repeated on
/// each side (`channels` samples per pixel), `out` the blurred row. The kernel is symmetric:
/// the centre tap, then pairs of taps at -i and +i.
fn convolve_row(padded: &[f32], out: &mut [f32], k: &[f32], channels: usize) -> () {
    let r = k.len() / 2;
    let stride = out.len();
    let centre = &padded[r * channels..r * channels + stride];
    for (o, &s) in out.iter_mut().zip(centre) {
        *o = k[r] * s;
    }
    for i in 1..=r {
        let kw = k[r + i];
        let left = &padded[(r - i) * channels..(r - i) * channels + stride];
        let right = &padded[(r + i) * channels..(r + i) * channels + stride];
        for ((o, &a), &b) in out.iter_mut().zip(left).zip(right) {
            *o += kw * (a + b);
        }
    }
}
}

/// One row of the vertical pass: `out` = the kernel-weighted sum of the rows `row(-r..=r)`
/// around it (the caller clamps at the image edge).
#[inline]
fn combine_rows<'a>(out: &mut [f32], k: &[f32], row: impl Fn(isize) -> &'a [f32]) {
    let r = k.len() / 2;
    let mut pairs = Vec::with_capacity(r);
    for i in 1..=r {
        pairs.push((k[r + i], row(-(i as isize)), row(i as isize)));
    }
    combine_rows_wide(out, k[r], row(0), &pairs);
}

crate::common::simd::wide_fn! {
/// [`combine_rows`] once the rows are fetched: `centre` weighted `kc`, then each
/// `(weight, above, below)` pair.
fn combine_rows_wide(out: &mut [f32], kc: f32, centre: &[f32], pairs: &[(f32, &[f32], &[f32])]) -> () {
    for (o, &s) in out.iter_mut().zip(centre) {
        *o = kc * s;
    }
    for &(kw, above, below) in pairs {
        for ((o, &a), &b) in out.iter_mut().zip(above).zip(below) {
            *o += kw * (a + b);
        }
    }
}
}

/// Blurs one plane (the analysis blurs Y); with an opacity mask, by normalised convolution.
///
/// Blurring and Y are both linear, so blurring the Y plane gives the Y of the blurred
/// channels (what the paper's order, blur then Y, asks for) at a third of the work; the two
/// agree to rounding (tested).
pub fn blur_plane(
    plane: &[f32],
    opaque: Option<&[bool]>,
    width: usize,
    height: usize,
    sigma: f64,
) -> Vec<f32> {
    blur_masked::<1>(plane, opaque, width, height, sigma)
}

#[cfg(test)]
/// Blurs interleaved linear RGB; with an opacity mask, by normalised convolution.
pub(crate) fn blur_rgb(
    rgb: &[f32],
    opaque: Option<&[bool]>,
    width: usize,
    height: usize,
    sigma: f64,
) -> Vec<f32> {
    blur_masked::<3>(rgb, opaque, width, height, sigma)
}

/// Blurs `CH`-channel interleaved values; with an opacity mask, by normalised convolution:
/// the values of opaque pixels and their coverage (1) are blurred together, and each blurred
/// value divided by the blurred coverage (0 where nothing opaque is near).
fn blur_masked<const CH: usize>(
    data: &[f32],
    opaque: Option<&[bool]>,
    width: usize,
    height: usize,
    sigma: f64,
) -> Vec<f32> {
    let Some(opaque) = opaque else {
        return gaussian_blur(data, width, height, CH, sigma);
    };
    let mut covered = vec![0.0f32; width * height * (CH + 1)];
    covered
        .par_chunks_mut(CH + 1)
        .zip(data.par_chunks(CH))
        .zip(opaque.par_iter())
        .for_each(|((o, p), &op)| {
            if op {
                o[..CH].copy_from_slice(p);
                o[CH] = 1.0;
            }
        });
    let b = gaussian_blur(&covered, width, height, CH + 1, sigma);
    let mut out = vec![0.0f32; width * height * CH];
    out.par_chunks_mut(CH)
        .zip(b.par_chunks(CH + 1))
        .for_each(|(o, p)| {
            if p[CH] > 1e-6 {
                for (v, &q) in o.iter_mut().zip(&p[..CH]) {
                    *v = q / p[CH];
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised_symmetric_and_sized() {
        let k = kernel(2.0, 100);
        assert_eq!(k.len(), 13);
        assert_eq!(kernel(1e12, 50).len(), 101);
        let s: f32 = k.iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
        for i in 0..k.len() {
            assert_eq!(k[i], k[k.len() - 1 - i]);
        }
        assert!(k[6] > k[5] && k[5] > k[4]);
        assert_eq!(kernel(0.0, 10), vec![1.0]);
        assert_eq!(kernel(f64::NAN, 10), vec![1.0]);
    }

    #[test]
    fn blurred_y_is_y_of_the_blurred_channels() {
        // Linearity: the analysis blurs Y instead of R, G and B. Asymmetric channels, with
        // and without a transparency mask.
        let (w, h) = (41, 29);
        let rgb: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                [
                    x / w as f32,
                    (y / h as f32).powi(2),
                    ((x * 0.7 + y * 1.3) % 5.0) / 5.0,
                ]
            })
            .collect();
        let opaque: Vec<bool> = (0..w * h).map(|i| (i * 7) % 11 != 0).collect();
        let y = crate::analysis::luminance::y_plane(&rgb);
        for mask in [None, Some(opaque.as_slice())] {
            let via_channels =
                crate::analysis::luminance::y_plane(&blur_rgb(&rgb, mask, w, h, 2.2));
            let via_y = blur_plane(&y, mask, w, h, 2.2);
            for (i, (a, b)) in via_channels.iter().zip(&via_y).enumerate() {
                let transparent_hole = mask.is_some_and(|m| !m[i]) && *a == 0.0;
                assert!(
                    transparent_hole || (a - b).abs() < 1e-6,
                    "pixel {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn constant_image_blurs_to_itself() {
        let (w, h) = (37, 23);
        let data: Vec<f32> = (0..w * h).flat_map(|_| [0.25f32, 0.5, 0.75]).collect();
        let out = gaussian_blur(&data, w, h, 3, 4.5);
        for (a, b) in out.iter().zip(&data) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn impulse_spreads_as_the_separable_gaussian() {
        let (w, h) = (21, 15);
        let mut data = vec![0.0f32; w * h];
        data[7 * w + 10] = 1.0;
        let sigma = 1.5;
        let out = gaussian_blur(&data, w, h, 1, sigma);
        let k = kernel(sigma, 100);
        let r = k.len() / 2;
        // out(x, y) = k[x - 10] * k[y - 7], far from the edges; mass is preserved.
        for dy in 0..k.len() {
            for dx in 0..k.len() {
                let (x, y) = (10 + dx - r, 7 + dy - r);
                assert!((out[y * w + x] - k[dx] * k[dy]).abs() < 1e-6);
            }
        }
        let total: f32 = out.iter().sum();
        assert!((total - 1.0).abs() < 1e-5);
        // Asymmetric check: a horizontal step blurs only along x.
        let step: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 10 { 0.0 } else { 1.0 })
            .collect();
        let b = gaussian_blur(&step, w, h, 1, sigma);
        for y in 0..h {
            assert!((b[y * w + 9] - b[9]).abs() < 1e-6);
            assert!(b[y * w + 9] > 0.1 && b[y * w + 9] < 0.5);
        }
    }

    #[test]
    fn transparent_pixels_lend_no_colour() {
        let (w, h) = (10, 5);
        let rgb: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                if i % w < 5 {
                    [1.0f32, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                }
            })
            .collect();
        let opaque: Vec<bool> = (0..w * h).map(|i| i % w < 5).collect();
        let out = blur_rgb(&rgb, Some(&opaque), w, h, 2.0);
        for y in 0..h {
            let p = &out[(y * w + 4) * 3..(y * w + 4) * 3 + 3];
            assert!((p[0] - 1.0).abs() < 1e-5 && p[1].abs() < 1e-5, "{p:?}");
        }
    }
}
