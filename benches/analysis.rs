//! Speed of the still analyser: the whole analysis of a decoded 1920x1080 and 3840x2160
//! image, each stage alone, and JPEG decoding of the same 1080p image (the target: analysing
//! a decoded 1080p image takes less time than decoding it from JPEG).
//!
//! The bench also writes its input images to `target/analysis-bench/` (`still-1080p.jpg`,
//! `still-2160p.jpg`, and PNGs) so `benches/opencv_baseline.py` can time the same stages with
//! OpenCV on the same pixels.
//!
//! Group `jpeg_decode` times the decode the analysis uses (a JPEG DCT-scaled to no less than
//! the working size, `decode_bytes_for_analysis`) against the full-size decode of the same
//! JPEG (`decode_bytes`), and each followed by the analysis. A batch of stills against
//! libjpeg-turbo's djpeg, whole processes, is `scripts/bench-jpeg-batch.sh`.
//!
//! `cargo bench --features bench --bench analysis -- --warm-up-time 1 --measurement-time 3`

#[path = "../tests/suite/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::__bench::{blur, colour, direction, entropy, luminance, resample, stencil};
use elumination::analysis::{
    self, decode_bytes, decode_bytes_for_analysis, from_rgb8, DecodeLimits, Params,
};

fn inputs() -> (image::RgbImage, image::RgbImage) {
    let hd = support::images::realistic(1920, 1080, 135.0, 60.0, 42);
    let uhd = support::images::realistic(3840, 2160, 135.0, 60.0, 42);
    (hd, uhd)
}

fn write_inputs(hd: &image::RgbImage, uhd: &image::RgbImage, hd_jpeg: &[u8], uhd_jpeg: &[u8]) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/analysis-bench");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(dir.join("still-1080p.jpg"), hd_jpeg);
        let _ = std::fs::write(dir.join("still-2160p.jpg"), uhd_jpeg);
        let _ = hd.save(dir.join("still-1080p.png"));
        let _ = uhd.save(dir.join("still-2160p.png"));
    }
}

fn bench(c: &mut Criterion) {
    let (hd, uhd) = inputs();
    let hd_jpeg = support::images::jpeg_bytes(&hd, 90);
    let uhd_jpeg = support::images::jpeg_bytes(&uhd, 90);
    write_inputs(&hd, &uhd, &hd_jpeg, &uhd_jpeg);
    let limits = DecodeLimits::default();
    let params = Params::default();
    // Analyse the JPEG-decoded pixels, as a user's still would be.
    let hd_dec = decode_bytes(&hd_jpeg, &limits).expect("1080p decodes");
    let uhd_dec = decode_bytes(&uhd_jpeg, &limits).expect("2160p decodes");

    let mut g = c.benchmark_group("analysis");
    g.bench_function("analyse_1080p", |b| {
        b.iter(|| analysis::analyse(black_box(&hd_dec), "bench", &params).expect("ok"))
    });
    g.bench_function("analyse_2160p", |b| {
        b.iter(|| analysis::analyse(black_box(&uhd_dec), "bench", &params).expect("ok"))
    });
    g.bench_function("decode_jpeg_1080p", |b| {
        b.iter(|| decode_bytes(black_box(&hd_jpeg), &limits).expect("ok"))
    });
    g.bench_function("decode_jpeg_2160p", |b| {
        b.iter(|| decode_bytes(black_box(&uhd_jpeg), &limits).expect("ok"))
    });
    g.bench_function("decode_jpeg_1080p_image_crate_only", |b| {
        b.iter(|| image::load_from_memory(black_box(&hd_jpeg)).expect("ok"))
    });
    g.finish();

    // The decode the analysis uses (DCT-scaled to no less than the working size: 1/2 for
    // 1080p, 1/4 for 2160p) against the full decode (the baseline), alone and with the
    // analysis after it.
    let side = params.working_side;
    let mut j = c.benchmark_group("jpeg_decode");
    for (name, jpeg) in [("1080p", &hd_jpeg), ("2160p", &uhd_jpeg)] {
        j.bench_function(format!("full_{name}"), |b| {
            b.iter(|| decode_bytes(black_box(jpeg), &limits).expect("ok"))
        });
        j.bench_function(format!("scaled_{name}"), |b| {
            b.iter(|| decode_bytes_for_analysis(black_box(jpeg), &limits, side).expect("ok"))
        });
        j.bench_function(format!("full_then_analyse_{name}"), |b| {
            b.iter(|| {
                let d = decode_bytes(black_box(jpeg), &limits).expect("ok");
                analysis::analyse(&d, "bench", &params).expect("ok")
            })
        });
        j.bench_function(format!("scaled_then_analyse_{name}"), |b| {
            b.iter(|| {
                let d = decode_bytes_for_analysis(black_box(jpeg), &limits, side).expect("ok");
                analysis::analyse(&d, "bench", &params).expect("ok")
            })
        });
    }
    j.finish();

    // Each stage alone, 1080p, inputs prepared as the pipeline prepares them.
    let mut s = c.benchmark_group("stages_1080p");
    let sigma_input = analysis::DEFAULT_SIGMA_FRACTION * 1920.0;
    s.bench_function("1_from_rgb8", |b| {
        b.iter(|| from_rgb8(black_box(&hd)).expect("ok"))
    });
    s.bench_function("1_linearise_all_to_f32", |b| {
        b.iter(|| black_box(&hd_dec).pixels.to_linear())
    });
    s.bench_function("2a_area_downscale", |b| {
        b.iter(|| resample::to_working(black_box(&hd_dec), Some(analysis::WORKING_SIDE)))
    });
    let working = resample::to_working(&hd_dec, Some(analysis::WORKING_SIDE));
    let (w, h) = (working.width, working.height);
    let sigma_working = sigma_input / working.scale;
    // As the pipeline does it: Y of the working image, then the blur of that one plane.
    let unblurred = luminance::y_plane(&working.rgb);
    s.bench_function("2b_blur_working", |b| {
        b.iter(|| blur::blur_plane(black_box(&unblurred), None, w, h, sigma_working))
    });
    let y = blur::blur_plane(&unblurred, None, w, h, sigma_working);
    s.bench_function("3_luminance_quantise", |b| {
        b.iter(|| luminance::quantise_plane(black_box(&luminance::y_plane(&working.rgb))))
    });
    let y8 = luminance::quantise_plane(&y);
    s.bench_function("4_histogram_otsu_stencil", |b| {
        b.iter(|| {
            let hist = stencil::histogram(black_box(&y8), None);
            let t = stencil::otsu(&hist);
            stencil::Stencil::build(&y8, &y, None, w, h, t)
        })
    });
    let hist = stencil::histogram(&y8, None);
    let st = stencil::Stencil::build(&y8, &y, None, w, h, stencil::otsu(&hist));
    s.bench_function("5a_theta", |b| {
        b.iter(|| direction::theta(black_box(&y), &st.foreground, w, h))
    });
    let (theta, _, _) = direction::theta(&y, &st.foreground, w, h);
    s.bench_function("5b_beta", |b| {
        b.iter(|| direction::beta_raw(black_box(&y), &st.foreground, w, h, theta))
    });
    s.bench_function("6_entropy", |b| {
        b.iter(|| entropy::normalised_entropy(black_box(&hist)))
    });
    s.bench_function("7_8_colour_and_hues", |b| {
        b.iter(|| colour::analyse(black_box(&working.rgb), None))
    });
    // For comparison with OpenCV's full-resolution GaussianBlur.
    let full_sigma = sigma_input;
    let hd_linear = hd_dec.pixels.to_linear();
    s.bench_function("blur_full_resolution_rgb", |b| {
        b.iter(|| blur::gaussian_blur(black_box(&hd_linear), 1920, 1080, 3, full_sigma))
    });
    s.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
