//! The studio page in a real browser (issue 13, part 4): Debian's chromium, headless with
//! software WebGL, driven by playwright-core through `tests/browser/studio.mjs`. The real
//! `elum studio` binary serves it, in a directory holding a clip it analysed, so the
//! track's clip shows beside the view. The script checks the view, Apply, θ 0 against θ
//! 180, sliders, both setups, colours, alternatives (one of the other setup sets the setup
//! control), the dials (their arrows from θ on the rim to the centre), the camera, an
//! export, a track (its summary following the time) and a dropped still, a snapshot of the
//! orbited view, and the layout at 1280, 800 and 390 wide; here the exports are validated
//! and its timing figures checked.

use crate::support::{self, external};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// The studio process, killed when the test ends however it ends.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_page_draws_applies_follows_and_plays_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap();
    let clip = support::clips::sweep(
        dir.path(),
        "sweep",
        support::clips::H264_MP4,
        20,
        10,
        180.0,
        -9.0,
    );
    let name = clip.file_name().unwrap().to_str().unwrap().to_string();
    // The track names its clip as the analyser was given it: relative to the directory
    // the studio runs in.
    let track = support::elum()
        .current_dir(dir.path())
        .args(["analyze", "--format", "json", "--step-ms", "200", &name])
        .output()
        .unwrap();
    assert!(track.status.success());
    std::fs::write(dir.path().join("track.json"), &track.stdout).unwrap();
    let still = support::elum()
        .args(["analyze", "--format", "json"])
        .output()
        .unwrap();
    assert!(still.status.success());
    std::fs::write(dir.path().join("still.json"), &still.stdout).unwrap();

    let mut child = external::spawn(
        Command::new(assert_cmd::cargo::cargo_bin("elum"))
            .args(["studio", "--tcp", "127.0.0.1:0", "--http", "127.0.0.1:0"])
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    let stdout = child.stdout.take().unwrap();
    let _running = Running(child);
    let mut lines = BufReader::new(stdout).lines();
    let mut page = None;
    let mut tcp = None;
    while page.is_none() || tcp.is_none() {
        let line = lines
            .next()
            .expect("the studio prints its addresses")
            .unwrap();
        if let Some(url) = line.strip_prefix("elum studio: page on ") {
            page = Some(url.to_string());
        }
        if let Some(addr) = line.strip_prefix("elum studio: live link on tcp://") {
            tcp = Some(addr.to_string());
        }
    }
    let shots = support::fresh_target_dir("studio-screenshots");
    let still_png = support::root().join("fixtures/stills/default-still.jpg");
    let args = [
        page.unwrap(),
        tcp.unwrap(),
        dir.path().join("still.json").display().to_string(),
        dir.path().join("track.json").display().to_string(),
        still_png.display().to_string(),
        shots.display().to_string(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = external::browser_script("studio.mjs", &args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the browser test failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_str(stdout.lines().last().unwrap_or("")).unwrap();
    eprintln!("studio page: {report}");
    // The budget is that a change shows within 100 ms (the median over eight θ
    // moves, a software-rendered WebGL view and a re-fit on the server included). The
    // figure is reported, not asserted: timing belongs to the benches (`benches/studio.rs`,
    // `studio_refit`), and a bound here failed on a loaded machine while nothing was wrong.
    // A hung update still fails: the script waits for each move to show, with a timeout,
    // and asserts the view followed it.
    let median = report["sliderMs"]["median"].as_f64().unwrap();
    assert!(
        median.is_finite() && median > 0.0,
        "no slider timing: {median}"
    );
    eprintln!("studio page: a slider move shows in {median} ms (median; budget 100 ms)");
    external::khronos_validate(std::path::Path::new(report["exported"].as_str().unwrap()));
    // Issue 21, item 5: the snapshots of the view (1280 wide at 1920 px, then 390 wide at
    // 960 px) read back as lit PNGs of the size the script expected.
    lit_png_of(&report["viewSnapshot"]);
    lit_png_of(&report["narrowSnapshot"]);
    eprintln!(
        "studio page: snapshots of the view {}x{} (view {}) and {}x{} (view {}); layout {}",
        report["viewSnapshot"]["width"],
        report["viewSnapshot"]["height"],
        report["viewSnapshot"]["view"],
        report["narrowSnapshot"]["width"],
        report["narrowSnapshot"]["height"],
        report["narrowSnapshot"]["view"],
        report["layout"]
    );
}

/// A snapshot the script downloaded: a PNG of the size it expected, lit.
fn lit_png_of(shot: &Value) {
    let img = image::open(shot["file"].as_str().unwrap())
        .unwrap()
        .to_rgb8();
    let want = (
        shot["width"].as_u64().unwrap() as u32,
        shot["height"].as_u64().unwrap() as u32,
    );
    assert_eq!(img.dimensions(), want, "{shot}");
    let (lo, hi) = img.pixels().fold((255u8, 0u8), |(lo, hi), p| {
        let v = p.0.iter().copied().max().unwrap_or(0);
        (lo.min(v), hi.max(v))
    });
    assert!(hi - lo > 60, "a lit picture, levels {lo}..{hi}: {shot}");
}
