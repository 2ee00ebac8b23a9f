//! The crate-level error of the front door: every module's error, with the file (or the
//! option) it concerns.

use crate::analysis::AnalysisError;
use crate::fuzzy::FuzzyError;
use crate::protocol::ProtocolError;
#[cfg(feature = "render")]
use crate::render::RenderError;
use crate::rig::RigError;
use crate::scene::SceneError;
use crate::spice::SpiceError;
#[cfg(feature = "study")]
use crate::study::StudyError;
#[cfg(feature = "video")]
use crate::video::VideoError;

/// Everything the front door can fail with. The Display is one line, `FILE: cause` (or
/// `OPTION: cause` for [`Error::InvalidOption`]); the `elum` binary prints it after `elum: `.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A still could not be read, decoded or analysed.
    #[error("{file}: {source}")]
    Analysis {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The analyser's or the decoder's error.
        #[source]
        source: AnalysisError,
    },
    /// A clip could not be read, decoded or analysed.
    #[cfg(feature = "video")]
    #[error("{file}: {source}")]
    Video {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The clip reader's error.
        #[source]
        source: VideoError,
    },
    /// A light document (XML or JSON) is malformed or is something else.
    #[error("{file}: {source}")]
    Lighting {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// Why the document could not be read.
        #[source]
        source: ProtocolError,
    },
    /// A scene is malformed or unusable.
    #[error("{file}: {source}")]
    Scene {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// Why the scene could not be read or used.
        #[source]
        source: SceneError,
    },
    /// A fuzzy system file is malformed, or a system could not be evaluated.
    #[error("{file}: {source}")]
    Fuzzy {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The fuzzy engine's error.
        #[source]
        source: FuzzyError,
    },
    /// A fuzzy system is well formed but does not fit the role it was given.
    #[error("{file}: {message}")]
    WrongSystem {
        /// The fuzzy system's file.
        file: String,
        /// How it does not fit (a missing input or output, a wrong range, ...).
        message: String,
    },
    /// The placement core could not light the scene (`file` is the scene or the light
    /// document, whichever the cause lies in).
    #[error("{file}: {source}")]
    Placement {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The placement core's error.
        #[source]
        source: SpiceError,
    },
    /// A rig could not be read or written.
    #[error("{file}: {source}")]
    Rig {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The rig reader's or writer's error.
        #[source]
        source: RigError,
    },
    /// A study's ratings are malformed, or cannot be compared.
    #[cfg(feature = "study")]
    #[error("{file}: {source}")]
    Study {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The study's error.
        #[source]
        source: StudyError,
    },
    /// A USD stage that could not be written or read (`docs/usd.md`).
    #[cfg(feature = "usd")]
    #[error("{file}: {source}")]
    Usd {
        /// The scene (or the output) the stage is of.
        file: String,
        /// What went wrong.
        #[source]
        source: crate::usd::UsdError,
    },
    /// A file could not be read or written; `cause` is human ("no such file", ...).
    #[error("{file}: {cause}")]
    Io {
        /// The file that could not be read or written.
        file: String,
        /// What went wrong, in words ("no such file", "permission denied", ...).
        cause: String,
    },
    /// A scene could not be rendered, or a picture written.
    #[cfg(feature = "render")]
    #[error("{file}: {source}")]
    Render {
        /// The file it concerns: its path as given, or a `builtin:` name.
        file: String,
        /// The renderer's error.
        #[source]
        source: RenderError,
    },
    /// An option value the library refuses: `option` is its name, spelled as the command
    /// line's flag without its dashes (`sigma`, `grid-spacing`, `key-fill-ratio`).
    #[error("{option}: {message}")]
    InvalidOption {
        /// The flag's name without its dashes.
        option: String,
        /// Why the value is refused, one line without the option's name.
        message: String,
    },
    /// A picture could not be encoded (`format`: PNG, JPEG, ...).
    #[error("cannot encode {format}: {cause}")]
    Encode {
        /// The picture format (PNG, JPEG, ...).
        format: String,
        /// The encoder's error.
        cause: String,
    },
    /// A figure or contact sheet could not be drawn (`what`: the font, the sheet, ...).
    #[error("{what}: {cause}")]
    Draw {
        /// What was being drawn or loaded (the font, the sheet, ...).
        what: String,
        /// Why it failed.
        cause: String,
    },
}

impl Error {
    /// True for errors in what the caller asked for (an option value), as opposed to a
    /// failure of an input or output: the command line exits with status 2 for these.
    pub fn is_usage(&self) -> bool {
        matches!(self, Error::InvalidOption { .. })
    }

    /// The file the error concerns, if any.
    pub fn file(&self) -> Option<&str> {
        match self {
            Error::Analysis { file, .. }
            | Error::Lighting { file, .. }
            | Error::Scene { file, .. }
            | Error::Fuzzy { file, .. }
            | Error::WrongSystem { file, .. }
            | Error::Placement { file, .. }
            | Error::Rig { file, .. }
            | Error::Io { file, .. } => Some(file),
            #[cfg(feature = "video")]
            Error::Video { file, .. } => Some(file),
            #[cfg(feature = "render")]
            Error::Render { file, .. } => Some(file),
            #[cfg(feature = "study")]
            Error::Study { file, .. } => Some(file),
            #[cfg(feature = "usd")]
            Error::Usd { file, .. } => Some(file),
            Error::InvalidOption { .. } | Error::Encode { .. } | Error::Draw { .. } => None,
        }
    }

    /// `option` refused, for `message` (one line, without the option's name).
    pub fn invalid_option(option: impl Into<String>, message: impl std::fmt::Display) -> Self {
        Error::InvalidOption {
            option: option.into(),
            message: message.to_string(),
        }
    }

    /// The option an [`Error::InvalidOption`] refuses.
    pub fn option(&self) -> Option<&str> {
        match self {
            Error::InvalidOption { option, .. } => Some(option),
            _ => None,
        }
    }

    /// An I/O failure on `file`, with a human cause.
    pub fn io(file: impl Into<String>, e: &std::io::Error) -> Self {
        Error::Io {
            file: file.into(),
            cause: crate::common::io_cause::io_cause(e),
        }
    }
}

impl From<crate::common::files::FileError> for Error {
    fn from(e: crate::common::files::FileError) -> Self {
        Error::Io {
            file: e.file,
            cause: e.cause,
        }
    }
}

#[cfg(feature = "study")]
impl From<crate::study::make::MakeError> for Error {
    fn from(e: crate::study::make::MakeError) -> Self {
        use crate::study::make::MakeError;
        match e {
            MakeError::Study { file, source } => Error::Study { file, source },
            MakeError::File(e) => e.into(),
        }
    }
}

/// The front door's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_the_file_then_the_cause() {
        let e = Error::io(
            "shots/a.png",
            &std::io::Error::from(std::io::ErrorKind::NotFound),
        );
        assert_eq!(e.to_string(), "shots/a.png: no such file or directory");
        assert_eq!(e.file(), Some("shots/a.png"));
        assert!(!e.is_usage());
        let o = Error::invalid_option("range", "must be > 0");
        assert_eq!(o.to_string(), "range: must be > 0");
        assert!(o.is_usage());
        assert_eq!(o.file(), None);
        assert_eq!(o.option(), Some("range"));
    }
}
