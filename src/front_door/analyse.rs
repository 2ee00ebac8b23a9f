//! References (stills, clips, the bundled still), their analysis, and the light documents
//! that carry it (light XML or JSON).

use crate::analysis::{self, DecodeLimits, Params};
use crate::error::{Error, Result};
use crate::protocol::{self, Lighting, Warning};
#[cfg(feature = "video")]
use crate::video::{self, MediaKind, VideoError, VideoOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A reference whose lighting is to be read.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// A file: a still or a clip, told apart by its content (never by its name).
    File(PathBuf),
    /// The bytes of a still (an upload, standard input), with the name to report it under.
    StillBytes {
        /// The name written into the analysis as its `source`.
        name: String,
        /// The encoded still (any format the decoder reads).
        bytes: Vec<u8>,
    },
    /// The bundled default still ([`analysis::DEFAULT_STILL`]).
    Default,
}

impl Reference {
    /// The name the reference is reported under: the path as given, the given name, or
    /// [`analysis::DEFAULT_STILL_NAME`].
    pub fn name(&self) -> String {
        match self {
            Reference::File(p) => p.display().to_string(),
            Reference::StillBytes { name, .. } => name.clone(),
            Reference::Default => analysis::DEFAULT_STILL_NAME.to_string(),
        }
    }
}

/// What a reference is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceKind {
    /// One image: one analysis.
    Still,
    /// A video: a timed light track.
    Clip,
}

/// What probing a file found, before any decoding.
enum Probe {
    Still,
    // Without the `video` feature every file is probed as a still.
    #[cfg_attr(not(feature = "video"), allow(dead_code))]
    Clip,
    /// Neither the image crate nor FFmpeg recognised it; the still decoder then gives the
    /// precise cause (missing, empty, a directory, ...), or FFmpeg's reason when it only
    /// says "not an image".
    #[cfg(feature = "video")]
    Unknown(VideoError),
}

#[cfg(not(feature = "video"))]
fn probe(_path: &Path) -> Probe {
    Probe::Still
}

#[cfg(feature = "video")]
fn probe(path: &Path) -> Probe {
    if !path.is_file() {
        return Probe::Still;
    }
    match video::probe(path) {
        Ok(MediaKind::Still { .. }) => Probe::Still,
        // FFmpeg's image demuxers (image2, png_pipe, ...) open stills too: those go to the
        // still decoder, which knows more about them.
        Ok(MediaKind::Video(info))
            if info.container == "image2" || info.container.ends_with("_pipe") =>
        {
            Probe::Still
        }
        Ok(MediaKind::Video(_)) => Probe::Clip,
        Err(e) => Probe::Unknown(e),
    }
}

/// Whether `path` holds a still or a clip, by content: the image crate's magic bytes first,
/// then libavformat. A file that is neither gives the still decoder's or FFmpeg's cause.
pub fn reference_kind(path: &Path) -> Result<ReferenceKind> {
    let file = path.display().to_string();
    match probe(path) {
        Probe::Clip => Ok(ReferenceKind::Clip),
        Probe::Still if path.is_file() => Ok(ReferenceKind::Still),
        Probe::Still => match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(Error::Analysis {
                file,
                source: analysis::AnalysisError::IsDirectory,
            }),
            Ok(_) => Ok(ReferenceKind::Still),
            Err(e) => Err(Error::io(file, &e)),
        },
        #[cfg(feature = "video")]
        Probe::Unknown(source) => Err(Error::Video { file, source }),
    }
}

/// A subject mask from an image file (`--subject-mask`): a pixel belongs to the subject when
/// it is opaque and its linear luminance is above one half (white on black, or any mask
/// with transparency). Its size must be the reference's (checked when analysing).
pub fn read_subject_mask(path: &Path) -> Result<analysis::SubjectSpec> {
    let file = path.display().to_string();
    let decoded = analysis::decode_file(path, &DecodeLimits::default()).map_err(|source| {
        Error::Analysis {
            file: file.clone(),
            source,
        }
    })?;
    let luma = |i: usize| -> f32 {
        let rgb = match &decoded.pixels {
            analysis::Pixels::Srgb8(c) => {
                [c[3 * i], c[3 * i + 1], c[3 * i + 2]].map(crate::common::colour::srgb8_to_linear)
            }
            analysis::Pixels::Linear(v) => [v[3 * i], v[3 * i + 1], v[3 * i + 2]],
        };
        analysis::luminance::luminance(rgb)
    };
    let n = decoded.width as usize * decoded.height as usize;
    let pixels: Vec<bool> = (0..n)
        .map(|i| decoded.transparent.as_ref().is_none_or(|t| !t[i]) && luma(i) > 0.5)
        .collect();
    let spec = analysis::SubjectSpec::Mask {
        width: decoded.width,
        height: decoded.height,
        pixels: std::sync::Arc::new(pixels),
    };
    spec.check(decoded.width, decoded.height)
        .map_err(|e| Error::Analysis {
            file,
            source: e.into(),
        })?;
    Ok(spec)
}

/// How references are analysed.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyseOptions {
    /// Parameters for stills (working side [`analysis::WORKING_SIDE`] by default).
    pub still: Params,
    /// Parameters for the frames of clips (working side [`analysis::CLIP_WORKING_SIDE`]).
    pub clip: Params,
    /// Limits checked from an image's header before anything is allocated.
    pub limits: DecodeLimits,
    /// How clips are sampled, cut and smoothed.
    #[cfg(feature = "video")]
    pub video: VideoOptions,
    /// Also make the stencil preview of each still ([`Analysed::stencil_preview`]).
    pub stencil_preview: bool,
}

impl Default for AnalyseOptions {
    fn default() -> Self {
        AnalyseOptions {
            still: Params::default(),
            clip: Params::for_clips(),
            limits: DecodeLimits::default(),
            #[cfg(feature = "video")]
            video: VideoOptions::default(),
            stencil_preview: false,
        }
    }
}

impl AnalyseOptions {
    /// Refuse option values the analysis cannot use, naming the option.
    pub fn validate(&self) -> Result<()> {
        for p in [&self.still, &self.clip] {
            p.validate().map_err(param_error)?;
        }
        if self.limits.max_pixels == 0 {
            return Err(Error::invalid_option("max-pixels", "must be at least 1"));
        }
        #[cfg(feature = "video")]
        self.video.validate().map_err(|e| match e {
            VideoError::InvalidOption { name, message } => Error::invalid_option(name, message),
            VideoError::InvalidParams(e) => param_error(e),
            e => Error::invalid_option("video", e),
        })?;
        Ok(())
    }
}

/// A parameter the analysis refuses, as the option it names (its Display starts with the
/// name; the message is what follows).
fn param_error(e: analysis::ParamError) -> Error {
    let text = e.to_string();
    let prefix = format!("{}: ", e.option());
    let message = text.strip_prefix(&prefix).unwrap_or(&text).to_string();
    Error::invalid_option(e.option(), message)
}

/// What the analysis of one reference gave.
#[derive(Debug, Clone)]
pub struct Analysed {
    /// One analysis for a still; the timed track, cuts and warnings for a clip. Warnings of
    /// a still are in `lighting.warnings` too.
    pub lighting: Lighting,
    /// Whether the reference was a still or a clip.
    pub kind: ReferenceKind,
    /// The stencil preview (the stencil blended over the still), when asked for.
    pub stencil_preview: Option<image::RgbImage>,
    /// The still itself as the analyser decoded it (8-bit sRGB, EXIF orientation applied),
    /// when the stencil preview is asked for (the contact sheet shows both).
    pub picture: Option<image::RgbImage>,
}

/// Progress of [`analyse`] and [`analyse_batch`], for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress<'a> {
    /// `done` of the batch's `total` stills are analysed.
    Stills {
        /// Stills analysed so far.
        done: usize,
        /// Stills in the batch.
        total: usize,
    },
    /// Frames of one clip (named as its reference).
    #[cfg(feature = "video")]
    Clip {
        /// The clip's reference name.
        reference: &'a str,
        /// How far the clip's decoding and analysis have come.
        progress: video::Progress,
    },
    /// A clip's analysis ended (successfully or not).
    ClipDone {
        /// The clip's reference name.
        reference: &'a str,
    },
}

/// Read the lighting of one reference: a still gives one analysis, a clip a light track.
///
/// ```
/// use elumination::{analyse, AnalyseOptions, Reference, ReferenceKind};
///
/// let analysed = analyse(&Reference::Default, &AnalyseOptions::default())?;
/// assert_eq!(analysed.kind, ReferenceKind::Still);
/// let a = &analysed.lighting.analyses[0];
/// assert!((0.0..360.0).contains(&a.direction.theta));
/// assert!((0.0..=1.0).contains(&a.entropy));
/// # Ok::<(), elumination::Error>(())
/// ```
pub fn analyse(reference: &Reference, options: &AnalyseOptions) -> Result<Analysed> {
    analyse_with_progress(reference, options, &|_| {})
}

/// [`analyse`], reporting progress (frames of a clip) to `progress`.
pub fn analyse_with_progress(
    reference: &Reference,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    options.validate()?;
    analyse_checked(reference, options, progress)
}

fn analyse_checked(
    reference: &Reference,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    match reference {
        Reference::File(path) => match probe(path) {
            Probe::Clip => analyse_clip(path, options, progress),
            Probe::Still => analyse_still(reference, options),
            #[cfg(feature = "video")]
            Probe::Unknown(video_error) => match analyse_still(reference, options) {
                // Not an image: say that it is no video either, with FFmpeg's reason.
                Err(Error::Analysis {
                    file,
                    source: analysis::AnalysisError::UnrecognisedFormat { .. },
                }) => Err(Error::Video {
                    file,
                    source: video_error,
                }),
                other => other,
            },
        },
        _ => analyse_still(reference, options),
    }
}

/// Analyse several references: stills in parallel, then clips one after another (each
/// already decodes and analyses in parallel). One result per reference, in order; a failed
/// reference does not stop the others.
pub fn analyse_batch(
    references: &[Reference],
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Vec<Result<Analysed>>> {
    options.validate()?;
    let clips: Vec<bool> = references
        .par_iter()
        .map(|r| matches!(r, Reference::File(p) if matches!(probe(p), Probe::Clip)))
        .collect();
    let total = clips.iter().filter(|c| !**c).count();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<Option<Result<Analysed>>> = references
        .par_iter()
        .zip(clips.par_iter())
        .map(|(r, &clip)| {
            if clip {
                return None;
            }
            let result = analyse_checked(r, options, progress);
            let done = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(Progress::Stills { done, total });
            Some(result)
        })
        .collect();
    for ((r, &clip), slot) in references.iter().zip(&clips).zip(results.iter_mut()) {
        if clip {
            *slot = Some(analyse_checked(r, options, progress));
        }
    }
    Ok(results.into_iter().flatten().collect())
}

fn analyse_still(reference: &Reference, options: &AnalyseOptions) -> Result<Analysed> {
    let name = reference.name();
    let failed = |source| Error::Analysis {
        file: name.clone(),
        source,
    };
    // The analysis alone needs no more pixels than its working image: a large JPEG is
    // decoded DCT-scaled (`analysis::decode_file_for_analysis`). The stencil preview and the
    // picture (the contact sheet, the studio) show the still at its own size.
    let limits = &options.limits;
    let decoded = if options.stencil_preview {
        match reference {
            Reference::Default => analysis::decode_bytes(analysis::DEFAULT_STILL, limits),
            Reference::StillBytes { bytes, .. } => analysis::decode_bytes(bytes, limits),
            Reference::File(p) => analysis::decode_file(p, limits),
        }
    } else {
        let side = options.still.working_side;
        match reference {
            Reference::Default => {
                analysis::decode_bytes_for_analysis(analysis::DEFAULT_STILL, limits, side)
            }
            Reference::StillBytes { bytes, .. } => {
                analysis::decode_bytes_for_analysis(bytes, limits, side)
            }
            Reference::File(p) => analysis::decode_file_for_analysis(p, limits, side),
        }
    }
    .map_err(failed)?;
    let report = analysis::analyse(&decoded, &name, &options.still).map_err(failed)?;
    let (stencil_preview, picture) = if options.stencil_preview {
        let preview = analysis::stencil_preview(&decoded, &report).map_err(failed)?;
        let samples = decoded.pixels.len();
        let bytes = (0..samples).map(|i| decoded.pixels.srgb8(i)).collect();
        let picture = image::RgbImage::from_raw(decoded.width, decoded.height, bytes);
        (Some(preview), picture)
    } else {
        (None, None)
    };
    let mut lighting = Lighting::new(vec![report.analysis]);
    lighting.warnings = report
        .warnings
        .into_iter()
        .map(|message| Warning {
            source: name.clone(),
            time: None,
            message,
        })
        .collect();
    Ok(Analysed {
        lighting,
        kind: ReferenceKind::Still,
        stencil_preview,
        picture,
    })
}

/// Without the `video` feature nothing is probed as a clip; this is never reached.
#[cfg(not(feature = "video"))]
fn analyse_clip(
    path: &Path,
    _options: &AnalyseOptions,
    _progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    Err(Error::Io {
        file: path.display().to_string(),
        cause: "is a clip, and this build reads stills only (the `video` feature is off)".into(),
    })
}

#[cfg(feature = "video")]
fn analyse_clip(
    path: &Path,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    let name = path.display().to_string();
    let result = video::analyse_clip(path, &options.video, &options.clip, &mut |p| {
        progress(Progress::Clip {
            reference: &name,
            progress: p,
        })
    });
    progress(Progress::ClipDone { reference: &name });
    let outcome = result.map_err(|source| Error::Video {
        file: name.clone(),
        source,
    })?;
    Ok(Analysed {
        lighting: outcome.lighting,
        kind: ReferenceKind::Clip,
        stencil_preview: None,
        picture: None,
    })
}

/// The two forms of the light document (docs/protocol.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LightFormat {
    /// The light XML.
    Xml,
    /// The same content as JSON.
    Json,
}

/// A light document as text in the chosen form.
pub fn write_lighting(doc: &Lighting, format: LightFormat) -> String {
    match format {
        LightFormat::Xml => protocol::xml::to_string(doc),
        LightFormat::Json => protocol::json::to_string(doc),
    }
}

/// Read a light document (XML or JSON, told apart by content) from bytes; `name` is the
/// file name errors carry. A still, a clip or other binary data is refused with a message
/// that says what it is.
pub fn read_lighting_bytes(name: &str, bytes: &[u8]) -> Result<Lighting> {
    protocol::from_slice(bytes).map_err(|source| Error::Lighting {
        file: name.to_string(),
        source,
    })
}

/// Read a light document from a file ([`read_lighting_bytes`]).
pub fn read_lighting(path: &Path) -> Result<Lighting> {
    read_lighting_bytes(
        &path.display().to_string(),
        &crate::common::files::read(path)?,
    )
}

/// Open a clip to read its frames by time ([`clip_frame`]).
#[cfg(feature = "video")]
pub fn open_clip(path: &Path) -> Result<crate::ClipFrames> {
    crate::ClipFrames::open(path).map_err(|source| Error::Video {
        file: path.display().to_string(),
        source,
    })
}

/// The frame `clip` shows at `t` seconds (times must not go backwards between calls).
#[cfg(feature = "video")]
pub fn clip_frame(clip: &mut crate::ClipFrames, path: &Path, t: f64) -> Result<image::RgbImage> {
    clip.at(t).cloned().map_err(|source| Error::Video {
        file: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_reference_names_the_file_and_the_cause() {
        let e = analyse(
            &Reference::File("no/such/still.png".into()),
            &AnalyseOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.file(), Some("no/such/still.png"));
        assert!(!e.is_usage());
        assert!(e.to_string().starts_with("no/such/still.png: "), "{e}");
    }
}
