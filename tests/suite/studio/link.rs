//! The studio's live link and HTTP API (issue 13, parts 1-2), through a studio started in
//! this process on free ports: the protocol, the limits, the API, and a load test
//! (garbage, an oversized blob and idle connections do not stop a valid document).

use elumination::studio::Limits;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::time::{Duration, Instant};

use super::client::{get, send, start};

fn still_xml() -> String {
    let lighting = elumination::analyse(
        &elumination::Reference::Default,
        &elumination::AnalyseOptions::default(),
    )
    .unwrap()
    .lighting;
    elumination::write_lighting(&lighting, elumination::LightFormat::Xml)
}

#[test]
fn documents_are_answered_in_one_line_and_served_as_json() {
    let at = start(Limits::default());
    let (status, body) = get(at.http, "/api/lighting");
    assert_eq!(status, 404, "{body}");
    assert!(body.contains("no light document"));
    let xml = still_xml();
    let answer = send(at.tcp, xml.as_bytes());
    assert!(answer.starts_with("ok: 1 analysis"), "{answer}");
    assert!(answer.contains("theta 142.6"), "{answer}");
    let (status, body) = get(at.http, "/api/lighting");
    assert_eq!(status, 200);
    // The same JSON `elum analyze --format json` writes.
    let doc = elumination::read_lighting_bytes("x", xml.as_bytes()).unwrap();
    assert_eq!(
        body,
        elumination::write_lighting(&doc, elumination::LightFormat::Json)
    );
    // JSON is accepted too; garbage and an image are refused in one line each.
    assert!(send(at.tcp, body.as_bytes()).starts_with("ok: "));
    for bad in [
        &b"<Lighting version=\"1\"><Analysis>"[..],
        b"\x89PNG\r\n\x1a\n....",
        b"hello",
    ] {
        let answer = send(at.tcp, bad);
        assert!(answer.starts_with("error: "), "{answer}");
        assert_eq!(answer.lines().count(), 1);
    }
    let (status, _) = get(at.http, "/nothing/here");
    assert_eq!(status, 404);
}

#[test]
fn limits_answer_oversized_slow_and_crowded_senders() {
    let limits = Limits {
        max_document: 1024 * 1024,
        idle_timeout: Duration::from_millis(300),
        total_timeout: Duration::from_secs(2),
        max_connections: 4,
    };
    let at = start(limits);
    // Past the size limit: answered without reading the rest.
    let mut s = TcpStream::connect(at.tcp).unwrap();
    let chunk = vec![b'<'; 64 * 1024];
    let mut sent = 0;
    while sent < 4 * 1024 * 1024 {
        if s.write_all(&chunk).is_err() {
            break;
        }
        sent += chunk.len();
    }
    let _ = s.shutdown(Shutdown::Write);
    let mut answer = String::new();
    let _ = s.read_to_string(&mut answer);
    assert!(
        answer.starts_with("error: the document is larger than 1 MiB"),
        "{answer}"
    );
    // An idle sender is answered after the idle timeout.
    let mut idle = TcpStream::connect(at.tcp).unwrap();
    idle.write_all(b"<Lighting").unwrap();
    let mut answer = String::new();
    idle.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("error: no data for 0.3 s"), "{answer}");
    // More connections than allowed: the extra one is refused at once.
    let held: Vec<TcpStream> = (0..4)
        .map(|_| TcpStream::connect(at.tcp).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(50));
    let mut extra = TcpStream::connect(at.tcp).unwrap();
    let mut answer = String::new();
    extra.read_to_string(&mut answer).unwrap();
    assert!(
        answer.starts_with("error: too many connections"),
        "{answer}"
    );
    drop(held);
}

#[test]
fn garbage_a_huge_blob_and_idle_connections_do_not_stop_a_valid_document() {
    let at = start(Limits::default());
    // 20 idle connections held open.
    let idle: Vec<TcpStream> = (0..20)
        .map(|_| TcpStream::connect(at.tcp).unwrap())
        .collect();
    // 200 garbage connections, 8 at a time.
    let garbage: Vec<_> = (0..8)
        .map(|t| {
            std::thread::spawn(move || {
                for k in 0..25 {
                    let junk: Vec<u8> = (0..(100 + 37 * k))
                        .map(|i| ((i * 31 + t) % 251) as u8)
                        .collect();
                    let answer = send(at.tcp, &junk);
                    assert!(answer.starts_with("error: "), "{answer}");
                }
            })
        })
        .collect();
    // A 20 MB blob.
    let blob = std::thread::spawn(move || {
        let mut s = TcpStream::connect(at.tcp).unwrap();
        let chunk = vec![b'{'; 1024 * 1024];
        for _ in 0..20 {
            if s.write_all(&chunk).is_err() {
                break;
            }
        }
        let _ = s.shutdown(Shutdown::Write);
        let mut answer = String::new();
        let _ = s.read_to_string(&mut answer);
        answer
    });
    for g in garbage {
        g.join().unwrap();
    }
    assert!(blob
        .join()
        .unwrap()
        .starts_with("error: the document is larger than 16 MiB"));
    // Still serving: a valid document is accepted and shown.
    let xml = still_xml();
    let t0 = Instant::now();
    let answer = send(at.tcp, xml.as_bytes());
    let accepted = t0.elapsed();
    assert!(answer.starts_with("ok: "), "{answer}");
    let (status, body) = get(at.http, "/api/lighting");
    let shown = t0.elapsed();
    assert_eq!(status, 200);
    assert!(body.contains("builtin:default-still"));
    eprintln!(
        "studio load: with 20 idle connections open after 200 garbage documents and a 20 MB \
         blob, a valid document was accepted in {:.1} ms and served by the API in {:.1} ms",
        accepted.as_secs_f64() * 1e3,
        shown.as_secs_f64() * 1e3
    );
    drop(idle);
}

#[test]
fn elum_analyze_send_reports_the_studios_answer_in_its_status() {
    let at = start(Limits::default());
    let out = crate::support::elum()
        .args(["analyze", "--send", &at.tcp.to_string()])
        .assert()
        .success();
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("ok: 1 analysis"), "{stderr}");
    assert!(
        out.get_output().stdout.is_empty(),
        "sent instead of printed"
    );
    // A studio that is not there: one line, status 1.
    let closed = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let nowhere = closed.local_addr().unwrap();
    drop(closed);
    let out = crate::support::elum()
        .args(["analyze", "--send", &nowhere.to_string()])
        .assert()
        .code(1);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains(&nowhere.to_string()) && !stderr.contains("os error"),
        "{stderr}"
    );
    // The studio refuses a public address without --public.
    let out = crate::support::elum()
        .args(["studio", "--tcp", "0.0.0.0:0"])
        .assert()
        .code(2);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("--public"), "{stderr}");
}

/// Forged HTTP: malformed requests get 4xx answers, and the API keeps serving.
#[test]
fn forged_http_requests_are_refused_and_the_api_keeps_serving() {
    let at = start(Limits::default());
    let raw = |bytes: &[u8]| -> String {
        let mut s = TcpStream::connect(at.http).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.write_all(bytes).unwrap();
        let mut out = vec![0u8; 512];
        let n = s.read(&mut out).unwrap_or(0);
        String::from_utf8_lossy(&out[..n]).into_owned()
    };
    let long = format!("GET /{} HTTP/1.1\r\nHost: x\r\n\r\n", "a".repeat(100_000));
    let forged: [&[u8]; 4] = [
        b"GARBAGE\r\n\r\n",
        b"GET /api/lighting HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n",
        long.as_bytes(),
        b"POST /api/lighting HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nabc",
    ];
    for request in forged {
        let answer = raw(request);
        let status: u16 = answer.get(9..12).and_then(|s| s.parse().ok()).unwrap_or(0);
        assert!((400..500).contains(&status), "{answer}");
    }
    assert!(send(at.tcp, still_xml().as_bytes()).starts_with("ok: "));
    assert_eq!(get(at.http, "/api/lighting").0, 200);
}
