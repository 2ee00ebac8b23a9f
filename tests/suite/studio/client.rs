//! A studio started in this test process on free ports, and a small HTTP/1.1 client for
//! its API (one request per connection, `Connection: close`), so the tests see the exact
//! status lines and bodies a browser would.

use elumination::studio::{self, Config, Limits, Listening, Studio};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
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

/// An HTTP answer: status, headers (lower-case names) and body bytes.
pub struct Answer {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", self.text()))
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Send raw request bytes; parse the answer (Content-Length or chunked).
pub fn raw(at: SocketAddr, request: &[u8]) -> Answer {
    let mut s = TcpStream::connect(at).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    // The server may answer (and close) before reading an oversized body: ignore a
    // broken pipe while writing.
    let _ = s.write_all(request);
    let mut bytes = Vec::new();
    let _ = s.read_to_end(&mut bytes);
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no HTTP head in {:?}", String::from_utf8_lossy(&bytes)));
    let head = String::from_utf8_lossy(&bytes[..split]).into_owned();
    let mut body = bytes[split + 4..].to_vec();
    let mut lines = head.split("\r\n");
    let status = lines.next().unwrap()[9..12].parse().unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    if headers
        .iter()
        .any(|(n, v)| n == "transfer-encoding" && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Answer {
        status,
        headers,
        body,
    }
}

fn dechunk(mut data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let Some(end) = data.windows(2).position(|w| w == b"\r\n") else {
            return out;
        };
        let size = usize::from_str_radix(std::str::from_utf8(&data[..end]).unwrap().trim(), 16)
            .unwrap_or(0);
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&data[end + 2..end + 2 + size]);
        data = &data[end + 2 + size + 2..];
    }
}

pub fn request(at: SocketAddr, method: &str, path: &str, headers: &str, body: &[u8]) -> Answer {
    let mut req = format!(
        "{method} {path} HTTP/1.1\r\nHost: studio\r\nConnection: close\r\n{headers}Content-Length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    req.extend_from_slice(body);
    raw(at, &req)
}

/// `GET path`: (status, body as text).
pub fn get(at: SocketAddr, path: &str) -> (u16, String) {
    let a = request(at, "GET", path, "", b"");
    (a.status, a.text())
}

/// `POST path` with a JSON body.
pub fn post_json(at: SocketAddr, path: &str, body: &serde_json::Value) -> Answer {
    request(
        at,
        "POST",
        path,
        "Content-Type: application/json\r\n",
        body.to_string().as_bytes(),
    )
}
