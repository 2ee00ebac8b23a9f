//! The input analyser for stills: E-Lumination's stages 1-9, and the light read on the
//! subject (stages 10-12).
//!
//! The pipeline, one module per stage, in the paper's order:
//!
//! 1. `decode`: every still format the `image` crate is built with here, EXIF orientation,
//!    alpha (< 50 %) as background, header-first size limit. Colour becomes linear-light
//!    `f32` RGB (sRGB transfer removed with Eq. 3, `srgb`; float formats are already
//!    linear); 8-bit stills keep their codes and are linearised through a table.
//! 2. `resample`: the still is area-averaged (in linear light) down to the working
//!    resolution (longest side [`WORKING_SIDE`] px, never upscaled).
//! 3. `luminance` then `blur`: Y = 0.2126 R + 0.7152 G + 0.0722 B of the linear working
//!    image, then a separable `f32` Gaussian blur of that one plane. Both steps are linear, so
//!    this is the Y of the paper's blurred channels, at a third of the work. sigma defaults
//!    to [`DEFAULT_SIGMA_FRACTION`] of the input's longest side. The blurred Y is quantised
//!    to 8-bit **linear** Y in [0, 255].
//! 4. `stencil`: Otsu (or fixed) threshold, Y > threshold is foreground; transparent pixels are
//!    always background.
//! 5. `direction`: SAIL's theta (3x3 centres of mass) and beta (runs along the light axis x').
//! 6. `entropy`: normalised Shannon entropy of the whole blurred Y histogram.
//! 7. `colour`: average colour of the chromatic pixels.
//! 8. `hues`: up to five dominant hues from a circular hue histogram.
//! 9. `setup`: three-point (with key/fill ratio) or cross keys.
//!
//! Beside the paper's metrics, which stay exactly as they are, the light is read on the
//! subject (`docs/analysis.md`, "The light on the subject"):
//!
//! 10. [`subject`]: the subject, found (saliency, a centre prior, the lit region) or given.
//! 11. [`illuminant`]: the light's colour by grey-edge colour constancy, as linear RGB,
//!     kelvin and tint.
//! 12. [`shading`]: the key's direction in camera coordinates from the subject's inflated
//!     silhouette, the key/fill ratio, the key and frame levels in EV, the hardness.
//!
//! [`Params::validate`] holds the limits of the parameters ([`SIGMA_MIN`]..[`SIGMA_MAX`],
//! [`WORKING_SIDE_MIN`]..[`WORKING_SIDE_MAX`]); [`analyse`] refuses what it refuses.
//! `docs/analysis.md` documents every unit, convention and cut-off.

pub(crate) mod blur;
pub(crate) mod colour;
pub(crate) mod decode;
pub(crate) mod direction;
pub(crate) mod entropy;
pub(crate) mod hues;
pub mod illuminant;
pub(crate) mod luminance;
pub(crate) mod resample;
pub(crate) mod setup;
pub mod shading;
pub(crate) mod srgb;
pub(crate) mod stencil;
pub mod subject;

use crate::protocol::{
    Analysis, Direction, LightConfidence, StencilInfo, SubjectBox, SubjectBoxSource, SubjectLight,
    ThresholdMethod,
};
pub use subject::{SubjectError, SubjectSpec};

pub use decode::{
    decode_bytes, decode_bytes_for_analysis, decode_file, decode_file_for_analysis, from_rgb8,
    DecodeLimits, Decoded, Pixels,
};
pub use direction::DirectionDetails;
pub use stencil::{stencil_preview, write_stencil_preview, Stencil};

/// The bundled reference still (made by `generators/make_default_still.rs`, see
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
/// by 0.0003 against [`WORKING_SIDE`]; `tests/suite/video/clips.rs` holds rendered spheres to the
/// still analysis of the full frame. Below about 200 px beta drifts (0.92 against 0.86 at
/// 192 px): its runs of at least `direction::MIN_RUN` pixels and its calibration assume a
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

/// Below this direction confidence (and above [`MIN_CONFIDENCE`]) theta is shown as a weak,
/// uncertain direction: the contact sheet and the studio say so beside the figure.
pub const WEAK_CONFIDENCE: f64 = 0.1;

/// Below this confidence the direction read on the subject is replaced by the paper's theta
/// and beta (with a warning).
pub const MIN_LIGHT_CONFIDENCE: f64 = 0.15;

/// How the stencil threshold is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Threshold {
    /// Otsu's method on the histogram of the blurred 8-bit Y.
    #[default]
    Auto,
    /// A fixed level: pixels with Y > level are foreground.
    Fixed(u8),
}

impl std::str::FromStr for Threshold {
    type Err = ParamError;

    /// `auto` (or `otsu`, any case) for [`Threshold::Auto`], a level from 0 to 255 for
    /// [`Threshold::Fixed`]: the `--threshold` syntax.
    fn from_str(s: &str) -> Result<Threshold, ParamError> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("auto") || t.eq_ignore_ascii_case("otsu") {
            return Ok(Threshold::Auto);
        }
        t.parse::<u8>()
            .map(Threshold::Fixed)
            .map_err(|_| ParamError::Threshold(s.to_string()))
    }
}

/// Smallest user-given Gaussian sigma, input pixels: 0 turns the blur off.
pub const SIGMA_MIN: f64 = 0.0;
/// Largest user-given Gaussian sigma, input pixels (a fifth of an 8K frame's width: far
/// beyond any useful blur, and a bound on the kernel's size).
pub const SIGMA_MAX: f64 = 1000.0;
/// Smallest working side, pixels. Below it SAIL's 3x3 windows and 9-pixel runs see too few
/// pixels to measure anything (beta drifts already below about 200 px, see
/// [`CLIP_WORKING_SIDE`]).
pub const WORKING_SIDE_MIN: u32 = 16;
/// Largest working side, pixels (a 16K image: the working image's buffers stay bounded).
pub const WORKING_SIDE_MAX: u32 = 16384;

/// An analysis parameter outside its range. The Display names the parameter as the CLI flag
/// does (`sigma`, `working-side`, `threshold`), then its range and the value given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error(
        "sigma: must be a number in [{SIGMA_MIN}, {SIGMA_MAX}] input pixels (0: no blur), got {0}"
    )]
    /// A sigma outside [[`SIGMA_MIN`], [`SIGMA_MAX`]] input pixels (or not a number); the value
    /// given.
    Sigma(f64),
    /// A working side outside [`WORKING_SIDE_MIN`] to [`WORKING_SIDE_MAX`] pixels; the value given.
    #[error("working-side: must be {WORKING_SIDE_MIN} to {WORKING_SIDE_MAX} pixels, got {0}")]
    WorkingSide(u32),
    /// A `--threshold` that is neither `auto` nor a level 0-255; the text given.
    #[error("threshold: must be `auto` or a level from 0 to 255, got '{0}'")]
    Threshold(String),
}

impl ParamError {
    /// The parameter's name, as the CLI flag spells it without its dashes.
    pub fn option(&self) -> &'static str {
        match self {
            ParamError::Sigma(_) => "sigma",
            ParamError::WorkingSide(_) => "working-side",
            ParamError::Threshold(_) => "threshold",
        }
    }
}

/// Checks a user-given sigma (input pixels): a number in [[`SIGMA_MIN`], [`SIGMA_MAX`]].
/// 0 is valid and means no blur.
pub fn check_sigma(sigma: f64) -> Result<f64, ParamError> {
    if (SIGMA_MIN..=SIGMA_MAX).contains(&sigma) {
        Ok(sigma)
    } else {
        Err(ParamError::Sigma(sigma))
    }
}

/// Checks a working side (pixels): [`WORKING_SIDE_MIN`] to [`WORKING_SIDE_MAX`].
pub fn check_working_side(side: u32) -> Result<u32, ParamError> {
    if (WORKING_SIDE_MIN..=WORKING_SIDE_MAX).contains(&side) {
        Ok(side)
    } else {
        Err(ParamError::WorkingSide(side))
    }
}

/// Analysis parameters. [`analyse`] refuses parameters that [`Params::validate`] refuses.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Gaussian sigma in **input-image pixels** (after EXIF orientation), in
    /// [[`SIGMA_MIN`], [`SIGMA_MAX`]]. `None` = automatic: [`DEFAULT_SIGMA_FRACTION`] x the
    /// longest side. 0 turns the blur off.
    pub sigma: Option<f64>,
    /// Stencil threshold.
    pub threshold: Threshold,
    /// Longest side of the working image in pixels, [`WORKING_SIDE_MIN`] to
    /// [`WORKING_SIDE_MAX`] (default [`WORKING_SIDE`]); `None` analyses at the input's own
    /// resolution (the 3x3 windows then see a resolution-dependent scale).
    pub working_side: Option<u32>,
    /// Where the subject is (stage 10): found automatically unless the user says.
    pub subject: SubjectSpec,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            sigma: None,
            threshold: Threshold::Auto,
            working_side: Some(WORKING_SIDE),
            subject: SubjectSpec::Auto,
        }
    }
}

impl Params {
    /// Refuses a sigma outside [[`SIGMA_MIN`], [`SIGMA_MAX`]] (negative, not-a-number,
    /// infinite, too large) and a working side outside [`WORKING_SIDE_MIN`] to
    /// [`WORKING_SIDE_MAX`]. Every threshold the type holds is valid.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let Some(sigma) = self.sigma {
            check_sigma(sigma)?;
        }
        if let Some(side) = self.working_side {
            check_working_side(side)?;
        }
        Ok(())
    }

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
    /// Width of the working image, pixels.
    pub width: u32,
    /// Height of the working image, pixels.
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
    /// The file does not exist.
    #[error("no such file")]
    NotFound,
    /// The path names a directory.
    #[error("is a directory, not an image file")]
    IsDirectory,
    /// The file exists but may not be read.
    #[error("permission denied")]
    PermissionDenied,
    /// Any other failure to read the file; the system's message.
    #[error("cannot read: {0}")]
    Io(String),
    /// The file has no bytes.
    #[error("empty file")]
    Empty,
    /// The content is no image format this build decodes.
    #[error("not a recognised image format{}", expected.map(|e| format!(" (the name says {e}, the content is not)")).unwrap_or_default())]
    UnrecognisedFormat {
        /// The format the file's extension names, when it names one.
        expected: Option<&'static str>,
    },
    /// The header gives a width or height of 0.
    #[error("image has zero width or height ({width}x{height})")]
    ZeroSized {
        /// Width from the header, pixels.
        width: u32,
        /// Height from the header, pixels.
        height: u32,
    },
    /// Smaller than 3x3 pixels, too small for the 3x3 windows.
    #[error("image is {width}x{height} pixels: too small to analyse (at least 3x3 needed)")]
    TooSmall {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// More pixels than the decode limit allows (checked on the header, before decoding).
    #[error("image is {width}x{height} pixels, over the limit of {max_pixels} pixels")]
    TooLarge {
        /// Width from the header, pixels.
        width: u32,
        /// Height from the header, pixels.
        height: u32,
        /// The limit, [`DecodeLimits`]' `max_pixels`.
        max_pixels: u64,
    },
    /// The decoder would allocate more than the limits allow; the decoder's message.
    #[error("decoding would need more memory than allowed: {0}")]
    MemoryLimit(String),
    /// The data ends before the image does.
    #[error("truncated {format} data")]
    Truncated {
        /// Name of the image format (`JPEG`, `PNG`, ...).
        format: &'static str,
    },
    /// The data is damaged.
    #[error("corrupt {format} data: {message}")]
    Corrupt {
        /// Name of the image format.
        format: &'static str,
        /// The decoder's account, on one line.
        message: String,
    },
    /// A valid image of a kind the decoder does not support (a colour type, a compression).
    #[error("unsupported {format} image: {message}")]
    Unsupported {
        /// Name of the image format.
        format: &'static str,
        /// The decoder's account, on one line.
        message: String,
    },
    /// An analysis parameter outside its range.
    #[error("invalid parameter {0}")]
    InvalidParams(#[from] ParamError),
    /// A pixel buffer handed in whose length is not 3 samples (or, for a mask, 1) per pixel.
    #[error("the pixel buffer does not match {width}x{height} pixels")]
    BufferSize {
        /// The width the buffer was said to have, pixels.
        width: u32,
        /// The height the buffer was said to have, pixels.
        height: u32,
    },
    /// The stencil preview could not be written; the cause.
    #[error("cannot write stencil preview: {0}")]
    Write(String),
    /// The subject box or mask the user gave is unusable.
    #[error("{0}")]
    Subject(#[from] SubjectError),
}

/// Analyse a decoded still: stages 2-9 (the paper's metrics) and 10-12 (the light on the
/// subject). `source` is the name written into the analysis.
pub fn analyse(
    decoded: &Decoded,
    source: &str,
    params: &Params,
) -> Result<StillReport, AnalysisError> {
    params.validate()?;
    let mut warnings = Vec::new();
    // Everything the user gives or reads in pixels (the size, subject boxes and masks,
    // sigma) is in the still's displayed pixels, also when it was decoded reduced.
    let (input_w, input_h) = decoded.input_size();
    if decoded.width < 3 || decoded.height < 3 || input_w < 3 || input_h < 3 {
        return Err(AnalysisError::TooSmall {
            width: input_w,
            height: input_h,
        });
    }
    params.subject.check(input_w, input_h)?;
    let longest = input_w.max(input_h) as f64;
    let sigma_input = params.sigma.unwrap_or(DEFAULT_SIGMA_FRACTION * longest);
    if decoded.clipped_fraction > 0.01 {
        warnings.push(format!(
            "{:.1} % of the pixels are brighter than 1.0 (HDR) and were clipped",
            decoded.clipped_fraction * 100.0
        ));
    }

    // Stage 2a: working resolution. An opaque 8-bit image already at its working size is
    // read straight from its codes: its linear light is looked up as Y and the colour
    // statistics need it, never stored (a clip frame, reduced while converting, is one).
    let (ww, wh, _) = resample::working_size(input_w, input_h, params.working_side);
    let native = (ww, wh) == (decoded.width as usize, decoded.height as usize);
    let direct = match &decoded.pixels {
        Pixels::Srgb8(codes) if decoded.transparent.is_none() && native => Some(codes.as_slice()),
        _ => None,
    };
    let working = match direct {
        Some(_) => resample::Working {
            width: ww,
            height: wh,
            rgb: Vec::new(),
            opaque: None,
            scale: input_w as f64 / ww as f64,
        },
        None => resample::to_working(decoded, params.working_side),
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
                // Not resampled, 8-bit pixels still have their exact codes.
                let codes = match &decoded.pixels {
                    Pixels::Srgb8(codes) if native => Some(codes.as_slice()),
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

    // Stages 10-12: the light on the subject.
    let light = {
        let lut = srgb::srgb8_lut();
        let from_codes: Vec<f32>;
        let lin: &[f32] = match direct {
            Some(codes) => {
                from_codes = codes.iter().map(|&c| lut[c as usize]).collect();
                &from_codes
            }
            None => &working.rgb,
        };
        let opaque = working.opaque.as_deref();
        read_light(
            lin,
            working.width,
            working.height,
            opaque,
            &params.subject,
            scale,
            &details,
            &mut warnings,
        )
    };

    let analysis = Analysis {
        source: source.to_string(),
        width: input_w,
        height: input_h,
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
        light: Some(light),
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

/// Stages 10-12 alone, on a linear-light picture (`lin`: `w × h` RGB triples, the values an
/// 8-bit image decodes to, in [0, 1]), read as [`analyse`] reads them: the light on the
/// subject `spec` names. The fit reads its preview renders with it. It never falls back to
/// the paper's θ and β (`fallback` is false; a low `confidence.direction` says how little
/// the shading said).
pub fn light_on_linear(
    lin: &[f32],
    w: u32,
    h: u32,
    spec: &SubjectSpec,
) -> Result<SubjectLight, AnalysisError> {
    if w < 3 || h < 3 {
        return Err(AnalysisError::TooSmall {
            width: w,
            height: h,
        });
    }
    if lin.len() != w as usize * h as usize * 3 {
        return Err(AnalysisError::BufferSize {
            width: w,
            height: h,
        });
    }
    spec.check(w, h)?;
    Ok(light_reading(lin, w as usize, h as usize, None, spec, 1.0).0)
}

/// Stages 10-12 on the linear working image: the subject, the illuminant, the key.
#[allow(clippy::too_many_arguments)]
fn read_light(
    lin: &[f32],
    w: usize,
    h: usize,
    opaque: Option<&[bool]>,
    spec: &SubjectSpec,
    scale: f64,
    paper: &DirectionDetails,
    warnings: &mut Vec<String>,
) -> SubjectLight {
    let (mut light, key_confidence) = light_reading(lin, w, h, opaque, spec, scale);
    if key_confidence < MIN_LIGHT_CONFIDENCE {
        let b = paper.beta.clamp(0.0, 1.0);
        let t = paper.theta.to_radians();
        light.direction = [b * t.cos(), b * t.sin(), (1.0 - b * b).sqrt()];
        light.confidence.direction = key_confidence.min(paper.confidence * 0.5);
        light.fallback = true;
        warnings.push(format!(
            "the subject's shading says little about the key (confidence {key_confidence:.2} < {MIN_LIGHT_CONFIDENCE}): its direction falls back to the paper's theta and beta"
        ));
    }
    light
}

/// The light on the subject as the shading reads it (no fallback), and the direction's
/// confidence.
fn light_reading(
    lin: &[f32],
    w: usize,
    h: usize,
    opaque: Option<&[bool]>,
    spec: &SubjectSpec,
    scale: f64,
) -> (SubjectLight, f64) {
    let y = luminance::y_plane(lin);
    let usable = |i: usize| opaque.is_none_or(|o| o[i]);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, v) in y.iter().enumerate() {
        if usable(i) {
            sum += *v as f64;
            n += 1;
        }
    }
    let frame_mean = sum / n.max(1) as f64;
    let ((subject, key), illuminant) = rayon::join(
        || {
            let subject = subject::find(lin, w, h, opaque, spec, scale);
            let key = shading::read_with_colour(&y, Some(lin), w, h, &subject, frame_mean);
            (subject, key)
        },
        || illuminant::estimate(lin, w, h, opaque),
    );
    let [x0, y0, x1, y1] = subject.bbox;
    let light = SubjectLight {
        direction: key.direction,
        key_fill_ratio: key.key_fill_ratio,
        key_level_ev: key.key_level_ev,
        frame_level_ev: key.frame_level_ev,
        hardness: key.hardness,
        rgb: illuminant.rgb,
        kelvin: illuminant.kelvin,
        tint: illuminant.tint,
        confidence: LightConfidence {
            direction: key.direction_confidence,
            key_fill_ratio: key.ratio_confidence,
            key_level: key.level_confidence,
            hardness: key.hardness_confidence,
            colour: illuminant.confidence,
            subject: subject.confidence,
        },
        subject: SubjectBox {
            x: x0 as f64 * scale,
            y: y0 as f64 * scale,
            w: (x1 - x0) as f64 * scale,
            h: (y1 - y0) as f64 * scale,
            source: match subject.source {
                subject::SubjectSource::Auto => SubjectBoxSource::Auto,
                subject::SubjectSource::Box => SubjectBoxSource::Box,
                subject::SubjectSource::Mask => SubjectBoxSource::Mask,
            },
        },
        fallback: false,
    };
    (light, key.direction_confidence)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(w: u32, h: u32) -> Decoded {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 255 / w) as u8, (y * 255 / h) as u8, 40])
        });
        from_rgb8(&img).expect("an RGB image decodes")
    }

    #[test]
    fn limits_are_inclusive_and_name_the_option() {
        assert_eq!(check_sigma(0.0), Ok(0.0));
        assert_eq!(check_sigma(SIGMA_MAX), Ok(SIGMA_MAX));
        assert_eq!(check_working_side(WORKING_SIDE_MIN), Ok(16));
        assert_eq!(check_working_side(WORKING_SIDE_MAX), Ok(16384));
        for bad in [-0.5, 1000.5, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = check_sigma(bad).expect_err("refused");
            assert_eq!(e.option(), "sigma");
            assert!(e.to_string().starts_with("sigma: must be"), "{e}");
            assert!(e.to_string().contains("(0: no blur)"), "{e}");
        }
        for bad in [0, 3, 15, 16385, u32::MAX] {
            let e = check_working_side(bad).expect_err("refused");
            assert_eq!(e, ParamError::WorkingSide(bad));
            assert_eq!(
                e.to_string(),
                format!("working-side: must be 16 to 16384 pixels, got {bad}")
            );
        }
    }

    #[test]
    fn params_validate_every_field() {
        assert_eq!(Params::default().validate(), Ok(()));
        assert_eq!(Params::for_clips().validate(), Ok(()));
        let native = Params {
            working_side: None,
            sigma: Some(0.0),
            ..Params::default()
        };
        assert_eq!(native.validate(), Ok(()));
        let p = Params {
            sigma: Some(-1.0),
            ..Params::default()
        };
        assert_eq!(p.validate(), Err(ParamError::Sigma(-1.0)));
        let p = Params {
            working_side: Some(8),
            ..Params::default()
        };
        assert_eq!(p.validate(), Err(ParamError::WorkingSide(8)));
    }

    #[test]
    fn analyse_refuses_invalid_params_with_a_typed_error() {
        let d = still(40, 30);
        for p in [
            Params {
                sigma: Some(f64::NAN),
                ..Params::default()
            },
            Params {
                sigma: Some(2000.0),
                ..Params::default()
            },
            Params {
                working_side: Some(0),
                ..Params::default()
            },
        ] {
            match analyse(&d, "x", &p) {
                Err(AnalysisError::InvalidParams(e)) => {
                    assert!(e.to_string().starts_with(e.option()), "{e}");
                }
                other => panic!("{p:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn sigma_zero_is_no_blur() {
        // A one-pixel checkerboard: any blur at all pulls its levels together, so the
        // unblurred one keeps exactly two levels.
        let img = image::RgbImage::from_fn(32, 32, |x, y| {
            image::Rgb(if (x + y) % 2 == 0 { [220; 3] } else { [30; 3] })
        });
        let d = from_rgb8(&img).unwrap();
        let run = |sigma| {
            analyse(
                &d,
                "x",
                &Params {
                    sigma: Some(sigma),
                    ..Params::default()
                },
            )
            .expect("valid")
        };
        let levels = |r: &StillReport| {
            let mut v: Vec<u32> = r.stencil.y.iter().map(|y| y.to_bits()).collect();
            v.sort_unstable();
            v.dedup();
            v.len()
        };
        let sharp = run(0.0);
        assert_eq!(sharp.working.sigma_input, 0.0);
        assert_eq!(levels(&sharp), 2);
        assert!((sharp.analysis.entropy - 1.0 / 8.0).abs() < 1e-12);
        assert!(levels(&run(1.0)) > 2);
    }

    #[test]
    fn thresholds_parse_as_the_flag_writes_them() {
        assert_eq!("auto".parse::<Threshold>(), Ok(Threshold::Auto));
        assert_eq!("Otsu".parse::<Threshold>(), Ok(Threshold::Auto));
        assert_eq!("0".parse::<Threshold>(), Ok(Threshold::Fixed(0)));
        assert_eq!("255".parse::<Threshold>(), Ok(Threshold::Fixed(255)));
        for bad in ["256", "-1", "bright", ""] {
            let e = bad.parse::<Threshold>().expect_err("refused");
            assert_eq!(e.option(), "threshold");
            assert!(e.to_string().contains(&format!("'{bad}'")), "{e}");
        }
    }

    #[test]
    fn an_extreme_aspect_ratio_is_analysed_or_refused_never_a_panic() {
        for (w, h) in [(2000, 3), (3, 2000), (16384, 4)] {
            let d = still(w, h);
            for side in [Some(WORKING_SIDE_MIN), Some(WORKING_SIDE), None] {
                let p = Params {
                    working_side: side,
                    ..Params::default()
                };
                if let Ok(r) = analyse(&d, "x", &p) {
                    assert!((0.0..=1.0).contains(&r.analysis.entropy));
                }
            }
        }
    }
}
