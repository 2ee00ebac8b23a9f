//! `elum studio`: the studio's servers (docs/studio.md). So far the live link and the HTTP
//! API; the browser page is to come (issue 13).

use super::Stop;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::Arc;

/// Run the studio: the live link that `elum analyze --send` talks to, and the HTTP API.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "The live link takes one light document (XML or JSON) per TCP connection, \
read to end of file, and answers one line: `ok: SUMMARY` or `error: CAUSE`. GET \
/api/lighting returns the last accepted document as JSON (404 before any). There is no \
authentication: both bind to loopback unless --public is given. docs/studio.md.\n\n\
Examples:\n  elum studio\n  elum analyze photo.jpg --send 127.0.0.1:7878\n  \
curl http://127.0.0.1:8080/api/lighting"
)]
pub struct StudioArgs {
    /// Address of the live link (TCP).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:7878")]
    pub tcp: SocketAddr,

    /// Address of the HTTP API.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,

    /// Allow addresses other than loopback (anyone who can reach them can send documents:
    /// there is no authentication).
    #[arg(long)]
    pub public: bool,

    /// Largest document accepted, in MiB (1-1024).
    #[arg(long, value_name = "MIB", default_value_t = 16)]
    pub max_document_mib: usize,
}

pub fn run(args: StudioArgs) -> ExitCode {
    super::finish(execute(&args))
}

fn execute(args: &StudioArgs) -> Result<ExitCode, Stop> {
    for (flag, a) in [("--tcp", args.tcp), ("--http", args.http)] {
        if !a.ip().is_loopback() {
            if !args.public {
                return Err(Stop::Usage(format!(
                    "{flag}: {a} is not a loopback address; the studio has no authentication, \
                     so pass --public to serve it there"
                )));
            }
            super::warn(
                None,
                None,
                &format!("{flag} {a}: serving beyond this machine, with no authentication"),
            );
        }
    }
    if !(1..=1024).contains(&args.max_document_mib) {
        return Err(Stop::Usage(format!(
            "--max-document-mib: {} is not 1 to 1024",
            args.max_document_mib
        )));
    }
    let config = elumination::studio::Config {
        tcp: args.tcp,
        http: args.http,
        limits: elumination::studio::Limits {
            max_document: args.max_document_mib * 1024 * 1024,
            ..elumination::studio::Limits::default()
        },
    };
    let log: Arc<dyn Fn(String) + Send + Sync> =
        Arc::new(|line| super::warn(Some("studio"), None, &line));
    elumination::run_studio(
        &config,
        |at| {
            // The addresses, machine-readable, on stdout; people read them too.
            println!("elum studio: live link on tcp://{}", at.tcp);
            println!("elum studio: HTTP API on http://{}/api/lighting", at.http);
        },
        log,
    )?;
    Ok(ExitCode::SUCCESS)
}
