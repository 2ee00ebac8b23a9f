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

/// Tolerance when comparing presentation times (seconds): a microsecond is far below any
/// frame interval and above the rounding of `pts x time_base`.
pub const TIME_EPSILON: f64 = 1e-6;

/// The frame selector for one clip.
#[derive(Debug, Clone)]
pub struct Sampler {
    step: Option<f64>,
    start: f64,
    end: f64,
    anchor: Option<f64>,
    next: f64,
}

/// What the sampler says about one decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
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
    pub fn new(step_ms: Option<f64>, start: Option<f64>, end: Option<f64>) -> Self {
        Sampler {
            step: step_ms.map(|ms| ms / 1000.0),
            start: start.unwrap_or(0.0),
            end: end.unwrap_or(f64::INFINITY),
            anchor: None,
            next: f64::NEG_INFINITY,
        }
    }

    /// The first time of the range, seconds.
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Classifies the next decoded frame. Frames must come in presentation order.
    pub fn judge(&mut self, time: f64) -> Verdict {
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
            let k = ((time - anchor) / step + TIME_EPSILON).floor() + 1.0;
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

    #[test]
    fn a_long_gap_yields_one_sample_and_the_grid_does_not_drift() {
        let times = [0.0, 0.1, 1.0, 1.05, 1.1, 1.2];
        let mut s = Sampler::new(Some(100.0), None, None);
        assert_eq!(sampled(&mut s, &times), vec![0.0, 0.1, 1.0, 1.1, 1.2]);
    }
}
