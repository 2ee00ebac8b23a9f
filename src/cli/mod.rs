//! The one voice of every subcommand: exit statuses, error and warning lines, standard
//! output, files. Each subcommand module parses its flags, calls the library's front door
//! and reports through these functions.
//!
//! - Exit status 0: everything worked (also when standard output was closed early, as by
//!   `| head`); 1: an input or output failed (a batch still writes what it could); 2: a
//!   command-line error (a bad flag value, whether clap or the library refused it).
//! - Errors are one line each on stderr, `elum: FILE: cause`; warnings
//!   `elum: warning: SOURCE: [at T s: ]message`.
//! - Files are written atomically and never over an input ([`elumination::files`]).

pub mod analyze;
pub mod fis;
pub mod render;
pub mod rig;
pub mod studio_cmd;
pub mod study;

mod output;
mod progress;

use elumination::Error;
use std::process::ExitCode;

/// Why a subcommand stopped early.
#[derive(Debug)]
pub enum Stop {
    /// A library error: status 2 for a bad option value, 1 otherwise.
    Failed(Error),
    /// A command-line error found by the subcommand itself (status 2).
    Usage(String),
    /// Standard output was closed by its reader: stop quietly, status 0.
    PipeClosed,
}

impl From<Error> for Stop {
    fn from(e: Error) -> Self {
        Stop::Failed(e)
    }
}

/// The exit status of a subcommand's outcome, printing its error line if any.
pub fn finish(result: Result<ExitCode, Stop>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(Stop::PipeClosed) => ExitCode::SUCCESS,
        Err(Stop::Usage(message)) => {
            eprintln!("elum: {message}");
            ExitCode::from(2)
        }
        Err(Stop::Failed(Error::InvalidOption { option, message })) => {
            // The library names the option as its flag without the dashes.
            eprintln!("elum: --{option}: {message}");
            ExitCode::from(2)
        }
        Err(Stop::Failed(e)) => {
            error(&e);
            ExitCode::FAILURE
        }
    }
}

/// Print one error line.
pub fn error(e: &Error) {
    eprintln!("elum: {e}");
}

/// Print one warning line: `elum: warning: SOURCE: at T s: message` (source and time when
/// known).
pub fn warn(source: Option<&str>, time: Option<f64>, message: &str) {
    let mut line = String::from("elum: warning: ");
    if let Some(s) = source {
        line.push_str(s);
        line.push_str(": ");
    }
    if let Some(t) = time {
        line.push_str(&format!("at {t:.3} s: "));
    }
    line.push_str(message);
    eprintln!("{line}");
}

/// Print one warning of the library: `elum: warning: SOURCE: at T s: message`.
pub fn warning(w: &elumination::protocol::Warning) {
    eprintln!("elum: warning: {w}");
}

/// Refuse a server address beyond this machine unless `public` was given (status 2); warn
/// when serving there. `risk` says what anyone who can reach it could do.
pub fn check_reach(
    flag: &str,
    address: std::net::SocketAddr,
    public: bool,
    risk: &str,
) -> Result<(), Stop> {
    if address.ip().is_loopback() {
        return Ok(());
    }
    if !public {
        return Err(Stop::Usage(format!(
            "{flag}: {address} is not a loopback address; {risk}, so pass --public to serve it \
             there"
        )));
    }
    warn(
        None,
        None,
        &format!("{flag} {address}: serving beyond this machine ({risk})"),
    );
    Ok(())
}

/// A failed batch item counts towards exit status 1; the rest still went out.
pub fn status(failed: usize) -> ExitCode {
    if failed > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
