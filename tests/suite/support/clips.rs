//! Test clips: frames of a diffuse sphere lit from a known image-plane azimuth, encoded
//! through the `ffmpeg` CLI with the codecs below; damaged copies; and a small frame
//! analyser independent of the project's.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use elumination::protocol::{Analysis, Colour, Direction, Setup, StencilInfo, ThresholdMethod};
use elumination::video::RgbFrame;

use super::external::{self, ffmpeg};
use super::images::{light_dir, sphere_display};
use super::Rng;

/// One frame (RGB bytes): the sphere of `images::render_sphere` (radius 0.4 of the shorter
/// side) on a background of level `bg`, lit from azimuth `theta_deg` (counter-clockwise from
/// the image's right, y up) and 60 degrees off the view axis, shaded `0.04 + 0.96 cos`
/// on the display scale with no encoding. `gain` scales the whole image (for fades).
pub fn frame(w: u32, h: u32, theta_deg: f64, gain: f64, bg: u8, tint: [f64; 3]) -> Vec<u8> {
    sphere_display(w, h, light_dir(theta_deg, 60.0), 0.8, |cosine| {
        let v = match cosine {
            Some(d) => 0.04 + 0.96 * d,
            None => bg as f64 / 255.0,
        };
        tint.map(|c| v * c * gain * 255.0)
    })
}

/// A codec/container combination for test clips.
#[derive(Debug, Clone, Copy)]
pub struct Codec {
    pub ext: &'static str,
    pub args: &'static [&'static str],
}

const H264: &[&str] = &[
    "-c:v",
    "libx264",
    "-preset",
    "ultrafast",
    "-pix_fmt",
    "yuv420p",
    "-crf",
    "18",
];

pub const H264_MP4: Codec = Codec {
    ext: "mp4",
    args: H264,
};
pub const H264_MP4_FASTSTART: Codec = Codec {
    ext: "mp4",
    args: &[
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        "18",
        "-movflags",
        "+faststart",
    ],
};
pub const H264_MKV: Codec = Codec {
    ext: "mkv",
    args: H264,
};
pub const VP8_WEBM: Codec = Codec {
    ext: "webm",
    args: &[
        "-c:v",
        "libvpx",
        "-b:v",
        "2M",
        "-deadline",
        "realtime",
        "-cpu-used",
        "8",
    ],
};
pub const MPEG4_AVI: Codec = Codec {
    ext: "avi",
    args: &["-c:v", "mpeg4", "-q:v", "2"],
};
pub const MSMPEG4V2_AVI: Codec = Codec {
    ext: "avi",
    args: &["-c:v", "msmpeg4v2", "-q:v", "2"],
};
pub const CINEPAK_AVI: Codec = Codec {
    ext: "avi",
    args: &["-c:v", "cinepak"],
};
pub const FFV1_MKV: Codec = Codec {
    ext: "mkv",
    args: &["-c:v", "ffv1"],
};
pub const MPEG2_TS: Codec = Codec {
    ext: "ts",
    args: &["-c:v", "mpeg2video", "-q:v", "2"],
};

/// Encodes raw RGB24 frames through the `ffmpeg` CLI into `dir/name.ext`.
pub fn encode<I>(
    dir: &Path,
    name: &str,
    w: u32,
    h: u32,
    fps: u32,
    codec: Codec,
    frames: I,
) -> PathBuf
where
    I: IntoIterator<Item = Vec<u8>>,
{
    let out = dir.join(format!("{name}.{}", codec.ext));
    let mut cmd = Command::new("ffmpeg");
    cmd.args([
        "-hide_banner",
        "-loglevel",
        "error",
        "-y",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
    ])
    .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string(), "-i", "-"])
    .args(codec.args)
    .arg(&out)
    .stdin(Stdio::piped());
    let mut child = external::spawn(&mut cmd);
    {
        let mut stdin = child.stdin.take().expect("stdin");
        for f in frames {
            stdin.write_all(&f).expect("write frame");
        }
    }
    let status = child.wait().expect("ffmpeg ran");
    assert!(status.success(), "ffmpeg failed for {out:?}");
    out
}

/// A Matroska H.264 clip whose codec ID is renamed to one no decoder knows (same length, so
/// the EBML structure stays valid).
pub fn unknown_codec_clip(dir: &Path) -> PathBuf {
    let known = sweep(dir, "known", H264_MKV, 5, 25, 0.0, 10.0);
    let mut bytes = std::fs::read(&known).expect("read");
    let id = b"V_MPEG4/ISO/AVC";
    let at = bytes
        .windows(id.len())
        .position(|w| w == id)
        .expect("codec id present");
    bytes[at..at + id.len()].copy_from_slice(b"V_XYZZY/ISO/AVC");
    let p = dir.join("unknown.mkv");
    std::fs::write(&p, bytes).expect("write");
    p
}

/// A clip with a video stream and no frames at all (`name` with its container extension,
/// `codec` an FFmpeg encoder name).
pub fn zero_frame_clip(dir: &Path, name: &str, codec: &str) -> PathBuf {
    let p = dir.join(name);
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=c=gray:s=64x48:r=25",
        "-frames:v",
        "0",
        "-c:v",
        codec,
        p.to_str().expect("utf-8"),
    ]);
    p
}

/// A sweep clip: `n` frames at `fps`, theta = `theta0 + i * step` degrees.
pub fn sweep(
    dir: &Path,
    name: &str,
    codec: Codec,
    n: u32,
    fps: u32,
    theta0: f64,
    step: f64,
) -> PathBuf {
    let (w, h) = (160, 120);
    encode(
        dir,
        name,
        w,
        h,
        fps,
        codec,
        (0..n).map(move |i| frame(w, h, theta0 + step * i as f64, 1.0, 16, [1.0, 0.9, 0.8])),
    )
}

/// A small still analyser for the tests: theta from the luminance-weighted centroid of the
/// foreground relative to its plain centroid (image y up), entropy of the 256-bin luma
/// histogram over 8 bits, setup by the E-Lumination thresholds.
pub fn centroid_analyser(frame: &RgbFrame, source: &str) -> Result<Analysis, String> {
    let (w, h) = frame.dimensions();
    let mut hist = [0u64; 256];
    let (mut sx, mut sy, mut sw, mut cx, mut cy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y, p) in frame.enumerate_pixels() {
        let l = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
        hist[l.round().clamp(0.0, 255.0) as usize] += 1;
        if l > 24.0 {
            let (fx, fy) = (x as f64, -(y as f64));
            sx += l * fx;
            sy += l * fy;
            sw += l;
            cx += fx;
            cy += fy;
            n += 1.0;
        }
    }
    if n == 0.0 {
        return Err("no foreground".into());
    }
    let (dx, dy) = (sx / sw - cx / n, sy / sw - cy / n);
    let theta = dy.atan2(dx).to_degrees().rem_euclid(360.0);
    let total = (w * h) as f64;
    let entropy = -hist
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| {
            let p = c as f64 / total;
            p * p.log2()
        })
        .sum::<f64>()
        / 8.0;
    let setup = if entropy > 0.65 {
        Setup::CrossKeys
    } else {
        Setup::ThreePoint {
            key_fill_ratio: 3.0,
        }
    };
    Ok(Analysis {
        source: source.to_string(),
        width: w,
        height: h,
        timing: None,
        direction: Direction {
            theta,
            beta: (dx.hypot(dy) / (0.1 * w.min(h) as f64)).clamp(0.0, 1.0),
            confidence: 1.0,
            dominant: true,
        },
        entropy,
        stencil: StencilInfo {
            threshold: 24,
            foreground: n / total,
            method: ThresholdMethod::Fixed,
        },
        colour: Colour {
            average: None,
            chromatic: 0.0,
            hues: Vec::new(),
        },
        setup,
        raw: None,
        light: None,
    })
}

/// Replaces `len` bytes at `at` (a fraction of the file) with a fixed pseudo-random pattern.
pub fn corrupt(src: &Path, dst: &Path, at: f64, len: usize) {
    let mut bytes = std::fs::read(src).expect("read");
    let start = (bytes.len() as f64 * at) as usize;
    let mut rng = Rng(0x1234_5678);
    for b in bytes.iter_mut().skip(start).take(len) {
        *b = (rng.next_u64() >> 56) as u8;
    }
    std::fs::write(dst, bytes).expect("write");
}

/// Keeps the first `keep` fraction of the file.
pub fn truncate(src: &Path, dst: &Path, keep: f64) {
    let bytes = std::fs::read(src).expect("read");
    let n = (bytes.len() as f64 * keep) as usize;
    std::fs::write(dst, &bytes[..n]).expect("write");
}

/// A fade clip's frames at `fps`: 1 s steady, 2 s fading to black, then back up at the same
/// rate, with the light turning 30 degrees a second throughout.
pub fn fade_frames(w: u32, h: u32, fps: u32, n: u32) -> impl Iterator<Item = Vec<u8>> {
    (0..n).map(move |i| {
        let t = f64::from(i) / f64::from(fps);
        let gain = if t < 1.0 {
            1.0
        } else if t < 3.0 {
            1.0 - (t - 1.0) / 2.0
        } else {
            t - 3.0
        };
        frame(w, h, 30.0 * t, gain.max(0.02), 40, [1.0, 1.0, 1.0])
    })
}
