//! The studio's HTTP side (axum): the page, its scripts, and the API it calls
//! (`docs/studio.md`, "HTTP API"). Handlers stay thin: they parse, hand the work to
//! [`Studio`]'s session calls on a blocking thread (placing and rendering take CPU), and
//! turn the result into a status and a body. Every failure is a JSON `{"error": …}` with a
//! 4xx when the request was at fault, so a forged request never takes the server down.

use super::session::{Export, RigRequest, SessionError};
use super::{assets, Studio, MAX_STILL_BYTES};
use axum::body::Bytes;
use axum::extract::rejection::{JsonRejection, PathRejection, QueryRejection};
use axum::extract::{DefaultBodyLimit, Path, Query, Request, State};
use axum::http::{header, HeaderMap, StatusCode, Uri};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use std::sync::Arc;
use std::time::Duration;

/// How long `GET /api/wait` holds a request before answering 204.
pub const LONG_POLL: Duration = Duration::from_secs(20);
/// The largest JSON request body (a rig request is a few hundred bytes).
const MAX_JSON_BYTES: usize = 64 * 1024;

/// The page, its scripts and the API over `studio`; with a `token`, every `/api/…`
/// request must present it (`Authorization: Bearer …` or `?token=…`), or gets 401. The
/// page and its scripts are served to anyone (they hold nothing of the user's).
pub fn router(studio: Arc<Studio>, token: Option<String>) -> Router {
    let token: Option<Arc<str>> = token.map(Arc::from);
    let guard = axum::middleware::from_fn(move |req: Request, next: Next| {
        let token = token.clone();
        async move { needs_token(token.as_deref(), req, next).await }
    });
    Router::new()
        .route("/api/lighting", get(lighting))
        .route("/api/status", get(status))
        .route("/api/wait", get(wait))
        .route("/api/documents/{sequence}", get(document))
        .route("/api/documents/{sequence}/frame", get(frame))
        .route("/api/scene.glb", get(scene))
        .route(
            "/api/rig",
            post(rig).layer(DefaultBodyLimit::max(MAX_JSON_BYTES)),
        )
        .route(
            "/api/export/{name}",
            post(export).layer(DefaultBodyLimit::max(MAX_JSON_BYTES)),
        )
        .route(
            "/api/stills",
            post(add_still).layer(DefaultBodyLimit::max(MAX_STILL_BYTES)),
        )
        .route("/api/stills/{id}", get(analyse_still))
        .fallback(static_file)
        .layer(guard)
        .with_state(studio)
}

/// The token check of the API; the `token` parameter is taken off the URL either way
/// (the handlers refuse parameters they do not know).
async fn needs_token(token: Option<&str>, mut req: Request, next: Next) -> Response {
    let path = req.uri().path();
    if path == "/api" || path.starts_with("/api/") {
        if let Some(want) = token {
            if !crate::common::serving::presents(req.uri(), req.headers(), want) {
                let mut r = error(
                    StatusCode::UNAUTHORIZED,
                    "unauthorised: this studio needs the token it printed at start \
                     (Authorization: Bearer TOKEN, or ?token=TOKEN)",
                );
                r.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    header::HeaderValue::from_static("Bearer realm=\"elum studio\""),
                );
                return r;
            }
        }
        *req.uri_mut() = crate::common::serving::without_token(req.uri());
    }
    next.run(req).await
}

/// A request refused before it reaches the studio (a foreign `Host` or `Origin`): JSON,
/// as every failure of the API.
pub fn refuse(status: StatusCode, reason: &str) -> Response {
    error(status, reason)
}

/// The last accepted light document, as the JSON `elum analyze --format json` writes; 404
/// before any has arrived.
async fn lighting(State(studio): State<Arc<Studio>>) -> Response {
    match studio.last() {
        Some(doc) => (
            StatusCode::OK,
            [
                (header::CONTENT_TYPE, "application/json".to_string()),
                (
                    header::HeaderName::from_static("x-elum-sequence"),
                    doc.sequence.to_string(),
                ),
            ],
            doc.json.clone(),
        )
            .into_response(),
        None => error(StatusCode::NOT_FOUND, "no light document has arrived yet"),
    }
}

/// The scene's name and the current document (the bundled one before any arrives).
async fn status(State(studio): State<Arc<Studio>>) -> Response {
    let current = studio.last().or_else(|| studio.document(0));
    let character = studio.scene.scene.characters().next().map(|c| {
        let b = c.bounds();
        serde_json::json!({
            "name": c.name,
            "min": [b.min.x, b.min.y, b.min.z],
            "max": [b.max.x, b.max.y, b.max.z],
        })
    });
    Json(serde_json::json!({
        "scene": studio.scene.name,
        "character": character,
        "current": current.as_deref().map(|d| studio.describe(d)),
        "version": env!("CARGO_PKG_VERSION"),
    }))
    .into_response()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct After {
    #[serde(default)]
    after: u64,
}

/// Long poll: the next document from the live link after `after`, or 204 after
/// [`LONG_POLL`].
async fn wait(
    State(studio): State<Arc<Studio>>,
    query: Result<Query<After>, QueryRejection>,
) -> Response {
    let Ok(Query(After { after })) = query else {
        return error(StatusCode::BAD_REQUEST, "after: expected a document number");
    };
    match studio.next_arrival(after, LONG_POLL).await {
        Some(seq) => match studio.document(seq) {
            Some(doc) => Json(studio.describe(&doc)).into_response(),
            None => StatusCode::NO_CONTENT.into_response(),
        },
        None => StatusCode::NO_CONTENT.into_response(),
    }
}

async fn document(
    State(studio): State<Arc<Studio>>,
    path: Result<Path<u64>, PathRejection>,
) -> Response {
    let Ok(Path(sequence)) = path else {
        return error(StatusCode::BAD_REQUEST, "expected a document number");
    };
    match studio.document(sequence) {
        Some(doc) => Json(studio.describe(&doc)).into_response(),
        None => failure(&SessionError::UnknownDocument(sequence)),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct At {
    t: f64,
}

/// A frame of a track's source clip, as JPEG.
async fn frame(
    State(studio): State<Arc<Studio>>,
    path: Result<Path<u64>, PathRejection>,
    query: Result<Query<At>, QueryRejection>,
) -> Response {
    let Ok(Path(sequence)) = path else {
        return error(StatusCode::BAD_REQUEST, "expected a document number");
    };
    let Ok(Query(At { t })) = query else {
        return error(StatusCode::BAD_REQUEST, "t: expected a time in seconds");
    };
    blocking(
        move || studio.clip_frame(sequence, t),
        |jpeg| ([(header::CONTENT_TYPE, "image/jpeg")], jpeg).into_response(),
    )
    .await
}

async fn scene(State(studio): State<Arc<Studio>>) -> Response {
    blocking(
        move || studio.scene_glb(),
        |glb| ([(header::CONTENT_TYPE, "model/gltf-binary")], glb).into_response(),
    )
    .await
}

async fn rig(
    State(studio): State<Arc<Studio>>,
    body: Result<Json<RigRequest>, JsonRejection>,
) -> Response {
    let request = match body {
        Ok(Json(r)) => r,
        Err(e) => return rejected(e),
    };
    blocking(move || studio.rig(&request), |v| Json(v).into_response()).await
}

async fn export(
    State(studio): State<Arc<Studio>>,
    Path(name): Path<String>,
    body: Result<Json<RigRequest>, JsonRejection>,
) -> Response {
    let Some(what) = Export::from_name(&name) else {
        return error(
            StatusCode::NOT_FOUND,
            "exports: rig.gltf, rig.glb, rig.xml, snapshot.png, view.png",
        );
    };
    let request = match body {
        Ok(Json(r)) => r,
        Err(e) => return rejected(e),
    };
    blocking(
        move || studio.export(&request, what),
        move |(bytes, file)| {
            (
                [
                    (header::CONTENT_TYPE, what.content_type().to_string()),
                    (
                        header::CONTENT_DISPOSITION,
                        format!("attachment; filename=\"{file}\""),
                    ),
                ],
                bytes,
            )
                .into_response()
        },
    )
    .await
}

/// A dropped still: the body is the file, `x-file-name` its name.
async fn add_still(State(studio): State<Arc<Studio>>, headers: HeaderMap, body: Bytes) -> Response {
    if body.is_empty() {
        return error(StatusCode::BAD_REQUEST, "the still is empty");
    }
    let name = headers
        .get("x-file-name")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("dropped still")
        .to_string();
    match studio.add_still(&name, body.to_vec()) {
        Ok(id) => (StatusCode::CREATED, Json(serde_json::json!({ "id": id }))).into_response(),
        Err(e) => failure(&e),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ThresholdQuery {
    #[serde(default)]
    threshold: Option<String>,
}

async fn analyse_still(
    State(studio): State<Arc<Studio>>,
    path: Result<Path<u64>, PathRejection>,
    query: Result<Query<ThresholdQuery>, QueryRejection>,
) -> Response {
    let Ok(Path(id)) = path else {
        return error(StatusCode::BAD_REQUEST, "expected a still number");
    };
    let Ok(Query(q)) = query else {
        return error(StatusCode::BAD_REQUEST, "threshold: expected auto or 0-255");
    };
    let threshold = match q.threshold.as_deref().unwrap_or("auto").parse() {
        Ok(t) => t,
        Err(e) => return error(StatusCode::BAD_REQUEST, &format!("{e}")),
    };
    blocking(
        move || studio.analyse_still(id, threshold),
        |v| Json(v).into_response(),
    )
    .await
}

/// The page and its scripts; 404 for anything else.
async fn static_file(uri: Uri) -> Response {
    match assets::find(uri.path()) {
        Some(a) => (
            [
                (header::CONTENT_TYPE, a.content_type),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            a.body,
        )
            .into_response(),
        None => error(StatusCode::NOT_FOUND, "no such resource"),
    }
}

/// Run `work` on a blocking thread and answer with `ok` or the error's status.
async fn blocking<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, SessionError> + Send + 'static,
    ok: impl FnOnce(T) -> Response,
) -> Response {
    match tokio::task::spawn_blocking(work).await {
        Ok(Ok(v)) => ok(v),
        Ok(Err(e)) => failure(&e),
        Err(_) => error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the request's work stopped unexpectedly",
        ),
    }
}

fn failure(e: &SessionError) -> Response {
    let status = if e.is_bad_request() {
        StatusCode::BAD_REQUEST
    } else if e.is_forbidden() {
        StatusCode::FORBIDDEN
    } else if e.is_not_found() {
        StatusCode::NOT_FOUND
    } else if e.is_client_error() {
        StatusCode::UNPROCESSABLE_ENTITY
    } else {
        StatusCode::INTERNAL_SERVER_ERROR
    };
    error(status, &e.to_string())
}

fn rejected(e: JsonRejection) -> Response {
    let status = e.status();
    let status = if status.is_client_error() {
        status
    } else {
        StatusCode::BAD_REQUEST
    };
    error(status, &e.body_text())
}

fn error(status: StatusCode, message: &str) -> Response {
    (
        status,
        [(header::CONTENT_TYPE, "application/json")],
        serde_json::json!({ "error": message }).to_string(),
    )
        .into_response()
}
