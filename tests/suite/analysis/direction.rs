//! Light direction (theta, beta, confidence) on rendered images, and its invariants under
//! rotation, mirroring and change of resolution.

use crate::support::images::*;
use crate::support::{angle_diff, Rng};
use elumination::analysis::{
    analyse, decode_bytes, from_rgb8, DecodeLimits, Params, StillReport, DEFAULT_STILL,
};
use image::imageops;

fn run(img: &image::RgbImage) -> StillReport {
    analyse(
        &from_rgb8(img).expect("decoded"),
        "test",
        &Params::default(),
    )
    .expect("analysed")
}

fn default_still() -> image::RgbImage {
    decode_bytes(DEFAULT_STILL, &DecodeLimits::default()).expect("default still decodes");
    image::load_from_memory(DEFAULT_STILL)
        .expect("JPEG")
        .to_rgb8()
}

#[test]
fn theta_of_diffuse_spheres_from_twelve_azimuths() {
    for k in 0..12 {
        let theta = 7.5 + 30.0 * k as f64;
        for (w, h, phi, amb) in [(480, 360, 60.0, 0.0), (300, 400, 35.0, 0.05)] {
            let r = run(&sphere(
                w,
                h,
                light_dir(theta, phi),
                [0.8, 0.7, 0.6],
                amb,
                0.85,
            ));
            let err = angle_diff(r.analysis.direction.theta, theta).abs();
            assert!(
                err < 10.0,
                "theta {theta} phi {phi}: got {} (err {err})",
                r.analysis.direction.theta
            );
            // In practice the centre-of-mass estimate is far better than the 10 degree bound.
            assert!(
                err < 2.0,
                "theta {theta} phi {phi}: got {}",
                r.analysis.direction.theta
            );
            assert!(r.analysis.direction.dominant);
            assert!((0.0..360.0).contains(&r.analysis.direction.theta));
        }
    }
}

#[test]
fn beta_of_diffuse_spheres_is_sin_phi() {
    // Tolerance 0.15 (docs/analysis.md); rendered at sizes, azimuths and albedos other than
    // the calibration's.
    for (w, h, theta, albedo) in [
        (640, 480, 200.0, [0.9, 0.9, 0.9]),
        (360, 360, 75.0, [0.5, 0.7, 0.9]),
        (1280, 720, 315.0, [0.8, 0.5, 0.3]),
    ] {
        for phi in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0] {
            let r = run(&sphere(w, h, light_dir(theta, phi), albedo, 0.03, 0.7));
            let want = f64::sin(f64::to_radians(phi));
            let got = r.analysis.direction.beta;
            assert!(
                (got - want).abs() < 0.15,
                "{w}x{h} theta {theta} phi {phi}: beta {got}, sin phi {want}"
            );
            assert!((-1.0..=1.0).contains(&got));
        }
    }
}

#[test]
fn beta_grows_with_phi() {
    let mut prev = -1.0;
    for phi in [0.0, 20.0, 40.0, 60.0, 80.0] {
        let b = run(&sphere(400, 300, light_dir(120.0, phi), [0.8; 3], 0.0, 0.8))
            .analysis
            .direction
            .beta;
        assert!(b > prev, "phi {phi}: {b} <= {prev}");
        prev = b;
    }
}

#[test]
fn frontal_light_has_no_dominant_direction() {
    let r = run(&sphere(400, 300, light_dir(0.0, 0.0), [0.8; 3], 0.02, 0.8));
    assert!(!r.analysis.direction.dominant, "{:?}", r.analysis.direction);
    assert!(r.analysis.direction.confidence < 0.02);
    assert!(r.analysis.direction.beta.abs() < 0.1);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("no dominant light direction")));
}

#[test]
fn flat_black_white_and_noise_images_are_not_dominant() {
    for v in [0u8, 255, 128] {
        let img = image::RgbImage::from_pixel(64, 48, image::Rgb([v, v, v]));
        let r = run(&img);
        assert!(!r.analysis.direction.dominant);
        assert_eq!(r.analysis.direction.confidence, 0.0);
        assert_eq!(r.analysis.stencil.foreground, 0.0);
        assert_eq!(r.analysis.entropy, 0.0);
        assert!(!r.warnings.is_empty());
    }
    let mut rng = Rng(7);
    let noise = image::RgbImage::from_fn(400, 300, |_, _| {
        let v = (rng.unit() * 255.0) as u8;
        image::Rgb([v, v, v])
    });
    let r = run(&noise);
    assert!(
        r.analysis.direction.confidence < 0.05,
        "{:?}",
        r.analysis.direction
    );
    assert!(!r.analysis.direction.dominant);
}

fn check_rotations(img: &image::RgbImage, label: &str, tol: f64) {
    let base = run(img).analysis;
    assert!(base.direction.dominant, "{label}: {:?}", base.direction);
    let t = base.direction.theta;
    // image's rotate90 turns the picture clockwise: theta - 90.
    let cw = run(&imageops::rotate90(img)).analysis;
    let ccw = run(&imageops::rotate270(img)).analysis;
    let half = run(&imageops::rotate180(img)).analysis;
    let mirror = run(&imageops::flip_horizontal(img)).analysis;
    let flip = run(&imageops::flip_vertical(img)).analysis;
    for (name, a, want) in [
        ("rotate 90 cw", &cw, t - 90.0),
        ("rotate 90 ccw", &ccw, t + 90.0),
        ("rotate 180", &half, t + 180.0),
        ("mirror left-right", &mirror, 180.0 - t),
        ("flip top-bottom", &flip, -t),
    ] {
        let err = angle_diff(a.direction.theta, want).abs();
        assert!(
            err < tol,
            "{label} {name}: theta {} want {} (base {t})",
            a.direction.theta,
            want.rem_euclid(360.0)
        );
        assert!(
            (a.direction.beta - base.direction.beta).abs() < 0.05,
            "{label} {name}: beta {} vs {}",
            a.direction.beta,
            base.direction.beta
        );
        assert!(
            (a.entropy - base.entropy).abs() < 1e-3,
            "{label} {name}: entropy"
        );
        assert!((a.direction.confidence - base.direction.confidence).abs() < 0.02);
    }
}

#[test]
fn rotation_and_mirror_invariants_on_a_sphere() {
    check_rotations(
        &sphere(480, 320, light_dir(37.0, 55.0), [0.8, 0.6, 0.5], 0.03, 0.8),
        "sphere",
        1.0,
    );
}

#[test]
fn rotation_and_mirror_invariants_on_a_realistic_scene() {
    check_rotations(&realistic(640, 400, 128.0, 60.0, 11), "realistic", 2.0);
}

#[test]
fn rotation_and_mirror_invariants_on_the_default_still() {
    check_rotations(&default_still(), "default still", 2.0);
}

fn check_resolution(a: &image::RgbImage, b: &image::RgbImage, label: &str) {
    let (ra, rb) = (run(a).analysis, run(b).analysis);
    let dt = angle_diff(ra.direction.theta, rb.direction.theta).abs();
    assert!(
        dt < 3.0,
        "{label}: theta {} vs {}",
        ra.direction.theta,
        rb.direction.theta
    );
    assert!(
        (ra.entropy - rb.entropy).abs() < 0.03,
        "{label}: entropy {} vs {}",
        ra.entropy,
        rb.entropy
    );
    assert!(
        (ra.direction.beta - rb.direction.beta).abs() < 0.1,
        "{label}: beta {} vs {}",
        ra.direction.beta,
        rb.direction.beta
    );
    assert!(
        (ra.stencil.foreground - rb.stencil.foreground).abs() < 0.03,
        "{label}: foreground"
    );
    assert_eq!(ra.direction.dominant, rb.direction.dominant);
}

#[test]
fn half_resolution_keeps_theta_and_entropy() {
    // Rendered at two sizes.
    check_resolution(
        &realistic(1280, 720, 210.0, 65.0, 3),
        &realistic(640, 360, 210.0, 65.0, 3),
        "realistic 720p vs 360p",
    );
    // Resampled from the same picture (the working size is the native size for both).
    let still = default_still();
    let half = imageops::resize(
        &still,
        still.width() / 2,
        still.height() / 2,
        imageops::FilterType::Triangle,
    );
    check_resolution(&still, &half, "default still vs half");
}

#[test]
fn the_same_scene_at_4k_and_720p() {
    check_resolution(
        &realistic(3840, 2160, 140.0, 55.0, 5),
        &realistic(1280, 720, 140.0, 55.0, 5),
        "4K vs 720p",
    );
}
