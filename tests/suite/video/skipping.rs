//! Skipping the decoding of unneeded frames (`--step-ms`, `--start`) on real clips with
//! B-frames: the analyses are those of decoding every frame, and fewer frames are decoded.

use std::path::{Path, PathBuf};

use crate::support::angle_error;
use crate::support::clips::*;
use crate::support::external::{self, ffmpeg};
use elumination::video::{self, ClipOutcome, Progress, VideoOptions};

fn run(path: &Path, opts: &VideoOptions) -> ClipOutcome {
    video::analyse_clip_with(path, opts, &centroid_analyser, &mut |_p: Progress| {})
        .expect("analysed")
}

/// H.264 with three B-frames between references, none of them a reference.
const H264_B_FLAT: Codec = Codec {
    ext: "mp4",
    args: &[
        "-c:v",
        "libx264",
        "-preset",
        "veryfast",
        "-bf",
        "3",
        "-x264-params",
        "b-pyramid=none",
        "-g",
        "30",
        "-pix_fmt",
        "yuv420p",
    ],
};
/// H.264 as x264's medium preset makes it: three B-frames, the middle one a reference.
const H264_B_PYRAMID_MKV: Codec = Codec {
    ext: "mkv",
    args: &[
        "-c:v", "libx264", "-preset", "medium", "-g", "30", "-pix_fmt", "yuv420p",
    ],
};
const HEVC_MP4: Codec = Codec {
    ext: "mp4",
    args: &[
        "-c:v",
        "libx265",
        "-preset",
        "ultrafast",
        "-x265-params",
        "bframes=3:scenecut=40:log-level=error",
        "-g",
        "30",
        "-pix_fmt",
        "yuv420p",
    ],
};
const MPEG4_B_MKV: Codec = Codec {
    ext: "mkv",
    args: &["-c:v", "mpeg4", "-bf", "2", "-g", "30", "-q:v", "3"],
};
const MPEG2_B_TS: Codec = Codec {
    ext: "ts",
    args: &["-c:v", "mpeg2video", "-bf", "2", "-g", "30", "-q:v", "3"],
};
const MPEG4_B_AVI: Codec = Codec {
    ext: "avi",
    args: &["-c:v", "mpeg4", "-bf", "2", "-g", "30", "-q:v", "3"],
};

fn every_frame(opts: &VideoOptions) -> VideoOptions {
    VideoOptions {
        decode_every_frame: true,
        ..opts.clone()
    }
}

/// `--step-ms 100 --no-smoothing`, with skipping and with `--decode-every-frame`.
fn step_100ms_both_ways(path: &Path) -> (ClipOutcome, ClipOutcome) {
    let opts = VideoOptions {
        step_ms: Some(100.0),
        smoothing: false,
        ..Default::default()
    };
    (run(path, &opts), run(path, &every_frame(&opts)))
}

fn clip(dir: &Path, codec: Codec) -> PathBuf {
    // 3 s at 30 fps, the light turning 4 degrees per frame.
    sweep(
        dir,
        &format!("sweep-{}", codec.ext),
        codec,
        90,
        30,
        0.0,
        4.0,
    )
}

#[test]
fn skipped_frames_change_nothing_in_the_track_on_every_codec_with_b_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases: [(&str, Codec, bool); 6] = [
        ("h264", H264_B_FLAT, true),
        ("h264 pyramid", H264_B_PYRAMID_MKV, true),
        ("hevc", HEVC_MP4, true),
        ("mpeg4", MPEG4_B_MKV, true),
        ("mpeg2 ts", MPEG2_B_TS, true),
        // AVI stores no presentation times: nothing can be skipped, nothing changes.
        ("mpeg4 avi", MPEG4_B_AVI, false),
    ];
    for (i, (name, codec, skips)) in cases.into_iter().enumerate() {
        let sub = dir.path().join(i.to_string());
        std::fs::create_dir(&sub).expect("dir");
        let path = clip(&sub, codec);
        for opts in [
            VideoOptions {
                step_ms: Some(100.0),
                ..Default::default()
            },
            VideoOptions {
                step_ms: Some(250.0),
                start: Some(1.3),
                end: Some(2.9),
                ..Default::default()
            },
            // A start without a step: only the frames before it can go.
            VideoOptions {
                start: Some(1.5),
                ..Default::default()
            },
        ] {
            let all = run(&path, &every_frame(&opts));
            let some = run(&path, &opts);
            assert_eq!(all.frames_skipped, 0, "{name} {opts:?}");
            assert_eq!(some.lighting, all.lighting, "{name} {opts:?}");
            assert_eq!(
                some.frames_decoded + some.frames_skipped,
                all.frames_decoded,
                "{name} {opts:?}"
            );
            assert_eq!(some.frames_analysed, all.frames_analysed);
            assert_eq!(some.decode_errors, 0);
            if skips && opts.step_ms.is_some() {
                assert!(
                    some.frames_skipped * 5 >= all.frames_decoded,
                    "{name} {opts:?}: only {} of {} frames skipped",
                    some.frames_skipped,
                    all.frames_decoded
                );
            }
            if !skips {
                assert_eq!(some.frames_skipped, 0, "{name}");
            }
        }
    }
}

#[test]
fn flat_b_frames_between_samples_are_all_skipped() {
    // 30 fps, one sample every 100 ms: frames 0, 3, 6, ... are analysed. With the pattern
    // I/P B B B, every B-frame that is not a multiple of 3 goes undecoded.
    let dir = tempfile::tempdir().expect("tempdir");
    let path = clip(dir.path(), H264_B_FLAT);
    let opts = VideoOptions {
        step_ms: Some(100.0),
        smoothing: false,
        ..Default::default()
    };
    let out = run(&path, &opts);
    let frames: Vec<u64> = out
        .lighting
        .analyses
        .iter()
        .map(|a| a.timing.expect("timing").frame)
        .collect();
    assert_eq!(frames, (0..30).map(|k| 3 * k).collect::<Vec<u64>>());
    // The frame types as ffprobe sees them.
    let probe = external::output(
        std::process::Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-select_streams",
                "v",
                "-show_entries",
                "frame=pict_type",
                "-of",
                "csv=p=0",
            ])
            .arg(&path),
    );
    let types: Vec<String> = String::from_utf8_lossy(&probe.stdout)
        .lines()
        .map(|l| l.trim().trim_end_matches(',').to_string())
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(types.len(), 90, "{types:?}");
    let unneeded = |from: usize| {
        types
            .iter()
            .enumerate()
            .filter(|&(i, t)| i >= from && t.as_str() == "B" && i % 3 != 0)
            .count() as u64
    };
    // The packets sent before the first frame comes out (the decoder's delay, a few
    // frames) are decoded: the sampling grid is anchored at that first frame.
    let (all, after_warm_up) = (unneeded(0), unneeded(8));
    assert!(after_warm_up > 20, "{types:?}");
    assert!(
        (after_warm_up..=all).contains(&out.frames_skipped),
        "{} skipped, {after_warm_up}..={all} expected: {types:?}",
        out.frames_skipped
    );
    assert_eq!(out.frames_decoded + out.frames_skipped, 90);
}

/// Three shots with hard cuts at 1.0 s and 2.2 s (frames 30 and 66 at 30 fps).
fn three_shots(dir: &Path, codec: Codec) -> PathBuf {
    let (w, h) = (160, 120);
    let frames = (0..90).map(move |i| {
        let t = i as f64 / 30.0;
        if t < 1.0 - 1e-9 {
            frame(w, h, 180.0 + 20.0 * t, 1.0, 16, [1.0, 0.9, 0.8])
        } else if t < 2.2 - 1e-9 {
            frame(w, h, 90.0, 1.0, 150, [0.7, 0.8, 1.0])
        } else {
            frame(w, h, 20.0 * t, 1.0, 60, [1.0, 1.0, 1.0])
        }
    });
    encode(dir, "shots", w, h, 30, codec, frames)
}

#[test]
fn cuts_are_still_found_at_their_frames_when_frames_are_skipped() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (i, codec) in [H264_B_FLAT, HEVC_MP4].into_iter().enumerate() {
        let sub = dir.path().join(i.to_string());
        std::fs::create_dir(&sub).expect("dir");
        let path = three_shots(&sub, codec);
        let opts = VideoOptions {
            step_ms: Some(300.0),
            ..Default::default()
        };
        let out = run(&path, &opts);
        assert!(out.frames_skipped > 20, "{codec:?}: {}", out.frames_skipped);
        let cuts: Vec<(u64, f64)> = out
            .lighting
            .cuts
            .iter()
            .map(|c| (c.frame, c.time))
            .collect();
        assert_eq!(cuts.len(), 2, "{codec:?}: {cuts:?}");
        assert_eq!(cuts[0].0, 30, "{codec:?}: {cuts:?}");
        assert_eq!(cuts[1].0, 66, "{codec:?}: {cuts:?}");
        assert!((cuts[0].1 - 1.0).abs() < 1e-6 && (cuts[1].1 - 2.2).abs() < 1e-6);
        assert_eq!(out.lighting, run(&path, &every_frame(&opts)).lighting);
    }
}

#[test]
fn a_cut_on_a_skipped_frame_is_reported_at_the_next_decoded_one() {
    // x265's ultrafast preset has no scene-cut detection: the first frame of the third
    // shot (66) is a non-reference B-frame, and with --step-ms it is not decoded.
    let dir = tempfile::tempdir().expect("tempdir");
    let codec = Codec {
        ext: "mkv",
        args: &[
            "-c:v",
            "libx265",
            "-preset",
            "ultrafast",
            "-x265-params",
            "bframes=3:scenecut=0:log-level=error",
            "-g",
            "30",
            "-pix_fmt",
            "yuv420p",
        ],
    };
    let path = three_shots(dir.path(), codec);
    let opts = VideoOptions {
        step_ms: Some(300.0),
        ..Default::default()
    };
    let exact = run(&path, &every_frame(&opts));
    let frames =
        |out: &ClipOutcome| -> Vec<u64> { out.lighting.cuts.iter().map(|c| c.frame).collect() };
    assert_eq!(frames(&exact), vec![30, 66]);
    let fast = run(&path, &opts);
    let late = frames(&fast);
    assert_eq!(late.len(), 2, "{late:?}");
    // Never early, and late by at most the B-frames in a row.
    assert!(
        (30..=33).contains(&late[0]) && (66..=69).contains(&late[1]),
        "{late:?}"
    );
    assert!(late != vec![30, 66], "the cut frame was decoded: {late:?}");
    // Matroska stores milliseconds.
    for (cut, frame) in fast.lighting.cuts.iter().zip(&late) {
        assert!((cut.time - *frame as f64 / 30.0).abs() < 1e-3, "{cut:?}");
    }
}

#[test]
fn a_slow_fade_gives_no_cut_when_frames_are_skipped() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h) = (160, 120);
    let frames = fade_frames(w, h, 30, 120);
    let path = encode(dir.path(), "fade", w, h, 30, H264_B_FLAT, frames);
    let out = video::analyse_clip_with(
        &path,
        &VideoOptions {
            step_ms: Some(500.0),
            ..Default::default()
        },
        &centroid_analyser,
        &mut |_| {},
    )
    .expect("analysed");
    assert!(out.frames_skipped > 30, "{}", out.frames_skipped);
    assert!(out.lighting.cuts.is_empty(), "{:?}", out.lighting.cuts);
}

#[test]
fn progress_counts_skipped_frames_towards_the_total() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = clip(dir.path(), H264_B_FLAT);
    let mut seen: Vec<Progress> = Vec::new();
    let opts = VideoOptions {
        step_ms: Some(200.0),
        ..Default::default()
    };
    let out = video::analyse_clip_with(&path, &opts, &centroid_analyser, &mut |p| seen.push(p))
        .expect("analysed");
    let last = *seen.last().expect("progress");
    assert_eq!(last.total_frames, Some(90));
    assert_eq!(last.frames_decoded + last.frames_skipped, 90);
    assert_eq!(last.frames_skipped, out.frames_skipped);
    assert!(out.frames_skipped > 0);
    for pair in seen.windows(2) {
        let done = |p: &Progress| p.frames_decoded + p.frames_skipped;
        assert!(done(&pair[1]) >= done(&pair[0]));
    }
}

#[test]
fn damaged_clips_with_b_frames_keep_the_frames_before_the_damage_when_skipping() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ts = Codec {
        ext: "ts",
        args: H264_B_FLAT.args,
    };
    for codec in [H264_B_PYRAMID_MKV, ts] {
        let whole = clip(dir.path(), codec);
        let broken = dir.path().join(format!("broken.{}", codec.ext));
        corrupt(&whole, &broken, 0.5, 3000);
        let (fast, exact) = step_100ms_both_ways(&broken);
        assert!(fast.decode_errors > 0 || !fast.lighting.warnings.is_empty());
        // The damage is half-way through the file, about 1.5 s in: the first second is
        // intact, analysed alike, with its true light.
        let first_second = |out: &ClipOutcome| -> Vec<(u64, f64)> {
            out.lighting
                .analyses
                .iter()
                .map(|a| (a.timing.expect("timing").frame, a.direction.theta))
                .filter(|&(frame, _)| frame < 30)
                .collect()
        };
        let intact = first_second(&fast);
        assert_eq!(intact.len(), 10, "{codec:?}: {intact:?}");
        assert_eq!(intact, first_second(&exact), "{codec:?}");
        for (frame, theta) in intact {
            assert!(
                angle_error(theta, 4.0 * frame as f64) < 4.0,
                "{codec:?}: {frame}"
            );
        }
        assert!(
            fast.lighting
                .warnings
                .iter()
                .any(|w| w.time.is_some_and(|t| t > 1.0 && t < 3.0)),
            "{codec:?}: {:?}",
            fast.lighting.warnings
        );
        assert!(!fast.lighting.analyses.is_empty());
        assert!(fast.frames_skipped > 0, "{codec:?}");
    }
}

#[test]
fn a_truncated_clip_with_b_frames_gives_the_same_track_when_skipping() {
    let dir = tempfile::tempdir().expect("tempdir");
    let whole = clip(dir.path(), H264_B_PYRAMID_MKV);
    let bytes = std::fs::read(&whole).expect("read");
    let cut = dir.path().join("cut.mkv");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).expect("write");
    let opts = VideoOptions {
        step_ms: Some(100.0),
        ..Default::default()
    };
    let fast = run(&cut, &opts);
    let exact = run(&cut, &every_frame(&opts));
    assert!(fast.frames_skipped > 0);
    assert!(!fast.lighting.warnings.is_empty());
    assert!(fast.lighting.analyses.len() >= 10);
    // The same analyses, and the last one lasts until the last frame there is.
    assert_eq!(fast.lighting, exact.lighting);
}

#[test]
fn timestamps_out_of_order_are_detected_and_the_track_is_still_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let whole = clip(dir.path(), H264_B_PYRAMID_MKV);
    let broken = dir.path().join("broken-pts.mkv");
    // Three packets in the middle get timestamps 0.4 s too early (setts keeps them after
    // the previous packet's decoding time, so they land just after it).
    ffmpeg(&[
        "-i",
        whole.to_str().expect("utf-8"),
        "-c",
        "copy",
        "-bsf:v",
        "setts=pts=if(between(N\\,20\\,22)\\,PTS-400\\,PTS)",
        broken.to_str().expect("utf-8"),
    ]);
    let (fast, exact) = step_100ms_both_ways(&broken);
    let warned = |out: &ClipOutcome, what: &str| {
        out.lighting
            .warnings
            .iter()
            .any(|w| w.message.contains(what))
    };
    assert!(warned(&exact, "timestamps go backwards"));
    assert!(
        warned(&fast, "out of order"),
        "{:?}",
        fast.lighting.warnings
    );
    assert!(!warned(&exact, "out of order"));
    // The same analyses away from the fault (about 0.57 to 0.73 s); near it, the same
    // times, and frame numbers off by a few.
    let light = |out: &ClipOutcome| -> Vec<(f64, f64, u64)> {
        out.lighting
            .analyses
            .iter()
            .map(|a| {
                let timing = a.timing.expect("timing");
                (timing.time, a.direction.theta, timing.frame)
            })
            .collect()
    };
    let (a, b) = (light(&fast), light(&exact));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0);
        if x.0 < 0.55 || x.0 > 0.8 {
            assert_eq!(x, y);
        } else {
            assert!(x.2.abs_diff(y.2) <= 4, "{x:?} {y:?}");
        }
    }
    assert_eq!(
        fast.frames_decoded + fast.frames_skipped,
        exact.frames_decoded
    );
    assert!(fast.frames_skipped > 0);
}
