//! `elum`: the command-line front end. All logic lives in the `elumination` library; this
//! binary parses arguments, prints messages and chooses exit codes.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Light 3-D scenes by example: read the lighting of a reference still or clip and build a
/// matching cinematography light rig.
#[derive(Parser)]
#[command(name = "elum", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse stills or clips and write the light XML (or JSON).
    Analyze(cli::analyze::AnalyzeArgs),
    /// Build a light rig for a 3-D scene from a light XML or a reference image/clip.
    Rig(cli::rig::RigArgs),
    /// Render a scene lit by a rig (PNG or linear EXR).
    Render(cli::render::RenderArgs),
    /// Inspect, evaluate and export the SPICE fuzzy inference systems.
    Fis(cli::fis::FisArgs),
    /// The studio's servers: the live link from the analyser and the HTTP API.
    Studio(cli::studio_cmd::StudioArgs),
    /// Mood user studies: statistics (Mann-Whitney U, Wilcoxon) and the paper's Figure 4.
    Study(cli::study::StudyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Analyze(args) => cli::analyze::run(args),
        Command::Rig(args) => cli::rig::run(args),
        Command::Render(args) => cli::render::run(args),
        Command::Fis(args) => cli::fis::run(args),
        Command::Studio(args) => cli::studio_cmd::run(args),
        Command::Study(args) => cli::study::run(args),
    }
}
