//! A studio started in this test process on free ports, and requests to its API through
//! the suite's HTTP client (`support::http`).

use elumination::studio::{self, Config, Limits, Listening, Studio};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

/// Start a studio on the bundled scene (or `scene`) with `limits`; its addresses.
pub fn start_with(limits: Limits, scene: Option<&std::path::Path>) -> Listening {
    let (tx, rx) = std::sync::mpsc::channel();
    let scene = elumination::load_scene(scene).expect("the scene loads");
    std::thread::spawn(move || {
        let config = Config {
            tcp: SocketAddr::from(([127, 0, 0, 1], 0)),
            http: SocketAddr::from(([127, 0, 0, 1], 0)),
            limits,
            // The tests make their clips in temporary directories: read media there.
            media: Some(std::env::temp_dir()),
            ..Config::default()
        };
        let studio = Studio::new(scene).expect("the studio starts");
        let _ = studio::run(&config, studio, |at| tx.send(at).unwrap(), Arc::new(|_| {}));
    });
    rx.recv_timeout(Duration::from_secs(20))
        .expect("the studio starts")
}

pub fn start(limits: Limits) -> Listening {
    start_with(limits, None)
}

/// Send one document over the live link; the answer line.
pub fn send(at: SocketAddr, doc: &[u8]) -> String {
    elumination::studio::link::send(&at.to_string(), doc, Duration::from_secs(20)).unwrap()
}

pub use crate::support::http::Reply as Answer;

/// One request (`headers` as name/value pairs); fails the test when the exchange fails.
pub fn request(
    at: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Answer {
    crate::support::http::request(at, method, path, headers, body)
        .unwrap_or_else(|e| panic!("{method} {path}: {e}"))
}

/// `GET path`: (status, body as text).
pub fn get(at: SocketAddr, path: &str) -> (u16, String) {
    let a = request(at, "GET", path, &[], b"");
    (a.status, a.text())
}

/// `POST path` with a JSON body.
pub fn post_json(at: SocketAddr, path: &str, body: &serde_json::Value) -> Answer {
    request(
        at,
        "POST",
        path,
        &[("Content-Type", "application/json")],
        body.to_string().as_bytes(),
    )
}
