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
    tune_allocator();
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

/// glibc's allocator, set for this program's buffers (a decoded image, its planes, a
/// frame): blocks under 32 MiB come from the heap, and up to 128 MiB of free heap is kept
/// rather than given back. By default glibc maps every block over its threshold afresh and
/// returns the memory when it is freed, so each still of a batch faulted its buffers in
/// again: 29,000 page faults and 0.12 s of system time for 16 JPEGs, against 7,400 and
/// 0.03 s (`docs/performance.md`, "A batch of stills"). Peak memory grows by 5-9 MB.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune_allocator() {
    // SAFETY: mallopt only sets two of glibc's allocator parameters; it is called first in
    // main, before any other thread exists or anything is allocated by this program.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune_allocator() {}
