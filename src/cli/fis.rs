//! `elum fis`.

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct FisArgs {}

pub fn run(_args: FisArgs) -> ExitCode {
    eprintln!("elum: 'fis' is not built yet");
    ExitCode::from(2)
}
