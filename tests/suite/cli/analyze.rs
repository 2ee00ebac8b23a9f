//! `elum analyze` end to end: every flag and every bad-input case of issue 2.
//! Inputs are real image files the tests write with the image crate (or by hand, for the
//! broken ones); outputs are parsed back with independent readers (roxmltree, serde_json).

use crate::support::images::{light_dir, png_header_only, sphere_display};
use crate::support::{angle_error, elum};
use image::{Rgb, RgbImage};
use std::path::{Path, PathBuf};
use tempfile::TempDir;

/// A diffuse sphere on black lit from the upper left (theta = 135 degrees, 0.6 rad off the
/// view axis), shaded `30 + 215 cos` on the display scale, warm.
fn sphere(w: u32, h: u32) -> RgbImage {
    let light = light_dir(135.0, 0.6f64.to_degrees());
    let pixels = sphere_display(w, h, light, 0.8, |cosine| match cosine {
        Some(s) => {
            let v = (30.0 + 215.0 * s).floor();
            [v, (v * 0.8).floor(), (v * 0.6).floor()]
        }
        None => [0.0; 3],
    });
    RgbImage::from_raw(w, h, pixels).expect("buffer size")
}

fn write_sphere(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    sphere(160, 120).save(&p).unwrap();
    p
}

/// Runs `elum analyze ARGS`, expects success and returns standard output.
fn analyze_ok<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = elum().arg("analyze").args(args).assert().success();
    stdout_xml(&out.get_output().stdout)
}

fn stdout_xml(out: &[u8]) -> String {
    String::from_utf8(out.to_vec()).unwrap()
}

fn analyses(xml: &str) -> Vec<(String, f64)> {
    let doc = roxmltree::Document::parse(xml).expect("well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "Lighting");
    assert_eq!(doc.root_element().attribute("version"), Some("1"));
    doc.descendants()
        .filter(|n| n.has_tag_name("Analysis"))
        .map(|a| {
            let theta = a
                .children()
                .find(|c| c.has_tag_name("Direction"))
                .and_then(|d| d.attribute("theta"))
                .and_then(|t| t.parse().ok())
                .expect("Direction theta");
            (a.attribute("source").unwrap().to_string(), theta)
        })
        .collect()
}

#[test]
fn no_arguments_analyses_the_bundled_still() {
    let out = elum()
        .arg("analyze")
        .assert()
        .success()
        .get_output()
        .clone();
    let xml = stdout_xml(&out.stdout);
    assert!(xml.starts_with("<?xml"));
    let a = analyses(&xml);
    assert_eq!(a.len(), 1);
    assert_eq!(a[0].0, "builtin:default-still");
    // The reference document reads back with the library's own reader too.
    let doc = elumination::protocol::xml::from_str(&xml).unwrap();
    assert!(doc.analyses[0].width > 0);
}

#[test]
fn a_lit_sphere_gives_its_azimuth() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "sphere.png");
    let a = analyses(&analyze_ok([&p]));
    assert!(angle_error(a[0].1, 135.0) < 10.0, "theta {}", a[0].1);
}

#[test]
fn json_has_the_same_content() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png");
    let xml = analyze_ok([&p]);
    let json = analyze_ok([p.as_os_str(), "--format".as_ref(), "json".as_ref()]);
    let from_xml = elumination::protocol::xml::from_str(&xml).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["version"], 1);
    let from_json = elumination::protocol::json::from_str(&json).unwrap();
    // XML rounds numbers to six decimals: compare the analyses through the XML writer.
    assert_eq!(
        elumination::protocol::xml::to_string(&from_json),
        elumination::protocol::xml::to_string(&from_xml)
    );
}

#[test]
fn batch_keeps_order_and_goes_on_past_bad_files() {
    let dir = TempDir::new().unwrap();
    let a = write_sphere(dir.path(), "a.png");
    let bad = dir.path().join("bad.png");
    std::fs::write(&bad, "this is not a picture\n").unwrap();
    let b = write_sphere(dir.path(), "b.jpg");
    let c = dir.path().join("c.bmp");
    sphere(90, 90).save(&c).unwrap();
    let out = elum()
        .arg("analyze")
        .args([&a, &bad, &b, &c])
        .assert()
        .code(1)
        .get_output()
        .clone();
    let got = analyses(&stdout_xml(&out.stdout));
    let names: Vec<_> = got.iter().map(|(s, _)| s.clone()).collect();
    assert_eq!(
        names,
        vec![
            a.display().to_string(),
            b.display().to_string(),
            c.display().to_string()
        ]
    );
    let err = String::from_utf8(out.stderr).unwrap();
    // Stderr is not a terminal: the batch's progress comes as lines, at every tenth.
    let progress: Vec<_> = err
        .lines()
        .filter_map(|l| l.strip_prefix("elum: progress: analysing: "))
        .collect();
    assert_eq!(progress.len(), 4, "{err}");
    assert!(
        progress[3].starts_with("4/4 inputs (100 %), done in "),
        "{err}"
    );
    let lines: Vec<_> = err
        .lines()
        .filter(|l| !l.contains("warning") && !l.starts_with("elum: progress: "))
        .collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with(&format!("elum: {}: ", bad.display())),
        "{err}"
    );
}

/// Runs `elum analyze FILE`, expects exit status 1 (an input failed) and one error line
/// naming FILE and containing `cause`.
fn expect_error(path: &Path, extra: &[&str], cause: &str) {
    assert!(!cause.is_empty(), "an empty cause matches any message");
    let out = elum()
        .arg("analyze")
        .args(extra)
        .arg(path)
        .assert()
        .code(1)
        .get_output()
        .clone();
    assert!(
        out.stdout.is_empty(),
        "nothing is written when nothing was analysed"
    );
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(
        err.starts_with(&format!("elum: {}: ", path.display())),
        "{err}"
    );
    assert!(
        err.to_lowercase().contains(&cause.to_lowercase()),
        "expected '{cause}' in: {err}"
    );
}

#[test]
fn bad_inputs_get_one_clear_line() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();

    expect_error(&d.join("missing.png"), &[], "no such file");
    expect_error(d, &[], "directory");

    let empty = d.join("empty.jpg");
    std::fs::write(&empty, b"").unwrap();
    expect_error(&empty, &[], "empty");

    let text = d.join("notes.png");
    std::fs::write(&text, "hello, I am text\n").unwrap();
    expect_error(
        &text,
        &[],
        "not a recognised image format (the name says PNG, the content is not)",
    );

    let good = write_sphere(d, "good.png");
    let bytes = std::fs::read(&good).unwrap();
    let truncated = d.join("truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    expect_error(&truncated, &[], "truncated PNG data");

    let jpeg = write_sphere(d, "good.jpg");
    let jbytes = std::fs::read(&jpeg).unwrap();
    let tjpeg = d.join("truncated.jpg");
    std::fs::write(&tjpeg, &jbytes[..jbytes.len() / 3]).unwrap();
    expect_error(&tjpeg, &[], "truncated JPEG data");

    let huge = d.join("huge.png");
    std::fs::write(&huge, png_header_only(100_000, 100_000)).unwrap();
    expect_error(&huge, &[], "100000");

    let tiny = d.join("tiny.png");
    RgbImage::from_pixel(1, 1, Rgb([200, 10, 10]))
        .save(&tiny)
        .unwrap();
    expect_error(&tiny, &[], "small");

    let zero = d.join("zero.bmp");
    // A BMP header with width 0.
    let mut bmp = Vec::new();
    bmp.extend_from_slice(b"BM");
    bmp.extend_from_slice(&54u32.to_le_bytes());
    bmp.extend_from_slice(&[0, 0, 0, 0]);
    bmp.extend_from_slice(&54u32.to_le_bytes());
    bmp.extend_from_slice(&40u32.to_le_bytes());
    bmp.extend_from_slice(&0i32.to_le_bytes());
    bmp.extend_from_slice(&10i32.to_le_bytes());
    bmp.extend_from_slice(&1u16.to_le_bytes());
    bmp.extend_from_slice(&24u16.to_le_bytes());
    bmp.extend_from_slice(&[0u8; 24]);
    std::fs::write(&zero, bmp).unwrap();
    expect_error(&zero, &[], "image has zero width or height (0x10)");
}

#[test]
fn max_pixels_is_a_limit_the_user_sets() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png"); // 160 x 120 = 19,200 pixels
    expect_error(&p, &["--max-pixels", "10000"], "10000");
    elum()
        .args(["analyze", "--max-pixels", "20000"])
        .arg(&p)
        .assert()
        .success();
}

#[test]
fn flat_images_have_a_defined_result() {
    let dir = TempDir::new().unwrap();
    for (name, v) in [("black.png", 0u8), ("white.png", 255u8)] {
        let p = dir.path().join(name);
        RgbImage::from_pixel(64, 48, Rgb([v, v, v]))
            .save(&p)
            .unwrap();
        let out = elum()
            .arg("analyze")
            .arg(&p)
            .assert()
            .success()
            .get_output()
            .clone();
        let xml = stdout_xml(&out.stdout);
        let doc = elumination::protocol::xml::from_str(&xml).unwrap();
        let a = &doc.analyses[0];
        assert!(!a.direction.dominant, "{name}: no dominant direction");
        assert_eq!(a.entropy, 0.0, "{name}");
        assert_eq!(a.colour.average, None, "{name}: grey has no average colour");
        assert!(xml.contains("average=\"none\""));
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains("warning"), "{name}: the user is told: {err}");
    }
}

#[test]
fn output_file_and_never_an_input() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png");
    let before = std::fs::read(&p).unwrap();
    // -o naming the input is refused and the input is untouched.
    let out = elum()
        .arg("analyze")
        .arg(&p)
        .arg("-o")
        .arg(&p)
        .assert()
        .code(2)
        .get_output()
        .clone();
    assert!(String::from_utf8(out.stderr).unwrap().contains("input"));
    assert_eq!(std::fs::read(&p).unwrap(), before);
    // The same through another spelling of the path.
    let other = dir.path().join(".").join("s.png");
    elum()
        .arg("analyze")
        .arg(&p)
        .arg("-o")
        .arg(&other)
        .assert()
        .code(2);
    assert_eq!(std::fs::read(&p).unwrap(), before);

    let xml_out = dir.path().join("lighting.xml");
    elum()
        .arg("analyze")
        .arg(&p)
        .arg("-o")
        .arg(&xml_out)
        .assert()
        .success()
        .stdout("");
    let written = std::fs::read_to_string(&xml_out).unwrap();
    assert_eq!(analyses(&written).len(), 1);

    // A run that analyses nothing leaves the earlier output as it was.
    let bad = dir.path().join("bad.png");
    std::fs::write(&bad, "x").unwrap();
    elum()
        .arg("analyze")
        .arg(&bad)
        .arg("-o")
        .arg(&xml_out)
        .assert()
        .code(1);
    assert_eq!(std::fs::read_to_string(&xml_out).unwrap(), written);
}

#[test]
fn threshold_and_sigma_flags() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png");
    let out = elum()
        .args(["analyze", "--threshold", "40"])
        .arg(&p)
        .assert()
        .success()
        .get_output()
        .clone();
    let doc = elumination::protocol::xml::from_str(&stdout_xml(&out.stdout)).unwrap();
    assert_eq!(doc.analyses[0].stencil.threshold, 40);
    assert_eq!(
        doc.analyses[0].stencil.method,
        elumination::protocol::ThresholdMethod::Fixed
    );
    let auto = elum()
        .args(["analyze", "--threshold", "auto"])
        .arg(&p)
        .assert()
        .success();
    let doc = elumination::protocol::xml::from_str(&stdout_xml(&auto.get_output().stdout)).unwrap();
    assert_eq!(
        doc.analyses[0].stencil.method,
        elumination::protocol::ThresholdMethod::Otsu
    );
    // The sphere is lit on black: Otsu's level lies between the background and the lit side.
    assert!(doc.analyses[0].stencil.threshold < 120);

    for bad in ["256", "-1", "bright"] {
        elum()
            .args(["analyze", "--threshold", bad])
            .arg(&p)
            .assert()
            .code(2);
    }
    // --sigma reaches the analysis: on noise the blur narrows the Y histogram, so the
    // entropy falls as sigma grows (0 turns the blur off: the library's rule,
    // docs/analysis.md), and each run is the library's analysis at that sigma.
    let noisy = dir.path().join("noise.png");
    let mut rng = crate::support::Rng(7);
    RgbImage::from_fn(96, 96, |_, _| {
        let b = rng.bytes(3);
        Rgb([b[0], b[1], b[2]])
    })
    .save(&noisy)
    .unwrap();
    let decoded =
        elumination::analysis::decode_file(&noisy, &elumination::analysis::DecodeLimits::default())
            .unwrap();
    let entropy_at = |sigma: &str| {
        let out = elum()
            .args(["analyze", "--sigma", sigma])
            .arg(&noisy)
            .assert()
            .success();
        let doc =
            elumination::protocol::xml::from_str(&stdout_xml(&out.get_output().stdout)).unwrap();
        let params = elumination::analysis::Params {
            sigma: Some(sigma.parse().unwrap()),
            ..Default::default()
        };
        let library = elumination::analysis::analyse(&decoded, "x", &params)
            .unwrap()
            .analysis
            .entropy;
        let cli = doc.analyses[0].entropy;
        assert!(
            (cli - library).abs() < 1e-6,
            "--sigma {sigma}: {cli} vs {library}"
        );
        cli
    };
    let entropies: Vec<f64> = ["0", "1", "2.5", "8"]
        .iter()
        .map(|s| entropy_at(s))
        .collect();
    assert!(
        entropies.windows(2).all(|w| w[1] < w[0] - 0.02),
        "entropy at sigma 0, 1, 2.5, 8: {entropies:?}"
    );
    for bad in ["-3", "nan", "x", "1001"] {
        elum()
            .args(["analyze", "--sigma", bad])
            .arg(&p)
            .assert()
            .code(2)
            .stderr(predicates::str::contains("sigma"));
    }
}

#[test]
fn working_side_flag() {
    let dir = TempDir::new().unwrap();
    let p = dir.path().join("big.png");
    sphere(640, 480).save(&p).unwrap();
    let theta = |args: &[&str]| {
        let xml = analyze_ok(args.iter().copied().chain([p.to_str().unwrap()]));
        analyses(&xml)[0].1
    };
    let default = theta(&[]);
    // Reduced to 64 px or kept at 640 (larger than the image: never enlarged), the lit side
    // is found alike, but not with the same digits: the flag reaches the analysis.
    for side in ["64", "4096"] {
        let t = theta(&["--working-side", side]);
        assert!(angle_error(t, default) < 3.0, "{side}: {t} vs {default}");
        assert_ne!(t, default, "--working-side {side} changed nothing");
    }
    for bad in ["0", "8", "20000", "-5", "wide"] {
        elum()
            .arg("analyze")
            .arg(format!("--working-side={bad}"))
            .arg(&p)
            .assert()
            .code(2)
            .stderr(predicates::str::contains("working-side"));
    }
}

#[test]
fn stencil_preview_is_written_at_input_size() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png");
    let preview = dir.path().join("stencil.png");
    elum()
        .arg("analyze")
        .arg(&p)
        .arg("--stencil")
        .arg(&preview)
        .assert()
        .success();
    let img = image::open(&preview).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));

    // Several inputs need a directory.
    let q = write_sphere(dir.path(), "t.png");
    elum()
        .arg("analyze")
        .args([&p, &q])
        .arg("--stencil")
        .arg(&preview)
        .assert()
        .code(2);
    let out_dir = dir.path().join("previews");
    std::fs::create_dir(&out_dir).unwrap();
    elum()
        .arg("analyze")
        .args([&p, &q])
        .arg("--stencil")
        .arg(&out_dir)
        .assert()
        .success();
    assert!(out_dir.join("s.stencil.png").is_file());
    assert!(out_dir.join("t.stencil.png").is_file());

    // A preview never replaces an input: refused, and the input's bytes are untouched.
    let before = std::fs::read(&p).unwrap();
    elum()
        .arg("analyze")
        .arg(&p)
        .arg("--stencil")
        .arg(&p)
        .assert()
        .code(2);
    assert!(
        std::fs::read(&p).unwrap() == before,
        "the input was overwritten"
    );
}

#[test]
fn standard_input() {
    let dir = TempDir::new().unwrap();
    let p = write_sphere(dir.path(), "s.png");
    let out = elum()
        .args(["analyze", "-"])
        .write_stdin(std::fs::read(&p).unwrap())
        .assert()
        .success()
        .get_output()
        .clone();
    let a = analyses(&stdout_xml(&out.stdout));
    assert_eq!(a[0].0, "-");
    assert!(angle_error(a[0].1, 135.0) < 10.0);
}

#[test]
fn help_explains_every_flag() {
    let out = elum()
        .args(["analyze", "--help"])
        .assert()
        .success()
        .get_output()
        .clone();
    let help = String::from_utf8(out.stdout).unwrap();
    for flag in [
        "--output",
        "--format",
        "--threshold",
        "--sigma",
        "--working-side",
        "--stencil",
        "--max-pixels",
        "--quiet",
        "Examples",
        "Exit status",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}
