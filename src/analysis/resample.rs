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

use rayon::prelude::*;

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
pub fn working_size(w: u32, h: u32, max_side: Option<u32>) -> (usize, usize, f64) {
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
fn area_weights(n_in: usize, n_out: usize) -> Vec<(usize, Vec<f32>)> {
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

/// Reduces a still to the working resolution.
pub fn to_working(decoded: &Decoded, max_side: Option<u32>) -> Working {
    let (ww, wh, _) = working_size(decoded.width, decoded.height, max_side);
    let (w, h) = (decoded.width as usize, decoded.height as usize);
    if ww == w && wh == h {
        return Working {
            width: w,
            height: h,
            rgb: decoded.rgb.clone(),
            opaque: decoded
                .transparent
                .as_ref()
                .map(|t| t.iter().map(|&b| !b).collect()),
            scale: 1.0,
        };
    }
    let scale = w as f64 / ww as f64;
    let xw = area_weights(w, ww);
    let yw = area_weights(h, wh);
    let Some(transparent) = decoded.transparent.as_deref() else {
        // Opaque: 3 channels. Each output row reduces its input rows horizontally on the fly
        // and accumulates them with the vertical weights (no full-size intermediate).
        let mut rgb = vec![0.0f32; ww * wh * 3];
        rgb.par_chunks_mut(ww * 3).zip(yw.par_iter()).for_each_init(
            || vec![0.0f32; ww * 3],
            |hbuf, (out, (first, weights))| {
                for (k, &wy) in weights.iter().enumerate() {
                    let y = first + k;
                    let row = &decoded.rgb[y * w * 3..(y + 1) * w * 3];
                    for ((first_x, wxs), o) in xw.iter().zip(hbuf.chunks_exact_mut(3)) {
                        let src = &row[first_x * 3..(first_x + wxs.len()) * 3];
                        let (mut r, mut g, mut b) = (0.0f32, 0.0f32, 0.0f32);
                        for (&wx, p) in wxs.iter().zip(src.chunks_exact(3)) {
                            r += wx * p[0];
                            g += wx * p[1];
                            b += wx * p[2];
                        }
                        o[0] = r;
                        o[1] = g;
                        o[2] = b;
                    }
                    for (o, &v) in out.iter_mut().zip(hbuf.iter()) {
                        *o += wy * v;
                    }
                }
            },
        );
        return Working {
            width: ww,
            height: wh,
            rgb,
            opaque: None,
            scale,
        };
    };
    // With transparency: colour premultiplied by opacity, plus the opacity (4 channels).
    let mut acc_all = vec![0.0f32; ww * wh * 4];
    acc_all
        .par_chunks_mut(ww * 4)
        .zip(yw.par_iter())
        .for_each_init(
            || vec![0.0f32; ww * 4],
            |hbuf, (out, (first, weights))| {
                for (k, &wy) in weights.iter().enumerate() {
                    let y = first + k;
                    let row = &decoded.rgb[y * w * 3..(y + 1) * w * 3];
                    let trow = &transparent[y * w..(y + 1) * w];
                    for ((first_x, wxs), o) in xw.iter().zip(hbuf.chunks_exact_mut(4)) {
                        let mut acc = [0.0f32; 4];
                        for (j, &wx) in wxs.iter().enumerate() {
                            let x = first_x + j;
                            if trow[x] {
                                continue;
                            }
                            let p = &row[x * 3..x * 3 + 3];
                            acc[0] += wx * p[0];
                            acc[1] += wx * p[1];
                            acc[2] += wx * p[2];
                            acc[3] += wx;
                        }
                        o.copy_from_slice(&acc);
                    }
                    for (o, &v) in out.iter_mut().zip(hbuf.iter()) {
                        *o += wy * v;
                    }
                }
            },
        );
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
