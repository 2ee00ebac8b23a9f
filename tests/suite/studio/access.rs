//! Issue 27: who may use the studio. With a token (`--public` makes one, `--token` gives
//! one), the API and the live link need it; a missing or wrong one is refused (401,
//! `error: unauthorised`) and nothing is stored. On every studio, a foreign `Host` (DNS
//! rebinding) gets 421 and a state-changing request from another site's page gets 403.

use elumination::studio::{Config, Listening};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;

use super::client::{get, post_json, request, send, Answer};

const TOKEN: &str = "t0ken-for-the-tests_1";

fn start(token: Option<&str>, allowed_hosts: &[&str]) -> Listening {
    super::confine::start_configured(Config {
        token: token.map(str::to_string),
        allowed_hosts: allowed_hosts.iter().map(|h| h.to_string()).collect(),
        ..Config::default()
    })
    .0
}

fn still_json() -> String {
    let lighting = elumination::analyse(
        &elumination::Reference::Default,
        &elumination::AnalyseOptions::default(),
    )
    .unwrap()
    .lighting;
    elumination::write_lighting(&lighting, elumination::LightFormat::Json)
}

fn raw(at: SocketAddr, method: &str, path: &str, headers: &[&str], body: &[u8]) -> Answer {
    crate::support::http::exact(at, method, path, headers, body).unwrap()
}

fn bearer(token: &str) -> String {
    format!("Bearer {token}")
}

#[test]
fn with_a_token_the_api_needs_it_and_refuses_without_storing() {
    let at = start(Some(TOKEN), &[]);
    let auth = bearer(TOKEN);
    let with = [("Authorization", auth.as_str())];
    // Missing, wrong (header and query), a prefix of it: 401, one line, nothing done.
    let wrong = bearer("t0ken-for-the-tests_2");
    let short = bearer(&TOKEN[..TOKEN.len() - 1]);
    for (path, headers) in [
        ("/api/status", vec![]),
        ("/api/status", vec![("Authorization", wrong.as_str())]),
        ("/api/status", vec![("Authorization", short.as_str())]),
        ("/api/status?token=nope", vec![]),
        ("/api/status?token=", vec![]),
        ("/api/lighting", vec![("Authorization", "Basic dDBrZW4=")]),
        ("/api/documents/0", vec![]),
        ("/api/documents/0/frame?t=0", vec![]),
        ("/api/scene.glb", vec![]),
        ("/api/wait?after=0", vec![]),
    ] {
        let a = request(at.http, "GET", path, &headers, b"");
        assert_eq!(a.status, 401, "{path} {headers:?}: {}", a.text());
        assert!(a.json()["error"]
            .as_str()
            .unwrap()
            .starts_with("unauthorised"));
        assert_eq!(
            a.header("www-authenticate"),
            Some("Bearer realm=\"elum studio\"")
        );
    }
    let rig = post_json(at.http, "/api/rig", &json!({"document": 0}));
    assert_eq!(rig.status, 401);
    let png = std::fs::read(crate::support::fixture("stills/default-still.jpg")).unwrap();
    let still = request(
        at.http,
        "POST",
        "/api/stills",
        &[("x-file-name", "a.jpg")],
        &png,
    );
    assert_eq!(still.status, 401);
    // The right token, as a header or in the query (the handlers never see it).
    let a = request(at.http, "GET", "/api/status", &with, b"");
    assert_eq!(a.status, 200, "{}", a.text());
    let a = request(
        at.http,
        "GET",
        &format!("/api/status?token={TOKEN}"),
        &[],
        b"",
    );
    assert_eq!(a.status, 200, "{}", a.text());
    let a = request(
        at.http,
        "GET",
        &format!("/api/documents/0/frame?t=0&token={TOKEN}"),
        &[],
        b"",
    );
    assert_eq!(
        a.status,
        404,
        "the token is taken off the query: {}",
        a.text()
    );
    // Nothing was stored by the refused requests: no still 1, no document 1.
    let a = request(at.http, "GET", "/api/stills/1", &with, b"");
    assert_eq!(a.status, 404, "{}", a.text());
    let a = request(at.http, "GET", "/api/documents/1", &with, b"");
    assert_eq!(a.status, 404, "{}", a.text());
    // The page itself (no data of the user's) is served to anyone.
    let page = request(at.http, "GET", "/", &[], b"");
    assert_eq!(page.status, 200);
    assert_eq!(request(at.http, "GET", "/studio.js", &[], b"").status, 200);
}

#[test]
fn with_a_token_the_live_link_needs_it_and_refuses_without_storing() {
    let at = start(Some(TOKEN), &[]);
    let doc = still_json();
    let lighting = || {
        request(
            at.http,
            "GET",
            &format!("/api/lighting?token={TOKEN}"),
            &[],
            b"",
        )
    };
    let refused = [
        doc.clone(),
        format!("token: nope\n{doc}"),
        format!("token: {}\n{doc}", &TOKEN[1..]),
        format!("token:\n{doc}"),
        format!("Token: {TOKEN}\n{doc}"),
        format!("{doc}\ntoken: {TOKEN}\n"),
    ];
    for bytes in &refused {
        let answer = send(at.tcp, bytes.as_bytes());
        assert!(answer.starts_with("error: unauthorised"), "{answer}");
        assert_eq!(answer.lines().count(), 1);
        assert_eq!(lighting().status, 404, "nothing stored");
    }
    // Refused at once, without reading the rest: a sender of 20 MB without the token (the
    // size limit would say "larger than 16 MiB" had it been read).
    let answer = {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(at.tcp).unwrap();
        let chunk = vec![b'x'; 1024 * 1024];
        for _ in 0..20 {
            if s.write_all(&chunk).is_err() {
                break;
            }
        }
        let _ = s.shutdown(std::net::Shutdown::Write);
        let mut answer = String::new();
        let _ = s.read_to_string(&mut answer);
        answer
    };
    assert!(answer.starts_with("error: unauthorised"), "{answer}");
    // The right token and no document: an empty document.
    let answer = send(at.tcp, format!("token: {TOKEN}").as_bytes());
    assert_eq!(answer, "error: empty document");
    // The right first line (with \r\n too), as `elum analyze --send --token` writes it.
    for line in [format!("token: {TOKEN}\n"), format!("token: {TOKEN}\r\n")] {
        let answer = send(at.tcp, format!("{line}{doc}").as_bytes());
        assert!(answer.starts_with("ok: 1 analysis"), "{answer}");
    }
    assert_eq!(lighting().status, 200);
}

#[test]
fn without_a_token_a_token_line_is_ignored() {
    let at = start(None, &[]);
    let answer = send(
        at.tcp,
        format!("token: anything\n{}", still_json()).as_bytes(),
    );
    assert!(answer.starts_with("ok: "), "{answer}");
    assert_eq!(get(at.http, "/api/lighting").0, 200);
}

#[test]
fn a_foreign_host_is_misdirected_and_a_foreign_origin_forbidden() {
    let at = start(None, &["studio.lan"]);
    let port = at.http.port();
    // The loopback names and the bound address, with or without a port, and the allowed
    // name: served.
    for host in [
        format!("127.0.0.1:{port}"),
        "127.0.0.1".to_string(),
        format!("localhost:{port}"),
        "localhost".to_string(),
        format!("[::1]:{port}"),
        "studio.lan".to_string(),
        format!("STUDIO.lan:{port}"),
    ] {
        let a = raw(
            at.http,
            "GET",
            "/api/status",
            &[&format!("Host: {host}")],
            b"",
        );
        assert_eq!(a.status, 200, "{host}: {}", a.text());
    }
    // Another name (what a DNS-rebound page sends), no Host, an absolute URI naming one:
    // refused before anything is served, the page included.
    for (path, headers) in [
        ("/api/status", vec!["Host: evil.example".to_string()]),
        ("/api/status", vec![format!("Host: evil.example:{port}")]),
        ("/", vec!["Host: evil.example".to_string()]),
        (
            "/api/lighting",
            vec!["Host: localhost.evil.example".to_string()],
        ),
        ("/api/status", vec!["Host: 10.1.2.3".to_string()]),
        (
            "http://evil.example/api/status",
            vec![format!("Host: 127.0.0.1:{port}")],
        ),
    ] {
        let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
        let a = raw(at.http, "GET", path, &headers, b"");
        assert_eq!(a.status, 421, "{path} {headers:?}: {}", a.text());
        let reason = a.json()["error"].as_str().unwrap().to_string();
        assert!(
            reason.contains("Host") && reason.lines().count() == 1,
            "{reason}"
        );
    }
    let a = raw(at.http, "GET", "/api/status", &[], b"");
    assert_eq!(a.status, 400, "no Host: {}", a.text());

    // State-changing requests: from this page's own origin, or with no Origin (curl),
    // served; from another site's page, 403 and nothing stored.
    let host = format!("Host: 127.0.0.1:{port}");
    let json_type = "Content-Type: application/json";
    let body = br#"{"document": 0}"#;
    for origin in [None, Some(format!("Origin: http://127.0.0.1:{port}"))] {
        let mut headers = vec![host.as_str(), json_type];
        headers.extend(origin.as_deref());
        let a = raw(at.http, "POST", "/api/rig", &headers, body);
        assert_eq!(a.status, 200, "{origin:?}: {}", a.text());
    }
    let jpeg = std::fs::read(crate::support::fixture("stills/default-still.jpg")).unwrap();
    for origin in [
        "http://evil.example".to_string(),
        format!("http://evil.example:{port}"),
        "http://127.0.0.1:1".to_string(),
        format!("http://localhost:{port}"),
        format!("https://127.0.0.1:{port}"),
        "null".to_string(),
    ] {
        let o = format!("Origin: {origin}");
        let a = raw(at.http, "POST", "/api/rig", &[&host, json_type, &o], body);
        assert_eq!(a.status, 403, "{origin}: {}", a.text());
        let reason = a.json()["error"].as_str().unwrap().to_string();
        assert!(reason.contains("another site"), "{reason}");
        let a = raw(at.http, "POST", "/api/stills", &[&host, &o], &jpeg);
        assert_eq!(a.status, 403, "{origin}: {}", a.text());
    }
    assert_eq!(get(at.http, "/api/stills/1").0, 404, "no still was stored");
    // A read from another site's page is not refused (the browser keeps its answer from
    // that page: no CORS headers).
    let a = raw(
        at.http,
        "GET",
        "/api/status",
        &[&host, "Origin: http://evil.example"],
        b"",
    );
    assert_eq!(a.status, 200);
    assert!(a.header("access-control-allow-origin").is_none());
}

/// `elum studio` with `args` (in `dir`, or here), and the lines it printed at start.
pub(super) fn spawn_studio(
    args: &[&str],
    dir: Option<&std::path::Path>,
) -> (std::process::Child, Vec<String>) {
    let mut command = std::process::Command::new(assert_cmd::cargo::cargo_bin("elum"));
    if let Some(d) = dir {
        command.current_dir(d);
    }
    let mut child = command
        .args(["studio", "--tcp", "127.0.0.1:0", "--http", "127.0.0.1:0"])
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    while !seen
        .iter()
        .any(|l: &String| l.starts_with("elum studio: media from"))
    {
        seen.push(
            lines
                .next()
                .expect("the studio prints its addresses")
                .unwrap(),
        );
    }
    (child, seen)
}

/// A process killed when the test ends, however it ends.
pub(super) struct Killed(pub std::process::Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub(super) fn printed<'a>(lines: &'a [String], prefix: &str) -> &'a str {
    lines
        .iter()
        .find_map(|l| l.strip_prefix(prefix))
        .unwrap_or_else(|| panic!("no '{prefix}' in {lines:?}"))
}

#[test]
fn public_prints_a_random_token_that_analyze_send_takes() {
    let (child, lines) = spawn_studio(&["--public"], None);
    let _child = Killed(child);
    let page = printed(&lines, "elum studio: page on ");
    let tcp = printed(&lines, "elum studio: live link on tcp://");
    let token = printed(&lines, "elum studio: token ");
    assert_eq!(token.len(), 32, "{token}");
    assert!(token.bytes().all(|b| b.is_ascii_hexdigit()));
    assert!(page.ends_with(&format!("/?token={token}")), "{page}");
    let http: SocketAddr = page
        .strip_prefix("http://")
        .and_then(|p| p.split('/').next())
        .unwrap()
        .parse()
        .unwrap();
    // Another start, another token.
    let (other, again) = spawn_studio(&["--public"], None);
    let _other = Killed(other);
    assert_ne!(printed(&again, "elum studio: token "), token);

    let still = crate::support::fixture("stills/default-still.jpg");
    let analyze = |extra: &[&str]| {
        crate::support::elum()
            .arg("analyze")
            .arg(&still)
            .args(["--send", tcp])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = analyze(&[]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error: unauthorised"), "{err}");
    let out = analyze(&["--token", "0123456789abcdef0123456789abcdef"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(get(http, &format!("/api/lighting?token={token}")).0, 404);
    let out = analyze(&["--token", token]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (status, body) = get(http, &format!("/api/lighting?token={token}"));
    assert_eq!(status, 200, "{body}");
    assert_eq!(get(http, "/api/lighting").0, 401);
    let v: Value = serde_json::from_str(&body).unwrap();
    assert!(v["analyses"][0]["source"]
        .as_str()
        .unwrap()
        .ends_with("default-still.jpg"));
}

#[test]
fn a_given_token_works_on_loopback_and_bad_values_are_refused() {
    let (child, lines) = spawn_studio(&["--token", TOKEN], None);
    let _child = Killed(child);
    let page = printed(&lines, "elum studio: page on ");
    assert!(page.ends_with(&format!("?token={TOKEN}")), "{page}");
    let http: SocketAddr = page[7..].split('/').next().unwrap().parse().unwrap();
    assert_eq!(get(http, "/api/status").0, 401);
    assert_eq!(get(http, &format!("/api/status?token={TOKEN}")).0, 200);
    for bad in [
        vec!["--token", ""],
        vec!["--token", "has space"],
        vec!["--token", "a&b"],
        vec!["--allowed-host", "evil/x"],
        vec!["--allowed-host", "name:8080"],
    ] {
        let out = crate::support::elum()
            .args(["studio", "--tcp", "127.0.0.1:0", "--http", "127.0.0.1:0"])
            .args(&bad)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let out = crate::support::elum()
        .args(["analyze", "--token", TOKEN])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "--token needs --send");
}
