//! Decoding: every writable format round-trips through the analyser; bit depths, grey,
//! alpha-as-background and EXIF orientation.

use std::io::Cursor;

use crate::support::angle_diff;
use crate::support::images::*;
use elumination::analysis::{analyse, decode_bytes, from_rgb8, DecodeLimits, Params, StillReport};
use image::{DynamicImage, ImageFormat, Rgb32FImage, RgbImage};

fn analyse_bytes(bytes: &[u8]) -> StillReport {
    let d = decode_bytes(bytes, &DecodeLimits::default()).expect("decodes");
    analyse(&d, "test", &Params::default()).expect("analyses")
}

fn encode(img: &DynamicImage, format: ImageFormat) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, format)
        .unwrap_or_else(|e| panic!("{format:?}: {e}"));
    out.into_inner()
}

/// Linear-light float version of an sRGB image (for the float formats).
fn linear_f32(img: &RgbImage) -> Rgb32FImage {
    Rgb32FImage::from_fn(img.width(), img.height(), |x, y| {
        let p = img.get_pixel(x, y).0;
        image::Rgb(p.map(|v| {
            let c = v as f32 / 255.0;
            if c > 0.04045 {
                ((c + 0.055) / 1.055).powf(2.4)
            } else {
                c / 12.92
            }
        }))
    })
}

#[test]
fn every_writable_format_round_trips() {
    // 200x150 (ICO allows at most 256 per side).
    let img = realistic(200, 150, 60.0, 60.0, 9);
    let reference = analyse(&from_rgb8(&img).unwrap(), "ref", &Params::default())
        .unwrap()
        .analysis;
    assert!(reference.direction.dominant);
    let rgb = DynamicImage::ImageRgb8(img.clone());
    let float = DynamicImage::ImageRgb32F(linear_f32(&img));
    // The image crate's ICO reader takes RGBA only.
    let rgba = DynamicImage::ImageRgba8(rgb.to_rgba8());
    // (format, source image, lossless?)
    let cases = [
        (ImageFormat::Png, &rgb, true),
        (ImageFormat::Bmp, &rgb, true),
        (ImageFormat::Tiff, &rgb, true),
        (ImageFormat::Tga, &rgb, true),
        (ImageFormat::Pnm, &rgb, true),
        (ImageFormat::Qoi, &rgb, true),
        (ImageFormat::Ico, &rgba, true),
        (ImageFormat::WebP, &rgb, true),
        (
            ImageFormat::Farbfeld,
            &DynamicImage::ImageRgba16(rgb.to_rgba16()),
            true,
        ),
        (ImageFormat::Jpeg, &rgb, false),
        (
            ImageFormat::Gif,
            &DynamicImage::ImageRgba8(rgb.to_rgba8()),
            false,
        ),
        (ImageFormat::OpenExr, &float, false),
        (ImageFormat::Hdr, &float, false),
    ];
    for (format, src, lossless) in cases {
        let bytes = encode(src, format);
        let d = if format == ImageFormat::Tga {
            // TGA has no signature: it is recognised by its file name only.
            assert!(decode_bytes(&bytes, &DecodeLimits::default()).is_err());
            let dir = tempfile::tempdir().unwrap();
            let p = dir.path().join("still.tga");
            std::fs::write(&p, &bytes).unwrap();
            elumination::analysis::decode_file(&p, &DecodeLimits::default()).expect("TGA by name")
        } else {
            decode_bytes(&bytes, &DecodeLimits::default())
                .unwrap_or_else(|e| panic!("{format:?}: {e}"))
        };
        assert_eq!(d.format, Some(format));
        assert_eq!((d.width, d.height), (200, 150), "{format:?}");
        let a = analyse(&d, "x", &Params::default()).unwrap().analysis;
        if lossless {
            assert_eq!(a.direction.theta, reference.direction.theta, "{format:?}");
            assert_eq!(a.entropy, reference.entropy, "{format:?}");
            assert_eq!(a.stencil, reference.stencil, "{format:?}");
            assert_eq!(a.colour, reference.colour, "{format:?}");
        } else {
            let dt = angle_diff(a.direction.theta, reference.direction.theta).abs();
            assert!(
                dt < 3.0,
                "{format:?}: theta {} vs {}",
                a.direction.theta,
                reference.direction.theta
            );
            assert!(
                (a.entropy - reference.entropy).abs() < 0.03,
                "{format:?}: entropy {} vs {}",
                a.entropy,
                reference.entropy
            );
            assert!(
                (a.direction.beta - reference.direction.beta).abs() < 0.1,
                "{format:?}: beta"
            );
            assert!(
                (a.stencil.foreground - reference.stencil.foreground).abs() < 0.03,
                "{format:?}"
            );
        }
    }
}

#[test]
fn bit_depths_and_grey_agree() {
    let img = realistic(240, 160, 300.0, 50.0, 4);
    let rgb8 = analyse_bytes(&encode(
        &DynamicImage::ImageRgb8(img.clone()),
        ImageFormat::Png,
    ))
    .analysis;
    let rgb16 = analyse_bytes(&encode(
        &DynamicImage::ImageRgb16(DynamicImage::ImageRgb8(img.clone()).to_rgb16()),
        ImageFormat::Png,
    ))
    .analysis;
    // 8 -> 16 bit scaling (x257) is exact, so the analysis is identical up to rounding.
    assert!(angle_diff(rgb8.direction.theta, rgb16.direction.theta).abs() < 1e-3);
    assert!((rgb8.entropy - rgb16.entropy).abs() < 1e-3);
    // Grey: hues vanish, direction stays.
    let grey = DynamicImage::ImageRgb8(img).to_luma8();
    for g in [
        DynamicImage::ImageLuma8(grey.clone()),
        DynamicImage::ImageLuma16(DynamicImage::ImageLuma8(grey).to_luma16()),
    ] {
        let a = analyse_bytes(&encode(&g, ImageFormat::Png)).analysis;
        assert_eq!(a.colour.average, None);
        assert!(a.colour.hues.is_empty());
        assert!(
            angle_diff(a.direction.theta, rgb8.direction.theta).abs() < 5.0,
            "{} vs {}",
            a.direction.theta,
            rgb8.direction.theta
        );
    }
}

#[test]
fn transparent_pixels_are_background() {
    // A bright, lit-from-the-right sphere on an opaque black field, and a bright white
    // surround made transparent: with alpha honoured the surround changes nothing.
    let sphere_img = sphere(300, 200, light_dir(0.0, 70.0), [0.8, 0.3, 0.2], 0.05, 0.8);
    let plain = analyse(&from_rgb8(&sphere_img).unwrap(), "p", &Params::default()).unwrap();
    let mut rgba = DynamicImage::ImageRgb8(sphere_img.clone()).to_rgba8();
    for (x, _, p) in rgba.enumerate_pixels_mut() {
        if !(40..260).contains(&x) {
            *p = image::Rgba([255, 255, 255, 60]); // 24 % alpha: background
        }
    }
    let d = decode_bytes(
        &encode(&DynamicImage::ImageRgba8(rgba.clone()), ImageFormat::Png),
        &DecodeLimits::default(),
    )
    .unwrap();
    assert!(d.is_transparent(0, 0) && !d.is_transparent(150, 100));
    let r = analyse(&d, "a", &Params::default()).unwrap();
    let a = &r.analysis;
    assert!(
        angle_diff(a.direction.theta, 0.0).abs() < 3.0,
        "{}",
        a.direction.theta
    );
    // Only the opaque middle can be foreground, and white transparent pixels add no colour.
    assert!(a.stencil.foreground > 0.05);
    assert!(a.stencil.foreground <= 220.0 / 300.0);
    assert_eq!(a.colour.hues.len(), plain.analysis.colour.hues.len());
    let avg = a.colour.average.unwrap();
    assert!(avg[0] > avg[1] && avg[0] > avg[2]);
    // The same picture with those pixels opaque white is different: alpha mattered.
    let opaque = DynamicImage::ImageRgba8(rgba).to_rgb8();
    let o = analyse(&from_rgb8(&opaque).unwrap(), "o", &Params::default()).unwrap();
    assert!(
        o.stencil.foreground[0],
        "opaque white surround is foreground"
    );
    assert!(
        !r.stencil.foreground[0],
        "transparent surround is background"
    );
    assert_ne!(o.analysis.stencil, a.stencil);
    // The preview marks the transparent pixels.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("stencil.png");
    elumination::analysis::write_stencil_preview(&d, &r, &p).unwrap();
    let prev = image::open(&p).unwrap().to_rgb8();
    assert_eq!(prev.dimensions(), (300, 200));
    let c = prev.get_pixel(5, 5).0;
    assert!(c[0] == c[1] && c[1] == c[2] && c[0] < 80, "{c:?}");
}

#[test]
fn exif_orientation_is_honoured() {
    // A sphere lit from the right (theta 0), 320x200, stored with an orientation tag.
    let img = sphere(320, 200, light_dir(0.0, 60.0), [0.8; 3], 0.02, 0.8);
    let jpeg = jpeg_bytes(&img, 95);
    // (orientation, displayed size, theta after display transform)
    for (o, size, theta) in [
        (1u16, (320, 200), 0.0),
        (3, (320, 200), 180.0),
        (6, (200, 320), 270.0), // rotate 90 clockwise to display: right becomes down
        (8, (200, 320), 90.0),  // rotate 90 counter-clockwise: right becomes up
        (2, (320, 200), 180.0), // mirrored left-right
    ] {
        let tagged = jpeg_with_orientation(&jpeg, o);
        let d = decode_bytes(&tagged, &DecodeLimits::default()).unwrap();
        assert_eq!((d.width, d.height), size, "orientation {o}");
        let a = analyse(&d, "e", &Params::default()).unwrap().analysis;
        assert_eq!((a.width, a.height), size);
        assert!(
            angle_diff(a.direction.theta, theta).abs() < 3.0,
            "orientation {o}: theta {}",
            a.direction.theta
        );
    }
    // An asymmetric marker survives exactly: top-left red block goes to the top right under 6.
    let mut marker = RgbImage::from_pixel(30, 20, image::Rgb([0, 0, 0]));
    for y in 0..6 {
        for x in 0..6 {
            marker.put_pixel(x, y, image::Rgb([255, 0, 0]));
        }
    }
    let d = decode_bytes(
        &jpeg_with_orientation(&jpeg_bytes(&marker, 100), 6),
        &DecodeLimits::default(),
    )
    .unwrap();
    assert_eq!((d.width, d.height), (20, 30));
    assert!(d.linear_rgb(17, 2).unwrap()[0] > 0.8);
    assert!(d.linear_rgb(2, 2).unwrap()[0] < 0.1);
}

#[test]
fn gif_uses_the_first_frame() {
    use image::codecs::gif::GifEncoder;
    use image::{Delay, Frame};
    let first = sphere(120, 90, light_dir(0.0, 70.0), [0.9; 3], 0.0, 0.8);
    let second = sphere(120, 90, light_dir(180.0, 70.0), [0.9; 3], 0.0, 0.8);
    let mut bytes = Vec::new();
    {
        let mut enc = GifEncoder::new(&mut bytes);
        for f in [&first, &second] {
            let rgba = DynamicImage::ImageRgb8(f.clone()).to_rgba8();
            enc.encode_frame(Frame::from_parts(
                rgba,
                0,
                0,
                Delay::from_numer_denom_ms(100, 1),
            ))
            .unwrap();
        }
    }
    let a = analyse_bytes(&bytes).analysis;
    assert!(
        angle_diff(a.direction.theta, 0.0).abs() < 5.0,
        "{}",
        a.direction.theta
    );
}

#[test]
fn hdr_values_above_one_are_clipped_with_a_warning() {
    let img = Rgb32FImage::from_fn(64, 48, |x, _| {
        image::Rgb(if x < 32 {
            [4.0, 4.0, 4.0]
        } else {
            [0.1, 0.2, 0.3]
        })
    });
    let bytes = encode(&DynamicImage::ImageRgb32F(img), ImageFormat::OpenExr);
    let d = decode_bytes(&bytes, &DecodeLimits::default()).unwrap();
    assert!((d.clipped_fraction - 0.5).abs() < 1e-9);
    let r = analyse(&d, "h", &Params::default()).unwrap();
    assert!(
        r.warnings.iter().any(|w| w.contains("clipped")),
        "{:?}",
        r.warnings
    );
}
