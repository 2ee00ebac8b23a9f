//! Stages 1-9 of the E-Lumination input analyser (stills).
//!
//! The pipeline, one module per stage, in the paper's order:
//!
//! 1. [`decode`]: every still format the `image` crate is built with here, EXIF orientation,
//!    alpha (< 50 %) as background, header-first size limit. Colour becomes linear-light
//!    `f32` RGB (sRGB transfer removed with Eq. 3; float formats are already linear).
//! 2. [`resample`] then [`blur`]: the still is area-averaged (in linear light) down to the
//!    working resolution (longest side [`WORKING_SIDE`] px, never upscaled), then every
//!    colour channel gets a separable `f32` Gaussian blur. sigma defaults to
//!    [`DEFAULT_SIGMA_FRACTION`] of the input's longest side.
//! 3. [`luminance`]: Y = 0.2126 R + 0.7152 G + 0.0722 B of the blurred linear RGB, quantised to
//!    8-bit **linear** Y in [0, 255].
//! 4. [`stencil`]: Otsu (or fixed) threshold, Y > threshold is foreground; transparent pixels are
//!    always background.
//! 5. [`direction`]: SAIL's theta (3x3 centres of mass) and beta (runs along the light axis x').
//! 6. [`entropy`]: normalised Shannon entropy of the whole blurred Y histogram.
//! 7. [`colour`]: average colour of the chromatic pixels.
//! 8. [`hues`]: up to five dominant hues from a circular hue histogram.
//! 9. [`setup`]: three-point (with key/fill ratio) or cross keys.
//!
//! `docs/analysis.md` documents every unit, convention and cut-off.

pub mod blur;
pub mod colour;
pub mod decode;
pub mod direction;
pub mod entropy;
pub mod hues;
pub mod luminance;
pub mod resample;
pub mod setup;
pub mod srgb;
pub mod stencil;

use crate::protocol::{Analysis, Direction, StencilInfo, ThresholdMethod};

pub use decode::{decode_bytes, decode_file, from_rgb8, DecodeLimits, Decoded, Pixels};
pub use stencil::write_stencil_preview;

/// The bundled reference still (made by `examples/make_default_still.rs`, see
/// `fixtures/README.md`): a ray-cast bust on a floor before a backdrop, warm key from the upper
/// left, dim cool fill from the right.
pub const DEFAULT_STILL: &[u8] = include_bytes!("../../fixtures/stills/default-still.jpg");
/// The source name used for [`DEFAULT_STILL`] in light documents.
pub const DEFAULT_STILL_NAME: &str = "builtin:default-still";

/// Longest side, in pixels, of the working image the analysis runs on (stages 2-9). Larger
/// inputs are area-averaged down to it; smaller ones are analysed at their own size.
pub const WORKING_SIDE: u32 = 512;

/// Longest side of the working image for the frames of a clip (default of
/// [`Params::for_clips`]): a fifth of the still's pixels, so that analysing every frame keeps
/// pace with decoding. On the bench scene theta moves by 0.1 degree, beta by 0.01 and entropy
/// by 0.0003 against [`WORKING_SIDE`]; `tests/video_clips.rs` holds rendered spheres to the
/// still analysis of the full frame. Below about 200 px beta drifts (0.92 against 0.86 at
/// 192 px): its runs of at least [`direction::MIN_RUN`] pixels and its calibration assume a
/// larger image. See docs/video.md.
pub const CLIP_WORKING_SIDE: u32 = 224;

/// Default Gaussian sigma as a fraction of the input's longest side (0.3 %: 5.76 px for a
/// 1920x1080 input, 1.54 working pixels at the default working size).
pub const DEFAULT_SIGMA_FRACTION: f64 = 0.003;

/// Parallel loops over rows hand at least this many rows to each task, and loops over pixels
/// at least [`MIN_PIXELS_PER_TASK`] pixels: a small image (a clip frame at its working size)
/// is then split into a few tasks instead of dozens, whose scheduling and per-task buffers
/// would cost more than they share out.
pub(crate) const MIN_ROWS_PER_TASK: usize = 16;
/// See [`MIN_ROWS_PER_TASK`].
pub(crate) const MIN_PIXELS_PER_TASK: usize = 1 << 14;

/// Below this direction confidence the image is reported as having no dominant light direction.
pub const MIN_CONFIDENCE: f64 = 0.05;

/// How the stencil threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Threshold {
    /// Otsu's method on the histogram of the blurred 8-bit Y.
    #[default]
    Auto,
    /// A fixed level: pixels with Y > level are foreground.
    Fixed(u8),
}

/// Analysis parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Gaussian sigma in **input-image pixels** (after EXIF orientation). `None` = automatic:
    /// [`DEFAULT_SIGMA_FRACTION`] x the longest side. 0 turns the blur off.
    pub sigma: Option<f64>,
    /// Stencil threshold.
    pub threshold: Threshold,
    /// Longest side of the working image in pixels (default [`WORKING_SIDE`]); `None` analyses
    /// at the input's own resolution (the 3x3 windows then see a resolution-dependent scale).
    pub working_side: Option<u32>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            sigma: None,
            threshold: Threshold::Auto,
            working_side: Some(WORKING_SIDE),
        }
    }
}

impl Params {
    /// The defaults for the frames of a clip: as [`Params::default`], with the working side
    /// [`CLIP_WORKING_SIDE`].
    pub fn for_clips() -> Self {
        Params {
            working_side: Some(CLIP_WORKING_SIDE),
            ..Params::default()
        }
    }
}

/// Everything the analysis of one still produced.
#[derive(Debug, Clone)]
pub struct StillReport {
    /// The light-document content (`timing` and `raw` are `None`).
    pub analysis: Analysis,
    /// Non-fatal remarks (no dominant direction, no chromatic pixels, clipped HDR values, ...).
    pub warnings: Vec<String>,
    /// The stencil and blurred Y at working resolution, for [`write_stencil_preview`].
    pub stencil: stencil::Stencil,
    /// Working resolution and the blur actually used.
    pub working: WorkingInfo,
    /// Diagnostics of the direction stage.
    pub direction: direction::DirectionDetails,
}

/// The working image the stages ran on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkingInfo {
    pub width: u32,
    pub height: u32,
    /// Input pixels per working pixel (>= 1).
    pub scale: f64,
    /// Gaussian sigma in input pixels.
    pub sigma_input: f64,
    /// Gaussian sigma in working pixels.
    pub sigma_working: f64,
}

/// Everything that can go wrong decoding or analysing a still. The Display is the cause only;
/// callers prefix the file name.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("no such file")]
    NotFound,
    #[error("is a directory, not an image file")]
    IsDirectory,
    #[error("permission denied")]
    PermissionDenied,
    #[error("cannot read: {0}")]
    Io(String),
    #[error("empty file")]
    Empty,
    #[error("not a recognised image format{}", expected.map(|e| format!(" (the name says {e}, the content is not)")).unwrap_or_default())]
    UnrecognisedFormat { expected: Option<&'static str> },
    #[error("image has zero width or height ({width}x{height})")]
    ZeroSized { width: u32, height: u32 },
    #[error("image is {width}x{height} pixels: too small to analyse (at least 3x3 needed)")]
    TooSmall { width: u32, height: u32 },
    #[error("image is {width}x{height} pixels, over the limit of {max_pixels} pixels")]
    TooLarge {
        width: u32,
        height: u32,
        max_pixels: u64,
    },
    #[error("decoding would need more memory than allowed: {0}")]
    MemoryLimit(String),
    #[error("truncated {format} data")]
    Truncated { format: &'static str },
    #[error("corrupt {format} data: {message}")]
    Corrupt {
        format: &'static str,
        message: String,
    },
    #[error("unsupported {format} image: {message}")]
    Unsupported {
        format: &'static str,
        message: String,
    },
    #[error("invalid parameter: {0}")]
    InvalidParams(String),
    #[error("cannot write stencil preview: {0}")]
    Write(String),
}

/// Analyse a decoded still: stages 2-9. `source` is the name written into the analysis.
pub fn analyse(
    decoded: &Decoded,
    source: &str,
    params: &Params,
) -> Result<StillReport, AnalysisError> {
    let mut warnings = Vec::new();
    if decoded.width < 3 || decoded.height < 3 {
        return Err(AnalysisError::TooSmall {
            width: decoded.width,
            height: decoded.height,
        });
    }
    let longest = decoded.width.max(decoded.height) as f64;
    let sigma_input = match params.sigma {
        None => DEFAULT_SIGMA_FRACTION * longest,
        Some(s) if s.is_finite() && s >= 0.0 => s,
        Some(s) => {
            return Err(AnalysisError::InvalidParams(format!(
                "sigma must be a finite number >= 0, not {s}"
            )))
        }
    };
    if params.working_side == Some(0) {
        return Err(AnalysisError::InvalidParams(
            "working side must be at least 3 pixels".into(),
        ));
    }
    if decoded.clipped_fraction > 0.01 {
        warnings.push(format!(
            "{:.1} % of the pixels are brighter than 1.0 (HDR) and were clipped",
            decoded.clipped_fraction * 100.0
        ));
    }

    // Stage 2a: working resolution. An opaque 8-bit image already at its working size is
    // read straight from its codes: its linear light is looked up as Y and the colour
    // statistics need it, never stored (a clip frame, reduced while converting, is one).
    let (ww, wh, _) = resample::working_size(
        decoded.width,
        decoded.height,
        params.working_side.map(|s| s.max(3)),
    );
    let direct = match &decoded.pixels {
        Pixels::Srgb8(codes)
            if decoded.transparent.is_none()
                && (ww, wh) == (decoded.width as usize, decoded.height as usize) =>
        {
            Some(codes.as_slice())
        }
        _ => None,
    };
    let working = match direct {
        Some(_) => resample::Working {
            width: ww,
            height: wh,
            rgb: Vec::new(),
            opaque: None,
            scale: 1.0,
        },
        None => resample::to_working(decoded, params.working_side.map(|s| s.max(3))),
    };
    let scale = working.scale;
    let sigma_working = sigma_input / scale;

    // Stages 2b-3: the Gaussian blur and Y. Y is taken first and blurred: both are linear,
    // so this is Y of the blurred channels (the paper's order) at a third of the blur's
    // work. Stages 7-8 (colour, on the unblurred working image) are independent of 2b-6
    // and run alongside them.
    let (y, colour) = rayon::join(
        || {
            let y = match direct {
                Some(codes) => luminance::y_plane_srgb8(codes),
                None => luminance::y_plane(&working.rgb),
            };
            blur::blur_plane(
                &y,
                working.opaque.as_deref(),
                working.width,
                working.height,
                sigma_working,
            )
        },
        || match direct {
            Some(codes) => colour::analyse_codes(codes, None),
            None => {
                // At the input's own resolution, 8-bit pixels still have their exact codes.
                let codes = match &decoded.pixels {
                    Pixels::Srgb8(codes) if scale == 1.0 => Some(codes.as_slice()),
                    _ => None,
                };
                colour::analyse_with_codes(&working.rgb, codes, working.opaque.as_deref())
            }
        },
    );

    // Stage 3: the 8-bit levels of Y.
    let y8 = luminance::quantise_plane(&y);

    // Stage 4: stencil.
    let hist = stencil::histogram(&y8, working.opaque.as_deref());
    let (threshold, method) = match params.threshold {
        Threshold::Auto => (stencil::otsu(&hist), ThresholdMethod::Otsu),
        Threshold::Fixed(t) => (t, ThresholdMethod::Fixed),
    };
    let stencil = stencil::Stencil::build_owned(
        &y8,
        y,
        working.opaque.as_deref(),
        working.width,
        working.height,
        threshold,
    );
    let fg_count = stencil.foreground_count();
    let foreground = fg_count as f64 / stencil.foreground.len().max(1) as f64;
    if fg_count == 0 {
        warnings.push(format!(
            "the stencil is empty: no pixel is brighter than the threshold {threshold}"
        ));
    } else if foreground > 0.999 {
        warnings.push(format!(
            "the stencil covers the whole image: every pixel is brighter than the threshold {threshold}"
        ));
    }

    // Stage 5: direction.
    let details = direction::analyse(
        &stencil.y,
        &stencil.foreground,
        working.width,
        working.height,
    );
    let dominant = details.confidence >= MIN_CONFIDENCE && details.windows > 0;
    if !dominant {
        warnings.push(format!(
            "no dominant light direction (confidence {:.3} < {MIN_CONFIDENCE}): theta and beta are not meaningful",
            details.confidence
        ));
    }

    // Stage 6: entropy.
    let entropy = entropy::normalised_entropy(&hist);

    // Stages 7-8: colour (computed above).
    if colour.average.is_none() {
        warnings.push(
            "no chromatic pixels (all grey or black): no average colour or dominant hues".into(),
        );
    }

    // Stage 9: setup.
    let setup = setup::select(entropy, None);

    let analysis = Analysis {
        source: source.to_string(),
        width: decoded.width,
        height: decoded.height,
        timing: None,
        direction: Direction {
            theta: details.theta,
            beta: details.beta,
            confidence: details.confidence,
            dominant,
        },
        entropy,
        stencil: StencilInfo {
            threshold,
            foreground,
            method,
        },
        colour,
        setup,
        raw: None,
    };
    Ok(StillReport {
        analysis,
        warnings,
        stencil,
        working: WorkingInfo {
            width: working.width as u32,
            height: working.height as u32,
            scale,
            sigma_input,
            sigma_working,
        },
        direction: details,
    })
}
