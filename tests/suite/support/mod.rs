//! What the tests share, written once each:
//!
//! - [`root`], [`fixture`]: paths in the repository;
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
//!   naming what to install. `scripts/setup.sh` installs all of them.
//!
//! The benches include this module too (`#[path = "../tests/suite/support/mod.rs"]`), so it
//! uses only the library's public API and the dev-dependencies.
#![allow(dead_code)]

pub mod clips;
pub mod external;
pub mod images;
pub mod rng;
pub mod scenes;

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
