//! Serving an axum router over HTTP/1.1 with the bounds a server facing hostile clients
//! needs, shared by the studio (`crate::studio`) and the study server (`crate::study`).
//! `axum::serve` sets no timer, so hyper's header-read timeout never fires and a client
//! that sends half a request line (slowloris) holds its connection for ever. Here:
//!
//! - **headers** must arrive within [`HttpLimits::header_timeout`] (each request, the
//!   first byte of an idle keep-alive connection's next request included), or the
//!   connection is closed;
//! - **requests** (reading the body, the handler's work, a long poll) end within
//!   [`HttpLimits::request_timeout`], answered 408 when they do not;
//! - **connections** are at most [`HttpLimits::max_connections`] at once; one more is
//!   closed at once, before anything is read.

use axum::extract::Request;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// How long and how many (defaults: 10 s for headers, 60 s a request, 1024 connections).
#[derive(Debug, Clone, Copy)]
pub struct HttpLimits {
    pub header_timeout: Duration,
    pub request_timeout: Duration,
    pub max_connections: usize,
}

impl Default for HttpLimits {
    fn default() -> Self {
        HttpLimits {
            header_timeout: Duration::from_secs(10),
            request_timeout: Duration::from_secs(60),
            max_connections: 1024,
        }
    }
}

/// Serve `router` on `listener` until the task is dropped; fails only when accepting
/// cannot go on.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: HttpLimits,
) -> std::io::Result<()> {
    let request_timeout = limits.request_timeout;
    let router = router.layer(axum::middleware::from_fn(
        move |req: Request, next: Next| bounded(req, next, request_timeout),
    ));
    let permits = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    loop {
        let stream = match listener.accept().await {
            Ok((stream, _)) => stream,
            // Out of descriptors, a reset before accept: only that connection is lost;
            // back off briefly so a storm does not spin.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(5)).await;
                continue;
            }
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let service = TowerToHyperService::new(router.clone());
        tokio::spawn(async move {
            let connection = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(limits.header_timeout)
                .serve_connection(TokioIo::new(stream), service);
            // A connection that fails (reset, timeout, garbage) ends alone.
            let _ = connection.await;
            drop(permit);
        });
    }
}

async fn bounded(req: Request, next: Next, limit: Duration) -> Response {
    match tokio::time::timeout(limit, next.run(req)).await {
        Ok(response) => response,
        Err(_) => (
            axum::http::StatusCode::REQUEST_TIMEOUT,
            [(axum::http::header::CONTENT_TYPE, "application/json")],
            serde_json::json!({
                "error": format!("the request took longer than {} s", limit.as_secs_f64())
            })
            .to_string(),
        )
            .into_response(),
    }
}
