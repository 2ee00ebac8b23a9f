//! `elum fis`: export the SPICE fuzzy inference systems (FCL or MATLAB .fis) and evaluate
//! them (JSON on stdout).

use super::{output, warn, Stop};
use elumination::fuzzy::System;
use elumination::{FisFormat, FisRole};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Inspect, evaluate and export the SPICE fuzzy inference systems.
#[derive(clap::Args)]
pub struct FisArgs {
    #[command(subcommand)]
    command: FisCommand,
}

#[derive(clap::Subcommand)]
enum FisCommand {
    /// Write a fuzzy system as FCL (IEC 61131-7) or MATLAB .fis (MATLAB, Octave, fuzzylite);
    /// with --fcl or --fis, convert a file between the two.
    Export(ExportArgs),
    /// Evaluate a fuzzy system and print its outputs as JSON.
    Eval(EvalArgs),
}

/// The built-in SPICE systems.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Which {
    /// FIS 1: colour (0-255), gloss, smoothness (0-100) -> bounce percentage (0-100).
    Bounce,
    /// FIS 2: situation, point_of_view, current_intensity, camera_distance, emotion
    /// (0-100) -> needed_intensity (0-20), spot_angle (0-180 degrees).
    Decision,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Format {
    /// FCL, every method stated explicitly.
    Fcl,
    /// MATLAB Fuzzy Logic Toolbox .fis.
    Fis,
}

#[derive(clap::Args)]
struct Source {
    /// Built-in system to use (its rule base is embedded in elum).
    #[arg(long, value_enum, required_unless_present_any = ["fcl", "fis"])]
    system: Option<Which>,
    /// Read the system from this FCL file instead of the embedded rule base.
    #[arg(long, value_name = "FILE", conflicts_with = "fis")]
    fcl: Option<PathBuf>,
    /// Read the system from this MATLAB .fis file instead of the embedded rule base.
    #[arg(long, value_name = "FILE")]
    fis: Option<PathBuf>,
}

impl Source {
    fn file(&self) -> Option<&Path> {
        self.fcl.as_deref().or(self.fis.as_deref())
    }
}

#[derive(clap::Args)]
struct ExportArgs {
    #[command(flatten)]
    source: Source,
    /// Output format.
    #[arg(long, value_enum, default_value = "fcl")]
    format: Format,
    /// Write to FILE instead of stdout (replaced only once complete; never an input).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

#[derive(clap::Args)]
struct EvalArgs {
    #[command(flatten)]
    source: Source,
    /// An input value, NAME=VALUE; give every input of the system once. Values outside a
    /// variable's range are clamped (and reported in "clamped").
    #[arg(long = "input", short = 'i', value_name = "NAME=VALUE", value_parser = parse_input, required = true)]
    inputs: Vec<(String, f64)>,
    /// Also list the rules that fired with their strengths, strongest first, and each
    /// output term's activation.
    #[arg(long)]
    explain: bool,
}

fn parse_input(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("'{s}' is not NAME=VALUE"))?;
    let x: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("'{value}' is not a number"))?;
    Ok((name.trim().to_string(), x))
}

/// The embedded system, or one read from a file.
type Loaded = Cow<'static, System>;

impl Source {
    fn name(&self) -> String {
        match (self.file(), self.system) {
            (Some(p), _) => p.display().to_string(),
            (None, Some(Which::Bounce)) => "builtin:bounce".into(),
            (None, _) => "builtin:decision".into(),
        }
    }

    fn load(&self) -> Result<Loaded, Stop> {
        if let Some(path) = &self.fcl {
            return Ok(Cow::Owned(elumination::read_fis(
                path,
                Some(FisFormat::Fcl),
            )?));
        }
        if let Some(path) = &self.fis {
            return Ok(Cow::Owned(elumination::read_fis(
                path,
                Some(FisFormat::Fis),
            )?));
        }
        Ok(Cow::Borrowed(match self.system {
            Some(Which::Bounce) => FisRole::Bounce.builtin(),
            _ => FisRole::Decision.builtin(),
        }))
    }
}

pub fn run(args: FisArgs) -> ExitCode {
    super::finish(match args.command {
        FisCommand::Export(a) => export(&a),
        FisCommand::Eval(a) => eval(&a),
    })
}

fn export(a: &ExportArgs) -> Result<ExitCode, Stop> {
    let inputs: Vec<&Path> = a.source.file().into_iter().collect();
    output::refuse_inputs(a.output.as_deref(), &inputs)?;
    let system = a.source.load()?;
    let format = match a.format {
        Format::Fcl => FisFormat::Fcl,
        Format::Fis => FisFormat::Fis,
    };
    let (text, remarks) = elumination::write_fis(&system, format);
    for r in &remarks {
        warn(None, None, r);
    }
    output::write(a.output.as_deref(), text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}

fn eval(a: &EvalArgs) -> Result<ExitCode, Stop> {
    let system = a.source.load()?;
    let report = elumination::evaluate_fis(&a.source.name(), &system, &a.inputs, a.explain)?;
    if let Some(warnings) = report["warnings"].as_array() {
        for w in warnings.iter().filter_map(|w| w.as_str()) {
            warn(None, None, w);
        }
    }
    if let Some(clamped) = report["clamped"].as_array() {
        for c in clamped {
            warn(
                None,
                None,
                &format!(
                    "input '{}' = {} is outside its range; clamped to {}",
                    c["input"].as_str().unwrap_or("?"),
                    c["given"].as_f64().unwrap_or(f64::NAN),
                    c["used"].as_f64().unwrap_or(f64::NAN)
                ),
            );
        }
    }
    let mut text = serde_json::to_string_pretty(&report)
        .map_err(|e| Stop::Usage(format!("cannot write the report: {e}")))?;
    text.push('\n');
    output::stdout(text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}
