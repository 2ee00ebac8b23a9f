//! `elum study serve`: the questionnaire over HTTP (axum), the answers in SQLite
//! ([`crate::study::store`]).
//!
//! It serves a study directory that `elum study make` built ([`crate::study::make`]; its
//! `study.json` read as a [`crate::study::design::Study`]), and its exports are those of
//! [`crate::study::export`]. [`form`] parses the requests, [`pages`] writes the HTML.
//!
//! # The participant's way through
//!
//! | request | answer |
//! |---|---|
//! | `GET /` | the consent page; a returning participant is sent on to where they were |
//! | `POST /start` (`consent=yes`) | a new participant: a random id in a cookie, a query ([`assign`]), then `303` to `/page/1`. Again with the cookie: `303` to where they are, nothing new |
//! | `GET /page/N` | image `N` of the participant's query and the six categories; a page past the first unanswered one sends (`303`) to that one |
//! | `POST /page/N` (`c0=…&c1=…`, 1–5 each) | the ratings committed, then `303` to the next page, or `/thanks` after the last |
//! | `GET /page/N/image` | the participant's image `N` (image URLs say nothing about what the image is) |
//! | `GET /thanks` | the end |
//!
//! Every page's answers are committed (and fsynced) before the redirect to the next page is
//! sent: by one writer thread that commits the pages arriving together in one transaction
//! (group commit, the `writer` module), while the pages and images are served from what has been
//! committed, kept in memory, without waiting for the database. Re-submitting a page stores the same rows again (idempotent); a finished
//! participant's answers never change. A reload or a return later (the cookie lasts 30
//! days) continues at the first unanswered page.
//!
//! Bad input: a missing or out-of-range rating shows the page again (`422`) with a
//! message, the valid choices kept; a malformed form, a duplicated field, a wrong content
//! type, a body over [`Config::max_body`], an unknown or finished participant posting, or
//! a page beyond the next one, get a 4xx; none of it changes anything stored.
//!
//! # The researcher's side
//!
//! A random admin token, printed at start, guards `GET /admin` (completed responses per
//! query), `GET /admin/status.json` and `GET /admin/export.csv` (`format=csv|csv-wide`,
//! `partial=1`): as `?token=…` or `Authorization: Bearer …`.

pub mod form;
pub mod pages;
mod writer;

use crate::study::design::Study;
use crate::study::export::{self, Format};
use crate::study::make::MakeError;
use crate::study::store::{Participant, Store};
use crate::study::StudyError;
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Path as UrlPath, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use writer::{lock, next_page, Job, Live, Outcome};

/// The participant cookie's name.
pub const COOKIE: &str = "elum_participant";
/// How long the participant cookie lasts (a return later continues).
const COOKIE_MAX_AGE: u64 = 30 * 24 * 3600;

/// How the server runs.
#[derive(Debug, Clone)]
pub struct Config {
    /// Where to listen (default `127.0.0.1:8090`).
    pub http: SocketAddr,
    /// A participant not seen for this long no longer counts as in progress when queries
    /// are assigned ([`assign`]).
    pub abandon_after: Duration,
    /// Largest request body, in bytes (a page's form is about 40 bytes).
    pub max_body: usize,
    /// Blocking threads for the admin's exports (the participants' writes go to one
    /// writer thread of their own).
    pub database_threads: usize,
    /// Host names the server answers to besides the loopback names and the bound address
    /// (a reverse proxy's name; [`crate::common::serving::Hosts`]).
    pub allowed_hosts: Vec<String>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            http: SocketAddr::from(([127, 0, 0, 1], 8090)),
            abandon_after: Duration::from_secs(30 * 60),
            max_body: 16 * 1024,
            database_threads: 8,
            allowed_hosts: Vec::new(),
        }
    }
}

/// Where the server listens, and the admin token.
#[derive(Debug, Clone)]
pub struct Listening {
    /// The bound address (the port chosen when port 0 was asked for).
    pub http: SocketAddr,
    /// The admin token that `/admin` and its exports need.
    pub token: String,
}

/// Why the server could not start: the file or address concerned, and the cause.
#[derive(Debug)]
pub enum StartError {
    /// The study could not be read: a malformed `study.json`, an image a browser cannot
    /// show, an answers database that fails or no longer matches.
    Study {
        /// The file concerned (`study.json`, an image, the answers database).
        file: String,
        /// What was wrong with it.
        source: StudyError,
    },
    /// A file or address could not be read, opened or bound.
    Io {
        /// The file or address concerned.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The operating system gave no random numbers for the admin token (the cause).
    Random(String),
    /// A `--allowed-host` value that is not a host name.
    Host(crate::common::serving::BadHostName),
}

/// An image as served.
struct Picture {
    bytes: Bytes,
    content_type: &'static str,
    size: Option<(u32, u32)>,
}

/// Everything the handlers share.
pub struct Served {
    study: Study,
    pictures: HashMap<String, Picture>,
    token: String,
    abandon_after: Duration,
    /// What has been committed (`writer`): every participant and its answers.
    live: writer::Shared,
    /// The writer's queue (group commit).
    writes: mpsc::Sender<Job>,
    /// A read-only connection for the admin's exports (WAL: it never waits for the writer).
    reader: Mutex<Store>,
    /// The pages that are the same for everyone, written once.
    consent: Bytes,
    thanks: Bytes,
}

/// The query a new participant answers: the one with the fewest completed responses plus
/// participants in progress now (seen within `abandon_after`), ties to the fewest
/// completed, then the first. Counting those in progress keeps a burst of arrivals from
/// all landing on one query; leaving out those not seen for `abandon_after` keeps
/// abandoned sessions from unbalancing the design: balance is on completed responses.
pub fn assign(
    completed: &[u64],
    open: impl Iterator<Item = (usize, Instant)>,
    now: Instant,
    abandon_after: Duration,
) -> usize {
    let mut load: Vec<u64> = completed.to_vec();
    for (q, seen) in open {
        if now.saturating_duration_since(seen) < abandon_after {
            if let Some(l) = load.get_mut(q) {
                *l += 1;
            }
        }
    }
    (0..completed.len())
        .min_by_key(|&q| (load[q], completed[q], q))
        .unwrap_or(0)
}

/// Read the study in `dir` (its `study.json`, its images, its answers database) for
/// serving. Participants in progress count as just seen.
pub fn open(dir: &Path, config: &Config) -> Result<Arc<Served>, StartError> {
    let study = crate::study::make::read_study(dir).map_err(|e| match e {
        MakeError::Study { file, source } => StartError::Study { file, source },
        MakeError::File(f) => StartError::Io {
            file: f.file,
            source: std::io::Error::other(f.cause),
        },
    })?;
    let mut pictures = HashMap::new();
    let images = dir.join("images");
    let root = images.canonicalize().map_err(|source| StartError::Io {
        file: images.display().to_string(),
        source,
    })?;
    for name in study.images() {
        let path = images.join(name);
        let file = path.display().to_string();
        // A symbolic link out of DIR/images is not followed (nor is anything but a plain
        // name, which `Study::from_json` already checked).
        if let Err(e) = crate::common::files::confine(&root, name) {
            if e.is_refusal() {
                return Err(StartError::Io {
                    file,
                    source: std::io::Error::other(format!(
                        "{e}: a study serves only the files in its images directory"
                    )),
                });
            }
        }
        let bytes = std::fs::read(&path).map_err(|source| StartError::Io {
            file: file.clone(),
            source,
        })?;
        let ext = crate::study::make::browser_format(&bytes)
            .map_err(|source| StartError::Study { file, source })?;
        let content_type = match ext {
            "png" => "image/png",
            "jpg" => "image/jpeg",
            "gif" => "image/gif",
            "webp" => "image/webp",
            _ => "image/bmp",
        };
        let size = image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .ok()
            .and_then(|r| r.into_dimensions().ok());
        pictures.insert(
            name.to_string(),
            Picture {
                bytes: Bytes::from(bytes),
                content_type,
                size,
            },
        );
    }
    let db_path = dir.join(crate::study::store::FILE_NAME);
    let db_file = db_path.display().to_string();
    let in_db = |source| StartError::Study {
        file: db_file.clone(),
        source,
    };
    let store = Store::open(&db_path, &study).map_err(in_db)?;
    let participants = store.participants().map_err(in_db)?;
    let reader = Store::reader(&db_path).map_err(in_db)?;
    let live = Arc::new(Mutex::new(Live::new(participants, study.queries.len())));
    let checkpointer = Store::checkpointer(&db_path).map_err(in_db)?;
    let writes = writer::spawn(
        store,
        checkpointer,
        study.clone(),
        live.clone(),
        config.abandon_after,
    )
    .map_err(|source| StartError::Io {
        file: "the study server's writer thread".into(),
        source,
    })?;
    let token = form::random_id().map_err(|e| StartError::Random(e.to_string()))?;
    Ok(Arc::new(Served {
        consent: Bytes::from(pages::consent(&study, None)),
        thanks: Bytes::from(pages::thanks(&study)),
        study,
        pictures,
        token,
        abandon_after: config.abandon_after,
        live,
        writes,
        reader: Mutex::new(reader),
    }))
}

/// Serve `served` on `config.http` until the process ends; `on_start` is told the address
/// and the admin token once the port is bound.
pub fn run(
    served: Arc<Served>,
    config: &Config,
    on_start: impl FnOnce(Listening),
) -> Result<(), StartError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .max_blocking_threads(config.database_threads.max(1))
        .enable_io()
        .enable_time()
        .build()
        .map_err(|source| StartError::Io {
            file: "the study server's runtime".into(),
            source,
        })?;
    let address = config.http;
    let max_body = config.max_body;
    let hosts =
        crate::common::serving::Hosts::new(&config.allowed_hosts).map_err(StartError::Host)?;
    runtime.block_on(async move {
        let failed = |source| StartError::Io {
            file: address.to_string(),
            source,
        };
        let listener = tokio::net::TcpListener::bind(address)
            .await
            .map_err(failed)?;
        let bound = listener.local_addr().map_err(failed)?;
        on_start(Listening {
            http: bound,
            token: served.token.clone(),
        });
        crate::common::serving::serve(
            listener,
            router(served, max_body),
            crate::common::serving::HttpLimits::default(),
            &hosts,
            refused_early,
        )
        .await
        .map_err(|source| StartError::Io {
            file: bound.to_string(),
            source,
        })
    })
}

/// The server's routes.
pub fn router(served: Arc<Served>, max_body: usize) -> Router {
    Router::new()
        .route("/", get(consent_page))
        .route("/start", axum::routing::post(start))
        .route("/page/{n}", get(page).post(submit))
        .route("/page/{n}/image", get(picture))
        .route("/thanks", get(thanks))
        .route("/style.css", get(style))
        .route("/favicon.svg", get(icon))
        .route("/admin", get(admin))
        .route("/admin/status.json", get(status_json))
        .route("/admin/export.csv", get(export_csv))
        .fallback(not_found)
        .layer(DefaultBodyLimit::max(max_body))
        .with_state(served)
}

// ---------------------------------------------------------------------------------------
// Responses
// ---------------------------------------------------------------------------------------

fn with_headers(mut r: Response, content_type: &'static str, cache: &'static str) -> Response {
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static(cache));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    // `same-origin`, not `no-referrer`: other sites still learn nothing, and the browser's
    // own form posts keep their real `Origin` (under `no-referrer` it sends `Origin: null`,
    // which the cross-site check in `serving` refuses).
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("same-origin"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; img-src 'self'; style-src 'self'; form-action 'self'; \
             frame-ancestors 'none'; base-uri 'none'",
        ),
    );
    r
}

fn html(status: StatusCode, body: impl IntoResponse) -> Response {
    with_headers(
        (status, body).into_response(),
        "text/html; charset=utf-8",
        "no-store",
    )
}

fn refused(status: StatusCode, heading: &str, message: &str) -> Response {
    html(status, pages::refused(heading, message))
}

/// A request refused before it reaches the study (a foreign `Host` or `Origin`).
fn refused_early(status: StatusCode, reason: &str) -> Response {
    refused(status, "Refused", reason)
}

fn redirect(to: &str) -> Response {
    let mut r = StatusCode::SEE_OTHER.into_response();
    if let Ok(v) = HeaderValue::from_str(to) {
        r.headers_mut().insert(header::LOCATION, v);
    }
    r.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

fn unavailable() -> Response {
    refused(
        StatusCode::SERVICE_UNAVAILABLE,
        "Please try again",
        "The study could not store or read answers just now; nothing was lost. Please try \
         again in a moment.",
    )
}

async fn not_found() -> Response {
    refused(
        StatusCode::NOT_FOUND,
        "Not found",
        "There is no such page in this study.",
    )
}

/// The pages' icon (so that browsers ask for no `/favicon.ico`, which would be a 404).
async fn icon() -> Response {
    with_headers(
        pages::ICON.into_response(),
        "image/svg+xml",
        "public, max-age=86400",
    )
}

async fn style() -> Response {
    with_headers(
        pages::STYLE.into_response(),
        "text/css; charset=utf-8",
        "public, max-age=3600",
    )
}

/// Queue `job` for the writer and wait for its commit; `None` when the database failed
/// (or the writer is gone): nothing of the job was stored.
async fn write<T>(
    served: &Served,
    job: impl FnOnce(tokio::sync::oneshot::Sender<Option<T>>) -> Job,
) -> Option<T> {
    let (reply, answer) = tokio::sync::oneshot::channel();
    served.writes.send(job(reply)).ok()?;
    answer.await.ok().flatten()
}

/// The participant id of the request's cookie, when well formed.
fn participant_id(headers: &HeaderMap) -> Option<String> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .find_map(|h| form::cookie(h, COOKIE))
        .filter(|id| form::is_id(id))
        .map(str::to_string)
}

/// Where a participant is: the URL of their next page, or of the end.
fn whereabouts(study: &Study, p: &Participant) -> String {
    let next = next_page(study, p);
    if p.completed || next >= study.images().len() {
        "/thanks".to_string()
    } else {
        format!("/page/{}", next + 1)
    }
}

/// The participant of the request (seen now), if the cookie names one.
fn lookup(served: &Served, headers: &HeaderMap) -> Option<Participant> {
    let id = participant_id(headers)?;
    lock(&served.live).seen(&id)
}

/// A form body, refused with 415 or 400 when it is not one.
fn form_body(headers: &HeaderMap, body: &[u8]) -> Result<Vec<(String, String)>, Response> {
    let form_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        });
    if form_type.as_deref() != Some("application/x-www-form-urlencoded") {
        return Err(refused(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "Not a form",
            "This address takes the study's HTML form only.",
        ));
    }
    form::parse(body).map_err(|e| {
        refused(
            StatusCode::BAD_REQUEST,
            "Malformed form",
            &format!("The form could not be read ({}).", e.0),
        )
    })
}

// ---------------------------------------------------------------------------------------
// The participant's pages
// ---------------------------------------------------------------------------------------

async fn consent_page(State(served): State<Arc<Served>>, headers: HeaderMap) -> Response {
    match lookup(&served, &headers) {
        Some(p) => redirect(&whereabouts(&served.study, &p)),
        None => html(StatusCode::OK, served.consent.clone()),
    }
}

async fn start(State(served): State<Arc<Served>>, headers: HeaderMap, body: Bytes) -> Response {
    let fields = match form_body(&headers, &body) {
        Ok(f) => f,
        Err(r) => return r,
    };
    // Consent given again (a resubmission, a second tab): carry on, nothing new.
    if let Some(p) = lookup(&served, &headers) {
        return redirect(&whereabouts(&served.study, &p));
    }
    if !fields.iter().any(|(k, v)| k == "consent" && v == "yes") {
        return html(
            StatusCode::UNPROCESSABLE_ENTITY,
            pages::consent(
                &served.study,
                Some("Please tick the box to agree before starting."),
            ),
        );
    }
    let Ok(id) = form::random_id() else {
        return unavailable();
    };
    let created = write(&served, |reply| Job::Start {
        id: id.clone(),
        reply,
    })
    .await;
    if created.is_none() {
        return unavailable();
    }
    let mut r = redirect("/page/1");
    let cookie = format!("{COOKIE}={id}; Path=/; Max-Age={COOKIE_MAX_AGE}; HttpOnly; SameSite=Lax");
    if let Ok(v) = HeaderValue::from_str(&cookie) {
        r.headers_mut().insert(header::SET_COOKIE, v);
    }
    r
}

/// The 1-based page number of a URL segment, within the study.
fn position(study: &Study, n: &str) -> Option<usize> {
    let total = study.images().len();
    if n.is_empty() || n.len() > 6 || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    n.parse::<usize>()
        .ok()
        .filter(|&n| (1..=total).contains(&n))
}

fn rating_page(
    served: &Served,
    query: usize,
    n: usize,
    chosen: &HashMap<String, u8>,
    missing: &[usize],
    status: StatusCode,
) -> Response {
    let image = &served.study.queries[query][n - 1];
    let state = pages::PageState {
        position: n,
        total: served.study.images().len(),
        chosen,
        missing,
        size: served.pictures.get(image).and_then(|p| p.size),
    };
    html(status, pages::rating(&served.study, &state))
}

/// The page number of the URL and the request's participant; `nobody` answers a request
/// without one.
async fn page_and_participant(
    served: &Arc<Served>,
    n: &str,
    headers: &HeaderMap,
    nobody: fn() -> Response,
) -> Result<(usize, Participant), Response> {
    let Some(n) = position(&served.study, n) else {
        return Err(not_found().await);
    };
    match lookup(served, headers) {
        None => Err(nobody()),
        Some(p) => Ok((n, p)),
    }
}

async fn page(
    State(served): State<Arc<Served>>,
    UrlPath(n): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    let (n, p) = match page_and_participant(&served, &n, &headers, || redirect("/")).await {
        Ok(x) => x,
        Err(r) => return r,
    };
    let next = next_page(&served.study, &p);
    if p.completed {
        return redirect("/thanks");
    }
    if n > next + 1 {
        return redirect(&format!("/page/{}", next + 1));
    }
    let image = &served.study.queries[p.query][n - 1];
    let empty = HashMap::new();
    let chosen = p.answers.get(image).unwrap_or(&empty);
    rating_page(&served, p.query, n, chosen, &[], StatusCode::OK)
}

async fn submit(
    State(served): State<Arc<Served>>,
    UrlPath(n): UrlPath<String>,
    headers: HeaderMap,
    body: Bytes,
) -> Response {
    let Some(n) = position(&served.study, &n) else {
        return not_found().await;
    };
    let fields = match form_body(&headers, &body) {
        Ok(f) => f,
        Err(r) => return r,
    };
    let Some(id) = participant_id(&headers) else {
        return refused(
            StatusCode::FORBIDDEN,
            "No participant",
            "These answers belong to no participant of this study (was the cookie removed?). \
             Start from the study's first page.",
        );
    };
    // The ratings: c0 … c5, each exactly once; a missing or out-of-range one is shown again.
    let study = &served.study;
    let mut values: Vec<Option<&str>> = vec![None; study.categories.len()];
    for (k, v) in &fields {
        let Some(c) = k
            .strip_prefix('c')
            .and_then(|c| c.parse::<usize>().ok())
            .filter(|c| *c < values.len() && k.len() <= 4)
        else {
            continue;
        };
        if values[c].replace(v.as_str()).is_some() {
            return refused(
                StatusCode::BAD_REQUEST,
                "Malformed form",
                "A category was answered twice in one form.",
            );
        }
    }
    let mut ratings: Vec<(String, u8)> = Vec::new();
    let mut missing = Vec::new();
    for (c, v) in values.iter().enumerate() {
        match v
            .and_then(|v| v.parse::<u8>().ok())
            .filter(|v| (1..=5).contains(v))
        {
            Some(r) => ratings.push((study.categories[c].name.clone(), r)),
            None => missing.push(c),
        }
    }
    // Refused or shown again from what is committed; the writer decides again against
    // the pages queued before this one (a second tab).
    let p = lock(&served.live).seen(&id);
    match writer::decide(study, p.as_ref(), n) {
        Err(refusal) => return answered(refusal),
        Ok(_) if !missing.is_empty() => {
            let chosen: HashMap<String, u8> = ratings.into_iter().collect();
            let query = p.map_or(0, |p| p.query);
            return rating_page(
                &served,
                query,
                n,
                &chosen,
                &missing,
                StatusCode::UNPROCESSABLE_ENTITY,
            );
        }
        Ok(_) => {}
    }
    match write(&served, |reply| Job::Save {
        id,
        n,
        ratings,
        reply,
    })
    .await
    {
        Some(outcome) => answered(outcome),
        None => unavailable(),
    }
}

/// The answer to a page's ratings.
fn answered(outcome: Outcome) -> Response {
    match outcome {
        Outcome::Next(n) => redirect(&format!("/page/{n}")),
        Outcome::Thanks => redirect("/thanks"),
        Outcome::NoParticipant => refused(
            StatusCode::FORBIDDEN,
            "No participant",
            "These answers belong to no participant of this study. Start from the \
             study's first page.",
        ),
        Outcome::NotYet => refused(
            StatusCode::CONFLICT,
            "Not yet",
            "This page comes later in the study; please answer the pages before it.",
        ),
    }
}

async fn picture(
    State(served): State<Arc<Served>>,
    UrlPath(n): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    let nobody = || {
        refused(
            StatusCode::FORBIDDEN,
            "No participant",
            "The images are shown to participants only.",
        )
    };
    let (n, p) = match page_and_participant(&served, &n, &headers, nobody).await {
        Ok(x) => x,
        Err(r) => return r,
    };
    if !p.completed && n > next_page(&served.study, &p) + 1 {
        return not_found().await;
    }
    let name = &served.study.queries[p.query][n - 1];
    match served.pictures.get(name) {
        Some(pic) => {
            let mut r = with_headers(
                pic.bytes.clone().into_response(),
                pic.content_type,
                "private, max-age=3600",
            );
            r.headers_mut()
                .insert(header::VARY, HeaderValue::from_static("Cookie"));
            r
        }
        None => not_found().await,
    }
}

async fn thanks(State(served): State<Arc<Served>>, headers: HeaderMap) -> Response {
    match lookup(&served, &headers) {
        None => redirect("/"),
        Some(p) if p.completed => html(StatusCode::OK, served.thanks.clone()),
        Some(p) => redirect(&whereabouts(&served.study, &p)),
    }
}

// ---------------------------------------------------------------------------------------
// The researcher's pages
// ---------------------------------------------------------------------------------------

/// The request's query-string pairs (empty when malformed).
fn query_pairs(uri: &Uri) -> Vec<(String, String)> {
    uri.query()
        .and_then(|q| form::parse(q.as_bytes()).ok())
        .unwrap_or_default()
}

fn authorised(served: &Served, uri: &Uri, headers: &HeaderMap) -> bool {
    crate::common::serving::presents(uri, headers, &served.token)
}

fn unauthorised() -> Response {
    let mut r = refused(
        StatusCode::UNAUTHORIZED,
        "Admin token needed",
        "This page needs the admin token that `elum study serve` printed when it started.",
    );
    r.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static("Bearer realm=\"elum study\""),
    );
    r
}

fn query_status(served: &Served) -> Vec<pages::QueryStatus> {
    let live = lock(&served.live);
    let now = Instant::now();
    let mut rows: Vec<pages::QueryStatus> = live
        .completed
        .iter()
        .map(|&completed| pages::QueryStatus {
            completed,
            active: 0,
            idle: 0,
        })
        .collect();
    for (q, seen) in live.open.values() {
        if let Some(r) = rows.get_mut(*q) {
            if now.saturating_duration_since(*seen) < served.abandon_after {
                r.active += 1;
            } else {
                r.idle += 1;
            }
        }
    }
    rows
}

async fn admin(State(served): State<Arc<Served>>, uri: Uri, headers: HeaderMap) -> Response {
    if !authorised(&served, &uri, &headers) {
        return unauthorised();
    }
    let rows = query_status(&served);
    html(
        StatusCode::OK,
        pages::status(&served.study, &rows, &served.token),
    )
}

async fn status_json(State(served): State<Arc<Served>>, uri: Uri, headers: HeaderMap) -> Response {
    if !authorised(&served, &uri, &headers) {
        return unauthorised();
    }
    let rows = query_status(&served);
    let queries: Vec<serde_json::Value> = rows
        .iter()
        .enumerate()
        .map(|(q, r)| {
            serde_json::json!({
                "query": q + 1, "completed": r.completed, "in_progress": r.active, "idle": r.idle
            })
        })
        .collect();
    let doc = serde_json::json!({
        "completed": rows.iter().map(|r| r.completed).sum::<u64>(),
        "queries": queries,
    });
    with_headers(
        doc.to_string().into_response(),
        "application/json",
        "no-store",
    )
}

async fn export_csv(State(served): State<Arc<Served>>, uri: Uri, headers: HeaderMap) -> Response {
    if !authorised(&served, &uri, &headers) {
        return unauthorised();
    }
    let pairs = query_pairs(&uri);
    let get = |k: &str| {
        pairs
            .iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.as_str())
    };
    let format = match get("format") {
        None | Some("csv") => Format::Long,
        Some("csv-wide") => Format::Wide,
        Some(_) => {
            return refused(
                StatusCode::BAD_REQUEST,
                "Unknown format",
                "format is csv or csv-wide.",
            )
        }
    };
    let partial = matches!(get("partial"), Some("1" | "yes" | "true"));
    // On a blocking thread: the export reads the whole database.
    let csv = tokio::task::spawn_blocking({
        let served = served.clone();
        move || {
            let records = lock_store(&served.reader).records(partial).ok()?;
            export::to_csv(&served.study, &records, format).ok()
        }
    })
    .await
    .ok()
    .flatten();
    let Some(csv) = csv else {
        return unavailable();
    };
    let mut r = with_headers(csv.into_response(), "text/csv; charset=utf-8", "no-store");
    r.headers_mut().insert(
        header::CONTENT_DISPOSITION,
        HeaderValue::from_static("attachment; filename=\"answers.csv\""),
    );
    r
}

fn lock_store(store: &Mutex<Store>) -> std::sync::MutexGuard<'_, Store> {
    store.lock().unwrap_or_else(|e| e.into_inner())
}

/// Serve the study in `dir` (`docs/study.md`, "Serving"): its pages on `config.http` until
/// the process ends, the answers in `dir`'s database. `on_start` is told the bound address
/// and the admin token. Fails when the study, its images or its database cannot be read,
/// or the port cannot be bound.
pub fn serve(dir: &Path, config: &Config, on_start: impl FnOnce(Listening)) -> crate::Result<()> {
    use crate::Error;
    let started = open(dir, config).and_then(|served| run(served, config, on_start));
    started.map_err(|e| match e {
        StartError::Study { file, source } => Error::Study { file, source },
        StartError::Io { file, source } => Error::io(file, &source),
        StartError::Random(cause) => Error::Io {
            file: "the admin token".into(),
            cause,
        },
        StartError::Host(e) => Error::invalid_option("allowed-host", e),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_balances_completed_plus_live_and_forgets_the_abandoned() {
        let now = Instant::now();
        let hour = Duration::from_secs(3600);
        let long_ago = now - 2 * hour;
        // Fewest completed wins.
        assert_eq!(assign(&[3, 2, 3], std::iter::empty(), now, hour), 1);
        // A burst: those in progress count, so arrivals spread.
        assert_eq!(
            assign(&[0, 0, 0], [(0, now), (1, now)].into_iter(), now, hour),
            2
        );
        // An abandoned session (not seen for longer than the window) does not count.
        assert_eq!(
            assign(
                &[1, 1, 1],
                [(0, now), (1, now), (2, long_ago)].into_iter(),
                now,
                hour
            ),
            2
        );
        // Ties go to the fewest completed, then to the first.
        assert_eq!(assign(&[2, 1], [(1, now)].into_iter(), now, hour), 1);
        assert_eq!(assign(&[1, 1], std::iter::empty(), now, hour), 0);
    }
}
