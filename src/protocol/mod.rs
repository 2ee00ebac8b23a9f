//! The light XML protocol: what the analyser writes and the SPICE core and renderer read.
//!
//! The data model lives here; [`xml`] writes and reads it as XML, [`json`] as JSON.
//! `docs/protocol.md` is the specification (units, conventions, an annotated example).
//!
//! Conventions, in short:
//! - `theta` is degrees in [0, 360): 0 = light from the image's right, 90 = from the top
//!   (image y up), counter-clockwise.
//! - `beta` is in [-1, 1]: 0 = frontal light (along the camera axis), +1 = light fully from the
//!   side given by theta (90 degrees round the subject); negative values mean the intensity
//!   centre lies away from theta (contradictory evidence, treated as frontal by the rig).
//! - `confidence` in [0, 1] is the length of the mean direction vector; `dominant` is false
//!   when the image has no dominant light direction.
//! - entropy is normalised Shannon entropy in [0, 1].
//! - colours are 8-bit sRGB (gamma-encoded) `#rrggbb`.
//! - times are seconds of presentation time.

pub mod json;
pub mod xml;

use serde::{Deserialize, Serialize};

/// The protocol version this library writes and the newest it reads.
pub const VERSION: u32 = 1;

/// A whole light document: `<Lighting version="1">`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Lighting {
    pub version: u32,
    /// Program that wrote the document, e.g. `elum 0.1.0`.
    pub generator: String,
    /// One analysis per still, or one per sampled (or interpolated) frame of a clip, in
    /// document order (time order within a clip).
    pub analyses: Vec<Analysis>,
    /// Hard cuts detected in clips.
    pub cuts: Vec<Cut>,
    /// Non-fatal problems met while analysing (corrupt packets, clamped values, ...).
    pub warnings: Vec<Warning>,
}

impl Lighting {
    pub fn new(analyses: Vec<Analysis>) -> Self {
        Lighting {
            version: VERSION,
            generator: format!("elum {}", env!("CARGO_PKG_VERSION")),
            analyses,
            cuts: Vec::new(),
            warnings: Vec::new(),
        }
    }
}

/// `<Analysis>`: the lighting read from one image or one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// The input as the user named it (path or `builtin:...`).
    pub source: String,
    /// Size of the decoded input in pixels, after EXIF orientation.
    pub width: u32,
    pub height: u32,
    /// Video only: the frame's timing and place in the track.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<Timing>,
    pub direction: Direction,
    /// Normalised Shannon entropy of the blurred Y image, [0, 1].
    pub entropy: f64,
    pub stencil: StencilInfo,
    pub colour: Colour,
    pub setup: Setup,
    /// Video only: the per-frame values before temporal smoothing, when smoothing changed them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<RawValues>,
}

/// Timing of a video analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Presentation time in seconds.
    pub time: f64,
    /// Seconds until the next analysis of the same segment; for a segment's last, until the
    /// segment ends (its cut or the end of the analysed range).
    pub delta_time: f64,
    /// Index of the decoded frame (for interpolated samples: the frame at or before `time`).
    pub frame: u64,
    /// True for samples made by spline interpolation rather than by analysing a frame.
    pub interpolated: bool,
    /// Track segment, counted from 0; a new segment starts at every hard cut.
    pub segment: u32,
}

/// `<Direction theta beta confidence dominant>`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Direction {
    /// Degrees in [0, 360), counter-clockwise from the image's right, y up.
    pub theta: f64,
    /// [-1, 1]; 0 = frontal, +1 = from the side theta names.
    pub beta: f64,
    /// [0, 1]: the length of the mean of the per-window unit vectors.
    pub confidence: f64,
    /// False when the image has no dominant light direction (theta is then meaningless).
    pub dominant: bool,
}

/// `<Stencil threshold foreground method>`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StencilInfo {
    /// Y level in [0, 255]; pixels with Y > threshold are foreground.
    pub threshold: u8,
    /// Fraction of all pixels that are foreground, [0, 1].
    pub foreground: f64,
    pub method: ThresholdMethod,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThresholdMethod {
    /// Chosen automatically by Otsu's method.
    Otsu,
    /// Fixed by the user (`--threshold N`).
    Fixed,
}

/// `<Colour average="#rrggbb">` with `<Hue>` children.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Colour {
    /// Mean sRGB colour of the chromatic pixels; `None` when there are none.
    /// JSON writes it as `"#rrggbb"` or `null`.
    #[serde(with = "json::hex_option")]
    pub average: Option<[u8; 3]>,
    /// Fraction of (foreground and background) pixels that were chromatic, [0, 1].
    pub chromatic: f64,
    /// Up to five dominant hues, strongest first.
    pub hues: Vec<Hue>,
}

/// `<Hue degrees weight>`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Hue {
    /// HSV hue in degrees, [0, 360).
    pub degrees: f64,
    /// Share of the chromatic pixels in this peak, (0, 1].
    pub weight: f64,
}

/// `<Setup type="ThreePoint" keyFillRatio="..."/>` or `<Setup type="CrossKeys"/>`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type")]
pub enum Setup {
    ThreePoint {
        #[serde(rename = "keyFillRatio")]
        key_fill_ratio: f64,
    },
    CrossKeys,
}

/// `<Raw theta beta entropy>`: unsmoothed per-frame values of a video analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawValues {
    pub theta: f64,
    pub beta: f64,
    pub entropy: f64,
}

/// `<Cut time frame source>`: a hard cut between two shots of a clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cut {
    pub source: String,
    /// Presentation time of the first frame of the new shot, seconds.
    pub time: f64,
    pub frame: u64,
}

/// `<Warning source time>message</Warning>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Warning {
    pub source: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    pub message: String,
}

/// Errors reading a light document.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("line {line}: malformed XML: {message}")]
    Xml { line: usize, message: String },
    #[error("line {line}: {message}")]
    Invalid { line: usize, message: String },
    #[error("light XML version {found} is newer than this program understands (up to {VERSION})")]
    UnsupportedVersion { found: String },
    #[error("malformed JSON: {0}")]
    Json(String),
}

// MERGE-TEMP: replaced by the readers branch's reader.
pub fn from_slice(bytes: &[u8]) -> Result<Lighting, ProtocolError> {
    let text = std::str::from_utf8(bytes).map_err(|e| ProtocolError::Json(e.to_string()))?;
    if text.trim_start().starts_with('{') {
        json::from_str(text)
    } else {
        xml::from_str(text)
    }
}
