//! The light track: segments, smoothing, setup hysteresis, spline resampling, `DeltaTime`.
//!
//! - **Segments.** Segment 0 starts at the first analysed frame; every hard cut starts the next
//!   one. The frame at a cut is always analysed, so each segment begins at its cut. Nothing
//!   below (smoothing, hysteresis, splines) looks across a segment boundary.
//! - **Smoothing** (on by default): a Gaussian in presentation time with standard deviation
//!   `smoothing_sigma` seconds, cut off at 3 sigma, restricted to the segment. Theta is
//!   averaged as a direction (the weighted mean of unit vectors, weighted also by each frame's
//!   confidence, so frames without a dominant light count little); beta and entropy
//!   arithmetically. When smoothing changes a frame's values its per-frame values are kept
//!   in `raw`.
//! - **Setup hysteresis**: see [`setup_with_hysteresis`]; it restarts at every cut.
//! - **Resampling** (`fps`): per segment, at the global grid `k / fps` seconds plus the
//!   segment's first key. Theta is unwrapped first (each step taken the short way round, so
//!   350 -> 10 goes through 0), then theta, beta and entropy are Catmull-Rom splines through
//!   the keys (`splines` crate). Catmull-Rom needs a key on each side of a segment: the end
//!   segments get one phantom key each, mirrored linearly (`2 v0 - v1` one interval before the
//!   first key, likewise after the last), so they are interpolated too; a segment with two
//!   keys is thus linear, with one key constant. Grid times after a segment's last key hold
//!   its values (no extrapolation). Beta is clamped to [-1, 1] and entropy to [0, 1] after
//!   interpolation. A grid time that falls on a key (within 1 microsecond) is that key; all
//!   other samples are marked `interpolated` and take their other fields (stencil, colour,
//!   setup, confidence, frame) from the key at or before them.
//! - **DeltaTime**: the seconds until the next analysis. For the last analysis of a segment
//!   that is the time until the segment ends: the cut (where the next segment's first
//!   analysis is), or for the last segment the end of the analysed range (the end of the last
//!   frame in range, or `end`). The `DeltaTime` values therefore add up to the analysed span.

use splines::{Interpolation, Key as SplineKey, Spline};

use super::sampler::TIME_EPSILON;
use super::{FrameAnalyser, VideoOptions};
use crate::protocol::{Analysis, RawValues, Setup, Timing};

/// Default standard deviation of the smoothing window, seconds (about 3 frames at 25 fps).
pub const DEFAULT_SMOOTHING_SIGMA: f64 = 0.12;
/// Entropy above which the selector switches from ThreePoint to CrossKeys.
pub const CROSS_KEYS_ABOVE: f64 = 0.65;
/// Entropy at or below which the selector switches from CrossKeys back to ThreePoint.
pub const THREE_POINT_AT_OR_BELOW: f64 = 0.6;
/// Key/fill ratio used when hysteresis has to make up a ThreePoint setup (SAIL's 2:1).
pub const DEFAULT_KEY_FILL_RATIO: f64 = 2.0;

/// One analysed frame before the track is built.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    pub time: f64,
    pub frame: u64,
    pub segment: u32,
    pub analysis: Analysis,
}

/// E-Lumination's selector with hysteresis around the unspecified band (0.6, 0.65].
///
/// From ThreePoint the setup becomes CrossKeys only when `entropy > 0.65`; from CrossKeys it
/// returns to ThreePoint only when `entropy <= 0.6`. With no previous setup the band keeps the
/// still analyser's own choice. A ThreePoint setup keeps the analyser's key/fill ratio when
/// it has one, else the previous frame's, else [`DEFAULT_KEY_FILL_RATIO`].
pub fn setup_with_hysteresis(entropy: f64, previous: Option<&Setup>, per_frame: &Setup) -> Setup {
    let three_point = |fallback: f64| match per_frame {
        Setup::ThreePoint { .. } => *per_frame,
        Setup::CrossKeys => Setup::ThreePoint {
            key_fill_ratio: fallback,
        },
    };
    match previous {
        None if entropy > CROSS_KEYS_ABOVE => Setup::CrossKeys,
        None if entropy <= THREE_POINT_AT_OR_BELOW => three_point(DEFAULT_KEY_FILL_RATIO),
        None => *per_frame,
        Some(Setup::ThreePoint { key_fill_ratio }) => {
            if entropy > CROSS_KEYS_ABOVE {
                Setup::CrossKeys
            } else {
                three_point(*key_fill_ratio)
            }
        }
        Some(Setup::CrossKeys) => {
            if entropy <= THREE_POINT_AT_OR_BELOW {
                three_point(DEFAULT_KEY_FILL_RATIO)
            } else {
                Setup::CrossKeys
            }
        }
    }
}

/// Builds the track from the analysed frames (in time order).
///
/// `range_end` is the end of the analysed range in seconds (for the last `DeltaTime`).
pub fn build(
    keys: Vec<Key>,
    opts: &VideoOptions,
    range_end: f64,
    analyser: &dyn FrameAnalyser,
) -> Vec<Analysis> {
    let mut segments: Vec<Vec<Analysis>> = Vec::new();
    let mut current: Option<u32> = None;
    for key in keys {
        let mut analysis = key.analysis;
        analysis.timing = Some(Timing {
            time: key.time,
            delta_time: 0.0,
            frame: key.frame,
            interpolated: false,
            segment: key.segment,
        });
        analysis.raw = None;
        if current != Some(key.segment) || segments.is_empty() {
            segments.push(Vec::new());
            current = Some(key.segment);
        }
        if let Some(last) = segments.last_mut() {
            last.push(analysis);
        }
    }
    let starts: Vec<f64> = segments
        .iter()
        .map(|s| s.first().map_or(range_end, time_of))
        .collect();
    let mut out = Vec::new();
    for (k, mut segment) in segments.into_iter().enumerate() {
        if opts.smoothing {
            smooth(&mut segment, opts.smoothing_sigma);
        }
        let mut previous: Option<Setup> = None;
        for a in segment.iter_mut() {
            a.setup = analyser.select_setup(a.entropy, previous.as_ref(), &a.setup);
            previous = Some(a.setup);
        }
        match opts.fps {
            Some(fps) => {
                let end = starts.get(k + 1).copied().unwrap_or(range_end);
                out.extend(resample(&segment, fps, end));
            }
            None => out.extend(segment),
        }
    }
    set_delta_times(&mut out, range_end);
    out
}

fn time_of(a: &Analysis) -> f64 {
    a.timing.map_or(0.0, |t| t.time)
}

/// Fills `delta_time`: time to the next analysis, and for the last one to `range_end`.
pub fn set_delta_times(track: &mut [Analysis], range_end: f64) {
    let times: Vec<f64> = track.iter().map(time_of).collect();
    for (i, a) in track.iter_mut().enumerate() {
        let next = times.get(i + 1).copied().unwrap_or(range_end);
        if let Some(t) = a.timing.as_mut() {
            t.delta_time = (next - t.time).max(0.0);
        }
    }
}

/// Gaussian temporal smoothing of theta (circular), beta and entropy within one segment.
pub fn smooth(segment: &mut [Analysis], sigma: f64) {
    let raw: Vec<(f64, RawValues, f64)> = segment
        .iter()
        .map(|a| {
            (
                time_of(a),
                RawValues {
                    theta: a.direction.theta,
                    beta: a.direction.beta,
                    entropy: a.entropy,
                },
                a.direction.confidence,
            )
        })
        .collect();
    let reach = 3.0 * sigma;
    let mut lo = 0usize;
    for (i, a) in segment.iter_mut().enumerate() {
        let t = raw[i].0;
        while raw[lo].0 < t - reach {
            lo += 1;
        }
        let (mut cx, mut cy, mut wsum, mut beta, mut entropy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (tj, r, confidence) in raw[lo..].iter().take_while(|(tj, _, _)| *tj <= t + reach) {
            let w = (-0.5 * ((tj - t) / sigma).powi(2)).exp();
            let wd = w * confidence.max(1e-3);
            let rad = r.theta.to_radians();
            cx += wd * rad.cos();
            cy += wd * rad.sin();
            wsum += w;
            beta += w * r.beta;
            entropy += w * r.entropy;
        }
        if wsum <= 0.0 {
            continue;
        }
        let theta = if cx.hypot(cy) > 1e-12 {
            cy.atan2(cx).to_degrees().rem_euclid(360.0)
        } else {
            raw[i].1.theta
        };
        let theta = if theta >= 360.0 { 0.0 } else { theta };
        let smoothed = RawValues {
            theta,
            beta: (beta / wsum).clamp(-1.0, 1.0),
            entropy: (entropy / wsum).clamp(0.0, 1.0),
        };
        let r = raw[i].1;
        let changed = angle_diff(smoothed.theta, r.theta).abs() > 1e-9
            || (smoothed.beta - r.beta).abs() > 1e-12
            || (smoothed.entropy - r.entropy).abs() > 1e-12;
        if changed {
            a.direction.theta = smoothed.theta;
            a.direction.beta = smoothed.beta;
            a.entropy = smoothed.entropy;
            a.raw = Some(r);
        }
    }
}

/// `b - a` taken the short way round, in (-180, 180] degrees.
pub fn angle_diff(b: f64, a: f64) -> f64 {
    let d = (b - a).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// Unwraps a sequence of angles in degrees: each step is taken the short way round.
pub fn unwrap_degrees(angles: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(angles.len());
    for &a in angles {
        let next = match out.last() {
            Some(&prev) => prev + angle_diff(a, prev),
            None => a,
        };
        out.push(next);
    }
    out
}

/// A Catmull-Rom curve through `(t, v)` keys with mirrored phantom end keys.
pub struct Curve {
    times: Vec<f64>,
    values: Vec<f64>,
    spline: Spline<f64, f64>,
}

impl Curve {
    /// `times` strictly increasing, same length as `values`, at least one key.
    pub fn new(times: &[f64], values: &[f64]) -> Curve {
        let n = times.len().min(values.len());
        let mut keys = Vec::with_capacity(n + 2);
        if n >= 2 {
            let (t0, t1, v0, v1) = (times[0], times[1], values[0], values[1]);
            keys.push(SplineKey::new(t0 - (t1 - t0), 2.0 * v0 - v1, Interpolation::CatmullRom));
        }
        for i in 0..n {
            keys.push(SplineKey::new(times[i], values[i], Interpolation::CatmullRom));
        }
        if n >= 2 {
            let (ta, tb, va, vb) = (times[n - 2], times[n - 1], values[n - 2], values[n - 1]);
            keys.push(SplineKey::new(tb + (tb - ta), 2.0 * vb - va, Interpolation::CatmullRom));
        }
        Curve {
            times: times[..n].to_vec(),
            values: values[..n].to_vec(),
            spline: Spline::from_vec(keys),
        }
    }

    /// The value at `t`: the first/last key's value outside the keys, the spline inside.
    pub fn at(&self, t: f64) -> f64 {
        let (Some(&first_t), Some(&last_t)) = (self.times.first(), self.times.last()) else {
            return 0.0;
        };
        let first_v = self.values.first().copied().unwrap_or(0.0);
        let last_v = self.values.last().copied().unwrap_or(first_v);
        if t <= first_t {
            return first_v;
        }
        if t >= last_t {
            return last_v;
        }
        if let Some(v) = self.spline.sample(t) {
            return v;
        }
        // Not reached with the phantom keys; linear between the surrounding keys otherwise.
        let i = self.times.partition_point(|&k| k <= t).saturating_sub(1);
        match (self.times.get(i), self.times.get(i + 1), self.values.get(i), self.values.get(i + 1)) {
            (Some(&ta), Some(&tb), Some(&va), Some(&vb)) if tb > ta => {
                va + (vb - va) * (t - ta) / (tb - ta)
            }
            _ => last_v,
        }
    }
}

/// Resamples one segment at the grid `k / fps` (plus the segment's first key time) for
/// times before `end` (the next segment's start or the end of the range), holding the last
/// key's values after it.
pub fn resample(segment: &[Analysis], fps: f64, end: f64) -> Vec<Analysis> {
    let Some(first) = segment.first() else {
        return Vec::new();
    };
    let times: Vec<f64> = segment.iter().map(time_of).collect();
    let thetas: Vec<f64> = segment.iter().map(|a| a.direction.theta).collect();
    let theta = Curve::new(&times, &unwrap_degrees(&thetas));
    let beta = Curve::new(
        &times,
        &segment.iter().map(|a| a.direction.beta).collect::<Vec<_>>(),
    );
    let entropy = Curve::new(&times, &segment.iter().map(|a| a.entropy).collect::<Vec<_>>());
    let start = time_of(first);
    let mut grid = vec![start];
    let mut k = (start * fps - TIME_EPSILON).floor() as i64 + 1;
    loop {
        let t = k as f64 / fps;
        if t >= end - TIME_EPSILON {
            break;
        }
        if t > start + TIME_EPSILON {
            grid.push(t);
        }
        k += 1;
    }
    let mut out = Vec::with_capacity(grid.len());
    for t in grid {
        let i = times.partition_point(|&k| k <= t + TIME_EPSILON).saturating_sub(1);
        let Some(base) = segment.get(i) else { continue };
        if (times[i] - t).abs() <= TIME_EPSILON {
            out.push(base.clone());
            continue;
        }
        let mut a = base.clone();
        a.direction.theta = theta.at(t).rem_euclid(360.0);
        if a.direction.theta >= 360.0 {
            a.direction.theta = 0.0;
        }
        a.direction.beta = beta.at(t).clamp(-1.0, 1.0);
        a.entropy = entropy.at(t).clamp(0.0, 1.0);
        a.raw = None;
        if let Some(timing) = a.timing.as_mut() {
            timing.time = t;
            timing.interpolated = true;
        }
        out.push(a);
    }
    out
}
