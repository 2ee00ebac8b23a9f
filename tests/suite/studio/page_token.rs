//! Issue 27: the studio page opened with the URL a studio with a token prints, in a real
//! browser (`tests/browser/studio_token.mjs`): the page carries the token into every API
//! call (the status, the scene through GLTFLoader, the long poll, a track's clip frames
//! as `<img>`, an export), and without it the page says the studio refused it.

use super::access::{printed, spawn_studio, Killed};
use crate::support::{self, external};

#[test]
fn the_page_opened_with_the_printed_url_carries_the_token() {
    let dir = tempfile::tempdir().unwrap();
    let clip = support::clips::sweep(
        dir.path(),
        "sweep",
        support::clips::H264_MP4,
        10,
        10,
        180.0,
        -9.0,
    );
    let name = clip.file_name().unwrap().to_str().unwrap().to_string();
    let track = support::elum()
        .current_dir(dir.path())
        .args(["analyze", "--format", "json", "--step-ms", "200", &name])
        .output()
        .unwrap();
    assert!(track.status.success());
    let track_json = dir.path().join("track.json");
    std::fs::write(&track_json, &track.stdout).unwrap();
    let (child, lines) = spawn_studio(&["--public"], Some(dir.path()));
    let _child = Killed(child);
    let out_dir = dir.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let args = [
        printed(&lines, "elum studio: page on ").to_string(),
        printed(&lines, "elum studio: live link on tcp://").to_string(),
        printed(&lines, "elum studio: token ").to_string(),
        track_json.display().to_string(),
        out_dir.display().to_string(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = external::browser_script("studio_token.mjs", &args);
    assert!(
        out.status.success(),
        "the browser test failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
