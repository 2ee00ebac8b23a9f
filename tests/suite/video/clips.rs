//! Real clips, generated with the ffmpeg CLI, through the whole video pipeline.

use std::path::Path;

use crate::support::clips::*;
use crate::support::external::ffmpeg;
use crate::support::{angle_error, unwrap_degrees};
use elumination::protocol::{Analysis, Setup};
use elumination::video::{self, ClipOutcome, MediaKind, Progress, VideoError, VideoOptions};

fn run(path: &Path, opts: &VideoOptions) -> Result<ClipOutcome, VideoError> {
    video::analyse_clip_with(path, opts, &centroid_analyser, &mut |_p: Progress| {})
}

/// The clip through the project's still analyser with default parameters.
fn with_still_analyser(path: &Path) -> ClipOutcome {
    let params = elumination::analysis::Params::default();
    video::analyse_clip(path, &VideoOptions::default(), &params, &mut |_| {}).expect("analysed")
}

fn times(track: &[Analysis]) -> Vec<f64> {
    track
        .iter()
        .map(|a| a.timing.expect("video analyses carry timing").time)
        .collect()
}

fn unsmoothed() -> VideoOptions {
    VideoOptions {
        smoothing: false,
        ..Default::default()
    }
}

#[test]
fn full_circle_sweep_gives_monotone_unwrapped_theta_close_to_the_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 100 frames at 25 fps, 3.6 degrees per frame: one full turn in 4 s, starting at 10.
    let clip = sweep(dir.path(), "sweep", H264_MP4, 100, 25, 10.0, 3.6);
    let out = run(&clip, &VideoOptions::default()).expect("analysed");
    let track = &out.lighting.analyses;
    assert_eq!(track.len(), 100);
    assert_eq!(out.frames_decoded, 100);
    assert_eq!(out.decode_errors, 0);
    assert!(out.lighting.cuts.is_empty(), "{:?}", out.lighting.cuts);
    let thetas: Vec<f64> = track.iter().map(|a| a.direction.theta).collect();
    let unwrapped = unwrap_degrees(&thetas);
    for (i, pair) in unwrapped.windows(2).enumerate() {
        assert!(pair[1] > pair[0], "theta not increasing at {i}: {pair:?}");
    }
    let turn = unwrapped[99] - unwrapped[0];
    assert!((turn - 99.0 * 3.6).abs() < 6.0, "turned {turn}");
    for (i, a) in track.iter().enumerate() {
        let truth = 10.0 + 3.6 * i as f64;
        let err = angle_error(a.direction.theta, truth);
        assert!(
            err < 4.0,
            "frame {i}: theta {} vs {truth}",
            a.direction.theta
        );
        let timing = a.timing.expect("timing");
        assert_eq!(timing.frame, i as u64);
        assert!((timing.time - i as f64 / 25.0).abs() < 1e-6);
        assert_eq!(timing.segment, 0);
        assert!(!timing.interpolated);
        // Smoothing is on by default and keeps the raw per-frame values.
        let raw = a.raw.expect("smoothing moved the values");
        assert!(angle_error(raw.theta, truth) < 4.0);
    }
}

#[test]
fn containers_and_codecs_decode_to_the_same_track() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (k, codec) in [
        H264_MKV,
        VP8_WEBM,
        MPEG4_AVI,
        MSMPEG4V2_AVI,
        CINEPAK_AVI,
        FFV1_MKV,
        MPEG2_TS,
    ]
    .into_iter()
    .enumerate()
    {
        let clip = sweep(dir.path(), &format!("c{k}"), codec, 20, 10, 200.0, 9.0);
        assert!(
            matches!(video::probe(&clip), Ok(MediaKind::Video(_))),
            "{codec:?}"
        );
        let out = run(&clip, &unsmoothed()).unwrap_or_else(|e| panic!("{codec:?}: {e}"));
        let track = &out.lighting.analyses;
        assert_eq!(track.len(), 20, "{codec:?}: {}", out.info.codec);
        for (i, (a, t)) in track.iter().zip(times(track)).enumerate() {
            assert!(
                (t - i as f64 / 10.0).abs() < 1e-3,
                "{codec:?} frame {i} at {t}"
            );
            let truth = 200.0 + 9.0 * i as f64;
            let tolerance = if codec.args.contains(&"cinepak") {
                8.0
            } else {
                4.0
            };
            assert!(
                angle_error(a.direction.theta, truth) < tolerance,
                "{codec:?} frame {i}: {} vs {truth}",
                a.direction.theta
            );
        }
        assert!(
            out.lighting.cuts.is_empty(),
            "{codec:?}: {:?}",
            out.lighting.cuts
        );
    }
}

#[test]
fn step_ms_gives_the_expected_count_and_times_and_delta_times_sum_to_the_span() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "step", H264_MP4, 100, 25, 0.0, 1.0);
    let opts = VideoOptions {
        step_ms: Some(100.0),
        ..Default::default()
    };
    let out = run(&clip, &opts).expect("analysed");
    let track = &out.lighting.analyses;
    assert_eq!(out.frames_decoded, 100);
    assert_eq!(track.len(), 40);
    for (k, t) in times(track).into_iter().enumerate() {
        // The first frame at or after each 100 ms grid point (frames every 40 ms).
        let target = k as f64 * 0.1;
        let expected = (target * 25.0 - 1e-9).ceil() / 25.0;
        assert!(
            (t - expected).abs() < 1e-6,
            "sample {k} at {t}, expected {expected}"
        );
        assert_eq!(
            track[k].timing.map(|t| t.frame),
            Some((expected * 25.0).round() as u64)
        );
    }
    let sum: f64 = track
        .iter()
        .map(|a| a.timing.map_or(0.0, |t| t.delta_time))
        .sum();
    assert!((sum - 4.0).abs() < 1e-6, "DeltaTime sum {sum}");
    let first = track[0].timing.expect("timing");
    assert!((first.delta_time - 0.12).abs() < 1e-6);
}

#[test]
fn start_and_end_seek_and_decode_forward_to_the_exact_frame() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Keyframes only every 50 frames, so the seek lands well before the start.
    let codec = Codec {
        ext: "mkv",
        args: &[
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-g",
            "50",
            "-pix_fmt",
            "yuv420p",
        ],
    };
    // MPEG-TS starts its timestamps at 1.4 s: times are from the start of the stream.
    let ts = Codec {
        ext: "ts",
        args: &["-c:v", "mpeg2video", "-g", "50", "-q:v", "2"],
    };
    for codec in [codec, ts] {
        let clip = sweep(dir.path(), "range", codec, 100, 25, 0.0, 3.6);
        let opts = VideoOptions {
            start: Some(1.3),
            end: Some(2.5),
            smoothing: false,
            ..Default::default()
        };
        let out = run(&clip, &opts).expect("analysed");
        let track = &out.lighting.analyses;
        let t = times(track);
        assert_eq!(track.len(), 30, "{codec:?}: {t:?}");
        assert!((t[0] - 1.32).abs() < 1e-6, "{codec:?}: {}", t[0]);
        assert!((t[29] - 2.48).abs() < 1e-6);
        for (i, a) in track.iter().enumerate() {
            assert_eq!(a.timing.map(|t| t.frame), Some(33 + i as u64), "{codec:?}");
            let truth = 3.6 * (33 + i) as f64;
            assert!(angle_error(a.direction.theta, truth) < 4.0, "{codec:?}");
        }
        let sum: f64 = track
            .iter()
            .map(|a| a.timing.map_or(0.0, |t| t.delta_time))
            .sum();
        assert!((sum - (2.5 - 1.32)).abs() < 1e-6, "{codec:?}: {sum}");
    }
}

/// Three shots: sphere lit from the left, a bigger brighter scene, the first shot mirrored;
/// cuts at 1.0 s and 2.2 s.
fn three_shots(dir: &Path) -> std::path::PathBuf {
    let (w, h) = (160, 120);
    let frames = (0..80).map(move |i| {
        let t = i as f64 / 25.0;
        if t < 1.0 - 1e-9 {
            frame(w, h, 180.0 + 20.0 * t, 1.0, 16, [1.0, 0.9, 0.8])
        } else if t < 2.2 - 1e-9 {
            frame(w, h, 90.0, 1.0, 150, [0.7, 0.8, 1.0])
        } else {
            frame(w, h, 0.0 + 20.0 * t, 1.0, 60, [1.0, 1.0, 1.0])
        }
    });
    encode(dir, "shots", w, h, 25, H264_MKV, frames)
}

#[test]
fn hard_cuts_are_found_at_their_times_and_start_segments() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = three_shots(dir.path());
    let out = run(&clip, &VideoOptions::default()).expect("analysed");
    let cuts = &out.lighting.cuts;
    assert_eq!(cuts.len(), 2, "{cuts:?}");
    assert!(
        (cuts[0].time - 1.0).abs() < 1e-6 && cuts[0].frame == 25,
        "{cuts:?}"
    );
    assert!(
        (cuts[1].time - 2.2).abs() < 1e-6 && cuts[1].frame == 55,
        "{cuts:?}"
    );
    for a in &out.lighting.analyses {
        let timing = a.timing.expect("timing");
        let expected = if timing.time < 1.0 - 1e-6 {
            0
        } else if timing.time < 2.2 - 1e-6 {
            1
        } else {
            2
        };
        assert_eq!(timing.segment, expected, "at {}", timing.time);
    }
    // Smoothing never mixes shots: the first frame of shot 2 keeps its own theta.
    let first_of_2 = &out.lighting.analyses[25];
    assert!(angle_error(first_of_2.direction.theta, 90.0) < 4.0);
    let last_of_1 = &out.lighting.analyses[24];
    assert!(angle_error(last_of_1.direction.theta, 180.0 + 20.0 * 0.96) < 4.0);
}

#[test]
fn a_cut_between_samples_is_still_the_start_of_its_segment() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = three_shots(dir.path());
    let opts = VideoOptions {
        step_ms: Some(300.0),
        ..Default::default()
    };
    let out = run(&clip, &opts).expect("analysed");
    let t = times(&out.lighting.analyses);
    assert!(t.iter().any(|&x| (x - 1.0).abs() < 1e-6), "{t:?}");
    assert!(t.iter().any(|&x| (x - 2.2).abs() < 1e-6), "{t:?}");
    assert_eq!(out.lighting.cuts.len(), 2);
}

#[test]
fn a_slow_fade_and_a_moving_light_give_no_cut() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h) = (160, 120);
    // 1 s steady, 2 s fade to black, 1 s fade back up, with the light turning throughout.
    let frames = fade_frames(w, h, 25, 100);
    let clip = encode(dir.path(), "fade", w, h, 25, H264_MP4, frames);
    // Near-black frames at the bottom of the fade have no foreground: the analyser refuses
    // them (warnings), the track goes on.
    let out = run(&clip, &VideoOptions::default()).expect("analysed");
    assert!(out.lighting.cuts.is_empty(), "{:?}", out.lighting.cuts);
    assert!(out
        .lighting
        .analyses
        .iter()
        .all(|a| a.timing.map(|t| t.segment) == Some(0)));
}

#[test]
fn progress_reports_frames_in_order_with_the_total() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "progress", H264_MP4, 30, 25, 0.0, 3.0);
    let mut seen: Vec<Progress> = Vec::new();
    let out = video::analyse_clip_with(
        &clip,
        &VideoOptions::default(),
        &centroid_analyser,
        &mut |p| seen.push(p),
    )
    .expect("analysed");
    assert_eq!(out.frames_analysed, 30);
    let last = seen.last().expect("progress was reported");
    assert_eq!(last.frames_decoded, 30);
    assert_eq!(last.frames_analysed, 30);
    assert_eq!(last.total_frames, Some(30));
    for pair in seen.windows(2) {
        assert!(pair[1].frames_decoded >= pair[0].frames_decoded);
        assert!(pair[1].frames_analysed >= pair[0].frames_analysed);
    }
}

#[test]
fn the_project_still_analyser_follows_a_full_turn_of_the_light() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 72 frames at 24 fps, 5 degrees per frame, starting at 350 (through the seam at once).
    let clip = sweep(dir.path(), "real", H264_MP4, 72, 24, 350.0, 5.0);
    let out = with_still_analyser(&clip);
    let track = &out.lighting.analyses;
    assert_eq!(track.len(), 72);
    assert!(out.lighting.cuts.is_empty());
    let thetas: Vec<f64> = track.iter().map(|a| a.direction.theta).collect();
    let unwrapped = unwrap_degrees(&thetas);
    for (i, pair) in unwrapped.windows(2).enumerate() {
        assert!(pair[1] > pair[0], "theta not increasing at {i}: {pair:?}");
    }
    let mut worst: f64 = 0.0;
    for (i, a) in track.iter().enumerate() {
        let truth = 350.0 + 5.0 * i as f64;
        worst = worst.max(angle_error(a.direction.theta, truth));
        assert!(a.direction.dominant, "frame {i}");
    }
    assert!(worst < 6.0, "worst theta error {worst}");
    // The setup is stable over a clip whose entropy does not change.
    let first = std::mem::discriminant(&track[0].setup);
    assert!(track
        .iter()
        .all(|a| std::mem::discriminant(&a.setup) == first));
}

#[test]
fn frames_reduced_while_converting_match_the_still_analysis_of_the_full_frame() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h) = (960, 540);
    let thetas = [30.0, 150.0, 275.0];
    let frames: Vec<Vec<u8>> = thetas
        .iter()
        .map(|&t| frame(w, h, t, 1.0, 16, [1.0, 0.85, 0.7]))
        .collect();
    // Lossless RGB (FFV1, bgr0): the decoded frames are exactly the rendered ones.
    let codec = Codec {
        ext: "mkv",
        args: &["-c:v", "ffv1", "-pix_fmt", "bgr0"],
    };
    let clip = encode(dir.path(), "big", w, h, 10, codec, frames.clone());
    let still_params = elumination::analysis::Params::default();
    let opts = VideoOptions {
        smoothing: false,
        cut_threshold: 1.0,
        ..Default::default()
    };
    // At the still's working side, and at the clips' default (a quarter of the pixels), the
    // frames give what the still analysis of the full frame gives.
    for params in [
        still_params.clone(),
        elumination::analysis::Params::for_clips(),
    ] {
        let out = video::analyse_clip(&clip, &opts, &params, &mut |_| {}).expect("analysed");
        assert_eq!(out.lighting.analyses.len(), 3);
        for (a, raw) in out.lighting.analyses.iter().zip(frames.clone()) {
            let image = video::RgbFrame::from_raw(w, h, raw).expect("frame");
            let decoded = elumination::analysis::from_rgb8(&image).expect("decoded");
            let still = elumination::analysis::analyse(&decoded, "still", &still_params)
                .expect("still")
                .analysis;
            assert_eq!((a.width, a.height), (w, h));
            assert!(
                angle_error(a.direction.theta, still.direction.theta) < 1.5,
                "{} vs {}",
                a.direction.theta,
                still.direction.theta
            );
            assert!(
                (a.direction.beta - still.direction.beta).abs() < 0.05,
                "beta {} vs {}",
                a.direction.beta,
                still.direction.beta
            );
            assert!(
                (a.entropy - still.entropy).abs() < 0.02,
                "{} vs {}",
                a.entropy,
                still.entropy
            );
            match (a.setup, still.setup) {
                (
                    Setup::ThreePoint { key_fill_ratio: x },
                    Setup::ThreePoint { key_fill_ratio: y },
                ) => {
                    assert!((x - y).abs() < 0.1, "{x} vs {y}")
                }
                (Setup::CrossKeys, Setup::CrossKeys) => {}
                other => panic!("setups differ: {other:?}"),
            }
        }
    }
}

#[test]
fn times_come_from_timestamps_not_frame_counters() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 25 frames at 25 fps, but from frame 10 on every timestamp is 1 s later: a variable
    // frame rate with a hole.
    let clip = dir.path().join("vfr.mkv");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=s=160x120:r=25:d=1",
        "-vf",
        "setpts=PTS+gte(N\\,10)*1/TB",
        "-fps_mode",
        "passthrough",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        clip.to_str().expect("utf-8"),
    ]);
    let analyser = centroid_analyser;
    let opts = VideoOptions {
        cut_threshold: 1.0,
        ..unsmoothed()
    };
    let out = video::analyse_clip_with(&clip, &opts, &analyser, &mut |_| {}).expect("analysed");
    let t = times(&out.lighting.analyses);
    assert_eq!(t.len(), 25);
    assert!(
        (t[9] - 0.36).abs() < 1e-6 && (t[10] - 1.4).abs() < 1e-6,
        "{t:?}"
    );
    assert!((t[24] - 1.96).abs() < 1e-6);
    // The frame index still counts decoded frames; the hole is reported with its times.
    assert_eq!(out.lighting.analyses[10].timing.map(|x| x.frame), Some(10));
    assert!(
        out.lighting
            .warnings
            .iter()
            .any(|w| w.message.contains("no frames between 0.360 s and 1.400 s")),
        "{:?}",
        out.lighting.warnings
    );
    // The hole's DeltaTime is what a renderer waits.
    let d9 = out.lighting.analyses[9].timing.expect("timing").delta_time;
    assert!((d9 - 1.04).abs() < 1e-6, "{d9}");
    // Sampling every 100 ms follows presentation time: 4 samples before the hole, then one
    // per grid point after it (1.4, 1.52, 1.6, 1.72, 1.8, 1.92).
    let opts = VideoOptions {
        step_ms: Some(100.0),
        cut_threshold: 1.0,
        ..unsmoothed()
    };
    let out = video::analyse_clip_with(&clip, &opts, &analyser, &mut |_| {}).expect("analysed");
    let t = times(&out.lighting.analyses);
    let expected = [0.0, 0.12, 0.2, 0.32, 1.4, 1.52, 1.6, 1.72, 1.8, 1.92];
    assert_eq!(t.len(), expected.len(), "{t:?}");
    for (a, b) in t.iter().zip(expected) {
        assert!((a - b).abs() < 1e-6, "{t:?}");
    }
}

#[test]
fn progress_total_counts_the_frames_of_the_range() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "range_progress", H264_MKV, 50, 25, 0.0, 3.0);
    let opts = VideoOptions {
        start: Some(0.4),
        end: Some(1.2),
        ..Default::default()
    };
    let mut last = Progress::default();
    let out = video::analyse_clip_with(&clip, &opts, &centroid_analyser, &mut |p| last = p)
        .expect("analysed");
    assert_eq!(out.frames_decoded, 20);
    assert_eq!(last.total_frames, Some(20));
    assert_eq!(last.frames_decoded, 20);
}

#[test]
fn the_still_analysers_remarks_become_one_warning_each_per_clip() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Grey frames: the still analyser remarks "no chromatic pixels" on every one.
    let (w, h) = (160, 120);
    let frames = (0..12).map(move |i| frame(w, h, 30.0 * i as f64, 1.0, 16, [1.0, 1.0, 1.0]));
    let clip = encode(dir.path(), "grey", w, h, 12, FFV1_MKV, frames);
    let out = with_still_analyser(&clip);
    assert_eq!(out.lighting.analyses.len(), 12);
    let chromatic: Vec<_> = out
        .lighting
        .warnings
        .iter()
        .filter(|w| w.message.contains("chromatic"))
        .collect();
    assert_eq!(chromatic.len(), 1, "{:?}", out.lighting.warnings);
    assert!(chromatic[0]
        .message
        .contains("(12 of 12 analysed frames, the first at 0.000 s)"));
    assert_eq!(chromatic[0].time, Some(0.0));
}
