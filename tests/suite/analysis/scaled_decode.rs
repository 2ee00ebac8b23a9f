//! DCT-scaled JPEG decoding for the analysis (`decode_bytes_for_analysis`): a large JPEG is
//! decoded at 1/2, 1/4 or 1/8 of its size, never below the working size, and the analysis of
//! those pixels agrees with the analysis of the full decode within the tolerances below,
//! reports the still's own size, and reads subject boxes and masks in the still's pixels.

use std::sync::Arc;

use crate::support::angle_diff;
use crate::support::images::*;
use elumination::analysis::{
    analyse, decode_bytes, decode_bytes_for_analysis, DecodeLimits, Decoded, Params, StillReport,
    SubjectSpec, WORKING_SIDE,
};
use elumination::protocol::Analysis;
use image::{DynamicImage, RgbImage};

// The tolerances a scaled decode is held to against the full decode of the same JPEG. The
// working images differ by the decoders' rounding and because the DCT scaling averages in
// the JPEG's sRGB codes, where the area reduction averages in linear light.
/// theta, degrees.
const THETA: f64 = 1.0;
/// beta.
const BETA: f64 = 0.03;
/// Normalised entropy.
const ENTROPY: f64 = 0.01;
/// Stencil foreground fraction.
const FOREGROUND: f64 = 0.01;
/// Each channel of the average colour, 8-bit sRGB codes.
const AVERAGE: i32 = 3;
/// The chromatic fraction.
const CHROMATIC: f64 = 0.02;
/// The strongest hue, degrees (a peak of a binned histogram: at 1/8 it moved 4 degrees).
const HUE: f64 = 6.0;
/// The light's colour: kelvin.
const KELVIN: f64 = 100.0;
/// The light's colour: each linear channel (normalised as the estimate gives it).
const LIGHT_RGB: f64 = 0.02;
/// The key's direction on the subject: degrees between the two unit vectors.
const KEY_DIRECTION: f64 = 3.0;
/// Key and frame levels, EV.
const LEVEL_EV: f64 = 0.08;
/// Key/fill ratio, relative.
const KEY_FILL: f64 = 0.10;
/// The subject box's edges, input pixels per 1000 of the still's longest side.
const SUBJECT_BOX: f64 = 6.0;

fn full(jpeg: &[u8]) -> Decoded {
    decode_bytes(jpeg, &DecodeLimits::default()).expect("decodes")
}

fn scaled(jpeg: &[u8]) -> Decoded {
    decode_bytes_for_analysis(jpeg, &DecodeLimits::default(), Some(WORKING_SIDE)).expect("decodes")
}

fn run(d: &Decoded, params: &Params) -> StillReport {
    analyse(d, "t", params).expect("analyses")
}

fn degrees_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let n = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (dot / (n(a) * n(b))).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Holds the scaled analysis `s` to the full one `f` (of a still `longest` pixels long).
fn agree(name: &str, f: &Analysis, s: &Analysis, longest: f64) {
    assert_eq!((s.width, s.height), (f.width, f.height), "{name}: size");
    assert_eq!(s.direction.dominant, f.direction.dominant, "{name}");
    let dt = angle_diff(s.direction.theta, f.direction.theta).abs();
    assert!(
        dt < THETA,
        "{name}: theta {} vs {}",
        s.direction.theta,
        f.direction.theta
    );
    let db = (s.direction.beta - f.direction.beta).abs();
    assert!(
        db < BETA,
        "{name}: beta {} vs {}",
        s.direction.beta,
        f.direction.beta
    );
    let de = (s.entropy - f.entropy).abs();
    assert!(
        de < ENTROPY,
        "{name}: entropy {} vs {}",
        s.entropy,
        f.entropy
    );
    let dfg = (s.stencil.foreground - f.stencil.foreground).abs();
    assert!(dfg < FOREGROUND, "{name}: foreground {dfg}");
    assert!(
        (i32::from(s.stencil.threshold) - i32::from(f.stencil.threshold)).abs() <= 2,
        "{name}: threshold {} vs {}",
        s.stencil.threshold,
        f.stencil.threshold
    );
    match (s.colour.average, f.colour.average) {
        (Some(a), Some(b)) => {
            for k in 0..3 {
                let d = (i32::from(a[k]) - i32::from(b[k])).abs();
                assert!(d <= AVERAGE, "{name}: average colour {a:?} vs {b:?}");
            }
        }
        (a, b) => assert_eq!(a, b, "{name}: average colour"),
    }
    let dc = (s.colour.chromatic - f.colour.chromatic).abs();
    assert!(dc < CHROMATIC, "{name}: chromatic {dc}");
    if let (Some(a), Some(b)) = (s.colour.hues.first(), f.colour.hues.first()) {
        let dh = angle_diff(a.degrees, b.degrees).abs();
        assert!(dh < HUE, "{name}: hue {} vs {}", a.degrees, b.degrees);
    }
    let (sl, fl) = (s.light.as_ref().unwrap(), f.light.as_ref().unwrap());
    assert!(
        (sl.kelvin - fl.kelvin).abs() < KELVIN,
        "{name}: kelvin {} vs {}",
        sl.kelvin,
        fl.kelvin
    );
    for k in 0..3 {
        assert!(
            (sl.rgb[k] - fl.rgb[k]).abs() < LIGHT_RGB,
            "{name}: light rgb {:?} vs {:?}",
            sl.rgb,
            fl.rgb
        );
    }
    assert_eq!(sl.fallback, fl.fallback, "{name}: fallback");
    let dd = degrees_between(sl.direction, fl.direction);
    assert!(
        dd < KEY_DIRECTION,
        "{name}: key direction {:?} vs {:?}",
        sl.direction,
        fl.direction
    );
    for (what, a, b) in [
        ("key level", sl.key_level_ev, fl.key_level_ev),
        ("frame level", sl.frame_level_ev, fl.frame_level_ev),
    ] {
        assert!((a - b).abs() < LEVEL_EV, "{name}: {what} {a} vs {b}");
    }
    let dr = (sl.key_fill_ratio / fl.key_fill_ratio - 1.0).abs();
    assert!(
        dr < KEY_FILL,
        "{name}: key/fill {} vs {}",
        sl.key_fill_ratio,
        fl.key_fill_ratio
    );
    let edge = SUBJECT_BOX * longest / 1000.0;
    let (a, b) = (&sl.subject, &fl.subject);
    for (what, x, y) in [
        ("x", a.x, b.x),
        ("y", a.y, b.y),
        ("w", a.w, b.w),
        ("h", a.h, b.h),
    ] {
        assert!((x - y).abs() <= edge, "{name}: subject {what} {x} vs {y}");
    }
    assert_eq!(a.source, b.source, "{name}: subject source");
}

/// (name, JPEG, the reduced size the scaled decode must have)
fn fixtures() -> Vec<(&'static str, Vec<u8>, (u32, u32))> {
    // The realistic scene at (width, height, light θ, off axis, seed), JPEG quality, and
    // the reduced size:
    // - 1920x1080: 1/2 (1/4 would be 480x270, under the 512x288 working size);
    // - 3840x2160: 1/4;
    // - 4100x1030 (sizes not a multiple of 8): 1/8 -> 513x129 >= 512x129;
    // - portrait, 1200x1800: 1/2 -> 600x900 >= 341x512.
    #[rustfmt::skip]
    let realistic_jpegs = [
        ("1080p realistic", (1920, 1080, 135.0, 60.0, 42), 90, (960, 540)),
        ("2160p realistic", (3840, 2160, 30.0, 50.0, 7), 90, (960, 540)),
        ("4100x1030 realistic", (4100, 1030, 250.0, 55.0, 3), 85, (513, 129)),
        ("portrait realistic", (1200, 1800, 300.0, 65.0, 11), 92, (600, 900)),
    ];
    let mut out: Vec<_> = realistic_jpegs
        .into_iter()
        .map(|(name, (w, h, theta, off, seed), quality, reduced)| {
            (
                name,
                jpeg_bytes(&realistic(w, h, theta, off, seed), quality),
                reduced,
            )
        })
        .collect();
    out.extend([
        // A plastic sphere, hard key from the lower right, 1600x1200: 1/2.
        (
            "sphere",
            jpeg_bytes(
                &sphere(
                    1600,
                    1200,
                    light_dir(320.0, 60.0),
                    [0.8, 0.6, 0.5],
                    0.02,
                    0.3,
                ),
                95,
            ),
            (800, 600),
        ),
        // Grey: 1/2.
        (
            "grey",
            {
                let grey =
                    DynamicImage::ImageRgb8(realistic(1400, 1000, 200.0, 60.0, 5)).to_luma8();
                let mut out = Vec::new();
                image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
                    .encode_image(&grey)
                    .expect("grey JPEG");
                out
            },
            (700, 500),
        ),
    ]);
    out
}

#[test]
fn a_scaled_decode_analyses_as_the_full_decode() {
    let params = Params::default();
    for (name, jpeg, reduced) in fixtures() {
        let (f, s) = (full(&jpeg), scaled(&jpeg));
        assert_eq!(s.reduced_from, Some((f.width, f.height)), "{name}");
        assert_eq!((s.width, s.height), reduced, "{name}: reduced size");
        assert_eq!(s.input_size(), (f.width, f.height), "{name}");
        assert_eq!(f.reduced_from, None, "{name}");
        let (fr, sr) = (run(&f, &params), run(&s, &params));
        // The same working image size and blur, in the still's pixels.
        assert_eq!(
            (sr.working.width, sr.working.height),
            (fr.working.width, fr.working.height),
            "{name}"
        );
        assert!(
            (sr.working.scale - fr.working.scale).abs() < 1e-9,
            "{name}: scale"
        );
        assert_eq!(sr.working.sigma_input, fr.working.sigma_input, "{name}");
        let longest = f.width.max(f.height) as f64;
        agree(name, &fr.analysis, &sr.analysis, longest);
    }
}

#[test]
fn the_reduction_never_goes_below_the_working_size() {
    // At or under twice the working size on a side, nothing is gained: full size.
    let small = jpeg_bytes(&realistic(1000, 600, 135.0, 60.0, 1), 90);
    let d = scaled(&small);
    assert_eq!(((d.width, d.height), d.reduced_from), ((1000, 600), None));
    // Exactly the working size at 1/2: 1024x768 -> 512x384, analysed without resampling.
    let exact = jpeg_bytes(&realistic(1024, 768, 135.0, 60.0, 1), 90);
    let d = scaled(&exact);
    assert_eq!((d.width, d.height), (512, 384));
    let r = run(&d, &Params::default());
    assert_eq!(
        (r.working.width, r.working.height, r.working.scale),
        (512, 384, 2.0)
    );
    agree(
        "1024x768",
        &run(&full(&exact), &Params::default()).analysis,
        &r.analysis,
        1024.0,
    );
    // Another working side: 2160p at 1/2 for 1024 (1/4 would be 960 < 1024).
    let uhd = jpeg_bytes(&realistic(3840, 2160, 135.0, 60.0, 1), 85);
    let d = decode_bytes_for_analysis(&uhd, &DecodeLimits::default(), Some(1024)).unwrap();
    assert_eq!((d.width, d.height), (1920, 1080));
    // The analysis at the input's own size takes every pixel.
    let d = decode_bytes_for_analysis(&uhd, &DecodeLimits::default(), None).unwrap();
    assert_eq!(((d.width, d.height), d.reduced_from), ((3840, 2160), None));
    // Not a JPEG: full size.
    let mut png = std::io::Cursor::new(Vec::new());
    DynamicImage::ImageRgb8(realistic(1920, 1080, 135.0, 60.0, 1))
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    let d = scaled(png.get_ref());
    assert_eq!(((d.width, d.height), d.reduced_from), ((1920, 1080), None));
}

#[test]
fn orientation_and_subjects_stay_in_the_still_pixels() {
    let img: RgbImage = realistic(1920, 1080, 0.0, 60.0, 21);
    let jpeg = jpeg_bytes(&img, 90);
    // EXIF 6 (a quarter turn clockwise to display): 1080x1920 displayed, 540x960 decoded.
    let tagged = jpeg_with_orientation(&jpeg, 6);
    let (f, s) = (full(&tagged), scaled(&tagged));
    assert_eq!((f.width, f.height), (1080, 1920));
    assert_eq!(
        ((s.width, s.height), s.reduced_from),
        ((540, 960), Some((1080, 1920)))
    );
    let params = Params::default();
    let (fr, sr) = (run(&f, &params).analysis, run(&s, &params).analysis);
    assert!(
        angle_diff(fr.direction.theta, 270.0).abs() < 5.0,
        "{}",
        fr.direction.theta
    );
    agree("orientation 6", &fr, &sr, 1920.0);

    // A subject box in the still's pixels, read the same from either decode.
    let boxed = Params {
        subject: SubjectSpec::Box {
            x: 700,
            y: 150,
            w: 560,
            h: 760,
        },
        ..Params::default()
    };
    let (f, s) = (full(&jpeg), scaled(&jpeg));
    let (fr, sr) = (run(&f, &boxed).analysis, run(&s, &boxed).analysis);
    agree("box", &fr, &sr, 1920.0);
    let b = &sr.light.as_ref().unwrap().subject;
    assert!(
        (b.x - 700.0).abs() < 4.0 && (b.y - 150.0).abs() < 4.0,
        "box {b:?}"
    );
    assert!(
        (b.w - 560.0).abs() < 8.0 && (b.h - 760.0).abs() < 8.0,
        "box {b:?}"
    );
    // A box past the still's own edge is refused as for the full decode (the reduced pixels
    // are only 960 wide: the box is checked against 1920).
    let outside = Params {
        subject: SubjectSpec::Box {
            x: 1500,
            y: 100,
            w: 600,
            h: 100,
        },
        ..Params::default()
    };
    assert!(analyse(&f, "t", &outside).is_err());
    assert!(analyse(&s, "t", &outside).is_err());
    let inside = Params {
        subject: SubjectSpec::Box {
            x: 1000,
            y: 100,
            w: 600,
            h: 100,
        },
        ..Params::default()
    };
    assert!(analyse(&s, "t", &inside).is_ok());

    // A mask must be the still's size, not the reduced pixels' size.
    let mask = |w: u32, h: u32| SubjectSpec::Mask {
        width: w,
        height: h,
        pixels: Arc::new(
            (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    (700 * w / 1920..1260 * w / 1920).contains(&x)
                        && (150 * h / 1080..910 * h / 1080).contains(&y)
                })
                .collect(),
        ),
    };
    let masked = Params {
        subject: mask(1920, 1080),
        ..Params::default()
    };
    let (fr, sr) = (run(&f, &masked).analysis, run(&s, &masked).analysis);
    agree("mask", &fr, &sr, 1920.0);
    let small_mask = Params {
        subject: mask(960, 540),
        ..Params::default()
    };
    assert!(analyse(&s, "t", &small_mask).is_err());
}

#[test]
fn a_damaged_jpeg_is_refused_on_one_line_from_either_decode() {
    let jpeg = jpeg_bytes(&realistic(1920, 1080, 135.0, 60.0, 4), 90);
    for cut in [jpeg.len() / 3, jpeg.len() / 2, jpeg.len() - 10] {
        let e = decode_bytes_for_analysis(&jpeg[..cut], &DecodeLimits::default(), Some(512))
            .unwrap_err();
        assert_eq!(e.to_string(), "truncated JPEG data", "cut at {cut}");
    }
    // Damage inside the scan: an error on one line or a picture of the still's size, never
    // a panic, from both decodes.
    for at in [0.1, 0.3, 0.6, 0.9] {
        let mut bad = jpeg.clone();
        let i = (bad.len() as f64 * at) as usize;
        for b in &mut bad[i..i + 16] {
            *b ^= 0x5A;
        }
        for result in [
            decode_bytes(&bad, &DecodeLimits::default()),
            decode_bytes_for_analysis(&bad, &DecodeLimits::default(), Some(512)),
        ] {
            match result {
                Ok(d) => assert_eq!(d.input_size(), (1920, 1080)),
                Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
            }
        }
    }
    // The header's size is checked before any pixel is decoded.
    let tiny = DecodeLimits {
        max_pixels: 1_000_000,
    };
    let e = decode_bytes_for_analysis(&jpeg, &tiny, Some(512)).unwrap_err();
    assert!(e.to_string().contains("over the limit"), "{e}");
}
