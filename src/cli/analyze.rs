//! `elum analyze`: stills (and clips) to a light document.

use super::{output, progress, warn, warning, Stop};
use elumination::analysis::{self, DecodeLimits, Threshold};
use elumination::video::{self, VideoOptions};
use elumination::{AnalyseOptions, LightFormat, Lighting, Reference};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Document format for `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The light XML (docs/protocol.md).
    Xml,
    /// The same content as JSON.
    Json,
}

impl From<Format> for LightFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::Xml => LightFormat::Xml,
            Format::Json => LightFormat::Json,
        }
    }
}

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
    Progress goes to stderr: a bar on a terminal; otherwise a line such as \
    `elum: progress: clip.mp4: 25/250 frames (10 %), 1.2 s so far, about 11 s left` at every \
    tenth of a clip's frames (and of a batch's inputs) and at least every 10 s while it \
    advances. --no-progress or --quiet turns it off.\n\n\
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

    /// Gaussian blur sigma in pixels of the input image (0-1000; 0 turns the blur off); the
    /// analysis scales it to its working image (see docs/analysis.md). Default: 0.3 % of
    /// the input's longest side, so results do not depend on resolution.
    #[arg(long, value_name = "S", value_parser = parse_number, allow_hyphen_values = true)]
    pub sigma: Option<f64>,

    /// Longest side, in pixels (16-16384), of the working image the analysis runs on: inputs
    /// larger than this are area-averaged down to it, smaller ones are analysed as they are.
    /// Default: 512 for stills, 224 for the frames of clips, which keeps analysing every
    /// frame close to the decoding speed (see docs/analysis.md and docs/video.md).
    #[arg(long, value_name = "PIXELS", value_parser = clap::value_parser!(u32))]
    pub working_side: Option<u32>,

    /// Write the stencil preview (the stencil blended over the input) as PNG to FILE. With
    /// several inputs FILE must be an existing directory; each preview is then named
    /// INPUT-STEM.stencil.png inside it.
    #[arg(long, value_name = "FILE")]
    pub stencil: Option<PathBuf>,

    /// Read the light on this subject instead of finding it: a box in pixels of the input
    /// (after EXIF orientation), X,Y its top-left corner (y down), W,H its size. The light
    /// is read on the most salient region inside the box (or the whole box). A box outside
    /// the image is refused.
    #[arg(long, value_name = "X,Y,W,H", value_parser = parse_box, conflicts_with = "subject_mask")]
    pub subject: Option<[u32; 4]>,

    /// Read the light on the subject this mask marks: an image the size of the input, the
    /// subject white (linear luminance above one half) or opaque on transparent. A mask of
    /// another size, or an empty one, is refused.
    #[arg(long, value_name = "MASK")]
    pub subject_mask: Option<PathBuf>,

    /// Refuse images with more pixels than this (checked from the header, before any
    /// allocation).
    #[arg(long, value_name = "N", default_value_t = DecodeLimits::default().max_pixels)]
    pub max_pixels: u64,

    /// Send the document to a running `elum studio`'s live link at HOST:PORT (instead of
    /// standard output; with -o, as well as to the file). The exit status says whether the
    /// studio accepted it; its answer line is printed on stderr.
    #[arg(long, value_name = "HOST:PORT")]
    pub send: Option<String>,

    /// With --send: the studio's token (the one `elum studio --public` printed, or its
    /// --token), sent as the first line `token: TOKEN`.
    #[arg(long, value_name = "TOKEN", requires = "send")]
    pub token: Option<String>,

    /// Do not print warnings (they are still written into the document) or progress.
    #[arg(short, long)]
    pub quiet: bool,

    /// Show no progress: no bar on a terminal, no `elum: progress:` lines otherwise (by
    /// default a line at every tenth of a clip's frames, and at least every 10 s).
    #[arg(long)]
    pub no_progress: bool,

    /// Clips: analyse one frame every MS milliseconds of presentation time (the paper's time
    /// step). Default: every frame.
    #[arg(long, value_name = "MS", value_parser = parse_number, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub step_ms: Option<f64>,

    /// Clips: start at this presentation time, in seconds (seeks, then decodes forward to the
    /// first frame at or after it).
    #[arg(long, value_name = "SECONDS", value_parser = parse_number, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub start: Option<f64>,

    /// Clips: stop before this presentation time, in seconds.
    #[arg(long, value_name = "SECONDS", value_parser = parse_number, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub end: Option<f64>,

    /// Clips: resample the track at F analyses per second (Catmull-Rom splines of theta,
    /// beta and entropy; interpolated samples are marked interpolated="true").
    #[arg(long, value_name = "F", value_parser = parse_number, allow_hyphen_values = true,
          help_heading = "Clips")]
    pub fps: Option<f64>,

    /// Clips: keep the per-frame theta, beta and entropy (no temporal smoothing).
    #[arg(long, help_heading = "Clips")]
    pub no_smoothing: bool,

    /// Clips: hard-cut threshold on the block-luma difference of consecutive frames, in
    /// (0, 1]; 1 turns cut detection off.
    #[arg(long, value_name = "D", value_parser = parse_number,
          allow_hyphen_values = true, default_value_t = video::DEFAULT_CUT_THRESHOLD, help_heading = "Clips")]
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

fn parse_box(s: &str) -> Result<[u32; 4], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let mut out = [0u32; 4];
    if parts.len() != 4 {
        return Err(format!(
            "'{s}' is not X,Y,W,H (four whole numbers of pixels)"
        ));
    }
    for (v, p) in out.iter_mut().zip(&parts) {
        *v = p
            .parse::<u32>()
            .map_err(|_| format!("'{s}' is not X,Y,W,H (four whole numbers of pixels)"))?;
    }
    if out[2] == 0 || out[3] == 0 {
        return Err(format!(
            "'{s}': the box's width and height must be at least 1"
        ));
    }
    Ok(out)
}

fn parse_number(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{s}' is not a finite number")),
    }
}

impl AnalyzeArgs {
    fn options(&self) -> Result<AnalyseOptions, Stop> {
        let defaults = AnalyseOptions::default();
        let subject = match (&self.subject, &self.subject_mask) {
            (Some([x, y, w, h]), _) => analysis::SubjectSpec::Box {
                x: *x,
                y: *y,
                w: *w,
                h: *h,
            },
            (None, Some(path)) => elumination::read_subject_mask(path)?,
            (None, None) => analysis::SubjectSpec::Auto,
        };
        let params = |p: analysis::Params| analysis::Params {
            sigma: self.sigma,
            threshold: self.threshold,
            working_side: self.working_side.or(p.working_side),
            subject: subject.clone(),
        };
        Ok(AnalyseOptions {
            still: params(defaults.still),
            clip: params(defaults.clip),
            limits: DecodeLimits {
                max_pixels: self.max_pixels,
            },
            video: self.video_options(),
            stencil_preview: self.stencil.is_some(),
        })
    }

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
    s.parse::<Threshold>().map_err(|e| e.to_string())
}

fn reference(path: &Path) -> Reference {
    if path.as_os_str() == "-" {
        Reference::StillBytes {
            name: "-".into(),
            bytes: Vec::new(),
        }
    } else {
        Reference::File(path.to_path_buf())
    }
}

/// Warnings printed per input before the rest are only counted (all are in the document).
const WARNINGS_SHOWN: usize = 10;

pub fn run(args: AnalyzeArgs) -> ExitCode {
    super::finish(execute(&args))
}

fn execute(args: &AnalyzeArgs) -> Result<ExitCode, Stop> {
    let mut references: Vec<Reference> = if args.inputs.is_empty() {
        vec![Reference::Default]
    } else {
        args.inputs.iter().map(|p| reference(p)).collect()
    };
    let stdin_count = args.inputs.iter().filter(|p| p.as_os_str() == "-").count();
    if stdin_count > 1 {
        return Err(Stop::Usage(
            "standard input (-) can be named only once".into(),
        ));
    }
    let input_paths: Vec<&Path> = args
        .inputs
        .iter()
        .filter(|p| p.as_os_str() != "-")
        .map(PathBuf::as_path)
        .collect();
    output::refuse_inputs(args.output.as_deref(), &input_paths)?;
    let stencil_target = stencil_target(args, &references, &input_paths)?;
    let options = args.options()?;
    options.validate()?;
    if stdin_count == 1 {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut bytes)
            .map_err(|e| Stop::Failed(elumination::Error::io("standard input", &e)))?;
        for r in &mut references {
            if let Reference::StillBytes { bytes: b, .. } = r {
                *b = std::mem::take(&mut bytes);
            }
        }
    }

    let shown = progress::Analysis::new(!args.quiet && !args.no_progress);
    let results = elumination::analyse_batch(&references, &options, &|p| shown.show(p));
    shown.finish();
    let results = results?;

    let mut doc = Lighting::new(Vec::new());
    let mut failed = 0usize;
    for (reference, result) in references.iter().zip(results) {
        let analysed = match result {
            Ok(a) => a,
            Err(e) => {
                failed += 1;
                super::error(&e);
                continue;
            }
        };
        if !args.quiet {
            let warnings = &analysed.lighting.warnings;
            for w in warnings.iter().take(WARNINGS_SHOWN) {
                warning(w);
            }
            if warnings.len() > WARNINGS_SHOWN {
                warn(
                    Some(&reference.name()),
                    None,
                    &format!(
                        "{} more warnings (all are in the document)",
                        warnings.len() - WARNINGS_SHOWN
                    ),
                );
            }
        }
        if let (Some(target), Some(preview)) = (&stencil_target, &analysed.stencil_preview) {
            let written = elumination::encode_png(preview).and_then(|png| {
                elumination::files::write_atomically(&target.for_input(reference), &png)
                    .map_err(elumination::Error::from)
            });
            if let Err(e) = written {
                failed += 1;
                super::error(&e);
                continue;
            }
        }
        let Lighting {
            analyses,
            cuts,
            warnings,
            ..
        } = analysed.lighting;
        doc.analyses.extend(analyses);
        doc.cuts.extend(cuts);
        doc.warnings.extend(warnings);
    }

    if doc.analyses.is_empty() {
        // Nothing to write: leave any existing output file as it was.
        return Ok(ExitCode::FAILURE);
    }
    let text = elumination::write_lighting(&doc, args.format.into());
    if args.send.is_none() || args.output.is_some() {
        output::write(args.output.as_deref(), text.as_bytes())?;
    }
    if let Some(address) = &args.send {
        let answer = elumination::studio::send(address, args.token.as_deref(), text.as_bytes())?;
        eprintln!("elum: studio {address}: {answer}");
        if !answer.starts_with("ok") {
            return Ok(ExitCode::FAILURE);
        }
    }
    Ok(super::status(failed))
}

/// Where stencil previews go: one file, or one per input inside a directory.
enum StencilTarget {
    File(PathBuf),
    Dir(PathBuf),
}

impl StencilTarget {
    fn for_input(&self, reference: &Reference) -> PathBuf {
        match self {
            StencilTarget::File(p) => p.clone(),
            StencilTarget::Dir(d) => {
                let stem = match reference {
                    Reference::File(p) => p
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_else(|| "input".into()),
                    Reference::Default => "default-still".into(),
                    Reference::StillBytes { .. } => "stdin".into(),
                };
                d.join(format!("{stem}.stencil.png"))
            }
        }
    }
}

fn stencil_target(
    args: &AnalyzeArgs,
    references: &[Reference],
    input_paths: &[&Path],
) -> Result<Option<StencilTarget>, Stop> {
    let Some(path) = &args.stencil else {
        return Ok(None);
    };
    let target = if references.len() > 1 {
        if !path.is_dir() {
            return Err(Stop::Usage(format!(
                "--stencil {}: with several inputs this must be an existing directory",
                path.display()
            )));
        }
        StencilTarget::Dir(path.clone())
    } else {
        StencilTarget::File(path.clone())
    };
    for reference in references {
        let p = target.for_input(reference);
        output::refuse_inputs(Some(&p), input_paths)?;
        if let Some(out) = &args.output {
            if elumination::files::same_file(&p, out) {
                return Err(Stop::Usage(format!(
                    "--stencil {} and -o name the same file",
                    p.display()
                )));
            }
        }
    }
    Ok(Some(target))
}
