//! `elum analyze`.

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct AnalyzeArgs {}

pub fn run(_args: AnalyzeArgs) -> ExitCode {
    eprintln!("elum: 'analyze' is not built yet");
    ExitCode::from(2)
}
