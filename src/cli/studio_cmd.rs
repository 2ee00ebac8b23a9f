//! `elum studio`: the paper's Renderer as a local web studio (docs/studio.md): the live
//! link the analyser sends to, and the page with its HTTP API.

use super::Stop;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::Arc;

/// Run the studio: the page (open the HTTP address in a browser), and the live link that
/// `elum analyze --send` talks to.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "The page shows the scene with the rig in three.js (embedded: it works \
offline). A document that arrives over the live link is shown with a summary and applied \
when you click Apply; tweaks (setup, key/fill ratio, theta, beta, colours, alternatives) \
re-rig on the server. A track plays with its timing, beside its clip when the studio can \
read it (the path the analyser wrote, taken from the media directory). Drop a still on the \
page to analyse it. Export the rig as glTF or rig XML, or a rendered snapshot.\n\n\
The live link takes one light document (XML or JSON) per TCP connection, read to end of \
file, and answers one line: `ok: SUMMARY` or `error: CAUSE`. GET /api/lighting returns the \
last accepted document as JSON (404 before any).\n\n\
Access: clips are read only under --media (symbolic links and `..` resolved; anything else \
is refused with 403 and logged). Both ports bind to loopback unless --public is given; with \
--public the studio prints a random token (or takes --token) that the API needs \
(Authorization: Bearer TOKEN or ?token=TOKEN; the printed page URL carries it) and so does \
the live link (elum analyze --send ADDR --token TOKEN). The page answers only to the \
loopback names, its bound address and --allowed-host names (421 otherwise), and refuses \
state-changing requests from another site's pages (403). docs/studio.md.\n\n\
Examples:\n  elum studio --open\n  elum studio --scene set.glb --media shots\n  \
elum analyze photo.jpg --send 127.0.0.1:7878\n  curl http://127.0.0.1:8080/api/lighting\n  \
elum studio --public --http 0.0.0.0:8080 --tcp 0.0.0.0:7878 --allowed-host studio.lan\n  \
elum analyze clip.mp4 --send studio.lan:7878 --token TOKEN"
)]
pub struct StudioArgs {
    /// The scene to light: glTF, GLB or scene XML (default: the bundled room with a bust).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<std::path::PathBuf>,

    /// Open the page in the default browser (xdg-open) once the studio listens.
    #[arg(long)]
    pub open: bool,

    /// Address of the live link (TCP).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:7878")]
    pub tcp: SocketAddr,

    /// Address of the page and its HTTP API.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,

    /// Allow addresses other than loopback. The studio then needs a token on both ports:
    /// --token's, or a random one printed at start with the page's URL.
    #[arg(long)]
    pub public: bool,

    /// The token the API (Authorization: Bearer TOKEN, or ?token=TOKEN) and the live link
    /// (a first line `token: TOKEN`, as `elum analyze --send --token` sends) need. Default:
    /// none on loopback, a random one with --public. 1-256 of A-Z a-z 0-9 - . _ ~.
    #[arg(long, value_name = "TOKEN")]
    pub token: Option<String>,

    /// The only directory clips are read from (a document's relative `source` is taken
    /// from it; symbolic links and `..` are resolved before the check).
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub media: std::path::PathBuf,

    /// Also answer to this host name (repeatable): the machine's name, a reverse proxy's.
    /// The loopback names and the bound address are always allowed.
    #[arg(long = "allowed-host", value_name = "NAME")]
    pub allowed_hosts: Vec<String>,

    /// Largest document accepted, in MiB (1-1024).
    #[arg(long, value_name = "MIB", default_value_t = 16)]
    pub max_document_mib: usize,
}

pub fn run(args: StudioArgs) -> ExitCode {
    super::finish(execute(&args))
}

fn execute(args: &StudioArgs) -> Result<ExitCode, Stop> {
    for (flag, a) in [("--tcp", args.tcp), ("--http", args.http)] {
        super::check_reach(
            flag,
            a,
            args.public,
            "anyone who reaches it with the token can send documents and drive the page",
        )?;
    }
    if let Some(t) = &args.token {
        elumination::studio::check_token(t).map_err(|e| Stop::Usage(format!("--token: {e}")))?;
    }
    elumination::serving::Hosts::new(&args.allowed_hosts)
        .map_err(|e| Stop::Usage(format!("--allowed-host: {e}")))?;
    let token = match (&args.token, args.public) {
        (Some(t), _) => Some(t.clone()),
        (None, true) => Some(elumination::studio::new_token()?),
        (None, false) => None,
    };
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
        media: Some(args.media.clone()),
        token: token.clone(),
        allowed_hosts: args.allowed_hosts.clone(),
    };
    // The studio places its own rig: one `elum rig` wrote into the file goes.
    let (scene, remark) =
        elumination::without_rig(elumination::load_scene(args.scene.as_deref())?)?;
    if let Some(r) = remark {
        super::warn(None, None, &r);
    }
    let log: Arc<dyn Fn(String) + Send + Sync> =
        Arc::new(|line| super::warn(Some("studio"), None, &line));
    let open = args.open;
    let media = std::fs::canonicalize(&args.media).unwrap_or_else(|_| args.media.clone());
    let shown = token.clone();
    elumination::studio::serve(
        &config,
        scene,
        |at| {
            // The addresses, machine-readable, on stdout; people read them too.
            let page = elumination::studio::page_url(at.http, shown.as_deref());
            println!("elum studio: page on {page}");
            println!("elum studio: live link on tcp://{}", at.tcp);
            if let Some(t) = &shown {
                println!("elum studio: token {t}");
            }
            println!("elum studio: media from {}", media.display());
            use std::io::Write;
            let _ = std::io::stdout().flush();
            if open {
                open_browser(&page);
            }
        },
        log,
    )?;
    Ok(ExitCode::SUCCESS)
}

/// Open `url` in the default browser; a failure is a warning (the page is still served).
fn open_browser(url: &str) {
    let opened = std::process::Command::new("xdg-open")
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if let Err(e) = opened {
        super::warn(
            None,
            None,
            &format!("--open: cannot start xdg-open ({e}); open {url} yourself"),
        );
    }
}
