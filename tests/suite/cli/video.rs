//! `elum analyze` on clips: every video flag and every bad-input case of issue 3, through the
//! real binary. Clips are made with the ffmpeg CLI; outputs are parsed with roxmltree.

use std::path::{Path, PathBuf};

use crate::support::clips::*;
use crate::support::external::ffmpeg;
use crate::support::{angle_error, elum};

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn analyze(args: &[&str], inputs: &[&Path]) -> Run {
    let out = elum()
        .arg("analyze")
        .args(args)
        .args(inputs)
        .output()
        .expect("elum ran");
    assert_ne!(
        out.status.code(),
        Some(101),
        "panicked: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Run {
        code: out.status.code(),
        stdout: String::from_utf8(out.stdout).expect("utf-8"),
        stderr: String::from_utf8(out.stderr).expect("utf-8"),
    }
}

/// (time, DeltaTime, frame, segment, interpolated, theta, has Raw) of every Analysis.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    source: String,
    time: f64,
    delta: f64,
    frame: u64,
    segment: u32,
    interpolated: bool,
    theta: f64,
    raw: bool,
}

fn rows(xml: &str) -> (Vec<Row>, usize, usize) {
    let doc = roxmltree::Document::parse(xml).expect("well-formed XML");
    let mut out = Vec::new();
    for a in doc.descendants().filter(|n| n.has_tag_name("Analysis")) {
        let num = |k: &str| -> f64 {
            a.attribute(k)
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        };
        let theta = a
            .children()
            .find(|c| c.has_tag_name("Direction"))
            .and_then(|d| d.attribute("theta"))
            .and_then(|t| t.parse().ok())
            .expect("theta");
        out.push(Row {
            source: a.attribute("source").unwrap_or_default().to_string(),
            time: num("time"),
            delta: num("DeltaTime"),
            frame: num("frame") as u64,
            segment: num("segment") as u32,
            interpolated: a.attribute("interpolated") == Some("true"),
            theta,
            raw: a.children().any(|c| c.has_tag_name("Raw")),
        });
    }
    let cuts = doc.descendants().filter(|n| n.has_tag_name("Cut")).count();
    let warnings = doc
        .descendants()
        .filter(|n| n.has_tag_name("Warning"))
        .count();
    (out, cuts, warnings)
}

fn sweep_clip(dir: &Path) -> PathBuf {
    // 2 s at 25 fps, the light turning 4 degrees per frame from 100.
    sweep(dir, "sweep", H264_MP4, 50, 25, 100.0, 4.0)
}

#[test]
fn a_clip_gives_a_light_track_on_stdout() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    let r = analyze(&[], &[&clip]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // Not a terminal: no bar, but plain progress lines, the last at 100 %.
    let progress = format!("elum: progress: {}: ", clip.display());
    assert!(
        r.stderr.lines().all(|l| l.starts_with(&progress)),
        "only progress lines: {}",
        r.stderr
    );
    assert!(
        r.stderr
            .lines()
            .last()
            .is_some_and(|l| l.contains("50/50 frames (100 %), done in")),
        "{}",
        r.stderr
    );
    let quiet = analyze(&["--no-progress"], &[&clip]);
    assert_eq!(quiet.code, Some(0), "{}", quiet.stderr);
    assert!(quiet.stderr.is_empty(), "{}", quiet.stderr);
    assert_eq!(quiet.stdout, r.stdout);
    let (rows, cuts, _) = rows(&r.stdout);
    assert_eq!(rows.len(), 50);
    assert_eq!(cuts, 0);
    let mut sum = 0.0;
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.source, clip.display().to_string());
        assert!((row.time - i as f64 * 0.04).abs() < 1e-6);
        assert_eq!(
            (row.frame, row.segment, row.interpolated),
            (i as u64, 0, false)
        );
        assert!(
            angle_error(row.theta, 100.0 + 4.0 * i as f64) < 6.0,
            "{i}: {}",
            row.theta
        );
        sum += row.delta;
    }
    assert!((sum - 2.0).abs() < 1e-5, "{sum}");
    // Smoothing is on by default and keeps the raw values.
    assert!(rows.iter().any(|r| r.raw));
}

#[test]
fn the_content_decides_not_the_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    let disguised = dir.path().join("photo.png");
    std::fs::copy(&clip, &disguised).expect("copy");
    let r = analyze(&[], &[&disguised]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_eq!(rows(&r.stdout).0.len(), 50);
}

#[test]
fn step_ms_start_and_end() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    let r = analyze(&["--step-ms", "100"], &[&clip]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let (rows_, _, _) = rows(&r.stdout);
    assert_eq!(rows_.len(), 20);
    let expected: Vec<f64> = (0..20)
        .map(|k| ((k as f64 * 0.1) * 25.0 - 1e-9).ceil() / 25.0)
        .collect();
    for (row, e) in rows_.iter().zip(&expected) {
        assert!((row.time - e).abs() < 1e-6, "{} vs {e}", row.time);
    }
    let r = analyze(
        &["--start", "0.5", "--end", "1.5", "--no-smoothing"],
        &[&clip],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let (rows_, _, _) = rows(&r.stdout);
    assert_eq!(rows_.len(), 25);
    assert!((rows_[0].time - 0.52).abs() < 1e-6 || (rows_[0].time - 0.5).abs() < 1e-6);
    assert!(rows_.iter().all(|r| r.time >= 0.5 - 1e-6 && r.time < 1.5));
    assert_eq!(rows_[0].frame, (rows_[0].time * 25.0).round() as u64);
    let sum: f64 = rows_.iter().map(|r| r.delta).sum();
    assert!((sum - (1.5 - rows_[0].time)).abs() < 1e-5, "{sum}");
}

#[test]
fn decode_every_frame_gives_the_same_document_on_a_clip_with_b_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let b_frames = Codec {
        ext: "mp4",
        args: &[
            "-c:v", "libx264", "-preset", "medium", "-g", "25", "-pix_fmt", "yuv420p",
        ],
    };
    let clip = sweep(dir.path(), "bframes", b_frames, 50, 25, 0.0, 7.2);
    let fast = analyze(&["--step-ms", "100"], &[&clip]);
    let exact = analyze(&["--step-ms", "100", "--decode-every-frame"], &[&clip]);
    assert_eq!(fast.code, Some(0), "{}", fast.stderr);
    assert_eq!(exact.code, Some(0), "{}", exact.stderr);
    assert_eq!(rows(&fast.stdout).0.len(), 20);
    assert_eq!(fast.stdout, exact.stdout);
    let help = elum().args(["analyze", "--help"]).output().expect("help");
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(help.contains("--decode-every-frame"), "{help}");
}

#[test]
fn fps_resamples_and_marks_interpolated_samples() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    let r = analyze(&["--step-ms", "200", "--fps", "50"], &[&clip]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let (rows_, _, _) = rows(&r.stdout);
    assert_eq!(rows_.len(), 100);
    for (k, row) in rows_.iter().enumerate() {
        assert!((row.time - k as f64 / 50.0).abs() < 1e-6);
        assert_eq!(row.interpolated, k % 10 != 0, "{k}");
        assert!(
            angle_error(row.theta, 100.0 + 100.0 * row.time.min(1.8)) < 6.0,
            "{k}: {}",
            row.theta
        );
    }
}

#[test]
fn no_smoothing_writes_the_per_frame_values() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    let smooth = rows(&analyze(&[], &[&clip]).stdout).0;
    let r = analyze(&["--no-smoothing"], &[&clip]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let raw = rows(&r.stdout).0;
    assert_eq!(raw.len(), smooth.len());
    assert!(raw.iter().all(|r| !r.raw));
    assert!(raw
        .iter()
        .zip(&smooth)
        .any(|(a, b)| (a.theta - b.theta).abs() > 1e-6));
}

fn shots(dir: &Path) -> PathBuf {
    let (w, h) = (160, 120);
    let frames = (0..50).map(move |i| {
        if i < 25 {
            frame(w, h, 200.0, 1.0, 16, [1.0, 0.9, 0.8])
        } else {
            frame(w, h, 60.0, 1.0, 170, [0.6, 0.7, 1.0])
        }
    });
    encode(dir, "shots", w, h, 25, H264_MKV, frames)
}

#[test]
fn cuts_are_written_and_the_threshold_can_turn_them_off() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = shots(dir.path());
    let r = analyze(&[], &[&clip]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let doc = roxmltree::Document::parse(&r.stdout).expect("xml");
    let cuts: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Cut"))
        .collect();
    assert_eq!(cuts.len(), 1);
    assert_eq!(cuts[0].attribute("time"), Some("1"));
    assert_eq!(cuts[0].attribute("frame"), Some("25"));
    let (rows_, _, _) = rows(&r.stdout);
    assert!(rows_.iter().all(|r| r.segment == u32::from(r.frame >= 25)));
    let r = analyze(&["--cut-threshold", "1"], &[&clip]);
    assert_eq!(r.code, Some(0));
    assert_eq!(rows(&r.stdout).1, 0);
}

#[test]
fn invalid_clip_options_are_refused_with_a_clear_message() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep_clip(dir.path());
    for (args, needle) in [
        (&["--step-ms", "0"][..], "--step-ms"),
        (&["--step-ms", "-5"][..], "--step-ms"),
        (&["--step-ms", "NaN"][..], "--step-ms"),
        (&["--step-ms", "abc"][..], "--step-ms"),
        (&["--fps", "0"][..], "--fps"),
        (&["--fps", "5000"][..], "--fps"),
        (&["--fps", "inf"][..], "--fps"),
        (&["--start", "-1"][..], "--start"),
        (&["--end", "0"][..], "--end"),
        (&["--start", "2", "--end", "1"][..], "after start"),
        (&["--cut-threshold", "0"][..], "--cut-threshold"),
        (&["--cut-threshold", "1.5"][..], "--cut-threshold"),
    ] {
        let r = analyze(args, &[&clip]);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stdout.is_empty());
        assert!(r.stderr.contains(needle), "{args:?}: {}", r.stderr);
    }
}

/// One error line naming the file, exit 1, nothing on stdout.
fn expect_error(path: &Path, cause: &str) {
    let r = analyze(&[], &[path]);
    assert_eq!(r.code, Some(1), "{path:?}: {}", r.stderr);
    assert!(r.stdout.is_empty());
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(
        r.stderr.starts_with(&format!("elum: {}: ", path.display())),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains(cause),
        "expected {cause:?} in {}",
        r.stderr
    );
}

#[test]
fn bad_clips_get_one_clear_line_each() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();

    let text = d.join("notes.mp4");
    std::fs::write(&text, "these are words, not frames\n").expect("write");
    expect_error(&text, "not a still image, and not a video");

    let audio = d.join("tone.mkv");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "sine=frequency=440:duration=0.3",
        "-c:a",
        "pcm_s16le",
        audio.to_str().expect("utf-8"),
    ]);
    expect_error(&audio, "no video stream");

    let unknown = unknown_codec_clip(d);
    expect_error(&unknown, "unsupported video codec");

    let zero = zero_frame_clip(d, "zero.avi", "mpeg4");
    expect_error(&zero, "zero-length clip");

    let whole = sweep(d, "whole", H264_MP4, 25, 25, 0.0, 10.0);
    let bytes = std::fs::read(&whole).expect("read");
    let cut = d.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    expect_error(&cut, "not a video FFmpeg can read");

    let r = analyze(&["--start", "30"], &[&whole]);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr.contains("no frame in the requested time range"),
        "{}",
        r.stderr
    );
}

#[test]
fn damaged_clips_still_give_a_track_with_timed_warnings() {
    let dir = tempfile::tempdir().expect("tempdir");
    let whole = sweep(dir.path(), "whole", MPEG2_TS, 100, 25, 0.0, 3.6);
    let mut bytes = std::fs::read(&whole).expect("read");
    let start = bytes.len() / 2;
    for (i, b) in bytes.iter_mut().skip(start).take(3000).enumerate() {
        *b = (i as u32).wrapping_mul(2_654_435_761).to_le_bytes()[3];
    }
    let broken = dir.path().join("broken.ts");
    std::fs::write(&broken, bytes).expect("write");
    let r = analyze(&[], &[&broken]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let (rows_, _, warnings) = rows(&r.stdout);
    assert!(rows_.len() >= 60 && rows_.len() < 100, "{}", rows_.len());
    assert!(warnings >= 1);
    assert!(
        r.stderr
            .lines()
            .all(|l| l.starts_with("elum: warning: ") || l.starts_with("elum: progress: ")),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains(" s: "),
        "warnings carry their time: {}",
        r.stderr
    );
    let doc = roxmltree::Document::parse(&r.stdout).expect("xml");
    assert!(doc
        .descendants()
        .filter(|n| n.has_tag_name("Warning"))
        .all(|w| w.attribute("time").is_some()));
    // --quiet keeps them in the document only.
    let q = analyze(&["--quiet"], &[&broken]);
    assert_eq!(q.code, Some(0));
    assert!(q.stderr.is_empty(), "{}", q.stderr);
    assert_eq!(rows(&q.stdout).2, warnings);
}

#[test]
fn stills_and_clips_mix_in_one_document_in_the_order_given() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "mix", VP8_WEBM, 10, 10, 0.0, 9.0);
    let still = dir.path().join("still.png");
    image::RgbImage::from_raw(160, 120, frame(160, 120, 45.0, 1.0, 0, [1.0, 0.8, 0.6]))
        .expect("image")
        .save(&still)
        .expect("png");
    let bad = dir.path().join("bad.avi");
    std::fs::write(&bad, b"RIFF....not really").expect("write");
    let out = dir.path().join("track.json");
    let r = analyze(
        &["--format", "json", "-o", out.to_str().expect("utf-8")],
        &[&still, &clip, &bad, &still],
    );
    assert_eq!(r.code, Some(1), "one input failed: {}", r.stderr);
    let errors: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| !l.starts_with("elum: warning: ") && !l.starts_with("elum: progress: "))
        .collect();
    assert_eq!(errors, [format!("elum: {}: not a still image, and not a video FFmpeg can read (Invalid data found when processing input)", bad.display())]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("json");
    let analyses = json["analyses"].as_array().expect("analyses");
    assert_eq!(analyses.len(), 12);
    let sources: Vec<&str> = analyses
        .iter()
        .filter_map(|a| a["source"].as_str())
        .collect();
    assert_eq!(sources[0], still.display().to_string());
    assert!(sources[1..11]
        .iter()
        .all(|s| *s == clip.display().to_string()));
    assert_eq!(sources[11], still.display().to_string());
    assert!(analyses[0]["timing"].is_null());
    assert!((analyses[3]["timing"]["time"].as_f64().expect("time") - 0.2).abs() < 1e-6);
}
