//! Which decoded frames are analysed.
//!
//! Times are presentation times in seconds, measured from the start of the video stream.
//! The range is half-open: a frame at time `t` is in range when `start <= t < end`.
//!
//! With a step of `S` seconds the sampler keeps a grid anchored at the first frame in range,
//! `t0 + k S`, and analyses for each grid point the first decoded frame at or after it
//! (within [`TIME_EPSILON`]). Grid points that fall between two frames do not accumulate:
//! a long gap in a variable-frame-rate clip yields one sample, and the grid is never shifted
//! by rounding of the frame times.
//!
//! Equivalently, a frame is sampled exactly when a grid point lies in the interval from the
//! previous frame's time (exclusive) to its own (inclusive). [`Sampler::may_sample`] uses
//! this to tell, before a packet is decoded, that its frame cannot be sampled: the decoder
//! may then skip it when no other frame refers to it (see `docs/video.md`, "Skipping
//! frames").

/// Tolerance when comparing presentation times (seconds): a microsecond is far below any
/// frame interval and above the rounding of `pts x time_base`.
pub(crate) const TIME_EPSILON: f64 = 1e-6;

/// Rounding allowance (seconds) of [`Sampler::may_sample`]: far above the rounding of grid
/// points and frame times (about 1e-13 s for a 10-minute clip), far below [`TIME_EPSILON`].
const ROUNDING: f64 = 1e-9;

/// The frame selector for one clip.
#[derive(Debug, Clone)]
pub(crate) struct Sampler {
    step: Option<f64>,
    start: f64,
    end: f64,
    anchor: Option<f64>,
    next: f64,
}

/// What the sampler says about one decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Before `start`: decode and discard.
    Before,
    /// In range, not on the grid: used for cut detection only.
    Skip,
    /// In range and sampled: convert and analyse.
    Sample,
    /// At or after `end`: stop decoding.
    After,
}

impl Sampler {
    /// `step_ms` in milliseconds, `start`/`end` in seconds (both optional).
    pub(crate) fn new(step_ms: Option<f64>, start: Option<f64>, end: Option<f64>) -> Self {
        Sampler {
            step: step_ms.map(|ms| ms / 1000.0),
            start: start.unwrap_or(0.0),
            end: end.unwrap_or(f64::INFINITY),
            anchor: None,
            next: f64::NEG_INFINITY,
        }
    }

    /// The first time of the range, seconds.
    pub(crate) fn start(&self) -> f64 {
        self.start
    }

    /// Whether a frame at `time` may be sampled (or stop the run), told before it is decoded,
    /// given a lower bound `after` of its predecessor's time in presentation order (`None`
    /// when unknown). `false` guarantees that [`Sampler::judge`] will call it
    /// [`Verdict::Before`] or [`Verdict::Skip`], whatever frames come between: every frame
    /// before `start` is unsampled, and in range, while the grid is anchored, a frame is
    /// sampled only when a grid point lies in `(predecessor, time]`, an interval inside
    /// `(after, time]`. Frames at or after `end` answer `true`: the first of them ends the
    /// run and must be seen.
    pub(crate) fn may_sample(&self, after: Option<f64>, time: f64) -> bool {
        if time < self.start - TIME_EPSILON - ROUNDING {
            return false;
        }
        if time >= self.end - TIME_EPSILON - ROUNDING {
            return true;
        }
        let (Some(step), Some(anchor), Some(after)) = (self.step, self.anchor, after) else {
            return true;
        };
        // The last grid point this frame could take (judge: time >= point - epsilon)...
        let reach = time + TIME_EPSILON + ROUNDING;
        let mut k = ((reach - anchor) / step).floor();
        if anchor + (k + 1.0) * step <= reach {
            k += 1.0;
        }
        if k < 0.0 {
            return true;
        }
        // ... is free when the predecessor could not take it.
        anchor + k * step > after + TIME_EPSILON - ROUNDING
    }

    /// Classifies the next decoded frame. Frames must come in presentation order.
    pub(crate) fn judge(&mut self, time: f64) -> Verdict {
        if time < self.start - TIME_EPSILON {
            return Verdict::Before;
        }
        if time >= self.end - TIME_EPSILON {
            return Verdict::After;
        }
        let Some(step) = self.step else {
            return Verdict::Sample;
        };
        let anchor = *self.anchor.get_or_insert(time);
        if time >= self.next - TIME_EPSILON {
            // This frame takes every grid point up to time + epsilon.
            let k = ((time + TIME_EPSILON - anchor) / step).floor() + 1.0;
            self.next = anchor + k * step;
            Verdict::Sample
        } else {
            Verdict::Skip
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampled(sampler: &mut Sampler, times: &[f64]) -> Vec<f64> {
        times
            .iter()
            .copied()
            .filter(|&t| sampler.judge(t) == Verdict::Sample)
            .collect()
    }

    #[test]
    fn every_frame_without_a_step() {
        let times: Vec<f64> = (0..10).map(|i| i as f64 / 25.0).collect();
        let mut s = Sampler::new(None, None, None);
        assert_eq!(sampled(&mut s, &times), times);
    }

    #[test]
    fn step_of_100_ms_at_25_fps_takes_the_first_frame_at_or_after_each_grid_point() {
        // 4 s at 25 fps: frames every 40 ms. Grid 0, 0.1, 0.2, ...: frames 0, 0.12, 0.2, 0.32...
        let times: Vec<f64> = (0..100).map(|i| i as f64 * 512.0 / 12800.0).collect();
        let mut s = Sampler::new(Some(100.0), None, None);
        let got = sampled(&mut s, &times);
        assert_eq!(got.len(), 40);
        for (k, t) in got.iter().enumerate() {
            let target = k as f64 * 0.1;
            assert!(
                *t >= target - TIME_EPSILON && *t < target + 0.04,
                "{k}: {t}"
            );
        }
    }

    #[test]
    fn range_is_half_open_and_the_grid_starts_at_the_first_frame_in_range() {
        let times: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let mut s = Sampler::new(Some(250.0), Some(1.05), Some(2.0));
        let verdicts: Vec<Verdict> = times.iter().map(|&t| s.judge(t)).collect();
        assert_eq!(verdicts[10], Verdict::Before);
        assert_eq!(verdicts[11], Verdict::Sample); // 1.1: anchor
        assert_eq!(verdicts[12], Verdict::Skip);
        assert_eq!(verdicts[13], Verdict::Skip);
        assert_eq!(verdicts[14], Verdict::Sample); // 1.4 >= 1.35
        assert_eq!(verdicts[16], Verdict::Sample); // 1.6 >= 1.6
        assert_eq!(verdicts[19], Verdict::Sample); // 1.9 >= 1.85
        assert_eq!(verdicts[20], Verdict::After);
    }

    /// Frame times of a stream: regular, or with jitter and gaps (variable frame rate).
    fn stream(rng: &mut crate::testing::Rng, n: usize, interval: f64, vfr: bool) -> Vec<f64> {
        let mut t = 0.0;
        (0..n)
            .map(|_| {
                let now = t;
                t += if vfr {
                    interval * (0.3 + 2.0 * rng.unit())
                } else {
                    interval
                };
                now
            })
            .collect()
    }

    #[test]
    fn may_sample_never_refuses_a_frame_the_judge_samples_and_refuses_most_others() {
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        for (interval, step_ms, vfr) in [
            (1.0 / 30.0, 100.0, false),
            (1.0 / 25.0, 100.0, false),
            (1.001 / 60.0, 250.0, false),
            (1.0 / 24.0, 41.0, false),
            (1.0 / 30.0, 100.0, true),
            (1.0 / 50.0, 1000.0, true),
        ] {
            let times = stream(&mut rng, 600, interval, vfr);
            let mut s = Sampler::new(Some(step_ms), Some(0.5), Some(15.0));
            let (mut refused, mut unsampled) = (0, 0);
            for (i, &t) in times.iter().enumerate() {
                // The predecessor's time, or an earlier frame's (a looser bound).
                let back = 1 + (rng.unit() * 3.0) as usize * usize::from(rng.unit() < 0.3);
                let after = i.checked_sub(back).map(|j| times[j]);
                let may = s.may_sample(after, t);
                let verdict = s.judge(t);
                if verdict == Verdict::Sample {
                    assert!(may, "{interval} {step_ms} {vfr}: frame {i} at {t} refused");
                } else if verdict != Verdict::After {
                    unsampled += 1;
                    refused += usize::from(!may);
                }
                if verdict == Verdict::After {
                    assert!(may, "the first frame after the end must be decoded");
                    break;
                }
            }
            // Only the frames before the anchor and those with a loose bound are kept.
            assert!(
                refused * 10 > unsampled * 6,
                "{interval} {step_ms} {vfr}: {refused} of {unsampled}"
            );
        }
    }

    #[test]
    fn may_sample_is_exact_with_the_true_predecessor() {
        // 30 fps, 100 ms: every third frame is sampled, the two between are not.
        let times: Vec<f64> = (0..90).map(|i| i as f64 / 30.0).collect();
        let mut s = Sampler::new(Some(100.0), None, None);
        for (i, &t) in times.iter().enumerate() {
            let may = s.may_sample(i.checked_sub(1).map(|j| times[j]), t);
            let sampled = s.judge(t) == Verdict::Sample;
            if i > 0 {
                assert_eq!(may, sampled, "frame {i}");
            }
        }
        // Without a step every frame in range is needed; before the start none is.
        let s = Sampler::new(None, Some(1.0), None);
        assert!(!s.may_sample(Some(0.5), 0.9));
        assert!(s.may_sample(Some(0.9), 1.0));
        assert!(s.may_sample(Some(1.0), 1.1));
        // Without an anchor (no frame judged yet) or a predecessor, nothing is refused.
        let s = Sampler::new(Some(100.0), None, None);
        assert!(s.may_sample(Some(0.0), 0.04));
    }

    #[test]
    fn a_long_gap_yields_one_sample_and_the_grid_does_not_drift() {
        let times = [0.0, 0.1, 1.0, 1.05, 1.1, 1.2];
        let mut s = Sampler::new(Some(100.0), None, None);
        assert_eq!(sampled(&mut s, &times), vec![0.0, 0.1, 1.0, 1.1, 1.2]);
    }
}
