//! Progress on standard error: a bar when it is a terminal; otherwise plain lines
//! (`elum: progress: rendering: 27/270 frames (10 %), 7.7 s so far, about 69 s left`) at
//! every tenth of the work and at least every ten seconds while it advances
//! ([`elumination::progress::Lines`]), so a log shows a long job alive. `--no-progress`
//! turns both off.

use elumination::progress::Lines;
use elumination::Progress as Report;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

/// The prefix of every progress line, for a log reader to tell them from warnings
/// (`elum: warning: `) and errors.
pub const LINE_PREFIX: &str = "elum: progress: ";

/// One job's progress: a bar, plain lines, or nothing.
pub enum Progress {
    Bar(ProgressBar),
    Lines(Mutex<Lines>),
    Hidden,
}

impl Progress {
    /// `total` `unit`s of work named `what` (0 = unknown total: a spinner, or lines every
    /// ten seconds); nothing when `shown` is false.
    pub fn new(total: u64, what: &str, unit: &'static str, shown: bool) -> Progress {
        if !shown {
            return Progress::Hidden;
        }
        if !std::io::stderr().is_terminal() {
            return Progress::Lines(Mutex::new(Lines::new(what, unit, total, Instant::now())));
        }
        let pb = if total > 0 {
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
        };
        let template = if total > 0 {
            "{msg} [{bar:40}] {pos}/{len} ({eta} left)"
        } else {
            "{msg} {spinner} {pos} done"
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(what.to_string());
        Progress::Bar(pb)
    }

    /// `done` of `total` units are done.
    pub fn set(&self, done: u64) {
        match self {
            Progress::Bar(pb) => pb.set_position(done),
            Progress::Lines(lines) => {
                let line = lines
                    .lock()
                    .ok()
                    .and_then(|mut l| l.update(done, Instant::now()));
                if let Some(line) = line {
                    eprintln!("{LINE_PREFIX}{line}");
                }
            }
            Progress::Hidden => {}
        }
    }

    /// The job ended (done, or stopped by an error): the bar cleared, or a last line if the
    /// last state went unsaid.
    pub fn finish(&self) {
        match self {
            Progress::Bar(pb) => pb.finish_and_clear(),
            Progress::Lines(lines) => {
                let line = lines.lock().ok().and_then(|mut l| l.finish(Instant::now()));
                if let Some(line) = line {
                    eprintln!("{LINE_PREFIX}{line}");
                }
            }
            Progress::Hidden => {}
        }
    }
}

/// The progress of an analysis ([`elumination::analyse_batch`] or
/// [`elumination::analyse_with_progress`]): one job for the stills (when there are
/// several), one for the frames of the clip being analysed.
pub struct Analysis {
    shown: bool,
    stills: Mutex<Option<Progress>>,
    clip: Mutex<Option<Progress>>,
}

impl Analysis {
    pub fn new(shown: bool) -> Analysis {
        Analysis {
            shown,
            stills: Mutex::new(None),
            clip: Mutex::new(None),
        }
    }

    pub fn show(&self, p: Report<'_>) {
        match p {
            Report::Stills { done, total } => {
                if let Ok(mut job) = self.stills.lock() {
                    job.get_or_insert_with(|| {
                        Progress::new(total as u64, "analysing", "inputs", self.shown && total > 1)
                    })
                    .set(done as u64);
                }
            }
            Report::Clip {
                reference,
                progress: p,
            } => {
                if let Ok(mut job) = self.clip.lock() {
                    job.get_or_insert_with(|| {
                        Progress::new(p.total_frames.unwrap_or(0), reference, "frames", self.shown)
                    })
                    .set(p.frames_decoded + p.frames_skipped);
                }
            }
            Report::ClipDone { .. } => {
                if let Ok(mut job) = self.clip.lock() {
                    if let Some(job) = job.take() {
                        job.finish();
                    }
                }
            }
        }
    }

    /// The analysis ended.
    pub fn finish(&self) {
        for job in [&self.clip, &self.stills] {
            if let Ok(mut job) = job.lock() {
                if let Some(job) = job.take() {
                    job.finish();
                }
            }
        }
    }
}
