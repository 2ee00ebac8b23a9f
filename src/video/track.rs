//! The light track: segments, smoothing, setup hysteresis, spline resampling, `DeltaTime`.
//!
//! - **Segments.** Segment 0 starts at the first analysed frame; every hard cut starts the next
//!   one. The frame at a cut is always analysed, so each segment begins at its cut. Nothing
//!   below (smoothing, hysteresis, splines) looks across a segment boundary.
//! - **Smoothing** (on by default): a local linear fit with Gaussian weights in presentation
//!   time (standard deviation `smoothing_sigma` seconds, cut off at 3 sigma), restricted to the
//!   segment; see [`smooth`]. Theta is fitted circularly and weighted by each frame's
//!   confidence, so frames without a dominant light count little. When smoothing changes a
//!   frame's values its per-frame values are kept in `raw`.
//! - **Setup hysteresis**: [`select_setups`], the still selector
//!   ([`crate::analysis::setup::select`]) given the previous frame's setup, which it holds
//!   inside the band (0.6, 0.65]; it restarts at every cut.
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
use super::VideoOptions;
use crate::common::geometry::{angle_difference_deg, wrap_degrees};
use crate::protocol::{Analysis, RawValues, Setup, SubjectLight, Timing};

/// Re-exported for the callers that unwrap a track's theta (see [`crate::common::geometry`]).
pub(crate) use crate::common::geometry::unwrap_degrees;

/// Default standard deviation of the smoothing window, seconds (about 3 frames at 25 fps).
pub(crate) const DEFAULT_SMOOTHING_SIGMA: f64 = 0.12;
/// One analysed frame before the track is built.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Key {
    pub time: f64,
    pub frame: u64,
    pub segment: u32,
    pub analysis: Analysis,
}

/// Builds the track from the analysed frames (in time order).
///
/// `range_end` is the end of the analysed range in seconds (for the last `DeltaTime`).
pub(crate) fn build(keys: Vec<Key>, opts: &VideoOptions, range_end: f64) -> Vec<Analysis> {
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
        select_setups(&mut segment);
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

/// The setup of every frame of one segment, from its (smoothed) entropy and the setup of the
/// frame before: [`analysis::setup::select`](crate::analysis::setup::select), which holds the
/// previous setup inside the band (0.6, 0.65]. The first frame has no history (a cut starts
/// afresh) and is chosen like a still.
pub(crate) fn select_setups(segment: &mut [Analysis]) {
    let mut previous: Option<Setup> = None;
    for a in segment.iter_mut() {
        a.setup = crate::analysis::setup::select(a.entropy, previous.as_ref());
        previous = Some(a.setup);
    }
}

fn time_of(a: &Analysis) -> f64 {
    a.timing.map_or(0.0, |t| t.time)
}

/// Fills `delta_time`: time to the next analysis, and for the last one to `range_end`.
pub(crate) fn set_delta_times(track: &mut [Analysis], range_end: f64) {
    let times: Vec<f64> = track.iter().map(time_of).collect();
    for (i, a) in track.iter_mut().enumerate() {
        let next = times.get(i + 1).copied().unwrap_or(range_end);
        if let Some(t) = a.timing.as_mut() {
            t.delta_time = (next - t.time).max(0.0);
        }
    }
}

/// Weighted sums for a local linear fit `y = a + b x`; [`LocalFit::value_at_zero`] is `a`.
#[derive(Default)]
struct LocalFit {
    s0: f64,
    s1: f64,
    s2: f64,
    t0: f64,
    t1: f64,
}

impl LocalFit {
    fn add(&mut self, w: f64, x: f64, y: f64) {
        self.s0 += w;
        self.s1 += w * x;
        self.s2 += w * x * x;
        self.t0 += w * y;
        self.t1 += w * x * y;
    }

    /// The fitted value at `x = 0`; the weighted mean when the slope is undetermined.
    fn value_at_zero(&self) -> Option<f64> {
        if self.s0 <= 0.0 {
            return None;
        }
        let det = self.s0 * self.s2 - self.s1 * self.s1;
        if det > 1e-9 * self.s0 * self.s2.max(1e-300) && det > 0.0 {
            Some((self.s2 * self.t0 - self.s1 * self.t1) / det)
        } else {
            Some(self.t0 / self.s0)
        }
    }
}

/// Temporal smoothing of theta (circular), beta and entropy within one segment.
///
/// Each frame's value is replaced by a local linear fit (Gaussian weights in time, standard
/// deviation `sigma` seconds, cut off at 3 sigma) evaluated at the frame's time. Unlike a
/// moving average, the fit follows a steady change (a light turning at a constant rate) without
/// lag, also at the ends of a segment, while it averages out frame-to-frame jitter. Theta is
/// fitted on its differences from the frame's own theta taken the short way round (so the
/// 360/0 seam does not matter), weighted also by each frame's confidence.
pub(crate) fn smooth(segment: &mut [Analysis], sigma: f64) {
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
        let (t, r, _) = raw[i];
        while raw[lo].0 < t - reach {
            lo += 1;
        }
        let (mut theta_fit, mut beta_fit, mut entropy_fit) = (
            LocalFit::default(),
            LocalFit::default(),
            LocalFit::default(),
        );
        for (tj, rj, confidence) in raw[lo..].iter().take_while(|(tj, _, _)| *tj <= t + reach) {
            let x = tj - t;
            let w = (-0.5 * (x / sigma).powi(2)).exp();
            theta_fit.add(
                w * confidence.clamp(1e-3, 1.0),
                x,
                angle_difference_deg(rj.theta, r.theta),
            );
            beta_fit.add(w, x, rj.beta);
            entropy_fit.add(w, x, rj.entropy);
        }
        let (Some(dtheta), Some(beta), Some(entropy)) = (
            theta_fit.value_at_zero(),
            beta_fit.value_at_zero(),
            entropy_fit.value_at_zero(),
        ) else {
            continue;
        };
        let smoothed = RawValues {
            theta: wrap_degrees(r.theta + dtheta),
            beta: beta.clamp(-1.0, 1.0),
            entropy: entropy.clamp(0.0, 1.0),
        };
        let changed = angle_difference_deg(smoothed.theta, r.theta).abs() > 1e-9
            || (smoothed.beta - r.beta).abs() > 1e-12
            || (smoothed.entropy - r.entropy).abs() > 1e-12;
        if changed {
            a.direction.theta = smoothed.theta;
            a.direction.beta = smoothed.beta;
            a.entropy = smoothed.entropy;
            a.raw = Some(r);
        }
    }
    smooth_light(segment, sigma);
}

/// The smoothed and interpolated quantities of a [`SubjectLight`]: the direction's three
/// components, log2 of the ratio, both levels, the hardness and the colour's three channels.
fn light_features(l: &SubjectLight) -> [f64; 10] {
    [
        l.direction[0],
        l.direction[1],
        l.direction[2],
        l.key_fill_ratio.max(1.0).log2(),
        l.key_level_ev,
        l.frame_level_ev,
        l.hardness,
        l.rgb[0],
        l.rgb[1],
        l.rgb[2],
    ]
}

/// `base` with the features `f` put back: the direction renormalised, the colour scaled to a
/// largest channel of 1 and its kelvin and tint recomputed.
fn with_light_features(base: &SubjectLight, f: [f64; 10]) -> SubjectLight {
    let mut l = *base;
    let len = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    if len > 1e-9 {
        l.direction = [f[0] / len, f[1] / len, f[2] / len];
    }
    l.key_fill_ratio = f[3].exp2().max(1.0);
    l.key_level_ev = f[4];
    l.frame_level_ev = f[5];
    l.hardness = f[6].clamp(0.0, 1.0);
    let rgb = [f[7].max(0.0), f[8].max(0.0), f[9].max(0.0)];
    let m = rgb.iter().cloned().fold(0.0, f64::max);
    if m > 1e-12 {
        l.rgb = rgb.map(|c| c / m);
        if let Some((k, t)) = crate::common::kelvin::rgb_to_cct(l.rgb) {
            l.kelvin = k;
            l.tint = t;
        }
    }
    l
}

/// Temporal smoothing of the light read on the subject within one segment, as [`smooth`]
/// does theta: a local linear fit per feature, Gaussian weights in time, weighted also by each
/// frame's direction confidence. Frames without a reading are left alone.
fn smooth_light(segment: &mut [Analysis], sigma: f64) {
    let keys: Vec<(f64, [f64; 10], f64)> = segment
        .iter()
        .filter_map(|a| {
            a.light
                .as_ref()
                .map(|l| (time_of(a), light_features(l), l.confidence.direction))
        })
        .collect();
    if keys.len() < 2 {
        return;
    }
    let reach = 3.0 * sigma;
    for a in segment.iter_mut() {
        let Some(base) = a.light else { continue };
        let t = time_of(a);
        let mut fits: [LocalFit; 10] = Default::default();
        for (tj, fj, confidence) in keys.iter().filter(|k| (k.0 - t).abs() <= reach) {
            let x = tj - t;
            let w = (-0.5 * (x / sigma).powi(2)).exp() * confidence.clamp(1e-3, 1.0);
            for (fit, v) in fits.iter_mut().zip(fj) {
                fit.add(w, x, *v);
            }
        }
        let mut f = light_features(&base);
        for (v, fit) in f.iter_mut().zip(&fits) {
            if let Some(s) = fit.value_at_zero() {
                *v = s;
            }
        }
        a.light = Some(with_light_features(&base, f));
    }
}

/// A Catmull-Rom curve through `(t, v)` keys with mirrored phantom end keys.
pub(crate) struct Curve {
    times: Vec<f64>,
    values: Vec<f64>,
    spline: Spline<f64, f64>,
}

impl Curve {
    /// `times` strictly increasing, same length as `values`, at least one key.
    pub(crate) fn new(times: &[f64], values: &[f64]) -> Curve {
        let n = times.len().min(values.len());
        let mut keys = Vec::with_capacity(n + 2);
        if n >= 2 {
            let (t0, t1, v0, v1) = (times[0], times[1], values[0], values[1]);
            keys.push(SplineKey::new(
                t0 - (t1 - t0),
                2.0 * v0 - v1,
                Interpolation::CatmullRom,
            ));
        }
        for i in 0..n {
            keys.push(SplineKey::new(
                times[i],
                values[i],
                Interpolation::CatmullRom,
            ));
        }
        if n >= 2 {
            let (ta, tb, va, vb) = (times[n - 2], times[n - 1], values[n - 2], values[n - 1]);
            keys.push(SplineKey::new(
                tb + (tb - ta),
                2.0 * vb - va,
                Interpolation::CatmullRom,
            ));
        }
        Curve {
            times: times[..n].to_vec(),
            values: values[..n].to_vec(),
            spline: Spline::from_vec(keys),
        }
    }

    /// The value at `t`: the first/last key's value outside the keys, the spline inside.
    pub(crate) fn at(&self, t: f64) -> f64 {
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
        match (
            self.times.get(i),
            self.times.get(i + 1),
            self.values.get(i),
            self.values.get(i + 1),
        ) {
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
pub(crate) fn resample(segment: &[Analysis], fps: f64, end: f64) -> Vec<Analysis> {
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
    let entropy = Curve::new(
        &times,
        &segment.iter().map(|a| a.entropy).collect::<Vec<_>>(),
    );
    // The light's features, when every key of the segment has a reading.
    let light_curves: Option<Vec<Curve>> = segment
        .iter()
        .map(|a| a.light.as_ref().map(light_features))
        .collect::<Option<Vec<_>>>()
        .map(|features| {
            (0..10)
                .map(|k| Curve::new(&times, &features.iter().map(|f| f[k]).collect::<Vec<_>>()))
                .collect()
        });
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
        let i = times
            .partition_point(|&k| k <= t + TIME_EPSILON)
            .saturating_sub(1);
        let Some(base) = segment.get(i) else { continue };
        if (times[i] - t).abs() <= TIME_EPSILON {
            out.push(base.clone());
            continue;
        }
        let mut a = base.clone();
        a.direction.theta = wrap_degrees(theta.at(t));
        a.direction.beta = beta.at(t).clamp(-1.0, 1.0);
        a.entropy = entropy.at(t).clamp(0.0, 1.0);
        if let (Some(curves), Some(l)) = (&light_curves, a.light) {
            let mut f = [0.0; 10];
            for (v, c) in f.iter_mut().zip(curves) {
                *v = c.at(t);
            }
            a.light = Some(with_light_features(&l, f));
        }
        a.raw = None;
        if let Some(timing) = a.timing.as_mut() {
            timing.time = t;
            timing.interpolated = true;
        }
        out.push(a);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Colour, Direction, StencilInfo, ThresholdMethod};

    fn analysis(time: f64, segment: u32, theta: f64, beta: f64, entropy: f64) -> Analysis {
        Analysis {
            source: "clip".into(),
            width: 4,
            height: 3,
            timing: Some(Timing {
                time,
                delta_time: 0.0,
                frame: (time * 10.0).round() as u64,
                interpolated: false,
                segment,
            }),
            direction: Direction {
                theta,
                beta,
                confidence: 1.0,
                dominant: true,
            },
            entropy,
            stencil: StencilInfo {
                threshold: 10,
                foreground: 0.5,
                method: ThresholdMethod::Otsu,
            },
            colour: Colour {
                average: None,
                chromatic: 0.0,
                hues: Vec::new(),
            },
            setup: Setup::ThreePoint {
                key_fill_ratio: 2.5,
            },
            raw: None,
            light: None,
        }
    }

    fn key(time: f64, segment: u32, theta: f64) -> Key {
        Key {
            time,
            frame: (time * 10.0).round() as u64,
            segment,
            analysis: analysis(time, segment, theta, 0.5, 0.4),
        }
    }

    #[test]
    fn smoothing_removes_jitter_keeps_ramps_and_the_raw_values() {
        // Theta turns 4 degrees per frame through the seam, with +-6 degrees of alternating
        // jitter; beta is constant with jitter.
        let mut seg: Vec<Analysis> = (0..40)
            .map(|i| {
                let jitter = if i % 2 == 0 { 6.0 } else { -6.0 };
                let theta = (300.0 + 4.0 * i as f64 + jitter).rem_euclid(360.0);
                analysis(i as f64 * 0.04, 0, theta, 0.5 + jitter / 60.0, 0.3)
            })
            .collect();
        smooth(&mut seg, 0.12);
        for (i, a) in seg.iter().enumerate() {
            let truth = (300.0 + 4.0 * i as f64).rem_euclid(360.0);
            let err = angle_difference_deg(a.direction.theta, truth).abs();
            assert!(err < 2.0, "frame {i}: {} vs {truth}", a.direction.theta);
            assert!(
                (a.direction.beta - 0.5).abs() < 0.04,
                "{i}: {}",
                a.direction.beta
            );
            assert!((0.0..360.0).contains(&a.direction.theta));
            let raw = a.raw.expect("values changed");
            assert!(angle_difference_deg(raw.theta, truth).abs() > 5.9);
        }
    }

    #[test]
    fn a_steady_track_is_left_alone_without_raw_values() {
        let mut seg: Vec<Analysis> = (0..10)
            .map(|i| analysis(i as f64 * 0.1, 0, 45.0, 0.2, 0.7))
            .collect();
        smooth(&mut seg, 0.2);
        assert!(seg
            .iter()
            .all(|a| a.raw.is_none() && (a.direction.theta - 45.0).abs() < 1e-9));
    }

    #[test]
    fn smoothing_never_crosses_a_cut() {
        let keys: Vec<Key> = (0..20)
            .map(|i| {
                let t = i as f64 * 0.04;
                if i < 10 {
                    key(t, 0, 30.0)
                } else {
                    key(t, 1, 200.0)
                }
            })
            .collect();
        let track = build(keys, &VideoOptions::default(), 0.8);
        assert_eq!(track.len(), 20);
        for (i, a) in track.iter().enumerate() {
            let want = if i < 10 { 30.0 } else { 200.0 };
            assert!(
                (a.direction.theta - want).abs() < 1e-9,
                "{i}: {}",
                a.direction.theta
            );
        }
    }

    #[test]
    fn the_track_holds_the_setup_in_the_band_and_restarts_at_cuts() {
        // Segment 0 enters the band from below, segment 1 from above, segment 2 starts in
        // it (no history: three-point, like a still). Each frame's own setup is wrong on
        // purpose: the track chooses from the entropy alone.
        let entropies: [(u32, f64); 12] = [
            (0, 0.5),
            (0, 0.62),
            (0, 0.64),
            (0, 0.65),
            (1, 0.8),
            (1, 0.64),
            (1, 0.61),
            (1, 0.63),
            (2, 0.63),
            (2, 0.64),
            (2, 0.66),
            (2, 0.61),
        ];
        let keys: Vec<Key> = entropies
            .iter()
            .enumerate()
            .map(|(i, &(segment, entropy))| {
                let mut k = key(i as f64 * 0.1, segment, 90.0);
                k.analysis.entropy = entropy;
                k.analysis.setup = if entropy > 0.63 {
                    Setup::ThreePoint {
                        key_fill_ratio: 9.0,
                    }
                } else {
                    Setup::CrossKeys
                };
                k
            })
            .collect();
        let opts = VideoOptions {
            smoothing: false,
            ..Default::default()
        };
        let track = build(keys, &opts, 1.2);
        let kinds: Vec<bool> = track
            .iter()
            .map(|a| matches!(a.setup, Setup::CrossKeys))
            .collect();
        assert_eq!(
            kinds,
            [false, false, false, false, true, true, true, true, false, false, true, true]
        );
        // Three-point frames take the ratio of their own entropy.
        for a in &track {
            if let Setup::ThreePoint { key_fill_ratio } = a.setup {
                assert!((key_fill_ratio - (5.0 - 4.5 * a.entropy)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn entropy_flicker_in_the_band_does_not_flip_the_setup() {
        let keys: Vec<Key> = (0..30)
            .map(|i| {
                let mut k = key(i as f64 * 0.1, 0, 90.0);
                // 0.55, then flicker between 0.61 and 0.64, then 0.7, then flicker again.
                k.analysis.entropy = match i {
                    0..=4 => 0.55,
                    5..=14 => [0.61, 0.64][i % 2],
                    15..=19 => 0.7,
                    _ => [0.61, 0.64][i % 2],
                };
                k.analysis.setup = if k.analysis.entropy > 0.62 {
                    Setup::CrossKeys
                } else {
                    Setup::ThreePoint {
                        key_fill_ratio: 2.5,
                    }
                };
                k
            })
            .collect();
        let opts = VideoOptions {
            smoothing: false,
            ..Default::default()
        };
        let track = build(keys, &opts, 3.0);
        let kinds: Vec<bool> = track
            .iter()
            .map(|a| matches!(a.setup, Setup::CrossKeys))
            .collect();
        assert!(kinds[..15].iter().all(|c| !c), "{kinds:?}");
        assert!(kinds[15..].iter().all(|c| *c), "{kinds:?}");
    }

    #[test]
    fn resampling_passes_through_the_keys_and_covers_the_end_segments() {
        // Keys every 0.1 s; resample at 50 fps.
        let seg: Vec<Analysis> = (0..6)
            .map(|i| {
                let t = i as f64 * 0.1;
                analysis(t, 0, 20.0 * i as f64, 0.1 * i as f64, 0.2 + 0.05 * i as f64)
            })
            .collect();
        let out = resample(&seg, 50.0, 0.6);
        assert_eq!(out.len(), 30);
        for (k, a) in out.iter().enumerate() {
            let timing = a.timing.expect("timing");
            assert!((timing.time - k as f64 / 50.0).abs() < 1e-9);
            // Linear data: Catmull-Rom with mirrored end keys reproduces it exactly, also in
            // the first and last segments.
            let t = timing.time.min(0.5);
            assert!(
                (a.direction.theta - 200.0 * t).abs() < 1e-6,
                "{k}: {}",
                a.direction.theta
            );
            assert!((a.direction.beta - t).abs() < 1e-6);
            assert!((a.entropy - (0.2 + 0.5 * t)).abs() < 1e-6);
            assert_eq!(timing.interpolated, k % 5 != 0, "{k}");
            assert_eq!(
                timing.frame,
                (timing.time.min(0.5) * 10.0 + 1e-9).floor() as u64
            );
        }
    }

    #[test]
    fn resampled_theta_is_continuous_across_the_seam() {
        let thetas = [330.0, 345.0, 355.0, 5.0, 20.0, 30.0];
        let seg: Vec<Analysis> = thetas
            .iter()
            .enumerate()
            .map(|(i, &th)| analysis(i as f64 * 0.1, 0, th, 0.0, 0.5))
            .collect();
        let out = resample(&seg, 100.0, 0.6);
        let got: Vec<f64> = out.iter().map(|a| a.direction.theta).collect();
        for (i, pair) in got.windows(2).enumerate() {
            assert!(
                angle_difference_deg(pair[1], pair[0]).abs() < 3.0,
                "{i}: {pair:?}"
            );
            assert!(
                angle_difference_deg(pair[1], pair[0]) >= -1e-9,
                "{i}: {pair:?}"
            );
        }
        for (i, &th) in thetas.iter().enumerate() {
            assert!(angle_difference_deg(got[i * 10], th).abs() < 1e-9);
        }
        // Never through 180.
        assert!(got.iter().all(|&t| !(60.0..300.0).contains(&t)), "{got:?}");
    }

    #[test]
    fn resampling_never_crosses_a_cut_and_delta_times_add_up() {
        let keys: Vec<Key> = (0..10)
            .map(|i| {
                let t = i as f64 * 0.1;
                if i < 5 {
                    key(t, 0, 10.0 * i as f64)
                } else {
                    key(t + 0.05, 1, 300.0)
                }
            })
            .collect();
        let opts = VideoOptions {
            fps: Some(20.0),
            smoothing: false,
            ..Default::default()
        };
        let track = build(keys, &opts, 1.1);
        let mut sum = 0.0;
        for a in &track {
            let timing = a.timing.expect("timing");
            sum += timing.delta_time;
            if timing.segment == 0 {
                assert!(timing.time < 0.55 - 1e-9);
                // Segment 0 holds its last key after 0.4 s; nothing leaks in from 300.
                assert!(a.direction.theta <= 40.0 + 1e-9, "{}", a.direction.theta);
            } else {
                assert!(timing.time >= 0.55 - 1e-9);
                assert!((a.direction.theta - 300.0).abs() < 1e-9);
            }
        }
        assert!((sum - 1.1).abs() < 1e-9, "{sum}");
        let first_of_1 = track
            .iter()
            .find(|a| a.timing.map(|t| t.segment) == Some(1))
            .and_then(|a| a.timing)
            .expect("segment 1");
        assert!((first_of_1.time - 0.55).abs() < 1e-9 && !first_of_1.interpolated);
    }

    #[test]
    fn one_and_two_key_curves_are_constant_and_linear() {
        let one = Curve::new(&[1.0], &[5.0]);
        assert_eq!(one.at(0.0), 5.0);
        assert_eq!(one.at(2.0), 5.0);
        let two = Curve::new(&[0.0, 1.0], &[0.0, 10.0]);
        assert!((two.at(0.25) - 2.5).abs() < 1e-9);
        assert_eq!(two.at(1.0), 10.0);
        assert_eq!(two.at(3.0), 10.0);
    }
}
