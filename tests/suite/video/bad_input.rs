//! Bad, broken and unusual inputs: one clear typed error each, or a track with warnings.

use std::path::{Path, PathBuf};

use crate::support::angle_error;
use crate::support::clips::*;
use crate::support::external::ffmpeg;
use elumination::video::{self, ClipOutcome, MediaKind, VideoError, VideoOptions};

fn run(path: &Path) -> Result<ClipOutcome, VideoError> {
    let opts = VideoOptions {
        smoothing: false,
        ..Default::default()
    };
    video::analyse_clip_with(path, &opts, &centroid_analyser, &mut |_| {})
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

#[test]
fn probe_reads_the_content_not_the_extension() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "clip", H264_MP4, 5, 25, 0.0, 10.0);
    let disguised = dir.path().join("clip.png");
    std::fs::copy(&clip, &disguised).expect("copy");
    match video::probe(&disguised) {
        Ok(MediaKind::Video(info)) => {
            assert_eq!(info.codec, "h264");
            assert_eq!((info.width, info.height), (160, 120));
            assert_eq!(info.frames, Some(5));
            assert!((info.frame_rate.expect("rate") - 25.0).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    let png = dir.path().join("still.mp4");
    image::RgbImage::from_raw(160, 120, frame(160, 120, 45.0, 1.0, 0, [1.0; 3]))
        .expect("image")
        .save_with_format(&png, image::ImageFormat::Png)
        .expect("png");
    assert_eq!(
        video::probe(&png).expect("probe"),
        MediaKind::Still {
            format: "Png".into()
        }
    );
}

#[test]
fn a_still_inside_a_video_container_is_a_one_frame_track() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = encode(
        dir.path(),
        "one",
        160,
        120,
        25,
        H264_MKV,
        [frame(160, 120, 135.0, 1.0, 0, [1.0; 3])],
    );
    let out = run(&clip).expect("analysed");
    assert_eq!(out.lighting.analyses.len(), 1);
    let a = &out.lighting.analyses[0];
    assert!(angle_error(a.direction.theta, 135.0) < 4.0);
    let timing = a.timing.expect("timing");
    assert_eq!((timing.frame, timing.segment), (0, 0));
    assert!(
        (timing.delta_time - 0.04).abs() < 1e-6,
        "{}",
        timing.delta_time
    );
}

#[test]
fn text_and_random_bytes_are_not_media() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = write(
        dir.path(),
        "notes.mp4",
        b"this is not a video, only some words\n",
    );
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let bin = write(dir.path(), "noise.avi", &noise);
    let empty = write(dir.path(), "empty.mkv", b"");
    for p in [&text, &bin, &empty] {
        let e = video::probe(p).expect_err("not media");
        assert!(matches!(e, VideoError::NotMedia(_)), "{p:?}: {e:?}");
        let e = run(p).expect_err("not media");
        assert!(matches!(e, VideoError::NotMedia(_)), "{p:?}: {e:?}");
        assert!(e
            .to_string()
            .starts_with("not a still image, and not a video"));
    }
    let missing = dir.path().join("missing.mp4");
    assert!(matches!(video::probe(&missing), Err(VideoError::Io(_))));
    assert!(matches!(run(&missing), Err(VideoError::Io(_))));
}

#[test]
fn audio_only_file_has_no_video_stream() {
    let dir = tempfile::tempdir().expect("tempdir");
    let wav = dir.path().join("tone.mkv");
    let wav_s = wav.to_str().expect("utf-8");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "sine=frequency=440:duration=0.5",
        "-c:a",
        "pcm_s16le",
        wav_s,
    ]);
    let e = run(&wav).expect_err("no video");
    assert!(matches!(e, VideoError::NoVideoStream), "{e:?}");
    assert_eq!(e.to_string(), "the file has no video stream");
}

#[test]
fn an_unknown_codec_is_unsupported() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = unknown_codec_clip(dir.path());
    let e = run(&p).expect_err("unsupported");
    assert!(matches!(e, VideoError::UnsupportedCodec(_)), "{e:?}");
    assert!(e.to_string().contains("unsupported video codec"));
}

#[test]
fn a_zero_length_clip_is_empty() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = zero_frame_clip(dir.path(), "zero.avi", "mpeg4");
    let e = run(&p).expect_err("empty");
    assert!(matches!(e, VideoError::Empty), "{e:?}");
    // Matroska with no frames ends inside its header for libavformat.
    let p = zero_frame_clip(dir.path(), "zero.mkv", "ffv1");
    let e = run(&p).expect_err("empty");
    assert!(e.to_string().contains("truncated"), "{e}");
}

#[test]
fn a_range_past_the_end_has_no_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "short", H264_MKV, 10, 25, 0.0, 10.0);
    let opts = VideoOptions {
        start: Some(5.0),
        ..Default::default()
    };
    let e = video::analyse_clip_with(&clip, &opts, &centroid_analyser, &mut |_| {})
        .expect_err("out of range");
    assert!(matches!(e, VideoError::NothingInRange { .. }), "{e:?}");
}

#[test]
fn corrupt_bytes_in_the_middle_keep_the_intact_frames_and_warn() {
    let dir = tempfile::tempdir().expect("tempdir");
    for codec in [MPEG4_AVI, H264_MKV, MPEG2_TS] {
        let clip = sweep(dir.path(), "whole", codec, 100, 25, 0.0, 3.6);
        let broken = dir.path().join(format!("broken.{}", codec.ext));
        corrupt(&clip, &broken, 0.5, 3000);
        let out = run(&broken).unwrap_or_else(|e| panic!("{codec:?}: {e}"));
        let n = out.lighting.analyses.len();
        // Matroska cannot resync inside a damaged cluster and loses its rest (so does the
        // ffmpeg CLI); AVI and MPEG-TS resync at the next chunk or packet.
        assert!((40..100).contains(&n), "{codec:?}: {n} frames");
        assert!(
            out.decode_errors > 0 || !out.lighting.warnings.is_empty(),
            "{codec:?}"
        );
        assert!(out
            .lighting
            .warnings
            .iter()
            .all(|w| w.source.ends_with(codec.ext)));
        assert!(
            out.lighting
                .warnings
                .iter()
                .any(|w| w.time.is_some_and(|t| t > 0.5 && t < 3.8)),
            "{codec:?}: {:?}",
            out.lighting.warnings
        );
        // The frames before the damage are all there, with their true light.
        for (i, a) in out.lighting.analyses.iter().take(40).enumerate() {
            assert_eq!(a.timing.map(|t| t.frame), Some(i as u64));
            assert!(angle_error(a.direction.theta, 3.6 * i as f64) < 4.0);
        }
    }
}

#[test]
fn a_truncated_clip_keeps_the_frames_before_the_end_and_warns() {
    let dir = tempfile::tempdir().expect("tempdir");
    // (MPEG-TS has no duration or frame count of its own: a truncated TS is just shorter.)
    for codec in [H264_MKV, MPEG4_AVI, H264_MP4_FASTSTART] {
        let clip = sweep(dir.path(), "whole", codec, 100, 25, 0.0, 3.6);
        let cut = dir.path().join(format!("cut.{}", codec.ext));
        truncate(&clip, &cut, 0.5);
        let out = run(&cut).unwrap_or_else(|e| panic!("{codec:?}: {e}"));
        let n = out.lighting.analyses.len();
        assert!((25..=75).contains(&n), "{codec:?}: {n}");
        assert!(!out.lighting.warnings.is_empty(), "{codec:?}: no warning");
        for (i, a) in out.lighting.analyses.iter().enumerate() {
            assert_eq!(a.timing.map(|t| t.frame), Some(i as u64), "{codec:?}");
        }
    }
}

#[test]
fn a_truncated_mp4_without_its_index_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    // libx264 in MP4 writes the index (moov) at the end: half the file has none.
    let clip = sweep(dir.path(), "whole", H264_MP4, 50, 25, 0.0, 3.6);
    let cut = dir.path().join("cut.mp4");
    truncate(&clip, &cut, 0.5);
    let e = run(&cut).expect_err("no index");
    assert!(matches!(e, VideoError::NotMedia(_)), "{e:?}");
}

#[test]
fn a_stream_of_garbage_after_a_valid_header_is_corrupt() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "whole", MPEG2_TS, 25, 25, 0.0, 3.6);
    let broken = dir.path().join("garbage.ts");
    // Keep the first 2 TS packets (PAT/PMT), scramble everything after.
    let bytes = std::fs::read(&clip).expect("read");
    let keep = 188 * 2;
    corrupt(
        &clip,
        &broken,
        keep as f64 / bytes.len() as f64,
        bytes.len(),
    );
    match run(&broken) {
        Err(VideoError::Corrupt { .. })
        | Err(VideoError::Empty)
        | Err(VideoError::NotMedia(_))
        | Err(VideoError::NoVideoStream) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn when_no_frame_can_be_analysed_the_error_says_why() {
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = sweep(dir.path(), "clip", H264_MKV, 5, 25, 0.0, 10.0);
    let e = video::analyse_clip_with(
        &clip,
        &VideoOptions::default(),
        &|_: &video::RgbFrame, _: &str| Err("stencil is empty".to_string()),
        &mut |_| {},
    )
    .expect_err("nothing analysed");
    assert!(matches!(e, VideoError::NothingAnalysed(_)));
    assert_eq!(
        e.to_string(),
        "no frame could be analysed: stencil is empty"
    );
}
