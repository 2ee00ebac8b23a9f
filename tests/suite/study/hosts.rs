//! Issue 27 on `elum study serve`: it answers only to the loopback names, its bound address
//! and `--allowed-host` names (a foreign `Host`, as a DNS-rebound page sends, gets 421),
//! and refuses form posts from another site's page (403), storing nothing.

use crate::support::study::{self as s, Server};
use std::net::SocketAddr;
use std::time::Duration;

fn raw(at: SocketAddr, method: &str, path: &str, headers: &[&str], body: &[u8]) -> s::Reply {
    crate::support::http::exact(at, method, path, headers, body).unwrap()
}

fn in_progress(server: &Server) -> u64 {
    server.status()["queries"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q["in_progress"].as_u64().unwrap())
        .sum()
}

const FORM: &str = "Content-Type: application/x-www-form-urlencoded";

#[test]
fn a_foreign_host_is_misdirected_and_a_foreign_origin_forbidden() {
    let dir = tempfile::tempdir().unwrap();
    let (study, _) = s::make(dir.path(), 1, 0, 1, 7);
    let server = Server::start(&study, "127.0.0.1:0");
    let at = server.addr;
    let port = at.port();
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        "localhost".to_string(),
        format!("[::1]:{port}"),
    ] {
        let a = raw(at, "GET", "/", &[&format!("Host: {host}")], b"");
        assert_eq!(a.status, 200, "{host}: {}", a.text());
    }
    let admin = format!("/admin/status.json?token={}", server.token);
    for (path, host) in [
        ("/", "evil.example".to_string()),
        ("/", format!("evil.example:{port}")),
        ("/style.css", "127.0.0.1.evil.example".to_string()),
        (admin.as_str(), format!("evil.example:{port}")),
        ("/page/1/image", "evil.example".to_string()),
    ] {
        let a = raw(at, "GET", path, &[&format!("Host: {host}")], b"");
        assert_eq!(a.status, 421, "{path} {host}: {}", a.text());
        assert!(a.text().contains("is not a name this server answers to"));
    }
    // Consent posted from another site's page: refused, no participant made.
    let host = format!("Host: 127.0.0.1:{port}");
    for origin in [
        "http://evil.example".to_string(),
        format!("http://evil.example:{port}"),
        format!("http://127.0.0.1:{}", port.wrapping_add(1).max(1)),
        "null".to_string(),
    ] {
        let o = format!("Origin: {origin}");
        let a = raw(at, "POST", "/start", &[&host, FORM, &o], b"consent=yes");
        assert_eq!(a.status, 403, "{origin}: {}", a.text());
        assert!(a.header("set-cookie").is_none());
        assert!(a.text().contains("another site"), "{}", a.text());
        let a = raw(at, "POST", "/page/1", &[&host, FORM, &o], b"c0=1");
        assert_eq!(a.status, 403, "{origin}: {}", a.text());
    }
    assert_eq!(in_progress(&server), 0, "nobody was added");
    // From the study's own page (or with no Origin): a participant starts.
    let own = format!("Origin: http://127.0.0.1:{port}");
    let a = raw(at, "POST", "/start", &[&host, FORM, &own], b"consent=yes");
    assert_eq!(a.status, 303, "{}", a.text());
    assert_eq!(in_progress(&server), 1);
}

#[test]
fn allowed_host_names_are_answered() {
    let dir = tempfile::tempdir().unwrap();
    let (study, _) = s::make(dir.path(), 1, 0, 1, 7);
    let (tx, rx) = std::sync::mpsc::channel();
    let config = elumination::study_server::Config {
        http: SocketAddr::from(([127, 0, 0, 1], 0)),
        allowed_hosts: vec!["study.example.org".into()],
        ..Default::default()
    };
    std::thread::spawn(move || {
        let _ = elumination::study_server::serve(&study, &config, |at| tx.send(at.http).unwrap());
    });
    let at = rx.recv_timeout(Duration::from_secs(20)).unwrap();
    let proxy = "Host: study.example.org";
    assert_eq!(raw(at, "GET", "/", &[proxy], b"").status, 200);
    assert_eq!(
        raw(at, "GET", "/", &["Host: Study.Example.Org:443"], b"").status,
        200
    );
    assert_eq!(
        raw(at, "GET", "/", &["Host: other.example.org"], b"").status,
        421
    );
    // Behind an HTTPS proxy the browser's origin is https://NAME; another name is refused.
    for (origin, status) in [
        ("Origin: https://study.example.org", 303),
        ("Origin: https://other.example.org", 403),
    ] {
        let a = raw(at, "POST", "/start", &[proxy, FORM, origin], b"consent=yes");
        assert_eq!(a.status, status, "{origin}: {}", a.text());
    }
}

#[test]
fn a_bad_allowed_host_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let (study, _) = s::make(dir.path(), 1, 0, 1, 7);
    for bad in ["http://x", "a b", "name:80", ""] {
        let out = crate::support::elum()
            .args(["study", "serve"])
            .arg(&study)
            .args(["--http", "127.0.0.1:0", "--allowed-host", bad])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("--allowed-host"), "{err}");
    }
}
