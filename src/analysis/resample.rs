//! Working resolution.
//!
//! The analysis runs on a working image whose longest side is at most `max_side` pixels
//! (default [`super::WORKING_SIDE`]). Larger stills are reduced by **area averaging in linear
//! light** (each working pixel is the exact coverage-weighted mean of the input pixels under
//! it, fractional pixels included); stills already small enough are used as they are (never
//! upscaled). Both axes use the same scale, so circles stay circles.
//!
//! Transparent pixels do not contribute colour: a working pixel's colour is the mean of the
//! opaque input area under it, and the working pixel is opaque when at least half of its area
//! is opaque.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use rayon::prelude::*;

use super::decode::Pixels;
use super::Decoded;

/// The image the analysis stages see.
#[derive(Debug, Clone)]
pub struct Working {
    pub width: usize,
    pub height: usize,
    /// Linear RGB, interleaved.
    pub rgb: Vec<f32>,
    /// Per pixel: `true` = opaque (may be foreground). `None`: all opaque.
    pub opaque: Option<Vec<bool>>,
    /// Input pixels per working pixel (>= 1).
    pub scale: f64,
}

/// Working size for an input of `w x h` and an optional longest side.
pub(crate) fn working_size(w: u32, h: u32, max_side: Option<u32>) -> (usize, usize, f64) {
    let longest = w.max(h);
    match max_side {
        Some(m) if longest > m && m > 0 => {
            let scale = longest as f64 / m as f64;
            let ww = ((w as f64 / scale).round() as usize).max(1);
            let wh = ((h as f64 / scale).round() as usize).max(1);
            (ww, wh, scale)
        }
        _ => (w as usize, h as usize, 1.0),
    }
}

/// For each output index, the input indices and weights (summing to 1) it averages.
pub(crate) fn area_weights(n_in: usize, n_out: usize) -> Vec<(usize, Vec<f32>)> {
    let f = n_in as f64 / n_out as f64;
    (0..n_out)
        .map(|o| {
            let a = o as f64 * f;
            let b = ((o + 1) as f64 * f).min(n_in as f64);
            let first = a.floor() as usize;
            let last = (b.ceil() as usize).min(n_in).max(first + 1);
            let w: Vec<f32> = (first..last)
                .map(|i| {
                    let lo = a.max(i as f64);
                    let hi = b.min(i as f64 + 1.0);
                    ((hi - lo).max(0.0) / (b - a)) as f32
                })
                .collect();
            (first, w)
        })
        .collect()
}

/// [`area_weights`] laid out with a fixed number of taps per output (zero-padded, windows
/// shifted to stay inside the input), for a branch-free inner loop.
pub(crate) struct FixedTaps {
    taps: usize,
    first: Vec<usize>,
    weights: Vec<f32>,
}

// The accessors the video's YUV reducer reads the taps with.
#[cfg_attr(not(feature = "video"), allow(dead_code))]
impl FixedTaps {
    /// Taps per output.
    pub(crate) fn taps(&self) -> usize {
        self.taps
    }

    /// Per output: the first input index of its window (`first + taps <= n_in`).
    pub(crate) fn first(&self) -> &[usize] {
        &self.first
    }

    /// Per output, `taps` weights (output-major).
    pub(crate) fn weights(&self) -> &[f32] {
        &self.weights
    }

    pub(crate) fn new(n_in: usize, n_out: usize) -> FixedTaps {
        let aw = area_weights(n_in, n_out);
        let taps = aw.iter().map(|(_, w)| w.len()).max().unwrap_or(1).min(n_in);
        let mut first = Vec::with_capacity(n_out);
        let mut weights = vec![0.0f32; n_out * taps];
        for (o, (f, w)) in aw.iter().enumerate() {
            let start = (*f).min(n_in - taps);
            let shift = f - start;
            first.push(start);
            for (k, &x) in w.iter().enumerate() {
                weights[o * taps + shift + k] = x;
            }
        }
        FixedTaps {
            taps,
            first,
            weights,
        }
    }
}

crate::common::simd::wide_fn! {
/// `acc += weight x row`, element by element.
fn add_weighted(acc: &mut [f32], row: &[f32], weight: f32) -> () {
    for (v, &p) in acc.iter_mut().zip(row) {
        *v += weight * p;
    }
}
}

/// The horizontal half of the reduction: one vertically combined row `src` of `CH`-channel
/// pixels to the output row `out`, with the fixed-tap area weights.
#[inline]
pub(crate) fn reduce_row<const CH: usize>(fx: &FixedTaps, src: &[f32], out: &mut [f32]) {
    let taps = fx.taps;
    for ((&first_x, wxs), o) in fx
        .first
        .iter()
        .zip(fx.weights.chunks_exact(taps))
        .zip(out.chunks_exact_mut(CH))
    {
        let src = &src[first_x * CH..(first_x + taps) * CH];
        let mut acc = [0.0f32; CH];
        for (&wx, p) in wxs.iter().zip(src.chunks_exact(CH)) {
            for (a, &v) in acc.iter_mut().zip(p) {
                *a += wx * v;
            }
        }
        o.copy_from_slice(&acc);
    }
}

/// Reduces a still to the working resolution. The working size follows the still's
/// displayed size ([`Decoded::input_size`]); a still decoded reduced (a DCT-scaled JPEG, at
/// least the working size on both sides) is area-averaged from its reduced pixels, and
/// `scale` stays input pixels per working pixel.
pub fn to_working(decoded: &Decoded, max_side: Option<u32>) -> Working {
    let (iw, ih) = decoded.input_size();
    let (ww, wh, _) = working_size(iw, ih, max_side);
    let (w, h) = (decoded.width as usize, decoded.height as usize);
    // Never more working pixels than decoded ones (a reduced decode is at least the working
    // size; a caller's own `reduced_from` is held to that too).
    let (ww, wh) = (ww.min(w), wh.min(h));
    let scale = iw as f64 / ww as f64;
    if ww == w && wh == h {
        return Working {
            width: w,
            height: h,
            rgb: decoded.pixels.to_linear(),
            opaque: decoded
                .transparent
                .as_ref()
                .map(|t| t.iter().map(|&b| !b).collect()),
            scale,
        };
    }
    let fx = FixedTaps::new(w, ww);
    let yw = area_weights(h, wh);
    let ch = if decoded.transparent.is_some() { 4 } else { 3 };
    // Vertical first: each output row is the weighted sum of its input rows (contiguous,
    // vectorised), then that one row is reduced horizontally. Both are the exact area
    // weights, so the order does not change the result beyond rounding.
    let mut acc_all = vec![0.0f32; ww * wh * ch];
    acc_all
        .par_chunks_mut(ww * ch)
        .zip(yw.par_iter())
        .for_each_init(
            // State per rayon split: the accumulator, the last linearised 8-bit row and its
            // index (consecutive output rows share their boundary input row).
            || (vec![0.0f32; w * ch], vec![0.0f32; w * 3], usize::MAX),
            |(vbuf, rowbuf, cached), (out, (first, weights))| {
                vbuf.fill(0.0);
                for (k, &wy) in weights.iter().enumerate() {
                    let y = first + k;
                    let range = y * w * 3..(y + 1) * w * 3;
                    let row: &[f32] = match &decoded.pixels {
                        Pixels::Linear(v) => &v[range],
                        Pixels::Srgb8(_) => {
                            if *cached != y {
                                decoded.pixels.linear_into(range, rowbuf);
                                *cached = y;
                            }
                            rowbuf
                        }
                    };
                    match decoded.transparent.as_deref() {
                        None => add_weighted(vbuf, row, wy),
                        Some(t) => {
                            let trow = &t[y * w..(y + 1) * w];
                            for ((v, p), &tr) in
                                vbuf.chunks_exact_mut(4).zip(row.chunks_exact(3)).zip(trow)
                            {
                                if !tr {
                                    v[0] += wy * p[0];
                                    v[1] += wy * p[1];
                                    v[2] += wy * p[2];
                                    v[3] += wy;
                                }
                            }
                        }
                    }
                }
                if ch == 3 {
                    reduce_row::<3>(&fx, vbuf, out);
                } else {
                    reduce_row::<4>(&fx, vbuf, out);
                }
            },
        );
    if ch == 3 {
        return Working {
            width: ww,
            height: wh,
            rgb: acc_all,
            opaque: None,
            scale,
        };
    }
    let mut rgb = vec![0.0f32; ww * wh * 3];
    let mut opaque = vec![false; ww * wh];
    rgb.par_chunks_mut(3)
        .zip(opaque.par_iter_mut())
        .zip(acc_all.par_chunks(4))
        .for_each(|((o, op), a)| {
            let cov = a[3];
            if cov > 1e-6 {
                o[0] = a[0] / cov;
                o[1] = a[1] / cov;
                o[2] = a[2] / cov;
            }
            *op = cov >= 0.5;
        });
    Working {
        width: ww,
        height: wh,
        rgb,
        opaque: Some(opaque),
        scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_keep_aspect_and_never_upscale() {
        assert_eq!(working_size(1920, 1080, Some(512)), (512, 288, 3.75));
        assert_eq!(working_size(1080, 1920, Some(512)), (288, 512, 3.75));
        assert_eq!(working_size(3840, 2160, Some(512)).0, 512);
        assert_eq!(working_size(400, 300, Some(512)), (400, 300, 1.0));
        assert_eq!(working_size(4000, 300, None), (4000, 300, 1.0));
    }

    #[test]
    fn weights_cover_each_output_once() {
        for (n_in, n_out) in [(10, 4), (1920, 512), (7, 3), (2160, 288)] {
            let w = area_weights(n_in, n_out);
            let mut total = vec![0.0f64; n_in];
            for (first, ws) in &w {
                let s: f32 = ws.iter().sum();
                assert!((s - 1.0).abs() < 1e-5, "{s}");
                for (k, &x) in ws.iter().enumerate() {
                    total[first + k] += x as f64;
                }
            }
            // Every input pixel contributes n_out/n_in of one output in total.
            for t in total {
                assert!((t - n_out as f64 / n_in as f64).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn fixed_taps_equal_the_exact_weights() {
        for (n_in, n_out) in [(10, 4), (1920, 512), (7, 3), (2161, 288), (5, 5)] {
            let aw = area_weights(n_in, n_out);
            let ft = FixedTaps::new(n_in, n_out);
            for (o, (f, w)) in aw.iter().enumerate() {
                let mut dense = vec![0.0f32; n_in];
                for (k, &x) in w.iter().enumerate() {
                    dense[f + k] = x;
                }
                let mut fixed = vec![0.0f32; n_in];
                for t in 0..ft.taps {
                    fixed[ft.first[o] + t] += ft.weights[o * ft.taps + t];
                }
                assert_eq!(dense, fixed, "{n_in}->{n_out} output {o}");
            }
        }
    }

    #[test]
    fn opaque_downscale_is_the_exact_area_mean() {
        // 9x6 -> 3x2: each output is the mean of a 3x3 block.
        let rgb: Vec<f32> = (0..54)
            .flat_map(|i| [i as f32, 2.0 * i as f32, 0.5])
            .collect();
        let d = Decoded::from_linear(9, 6, rgb, None).unwrap();
        let wk = to_working(&d, Some(3));
        // The same from 8-bit storage: identical to linearising first.
        let img =
            image::RgbImage::from_fn(9, 6, |x, y| image::Rgb([(x * 20) as u8, (y * 40) as u8, 7]));
        let d8 = crate::analysis::from_rgb8(&img).unwrap();
        let lin = Decoded::from_linear(9, 6, d8.pixels.to_linear(), None).unwrap();
        let (a, b) = (to_working(&d8, Some(3)), to_working(&lin, Some(3)));
        assert_eq!(a.rgb, b.rgb);
        assert_eq!((wk.width, wk.height, wk.scale), (3, 2, 3.0));
        // Block (1, 1): rows 3-5, columns 3-5, pixel index 9 y + x.
        let mean: f32 = [30, 31, 32, 39, 40, 41, 48, 49, 50]
            .iter()
            .map(|&i| i as f32)
            .sum::<f32>()
            / 9.0;
        let p = &wk.rgb[(3 + 1) * 3..(3 + 1) * 3 + 3];
        assert!(
            (p[0] - mean).abs() < 1e-4
                && (p[1] - 2.0 * mean).abs() < 1e-4
                && (p[2] - 0.5).abs() < 1e-6,
            "{p:?}"
        );
    }

    #[test]
    fn area_average_preserves_mean_and_masks_colour() {
        // A 6x3 still: left half red opaque, right half transparent green.
        let mut rgb = Vec::new();
        let mut tr = Vec::new();
        for _y in 0..3 {
            for x in 0..6 {
                if x < 3 {
                    rgb.extend_from_slice(&[1.0, 0.0, 0.0]);
                    tr.push(false);
                } else {
                    rgb.extend_from_slice(&[0.0, 1.0, 0.0]);
                    tr.push(true);
                }
            }
        }
        let d = Decoded::from_linear(6, 3, rgb, Some(tr)).unwrap();
        let wk = to_working(&d, Some(4));
        assert_eq!((wk.width, wk.height), (4, 2));
        let op = wk.opaque.as_ref().unwrap();
        // Columns 0-1 cover input x 0..3 (opaque), columns 2-3 cover 3..6 (transparent).
        assert_eq!(op[..4], [true, true, false, false]);
        assert_eq!(wk.rgb[0..3], [1.0, 0.0, 0.0]);
        assert_eq!(wk.rgb[3..6], [1.0, 0.0, 0.0]);
    }
}
