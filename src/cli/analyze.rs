//! `elum analyze`: stills (and clips) to a light document.

use super::output::{self, Format, OutputError};
use elumination::analysis::{self, DecodeLimits, Params, Threshold};
use elumination::protocol::{Analysis, Lighting, Warning};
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
    elum analyze photo.jpg --threshold 40 --stencil stencil.png\n\n\
    The light XML is specified in docs/protocol.md."
)]
pub struct AnalyzeArgs {
    /// Stills to analyse (any format the image crate reads: PNG, JPEG, WebP, TIFF, BMP, GIF,
    /// TGA, ICO, PNM, QOI, OpenEXR, Radiance HDR, farbfeld, DDS); `-` reads one from
    /// standard input. None: the bundled default still.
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
    /// foreground), or `auto` for Otsu's method. The chosen value is reported in <Stencil>.
    #[arg(long, value_name = "N|auto", default_value = "auto", value_parser = parse_threshold)]
    pub threshold: Threshold,

    /// Gaussian blur sigma in pixels of the analysis working image (see docs/analysis.md).
    /// Default: scaled to the image size, so results do not depend on resolution.
    #[arg(long, value_name = "S", value_parser = parse_sigma)]
    pub sigma: Option<f64>,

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
}

fn parse_threshold(s: &str) -> Result<Threshold, String> {
    if s.eq_ignore_ascii_case("auto") || s.eq_ignore_ascii_case("otsu") {
        return Ok(Threshold::Auto);
    }
    s.parse::<u8>()
        .map(Threshold::Fixed)
        .map_err(|_| format!("'{s}' is neither `auto` nor a level from 0 to 255"))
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
    warnings: Vec<Warning>,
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
        ..Params::default()
    };
    let limits = DecodeLimits {
        max_pixels: args.max_pixels,
    };

    let progress = super::progress::bar(inputs.len() as u64, "analysing", inputs.len() > 1);
    let results: Vec<Result<Outcome, String>> = inputs
        .par_iter()
        .map(|input| {
            let stencil_path = stencil_target.as_ref().map(|t| t.for_input(input));
            let r = analyse_still(input, &params, &limits, stencil_path.as_deref());
            progress.inc(1);
            r
        })
        .collect();
    progress.finish_and_clear();

    let mut doc = Lighting::new(Vec::new());
    let mut failed = 0usize;
    for (input, result) in inputs.iter().zip(results) {
        match result {
            Ok(outcome) => {
                if !args.quiet {
                    for w in &outcome.warnings {
                        eprintln!("elum: warning: {}: {}", w.source, w.message);
                    }
                }
                doc.analyses.extend(outcome.analyses);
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

fn analyse_still(
    input: &Input,
    params: &Params,
    limits: &DecodeLimits,
    stencil: Option<&Path>,
) -> Result<Outcome, String> {
    let decoded = match input {
        Input::Builtin => analysis::decode_bytes(analysis::DEFAULT_STILL, limits),
        Input::Stdin => {
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut std::io::stdin(), &mut bytes)
                .map_err(|e| format!("cannot read standard input: {e}"))?;
            analysis::decode_bytes(&bytes, limits)
        }
        Input::File(p) => analysis::decode_file(p, limits),
    }
    .map_err(|e| e.to_string())?;
    let label = input.label();
    let report = analysis::analyse(&decoded, &label, params).map_err(|e| e.to_string())?;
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
