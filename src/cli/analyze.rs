//! `elum analyze`: stills (and clips) to a light document.

use super::output::{self, Format, OutputError};
use elumination::analysis::{self, DecodeLimits, Params, Threshold};
use elumination::protocol::{Analysis, Cut, Lighting, Warning};
use elumination::video::{self, MediaKind, VideoError, VideoOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `elum analyze` (the help text is on the subcommand in main.rs).
#[derive(clap::Args)]
#[command(
    after_help = "With no INPUT, analyses the bundled default still. Several inputs are analysed in \
    parallel and written as one <Lighting> document with one <Analysis> each, in the order \
    given. A file that cannot be analysed gets one line on stderr (\"elum: FILE: cause\"); \
    the others are still written.\n\n\
    Exit status: 0 when every input was analysed, 1 when some failed (the document holds \
    the rest) or nothing could be analysed, 2 for a command-line error.\n\n\
    Examples:\n  \
    elum analyze                               # the bundled still, XML on stdout\n  \
    elum analyze photo.jpg --format json       # the same content as JSON\n  \
    elum analyze shots/*.png -o lighting.xml   # a batch, one <Analysis> each\n  \
    elum analyze photo.jpg --threshold 40 --stencil stencil.png\n  \
    elum analyze clip.mp4 --step-ms 100 --fps 25 # a clip: a light track\n  \
    elum analyze clip.mp4 --working-side 512   # clip frames at the stills' size\n\n\
    Clips are recognised by their content (any container and codec FFmpeg decodes) and give \
    one <Analysis> per sampled frame (with time, DeltaTime, frame, segment), <Cut> elements \
    at hard cuts and <Warning>s for damaged data; see docs/video.md.\n\n\
    The light XML is specified in docs/protocol.md."
)]
pub struct AnalyzeArgs {
    /// Stills to analyse (any format the image crate reads: PNG, JPEG, WebP, TIFF, BMP, GIF,
    /// TGA, ICO, PNM, QOI, OpenEXR, Radiance HDR, farbfeld, DDS) or clips (any container and
    /// codec FFmpeg decodes, recognised by content); `-` reads one still from standard input.
    /// None: the bundled default still.
    #[arg(value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,

    /// Write the document to FILE instead of standard output. The file is replaced only
    /// once the document is complete, and never when it is one of the inputs.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// Output format: the light XML, or the same content as JSON.
    #[arg(long, value_enum, default_value_t = Format::Xml)]
    pub format: Format,

    /// Stencil threshold on the 8-bit Y image (0-255; pixels brighter than N are
    /// foreground), or `auto` for Otsu's method. The chosen value is reported in the Stencil element.
    #[arg(long, value_name = "N|auto", default_value = "auto", value_parser = parse_threshold)]
    pub threshold: Threshold,

    /// Gaussian blur sigma in pixels of the analysis working image (see docs/analysis.md).
    /// Default: scaled to the image size, so results do not depend on resolution.
    #[arg(long, value_name = "S", value_parser = parse_sigma)]
    pub sigma: Option<f64>,

    /// Longest side, in pixels (16-16384), of the working image the analysis runs on: inputs
    /// larger than this are area-averaged down to it, smaller ones are analysed as they are.
    /// Default: 512 for stills, 224 for the frames of clips, which keeps analysing every
    /// frame close to the decoding speed (see docs/analysis.md and docs/video.md).
    #[arg(long, value_name = "PIXELS", value_parser = parse_working_side)]
    pub working_side: Option<u32>,

    /// Write the stencil preview (the stencil blended over the input) as PNG to FILE. With
    /// several inputs FILE must be an existing directory; each preview is then named
    /// INPUT-STEM.stencil.png inside it.
    #[arg(long, value_name = "FILE")]
    pub stencil: Option<PathBuf>,

    /// Refuse images with more pixels than this (checked from the header, before any
    /// allocation).
    #[arg(long, value_name = "N", default_value_t = DecodeLimits::default().max_pixels)]
    pub max_pixels: u64,

    /// Do not print warnings (they are still written into the document).
    #[arg(short, long)]
    pub quiet: bool,

    /// Clips: analyse one frame every MS milliseconds of presentation time (the paper's time
    /// step). Default: every frame.
    #[arg(long, value_name = "MS", value_parser = parse_positive, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub step_ms: Option<f64>,

    /// Clips: start at this presentation time, in seconds (seeks, then decodes forward to the
    /// first frame at or after it).
    #[arg(long, value_name = "SECONDS", value_parser = parse_non_negative, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub start: Option<f64>,

    /// Clips: stop before this presentation time, in seconds.
    #[arg(long, value_name = "SECONDS", value_parser = parse_positive, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub end: Option<f64>,

    /// Clips: resample the track at F analyses per second (Catmull-Rom splines of theta,
    /// beta and entropy; interpolated samples are marked interpolated="true").
    #[arg(long, value_name = "F", value_parser = parse_fps, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub fps: Option<f64>,

    /// Clips: keep the per-frame theta, beta and entropy (no temporal smoothing).
    #[arg(long, help_heading = "Clips")]
    pub no_smoothing: bool,

    /// Clips: hard-cut threshold on the block-luma difference of consecutive frames, in
    /// (0, 1]; 1 turns cut detection off.
    #[arg(long, value_name = "D", value_parser = parse_cut_threshold,
          allow_hyphen_values = true, default_value_t = video::cuts::DEFAULT_CUT_THRESHOLD, help_heading = "Clips")]
    pub cut_threshold: f64,

    /// Clips: decode every frame. By default, frames that --step-ms or --start leaves
    /// unanalysed and that no other frame refers to (non-reference B-frames of H.264, HEVC,
    /// MPEG-4 Part 2, ...) are skipped by the decoder: the same analyses, sooner. Cut
    /// detection then compares the decoded frames only, so a cut that falls on a skipped
    /// frame is reported at the next decoded one (encoders with scene-cut detection start
    /// a shot with an I-frame, which is always decoded).
    #[arg(long, help_heading = "Clips")]
    pub decode_every_frame: bool,
}

fn parse_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{s}' is not a finite number")),
    }
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match parse_number(s)? {
        v if v > 0.0 => Ok(v),
        _ => Err(format!("'{s}' must be greater than 0")),
    }
}

fn parse_non_negative(s: &str) -> Result<f64, String> {
    match parse_number(s)? {
        v if v >= 0.0 => Ok(v),
        _ => Err(format!("'{s}' must be 0 or more")),
    }
}

fn parse_fps(s: &str) -> Result<f64, String> {
    match parse_positive(s)? {
        v if v <= 1000.0 => Ok(v),
        _ => Err(format!("'{s}' is more than 1000 per second")),
    }
}

fn parse_cut_threshold(s: &str) -> Result<f64, String> {
    match parse_number(s)? {
        v if v > 0.0 && v <= 1.0 => Ok(v),
        _ => Err(format!("'{s}' is not in (0, 1]")),
    }
}

impl AnalyzeArgs {
    fn video_options(&self) -> VideoOptions {
        VideoOptions {
            step_ms: self.step_ms,
            start: self.start,
            end: self.end,
            fps: self.fps,
            smoothing: !self.no_smoothing,
            cut_threshold: self.cut_threshold,
            decode_every_frame: self.decode_every_frame,
            ..VideoOptions::default()
        }
    }
}

fn parse_threshold(s: &str) -> Result<Threshold, String> {
    if s.eq_ignore_ascii_case("auto") || s.eq_ignore_ascii_case("otsu") {
        return Ok(Threshold::Auto);
    }
    s.parse::<u8>()
        .map(Threshold::Fixed)
        .map_err(|_| format!("'{s}' is neither `auto` nor a level from 0 to 255"))
}

fn parse_working_side(s: &str) -> Result<u32, String> {
    match s.parse::<u32>() {
        Ok(v) if (16..=16384).contains(&v) => Ok(v),
        _ => Err(format!(
            "'{s}' is not a working side from 16 to 16384 pixels"
        )),
    }
}

fn parse_sigma(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1000.0 => Ok(v),
        _ => Err(format!("'{s}' is not a sigma in (0, 1000] pixels")),
    }
}

/// One input as the user named it.
#[derive(Clone)]
enum Input {
    Builtin,
    Stdin,
    File(PathBuf),
}

impl Input {
    fn label(&self) -> String {
        match self {
            Input::Builtin => analysis::DEFAULT_STILL_NAME.to_string(),
            Input::Stdin => "-".to_string(),
            Input::File(p) => p.display().to_string(),
        }
    }
}

/// What one input produced.
struct Outcome {
    analyses: Vec<Analysis>,
    cuts: Vec<Cut>,
    warnings: Vec<Warning>,
}

/// Warnings printed per clip before the rest are only counted (all are in the document).
const CLIP_WARNINGS_SHOWN: usize = 10;

/// What probing says an input is.
enum Kind {
    Still,
    Clip,
    /// Neither the image crate nor FFmpeg recognised it; the still decoder gives the precise
    /// cause (missing, empty, directory, ...) unless it only says "not an image".
    Unknown(VideoError),
}

fn classify(input: &Input) -> Kind {
    let Input::File(path) = input else {
        return Kind::Still;
    };
    if !path.is_file() {
        return Kind::Still;
    }
    match video::probe(path) {
        Ok(MediaKind::Still { .. }) => Kind::Still,
        // FFmpeg's image demuxers (image2, png_pipe, ...) open stills too: those are stills
        // for the still decoder first.
        Ok(MediaKind::Video(info))
            if info.container == "image2" || info.container.ends_with("_pipe") =>
        {
            Kind::Still
        }
        Ok(MediaKind::Video(_)) => Kind::Clip,
        Err(e) => Kind::Unknown(e),
    }
}

pub fn run(args: AnalyzeArgs) -> ExitCode {
    let inputs: Vec<Input> = if args.inputs.is_empty() {
        vec![Input::Builtin]
    } else {
        args.inputs
            .iter()
            .map(|p| {
                if p.as_os_str() == "-" {
                    Input::Stdin
                } else {
                    Input::File(p.clone())
                }
            })
            .collect()
    };
    if inputs.iter().filter(|i| matches!(i, Input::Stdin)).count() > 1 {
        return usage("standard input (-) can be named only once");
    }

    let input_paths: Vec<&Path> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::File(p) => Some(p.as_path()),
            _ => None,
        })
        .collect();
    if let Some(out) = &args.output {
        if let Err(e) = output::refuse_overwriting_inputs(out, &input_paths) {
            return usage(&e.to_string());
        }
    }
    let stencil_target = match stencil_target(&args, &inputs, &input_paths) {
        Ok(t) => t,
        Err(msg) => return usage(&msg),
    };

    let params = Params {
        sigma: args.sigma,
        threshold: args.threshold,
        working_side: Some(args.working_side.unwrap_or(analysis::WORKING_SIDE)),
    };
    let clip_params = Params {
        working_side: Some(args.working_side.unwrap_or(analysis::CLIP_WORKING_SIDE)),
        ..params.clone()
    };
    let limits = DecodeLimits {
        max_pixels: args.max_pixels,
    };

    let video_opts = args.video_options();
    if let Err(e) = video_opts.validate() {
        return usage(&e.to_string());
    }

    let kinds: Vec<Kind> = inputs.par_iter().map(classify).collect();
    let stills = kinds.iter().filter(|k| !matches!(k, Kind::Clip)).count();
    let progress = super::progress::bar(stills as u64, "analysing", stills > 1);
    let mut results: Vec<Option<Result<Outcome, String>>> = inputs
        .par_iter()
        .zip(kinds.par_iter())
        .map(|(input, kind)| {
            if matches!(kind, Kind::Clip) {
                return None;
            }
            let stencil_path = stencil_target.as_ref().map(|t| t.for_input(input));
            let r = analyse_still(input, &params, &limits, stencil_path.as_deref());
            progress.inc(1);
            Some(r.map_err(|failure| match (failure, kind) {
                // Not an image: say that it is no video either, with FFmpeg's reason.
                (StillFailure::Unrecognised(_), Kind::Unknown(e)) => e.to_string(),
                (f, _) => f.to_string(),
            }))
        })
        .collect();
    progress.finish_and_clear();
    // Clips one after another: each already decodes and analyses in parallel.
    for ((input, kind), slot) in inputs.iter().zip(&kinds).zip(results.iter_mut()) {
        if let (Kind::Clip, Input::File(path)) = (kind, input) {
            *slot = Some(analyse_clip(path, &video_opts, &clip_params));
        }
    }

    let mut doc = Lighting::new(Vec::new());
    let mut failed = 0usize;
    for (input, result) in inputs.iter().zip(results) {
        let Some(result) = result else {
            continue;
        };
        match result {
            Ok(outcome) => {
                if !args.quiet {
                    for w in outcome.warnings.iter().take(CLIP_WARNINGS_SHOWN) {
                        match w.time {
                            Some(t) => {
                                eprintln!("elum: warning: {}: at {t:.3} s: {}", w.source, w.message)
                            }
                            None => eprintln!("elum: warning: {}: {}", w.source, w.message),
                        }
                    }
                    if outcome.warnings.len() > CLIP_WARNINGS_SHOWN {
                        eprintln!(
                            "elum: warning: {}: {} more warnings (all are in the document)",
                            input.label(),
                            outcome.warnings.len() - CLIP_WARNINGS_SHOWN
                        );
                    }
                }
                doc.analyses.extend(outcome.analyses);
                doc.cuts.extend(outcome.cuts);
                doc.warnings.extend(outcome.warnings);
            }
            Err(cause) => {
                failed += 1;
                eprintln!("elum: {}: {}", input.label(), cause);
            }
        }
    }

    if doc.analyses.is_empty() {
        // Nothing to write: leave any existing output file as it was.
        return ExitCode::from(1);
    }
    if let Err(e) = output::write_lighting(&doc, args.format, args.output.as_deref()) {
        return write_failed(&e);
    }
    if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Why a still could not be analysed.
enum StillFailure {
    /// The content is no image format the still decoder knows.
    Unrecognised(String),
    Other(String),
}

impl std::fmt::Display for StillFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StillFailure::Unrecognised(m) | StillFailure::Other(m) => f.write_str(m),
        }
    }
}

impl From<String> for StillFailure {
    fn from(m: String) -> Self {
        StillFailure::Other(m)
    }
}

impl From<analysis::AnalysisError> for StillFailure {
    fn from(e: analysis::AnalysisError) -> Self {
        match e {
            analysis::AnalysisError::UnrecognisedFormat { .. } => {
                StillFailure::Unrecognised(e.to_string())
            }
            e => StillFailure::Other(e.to_string()),
        }
    }
}

/// A clip through the video processor, with a progress bar of its frames on a terminal.
fn analyse_clip(path: &Path, opts: &VideoOptions, params: &Params) -> Result<Outcome, String> {
    let label = path.display().to_string();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let result = video::analyse_clip(path, opts, params, &mut |p| {
        let bar = bar
            .get_or_insert_with(|| super::progress::bar(p.total_frames.unwrap_or(0), &label, true));
        bar.set_position(p.frames_decoded + p.frames_skipped);
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let outcome = result.map_err(|e| e.to_string())?;
    Ok(Outcome {
        analyses: outcome.lighting.analyses,
        cuts: outcome.lighting.cuts,
        warnings: outcome.lighting.warnings,
    })
}

fn analyse_still(
    input: &Input,
    params: &Params,
    limits: &DecodeLimits,
    stencil: Option<&Path>,
) -> Result<Outcome, StillFailure> {
    let decoded = match input {
        Input::Builtin => analysis::decode_bytes(analysis::DEFAULT_STILL, limits),
        Input::Stdin => {
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut std::io::stdin(), &mut bytes)
                .map_err(|e| format!("cannot read standard input: {e}"))?;
            analysis::decode_bytes(&bytes, limits)
        }
        Input::File(p) => analysis::decode_file(p, limits),
    }?;
    let label = input.label();
    let report = analysis::analyse(&decoded, &label, params)?;
    if let Some(path) = stencil {
        analysis::write_stencil_preview(&decoded, &report, path)
            .map_err(|e| format!("cannot write the stencil preview {}: {e}", path.display()))?;
    }
    let warnings = report
        .warnings
        .iter()
        .map(|m| Warning {
            source: label.clone(),
            time: None,
            message: m.clone(),
        })
        .collect();
    Ok(Outcome {
        analyses: vec![report.analysis],
        cuts: Vec::new(),
        warnings,
    })
}

/// Where stencil previews go: one file, or one per input inside a directory.
enum StencilTarget {
    File(PathBuf),
    Dir(PathBuf),
}

impl StencilTarget {
    fn for_input(&self, input: &Input) -> PathBuf {
        match self {
            StencilTarget::File(p) => p.clone(),
            StencilTarget::Dir(d) => {
                let stem = match input {
                    Input::File(p) => p
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_else(|| "input".into()),
                    Input::Builtin => "default-still".into(),
                    Input::Stdin => "stdin".into(),
                };
                d.join(format!("{stem}.stencil.png"))
            }
        }
    }
}

fn stencil_target(
    args: &AnalyzeArgs,
    inputs: &[Input],
    input_paths: &[&Path],
) -> Result<Option<StencilTarget>, String> {
    let Some(path) = &args.stencil else {
        return Ok(None);
    };
    let target = if inputs.len() > 1 {
        if !path.is_dir() {
            return Err(format!(
                "--stencil {}: with several inputs this must be an existing directory",
                path.display()
            ));
        }
        StencilTarget::Dir(path.clone())
    } else {
        StencilTarget::File(path.clone())
    };
    for input in inputs {
        let p = target.for_input(input);
        output::refuse_overwriting_inputs(&p, input_paths).map_err(|e| e.to_string())?;
        if let Some(out) = &args.output {
            if output::same_file(&p, out) {
                return Err(format!(
                    "--stencil {} and -o name the same file",
                    p.display()
                ));
            }
        }
    }
    Ok(Some(target))
}

fn usage(msg: &str) -> ExitCode {
    eprintln!("elum: {msg}");
    ExitCode::from(2)
}

fn write_failed(e: &OutputError) -> ExitCode {
    eprintln!("elum: {e}");
    ExitCode::from(1)
}
