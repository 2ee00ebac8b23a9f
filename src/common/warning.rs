//! The one warning type: a problem met in an input that did not stop the work. The light
//! document carries these (`<Warning source time>`), the front door's results carry them
//! (the placement's and the fit's remarks, the renderer's), and the command line prints
//! them as `elum: warning: SOURCE: at T s: message`.
//!
//! The stages give their remarks as plain sentences; the front door, which knows the file
//! they concern, makes them warnings.

use serde::{Deserialize, Serialize};

/// A problem met in `source` (at `time` seconds of a clip) that did not stop the work.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    /// The input the problem was met in, as the user named it (a file, `builtin:...`).
    pub source: String,
    /// Presentation time in seconds where the problem was met (video only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// What went wrong, one human-readable line.
    pub message: String,
}

impl Warning {
    /// A warning about `source` as a whole.
    pub fn new(source: impl Into<String>, message: impl Into<String>) -> Self {
        Warning {
            source: source.into(),
            time: None,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    /// `SOURCE: message`, or `SOURCE: at T s: message` with a time (to the millisecond).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.time {
            Some(t) => write!(f, "{}: at {t:.3} s: {}", self.source, self.message),
            None => write!(f, "{}: {}", self.source, self.message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_names_its_source_and_time() {
        let w = Warning::new("shots/a.mp4", "no frames after the cut");
        assert_eq!(w.to_string(), "shots/a.mp4: no frames after the cut");
        let timed = Warning {
            time: Some(2.5),
            ..w
        };
        assert_eq!(
            timed.to_string(),
            "shots/a.mp4: at 2.500 s: no frames after the cut"
        );
    }
}
