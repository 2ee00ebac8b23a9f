//! `elum render -o OUT.mp4`: movies of a light track, read back with ffprobe and ffmpeg;
//! and the contact sheet (`--sheet`) of a still render.

use crate::support::clips::{self, H264_MP4};
use crate::support::elum;
use crate::support::external;
use std::path::{Path, PathBuf};
use std::process::Command;

const W: u32 = 160;
const H: u32 = 90;
const FPS: u32 = 12;
/// Frames per shot; the cut is at frame SHOT.
const SHOT: u32 = 6;

/// A 1 s clip at 12 fps, 160x90, with a hard cut at 0.5 s: a sphere lit from 30° in the
/// first shot, from 210° (the opposite side) and warmer in the second.
fn cut_clip(dir: &Path) -> PathBuf {
    clips::encode(
        dir,
        "cut",
        W,
        H,
        FPS,
        H264_MP4,
        (0..2 * SHOT).map(|i| {
            if i < SHOT {
                clips::frame(W, H, 30.0, 1.0, 16, [0.9, 0.95, 1.0])
            } else {
                clips::frame(W, H, 210.0, 1.0, 40, [1.0, 0.8, 0.6])
            }
        }),
    )
}

struct Probe {
    codec: String,
    width: u32,
    height: u32,
    rate: String,
    frames: u32,
    pix_fmt: String,
}

fn probe(path: &Path) -> Probe {
    let out = external::output(
        Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-select_streams",
                "v:0",
                "-count_frames",
                "-show_entries",
                "stream=codec_name,width,height,r_frame_rate,nb_read_frames,pix_fmt",
                "-of",
                "json",
            ])
            .arg(path),
    );
    assert!(out.status.success(), "ffprobe failed on {path:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["streams"][0];
    Probe {
        codec: s["codec_name"].as_str().unwrap().to_string(),
        width: s["width"].as_u64().unwrap() as u32,
        height: s["height"].as_u64().unwrap() as u32,
        rate: s["r_frame_rate"].as_str().unwrap().to_string(),
        frames: s["nb_read_frames"].as_str().unwrap().parse().unwrap(),
        pix_fmt: s["pix_fmt"].as_str().unwrap().to_string(),
    }
}

/// Every frame of a movie as RGB24 bytes, decoded by the ffmpeg CLI.
fn frames(path: &Path, w: u32, h: u32) -> Vec<Vec<u8>> {
    let out = external::output(
        Command::new("ffmpeg")
            .args(["-v", "error", "-i"])
            .arg(path)
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"]),
    );
    assert!(out.status.success());
    out.stdout
        .chunks_exact((w * h * 3) as usize)
        .map(<[u8]>::to_vec)
        .collect()
}

fn mean(f: &[u8]) -> f64 {
    f.iter().map(|&v| f64::from(v)).sum::<f64>() / f.len() as f64
}

fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).abs())
        .sum::<f64>()
        / a.len() as f64
}

/// The columns `x0..x1` of an RGB frame `w` wide.
fn columns(f: &[u8], w: u32, x0: u32, x1: u32) -> Vec<u8> {
    f.chunks_exact((w * 3) as usize)
        .flat_map(|row| row[(x0 * 3) as usize..(x1 * 3) as usize].to_vec())
        .collect()
}

#[test]
fn a_clip_renders_to_a_movie_whose_light_switches_at_the_cut() {
    let dir = tempfile::tempdir().unwrap();
    let clip = cut_clip(dir.path());
    let out = dir.path().join("out.mp4");
    elum()
        .args(["render", "--from"])
        .arg(&clip)
        .args(["--size", "160x90", "-o"])
        .arg(&out)
        .assert()
        .success();
    let p = probe(&out);
    assert_eq!(p.codec, "h264", "Debian's libavcodec has libx264");
    assert_eq!((p.width, p.height), (W, H));
    assert_eq!(p.rate, "12/1");
    assert_eq!(p.frames, 2 * SHOT, "one output frame per clip frame");
    assert_eq!(p.pix_fmt, "yuv420p");
    let f = frames(&out, W, H);
    assert_eq!(f.len(), (2 * SHOT) as usize);
    for (i, frame) in f.iter().enumerate() {
        assert!(
            mean(frame) > 8.0,
            "frame {i} is black: mean {}",
            mean(frame)
        );
    }
    // Within a shot the light holds (the reference does not change, but for the encoder's
    // drift of its brightness, about 0.1 EV over a shot, which the fit's exposure follows);
    // across the cut it moves to the other side.
    let within = mean_abs_diff(&f[1], &f[4]);
    let across = mean_abs_diff(&f[4], &f[8]);
    assert!(within < 4.0, "within a shot: {within}");
    assert!(
        across > 3.0 * within.max(1.0),
        "across the cut {across}, within {within}"
    );
}

/// The `elum: progress: WHAT: ` lines of `stderr` as (done, total, percent).
fn progress_lines(stderr: &str, what: &str) -> Vec<(u32, u32, u32)> {
    let prefix = format!("elum: progress: {what}: ");
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix(&prefix))
        .map(|rest| {
            let parse = || -> Option<(u32, u32, u32)> {
                let (count, rest) = rest.split_once(" frames (")?;
                let (done, total) = count.split_once('/')?;
                let (percent, _) = rest.split_once(" %)")?;
                Some((
                    done.parse().ok()?,
                    total.parse().ok()?,
                    percent.parse().ok()?,
                ))
            };
            parse().unwrap_or_else(|| panic!("not a progress line: {rest}"))
        })
        .collect()
}

#[test]
fn a_movie_render_with_stderr_piped_prints_progress_lines() {
    let dir = tempfile::tempdir().unwrap();
    let clip = cut_clip(dir.path());
    let out = dir.path().join("out.mp4");
    let run = |extra: &[&str]| {
        let o = elum()
            .args(["render", "--from"])
            .arg(&clip)
            .args(["--size", "160x90", "-o"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        let stderr = String::from_utf8(o.stderr).unwrap();
        assert!(o.status.success(), "{stderr}");
        stderr
    };
    let stderr = run(&[]);
    // Every tenth of the 12 frames once (a short job: no 10-second lines in between), the
    // last at 100 %.
    let frames = progress_lines(&stderr, "rendering");
    let tenths: Vec<u32> = frames.iter().map(|(_, _, p)| p / 10).collect();
    assert_eq!(tenths, (1..=10).collect::<Vec<_>>(), "{stderr}");
    assert!(frames.iter().all(|&(_, total, _)| total == 2 * SHOT));
    assert!(frames.windows(2).all(|w| w[0].0 < w[1].0), "{stderr}");
    assert!(
        stderr.contains("elum: progress: rendering: 12/12 frames (100 %), done in "),
        "{stderr}"
    );
    // The analysis of the --from clip says how far it is too, before the render.
    let analysis = progress_lines(&stderr, &clip.display().to_string());
    assert_eq!(analysis.last().map(|a| a.2), Some(100), "{stderr}");
    let first_render = stderr.find("rendering: ").unwrap();
    assert!(stderr[..first_render].contains(&clip.display().to_string()));
    // Nothing else but warnings.
    assert!(
        stderr
            .lines()
            .all(|l| l.starts_with("elum: progress: ") || l.starts_with("elum: warning: ")),
        "{stderr}"
    );
    let quiet = run(&["--no-progress"]);
    assert!(!quiet.contains("elum: progress: "), "{quiet}");
    assert_eq!(probe(&out).frames, 2 * SHOT);
}

#[test]
fn beside_doubles_the_width_and_shows_the_clip_in_sync() {
    let dir = tempfile::tempdir().unwrap();
    let clip = cut_clip(dir.path());
    let out = dir.path().join("beside.mp4");
    elum()
        .args(["render", "--from"])
        .arg(&clip)
        .args(["--size", "160x90", "--beside", "--fps", "6", "-o"])
        .arg(&out)
        .assert()
        .success();
    let p = probe(&out);
    assert_eq!((p.width, p.height), (2 * W, H));
    assert_eq!(p.rate, "6/1");
    assert_eq!(p.frames, 6, "1 s at 6 fps");
    let f = frames(&out, 2 * W, H);
    let source = frames(&clip, W, H);
    // Output frame i (t = i/6 s) shows clip frame 2i on the left.
    for (i, frame) in f.iter().enumerate() {
        let left = columns(frame, 2 * W, 0, W);
        let want = &source[2 * i];
        let other = &source[(2 * i + SHOT as usize) % (2 * SHOT) as usize];
        let d = mean_abs_diff(&left, want);
        assert!(
            d < 3.0,
            "frame {i}: the left half is not clip frame {}: {d}",
            2 * i
        );
        assert!(mean_abs_diff(&left, other) > d + 3.0, "frame {i}: in sync");
    }
}

#[test]
fn bad_movie_input_is_one_line_and_a_failure() {
    let dir = tempfile::tempdir().unwrap();
    let clip = cut_clip(dir.path());
    let corrupt = dir.path().join("corrupt.mp4");
    std::fs::write(
        &corrupt,
        b"\x00\x00\x00\x18ftypmp42 this is no movie at all",
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--from".into(),
                corrupt.display().to_string(),
                "-o".into(),
                "a.mp4".into(),
            ],
            "corrupt.mp4",
        ),
        (
            vec![
                "--from".into(),
                clip.display().to_string(),
                "-o".into(),
                "no/such/dir/out.mp4".into(),
            ],
            "out.mp4",
        ),
        (
            vec![
                "--from".into(),
                clip.display().to_string(),
                "--size".into(),
                "161x90".into(),
                "-o".into(),
                "odd.mp4".into(),
            ],
            "even",
        ),
        (
            vec!["--beside".into(), "-o".into(), "x.png".into()],
            "movies",
        ),
    ];
    for (args, says) in cases {
        let out = elum()
            .current_dir(dir.path())
            .arg("render")
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        // One error line; the --from clip's progress lines may come before it.
        let errors: Vec<&str> = stderr
            .lines()
            .filter(|l| !l.starts_with("elum: progress: "))
            .collect();
        assert_eq!(errors.len(), 1, "{args:?}: {stderr}");
        let err = errors[0];
        assert!(
            err.starts_with("elum: ") && err.contains(says),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!dir.path().join("odd.mp4").exists());
}

#[test]
fn the_sheet_shows_the_reference_the_render_and_the_stencil() {
    let dir = tempfile::tempdir().unwrap();
    let render = dir.path().join("render.png");
    let sheet = dir.path().join("sheet.png");
    elum()
        .args(["render", "--size", "160x90", "-o"])
        .arg(&render)
        .arg("--sheet")
        .arg(&sheet)
        .assert()
        .success();
    let img = image::open(&sheet).unwrap().to_rgb8();
    let r = image::open(&render).unwrap().to_rgb8();
    // Three tiles 90 high: the bundled still (512x384: 120 wide), the render, the stencil
    // preview; the panel's minimum width.
    assert_eq!(img.height(), 16 + 3 * 26 + 90 + 16 + 190 + 16);
    assert_eq!(img.width(), 900);
    // The render tile is the render, at its own size, right of the reference tile.
    let x = 16 + 120 + 16;
    let y = 16 + 3 * 26;
    let tile = image::imageops::crop_imm(&img, x, y, 160, 90).to_image();
    assert_eq!(tile, r);
    // From a rig there is no reference: the render comes first, and the sheet says why.
    let rig = dir.path().join("rig.xml");
    elum().args(["rig", "-o"]).arg(&rig).assert().success();
    let sheet2 = dir.path().join("sheet2.png");
    elum()
        .args(["render", "--size", "160x90", "--rig"])
        .arg(&rig)
        .arg("-o")
        .arg(dir.path().join("r2.png"))
        .arg("--sheet")
        .arg(&sheet2)
        .assert()
        .success();
    let img2 = image::open(&sheet2).unwrap().to_rgb8();
    let tile = image::imageops::crop_imm(&img2, 16, y, 160, 90).to_image();
    assert_eq!(tile, r, "the same rig renders the same picture");
}
