//! What the tests share, written once each:
//!
//! - [`root`], [`fixture`], [`fresh_target_dir`]: paths in the repository;
//! - [`elum`]: the `elum` binary as a command;
//! - [`Rng`] (`rng.rs`): the one random generator (also used by the library's unit tests,
//!   which include `rng.rs` from `src/testing.rs`);
//! - `images`: the sphere renderer, the textured "realistic" scene, hand-built PNG and JPEG
//!   bytes;
//! - `clips`: clip encoding through the `ffmpeg` CLI, the codecs, damaged copies, a small
//!   frame analyser;
//! - `scenes`: scenes, analyses and fixed fuzzy systems built in code, and the invariants
//!   every rig must satisfy;
//! - `external`: the external checkers (the `ffmpeg`/`ffprobe` CLI, python3, the Khronos
//!   glTF validator under Node.js) and the one policy when one is missing: the test fails,
//!   naming what to install. `scripts/setup.sh` installs all of them;
//! - `study`: study directories, the real `elum study serve` as a child process, and a small
//!   HTTP/1.1 client with a participant's cookie.
//!
//! The benches include this module too (`#[path = "../tests/suite/support/mod.rs"]`), so it
//! uses only the library's public API and the dev-dependencies.
#![allow(dead_code)]

pub mod clips;
pub mod external;
pub mod http;
pub mod images;
pub mod rng;
pub mod scenes;
pub mod scipy;
pub mod study;

pub use rng::Rng;

use std::path::PathBuf;

/// The repository root (the package directory).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A committed fixture: `fixture("scenes/studio.xml")` is `fixtures/scenes/studio.xml`.
pub fn fixture(path: &str) -> PathBuf {
    root().join("fixtures").join(path)
}

/// `target/NAME`, emptied: a directory for a test's pictures to look at afterwards, in which
/// nothing comes from an earlier run.
pub fn fresh_target_dir(name: &str) -> PathBuf {
    let dir = root().join("target").join(name);
    match std::fs::remove_dir_all(&dir) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => panic!("{}: {e}", dir.display()),
        _ => {}
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The `elum` binary cargo built for the tests, as a command with no arguments yet.
pub fn elum() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("elum").expect("cargo builds the elum binary for the tests")
}

/// Signed angular difference `a - b` in degrees, in (-180, 180].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// Smallest absolute difference between two angles in degrees, in [0, 180].
pub fn angle_error(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// A sequence of angles in degrees unwrapped: each step taken the short way round, so a
/// steadily turning angle comes out monotone across the 360/0 seam.
pub fn unwrap_degrees(angles: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(angles.len());
    for &a in angles {
        out.push(match out.last() {
            Some(&prev) => prev + angle_diff(a, prev),
            None => a,
        });
    }
    out
}

/// RFC 4648 base64 decoding (padding optional), the tests' own: `data:` URIs in glTF files.
pub fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("bad base64 character {c}"),
    };
    let mut out = Vec::new();
    let clean: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    for chunk in clean.chunks(4) {
        let mut n = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            n |= u32::from(val(c)) << (18 - 6 * i);
        }
        for i in 0..chunk.len() - 1 {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// RFC 4648 base64 encoding with padding, the tests' own (`data:` URIs of hand-made glTF).
pub fn encode_base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            s.push(if i <= c.len() {
                A[(n >> (18 - 6 * i) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    s
}
