//! The whole still pipeline on images with analytic answers: entropy, stencil, colour, hues,
//! setup, sigma and threshold parameters, the stencil preview and the bundled still.

use std::io::Cursor;

use crate::support::images::*;
use crate::support::{angle_diff, Rng};
use elumination::analysis::{
    analyse, decode_bytes, from_rgb8, write_stencil_preview, AnalysisError, DecodeLimits, Decoded,
    Params, StillReport, Threshold, DEFAULT_SIGMA_FRACTION, DEFAULT_STILL, DEFAULT_STILL_NAME,
};
use elumination::protocol::{Setup, ThresholdMethod};
use image::{DynamicImage, ImageFormat, Rgb, RgbImage};
use rayon::prelude::*;

fn no_blur() -> Params {
    Params {
        sigma: Some(0.0),
        ..Params::default()
    }
}

fn run(d: &Decoded, p: &Params) -> StillReport {
    analyse(d, "t", p).expect("analyses")
}

/// A grey image whose linear Y takes the given levels (0-255) column by column.
fn linear_columns(levels: &[u8], rows: u32) -> Decoded {
    let w = levels.len() as u32;
    let mut rgb = Vec::new();
    for _ in 0..rows {
        for &l in levels {
            let v = l as f32 / 255.0;
            rgb.extend_from_slice(&[v, v, v]);
        }
    }
    Decoded::from_linear(w, rows, rgb, None).unwrap()
}

#[test]
fn entropy_of_a_uniform_ramp_is_one_and_of_a_constant_zero() {
    let levels: Vec<u8> = (0..=255).collect();
    let r = run(&linear_columns(&levels, 8), &no_blur());
    assert!(
        (r.analysis.entropy - 1.0).abs() < 1e-12,
        "{}",
        r.analysis.entropy
    );
    // Blurring a linear ramp leaves it linear except at the ends.
    let r = run(&linear_columns(&levels, 8), &Params::default());
    assert!(r.analysis.entropy > 0.98, "{}", r.analysis.entropy);
    let r = run(&linear_columns(&[77; 40], 10), &Params::default());
    assert_eq!(r.analysis.entropy, 0.0);
    // Two equal halves: one bit of eight.
    let mut two = vec![40u8; 20];
    two.extend(vec![220u8; 20]);
    let r = run(&linear_columns(&two, 10), &no_blur());
    assert!((r.analysis.entropy - 0.125).abs() < 1e-12);
    // The ramp stored as a 16-bit sRGB PNG: the decoder's linearisation hits every level.
    let ramp = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(256, 4, |x, _| {
        let l = x as f64 / 255.0;
        let e = if l > 0.003_130_8 {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        } else {
            12.92 * l
        };
        image::Luma([(e * 65535.0).round() as u16])
    });
    let mut png = Cursor::new(Vec::new());
    DynamicImage::ImageLuma16(ramp)
        .write_to(&mut png, ImageFormat::Png)
        .unwrap();
    let d = decode_bytes(png.get_ref(), &DecodeLimits::default()).unwrap();
    assert!((run(&d, &no_blur()).analysis.entropy - 1.0).abs() < 1e-9);
}

#[test]
fn otsu_and_fixed_thresholds_on_a_two_level_image() {
    let mut cols = vec![50u8; 30];
    cols.extend(vec![200u8; 10]);
    let d = linear_columns(&cols, 12);
    let r = run(&d, &no_blur());
    let s = r.analysis.stencil;
    assert_eq!(s.method, ThresholdMethod::Otsu);
    assert!(s.threshold >= 50 && s.threshold < 200, "{}", s.threshold);
    assert!(
        (s.threshold as i32 - 125).abs() <= 1,
        "midway: {}",
        s.threshold
    );
    assert!((s.foreground - 0.25).abs() < 1e-12);
    for (t, fg) in [(10u8, 1.0), (50, 0.25), (199, 0.25), (200, 0.0), (255, 0.0)] {
        let r = run(
            &d,
            &Params {
                threshold: Threshold::Fixed(t),
                ..no_blur()
            },
        );
        assert_eq!(r.analysis.stencil.threshold, t);
        assert_eq!(r.analysis.stencil.method, ThresholdMethod::Fixed);
        assert!(
            (r.analysis.stencil.foreground - fg).abs() < 1e-12,
            "t {t}: {}",
            r.analysis.stencil.foreground
        );
    }
}

fn patches() -> RgbImage {
    // Columns: 40 px red straddling 0/360 (20 px hue 355, 20 px hue 5), 30 px green (120),
    // 20 px blue (240), 30 px grey, 20 px near-black red; 10 rows.
    RgbImage::from_fn(140, 10, |x, _| {
        Rgb(match x {
            0..=19 => [255, 0, 21],  // hue ~355
            20..=39 => [255, 21, 0], // hue ~5
            40..=69 => [0, 255, 0],
            70..=89 => [0, 0, 255],
            90..=119 => [128, 128, 128],
            _ => [20, 0, 0],
        })
    })
}

#[test]
fn dominant_hues_of_colour_patches() {
    let r = run(&from_rgb8(&patches()).unwrap(), &Params::default());
    let c = &r.analysis.colour;
    assert_eq!(c.hues.len(), 3, "{:?}", c.hues);
    let total = 90.0;
    for (h, (deg, share)) in c.hues.iter().zip([
        (0.0, 40.0 / total),
        (120.0, 30.0 / total),
        (240.0, 20.0 / total),
    ]) {
        assert!(angle_diff(h.degrees, deg).abs() < 2.0, "{:?}", c.hues);
        assert!((h.weight - share).abs() < 1e-9, "{:?}", c.hues);
        assert!((0.0..360.0).contains(&h.degrees));
    }
    // 90 of 140 pixels are chromatic (grey and near-black are not).
    assert!((c.chromatic - 90.0 / 140.0).abs() < 1e-12);
}

#[test]
fn average_colour_skips_grey_and_black_and_reports_none_without_colour() {
    let img = RgbImage::from_fn(30, 6, |x, _| {
        Rgb(match x {
            0..=9 => [255, 0, 0],
            10..=19 => [0, 0, 255],
            _ => [60, 60, 60],
        })
    });
    let r = run(&from_rgb8(&img).unwrap(), &Params::default());
    assert_eq!(r.analysis.colour.average, Some([188, 0, 188]));
    let grey = RgbImage::from_fn(30, 6, |x, _| Rgb([(x * 8) as u8; 3]));
    let r = run(&from_rgb8(&grey).unwrap(), &Params::default());
    assert_eq!(r.analysis.colour.average, None);
    assert_eq!(r.analysis.colour.chromatic, 0.0);
    assert!(r.warnings.iter().any(|w| w.contains("no chromatic pixels")));
}

#[test]
fn sigma_is_in_input_pixels_and_defaults_to_a_fraction_of_the_size() {
    let img = realistic(1600, 900, 30.0, 60.0, 8);
    let d = from_rgb8(&img).unwrap();
    let r = run(&d, &Params::default());
    assert!((r.working.sigma_input - DEFAULT_SIGMA_FRACTION * 1600.0).abs() < 1e-12);
    assert_eq!((r.working.width, r.working.height), (512, 288));
    assert!((r.working.sigma_working - r.working.sigma_input / r.working.scale).abs() < 1e-12);
    let r8 = run(
        &d,
        &Params {
            sigma: Some(8.0),
            ..Params::default()
        },
    );
    assert_eq!(r8.working.sigma_input, 8.0);
    assert!((r8.working.sigma_working - 8.0 / 3.125).abs() < 1e-12);
    // Blur averages noise away: the grey levels of a noise image narrow as sigma grows.
    let mut rng = Rng(5);
    let noise = RgbImage::from_fn(300, 200, |_, _| Rgb([(rng.unit() * 255.0) as u8; 3]));
    let dn = from_rgb8(&noise).unwrap();
    let mut prev = f64::MAX;
    for s in [0.0, 1.0, 2.0, 4.0] {
        let e = run(
            &dn,
            &Params {
                sigma: Some(s),
                ..Params::default()
            },
        )
        .analysis
        .entropy;
        assert!(e < prev, "sigma {s}: {e} !< {prev}");
        prev = e;
    }
}

#[test]
fn setup_follows_entropy() {
    // A lit sphere on black: low entropy, three-point with a high key/fill ratio.
    let r = run(
        &from_rgb8(&sphere(400, 300, light_dir(45.0, 60.0), [0.8; 3], 0.0, 0.6)).unwrap(),
        &Params::default(),
    );
    let e = r.analysis.entropy;
    assert!(e < 0.6, "{e}");
    match r.analysis.setup {
        Setup::ThreePoint { key_fill_ratio } => {
            assert!((key_fill_ratio - (5.0 - 4.5 * e)).abs() < 1e-12)
        }
        other => panic!("{other:?}"),
    }
    // A smooth full-range ramp: high entropy, cross keys.
    let levels: Vec<u8> = (0..=255).collect();
    let r = run(&linear_columns(&levels, 8), &Params::default());
    assert_eq!(r.analysis.setup, Setup::CrossKeys);
    // That `setup::select` itself says cross keys for this entropy is a unit test of
    // `analysis::setup` (src/analysis/setup_tests.rs): the module is internal.
}

#[test]
fn stencil_preview_is_the_input_with_background_darkened() {
    let img = sphere(900, 600, light_dir(150.0, 70.0), [0.9, 0.8, 0.6], 0.05, 0.7);
    let d = from_rgb8(&img).unwrap();
    let r = run(&d, &Params::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stencil.png");
    write_stencil_preview(&d, &r, &path).unwrap();
    let prev = image::open(&path).unwrap().to_rgb8();
    assert_eq!(prev.dimensions(), img.dimensions());
    // The lit side (upper left) keeps its colour; the unlit side and the field are darker.
    let lit = (450 - 120, 300 - 80);
    assert_eq!(prev.get_pixel(lit.0, lit.1), img.get_pixel(lit.0, lit.1));
    let dark = (450 + 150, 300 + 100);
    let (p, i) = (
        prev.get_pixel(dark.0, dark.1).0,
        img.get_pixel(dark.0, dark.1).0,
    );
    assert!(p[0] < i[0] && p[1] < i[1], "{p:?} vs {i:?}");
    // Preview foreground share matches the reported share.
    let fg = prev
        .pixels()
        .zip(img.pixels())
        .filter(|(a, b)| a == b && b.0 != [0, 0, 0])
        .count() as f64
        / (900.0 * 600.0);
    assert!(
        (fg - r.analysis.stencil.foreground).abs() < 0.02,
        "{fg} vs {}",
        r.analysis.stencil.foreground
    );
    // Unwritable destination: a Write error, not a panic.
    let e = write_stencil_preview(&d, &r, &dir.path().join("no/such/dir/s.png")).unwrap_err();
    assert!(matches!(e, AnalysisError::Write(_)), "{e:?}");
    // A report of another image is refused.
    let other = from_rgb8(&sphere(40, 30, light_dir(0.0, 60.0), [0.5; 3], 0.0, 0.8)).unwrap();
    assert!(write_stencil_preview(&other, &r, &dir.path().join("x.png")).is_err());
}

#[test]
fn the_bundled_default_still() {
    assert!(DEFAULT_STILL.len() < 100_000);
    assert_eq!(DEFAULT_STILL_NAME, "builtin:default-still");
    let d = decode_bytes(DEFAULT_STILL, &DecodeLimits::default()).unwrap();
    assert_eq!(d.format, Some(ImageFormat::Jpeg));
    let r = analyse(&d, DEFAULT_STILL_NAME, &Params::default()).unwrap();
    let a = &r.analysis;
    assert_eq!(a.source, DEFAULT_STILL_NAME);
    assert!(a.timing.is_none() && a.raw.is_none());
    // Warm key from the upper left.
    assert!(a.direction.dominant, "{:?}", a.direction);
    assert!(
        a.direction.theta > 100.0 && a.direction.theta < 170.0,
        "{}",
        a.direction.theta
    );
    assert!(a.direction.beta > 0.0);
    let avg = a.colour.average.expect("colour");
    assert!(avg[0] > avg[2], "warm average {avg:?}");
    assert!(!a.colour.hues.is_empty());
    assert!(a.stencil.foreground > 0.0 && a.stencil.foreground < 0.5);
    assert!(matches!(a.setup, Setup::ThreePoint { .. }), "{:?}", a.setup);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn a_parallel_batch_gives_the_same_answers_as_one_by_one() {
    let imgs: Vec<RgbImage> = (0..6)
        .map(|i| realistic(480, 320, 60.0 * i as f64, 50.0, i))
        .collect();
    let one: Vec<_> = imgs
        .iter()
        .map(|i| run(&from_rgb8(i).unwrap(), &Params::default()).analysis)
        .collect();
    let par: Vec<_> = imgs
        .par_iter()
        .map(|i| run(&from_rgb8(i).unwrap(), &Params::default()).analysis)
        .collect();
    assert_eq!(one, par);
    for (i, a) in one.iter().enumerate() {
        assert!(
            angle_diff(a.direction.theta, 60.0 * i as f64).abs() < 10.0,
            "{i}: {}",
            a.direction.theta
        );
    }
}
