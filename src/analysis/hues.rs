//! Stage 8: dominant hues.
//!
//! A circular histogram of the chromatic pixels' HSV hue, [`HUE_BINS`] bins of one degree
//! (bin i holds [i, i + 1)), wrapping at 360. It is smoothed circularly with a Gaussian of
//! [`SMOOTH_SIGMA`] bins; the local maxima of the smoothed histogram are taken strongest
//! first, and a chosen peak suppresses every other peak within +-[`MARGIN`] degrees of it (the
//! paper's margin against near-duplicates). Each peak claims the not yet claimed pixels within
//! +-[`MARGIN`] degrees: its `weight` is their share of all chromatic pixels, and its
//! `degrees` their circular mean (bin centres). Peaks whose weight is below [`MIN_WEIGHT`] are
//! dropped; at most [`MAX_HUES`] are reported, largest weight first.

use crate::protocol::Hue;

/// Number of one-degree hue bins.
pub(crate) const HUE_BINS: usize = 360;
/// Suppression margin around a chosen peak, degrees.
pub(crate) const MARGIN: f64 = 20.0;
/// Smoothing of the histogram before peak finding, in bins (degrees).
pub(crate) const SMOOTH_SIGMA: f64 = 2.0;
/// Peaks with a smaller share of the chromatic pixels are not reported.
pub(crate) const MIN_WEIGHT: f64 = 0.01;
/// At most this many hues.
pub(crate) const MAX_HUES: usize = 5;

#[cfg(test)]
/// The bin of a hue in degrees (any real; wrapped into [0, 360)).
pub(crate) fn bin_of(h: f32) -> usize {
    let h = if h.is_finite() {
        h.rem_euclid(360.0)
    } else {
        0.0
    };
    (h as usize).min(HUE_BINS - 1)
}

fn circular_distance(a: usize, b: usize) -> usize {
    let d = a.abs_diff(b) % HUE_BINS;
    d.min(HUE_BINS - d)
}

/// Dominant hues of a [`HUE_BINS`]-bin circular histogram, strongest first.
pub(crate) fn dominant_hues(hist: &[u64]) -> Vec<Hue> {
    if hist.len() != HUE_BINS {
        return Vec::new();
    }
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return Vec::new();
    }
    let r = (3.0 * SMOOTH_SIGMA).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * SMOOTH_SIGMA * SMOOTH_SIGMA)).exp())
        .collect();
    let n = HUE_BINS as isize;
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            k.iter()
                .enumerate()
                .map(|(j, &w)| w * hist[(i + j as isize - r).rem_euclid(n) as usize] as f64)
                .sum()
        })
        .collect();
    // Local maxima (a plateau counts once, at its first bin).
    let mut peaks: Vec<usize> = (0..HUE_BINS)
        .filter(|&i| {
            let prev = smooth[(i + HUE_BINS - 1) % HUE_BINS];
            let next = smooth[(i + 1) % HUE_BINS];
            smooth[i] > 0.0 && smooth[i] > prev && smooth[i] >= next
        })
        .collect();
    peaks.sort_by(|&a, &b| smooth[b].total_cmp(&smooth[a]).then(a.cmp(&b)));

    let margin = MARGIN as usize;
    let mut claimed = vec![false; HUE_BINS];
    let mut chosen: Vec<usize> = Vec::new();
    let mut out = Vec::new();
    for p in peaks {
        if out.len() >= MAX_HUES {
            break;
        }
        if chosen.iter().any(|&c| circular_distance(c, p) <= margin) {
            continue;
        }
        chosen.push(p);
        let mut count = 0u64;
        let mut mine = Vec::new();
        for d in -(margin as isize)..=(margin as isize) {
            let b = (p as isize + d).rem_euclid(n) as usize;
            if !claimed[b] {
                claimed[b] = true;
                count += hist[b];
                mine.push(b);
            }
        }
        let weight = count as f64 / total as f64;
        if weight < MIN_WEIGHT {
            continue;
        }
        let (mut sx, mut sy) = (0.0f64, 0.0f64);
        for &b in &mine {
            let a = (b as f64 + 0.5).to_radians();
            sx += hist[b] as f64 * a.cos();
            sy += hist[b] as f64 * a.sin();
        }
        let degrees = if sx == 0.0 && sy == 0.0 {
            p as f64 + 0.5
        } else {
            crate::common::geometry::wrap_degrees(sy.atan2(sx).to_degrees())
        };
        out.push(Hue { degrees, weight });
    }
    // Strongest (largest share) first; ties keep the order of choice.
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hist_of(hues: &[(f32, u64)]) -> Vec<u64> {
        let mut h = vec![0u64; HUE_BINS];
        for &(d, c) in hues {
            h[bin_of(d)] += c;
        }
        h
    }

    fn ang_err(a: f64, b: f64) -> f64 {
        crate::common::geometry::angular_distance_deg(a, b)
    }

    #[test]
    fn patches_give_peaks_in_order_with_shares() {
        let h = hist_of(&[(120.2, 500), (240.7, 300), (30.3, 200)]);
        let p = dominant_hues(&h);
        assert_eq!(p.len(), 3);
        assert!(ang_err(p[0].degrees, 120.5) < 0.01, "{:?}", p);
        assert!(ang_err(p[1].degrees, 240.5) < 0.01);
        assert!(ang_err(p[2].degrees, 30.5) < 0.01);
        assert!((p[0].weight - 0.5).abs() < 1e-12);
        assert!((p[1].weight - 0.3).abs() < 1e-12);
        assert!((p[2].weight - 0.2).abs() < 1e-12);
    }

    #[test]
    fn peak_straddling_zero_is_one_peak_near_360() {
        // Hues 356..=359 and 0..=3: one red peak, centred on 0 (the seam).
        let mut spec = Vec::new();
        for d in [356.5f32, 357.5, 358.5, 359.5, 0.5, 1.5, 2.5, 3.5] {
            spec.push((d, 100));
        }
        spec.push((200.5, 300));
        let p = dominant_hues(&hist_of(&spec));
        assert_eq!(p.len(), 2, "{p:?}");
        assert!(ang_err(p[0].degrees, 0.0) < 0.5, "{p:?}");
        assert!((p[0].weight - 800.0 / 1100.0).abs() < 1e-12);
        assert!(ang_err(p[1].degrees, 200.5) < 0.01);
    }

    #[test]
    fn near_duplicates_are_suppressed_and_at_most_five() {
        // Two hues 10 degrees apart: the weaker is inside the margin of the stronger.
        let p = dominant_hues(&hist_of(&[(100.5, 600), (110.5, 400)]));
        assert_eq!(p.len(), 1);
        assert!((p[0].weight - 1.0).abs() < 1e-12);
        // Eight well separated hues: only the five strongest.
        let spec: Vec<(f32, u64)> = (0..8)
            .map(|i| (i as f32 * 45.0 + 0.5, 100 + i as u64 * 10))
            .collect();
        let p = dominant_hues(&hist_of(&spec));
        assert_eq!(p.len(), 5);
        assert!(ang_err(p[0].degrees, 315.5) < 0.01);
        for w in p.windows(2) {
            assert!(w[0].weight >= w[1].weight);
        }
    }

    #[test]
    fn empty_and_tiny_peaks() {
        assert!(dominant_hues(&vec![0; HUE_BINS]).is_empty());
        let p = dominant_hues(&hist_of(&[(50.5, 10_000), (250.5, 5)]));
        assert_eq!(p.len(), 1);
        assert_eq!(bin_of(-1.0), 359);
        assert_eq!(bin_of(360.0), 0);
        assert_eq!(bin_of(f32::NAN), 0);
    }
}
