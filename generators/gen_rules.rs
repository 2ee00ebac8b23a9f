//! Rewrites `rules/bounce.fcl` and `rules/decision.fcl` from the generator in
//! `src/spice/rules.rs`. Run from the repository root: `cargo run --features generators --bin gen-rules`.

use elumination::spice::rules;
use std::process::ExitCode;

fn main() -> ExitCode {
    let files = [
        ("rules/bounce.fcl", rules::bounce_fcl()),
        ("rules/decision.fcl", rules::decision_fcl()),
    ];
    for (path, text) in files {
        let written = text
            .map_err(|e| e.to_string())
            .and_then(|t| std::fs::write(path, t).map_err(|e| e.to_string()));
        match written {
            Ok(()) => println!("wrote {path}"),
            Err(e) => {
                eprintln!("gen_rules: {path}: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
