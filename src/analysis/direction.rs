//! Stage 5: light direction, SAIL's theta and beta, on foreground pixels only.
//!
//! Coordinates: image x to the right, image y **up** (row index grows downwards, so a row
//! offset `dr` is `-dr` in y). Angles are degrees, counter-clockwise from +x.
//!
//! **theta** (roll, [0, 360)). For every working pixel whose whole 3x3 window lies on the
//! stencil, the window's bright centre of mass (weights Y) minus its dark centre of mass
//! (weights 1 - Y) points up the local intensity slope, i.e. towards the light. Each such
//! vector is normalised (windows whose vector is shorter than [`MIN_WINDOW_VECTOR`] are flat
//! and skipped) and the unit vectors are averaged. theta is the angle of the mean vector, the
//! **confidence** its length in [0, 1] (1 = every window agrees, 0 = no preferred direction).
//!
//! **beta** (yaw, [-1, 1]). Lines parallel to the light axis x' = (cos theta, sin theta) are
//! laid one pixel apart across the image and sampled one pixel apart along x'. Every run of at
//! least [`MIN_RUN`] consecutive foreground samples gives the offset of its intensity centre of
//! mass from the run's middle, divided by half the run's length (Eq. 4), positive towards
//! theta. The mean offset over runs (`beta_raw`, in [-1, 1]) is mapped by the monotone, odd
//! calibration [`calibrate_beta`] so that a diffuse sphere lit from an angle phi off the view
//! axis gives beta ~= sin phi: 0 = frontal light, +1 = light from the side theta names, at 90
//! degrees round the subject; negative = the intensity centre lies away from theta.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use rayon::prelude::*;

/// Runs shorter than this (in working pixels) are ignored by beta (SAIL's 9).
pub(crate) const MIN_RUN: usize = 9;

/// Window vectors shorter than this (bright minus dark centre of mass, in pixels) are flat.
pub(crate) const MIN_WINDOW_VECTOR: f64 = 1e-4;

/// Results of the direction stage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DirectionDetails {
    /// Degrees in [0, 360), counter-clockwise from the image's right, y up.
    pub theta: f64,
    /// Calibrated beta in [-1, 1].
    pub beta: f64,
    /// Mean run offset before calibration, [-1, 1].
    pub beta_raw: f64,
    /// Length of the mean unit window vector, [0, 1].
    pub confidence: f64,
    /// Number of 3x3 windows that contributed to theta.
    pub windows: usize,
    /// Number of runs that contributed to beta.
    pub runs: usize,
}

/// theta, confidence and the number of windows.
///
/// Per window, with `v` the nine clamped Y values, offsets `ox` (right +1) and `oy` (up +1):
/// the bright centre of mass is `(bx, by) / sb` with `sb = sum v`, `bx = sum v ox`,
/// `by = sum v oy`; the dark one, with weights `1 - v`, is `(-bx, -by) / (9 - sb)` because the
/// offsets sum to zero. Their difference is `(bx, by) (1 / sb + 1 / (9 - sb))`: the window's
/// unit vector is `(bx, by) / |(bx, by)|`, and its length decides whether it is flat. So each
/// window needs only the row sums and row differences of its three rows, which this computes
/// for whole rows at once (vectorised) instead of visiting the nine pixels.
pub fn theta(y: &[f32], fg: &[bool], w: usize, h: usize) -> (f64, f64, usize) {
    if w < 3 || h < 3 || y.len() < w * h || fg.len() < w * h {
        return (0.0, 0.0, 0);
    }
    let (sx, sy, n) = (1..h - 1)
        .into_par_iter()
        .with_min_len(super::MIN_ROWS_PER_TASK)
        .map_init(
            || WindowRows::new(w),
            |buf, r| {
                theta_row(
                    buf,
                    r,
                    &y[(r - 1) * w..(r + 2) * w],
                    &fg[(r - 1) * w..(r + 2) * w],
                )
            },
        )
        // Per-row sums collected in order and added sequentially: deterministic.
        .collect::<Vec<_>>()
        .into_iter()
        .fold((0.0, 0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    if n == 0 {
        return (0.0, 0.0, 0);
    }
    let (mx, my) = (sx / n as f64, sy / n as f64);
    let confidence = (mx * mx + my * my).sqrt().clamp(0.0, 1.0);
    (angle_degrees(mx, my), confidence, n)
}

/// Scratch rows of [`theta_row`], one set per worker.
struct WindowRows {
    /// Per image row, in slot `row % 3`: horizontal 3-sums and right-minus-left differences.
    /// Consecutive windows share two of their three rows, so each row is computed once per
    /// run of windows.
    sums: [Vec<f64>; 3],
    diffs: [Vec<f64>; 3],
    /// The image row each slot holds (`usize::MAX`: none yet).
    held: [usize; 3],
    /// Columns whose three pixels are all foreground.
    column_fg: Vec<bool>,
}

impl WindowRows {
    fn new(w: usize) -> WindowRows {
        let z = || vec![0.0f64; w];
        WindowRows {
            sums: [z(), z(), z()],
            diffs: [z(), z(), z()],
            held: [usize::MAX; 3],
            column_fg: vec![false; w],
        }
    }
}

crate::common::simd::wide_fn! {
/// Row sums and differences of one image row, into `sums` and `diffs` (columns 1..w-1).
fn row_sums(row: &[f32], sums: &mut [f64], diffs: &mut [f64]) -> () {
    let w = row.len();
    for c in 1..w - 1 {
        let (l, m, r) = (
            row[c - 1].clamp(0.0, 1.0) as f64,
            row[c].clamp(0.0, 1.0) as f64,
            row[c + 1].clamp(0.0, 1.0) as f64,
        );
        sums[c] = l + m + r;
        diffs[c] = r - l;
    }
}
}

crate::common::simd::wide_fn! {
/// The sum of the unit window vectors (x, y up) centred on image row `centre` (`rows` and
/// `fg` are image rows centre - 1 ..= centre + 1), and their count.
fn theta_row(buf: &mut WindowRows, centre: usize, rows: &[f32], fg: &[bool]) -> (f64, f64, usize) {
    let w = rows.len() / 3;
    for k in 0..3 {
        let image_row = centre - 1 + k;
        let slot = image_row % 3;
        if buf.held[slot] != image_row {
            row_sums(&rows[k * w..(k + 1) * w], &mut buf.sums[slot], &mut buf.diffs[slot]);
            buf.held[slot] = image_row;
        }
    }
    for (c, f) in buf.column_fg.iter_mut().enumerate() {
        *f = fg[c] & fg[w + c] & fg[2 * w + c];
    }
    // Eight independent partial sums (column c goes to lane c % 8), so the loop vectorises
    // without reordering any one sum.
    let mut ux = [0.0f64; LANES];
    let mut uy = [0.0f64; LANES];
    let mut n = [0usize; LANES];
    // Column c + 1 of the image is index c of these slices, all of length m.
    let m = w - 2;
    // Slots of the rows above, at and below the centre.
    let (a, b, c) = ((centre - 1) % 3, centre % 3, (centre + 1) % 3);
    let (d0, d1, d2) = (&buf.diffs[a], &buf.diffs[b], &buf.diffs[c]);
    let (s0, s1, s2) = (&buf.sums[a], &buf.sums[b], &buf.sums[c]);
    let (d0, d1, d2) = (&d0[1..1 + m], &d1[1..1 + m], &d2[1..1 + m]);
    let (s0, s1, s2) = (&s0[1..1 + m], &s1[1..1 + m], &s2[1..1 + m]);
    let (fl, fm, fr) = (
        &buf.column_fg[..m],
        &buf.column_fg[1..1 + m],
        &buf.column_fg[2..2 + m],
    );
    let full = m - m % LANES;
    for base in (0..full).step_by(LANES) {
        for l in 0..LANES {
            let (x, y, k) = window_vector([d0, d1, d2], [s0, s1, s2], [fl, fm, fr], base + l);
            ux[l] += x;
            uy[l] += y;
            n[l] += k;
        }
    }
    for (l, c) in (full..m).enumerate() {
        let (x, y, k) = window_vector([d0, d1, d2], [s0, s1, s2], [fl, fm, fr], c);
        ux[l] += x;
        uy[l] += y;
        n[l] += k;
    }
    (ux.iter().sum(), uy.iter().sum(), n.iter().sum())
}
}

/// The unit vector (x, y up) of the window in column `c` of the row slices, and 1, or zeros
/// when the window is not all foreground or is flat.
#[inline(always)]
fn window_vector(
    diffs: [&[f64]; 3],
    sums: [&[f64]; 3],
    fg: [&[bool]; 3],
    c: usize,
) -> (f64, f64, usize) {
    let window_fg = fg[0][c] & fg[1][c] & fg[2][c];
    // Row 0 of the window is the upper one: oy = +1.
    let bx = diffs[0][c] + diffs[1][c] + diffs[2][c];
    let by = sums[0][c] - sums[2][c];
    let sb = sums[0][c] + sums[1][c] + sums[2][c];
    let sd = 9.0 - sb;
    let scale = if sb > 0.0 { 1.0 / sb } else { 0.0 } + if sd > 0.0 { 1.0 / sd } else { 0.0 };
    let norm = (bx * bx + by * by).sqrt();
    let counts = window_fg && norm > 0.0 && norm * scale >= MIN_WINDOW_VECTOR;
    let inv = if counts { 1.0 / norm } else { 0.0 };
    (bx * inv, by * inv, counts as usize)
}

/// Independent partial sums in the vectorised reductions.
const LANES: usize = 8;

/// Angle of (x, y) in degrees, [0, 360); 0 for the zero vector.
pub(crate) fn angle_degrees(x: f64, y: f64) -> f64 {
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    crate::common::geometry::wrap_degrees(y.atan2(x).to_degrees())
}

crate::common::simd::wide_fn! {
/// `out[n]` = the index of the pixel under sample `first + n` of the line starting at `start`
/// with step `d`, for an image `w` pixels wide. Every sample must lie inside the image, and
/// the image must have at most `u32::MAX` pixels.
fn line_pixels(out: &mut [u32], first: usize, start: (f64, f64), d: (f64, f64), w: usize) -> () {
    for (n, o) in out.iter_mut().enumerate() {
        let j = (first + n) as f64;
        let (px, py) = (start.0 + j * d.0, start.1 + j * d.1);
        // SAFETY: the caller passes inside samples only: 0 <= px < w and 0 <= py < h, so both
        // are finite and non-negative, and the caller checks that w x h fits u32.
        let (ix, iy) = unsafe { (px.to_int_unchecked::<u32>(), py.to_int_unchecked::<u32>()) };
        *o = iy * w as u32 + ix;
    }
}
}

/// Mean run offset along x' (uncalibrated beta) and the number of runs.
pub fn beta_raw(y: &[f32], fg: &[bool], w: usize, h: usize, theta_deg: f64) -> (f64, usize) {
    beta_raw_indexed(y, fg, w, h, theta_deg, u32::MAX as usize)
}

/// [`beta_raw`], taking the vectorised u32 pixel indices for images of at most
/// `max_indexed` pixels (tests compare both paths).
fn beta_raw_indexed(
    y: &[f32],
    fg: &[bool],
    w: usize,
    h: usize,
    theta_deg: f64,
    max_indexed: usize,
) -> (f64, usize) {
    if w == 0 || h == 0 || y.len() < w * h || fg.len() < w * h {
        return (0.0, 0);
    }
    let t = theta_deg.to_radians();
    // Pixel coordinates (x right, y down): x' direction and a perpendicular.
    let d = (t.cos(), -t.sin());
    let nrm = (t.sin(), t.cos());
    let corners = [
        (0.0, 0.0),
        (w as f64, 0.0),
        (0.0, h as f64),
        (w as f64, h as f64),
    ];
    let proj = |a: (f64, f64), p: (f64, f64)| a.0 * p.0 + a.1 * p.1;
    let (mut s0, mut s1, mut t0, mut t1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &c in &corners {
        s0 = s0.min(proj(d, c));
        s1 = s1.max(proj(d, c));
        t0 = t0.min(proj(nrm, c));
        t1 = t1.max(proj(nrm, c));
    }
    let lines = (t1 - t0).ceil().max(0.0) as usize;
    let steps = (s1 - s0).ceil().max(0.0) as usize;
    // Pixel indices as u32 (whose conversions vectorise) unless the image is larger.
    let small_indices = w * h <= max_indexed.min(u32::MAX as usize);
    let (sum, runs) = (0..lines)
        .into_par_iter()
        .with_min_len(super::MIN_ROWS_PER_TASK)
        .map_init(Vec::new, |indices: &mut Vec<u32>, k| {
            let tt = t0 + 0.5 + k as f64;
            let mut acc = (0.0f64, 0usize);
            // Running sums of the current run: samples, total, first moment.
            let (mut m, mut total, mut moment) = (0usize, 0.0f64, 0.0f64);
            let mut flush = |m: &mut usize, total: &mut f64, moment: &mut f64| {
                if *m >= MIN_RUN && *total > 0.0 {
                    let com = *moment / *total;
                    let half = (*m - 1) as f64 / 2.0;
                    acc.0 += ((com - half) / half).clamp(-1.0, 1.0);
                    acc.1 += 1;
                }
                *m = 0;
                *total = 0.0;
                *moment = 0.0;
            };
            // Only the part of the line inside the image (one sample of margin each side;
            // the exact test below decides).
            let x0 = (s0 + 0.5) * d.0 + tt * nrm.0;
            let y0 = (s0 + 0.5) * d.1 + tt * nrm.1;
            let (mut lo, mut hi) = (0.0f64, steps as f64);
            for (a, b, n) in [(x0, d.0, w as f64), (y0, d.1, h as f64)] {
                if b.abs() < 1e-12 {
                    if a < 0.0 || a >= n {
                        hi = -1.0;
                    }
                } else {
                    let (j1, j2) = ((0.0 - a) / b, (n - a) / b);
                    lo = lo.max(j1.min(j2));
                    hi = hi.min(j1.max(j2));
                }
            }
            if hi < lo {
                return acc;
            }
            let j_first = (lo.floor() as isize - 1).max(0) as usize;
            let j_last = ((hi.ceil() as isize + 1).max(0) as usize).min(steps);
            let position = |j: usize| (x0 + j as f64 * d.0, y0 + j as f64 * d.1);
            let inside = |j: usize| {
                let (px, py) = position(j);
                px >= 0.0 && py >= 0.0 && px < w as f64 && py < h as f64
            };
            // A line meets the rectangle in one interval (each bound is monotone in j, so
            // is their conjunction): its inside samples are the contiguous run j_in..j_out,
            // and the samples around it are outside, where runs end anyway.
            let mut j_in = j_first;
            while j_in < j_last && !inside(j_in) {
                j_in += 1;
            }
            let mut j_out = j_last;
            while j_out > j_in && !inside(j_out - 1) {
                j_out -= 1;
            }
            let mut visit = |i: usize| {
                if fg[i] {
                    let v = (y[i] as f64).clamp(0.0, 1.0);
                    total += v;
                    moment += m as f64 * v;
                    m += 1;
                } else {
                    flush(&mut m, &mut total, &mut moment);
                }
            };
            if small_indices {
                // The pixels of the inside samples first (vectorised), then the walk.
                indices.resize(j_out - j_in, 0);
                line_pixels(indices, j_in, (x0, y0), d, w);
                for &i in indices.iter() {
                    visit(i as usize);
                }
            } else {
                for j in j_in..j_out {
                    let (px, py) = position(j);
                    visit(py as usize * w + px as usize);
                }
            }
            flush(&mut m, &mut total, &mut moment);
            acc
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if runs == 0 {
        (0.0, 0)
    } else {
        ((sum / runs as f64).clamp(-1.0, 1.0), runs)
    }
}

/// Calibration points (mean run offset, beta): the mean offset measured on Lambertian spheres
/// (orthographic, 3x3 supersampled, sRGB-encoded, ambient 0 and 0.05, Otsu stencil, default
/// sigma, 480x360) lit from phi = 0, 10, ..., 90 degrees off the view axis, against sin phi.
/// Measured once with the sphere renderer of `tests/analysis_support` (480x360, theta 30);
/// `tests/suite/analysis/direction.rs` renders other spheres (sizes, azimuths, albedos) and checks
/// beta against sin phi. The offset grows almost linearly, about 0.13 per unit of sin phi.
pub(crate) const BETA_CALIBRATION: [(f64, f64); 10] = [
    (0.0, 0.0),
    (0.0206, 0.1736),
    (0.0438, 0.3420),
    (0.0652, 0.5),
    (0.0835, 0.6428),
    (0.0991, 0.7660),
    (0.1110, 0.8660),
    (0.1215, 0.9397),
    (0.1292, 0.9848),
    (0.1359, 1.0),
];

/// Maps the mean run offset to beta: odd, monotone, piecewise linear through
/// [`BETA_CALIBRATION`], 1 beyond its last point.
pub(crate) fn calibrate_beta(raw: f64) -> f64 {
    if !raw.is_finite() {
        return 0.0;
    }
    let a = raw.abs();
    let mut b = 1.0;
    for w in BETA_CALIBRATION.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if a <= x1 {
            b = y0 + (y1 - y0) * (a - x0) / (x1 - x0);
            break;
        }
    }
    (b * raw.signum()).clamp(-1.0, 1.0)
}

/// Runs the whole direction stage.
pub(crate) fn analyse(y: &[f32], fg: &[bool], w: usize, h: usize) -> DirectionDetails {
    let (theta, confidence, windows) = theta(y, fg, w, h);
    let (raw, runs) = if windows > 0 {
        beta_raw(y, fg, w, h, theta)
    } else {
        (0.0, 0)
    };
    DirectionDetails {
        theta,
        beta: calibrate_beta(raw),
        beta_raw: raw,
        confidence,
        windows,
        runs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize, gx: f32, gy_up: f32) -> Vec<f32> {
        let mut v = Vec::with_capacity(w * h);
        for r in 0..h {
            for c in 0..w {
                let yup = (h - 1 - r) as f32;
                v.push(
                    0.5 + 0.5 * (gx * (c as f32 - w as f32 / 2.0) + gy_up * (yup - h as f32 / 2.0)),
                );
            }
        }
        v
    }

    #[test]
    fn linear_ramps_point_up_the_slope() {
        let (w, h) = (40, 30);
        let fg = vec![true; w * h];
        for (gx, gy, want) in [
            (0.01f32, 0.0f32, 0.0),
            (0.0, 0.01, 90.0),
            (-0.01, 0.0, 180.0),
            (0.0, -0.01, 270.0),
            (0.005, 0.005, 45.0),
            (-0.004, 0.007, 180.0 - (7.0f64 / 4.0).atan().to_degrees()),
        ] {
            let (t, c, n) = theta(&ramp(w, h, gx, gy), &fg, w, h);
            let err = crate::common::geometry::angular_distance_deg(t, want);
            assert!(err < 0.5, "{gx} {gy}: {t} vs {want}");
            assert!(c > 0.99);
            assert_eq!(n, 38 * 28);
        }
    }

    #[test]
    fn flat_image_has_no_direction() {
        let (w, h) = (20, 20);
        let (t, c, n) = theta(&vec![0.5; w * h], &vec![true; w * h], w, h);
        assert_eq!((t, c, n), (0.0, 0.0, 0));
        // Background everywhere: nothing counts.
        let (_, c, n) = theta(&ramp(w, h, 0.01, 0.0), &vec![false; w * h], w, h);
        assert_eq!((c, n), (0.0, 0));
    }

    #[test]
    fn beta_raw_sign_follows_intensity_centre() {
        let (w, h) = (60, 20);
        let fg = vec![true; w * h];
        // Brighter to the right: centre lies towards theta = 0, away from theta = 180.
        let img = ramp(w, h, 0.01, 0.0);
        let (b0, n0) = beta_raw(&img, &fg, w, h, 0.0);
        let (b180, _) = beta_raw(&img, &fg, w, h, 180.0);
        assert!(b0 > 0.05 && n0 == h, "{b0} {n0}");
        assert!((b0 + b180).abs() < 1e-9);
        // Uniform: centre in the middle.
        let (bu, _) = beta_raw(&vec![0.5; w * h], &fg, w, h, 30.0);
        assert!(bu.abs() < 0.02, "{bu}");
        // Runs shorter than MIN_RUN do not count.
        let mut short = vec![false; w * h];
        for r in 0..h {
            for c in 0..MIN_RUN - 1 {
                short[r * w + c] = true;
            }
        }
        assert_eq!(beta_raw(&img, &short, w, h, 0.0).1, 0);
    }

    /// Straightforward reference: every step of every line over the rotated bounding box.
    fn beta_raw_naive(y: &[f32], fg: &[bool], w: usize, h: usize, theta_deg: f64) -> (f64, usize) {
        let t = theta_deg.to_radians();
        let d = (t.cos(), -t.sin());
        let nrm = (t.sin(), t.cos());
        let c = [
            (0.0, 0.0),
            (w as f64, 0.0),
            (0.0, h as f64),
            (w as f64, h as f64),
        ];
        let s0 = c
            .iter()
            .map(|p| p.0 * d.0 + p.1 * d.1)
            .fold(f64::MAX, f64::min);
        let s1 = c
            .iter()
            .map(|p| p.0 * d.0 + p.1 * d.1)
            .fold(f64::MIN, f64::max);
        let t0 = c
            .iter()
            .map(|p| p.0 * nrm.0 + p.1 * nrm.1)
            .fold(f64::MAX, f64::min);
        let t1 = c
            .iter()
            .map(|p| p.0 * nrm.0 + p.1 * nrm.1)
            .fold(f64::MIN, f64::max);
        let (mut sum, mut n) = (0.0, 0);
        for k in 0..(t1 - t0).ceil() as usize {
            let tt = t0 + 0.5 + k as f64;
            let mut run: Vec<f64> = Vec::new();
            let mut close = |run: &mut Vec<f64>| {
                let tot: f64 = run.iter().sum();
                if run.len() >= MIN_RUN && tot > 0.0 {
                    let com = run
                        .iter()
                        .enumerate()
                        .map(|(j, v)| j as f64 * v)
                        .sum::<f64>()
                        / tot;
                    let half = (run.len() - 1) as f64 / 2.0;
                    sum += ((com - half) / half).clamp(-1.0, 1.0);
                    n += 1;
                }
                run.clear();
            };
            for j in 0..(s1 - s0).ceil() as usize {
                let ss = s0 + 0.5 + j as f64;
                let (px, py) = (ss * d.0 + tt * nrm.0, ss * d.1 + tt * nrm.1);
                if px >= 0.0 && py >= 0.0 && px < w as f64 && py < h as f64 {
                    let i = py as usize * w + px as usize;
                    if fg[i] {
                        run.push((y[i] as f64).clamp(0.0, 1.0));
                        continue;
                    }
                }
                close(&mut run);
            }
            close(&mut run);
        }
        (if n > 0 { sum / n as f64 } else { 0.0 }, n)
    }

    #[test]
    fn clipped_lines_match_the_naive_scan() {
        let (w, h) = (53, 31);
        let mut rng = crate::testing::Rng(12345);
        let y: Vec<f32> = (0..w * h).map(|_| rng.unit() as f32).collect();
        // Blobs of foreground so that long runs exist.
        let fg: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, r) = ((i % w) as f64, (i / w) as f64);
                ((x / 7.0).sin() + (r / 5.0).cos()) > -0.3
            })
            .collect();
        for theta in [0.0, 17.0, 45.0, 90.0, 133.3, 180.0, 246.0, 270.0, 359.0] {
            let (a, na) = beta_raw(&y, &fg, w, h, theta);
            let (b, nb) = beta_raw_naive(&y, &fg, w, h, theta);
            assert_eq!(na, nb, "theta {theta}");
            assert!((a - b).abs() < 1e-9, "theta {theta}: {a} vs {b}");
            assert!(na > 0);
            // The path for images too large for u32 pixel indices gives the same.
            assert_eq!(beta_raw_indexed(&y, &fg, w, h, theta, 0), (a, na));
        }
    }

    #[test]
    fn calibration_is_odd_monotone_and_bounded() {
        assert_eq!(calibrate_beta(0.0), 0.0);
        assert_eq!(calibrate_beta(f64::NAN), 0.0);
        assert_eq!(calibrate_beta(0.5), 1.0);
        assert_eq!(calibrate_beta(-0.5), -1.0);
        assert!((calibrate_beta(0.0652) - 0.5).abs() < 1e-12);
        let mut prev = -1.0;
        for i in -200..=200 {
            let r = i as f64 / 1000.0;
            let b = calibrate_beta(r);
            assert!(b >= prev - 1e-12, "{r}");
            assert!((b + calibrate_beta(-r)).abs() < 1e-12);
            prev = b;
        }
    }

    #[test]
    fn angle_is_counter_clockwise_from_right() {
        assert_eq!(angle_degrees(1.0, 0.0), 0.0);
        assert!((angle_degrees(0.0, 1.0) - 90.0).abs() < 1e-12);
        assert!((angle_degrees(-1.0, -1.0) - 225.0).abs() < 1e-12);
        assert!(
            (angle_degrees(1.0, -1e-18) - 0.0).abs() < 1e-9 || angle_degrees(1.0, -1e-18) > 359.9
        );
    }
}
