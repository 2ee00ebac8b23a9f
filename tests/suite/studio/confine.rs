//! Issue 27: the studio reads clips only under its media directory. A sender names a file
//! in a track's `source`; every way out of the directory is tried (an absolute path, `..`,
//! a symbolic link pointing out, a URL-encoded path, Windows-style paths), and each is
//! refused with 403, one line, and a line in the studio's log, while clips inside are
//! served.

use elumination::studio::{self, Config, Listening, Studio};
use serde_json::Value;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::client::{get, request, send};

/// A studio on the bundled scene and free loopback ports with `config`'s other settings,
/// and what it logs.
pub(super) fn start_configured(config: Config) -> (Listening, Arc<Mutex<Vec<String>>>) {
    let config = Config {
        tcp: SocketAddr::from(([127, 0, 0, 1], 0)),
        http: SocketAddr::from(([127, 0, 0, 1], 0)),
        ..config
    };
    let logged = Arc::new(Mutex::new(Vec::new()));
    let (tx, rx) = std::sync::mpsc::channel();
    let scene = elumination::load_scene(None).unwrap();
    let log = logged.clone();
    std::thread::spawn(move || {
        let studio = Studio::new(scene).unwrap();
        let log: studio::Log = Arc::new(move |line| log.lock().unwrap().push(line));
        let _ = studio::run(&config, studio, |at| tx.send(at).unwrap(), log);
    });
    let at = rx.recv_timeout(Duration::from_secs(20)).unwrap();
    (at, logged)
}

/// A studio confined to `media`, and what it logs.
fn start(media: &Path) -> (Listening, Arc<Mutex<Vec<String>>>) {
    start_configured(Config {
        media: Some(media.to_path_buf()),
        ..Config::default()
    })
}

/// A short clip's track (JSON), as `elum analyze` writes it.
fn track_of(clip: &Path) -> elumination::Lighting {
    let out = crate::support::elum()
        .args(["analyze", "--format", "json", "--step-ms", "200"])
        .arg(clip)
        .output()
        .unwrap();
    assert!(out.status.success());
    elumination::read_lighting_bytes("track", &out.stdout).unwrap()
}

/// The track with every analysis's `source` set to `source`, sent over the live link; its
/// document number.
fn send_naming(at: &Listening, track: &elumination::Lighting, source: &str) -> u64 {
    let mut doc = track.clone();
    for a in &mut doc.analyses {
        a.source = source.to_string();
    }
    let json = elumination::write_lighting(&doc, elumination::LightFormat::Json);
    let answer = send(at.tcp, json.as_bytes());
    assert!(answer.starts_with("ok: "), "{answer}");
    let status: Value = serde_json::from_str(&get(at.http, "/api/status").1).unwrap();
    status["current"]["sequence"].as_u64().unwrap()
}

fn frame(at: &Listening, seq: u64) -> super::client::Answer {
    request(
        at.http,
        "GET",
        &format!("/api/documents/{seq}/frame?t=0.5"),
        &[],
        b"",
    )
}

struct Dirs {
    _media: tempfile::TempDir,
    _outside: tempfile::TempDir,
    media: PathBuf,
    secret: PathBuf,
}

/// A media directory holding `inside.mp4` (and `sub/`), and beside it another directory
/// holding `secret.mp4`, the same clip: served, it would answer 200.
fn dirs() -> Dirs {
    let media_dir = tempfile::tempdir().unwrap();
    let outside_dir = tempfile::tempdir().unwrap();
    let media = media_dir.path().canonicalize().unwrap();
    let outside = outside_dir.path().canonicalize().unwrap();
    let clip = crate::support::clips::sweep(
        &media,
        "inside",
        crate::support::clips::H264_MP4,
        10,
        10,
        180.0,
        -9.0,
    );
    std::fs::create_dir(media.join("sub")).unwrap();
    let secret = outside.join("secret.mp4");
    std::fs::copy(&clip, &secret).unwrap();
    assert_eq!(clip.file_name().unwrap(), "inside.mp4");
    Dirs {
        _media: media_dir,
        _outside: outside_dir,
        media,
        secret,
    }
}

#[test]
fn clips_inside_the_media_directory_are_served_and_every_way_out_is_refused() {
    let d = dirs();
    let (at, logged) = start(&d.media);
    let track = track_of(&d.media.join("inside.mp4"));
    let outside_name = d
        .secret
        .parent()
        .unwrap()
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();

    // Inside: relative (from the media directory), absolute, through `sub/..`.
    let inside = d.media.join("inside.mp4");
    for source in ["inside.mp4", inside.to_str().unwrap(), "sub/../inside.mp4"] {
        let seq = send_naming(&at, &track, source);
        let a = frame(&at, seq);
        assert_eq!(a.status, 200, "{source}: {}", a.text());
        assert_eq!(a.header("content-type"), Some("image/jpeg"));
        let (_, doc) = get(at.http, &format!("/api/documents/{seq}"));
        assert!(doc.contains("\"clip\":true"), "{source}: {doc}");
    }

    // A symbolic link inside the media directory that points out of it.
    #[cfg(unix)]
    std::os::unix::fs::symlink(&d.secret, d.media.join("link.mp4")).unwrap();
    let escapes = [
        // An absolute path outside.
        d.secret.to_str().unwrap().to_string(),
        // `..` out of the media directory (both directories are in the same parent).
        format!("../{outside_name}/secret.mp4"),
        format!("sub/../../{outside_name}/secret.mp4"),
        // A symbolic link pointing out.
        "link.mp4".to_string(),
        // URL-encoded `..` and `/` (never decoded), and a file: URL.
        format!("..%2f{outside_name}%2fsecret.mp4"),
        format!("%2E%2E/{outside_name}/secret.mp4"),
        format!("file://{}", d.secret.display()),
        // Windows-style: backslashes, a drive letter, a UNC share.
        format!("..\\{outside_name}\\secret.mp4"),
        "C:\\Users\\victim\\secret.mp4".to_string(),
        "\\\\server\\share\\secret.mp4".to_string(),
        // Outside and missing: refused the same way (no existence oracle).
        "/nonexistent/elsewhere.mp4".to_string(),
    ];
    for source in &escapes {
        let seq = send_naming(&at, &track, source);
        let a = frame(&at, seq);
        assert_eq!(a.status, 403, "{source}: {}", a.text());
        let reason = a.json()["error"].as_str().unwrap().to_string();
        assert_eq!(reason.lines().count(), 1, "{reason}");
        assert!(reason.contains("media directory"), "{reason}");
        assert!(reason.contains(&format!("document {seq}")), "{reason}");
        // The page is not offered the clip either.
        let (_, doc) = get(at.http, &format!("/api/documents/{seq}"));
        assert!(doc.contains("\"clip\":false"), "{source}: {doc}");
        let log = logged.lock().unwrap();
        assert!(
            log.iter().any(|l| l.contains(&format!("document {seq}:"))
                && l.contains(d.media.to_str().unwrap())),
            "{source}: not logged: {log:?}"
        );
    }
    // Still serving.
    let seq = send_naming(&at, &track, "inside.mp4");
    assert_eq!(frame(&at, seq).status, 200);
}

#[test]
fn url_encoded_request_paths_reach_no_file() {
    let d = dirs();
    let (at, _) = start(&d.media);
    for path in [
        "/api/documents/..%2f..%2fetc%2fpasswd/frame?t=0",
        "/api/documents/%2e%2e/frame?t=0",
        "/vendor/three/..%2f..%2f..%2fCargo.toml",
        "/vendor/three/../../../Cargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/api/export/..%2f..%2fCargo.toml",
    ] {
        let a = request(at.http, "GET", path, &[], b"");
        assert!((400..500).contains(&a.status), "{path}: {}", a.status);
        assert!(!a.text().contains("[package]"), "{path}");
    }
}

#[test]
fn the_binary_takes_media_and_refuses_a_directory_that_is_not_one() {
    let out = crate::support::elum()
        .args(["studio", "--tcp", "127.0.0.1:0", "--http", "127.0.0.1:0"])
        .args(["--media", "/nonexistent/media"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/media"), "{err}");
    let help = crate::support::elum()
        .args(["studio", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for flag in ["--media", "--token", "--allowed-host"] {
        assert!(help.contains(flag), "{flag} in --help");
    }
}
