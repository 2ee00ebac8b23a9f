//! The light XML protocol: what the analyser writes and the SPICE core and renderer read.
//!
//! The data model lives here; [`xml`] writes and reads it as XML, [`json`] as JSON, and
//! [`from_slice`] reads either from a file's bytes, telling them apart by content.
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
mod sniff;
pub mod xml;

use serde::{Deserialize, Serialize};

/// The protocol version this library writes and the newest it reads.
pub const VERSION: u32 = 1;

/// A whole light document: `<Lighting version="1">`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Lighting {
    /// Protocol version the document was written in (the `version` attribute); see [`VERSION`].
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
    /// A document of these analyses, stamped with [`VERSION`] and this program as generator, with
    /// no cuts or warnings.
    pub fn new(analyses: Vec<Analysis>) -> Self {
        Lighting {
            version: VERSION,
            generator: format!("elum {}", env!("CARGO_PKG_VERSION")),
            analyses,
            cuts: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// The analysis that holds at `t` seconds: the last timed analysis at or before `t`
    /// (analyses are in time order), the first timed one when `t` precedes them all; a
    /// document without timed analyses (a still) answers its first analysis whatever `t`.
    /// What the studio's summary shows while a track plays (`docs/studio.md`).
    pub fn analysis_at(&self, t: f64) -> Option<&Analysis> {
        let mut timed = self
            .analyses
            .iter()
            .filter_map(|a| a.timing.map(|timing| (timing.time, a)));
        let Some((_, first)) = timed.next() else {
            return self.analyses.first();
        };
        Some(
            timed
                .take_while(|(time, _)| *time <= t)
                .last()
                .map_or(first, |(_, a)| a),
        )
    }
}

/// `<Analysis>`: the lighting read from one image or one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// The input as the user named it (path or `builtin:...`).
    pub source: String,
    /// Size of the decoded input in pixels, after EXIF orientation.
    pub width: u32,
    /// Height of the decoded input in pixels, after EXIF orientation.
    pub height: u32,
    /// Video only: the frame's timing and place in the track.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<Timing>,
    /// The paper's light direction: theta, beta and how far the image agrees on them.
    pub direction: Direction,
    /// Normalised Shannon entropy of the blurred Y image, [0, 1].
    pub entropy: f64,
    /// The stencil: the Y threshold that splits foreground from background, and the foreground
    /// share.
    pub stencil: StencilInfo,
    /// The colour of the image: the average chromatic colour and the dominant hues.
    pub colour: Colour,
    /// The lighting setup chosen from the entropy (three-point with its key/fill ratio, or cross
    /// keys).
    pub setup: Setup,
    /// Video only: the per-frame values before temporal smoothing, when smoothing changed them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<RawValues>,
    /// The key light read on the subject (not in the paper; `docs/analysis.md`). Absent in
    /// documents written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub light: Option<SubjectLight>,
}

/// `<Light>`: the key light as read on the subject's shading, beside the paper's metrics.
///
/// Camera coordinates: x to the right of the frame, y up, z towards the camera
/// (right-handed); `direction` points from the subject **towards** the light, so its
/// image-plane angle `atan2(y, x)` is read like theta. Levels are exposure values against
/// middle grey (linear 0.18). Colours are linear sRGB (Rec. 709 primaries, D65 white).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SubjectLight {
    /// Unit vector towards the key, camera coordinates.
    pub direction: [f64; 3],
    /// Lit side over shadow side of the subject, >= 1.
    pub key_fill_ratio: f64,
    /// log2 of the subject's lit side's linear luminance over 0.18.
    pub key_level_ev: f64,
    /// log2 of the whole frame's mean linear luminance over 0.18.
    pub frame_level_ev: f64,
    /// [0, 1]: 1 a hard, point-like key; 0 a very soft one.
    pub hardness: f64,
    /// The light's colour, linear sRGB with its largest channel 1.
    pub rgb: [f64; 3],
    /// Correlated colour temperature of `rgb`.
    pub kelvin: f64,
    /// Duv of `rgb` from the Planckian locus: + green, − magenta.
    pub tint: f64,
    /// How far each reading of the light can be trusted, [0, 1] each.
    pub confidence: LightConfidence,
    /// The subject box the light was read on.
    pub subject: SubjectBox,
    /// True when the subject's shading said too little and `direction` was made from the
    /// paper's theta and beta instead.
    #[serde(default)]
    pub fallback: bool,
}

impl SubjectLight {
    /// The image-plane angle of `direction`, degrees in [0, 360), read like theta.
    pub fn theta(&self) -> f64 {
        self.direction[1]
            .atan2(self.direction[0])
            .to_degrees()
            .rem_euclid(360.0)
    }

    /// The angle between `direction` and the view axis, degrees: 0 frontal, 90 from the
    /// side, over 90 from behind.
    pub fn off_axis(&self) -> f64 {
        self.direction[2].clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// `<Confidence>` of a [`SubjectLight`]: each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LightConfidence {
    /// Trust in `direction`.
    pub direction: f64,
    /// Trust in `key_fill_ratio`.
    pub key_fill_ratio: f64,
    /// Trust in `key_level_ev`.
    pub key_level: f64,
    /// Trust in `hardness`.
    pub hardness: f64,
    /// Trust in the colour readings (`rgb`, `kelvin`, `tint`).
    pub colour: f64,
    /// Trust that the box holds the subject.
    pub subject: f64,
}

/// `<Subject x y w h source>`: the subject's box in input pixels (after EXIF orientation),
/// x to the right and y down from the top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SubjectBox {
    /// Left edge, input pixels from the image's left.
    pub x: f64,
    /// Top edge, input pixels from the image's top (y down).
    pub y: f64,
    /// Width in input pixels.
    pub w: f64,
    /// Height in input pixels.
    pub h: f64,
    /// Whether the box was found automatically or given by the user.
    pub source: SubjectBoxSource,
}

/// Who found the subject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubjectBoxSource {
    /// Found automatically.
    Auto,
    /// The user's `--subject` box.
    Box,
    /// The user's `--subject-mask`.
    Mask,
}

impl SubjectBoxSource {
    /// The name the documents use.
    pub fn as_str(self) -> &'static str {
        match self {
            SubjectBoxSource::Auto => "auto",
            SubjectBoxSource::Box => "box",
            SubjectBoxSource::Mask => "mask",
        }
    }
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
    /// How the threshold was chosen.
    pub method: ThresholdMethod,
}

/// How the stencil threshold was chosen (`<Stencil method>`).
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
    /// Three-point lighting (key, fill, back), chosen when the entropy is at most 0.65; in a clip,
    /// the band (0.6, 0.65] keeps the frame before's setup.
    ThreePoint {
        /// The key/fill ratio: key intensity over fill intensity, `5 - 4.5 x entropy` (2.3 at
        /// entropy 0.6).
        #[serde(rename = "keyFillRatio")]
        key_fill_ratio: f64,
    },
    /// Cross keys: two keys on opposite front diagonals, chosen for low-contrast images (entropy
    /// above 0.65).
    CrossKeys,
}

/// `<Raw theta beta entropy>`: unsmoothed per-frame values of a video analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawValues {
    /// Theta before smoothing, degrees in [0, 360).
    pub theta: f64,
    /// Beta before smoothing, [-1, 1].
    pub beta: f64,
    /// Normalised entropy before smoothing, [0, 1].
    pub entropy: f64,
}

/// `<Cut time frame source>`: a hard cut between two shots of a clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cut {
    /// The clip the cut was found in, as the user named it.
    pub source: String,
    /// Presentation time of the first frame of the new shot, seconds.
    pub time: f64,
    /// Index of the first decoded frame of the new shot.
    pub frame: u64,
}

/// `<Warning source time>message</Warning>`: the one warning type of the crate
/// (`src/common/warning.rs`).
pub use crate::common::warning::Warning;

/// Errors reading a light document. The Display is the cause only (a caller puts the file
/// name before it).
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// The text is not well-formed XML.
    #[error("line {line}: malformed XML: {message}")]
    Xml {
        /// 1-based line of the document where the XML breaks.
        line: usize,
        /// The parser's account of what is wrong.
        message: String,
    },
    /// The XML is well formed but not a valid light document (missing or out-of-range attribute,
    /// wrong element, ...).
    #[error("line {line}: {message}")]
    Invalid {
        /// 1-based line of the offending element.
        line: usize,
        /// What is wrong with it, naming the element or attribute.
        message: String,
    },
    /// The document's version is not one this program reads: newer than [`VERSION`], 0, or
    /// not a number.
    #[error("light XML version {found} is newer than this program understands (up to {VERSION})")]
    UnsupportedVersion {
        /// The version as the document wrote it.
        found: String,
    },
    /// The JSON is malformed or does not match the document's shape; the serde_json message, with
    /// its line.
    #[error("malformed JSON: {0}")]
    Json(String),
    /// An image, a video or other binary data where a light document was expected.
    /// `looks_like` names it: "a JPEG image", "an MP4 video", "a binary file", ...
    #[error(
        "is {looks_like}, not a light document (analyse it with --from, or run `elum analyze` first)"
    )]
    NotALightDocument {
        /// What the bytes look like, with its article: "a JPEG image", "an MP4 video", ...
        looks_like: &'static str,
    },
    /// Text that is neither light XML nor light JSON.
    #[error(
        "is neither light XML (which starts with '<') nor light JSON (which starts with '{{')"
    )]
    UnknownFormat,
    /// Nothing but whitespace, after an optional UTF-8 byte-order mark.
    #[error("is empty, not a light document")]
    Empty,
    /// UTF-16 text (a UTF-16 byte-order mark), which the readers do not decode.
    #[error("is UTF-16 text: light documents are UTF-8")]
    Utf16,
}

/// Read a light document from a file's bytes, light XML or light JSON, told apart by
/// content (the file name is never looked at): after an optional UTF-8 byte-order mark and
/// whitespace, `<` is XML ([`xml::from_str`]) and `{` JSON ([`json::from_str`]).
///
/// Anything else is refused with a typed error: images and clips by their magic bytes
/// (JPEG, PNG, GIF, WebP, TIFF, BMP, MP4/MOV/HEIF/AVIF `ftyp`, Matroska/WebM, AVI, MPEG
/// transport and program streams) and other binary data as
/// [`ProtocolError::NotALightDocument`], other text as [`ProtocolError::UnknownFormat`],
/// UTF-16 as [`ProtocolError::Utf16`], nothing as [`ProtocolError::Empty`]. A document that
/// is not valid UTF-8 is malformed, at the line of the first bad byte.
///
/// Linear in the input, like the two readers.
pub fn from_slice(bytes: &[u8]) -> Result<Lighting, ProtocolError> {
    let kind = sniff::kind(bytes);
    let body = bytes.strip_prefix(sniff::UTF8_BOM).unwrap_or(bytes);
    let text = || {
        std::str::from_utf8(body).map_err(|e| {
            let valid = body.get(..e.valid_up_to()).unwrap_or_default();
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            (line, format!("not valid UTF-8 (byte {})", e.valid_up_to()))
        })
    };
    match kind {
        sniff::Kind::Xml => {
            let text = text().map_err(|(line, message)| ProtocolError::Xml { line, message })?;
            xml::from_str(text)
        }
        sniff::Kind::Json => {
            let text = text().map_err(|(line, message)| {
                ProtocolError::Json(format!("line {line}: {message}"))
            })?;
            json::from_str(text)
        }
        sniff::Kind::Other(looks_like) => Err(ProtocolError::NotALightDocument { looks_like }),
        sniff::Kind::Text => Err(ProtocolError::UnknownFormat),
        sniff::Kind::Empty => Err(ProtocolError::Empty),
        sniff::Kind::Utf16 => Err(ProtocolError::Utf16),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Lighting {
        xml::from_str(include_str!("../../fixtures/lighting/sample.xml")).unwrap()
    }

    #[test]
    fn the_analysis_at_a_time_is_the_last_at_or_before_it() {
        let mut doc = sample();
        let still = doc.analyses[0].clone();
        // A still answers its analysis at any time.
        let one = Lighting::new(vec![still.clone()]);
        assert_eq!(one.analysis_at(7.0), Some(&still));
        assert_eq!(Lighting::new(Vec::new()).analysis_at(0.0), None);
        // A track of four analyses 0.5 s apart from 1 s, each with its own θ.
        doc.analyses = (0..4u32)
            .map(|i| {
                let mut a = still.clone();
                a.direction.theta = 10.0 + 30.0 * f64::from(i);
                a.timing = Some(Timing {
                    time: 1.0 + 0.5 * f64::from(i),
                    delta_time: 0.5,
                    frame: u64::from(i),
                    interpolated: false,
                    segment: 0,
                });
                a
            })
            .collect();
        let theta = |t: f64| doc.analysis_at(t).unwrap().direction.theta;
        assert_eq!(theta(0.0), 10.0, "before the first: the first");
        assert_eq!(theta(1.0), 10.0);
        assert_eq!(theta(1.49), 10.0);
        assert_eq!(theta(1.5), 40.0, "at an analysis: that one");
        assert_eq!(theta(2.2), 70.0);
        assert_eq!(theta(2.5), 100.0);
        assert_eq!(theta(60.0), 100.0, "after the last: the last");
    }

    #[test]
    fn xml_and_json_are_told_apart_by_content() {
        let doc = sample();
        let as_xml = xml::to_string(&doc);
        let as_json = json::to_string(&doc);
        assert_eq!(from_slice(as_xml.as_bytes()).unwrap(), doc);
        assert_eq!(from_slice(as_json.as_bytes()).unwrap(), doc);
        // A byte-order mark and leading whitespace change nothing.
        for text in [&as_xml, &as_json] {
            let dressed = format!("\u{feff}\n\t  {text}");
            assert_eq!(from_slice(dressed.as_bytes()).unwrap(), doc);
        }
        // Each reader gets only its own format: JSON errors for a broken JSON document,
        // XML errors (with a line) for a broken XML one.
        assert!(matches!(
            from_slice(b"{\"version\": 1,"),
            Err(ProtocolError::Json(_))
        ));
        assert!(matches!(
            from_slice(b"<Lighting version=\"1\">\n<Analysis>"),
            Err(ProtocolError::Xml { line: 2, .. })
        ));
    }

    #[test]
    fn media_are_refused_by_what_they_are() {
        let jpeg = include_bytes!("../../fixtures/stills/default-still.jpg");
        let e = from_slice(jpeg).unwrap_err();
        assert!(
            matches!(
                e,
                ProtocolError::NotALightDocument {
                    looks_like: "a JPEG image"
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "is a JPEG image, not a light document (analyse it with --from, or run `elum analyze` first)"
        );
        let mut mp4 = b"\0\0\0\x18ftypmp42\0\0\0\0mp42isom".to_vec();
        mp4.resize(4096, 0x55);
        assert!(matches!(
            from_slice(&mp4),
            Err(ProtocolError::NotALightDocument {
                looks_like: "an MP4 video"
            })
        ));
        assert!(matches!(
            from_slice(&[0x00, 0x9F, 0x92, 0x96, 0xFF]),
            Err(ProtocolError::NotALightDocument {
                looks_like: "a binary file"
            })
        ));
    }

    #[test]
    fn text_empty_and_utf16_have_their_own_errors() {
        assert!(matches!(
            from_slice(b"theta = 135\n"),
            Err(ProtocolError::UnknownFormat)
        ));
        assert!(matches!(from_slice(b"  \n"), Err(ProtocolError::Empty)));
        assert!(matches!(from_slice(b""), Err(ProtocolError::Empty)));
        let utf16: Vec<u8> = "\u{feff}<Lighting/>"
            .encode_utf16()
            .flat_map(u16::to_le_bytes)
            .collect();
        assert!(matches!(from_slice(&utf16), Err(ProtocolError::Utf16)));
    }

    #[test]
    fn invalid_utf8_in_a_document_names_its_line() {
        let mut text = xml::to_string(&sample()).into_bytes();
        // Break the byte after the third newline: the fault is on line 4.
        let at = text
            .iter()
            .enumerate()
            .filter(|(_, &b)| b == b'\n')
            .nth(2)
            .map(|(i, _)| i + 3)
            .unwrap();
        text[at] = 0xFF;
        match from_slice(&text) {
            Err(ProtocolError::Xml { line, message }) => {
                assert_eq!(line, 4, "{message}");
                assert!(message.contains("UTF-8"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        let mut json = json::to_string(&sample()).into_bytes();
        json[1] = 0xC3;
        match from_slice(&json) {
            Err(ProtocolError::Json(m)) => assert!(m.starts_with("line 1: not valid UTF-8"), "{m}"),
            other => panic!("{other:?}"),
        }
    }
}
