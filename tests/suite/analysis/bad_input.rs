//! Bad input through the library API: each case gets its own error, a cause-only message,
//! and never a panic.

use std::io::Cursor;

use crate::support::images::*;
use crate::support::Rng;
use elumination::analysis::{
    analyse, decode_bytes, decode_file, from_rgb8, AnalysisError, DecodeLimits, Params, Threshold,
};
use image::{DynamicImage, ImageFormat};

fn limits() -> DecodeLimits {
    DecodeLimits::default()
}

fn png_of(img: &image::RgbImage) -> Vec<u8> {
    let mut c = Cursor::new(Vec::new());
    DynamicImage::ImageRgb8(img.clone())
        .write_to(&mut c, ImageFormat::Png)
        .unwrap();
    c.into_inner()
}

fn good_png() -> Vec<u8> {
    png_of(&realistic(160, 120, 45.0, 60.0, 1))
}

#[test]
fn missing_file_and_directory() {
    let dir = tempfile::tempdir().unwrap();
    let e = decode_file(&dir.path().join("nope.png"), &limits()).unwrap_err();
    assert!(matches!(e, AnalysisError::NotFound), "{e:?}");
    assert_eq!(e.to_string(), "no such file");
    let e = decode_file(dir.path(), &limits()).unwrap_err();
    assert!(matches!(e, AnalysisError::IsDirectory), "{e:?}");
    assert!(
        !e.to_string().contains(&dir.path().display().to_string()),
        "Display is the cause only"
    );
}

#[test]
fn empty_file_and_empty_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("empty.jpg");
    std::fs::write(&p, b"").unwrap();
    assert!(matches!(
        decode_file(&p, &limits()),
        Err(AnalysisError::Empty)
    ));
    assert!(matches!(
        decode_bytes(&[], &limits()),
        Err(AnalysisError::Empty)
    ));
    assert_eq!(AnalysisError::Empty.to_string(), "empty file");
}

#[test]
fn text_named_png() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.png");
    std::fs::write(&p, "this is not an image\n").unwrap();
    let e = decode_file(&p, &limits()).unwrap_err();
    assert!(
        matches!(
            e,
            AnalysisError::UnrecognisedFormat {
                expected: Some("PNG")
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("not a recognised image format"),
        "{e}"
    );
    // Without a name there is no expectation.
    let e = decode_bytes(b"hello world, plain text", &limits()).unwrap_err();
    assert!(
        matches!(e, AnalysisError::UnrecognisedFormat { expected: None }),
        "{e:?}"
    );
}

#[test]
fn truncated_images() {
    let png = good_png();
    for cut in [png.len() / 2, 60, 33] {
        let e = decode_bytes(&png[..cut], &limits()).unwrap_err();
        assert!(
            matches!(
                e,
                AnalysisError::Truncated { format: "PNG" }
                    | AnalysisError::Corrupt { format: "PNG", .. }
            ),
            "cut {cut}: {e:?}"
        );
    }
    let e = decode_bytes(&png[..png.len() / 2], &limits()).unwrap_err();
    assert!(matches!(e, AnalysisError::Truncated { .. }), "{e:?}");
    assert_eq!(e.to_string(), "truncated PNG data");
    // JPEGs cut in the header, before the scan, inside the scan and just before the end.
    let jpeg = jpeg_bytes(&realistic(160, 120, 45.0, 60.0, 1), 90);
    for cut in [10, 200, jpeg.len() / 2, jpeg.len() - 2] {
        let e = decode_bytes(&jpeg[..cut], &limits()).unwrap_err();
        assert!(
            matches!(
                e,
                AnalysisError::Truncated { format: "JPEG" }
                    | AnalysisError::Corrupt { format: "JPEG", .. }
            ),
            "cut {cut}: {e:?}"
        );
    }
    let e = decode_bytes(&jpeg[..jpeg.len() / 2], &limits()).unwrap_err();
    assert_eq!(e.to_string(), "truncated JPEG data");
    // The whole file, and the whole file with trailing bytes after the end marker, decode.
    assert!(decode_bytes(&jpeg, &limits()).is_ok());
    let mut trailer = jpeg.clone();
    trailer.extend_from_slice(b"trailing vendor data");
    assert!(decode_bytes(&trailer, &limits()).is_ok());
}

#[test]
fn corrupt_data_after_a_valid_signature() {
    let mut png = good_png();
    // Scramble the IDAT payload (keeping the header and chunk layout): CRC or zlib fails.
    let n = png.len();
    for b in &mut png[60..n - 20] {
        *b = b.wrapping_mul(31).wrapping_add(7);
    }
    let e = decode_bytes(&png, &limits()).unwrap_err();
    assert!(
        matches!(
            e,
            AnalysisError::Corrupt { format: "PNG", .. }
                | AnalysisError::Truncated { format: "PNG" }
        ),
        "{e:?}"
    );
    let mut bad = b"\x89PNG\r\n\x1a\n".to_vec();
    bad.extend_from_slice(&[0xAB; 64]);
    let e = decode_bytes(&bad, &limits()).unwrap_err();
    assert!(
        matches!(
            e,
            AnalysisError::Corrupt { format: "PNG", .. } | AnalysisError::Truncated { .. }
        ),
        "{e:?}"
    );
}

#[test]
fn one_pixel_and_thin_images_are_too_small() {
    for (w, h) in [(1u32, 1u32), (2, 2), (2, 100), (100, 2)] {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([200, 10, 10]));
        let e = decode_bytes(&png_of(&img), &limits()).unwrap_err();
        assert!(
            matches!(e, AnalysisError::TooSmall { .. }),
            "{w}x{h}: {e:?}"
        );
        assert!(e.to_string().contains("too small to analyse"));
        assert!(matches!(
            from_rgb8(&img),
            Err(AnalysisError::TooSmall { .. })
        ));
    }
    let e = from_rgb8(&image::RgbImage::new(0, 0)).unwrap_err();
    assert!(matches!(e, AnalysisError::ZeroSized { .. }), "{e:?}");
    // 3x3 is the smallest that works.
    let img = image::RgbImage::from_pixel(3, 3, image::Rgb([20, 200, 10]));
    assert!(analyse(&from_rgb8(&img).unwrap(), "t", &Params::default()).is_ok());
}

#[test]
fn huge_header_is_refused_before_allocating() {
    let bytes = png_header_only(100_000, 100_000);
    let e = decode_bytes(&bytes, &limits()).unwrap_err();
    assert!(
        matches!(
            e,
            AnalysisError::TooLarge {
                width: 100_000,
                height: 100_000,
                max_pixels: 100_000_000
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("100000x100000"));
    // farbfeld: a bare header.
    let mut ff = b"farbfeld".to_vec();
    ff.extend_from_slice(&200_000u32.to_be_bytes());
    ff.extend_from_slice(&60_000u32.to_be_bytes());
    assert!(matches!(
        decode_bytes(&ff, &limits()),
        Err(AnalysisError::TooLarge { .. })
    ));
    // The limit is the caller's: a 160x120 image over a 10,000 pixel limit.
    let small = DecodeLimits { max_pixels: 10_000 };
    assert!(matches!(
        decode_bytes(&good_png(), &small),
        Err(AnalysisError::TooLarge {
            width: 160,
            height: 120,
            ..
        })
    ));
    assert!(decode_bytes(&good_png(), &DecodeLimits { max_pixels: 19_200 }).is_ok());
}

#[test]
fn bad_parameters_are_errors_not_panics() {
    let d = from_rgb8(&realistic(64, 48, 0.0, 60.0, 2)).unwrap();
    // Out of the library's limits (sigma in [0, 1000] input pixels, working side 16 to
    // 16384): typed errors, checked once in the library.
    for s in [-1.0, f64::NAN, f64::INFINITY, 1e15] {
        let p = Params {
            sigma: Some(s),
            ..Params::default()
        };
        assert!(
            matches!(analyse(&d, "x", &p), Err(AnalysisError::InvalidParams(_))),
            "{s}"
        );
    }
    for side in [0, 3, 15, 16385] {
        let p = Params {
            working_side: Some(side),
            ..Params::default()
        };
        assert!(
            matches!(analyse(&d, "x", &p), Err(AnalysisError::InvalidParams(_))),
            "{side}"
        );
    }
    // Extreme but valid parameters work.
    for p in [
        Params {
            sigma: Some(0.0),
            ..Params::default()
        },
        Params {
            sigma: Some(500.0),
            ..Params::default()
        },
        Params {
            sigma: Some(1000.0),
            ..Params::default()
        },
        Params {
            threshold: Threshold::Fixed(255),
            ..Params::default()
        },
        Params {
            threshold: Threshold::Fixed(0),
            ..Params::default()
        },
        Params {
            working_side: Some(16),
            ..Params::default()
        },
        Params {
            working_side: None,
            ..Params::default()
        },
    ] {
        let r = analyse(&d, "x", &p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
        let a = r.analysis;
        assert!((0.0..360.0).contains(&a.direction.theta));
        assert!((-1.0..=1.0).contains(&a.direction.beta));
        assert!((0.0..=1.0).contains(&a.entropy));
    }
}

#[test]
fn random_garbage_never_panics() {
    let mut rng = Rng(99);
    let png = good_png();
    let jpeg = jpeg_bytes(&realistic(96, 64, 10.0, 50.0, 3), 80);
    let (mut decoded, mut refused) = (0, 0);
    for round in 0..150 {
        let src = if round % 2 == 0 { &png } else { &jpeg };
        let mut b = src.clone();
        let flips = 1 + (rng.unit() * 20.0) as usize;
        for _ in 0..flips {
            let i = (rng.unit() * b.len() as f64) as usize % b.len();
            b[i] = (rng.unit() * 256.0) as u8;
        }
        let cut = (rng.unit() * b.len() as f64) as usize;
        for (bytes, is_cut) in [(&b[..], false), (&b[..cut.max(1)], true)] {
            match decode_bytes(bytes, &limits()) {
                // Whatever decodes is a picture the analysis takes whole.
                Ok(d) => {
                    assert!(!is_cut, "round {round}: {cut} of {} bytes decoded", b.len());
                    decoded += 1;
                    match analyse(&d, "fuzz", &Params::default()) {
                        Ok(r) => {
                            let a = r.analysis;
                            assert!((0.0..360.0).contains(&a.direction.theta), "{round}");
                            assert!((-1.0..=1.0).contains(&a.direction.beta), "{round}");
                            assert!((0.0..=1.0).contains(&a.entropy), "{round}");
                            assert_eq!((a.width, a.height), (d.width, d.height), "{round}");
                        }
                        Err(e) => assert!(
                            matches!(e, AnalysisError::TooSmall { .. })
                                && d.width.min(d.height) < 3,
                            "round {round}: a decoded {}x{} still: {e:?}",
                            d.width,
                            d.height
                        ),
                    }
                }
                // The rest is refused as damaged data, with a cause on one line.
                Err(e) => {
                    refused += 1;
                    assert!(
                        matches!(
                            e,
                            AnalysisError::Truncated { .. }
                                | AnalysisError::Corrupt { .. }
                                | AnalysisError::UnrecognisedFormat { .. }
                                | AnalysisError::Unsupported { .. }
                                | AnalysisError::ZeroSized { .. }
                                | AnalysisError::TooSmall { .. }
                                | AnalysisError::TooLarge { .. }
                                | AnalysisError::MemoryLimit(_)
                        ),
                        "round {round}: {e:?}"
                    );
                    let message = e.to_string();
                    assert!(
                        !message.is_empty() && !message.contains('\n'),
                        "{message:?}"
                    );
                }
            }
        }
    }
    // Every cut-off file was refused (above); flipped bytes are not all fatal.
    assert_eq!(decoded + refused, 300);
    assert!(refused >= 150, "{refused} refused");
}
