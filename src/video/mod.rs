//! The E-Lumination video processor: clips to light tracks.
//!
//! A clip is decoded with FFmpeg (through `ffmpeg-next`), frames are sampled on a
//! presentation-time grid (`--step-ms`), every sampled frame goes through the still analyser
//! in parallel with decoding, hard cuts are detected between consecutive decoded frames, and
//! the per-frame analyses become a light track: a time-ordered list of
//! [`protocol::Analysis`](crate::protocol::Analysis) with time, `DeltaTime`, frame index and
//! segment, optionally smoothed and resampled with Catmull-Rom splines.
//!
//! Modules, in the order data flows through them:
//! - [`probe`]: still or video (by content); opening a clip's container, stream and decoder.
//! - `decode`: demuxing, multithreaded decoding, seeking, skipping unneeded frames.
//! - `convert`: sampled frames to RGB at the analyser's size (`yuv` or swscale), and the
//!   luma signatures of the cut detector.
//! - `sampler`: which decoded frames are analysed (`step_ms`, `start`, `end`).
//! - `cuts`: the hard-cut detector (block-luma frame difference, adaptive threshold).
//! - `pipeline`: decode thread -> bounded channel -> rayon workers -> re-ordering.
//! - `track`: segments, smoothing, setup hysteresis, spline resampling, `DeltaTime`.
//!
//! `docs/video.md` documents the measures, conventions and choices.

pub(crate) mod convert;
pub(crate) mod cuts;
pub(crate) mod decode;
pub(crate) mod encode;
pub(crate) mod frames;
pub(crate) mod pipeline;
pub(crate) mod probe;
pub(crate) mod sampler;
pub(crate) mod track;
pub(crate) mod yuv;

use std::path::Path;

use crate::protocol::{Analysis, Lighting};

pub use cuts::DEFAULT_CUT_THRESHOLD;
pub use encode::{available_codec, MovieWriter, VideoCodec};
pub use frames::ClipFrames;
pub use pipeline::analyse_clip_with;
pub use probe::{probe, MediaKind, VideoInfo};

/// An RGB frame handed to the analyser: 8-bit sRGB (as decoded and converted by FFmpeg),
/// row-major, top row first, no padding.
pub type RgbFrame = image::RgbImage;

/// Errors of the video processor. The Display text is the cause only; the CLI prefixes the
/// file name.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// The file could not be read (the cause).
    #[error("cannot read the file: {0}")]
    Io(String),
    /// Neither an image the `image` crate recognises nor a container FFmpeg opens (FFmpeg's
    /// cause).
    #[error("not a still image, and not a video FFmpeg can read ({0})")]
    NotMedia(String),
    /// A container with no video stream (audio only, say).
    #[error("the file has no video stream")]
    NoVideoStream,
    /// A video codec this FFmpeg build cannot decode (the codec's name).
    #[error("unsupported video codec '{0}': this FFmpeg build has no decoder for it")]
    UnsupportedCodec(String),
    /// The decoder could not be opened (FFmpeg's cause).
    #[error("cannot open the video decoder: {0}")]
    Decoder(String),
    /// A video stream with no frames.
    #[error("zero-length clip: the video stream has no frames")]
    Empty,
    /// Not one frame could be decoded.
    #[error("truncated or corrupt stream: no frame could be decoded ({errors} decoding errors)")]
    Corrupt {
        /// How many decoding errors there were.
        errors: usize,
    },
    #[error(
        "no frame in the requested time range (the clip's frames span {first:.3} s to {last:.3} s)"
    )]
    /// No frame falls between `start` and `end`.
    NothingInRange {
        /// The clip's first frame's presentation time, seconds.
        first: f64,
        /// The clip's last frame's presentation time, seconds.
        last: f64,
    },
    /// No frame was analysed: none was sampled, or the analyser failed on every one (its
    /// first cause).
    #[error("no frame could be analysed: {0}")]
    NothingAnalysed(String),
    /// A [`VideoOptions`] field outside its range: `name` as the CLI flag spells it without
    /// its dashes, `message` the range and the value given.
    #[error("{name}: {message}")]
    InvalidOption {
        /// The option, as its CLI flag without the dashes (`step-ms`, `fps`, ...).
        name: &'static str,
        /// The range and the value given.
        message: String,
    },
    /// An analysis parameter outside its range (see [`crate::analysis::Params::validate`]).
    #[error(transparent)]
    InvalidParams(#[from] crate::analysis::ParamError),
    /// FFmpeg failed while decoding or encoding (its message).
    #[error("FFmpeg error: {0}")]
    Ffmpeg(String),
    /// A failure of this crate rather than of the clip (a decoding thread that stopped or
    /// panicked).
    #[error("internal error: {0}")]
    Internal(String),
}

/// How a clip is sampled and how its track is built.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoOptions {
    /// Analyse one frame every `step_ms` milliseconds of presentation time (the paper's time
    /// step). `None`: every decoded frame.
    pub step_ms: Option<f64>,
    /// First presentation time analysed, seconds from the start of the video stream.
    pub start: Option<f64>,
    /// Frames at or after this time (seconds) are not analysed.
    pub end: Option<f64>,
    /// Resample the track at this many analyses per second with Catmull-Rom splines.
    pub fps: Option<f64>,
    /// Temporal smoothing of theta (circular), beta and entropy. On by default.
    pub smoothing: bool,
    /// Standard deviation of the Gaussian smoothing window, seconds.
    pub smoothing_sigma: f64,
    /// Absolute part of the hard-cut threshold: the block-luma difference (0..1) between two
    /// consecutive frames must exceed it (and 3x the recent average) to count as a cut.
    /// 1.0 turns cut detection off.
    pub cut_threshold: f64,
    /// Decoder threads; 0 lets FFmpeg choose.
    pub decoder_threads: usize,
    /// Decode every frame. By default, when `step_ms` or `start` leaves frames unanalysed,
    /// the decoder skips those that no other frame refers to (non-reference B-frames), which
    /// gives the same analyses faster; cut detection then compares the decoded frames (see
    /// `docs/video.md`, "Skipping frames").
    pub decode_every_frame: bool,
}

impl Default for VideoOptions {
    fn default() -> Self {
        VideoOptions {
            step_ms: None,
            start: None,
            end: None,
            fps: None,
            smoothing: true,
            smoothing_sigma: track::DEFAULT_SMOOTHING_SIGMA,
            cut_threshold: cuts::DEFAULT_CUT_THRESHOLD,
            decoder_threads: 0,
            decode_every_frame: false,
        }
    }
}

/// Largest `fps` of a resampled track.
pub const MAX_FPS: f64 = 1000.0;

/// `Err` naming the option unless `value` is a finite number above 0 (or at 0 when
/// `allow_zero`).
fn check_number(name: &'static str, value: f64, allow_zero: bool) -> Result<(), VideoError> {
    let ok = value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0));
    if ok {
        Ok(())
    } else {
        Err(VideoError::InvalidOption {
            name,
            message: format!(
                "must be a finite number {} 0, got {value}",
                if allow_zero { ">=" } else { ">" }
            ),
        })
    }
}

impl VideoOptions {
    /// Refuses negative, zero (except `start`), not-a-number or infinite values, `fps` above
    /// [`MAX_FPS`], a cut threshold outside (0, 1] and an empty time range, each with a
    /// [`VideoError::InvalidOption`] that names the option as its CLI flag does (`step-ms`,
    /// `start`, `end`, `fps`, `smoothing-sigma`, `cut-threshold`).
    pub fn validate(&self) -> Result<(), VideoError> {
        let optional = [
            ("step-ms", self.step_ms, false),
            ("start", self.start, true),
            ("end", self.end, false),
            ("fps", self.fps, false),
        ];
        for (name, value, allow_zero) in optional {
            if let Some(v) = value {
                check_number(name, v, allow_zero)?;
            }
        }
        check_number("smoothing-sigma", self.smoothing_sigma, false)?;
        if let Some(fps) = self.fps {
            if fps > MAX_FPS {
                return Err(VideoError::InvalidOption {
                    name: "fps",
                    message: format!("must be at most {MAX_FPS}, got {fps}"),
                });
            }
        }
        if !(self.cut_threshold.is_finite()
            && self.cut_threshold > 0.0
            && self.cut_threshold <= 1.0)
        {
            return Err(VideoError::InvalidOption {
                name: "cut-threshold",
                message: format!("must be in (0, 1], got {}", self.cut_threshold),
            });
        }
        if let (Some(start), Some(end)) = (self.start, self.end) {
            if end <= start {
                return Err(VideoError::InvalidOption {
                    name: "end",
                    message: format!("must be after start ({start} s), got {end} s"),
                });
            }
        }
        Ok(())
    }
}

/// Progress of a clip's analysis, reported to the caller's callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    /// Frames decoded so far (all frames, sampled or not, from the start of the range).
    pub frames_decoded: u64,
    /// Frames of the range passed so far without decoding (see
    /// [`VideoOptions::decode_every_frame`]).
    pub frames_skipped: u64,
    /// Sampled frames whose analysis is done.
    pub frames_analysed: u64,
    /// Total frames of the stream, when the container says (or its duration and frame rate
    /// give it); `None` otherwise.
    pub total_frames: Option<u64>,
}

/// What [`analyse_clip_with`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipOutcome {
    /// The track (analyses in time order), the cuts and the warnings.
    pub lighting: Lighting,
    /// Packets or frames the decoder rejected.
    pub decode_errors: usize,
    /// Frames decoded inside the time range.
    pub frames_decoded: u64,
    /// Frames inside the time range the decoder skipped: unanalysed frames no other frame
    /// refers to (see [`VideoOptions::decode_every_frame`]).
    pub frames_skipped: u64,
    /// Frames that went through the still analyser successfully.
    pub frames_analysed: u64,
    /// What the probe found.
    pub info: VideoInfo,
}

/// One analysed frame and the analyser's remarks about it ("no dominant light direction").
#[derive(Debug, Clone, PartialEq)]
pub struct FrameReport {
    /// The frame's analysis.
    pub analysis: Analysis,
    /// The analyser's non-fatal remarks on the frame, one sentence each.
    pub remarks: Vec<String>,
}

/// Reads the lighting of one RGB frame: the still analyser as the video processor sees it.
///
/// Implemented for closures `Fn(&RgbFrame, &str) -> Result<Analysis, String>`; the `&str` is
/// the source name to put into the analysis. The pipeline fills `timing` and `raw` itself,
/// and the track replaces each frame's `setup` with the one chosen from its (smoothed)
/// entropy and the previous frame's setup (`track::select_setups`).
pub trait FrameAnalyser: Sync {
    /// The frame's analysis, `source` written into it as its source name.
    fn analyse_frame(&self, frame: &RgbFrame, source: &str) -> Result<Analysis, String>;

    /// The size a decoded frame of `width` x `height` is converted to before analysis. An
    /// analyser that works at a reduced resolution anyway says so here, and the conversion
    /// (`yuv`, area averaging) does the reduction while converting to RGB, instead of
    /// converting the full frame and reducing it again. Default: the frame's own size.
    fn frame_size(&self, width: u32, height: u32) -> (u32, u32) {
        (width, height)
    }

    /// Analyses a frame converted to [`FrameAnalyser::frame_size`] from a decoded frame of
    /// `original` size, with the analyser's non-fatal remarks. The pipeline writes `original`
    /// into the analysis' width and height, and gathers the remarks of all frames into one
    /// warning per distinct remark.
    fn analyse_scaled(
        &self,
        frame: &RgbFrame,
        source: &str,
        original: (u32, u32),
    ) -> Result<FrameReport, String> {
        let _ = original;
        self.analyse_frame(frame, source)
            .map(|analysis| FrameReport {
                analysis,
                remarks: Vec::new(),
            })
    }
}

impl<F> FrameAnalyser for F
where
    F: Fn(&RgbFrame, &str) -> Result<Analysis, String> + Sync,
{
    fn analyse_frame(&self, frame: &RgbFrame, source: &str) -> Result<Analysis, String> {
        self(frame, source)
    }
}

/// The project's still analyser (`crate::analysis`) as a [`FrameAnalyser`]: stages 2-9 on
/// each frame. Frames larger than the working resolution are reduced to it
/// while they are converted (`yuv`: area averaging of the encoded Y′CbCr planes; the still
/// path averages in linear light, see docs/video.md). The still analyser's per-frame remarks
/// are not repeated for every frame of a clip.
#[derive(Debug, Clone)]
pub struct StillAnalyser {
    /// The still analyser's parameters (by default [`crate::analysis::Params::for_clips`]).
    pub params: crate::analysis::Params,
}

impl Default for StillAnalyser {
    /// The still analyser with the clip defaults ([`crate::analysis::Params::for_clips`]).
    fn default() -> Self {
        StillAnalyser {
            params: crate::analysis::Params::for_clips(),
        }
    }
}

impl StillAnalyser {
    fn run(
        frame: &RgbFrame,
        source: &str,
        params: &crate::analysis::Params,
    ) -> Result<FrameReport, String> {
        let decoded = crate::analysis::from_rgb8(frame).map_err(|e| e.to_string())?;
        crate::analysis::analyse(&decoded, source, params)
            .map(|report| FrameReport {
                analysis: report.analysis,
                remarks: report.warnings,
            })
            .map_err(|e| e.to_string())
    }
}

impl FrameAnalyser for StillAnalyser {
    fn analyse_frame(&self, frame: &RgbFrame, source: &str) -> Result<Analysis, String> {
        Self::run(frame, source, &self.params).map(|r| r.analysis)
    }

    /// The analyser's working resolution (longest side `working_side`, never enlarged).
    fn frame_size(&self, width: u32, height: u32) -> (u32, u32) {
        let longest = width.max(height);
        match self.params.working_side {
            Some(side) if side >= 3 && longest > side => {
                let s = f64::from(side) / f64::from(longest);
                let scaled = |v: u32| ((f64::from(v) * s).round() as u32).clamp(3, side);
                (scaled(width), scaled(height))
            }
            _ => (width, height),
        }
    }

    /// A user-given sigma is in pixels of the decoded frame: rescaled to the reduced frame.
    fn analyse_scaled(
        &self,
        frame: &RgbFrame,
        source: &str,
        original: (u32, u32),
    ) -> Result<FrameReport, String> {
        let longest = original.0.max(original.1);
        let reduced = frame.width().max(frame.height());
        if longest == reduced || longest == 0 {
            return Self::run(frame, source, &self.params);
        }
        let params = crate::analysis::Params {
            sigma: self
                .params
                .sigma
                .map(|s| s * f64::from(reduced) / f64::from(longest)),
            ..self.params.clone()
        };
        Self::run(frame, source, &params)
    }
}

/// Analyses a clip with the project's still analyser: see [`analyse_clip_with`]. Invalid
/// `params` are refused ([`VideoError::InvalidParams`]) before the file is opened.
pub fn analyse_clip(
    path: &Path,
    opts: &VideoOptions,
    params: &crate::analysis::Params,
    progress: &mut dyn FnMut(Progress),
) -> Result<ClipOutcome, VideoError> {
    params.validate()?;
    let analyser = StillAnalyser {
        params: params.clone(),
    };
    analyse_clip_with(path, opts, &analyser, progress)
}

/// The source name used in analyses, cuts and warnings: the path as given.
pub(crate) fn source_name(path: &Path) -> String {
    path.display().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_options_are_valid() {
        assert!(VideoOptions::default().validate().is_ok());
    }

    #[test]
    fn invalid_options_are_refused_with_the_option_name() {
        let base = VideoOptions::default;
        let cases: Vec<(VideoOptions, &str, &str)> = vec![
            (
                VideoOptions {
                    step_ms: Some(0.0),
                    ..base()
                },
                "step-ms",
                "got 0",
            ),
            (
                VideoOptions {
                    step_ms: Some(-5.0),
                    ..base()
                },
                "step-ms",
                "got -5",
            ),
            (
                VideoOptions {
                    fps: Some(f64::NAN),
                    ..base()
                },
                "fps",
                "got NaN",
            ),
            (
                VideoOptions {
                    fps: Some(1000.5),
                    ..base()
                },
                "fps",
                "at most 1000",
            ),
            (
                VideoOptions {
                    start: Some(-1.0),
                    ..base()
                },
                "start",
                ">= 0",
            ),
            (
                VideoOptions {
                    start: Some(2.0),
                    end: Some(2.0),
                    ..base()
                },
                "end",
                "after start (2 s), got 2 s",
            ),
            (
                VideoOptions {
                    end: Some(f64::INFINITY),
                    ..base()
                },
                "end",
                "got inf",
            ),
            (
                VideoOptions {
                    smoothing_sigma: 0.0,
                    ..base()
                },
                "smoothing-sigma",
                "> 0",
            ),
            (
                VideoOptions {
                    cut_threshold: 0.0,
                    ..base()
                },
                "cut-threshold",
                "(0, 1]",
            ),
            (
                VideoOptions {
                    cut_threshold: 1.5,
                    ..base()
                },
                "cut-threshold",
                "got 1.5",
            ),
        ];
        for (opts, option, words) in cases {
            match opts.validate() {
                Err(e @ VideoError::InvalidOption { name, .. }) => {
                    assert_eq!(name, option, "{e}");
                    let text = e.to_string();
                    assert!(text.starts_with(&format!("{option}: must be")), "{text}");
                    assert!(text.contains(words), "{text:?} should say {words}");
                }
                other => panic!("{opts:?}: {other:?}"),
            }
        }
        let ok = VideoOptions {
            start: Some(0.0),
            end: Some(0.5),
            step_ms: Some(0.5),
            fps: Some(MAX_FPS),
            cut_threshold: 1.0,
            ..Default::default()
        };
        assert!(ok.validate().is_ok());
    }

    #[test]
    fn clip_analysis_refuses_invalid_params_before_opening_the_file() {
        let params = crate::analysis::Params {
            sigma: Some(-2.0),
            ..crate::analysis::Params::for_clips()
        };
        let missing = Path::new("/nonexistent/clip.mp4");
        match analyse_clip(missing, &VideoOptions::default(), &params, &mut |_| {}) {
            Err(VideoError::InvalidParams(e)) => assert_eq!(e.option(), "sigma"),
            other => panic!("{other:?}"),
        }
    }
}
