//! `elum rig`.

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct RigArgs {}

pub fn run(_args: RigArgs) -> ExitCode {
    eprintln!("elum: 'rig' is not built yet");
    ExitCode::from(2)
}
