//! Video processor throughput and memory.
//!
//! Run: `cargo bench --bench video -- --warm-up-time 1 --measurement-time 3`.
//!
//! Before the criterion groups, the bench prints the peak resident memory (VmHWM) of the
//! whole pipeline on a 10 s and then a 10 min clip (320x240, 25 fps), measured in child
//! processes of this bench binary so that each has its own high-water mark.
//!
//! Then, before the criterion groups, `interleaved/720p` and `interleaved/1080p` (x264
//! ultrafast, no B-frames) and `interleaved/720p_bframes` and `interleaved/1080p_bframes`
//! (x264 medium): the clip modes below, and `step_100ms_every_frame` (`--step-ms 100
//! --decode-every-frame`), taking turns for `ELUM_VIDEO_ROUNDS` rounds (default 15), each summarised by
//! its median, with their ratios (a burst of load on a shared machine then hits every mode
//! alike, where criterion measures one benchmark after another).
//!
//! Groups (all in the same run, so their ratios are meaningful):
//! - `video/720p` and `video/1080p`: `decode_only` (the pipeline with every frame decoded,
//!   its cut signature computed, one converted), `ffmpeg_decode` and `ffmpeg_decode_rgb`
//!   (baselines with ffmpeg-next alone: bare decoding, and decoding with every frame
//!   converted to full-size RGB by swscale),
//!   `decode_analyse` (every frame through the still analyser), `analyser_only_serial` (the
//!   still analyser alone on 50 frames of its working size, one after another: the cost the
//!   pipeline spreads over its workers), `step_100ms_analyse`.
//! - `convert/720p_to_224x126` and `convert/1080p_to_224x126`: one decoded 4:2:0 frame to RGB
//!   at the clip working size, by `video::yuv` (`rust_area`, what the pipeline uses) and by
//!   swscale's area scaler (`swscale_area`, the baseline).

#[path = "../tests/suite/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use criterion::{Criterion, Throughput};
use elumination::protocol::{Analysis, Colour, Direction, Setup, StencilInfo, ThresholdMethod};
use elumination::video::{self, RgbFrame, VideoOptions};

/// A clip of moving test patterns with a moving light-like gradient, H.264 in MP4, by
/// x264's ultrafast preset (no B-frames).
fn make_clip(dir: &Path, name: &str, size: &str, seconds: u32) -> PathBuf {
    make_clip_with(dir, name, size, seconds, "ultrafast")
}

/// The same with another x264 preset: `medium` (x264's default) gives three B-frames
/// between references, the middle one a reference itself, as most encoded video has.
fn make_clip_with(dir: &Path, name: &str, size: &str, seconds: u32, preset: &str) -> PathBuf {
    let out = dir.join(name);
    if out.exists() {
        return out;
    }
    let src = format!("testsrc2=size={size}:rate=25:duration={seconds}");
    support::external::ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        &src,
        "-c:v",
        "libx264",
        "-preset",
        preset,
        "-pix_fmt",
        "yuv420p",
        out.to_str().expect("utf-8"),
    ]);
    out
}

/// Does no analysis: measures decoding and conversion alone.
fn no_analysis(frame: &RgbFrame, source: &str) -> Result<Analysis, String> {
    black_box(frame.as_raw().first());
    Ok(Analysis {
        source: source.to_string(),
        width: frame.width(),
        height: frame.height(),
        timing: None,
        direction: Direction {
            theta: 0.0,
            beta: 0.0,
            confidence: 0.0,
            dominant: false,
        },
        entropy: 0.5,
        stencil: StencilInfo {
            threshold: 0,
            foreground: 0.0,
            method: ThresholdMethod::Fixed,
        },
        colour: Colour {
            average: None,
            chromatic: 0.0,
            hues: Vec::new(),
        },
        setup: Setup::CrossKeys,
        raw: None,
        light: None,
    })
}

/// The project's still analyser, as `elum analyze` uses it on clips.
fn still_analysis() -> video::StillAnalyser {
    video::StillAnalyser::default()
}

fn run(path: &Path, opts: &VideoOptions, analyser: &dyn video::FrameAnalyser) -> usize {
    let out = video::analyse_clip_with(path, opts, analyser, &mut |_| {}).expect("analysed");
    out.lighting.analyses.len()
}

/// The clip modes' options: every frame analysed, decode only (no frame sampled after the
/// first), and the paper's 100 ms step.
fn clip_options() -> (VideoOptions, VideoOptions, VideoOptions) {
    // Every frame decoded: without the flag, a step this long would let the decoder skip
    // the non-reference frames of streams with B-frames.
    let decode_only = VideoOptions {
        step_ms: Some(1e9),
        decode_every_frame: true,
        ..Default::default()
    };
    let step = VideoOptions {
        step_ms: Some(100.0),
        ..Default::default()
    };
    (VideoOptions::default(), decode_only, step)
}

fn throughput(c: &mut Criterion, dir: &Path) {
    for (label, size) in [("720p", "1280x720"), ("1080p", "1920x1080")] {
        let clip = make_clip(dir, &format!("{label}.mp4"), size, 2);
        let frames = 50u64;
        let mut group = c.benchmark_group(format!("video/{label}"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(frames));
        let analyser = still_analysis();
        let (every, decode_only, step) = clip_options();
        group.bench_function("decode_only", |b| {
            b.iter(|| run(&clip, &decode_only, &no_analysis))
        });
        group.bench_function("ffmpeg_decode", |b| {
            b.iter(|| ffmpeg_baseline(&clip, false))
        });
        group.bench_function("ffmpeg_decode_rgb", |b| {
            b.iter(|| ffmpeg_baseline(&clip, true))
        });
        group.bench_function("decode_analyse", |b| {
            b.iter(|| run(&clip, &every, &analyser))
        });
        // The still analyser alone on 50 frames of the working size, one after another.
        let (fw, fh) = if label == "720p" {
            (1280, 720)
        } else {
            (1920, 1080)
        };
        let (w, h) = video::FrameAnalyser::frame_size(&analyser, fw, fh);
        let frame = RgbFrame::from_fn(w, h, |x, y| {
            image::Rgb([
                (x * 255 / w) as u8,
                (y * 255 / h) as u8,
                ((x + y) % 256) as u8,
            ])
        });
        group.bench_function("analyser_only_serial", |b| {
            b.iter(|| {
                for _ in 0..frames {
                    black_box(
                        video::FrameAnalyser::analyse_frame(&analyser, &frame, "bench").is_ok(),
                    );
                }
            })
        });
        group.bench_function("step_100ms_analyse", |b| {
            b.iter(|| run(&clip, &step, &analyser))
        });
        group.finish();
    }
}

/// Baselines outside the project's pipeline, with ffmpeg-next alone: every frame decoded
/// (frame threads, FFmpeg's default count, as the pipeline's decoder), and with `rgb` each
/// one converted to full-size RGB24 by swscale on the decoding thread, as a player or
/// OpenCV's `VideoCapture::read` does. Returns the frame count.
fn ffmpeg_baseline(path: &Path, rgb: bool) -> usize {
    use ffmpeg_next::codec::threading;
    use ffmpeg_next::format::Pixel;
    use ffmpeg_next::software::scaling;
    use ffmpeg_next::util::frame::video::Video;
    let mut input = ffmpeg_next::format::input(path).expect("opens");
    let stream = input
        .streams()
        .best(ffmpeg_next::media::Type::Video)
        .expect("video");
    let index = stream.index();
    let mut context =
        ffmpeg_next::codec::Context::from_parameters(stream.parameters()).expect("codec");
    context.set_threading(threading::Config {
        kind: threading::Type::Frame,
        count: 0,
        ..Default::default()
    });
    let mut decoder = context.decoder().video().expect("decoder");
    let mut scaler = None;
    let (mut frame, mut out) = (Video::empty(), Video::empty());
    let mut frames = 0;
    let mut receive = |decoder: &mut ffmpeg_next::decoder::Video| {
        while decoder.receive_frame(&mut frame).is_ok() {
            frames += 1;
            if rgb {
                let sws = scaler.get_or_insert_with(|| {
                    scaling::Context::get(
                        frame.format(),
                        frame.width(),
                        frame.height(),
                        Pixel::RGB24,
                        frame.width(),
                        frame.height(),
                        scaling::Flags::BILINEAR,
                    )
                    .expect("swscale")
                });
                sws.run(&frame, &mut out).expect("converts");
                black_box(out.data(0)[0]);
            }
        }
    };
    for (s, packet) in input.packets() {
        if s.index() == index {
            decoder.send_packet(&packet).expect("decodes");
            receive(&mut decoder);
        }
    }
    decoder.send_eof().expect("flushes");
    receive(&mut decoder);
    frames
}

/// A 4:2:0 frame of smooth asymmetric content (BT.709, limited range), as decoders give.
fn yuv_frame(w: u32, h: u32) -> ffmpeg_next::util::frame::video::Video {
    use ffmpeg_next::format::Pixel;
    let mut f = ffmpeg_next::util::frame::video::Video::new(Pixel::YUV420P, w, h);
    for plane in 0..3 {
        let (pw, ph) = if plane == 0 {
            (w as usize, h as usize)
        } else {
            ((w as usize).div_ceil(2), (h as usize).div_ceil(2))
        };
        let stride = f.stride(plane);
        for (y, row) in f.data_mut(plane).chunks_mut(stride).take(ph).enumerate() {
            for (x, v) in row[..pw].iter_mut().enumerate() {
                *v = (16 + (x * 150 / pw + y * 60 / ph + plane * 20) % 220) as u8;
            }
        }
    }
    f
}

/// Converting one decoded 4:2:0 frame to RGB at the clip working size: the project's
/// area reduction (`video::yuv`) against swscale's area scaler (the baseline: what the
/// pipeline used before), in the same run.
fn conversion(c: &mut Criterion) {
    use elumination::__bench::yuv::{Chroma, Matrix, Plane, Reducer, YuvImage, YuvToRgb};
    use ffmpeg_next::format::Pixel;
    use ffmpeg_next::software::scaling;
    ffmpeg_next::init().expect("ffmpeg");
    for (label, (w, h)) in [("720p", (1280u32, 720u32)), ("1080p", (1920, 1080))] {
        let frame = yuv_frame(w, h);
        let analyser = still_analysis();
        let (ow, oh) = video::FrameAnalyser::frame_size(&analyser, w, h);
        let mut group = c.benchmark_group(format!("convert/{label}_to_{ow}x{oh}"));
        group.sample_size(30);
        let mut sws = scaling::Context::get(
            Pixel::YUV420P,
            w,
            h,
            Pixel::RGB24,
            ow,
            oh,
            scaling::Flags::AREA,
        )
        .expect("swscale");
        let mut out = ffmpeg_next::util::frame::video::Video::empty();
        group.bench_function("swscale_area", |b| {
            b.iter(|| {
                sws.run(&frame, &mut out).expect("converts");
                black_box(out.data(0)[0])
            })
        });
        let (cw, ch) = ((w as usize).div_ceil(2), (h as usize).div_ceil(2));
        let plane = |i: usize, width, height| Plane {
            data: frame.data(i),
            stride: frame.stride(i),
            width,
            height,
        };
        let image = YuvImage {
            luma: plane(0, w as usize, h as usize),
            chroma: Chroma::Planar {
                cb: plane(1, cw, ch),
                cr: plane(2, cw, ch),
            },
        };
        let matrix = YuvToRgb::new(Matrix::Bt709, false);
        let mut reducer = Reducer::new(
            (w as usize, h as usize),
            (cw, ch),
            (ow as usize, oh as usize),
        );
        group.bench_function("rust_area", |b| {
            b.iter(|| black_box(reducer.to_rgb(&image, &matrix).expect("complete")))
        });
        group.finish();
    }
}

/// The throughput comparison again, robust to the bursts of load a shared machine has:
/// the modes take turns, round after round, and each is summarised by its median.
fn interleaved(dir: &Path) {
    let rounds: usize = std::env::var("ELUM_VIDEO_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15);
    let analyser = still_analysis();
    for (label, size, preset) in [
        ("720p", "1280x720", "ultrafast"),
        ("1080p", "1920x1080", "ultrafast"),
        ("720p_bframes", "1280x720", "medium"),
        ("1080p_bframes", "1920x1080", "medium"),
    ] {
        let clip = make_clip_with(dir, &format!("{label}.mp4"), size, 2, preset);
        let (every, decode_only, step) = clip_options();
        let step_every_frame = VideoOptions {
            decode_every_frame: true,
            ..step.clone()
        };
        let modes: [(&str, &dyn Fn() -> usize); 6] = [
            ("ffmpeg_decode", &|| ffmpeg_baseline(&clip, false)),
            ("ffmpeg_decode_rgb", &|| ffmpeg_baseline(&clip, true)),
            ("decode_only", &|| run(&clip, &decode_only, &no_analysis)),
            ("decode_analyse", &|| run(&clip, &every, &analyser)),
            ("step_100ms_analyse", &|| run(&clip, &step, &analyser)),
            ("step_100ms_every_frame", &|| {
                run(&clip, &step_every_frame, &analyser)
            }),
        ];
        let mut times = vec![Vec::with_capacity(rounds); modes.len()];
        for _ in 0..rounds {
            for (t, (_, f)) in times.iter_mut().zip(&modes) {
                let start = std::time::Instant::now();
                black_box(f());
                t.push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
        let medians: Vec<f64> = times
            .iter_mut()
            .map(|t| {
                t.sort_by(f64::total_cmp);
                t[t.len() / 2]
            })
            .collect();
        println!("interleaved/{label} ({rounds} rounds, medians, 50 frames):");
        for ((name, _), m) in modes.iter().zip(&medians) {
            println!(
                "  {name:22} {m:8.2} ms  = {:.2}x ffmpeg_decode, {:.2}x decode_only, {:.2}x ffmpeg_decode_rgb",
                m / medians[0],
                m / medians[2],
                m / medians[1]
            );
        }
    }
}

fn vm_hwm_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// In a child: analyse the clip every 100 ms (the paper's step) and print VmHWM.
fn memory_child(path: &str) {
    let opts = VideoOptions {
        step_ms: Some(100.0),
        ..Default::default()
    };
    let n = run(Path::new(path), &opts, &still_analysis());
    println!("analyses={n} vmhwm_kib={}", vm_hwm_kib().unwrap_or(0));
}

fn memory(dir: &Path) {
    let exe = std::env::current_exe().expect("bench binary");
    for (label, seconds) in [("10 s", 10), ("10 min", 600)] {
        let clip = make_clip(dir, &format!("long{seconds}.mp4"), "320x240", seconds);
        let out = Command::new(&exe)
            .env("ELUM_VIDEO_MEMORY_CHILD", &clip)
            .output()
            .expect("child run");
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text
            .lines()
            .find(|l| l.starts_with("analyses="))
            .unwrap_or("failed");
        println!("memory/{label} clip (320x240, 25 fps, step 100 ms): {line}");
    }
}

fn main() {
    if let Ok(path) = std::env::var("ELUM_VIDEO_MEMORY_CHILD") {
        memory_child(&path);
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    if std::env::var_os("ELUM_VIDEO_SKIP_MEMORY").is_none() {
        memory(dir.path());
    }
    interleaved(dir.path());
    conversion(&mut c);
    throughput(&mut c, dir.path());
    c.final_summary();
}
