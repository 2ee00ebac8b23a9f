//! Progress as plain lines, for a log rather than a terminal: a long job whose
//! standard error goes to a file or a pipe still shows signs of life.
//!
//! [`Lines`] decides when a line is due and words it: at every tenth of a known total
//! (10 %, 20 %, … 100 %), and in between whenever [`INTERVAL`] has passed since the last
//! line, so a slow job speaks at least every ten seconds while it advances; with an unknown
//! total, every [`INTERVAL`], and once at the end. It keeps no clock of its own: callers pass the
//! time, so it is tested without waiting.

use std::time::{Duration, Instant};

/// The longest silence between two lines while work advances.
pub const INTERVAL: Duration = Duration::from_secs(10);

/// When the next progress line is due, and its words.
#[derive(Debug, Clone)]
pub struct Lines {
    what: String,
    unit: &'static str,
    /// 0: not known.
    total: u64,
    started: Instant,
    last_line: Instant,
    /// The tenths of the total reported so far.
    tenths: u64,
    done: u64,
    /// The line for `done` was printed.
    reported: bool,
}

impl Lines {
    /// A job named `what` (e.g. `rendering`, or a file name) counting `total` `unit`s (e.g.
    /// `frames`; 0 = unknown), started at `now`.
    pub fn new(what: &str, unit: &'static str, total: u64, now: Instant) -> Self {
        Lines {
            what: what.to_string(),
            unit,
            total,
            started: now,
            last_line: now,
            tenths: 0,
            done: 0,
            reported: true,
        }
    }

    /// The total became known (or changed).
    pub fn set_total(&mut self, total: u64) {
        if total != self.total {
            self.total = total;
            self.tenths = self.tenth_of(self.done);
        }
    }

    /// `done` in tenths (0 to 10) or percent (0 to 100, `scale` 100) of the total; 0 when
    /// it is unknown.
    fn share(&self, done: u64, scale: u64) -> u64 {
        (done.min(self.total) * scale)
            .checked_div(self.total)
            .unwrap_or(0)
    }

    fn tenth_of(&self, done: u64) -> u64 {
        self.share(done, 10)
    }

    /// `done` units are done at `now`: the line to print, if one is due.
    pub fn update(&mut self, done: u64, now: Instant) -> Option<String> {
        if done != self.done {
            self.reported = false;
        }
        self.done = done;
        let tenth = self.tenth_of(done);
        let due = (tenth > self.tenths)
            || (done > 0 && now.saturating_duration_since(self.last_line) >= INTERVAL);
        if !due {
            return None;
        }
        self.tenths = tenth;
        self.last_line = now;
        self.reported = true;
        Some(self.line(now))
    }

    /// The job ended at `now` (done, or stopped by an error): a last line if the last
    /// state went unsaid (always so for an unknown total, whose lines have no 100 %).
    pub fn finish(&mut self, now: Instant) -> Option<String> {
        if self.done == 0 || (self.reported && self.total > 0) {
            return None;
        }
        self.reported = true;
        self.last_line = now;
        let elapsed = seconds(now.saturating_duration_since(self.started));
        Some(if self.total == 0 {
            format!("{}: {} {} in {elapsed}", self.what, self.done, self.unit)
        } else {
            let percent = self.share(self.done, 100);
            format!(
                "{}: {}/{} {} ({percent} %) in {elapsed}",
                self.what, self.done, self.total, self.unit
            )
        })
    }

    fn line(&self, now: Instant) -> String {
        let elapsed = now.saturating_duration_since(self.started);
        if self.total == 0 {
            return format!(
                "{}: {} {}, {} so far",
                self.what,
                self.done,
                self.unit,
                seconds(elapsed)
            );
        }
        let percent = self.share(self.done, 100);
        let mut line = format!(
            "{}: {}/{} {} ({percent} %), ",
            self.what, self.done, self.total, self.unit
        );
        if self.done >= self.total {
            line.push_str(&format!("done in {}", seconds(elapsed)));
        } else {
            let left = elapsed.as_secs_f64() * (self.total - self.done) as f64 / self.done as f64;
            line.push_str(&format!(
                "{} so far, about {} left",
                seconds(elapsed),
                seconds(Duration::from_secs_f64(left))
            ));
        }
        line
    }
}

/// A duration as people read one: `0.4 s`, `12 s`, `2 min 05 s`.
fn seconds(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 10.0 {
        format!("{s:.1} s")
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else {
        let whole = s.round() as u64;
        format!("{} min {:02} s", whole / 60, whole % 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t0: Instant, ms: u64) -> Instant {
        t0 + Duration::from_millis(ms)
    }

    #[test]
    fn a_line_at_every_tenth_and_none_between() {
        let t0 = Instant::now();
        let mut p = Lines::new("rendering", "frames", 270, t0);
        let mut lines = Vec::new();
        for done in 1..=270u64 {
            if let Some(l) = p.update(done, at(t0, done * 100)) {
                lines.push((done, l));
            }
        }
        let at_frames: Vec<u64> = lines.iter().map(|(d, _)| *d).collect();
        assert_eq!(at_frames, [27, 54, 81, 108, 135, 162, 189, 216, 243, 270]);
        assert_eq!(
            lines[0].1,
            "rendering: 27/270 frames (10 %), 2.7 s so far, about 24 s left"
        );
        assert_eq!(
            lines[9].1,
            "rendering: 270/270 frames (100 %), done in 27 s"
        );
        assert_eq!(p.finish(at(t0, 27_500)), None, "100 % was the last line");
    }

    #[test]
    fn a_slow_job_speaks_every_ten_seconds() {
        let t0 = Instant::now();
        let mut p = Lines::new("clip.mp4", "frames", 1000, t0);
        // 1 frame per second: a tenth takes 100 s.
        let lines: Vec<u64> = (1..=250u64)
            .filter(|&done| p.update(done, at(t0, done * 1000)).is_some())
            .collect();
        assert_eq!(
            lines,
            [
                10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120, 130, 140, 150, 160, 170, 180,
                190, 200, 210, 220, 230, 240, 250
            ]
        );
        assert_eq!(
            p.finish(at(t0, 251_000)),
            None,
            "250 was reported; the job stopped short of the total"
        );
        let mut p = Lines::new("clip.mp4", "frames", 1000, t0);
        p.update(5, at(t0, 5000));
        assert_eq!(
            p.finish(at(t0, 6000)).as_deref(),
            Some("clip.mp4: 5/1000 frames (0 %) in 6.0 s"),
            "an unreported state is reported at the end"
        );
    }

    #[test]
    fn an_unknown_total_speaks_on_time_and_at_the_end() {
        let t0 = Instant::now();
        let mut p = Lines::new("analysing", "frames", 0, t0);
        let lines: Vec<String> = (1..=300u64)
            .filter_map(|done| p.update(done, at(t0, done * 100)))
            .collect();
        assert_eq!(
            lines,
            [
                "analysing: 100 frames, 10 s so far",
                "analysing: 200 frames, 20 s so far",
                "analysing: 300 frames, 30 s so far"
            ]
        );
        assert_eq!(
            p.finish(at(t0, 30_400)).as_deref(),
            Some("analysing: 300 frames in 30 s")
        );
        // A total learnt later: tenths from then on.
        let mut p = Lines::new("rendering", "frames", 0, t0);
        assert_eq!(p.update(1, at(t0, 10)), None);
        p.set_total(4);
        assert!(p
            .update(2, at(t0, 20))
            .unwrap()
            .contains("2/4 frames (50 %)"));
        assert_eq!(p.finish(at(t0, 30)), None);
        // Nothing done, nothing said.
        assert_eq!(
            Lines::new("x", "frames", 0, t0).finish(at(t0, 50_000)),
            None
        );
    }

    #[test]
    fn durations_read_plainly() {
        assert_eq!(seconds(Duration::from_millis(400)), "0.4 s");
        assert_eq!(seconds(Duration::from_secs(77)), "77 s");
        assert_eq!(seconds(Duration::from_secs(125)), "2 min 05 s");
    }
}
