//! The studio (`docs/studio.md`): the paper's live link from the analyser, and the browser
//! page that shows the scene lit by the rig planned for the current document, with its API.
//!
//! - [`link`]: the TCP port takes one light document per connection, read to end of file
//!   (XML or JSON, told apart by content), and answers one line: `ok: SUMMARY` or
//!   `error: CAUSE`. Sizes, times and connections are bounded ([`Limits`]).
//! - [`http`]: the page, its scripts and the API it calls: the documents (`GET
//!   /api/lighting` is the last accepted one as the JSON `elum analyze --format json`
//!   writes, 404 before any has arrived), the scene, rigs, exports, dropped stills and the
//!   frames of a track's clip.
//! - [`session`]: what the API's requests do: rigs planned through the front door with the
//!   user's tweaks, exports and snapshots, stills analysed at a threshold, clip frames.
//! - [`assets`]: the page and three.js, embedded in the binary (nothing from a CDN).
//!
//! [`serve`] runs a studio on a scene until the process ends ([`run`] on a [`Studio`]
//! made by hand); [`send`] sends a document to a running one's live link, as
//! `elum analyze --send` does; [`new_token`] makes a random access token.
//!
//! Both ports read and write through the crate's front door (`read_lighting_bytes`,
//! `write_lighting`); the state they share is the studio's documents ([`Studio`]).
//!
//! What a sender cannot do (`docs/studio.md`, "Access"): make the studio read a file
//! outside its media directory ([`Config::media`], checked by [`crate::common::files::confine`]),
//! reach either port without the token when there is one ([`Config::token`]), or drive the
//! API from another site ([`crate::common::serving::Hosts`]).

pub mod assets;
pub mod http;
pub mod link;
pub mod session;

use crate::protocol::Lighting;
use std::sync::{Arc, RwLock};
use std::time::Duration;

/// What bounds a sender (defaults: 16 MiB, 5 s idle, 30 s in all, 64 connections).
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest document, in bytes; past it the connection gets `error` and is closed.
    pub max_document: usize,
    /// Longest wait for the next bytes of a document.
    pub idle_timeout: Duration,
    /// Longest time one connection may take to send its whole document.
    pub total_timeout: Duration,
    /// Connections handled at once; one more is answered `error` and closed at once.
    pub max_connections: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_document: 16 * 1024 * 1024,
            idle_timeout: Duration::from_secs(5),
            total_timeout: Duration::from_secs(30),
            max_connections: 64,
        }
    }
}

/// Where a document came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// The analysis of the bundled still: what the studio shows before anything arrives.
    Bundled,
    /// The live link (`elum analyze --send`).
    Link,
    /// A still dropped onto the page ([`Studio::add_still`]), analysed at a threshold.
    Still {
        /// The still's id.
        still: u64,
    },
}

/// An accepted light document, with its JSON form (what `GET /api/lighting` serves).
#[derive(Debug, Clone)]
pub struct Accepted {
    /// The light document: as read from the live link (light XML or JSON), or the analysis
    /// of the bundled still or of a dropped one.
    pub lighting: Lighting,
    /// The document in the JSON that `elum analyze --format json` writes, as served.
    pub json: String,
    /// Documents registered so far, this one included (0: the bundled still's analysis).
    pub sequence: u64,
    /// Where it came from.
    pub origin: Origin,
}

/// How many documents the studio keeps for the page to refer to (the oldest go first;
/// the bundled one always stays).
pub const KEPT_DOCUMENTS: usize = 32;
/// How many dropped stills it keeps, and the largest one.
pub const KEPT_STILLS: usize = 4;
/// The largest still the page may drop, in bytes (64 MiB).
pub const MAX_STILL_BYTES: usize = 64 * 1024 * 1024;

/// The studio's shared state: the scene, the documents it has received (the last one from
/// the live link is the current one), the stills dropped onto the page, and the rigs it
/// has planned (a small cache: re-planning on every frame of a track would be wasted).
pub struct Studio {
    pub(crate) scene: crate::LoadedScene,
    /// The fit's previews of `scene`, made by the first fit and kept for every re-fit.
    pub(crate) previews: crate::FitPreviews,
    last: RwLock<Option<Arc<Accepted>>>,
    documents: RwLock<std::collections::VecDeque<Arc<Accepted>>>,
    count: std::sync::atomic::AtomicU64,
    arrivals: tokio::sync::watch::Sender<u64>,
    pub(crate) stills: std::sync::Mutex<std::collections::VecDeque<session::Still>>,
    pub(crate) rigs: std::sync::Mutex<session::RigCache>,
    pub(crate) clips: std::sync::Mutex<Option<session::OpenClip>>,
    /// The only directory clips are read from (canonical), set by [`run`]; the working
    /// directory when unset.
    media: std::sync::OnceLock<Option<std::path::PathBuf>>,
    /// Where refusals are logged, set by [`run`].
    log: std::sync::OnceLock<Log>,
}

/// One line per refusal (a document, a path), printed by the studio.
pub type Log = Arc<dyn Fn(String) + Send + Sync>;

impl std::fmt::Debug for Studio {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Studio")
            .field("scene", &self.scene.name)
            .field("documents", &self.count)
            .finish_non_exhaustive()
    }
}

impl Studio {
    /// A studio showing `scene`, with the bundled still's analysis as document 0.
    pub fn new(scene: crate::LoadedScene) -> crate::Result<Arc<Studio>> {
        let bundled = crate::analyse(
            &crate::Reference::Default,
            &crate::AnalyseOptions::default(),
        )?;
        let json = crate::write_lighting(&bundled.lighting, crate::LightFormat::Json);
        let first = Arc::new(Accepted {
            lighting: bundled.lighting,
            json,
            sequence: 0,
            origin: Origin::Bundled,
        });
        Ok(Arc::new(Studio {
            scene,
            previews: crate::FitPreviews::default(),
            last: RwLock::new(None),
            documents: RwLock::new(std::iter::once(first).collect()),
            count: std::sync::atomic::AtomicU64::new(0),
            arrivals: tokio::sync::watch::Sender::new(0),
            stills: Default::default(),
            rigs: Default::default(),
            clips: Default::default(),
            media: Default::default(),
            log: Default::default(),
        }))
    }

    /// The media directory (canonical): clips are read only under it. `None` when the
    /// working directory cannot be resolved, and then nothing is read.
    pub fn media(&self) -> Option<&std::path::Path> {
        self.media
            .get_or_init(|| std::env::current_dir().and_then(|d| d.canonicalize()).ok())
            .as_deref()
    }

    /// Log one line (a refused document or path).
    pub(crate) fn log(&self, line: String) {
        if let Some(log) = self.log.get() {
            log(line);
        }
    }

    /// The last document accepted over the live link.
    pub fn last(&self) -> Option<Arc<Accepted>> {
        self.last.read().map_or(None, |g| g.clone())
    }

    /// Document `sequence`, while it is kept.
    pub fn document(&self, sequence: u64) -> Option<Arc<Accepted>> {
        let docs = self.documents.read().ok()?;
        docs.iter().find(|d| d.sequence == sequence).cloned()
    }

    /// Accept `lighting` from the live link as the current document.
    pub fn accept(&self, lighting: Lighting) -> Arc<Accepted> {
        let accepted = self.register(lighting, Origin::Link);
        if let Ok(mut g) = self.last.write() {
            *g = Some(accepted.clone());
        }
        self.arrivals.send_replace(accepted.sequence);
        accepted
    }

    /// Keep `lighting` under the next sequence number (not the current document).
    pub fn register(&self, lighting: Lighting, origin: Origin) -> Arc<Accepted> {
        let sequence = self.count.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let json = crate::write_lighting(&lighting, crate::LightFormat::Json);
        let accepted = Arc::new(Accepted {
            lighting,
            json,
            sequence,
            origin,
        });
        if let Ok(mut docs) = self.documents.write() {
            docs.push_back(accepted.clone());
            while docs.len() > KEPT_DOCUMENTS {
                // Index 0 is the bundled document: drop the oldest after it.
                docs.remove(1);
            }
        }
        accepted
    }

    /// Wait until a document newer than `after` arrives over the live link, or `wait`
    /// passes; the newest one's sequence, if newer.
    pub async fn next_arrival(&self, after: u64, wait: Duration) -> Option<u64> {
        let mut rx = self.arrivals.subscribe();
        let newer = tokio::time::timeout(wait, rx.wait_for(|&s| s > after)).await;
        match newer {
            Ok(Ok(s)) => Some(*s),
            _ => None,
        }
    }
}

/// One line describing a document: analyses, cuts, the first analysis's θ and setup.
pub fn summary(lighting: &Lighting) -> String {
    let n = lighting.analyses.len();
    let first = lighting.analyses.first().map(|a| {
        let setup = match a.setup {
            crate::protocol::Setup::ThreePoint { key_fill_ratio } => {
                format!("three-point {key_fill_ratio:.2}:1")
            }
            crate::protocol::Setup::CrossKeys => "cross keys".to_string(),
        };
        format!(", first: theta {:.1}, {setup}", a.direction.theta)
    });
    format!(
        "{n} {}{}{}",
        if n == 1 { "analysis" } else { "analyses" },
        if lighting.cuts.is_empty() {
            String::new()
        } else {
            format!(", {} cuts", lighting.cuts.len())
        },
        first.unwrap_or_default()
    )
}

/// Where the studio listens, its limits, and who may use it.
#[derive(Debug, Clone)]
pub struct Config {
    /// The live link (default `127.0.0.1:7878`).
    pub tcp: std::net::SocketAddr,
    /// The HTTP API (default `127.0.0.1:8080`).
    pub http: std::net::SocketAddr,
    /// What bounds a sender on the live link (the HTTP API's header wait is its idle
    /// timeout).
    pub limits: Limits,
    /// The only directory clips are read from (`None`: the working directory). A document's
    /// relative `source` is taken from it.
    pub media: Option<std::path::PathBuf>,
    /// When set, the API (`/api/…`) needs it (`Authorization: Bearer …` or `?token=…`) and
    /// so does the live link (a first line `token: …`).
    pub token: Option<String>,
    /// Host names the page answers to besides the loopback names and the bound address
    /// ([`crate::common::serving::Hosts`]).
    pub allowed_hosts: Vec<String>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            tcp: std::net::SocketAddr::from(([127, 0, 0, 1], 7878)),
            http: std::net::SocketAddr::from(([127, 0, 0, 1], 8080)),
            limits: Limits::default(),
            media: None,
            token: None,
            allowed_hosts: Vec::new(),
        }
    }
}

/// The addresses the studio listens on (the ports chosen when port 0 was asked for).
#[derive(Debug, Clone, Copy)]
pub struct Listening {
    /// The live link's bound address.
    pub tcp: std::net::SocketAddr,
    /// The HTTP API's and the page's bound address.
    pub http: std::net::SocketAddr,
}

/// The page's address, with the token when there is one (what to open).
pub fn page_url(http: std::net::SocketAddr, token: Option<&str>) -> String {
    match token {
        Some(t) => format!("http://{http}/?token={t}"),
        None => format!("http://{http}/"),
    }
}

/// A token a person can type and put in a URL: 1 to 256 of `A-Z a-z 0-9 - . _ ~`.
pub fn check_token(token: &str) -> Result<(), String> {
    let ok = (1..=256).contains(&token.len())
        && token
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~'));
    if ok {
        Ok(())
    } else {
        Err("a token is 1 to 256 letters, digits, '-', '.', '_' or '~'".into())
    }
}

/// Bind both ports and serve until the process ends. `on_start` is told the addresses once
/// both are bound; `log` receives one line per refused document or path. A port that
/// cannot be bound, a media directory that is not one, a malformed token or host name is
/// an error (the address or value, cause).
pub fn run(
    config: &Config,
    studio: Arc<Studio>,
    on_start: impl FnOnce(Listening),
    log: Log,
) -> Result<(), (String, std::io::Error)> {
    let invalid = |what: String, cause: String| {
        (
            what,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, cause),
        )
    };
    if let Some(t) = &config.token {
        check_token(t).map_err(|cause| invalid("--token".into(), cause))?;
    }
    let hosts = crate::common::serving::Hosts::new(&config.allowed_hosts)
        .map_err(|e| invalid("--allowed-host".into(), e.to_string()))?;
    let media = match &config.media {
        Some(dir) => dir.clone(),
        None => std::env::current_dir().map_err(|e| ("the working directory".into(), e))?,
    };
    let named = media.display().to_string();
    let media = media.canonicalize().map_err(|e| (named.clone(), e))?;
    if !media.is_dir() {
        return Err(invalid(named, "is not a directory".into()));
    }
    // A studio is run once; a second run keeps the first one's settings.
    let _ = studio.media.set(Some(media));
    let _ = studio.log.set(log.clone());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_io()
        .enable_time()
        .build()
        .map_err(|e| ("the studio's runtime".to_string(), e))?;
    runtime.block_on(async move {
        let bind = |a: std::net::SocketAddr| async move {
            tokio::net::TcpListener::bind(a)
                .await
                .map_err(|e| (a.to_string(), e))
        };
        let tcp = bind(config.tcp).await?;
        let http = bind(config.http).await?;
        let listening = Listening {
            tcp: tcp.local_addr().map_err(|e| (config.tcp.to_string(), e))?,
            http: http
                .local_addr()
                .map_err(|e| (config.http.to_string(), e))?,
        };
        on_start(listening);
        let link = tokio::spawn(link::serve(
            tcp,
            studio.clone(),
            config.limits,
            config.token.clone(),
            log,
        ));
        let bounds = crate::common::serving::HttpLimits {
            header_timeout: config.limits.idle_timeout,
            ..crate::common::serving::HttpLimits::default()
        };
        let router = http::router(studio, config.token.clone());
        let api = crate::common::serving::serve(http, router, bounds, &hosts, http::refuse);
        let served = api.await.map_err(|e| (listening.http.to_string(), e));
        link.abort();
        served
    })
}

/// Run the studio (`docs/studio.md`) on `scene` (from [`crate::load_scene`]): the live link on
/// `config.tcp`, the page and its API on `config.http`, until the process ends. `on_start`
/// is told the bound addresses; `log` gets one line per refused document. Fails when a port cannot be bound.
pub fn serve(
    config: &Config,
    scene: crate::LoadedScene,
    on_start: impl FnOnce(Listening),
    log: std::sync::Arc<dyn Fn(String) + Send + Sync>,
) -> crate::Result<()> {
    let studio = Studio::new(scene)?;
    run(config, studio, on_start, log).map_err(|(address, e)| crate::Error::io(address, &e))
}

/// Send a light document to a running studio's live link at `address` (`HOST:PORT`) and
/// return its answer line (`ok: ...` or `error: ...`). With `token`, the document goes
/// after a first line `token: TOKEN` (what a studio with a token needs).
pub fn send(address: &str, token: Option<&str>, document: &[u8]) -> crate::Result<String> {
    let mut bytes = Vec::with_capacity(document.len() + 80);
    if let Some(t) = token {
        check_token(t).map_err(|e| crate::Error::invalid_option("token", e))?;
        bytes.extend_from_slice(format!("token: {t}\n").as_bytes());
    }
    bytes.extend_from_slice(document);
    link::send(address, &bytes, std::time::Duration::from_secs(30))
        .map_err(|e| crate::Error::io(address, &e))
}

/// A new random token (128 bits from the operating system, 32 hex digits), as the studio
/// makes for `--public` and the study server for its admin page.
pub fn new_token() -> crate::Result<String> {
    crate::common::serving::random_token().map_err(|e| crate::Error::Io {
        file: "the token".into(),
        cause: format!("no random numbers from the operating system: {e}"),
    })
}
