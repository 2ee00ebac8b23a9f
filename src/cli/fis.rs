//! `elum fis`: export the SPICE fuzzy inference systems (FCL or MATLAB .fis) and evaluate
//! them (JSON on stdout).

use elumination::fuzzy::{fcl, fis, FuzzyError, System};
use elumination::spice::{bounce, decision};
use serde_json::{json, Map, Value};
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
    /// Write to FILE instead of stdout.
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

fn fail(path: Option<&Path>, cause: impl std::fmt::Display) -> ExitCode {
    match path {
        Some(p) => eprintln!("elum: {}: {cause}", p.display()),
        None => eprintln!("elum: {cause}"),
    }
    ExitCode::FAILURE
}

fn load(src: &Source) -> Result<Loaded, ExitCode> {
    if let Some(path) = src.file() {
        let text = std::fs::read_to_string(path).map_err(|e| fail(Some(path), e))?;
        let parsed = if src.fcl.is_some() {
            fcl::parse(&text)
        } else {
            fis::parse(&text)
        };
        return parsed.map(Cow::Owned).map_err(|e| fail(Some(path), e));
    }
    Ok(Cow::Borrowed(match src.system {
        Some(Which::Bounce) => bounce::system(),
        _ => decision::system(),
    }))
}

pub fn run(args: FisArgs) -> ExitCode {
    match args.command {
        FisCommand::Export(a) => export(a),
        FisCommand::Eval(a) => eval(a),
    }
}

fn export(a: ExportArgs) -> ExitCode {
    let loaded = match load(&a.source) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let s: &System = &loaded;
    let text = match a.format {
        Format::Fcl => fcl::write(s),
        Format::Fis => {
            let (text, inexact) = fis::write_checked(s);
            for t in inexact {
                eprintln!("elum: warning: term {t} has no exact .fis shape; written as the trapezoid through its support and core");
            }
            text
        }
    };
    match &a.output {
        Some(path) => match std::fs::write(path, text) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(Some(path), e),
        },
        None => {
            print!("{text}");
            ExitCode::SUCCESS
        }
    }
}

fn eval(a: EvalArgs) -> ExitCode {
    let loaded = match load(&a.source) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let s: &System = &loaded;
    let named: Vec<(&str, f64)> = a.inputs.iter().map(|(n, x)| (n.as_str(), *x)).collect();
    let xs = match s.order_inputs(&named) {
        Ok(xs) => xs,
        Err(e) => {
            let hint = match e {
                FuzzyError::UnknownInput(_) | FuzzyError::MissingInput(_) => {
                    format!(
                        " (system '{}' has inputs: {})",
                        s.name(),
                        s.input_names().join(", ")
                    )
                }
                _ => String::new(),
            };
            return fail(a.source.file(), format!("{e}{hint}"));
        }
    };
    let result = if a.explain {
        s.explain(&xs).map(|e| (e.evaluation.clone(), Some(e)))
    } else {
        s.evaluate(&xs).map(|e| (e, None))
    };
    let (evaluation, explanation) = match result {
        Ok(r) => r,
        Err(e) => return fail(a.source.file(), e),
    };
    let mut inputs = Map::new();
    // The values the system used: clamped where "clamped" says so.
    for (v, x) in s.inputs().iter().zip(&xs) {
        let used = evaluation
            .clamped
            .iter()
            .find(|c| c.input == v.name)
            .map_or(*x, |c| c.used);
        inputs.insert(v.name.clone(), json!(used));
    }
    let mut outputs = Map::new();
    for (v, z) in s.outputs().iter().zip(&evaluation.outputs) {
        outputs.insert(v.name.clone(), json!(z));
    }
    let mut doc = json!({
        "system": s.name(),
        "inputs": inputs,
        "outputs": outputs,
        "fired_rules": evaluation.fired_rules,
        "clamped": evaluation.clamped,
        "warnings": evaluation.warnings,
    });
    if let (Some(e), Some(obj)) = (explanation, doc.as_object_mut()) {
        let rules: Vec<Value> = e
            .fired
            .iter()
            .map(|r| json!({"number": r.number, "rule": r.text, "strength": r.strength}))
            .collect();
        let mut act = Map::new();
        for (v, levels) in s.outputs().iter().zip(&e.activations) {
            let mut m = Map::new();
            for (t, a) in v.terms.iter().zip(levels) {
                m.insert(t.name.clone(), json!(a));
            }
            act.insert(v.name.clone(), Value::Object(m));
        }
        obj.insert("rules".into(), Value::Array(rules));
        obj.insert("activations".into(), Value::Object(act));
    }
    for w in &evaluation.warnings {
        eprintln!("elum: warning: {w}");
    }
    for c in &evaluation.clamped {
        eprintln!(
            "elum: warning: input '{}' = {} is outside its range; clamped to {}",
            c.input, c.given, c.used
        );
    }
    match serde_json::to_string_pretty(&doc) {
        Ok(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => fail(None, e),
    }
}
