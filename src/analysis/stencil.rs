//! Stage 4: threshold segmentation into the binary stencil, and its preview.
//!
//! A working pixel is foreground when it is opaque and its blurred 8-bit linear Y is
//! **greater than** the threshold. The default threshold is Otsu's: the level t maximising
//! the between-class variance of {Y <= t} and {Y > t} over the histogram of all opaque pixels;
//! when several levels tie (e.g. the empty levels between the two modes of a two-level image)
//! the middle of the tied run is taken, so the cut lies midway between the levels. A constant
//! image has no split: the threshold is its level, so the stencil is empty.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use std::path::Path;

use rayon::prelude::*;

use super::{AnalysisError, Decoded, StillReport};
use crate::common::colour::linear_to_srgb8;

/// The 256-bin histogram of the 8-bit levels of the opaque pixels.
pub fn histogram(y8: &[u8], opaque: Option<&[bool]>) -> [u64; 256] {
    let chunk = 1 << 15;
    let partial = |range: std::ops::Range<usize>| {
        // Four histograms take the pixels in turn: neighbouring pixels of a blurred image
        // often share a level, and one counter would make each increment wait on the last.
        let mut parts = [[0u32; 256]; 4];
        match opaque {
            None => {
                for (j, &v) in y8[range].iter().enumerate() {
                    parts[j % 4][v as usize] += 1;
                }
            }
            Some(op) => {
                for (j, (&v, &o)) in y8[range.clone()].iter().zip(&op[range]).enumerate() {
                    parts[j % 4][v as usize] += u32::from(o);
                }
            }
        }
        let mut h = [0u64; 256];
        for (k, bin) in h.iter_mut().enumerate() {
            *bin = parts.iter().map(|p| u64::from(p[k])).sum();
        }
        h
    };
    (0..y8.len().div_ceil(chunk))
        .into_par_iter()
        .map(|c| partial(c * chunk..((c + 1) * chunk).min(y8.len())))
        .reduce(
            || [0u64; 256],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        )
}

/// Otsu's threshold of a 256-bin histogram (see the module notes for ties and constant
/// images).
pub fn otsu(hist: &[u64; 256]) -> u8 {
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return 0;
    }
    let n = total as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let mut w0 = 0.0f64;
    let mut sum0 = 0.0f64;
    let mut best = -1.0f64;
    let mut best_first = 0usize;
    let mut best_last = 0usize;
    let mut any = false;
    for (t, &c) in hist.iter().enumerate().take(255) {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = n - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let var = w0 * w1 * (m0 - m1) * (m0 - m1);
        // Relative tolerance for ties (the variance is constant across empty bins).
        if var > best * (1.0 + 1e-12) {
            best = var;
            best_first = t;
            best_last = t;
            any = true;
        } else if any && (var - best).abs() <= best * 1e-12 && best_last + 1 == t {
            best_last = t;
        }
    }
    if !any {
        // A single level: nothing above it.
        return hist.iter().rposition(|&c| c > 0).unwrap_or(0) as u8;
    }
    ((best_first + best_last) / 2) as u8
}

/// The binary stencil at working resolution, with the blurred Y it was cut from.
#[derive(Debug, Clone)]
pub struct Stencil {
    /// Width of the working image, pixels.
    pub width: usize,
    /// Height of the working image, pixels.
    pub height: usize,
    /// Threshold on the blurred Y quantised to 8-bit linear [0, 255]: above it is foreground.
    pub threshold: u8,
    /// `true` = foreground.
    pub foreground: Vec<bool>,
    /// `true` = opaque (may be foreground); `None` = all opaque.
    pub opaque: Option<Vec<bool>>,
    /// Blurred linear Y in [0, 1] (unclamped), used to draw a smooth full-size preview.
    pub y: Vec<f32>,
}

impl Stencil {
    /// Cuts the stencil: opaque and Y > threshold.
    pub fn build(
        y8: &[u8],
        y: &[f32],
        opaque: Option<&[bool]>,
        width: usize,
        height: usize,
        threshold: u8,
    ) -> Stencil {
        let foreground: Vec<bool> = match opaque {
            None => y8
                .par_iter()
                .with_min_len(super::MIN_PIXELS_PER_TASK)
                .map(|&v| v > threshold)
                .collect(),
            Some(op) => y8
                .par_iter()
                .zip(op.par_iter())
                .with_min_len(super::MIN_PIXELS_PER_TASK)
                .map(|(&v, &o)| o && v > threshold)
                .collect(),
        };
        Stencil {
            width,
            height,
            threshold,
            foreground,
            opaque: opaque.map(|o| o.to_vec()),
            y: y.to_vec(),
        }
    }

    /// [`Stencil::build`] taking ownership of the blurred Y (no copy).
    pub fn build_owned(
        y8: &[u8],
        y: Vec<f32>,
        opaque: Option<&[bool]>,
        width: usize,
        height: usize,
        threshold: u8,
    ) -> Stencil {
        let mut s = Stencil::build(y8, &[], opaque, width, height, threshold);
        s.y = y;
        s
    }

    /// Number of foreground pixels.
    pub fn foreground_count(&self) -> usize {
        self.foreground
            .par_iter()
            .with_min_len(super::MIN_PIXELS_PER_TASK)
            .filter(|&&f| f)
            .count()
    }

    /// Fraction of all working pixels that are foreground.
    pub fn foreground_fraction(&self) -> f64 {
        if self.foreground.is_empty() {
            return 0.0;
        }
        self.foreground_count() as f64 / self.foreground.len() as f64
    }

    /// Blurred Y (0-255 scale) at a point of the working image, bilinear, edges clamped.
    fn y_at(&self, x: f64, y: f64) -> f32 {
        let fx = (x - 0.5).clamp(0.0, (self.width - 1) as f64);
        let fy = (y - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (tx, ty) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
        let at = |x: usize, y: usize| self.y[y * self.width + x].clamp(0.0, 1.0) * 255.0;
        let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
        let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
        top * (1.0 - ty) + bottom * ty
    }
}

/// Writes the stencil preview as PNG: the input at its own size, foreground as it is,
/// background darkened to a quarter and tinted blue, transparent pixels as a dark
/// checkerboard. The stencil is re-cut at full size from the bilinearly interpolated
/// working Y, so its edges are smooth at any scale.
pub fn write_stencil_preview(
    decoded: &Decoded,
    report: &StillReport,
    path: &Path,
) -> Result<(), AnalysisError> {
    stencil_preview(decoded, report)?
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| AnalysisError::Write(e.to_string()))
}

/// The stencil preview of [`write_stencil_preview`] as an image.
pub fn stencil_preview(
    decoded: &Decoded,
    report: &StillReport,
) -> Result<image::RgbImage, AnalysisError> {
    let s = &report.stencil;
    let (w, h) = (decoded.width as usize, decoded.height as usize);
    if s.width == 0
        || s.height == 0
        || decoded.pixels.len() != w * h * 3
        || (report.analysis.width, report.analysis.height) != decoded.input_size()
        || s.y.len() != s.width * s.height
    {
        return Err(AnalysisError::Write(
            "the report does not belong to this image".into(),
        ));
    }
    let sx = s.width as f64 / w as f64;
    let sy = s.height as f64 / h as f64;
    let threshold = s.threshold as f32;
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            let o = &mut row[x * 3..x * 3 + 3];
            if decoded.is_transparent(x as u32, y as u32) {
                let v = if (x / 8 + y / 8) % 2 == 0 { 40 } else { 64 };
                o.copy_from_slice(&[v, v, v]);
                continue;
            }
            let i = (y * w + x) * 3;
            let yy = s.y_at((x as f64 + 0.5) * sx, (y as f64 + 0.5) * sy);
            if yy > threshold {
                for (k, o) in o.iter_mut().enumerate() {
                    *o = decoded.pixels.srgb8(i + k);
                }
            } else {
                let c = [
                    decoded.pixels.linear(i),
                    decoded.pixels.linear(i + 1),
                    decoded.pixels.linear(i + 2),
                ];
                let tint = [0.0f32, 0.01, 0.06];
                for ((o, &c), &t) in o.iter_mut().zip(&c).zip(&tint) {
                    *o = linear_to_srgb8(c * 0.25 + t);
                }
            }
        }
    });
    image::RgbImage::from_raw(w as u32, h as u32, out)
        .ok_or_else(|| AnalysisError::Write("pixel buffer size mismatch".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn otsu_splits_two_levels_between_them() {
        for (a, b) in [(30u8, 200u8), (0, 255), (100, 101), (5, 60)] {
            let mut h = [0u64; 256];
            h[a as usize] = 700;
            h[b as usize] = 300;
            let t = otsu(&h);
            assert!(t >= a && t < b, "{a} {b} -> {t}");
            // Midway between the levels.
            assert!(
                (t as i32 - (a as i32 + b as i32 - 1) / 2).abs() <= 1,
                "{a} {b} -> {t}"
            );
        }
    }

    #[test]
    fn otsu_of_constant_image_leaves_empty_stencil() {
        let mut h = [0u64; 256];
        h[90] = 10;
        assert_eq!(otsu(&h), 90);
        h[90] = 0;
        h[255] = 10;
        assert_eq!(otsu(&h), 255);
        assert_eq!(otsu(&[0; 256]), 0);
    }

    #[test]
    fn otsu_on_noisy_bimodal_lies_between_modes() {
        let mut h = [0u64; 256];
        for (i, v) in h.iter_mut().enumerate() {
            let d1 = (i as f64 - 50.0) / 10.0;
            let d2 = (i as f64 - 180.0) / 15.0;
            *v = (1000.0 * (-d1 * d1 / 2.0).exp() + 500.0 * (-d2 * d2 / 2.0).exp()) as u64;
        }
        let t = otsu(&h);
        assert!(t > 80 && t < 150, "{t}");
    }

    #[test]
    fn histogram_skips_transparent() {
        let y8 = [1u8, 2, 2, 3];
        let op = [true, false, true, true];
        let h = histogram(&y8, Some(&op));
        assert_eq!((h[1], h[2], h[3]), (1, 1, 1));
        let h = histogram(&y8, None);
        assert_eq!(h[2], 2);
    }

    #[test]
    fn stencil_is_strictly_greater_and_respects_opacity() {
        let y8 = [10u8, 11, 12, 200];
        let y = [0.0f32; 4];
        let op = [true, true, true, false];
        let s = Stencil::build(&y8, &y, Some(&op), 2, 2, 11);
        assert_eq!(s.foreground, vec![false, false, true, false]);
        assert_eq!(s.foreground_fraction(), 0.25);
    }
}
