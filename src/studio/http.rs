//! The studio's HTTP API (axum): `GET /api/lighting`.

use super::Studio;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use std::sync::Arc;

/// The API's routes over `studio`.
pub fn router(studio: Arc<Studio>) -> Router {
    Router::new()
        .route("/api/lighting", get(lighting))
        .fallback(not_found)
        .with_state(studio)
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

async fn not_found() -> Response {
    error(StatusCode::NOT_FOUND, "no such resource")
}

fn error(status: StatusCode, message: &str) -> Response {
    (
        status,
        [(header::CONTENT_TYPE, "application/json")],
        serde_json::json!({ "error": message }).to_string(),
    )
        .into_response()
}
