//! `elum rig` end to end: every flag, every output format parsed back by an independent
//! reader (roxmltree, the gltf crate, the Khronos validator), and bad input.

use assert_cmd::Command;
use elumination::protocol::{
    self, Analysis, Colour, Cut, Direction, Hue, Lighting, Setup, StencilInfo, ThresholdMethod,
    Timing,
};
use std::path::{Path, PathBuf};

use crate::support::external::{ffmpeg, khronos_validate};
use crate::support::{elum, fixture};

fn scene2() -> String {
    fixture("scenes/spice-scene2.xml").display().to_string()
}

fn analysis(theta: f64, setup: Setup) -> Analysis {
    Analysis {
        source: "reference.png".into(),
        width: 640,
        height: 480,
        timing: None,
        direction: Direction {
            theta,
            beta: 0.6,
            confidence: 0.8,
            dominant: true,
        },
        entropy: 0.45,
        stencil: StencilInfo {
            threshold: 90,
            foreground: 0.4,
            method: ThresholdMethod::Otsu,
        },
        colour: Colour {
            average: Some([180, 140, 110]),
            chromatic: 0.5,
            hues: vec![Hue {
                degrees: 25.0,
                weight: 1.0,
            }],
        },
        setup,
        raw: None,
        light: None,
    }
}

fn write_lighting(dir: &Path, name: &str, doc: &Lighting) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, protocol::xml::to_string(doc)).unwrap();
    p
}

fn still_lighting(dir: &Path) -> PathBuf {
    write_lighting(
        dir,
        "light.xml",
        &Lighting::new(vec![analysis(
            0.0,
            Setup::ThreePoint {
                key_fill_ratio: 2.0,
            },
        )]),
    )
}

/// A decision FIS where one rule always fires: needed intensity 10, spot angle 40.
const CONSTANT_DECISION: &str = "FUNCTION_BLOCK constant
VAR_INPUT situation : REAL; point_of_view : REAL; current_intensity : REAL; camera_distance : REAL; emotion : REAL; END_VAR
VAR_OUTPUT needed_intensity : REAL; spot_angle : REAL; END_VAR
FUZZIFY situation RANGE := (0 .. 100); TERM any := (0, 1) (100, 1); END_FUZZIFY
FUZZIFY point_of_view RANGE := (0 .. 100); TERM any := (0, 1) (100, 1); END_FUZZIFY
FUZZIFY current_intensity RANGE := (0 .. 100); TERM any := (0, 1) (100, 1); END_FUZZIFY
FUZZIFY camera_distance RANGE := (0 .. 100); TERM any := (0, 1) (100, 1); END_FUZZIFY
FUZZIFY emotion RANGE := (0 .. 100); TERM any := (0, 1) (100, 1); END_FUZZIFY
DEFUZZIFY needed_intensity RANGE := (0 .. 20); TERM ten := (9, 0) (10, 1) (11, 0); METHOD : COG; DEFAULT := 0; END_DEFUZZIFY
DEFUZZIFY spot_angle RANGE := (0 .. 180); TERM forty := (39, 0) (40, 1) (41, 0); METHOD : COG; DEFAULT := 0; END_DEFUZZIFY
RULEBLOCK rules AND : MIN; ACT : MIN; ACCU : MAX;
RULE 1 : IF situation IS any AND point_of_view IS any AND current_intensity IS any AND camera_distance IS any AND emotion IS any THEN needed_intensity IS ten, spot_angle IS forty;
END_RULEBLOCK
END_FUNCTION_BLOCK
";

/// Run, expect success, return (stdout, stderr).
fn succeed(cmd: &mut Command) -> (String, String) {
    let out = cmd.assert().success().get_output().clone();
    (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn stdout_of(cmd: &mut Command) -> String {
    succeed(cmd).0
}

fn stderr_of_failure(cmd: &mut Command) -> String {
    stderr_of_exit(cmd, 1)
}

/// A command-line error (a bad flag value, an output that names an input): status 2, as in
/// every subcommand.
fn stderr_of_usage(cmd: &mut Command) -> String {
    stderr_of_exit(cmd, 2)
}

fn stderr_of_exit(cmd: &mut Command, code: i32) -> String {
    let out = cmd.assert().failure().code(code).get_output().clone();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// `<Light>` elements of the first alternative (or key), as (name, attributes).
fn lights(xml: &str) -> Vec<roxmltree::Node<'_, '_>> {
    let doc = Box::leak(Box::new(roxmltree::Document::parse(xml).unwrap()));
    let first = doc
        .descendants()
        .find(|n| n.has_tag_name("Alternative") || n.has_tag_name("Key"))
        .unwrap();
    first
        .children()
        .filter(|n| n.has_tag_name("Light"))
        .collect()
}

fn attr(n: &roxmltree::Node, name: &str) -> f64 {
    n.attribute(name).unwrap().parse().unwrap()
}

#[test]
fn no_arguments_rigs_the_default_scene_from_the_default_still() {
    let xml = stdout_of(elum().arg("rig"));
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let rig = doc.root_element();
    assert_eq!(rig.tag_name().name(), "Rig");
    assert_eq!(rig.attribute("scene"), Some("builtin:default-set"));
    assert_eq!(rig.attribute("source"), Some("builtin:default-still"));
    assert_eq!(
        rig.children()
            .filter(|n| n.has_tag_name("Alternative"))
            .count(),
        1
    );
    let ls = lights(&xml);
    assert!(ls.len() >= 2);
    for l in &ls {
        assert_eq!(l.attribute("type"), Some("spot"));
        assert_eq!(attr(l, "range"), 3.0);
        for child in ["Position", "Rotation", "Target", "Colour"] {
            assert!(l.children().any(|c| c.has_tag_name(child)), "{child}");
        }
    }
    // Our own reader agrees.
    elumination::rig::xml::read(&xml).unwrap();
}

#[test]
fn help_explains_every_flag() {
    let help = stdout_of(elum().args(["rig", "--help"]));
    for flag in [
        "--scene",
        "--lighting",
        "--from",
        "--output",
        "-o",
        "--alternatives",
        "--fis-bounce",
        "--fis-decision",
        "--report",
        "--grid-spacing",
        "--range",
        "--setup",
        "--key-fill-ratio",
        "--theta",
        "--beta",
        "--key-colour",
        "--fill-colour",
        "--back-colour",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}

#[test]
fn scene_and_lighting_files() {
    let dir = tempfile::tempdir().unwrap();
    let light = still_lighting(dir.path());
    let xml = stdout_of(
        elum()
            .args(["rig", "--scene", &scene2(), "--lighting"])
            .arg(&light),
    );
    let names: Vec<&str> = lights(&xml)
        .iter()
        .map(|l| l.attribute("name").unwrap())
        .collect();
    assert_eq!(names, ["key", "fill", "back", "additional_1"]);
    let doc = roxmltree::Document::parse(&xml).unwrap();
    assert_eq!(
        doc.root_element().attribute("scene"),
        Some(scene2().as_str())
    );
    // JSON light documents are read too.
    let json = dir.path().join("light.json");
    let lighting = protocol::xml::from_str(&std::fs::read_to_string(&light).unwrap()).unwrap();
    std::fs::write(&json, protocol::json::to_string(&lighting)).unwrap();
    let from_json = stdout_of(
        elum()
            .args(["rig", "--scene", &scene2(), "--lighting"])
            .arg(&json),
    );
    assert_eq!(lights(&from_json).len(), 4);
}

#[test]
fn output_formats_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let light = still_lighting(dir.path());
    // XML
    let out = dir.path().join("rig.xml");
    let printed = stdout_of(
        elum()
            .args(["rig", "--lighting"])
            .arg(&light)
            .arg("-o")
            .arg(&out),
    );
    assert!(printed.is_empty());
    let xml = std::fs::read_to_string(&out).unwrap();
    elumination::rig::xml::read(&xml).unwrap();
    // glTF (JSON) and GLB, read by the gltf crate.
    for ext in ["gltf", "glb"] {
        let out = dir.path().join(format!("rig.{ext}"));
        elum()
            .args(["rig", "--lighting"])
            .arg(&light)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        let bytes = std::fs::read(&out).unwrap();
        if ext == "glb" {
            assert_eq!(&bytes[..4], b"glTF");
        }
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
        let names: Vec<String> = gltf
            .nodes()
            .filter(|n| n.light().is_some())
            .filter_map(|n| n.name().map(str::to_string))
            .collect();
        for want in ["key", "fill", "back"] {
            assert!(names.iter().any(|n| n == want), "{ext}: {names:?}");
        }
        khronos_validate(&out);
    }
}

#[test]
fn unknown_output_extension_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rig.txt");
    let err = stderr_of_usage(elum().arg("rig").arg("-o").arg(&out));
    assert!(
        err.starts_with(&format!("elum: {}: ", out.display())),
        "{err}"
    );
    assert!(
        err.contains(".xml, .gltf, .glb, .usda, .usdc or .usdz"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn alternatives_are_ranked() {
    let xml = stdout_of(elum().args(["rig", "--alternatives", "3"]));
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let alts: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Alternative"))
        .collect();
    assert_eq!(alts.len(), 3);
    let ranks: Vec<&str> = alts.iter().map(|a| a.attribute("rank").unwrap()).collect();
    assert_eq!(ranks, ["1", "2", "3"]);
    let scores: Vec<f64> = alts.iter().map(|a| attr(a, "score")).collect();
    assert!(scores.windows(2).all(|w| w[0] <= w[1]), "{scores:?}");
    for bad in ["0", "101", "x"] {
        elum()
            .args(["rig", "--alternatives", bad])
            .assert()
            .failure()
            .code(2);
    }
}

#[test]
fn custom_decision_fis_grid_spacing_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let fcl = dir.path().join("constant.fcl");
    std::fs::write(&fcl, CONSTANT_DECISION).unwrap();
    let xml = stdout_of(
        elum()
            .args(["rig", "--no-fit", "--fis-decision"])
            .arg(&fcl)
            .args(["--range", "2.5", "--grid-spacing", "0.25"]),
    );
    for l in lights(&xml) {
        assert_eq!(attr(&l, "range"), 2.5);
        assert!((attr(&l, "spotAngle") - 40.0).abs() < 1e-9);
        let weight = if l.attribute("role") == Some("fill") {
            let doc = roxmltree::Document::parse(&xml).unwrap();
            let alt = doc
                .descendants()
                .find(|n| n.has_tag_name("Alternative"))
                .unwrap();
            1.0 / attr(&alt, "keyFillRatio").max(1.0)
        } else if l.attribute("role") == Some("back") {
            elumination::spice::BACK_WEIGHT
        } else {
            1.0
        };
        assert!(
            (attr(&l, "intensity") - 10.0 * weight * 2.5).abs() < 1e-9,
            "{}",
            l.attribute("name").unwrap()
        );
    }
    // The shipped bounce FCL passed explicitly gives the same rig as the built-in one.
    let bounce = dir.path().join("bounce.fcl");
    std::fs::write(&bounce, elumination::spice::bounce::FCL).unwrap();
    // (A fixed light document: the analyser's parallel sums may differ in the last bits.)
    let light = still_lighting(dir.path());
    let a = stdout_of(
        elum()
            .args(["rig", "--fis-bounce"])
            .arg(&bounce)
            .arg("--lighting")
            .arg(&light),
    );
    let b = stdout_of(elum().args(["rig", "--lighting"]).arg(&light));
    assert_eq!(a, b);
}

#[test]
fn bad_fcl_files() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.fcl");
    std::fs::write(
        &bad,
        "FUNCTION_BLOCK x\nVAR_INPUT a : REAL; END_VAR\nFUZZIFY a\n TERM t := (0, 1) (oops);\nEND_FUZZIFY\n",
    )
    .unwrap();
    for flag in ["--fis-bounce", "--fis-decision"] {
        let err = stderr_of_failure(elum().args(["rig", flag]).arg(&bad));
        assert!(
            err.starts_with(&format!("elum: {}: line ", bad.display())),
            "{err}"
        );
    }
    // A valid FCL with the wrong shape for its role.
    let bounce = dir.path().join("bounce.fcl");
    std::fs::write(&bounce, elumination::spice::bounce::FCL).unwrap();
    let err = stderr_of_failure(elum().args(["rig", "--fis-decision"]).arg(&bounce));
    assert!(err.contains("needs 5 inputs and 2 outputs"), "{err}");
    let err = stderr_of_failure(
        elum()
            .args(["rig", "--fis-bounce"])
            .arg(dir.path().join("missing.fcl")),
    );
    assert!(err.contains("missing.fcl: no such file"), "{err}");
}

#[test]
fn report_goes_to_stderr() {
    let out = elum()
        .args(["rig", "--report"])
        .assert()
        .success()
        .get_output()
        .clone();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("Spot Angle") && err.contains("key"), "{err}");
    roxmltree::Document::parse(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    // Without --report, no table.
    let quiet = elum().arg("rig").assert().success().get_output().clone();
    assert!(!String::from_utf8(quiet.stderr)
        .unwrap()
        .contains("Spot Angle"));
}

#[test]
fn from_a_still_image() {
    let dir = tempfile::tempdir().unwrap();
    // A grey ball on black, lit from the image's right.
    let img = image::RgbImage::from_fn(160, 120, |x, y| {
        let (dx, dy) = (x as f64 - 80.0, y as f64 - 60.0);
        let r = (dx * dx + dy * dy).sqrt();
        if r < 45.0 {
            let v = (128.0 + 120.0 * dx / 45.0).clamp(0.0, 255.0) as u8;
            image::Rgb([v, (v as f64 * 0.9) as u8, (v as f64 * 0.8) as u8])
        } else {
            image::Rgb([0, 0, 0])
        }
    });
    let png = dir.path().join("ball.png");
    img.save(&png).unwrap();
    let xml = stdout_of(elum().args(["rig", "--from"]).arg(&png));
    let doc = roxmltree::Document::parse(&xml).unwrap();
    assert_eq!(
        doc.root_element().attribute("source"),
        Some(png.display().to_string().as_str())
    );
    // The key sits on the camera's right of the character, as in the still; the fill on
    // the other side. So with the fit (the default: renders of the rig read like the still)
    // and with the paper's placement alone (`--no-fit`), where a side mistaken in the
    // placement is not corrected by the fit's renders.
    let scene = elumination::scene::cornell_box();
    let systems = elumination::spice::Systems {
        bounce: elumination::spice::bounce::system(),
        decision: elumination::spice::decision::system(),
    };
    let planner =
        elumination::spice::Planner::new(&scene, systems, elumination::spice::Options::default())
            .unwrap();
    let no_fit = stdout_of(elum().args(["rig", "--no-fit", "--from"]).arg(&png));
    for (how, xml) in [("fitted", &xml), ("--no-fit", &no_fit)] {
        let rig = elumination::rig::xml::read(xml).unwrap();
        let elumination::rig::RigContent::Alternatives(alternatives) = &rig.content else {
            panic!("a still gives alternatives: {xml}")
        };
        let side = |role: elumination::rig::Role| {
            let l = alternatives[0]
                .lights
                .iter()
                .find(|l| l.role == role)
                .unwrap_or_else(|| panic!("{how}: no {role:?} light in {xml}"));
            crate::support::scenes::image_offset(planner.camera(), l.target, l.position)
        };
        let (key_right, key_up) = side(elumination::rig::Role::Key);
        assert!(
            key_right > 0.1 && key_right > key_up.abs(),
            "{how}: the key is at ({key_right}, {key_up}) in the camera's (right, up)"
        );
        let (fill_right, _) = side(elumination::rig::Role::Fill);
        assert!(
            fill_right < 0.0,
            "{how}: the fill is {fill_right} to the right"
        );
    }
    // A file that is not an image.
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    let err = stderr_of_failure(elum().args(["rig", "--from"]).arg(&junk));
    assert!(
        err.starts_with(&format!("elum: {}: ", junk.display())),
        "{err}"
    );
    // --lighting and --from together is a usage error.
    elum()
        .args(["rig", "--from"])
        .arg(&png)
        .arg("--lighting")
        .arg(&png)
        .assert()
        .failure()
        .code(2);
}

#[test]
fn a_timed_track_gives_keys_and_cuts() {
    let dir = tempfile::tempdir().unwrap();
    let timed = |theta: f64, time: f64, segment: u32| {
        let mut a = analysis(
            theta,
            Setup::ThreePoint {
                key_fill_ratio: 2.0,
            },
        );
        a.timing = Some(Timing {
            time,
            delta_time: 0.5,
            frame: (time * 24.0) as u64,
            interpolated: false,
            segment,
        });
        a
    };
    let mut doc = Lighting::new(vec![
        timed(0.0, 0.0, 0),
        timed(30.0, 0.5, 0),
        timed(180.0, 1.0, 1),
    ]);
    doc.cuts.push(Cut {
        source: "clip.mp4".into(),
        time: 1.0,
        frame: 24,
    });
    let light = write_lighting(dir.path(), "track.xml", &doc);
    let xml = stdout_of(elum().args(["rig", "--lighting"]).arg(&light));
    let parsed = roxmltree::Document::parse(&xml).unwrap();
    let keys: Vec<f64> = parsed
        .descendants()
        .filter(|n| n.has_tag_name("Key"))
        .map(|k| attr(&k, "time"))
        .collect();
    assert_eq!(keys, [0.0, 0.5, 1.0]);
    let cuts: Vec<f64> = parsed
        .descendants()
        .filter(|n| n.has_tag_name("Cut"))
        .map(|k| attr(&k, "time"))
        .collect();
    assert_eq!(cuts, [1.0]);
    // An animated glTF of the track passes the validator.
    let out = dir.path().join("track.gltf");
    elum()
        .args(["rig", "--lighting"])
        .arg(&light)
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    // (The gltf crate cannot read KHR_animation_pointer channels, so read the JSON.)
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let animations = json["animations"].as_array().expect("animations");
    assert!(!animations.is_empty());
    khronos_validate(&out);
}

#[test]
fn never_overwrites_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let light = still_lighting(dir.path());
    let before = std::fs::read_to_string(&light).unwrap();
    let renamed = dir.path().join("light.XML");
    std::fs::copy(&light, &renamed).unwrap();
    let err = stderr_of_usage(
        elum()
            .args(["rig", "--lighting"])
            .arg(&renamed)
            .arg("-o")
            .arg(&renamed),
    );
    assert!(err.contains("refusing to overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(&renamed).unwrap(), before);
    // Through a different spelling of the same path.
    let sneaky = dir.path().join(".").join("light.xml");
    let err = stderr_of_usage(
        elum()
            .args(["rig", "--lighting"])
            .arg(&light)
            .arg("-o")
            .arg(&sneaky),
    );
    assert!(err.contains("refusing to overwrite"), "{err}");
    assert_eq!(std::fs::read_to_string(&light).unwrap(), before);
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_scenes_give_one_line_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scene2()).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "truncated.xml",
            "<?xml version=\"1.0\"?>\n<Scene name=\"x\" version=\"1\">\n  <Object name=\"char_a\">\n"
                .to_string(),
            "line ",
        ),
        (
            "nocamera.xml",
            good.replace("active=\"true\"", "active=\"false\""),
            "camera",
        ),
        (
            "nocharacter.xml",
            good.replace("char_boy", "supp_boy").replace("char_rabbit", "supp_rabbit"),
            "character",
        ),
        (
            "nan.xml",
            good.replace("x=\"0.053\"", "x=\"NaN\""),
            "finite",
        ),
        ("broken.gltf", "{ \"asset\": ".to_string(), ""),
    ];
    for (name, text, needle) in cases {
        let path = write(dir.path(), name, &text);
        let err = stderr_of_failure(elum().args(["rig", "--scene"]).arg(&path));
        assert!(
            err.starts_with(&format!("elum: {}: ", path.display())),
            "{name}: {err}"
        );
        assert!(err.contains(needle), "{name}: {err}");
    }
    let err = stderr_of_failure(
        elum()
            .args(["rig", "--scene"])
            .arg(dir.path().join("absent.xml")),
    );
    assert!(err.contains("absent.xml"), "{err}");
}

#[test]
fn bad_light_documents() {
    let dir = tempfile::tempdir().unwrap();
    let light = still_lighting(dir.path());
    let text = std::fs::read_to_string(&light).unwrap();
    let newer = write(
        dir.path(),
        "newer.xml",
        &text.replace("version=\"1\"", "version=\"99\""),
    );
    let err = stderr_of_failure(elum().args(["rig", "--lighting"]).arg(&newer));
    assert!(
        err.starts_with(&format!("elum: {}: ", newer.display())),
        "{err}"
    );
    assert!(err.contains("99"), "{err}");
    let broken = write(
        dir.path(),
        "broken.xml",
        "<Lighting version=\"1\">\n<Analysis",
    );
    let err = stderr_of_failure(elum().args(["rig", "--lighting"]).arg(&broken));
    assert!(err.contains("line "), "{err}");
    let empty = write_lighting(dir.path(), "empty.xml", &Lighting::new(vec![]));
    let err = stderr_of_failure(elum().args(["rig", "--lighting"]).arg(&empty));
    assert!(err.contains("no analysis"), "{err}");
    for bad in [
        ["--range", "0"],
        ["--grid-spacing", "-1"],
        ["--range", "NaN"],
    ] {
        let err = stderr_of_usage(elum().arg("rig").args(bad));
        assert!(
            err.starts_with(&format!("elum: {}: must be a finite number", bad[0])),
            "{err}"
        );
    }
}

#[test]
fn a_grid_over_the_point_budget_is_coarsened_with_a_warning() {
    // 1 cm spacing over the Cornell box would be about 48 million points.
    let (xml, err) = succeed(elum().args(["rig", "--grid-spacing", "0.01"]));
    assert!(
        err.contains("elum: warning: ") && err.contains("coarsened"),
        "{err}"
    );
    assert!(!lights(&xml).is_empty());
}

#[test]
fn a_huge_hall_only_builds_the_grid_near_the_characters() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scene2()).unwrap();
    // Stretch the room's floor and sky to a 2 km hall: no warning, same lights nearby.
    let huge = good.replace(
        "<Dimension x=\"12\" y=\"0\" z=\"11\"/>",
        "<Dimension x=\"2000\" y=\"0\" z=\"2000\"/>",
    );
    assert_ne!(huge, good);
    let path = write(dir.path(), "hall.xml", &huge);
    let (xml, err) = succeed(elum().args(["rig", "--scene"]).arg(&path));
    assert!(!err.contains("coarsened"), "{err}");
    assert_eq!(lights(&xml).len(), 4);
}

#[test]
fn from_a_clip_gives_an_animated_rig() {
    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("clip.mp4");
    // Two shots (a test pattern, then colour bars): 1 s each at 8 fps.
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=duration=1:size=160x120:rate=8",
        "-f",
        "lavfi",
        "-i",
        "smptebars=duration=1:size=160x120:rate=8",
        "-filter_complex",
        "[0:v][1:v]concat=n=2:v=1[v]",
        "-map",
        "[v]",
        "-pix_fmt",
        "yuv420p",
        "-c:v",
        "mpeg4",
        clip.to_str().unwrap(),
    ]);
    let (xml, stderr) = succeed(elum().args(["rig", "--from"]).arg(&clip));
    // The clip's analysis says how far it is (stderr is a pipe: lines, not a bar).
    assert!(
        stderr.contains(&format!(
            "elum: progress: {}: 16/16 frames (100 %), done in ",
            clip.display()
        )),
        "{stderr}"
    );
    let (_, quiet) = succeed(elum().args(["rig", "--no-progress", "--from"]).arg(&clip));
    assert!(!quiet.contains("elum: progress: "), "{quiet}");
    let parsed = roxmltree::Document::parse(&xml).unwrap();
    assert_eq!(
        parsed.root_element().attribute("source"),
        Some(clip.display().to_string().as_str())
    );
    let keys: Vec<f64> = parsed
        .descendants()
        .filter(|n| n.has_tag_name("Key"))
        .map(|k| attr(&k, "time"))
        .collect();
    assert!(keys.len() >= 8, "{keys:?}");
    assert!(keys.windows(2).all(|w| w[0] < w[1]), "{keys:?}");
    // Every key has the same light names.
    let names = |k: roxmltree::Node| -> Vec<String> {
        k.children()
            .filter(|n| n.has_tag_name("Light"))
            .map(|l| l.attribute("name").unwrap().to_string())
            .collect()
    };
    let all: Vec<Vec<String>> = parsed
        .descendants()
        .filter(|n| n.has_tag_name("Key"))
        .map(names)
        .collect();
    assert!(all.iter().all(|n| n == &all[0]));
    // A clip that is not one.
    let junk = dir.path().join("junk.mp4");
    std::fs::write(&junk, b"\x00\x00\x00\x18ftypmp42 but then nothing").unwrap();
    let err = stderr_of_failure(elum().args(["rig", "--from"]).arg(&junk));
    assert!(
        err.starts_with(&format!("elum: {}: ", junk.display())),
        "{err}"
    );
}

#[test]
fn gltf_lights_match_the_rig_xml_and_aim_at_their_targets() {
    use elumination::geometry::{Quat, Vec3};
    let dir = tempfile::tempdir().unwrap();
    let light = still_lighting(dir.path());
    let xml_path = dir.path().join("rig.xml");
    let gltf_path = dir.path().join("rig.gltf");
    for out in [&xml_path, &gltf_path] {
        succeed(
            elum()
                .args(["rig", "--scene", &scene2(), "--lighting"])
                .arg(&light)
                .arg("-o")
                .arg(out),
        );
    }
    let doc = elumination::rig::xml::read(&std::fs::read_to_string(&xml_path).unwrap()).unwrap();
    let rig = doc.best().unwrap().clone();
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&gltf_path).unwrap()).unwrap();
    let scene = gltf
        .default_scene()
        .or_else(|| gltf.scenes().next())
        .unwrap();
    // World transforms of every node (translation, rotation; the writer uses no scale).
    fn walk(node: gltf::Node, t0: Vec3, q0: Quat, out: &mut Vec<(String, Vec3, Quat, bool)>) {
        let (t, r, _) = node.transform().decomposed();
        let q = Quat {
            x: r[0] as f64,
            y: r[1] as f64,
            z: r[2] as f64,
            w: r[3] as f64,
        };
        let world_t = t0 + q0.rotate(Vec3::new(t[0] as f64, t[1] as f64, t[2] as f64));
        let world_q = q0 * q;
        if let Some(name) = node.name() {
            out.push((name.to_string(), world_t, world_q, node.light().is_some()));
        }
        for child in node.children() {
            walk(child, world_t, world_q, out);
        }
    }
    let mut nodes = Vec::new();
    for node in scene.nodes() {
        walk(node, Vec3::ZERO, Quat::IDENTITY, &mut nodes);
    }
    let mut found = 0;
    for l in &rig.lights {
        let (name, pos, q, has_light) = nodes
            .iter()
            .find(|(n, ..)| n == &l.name)
            .unwrap_or_else(|| panic!("no node named {}", l.name));
        assert!(has_light, "{name} carries a light");
        assert!(
            pos.distance(l.position) < 1e-4,
            "{name}: {pos:?} vs {:?}",
            l.position
        );
        let want = (l.target - l.position).normalized();
        let err = q.forward().dot(want).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(err < 0.5, "{name} aims {err} degrees off its target");
        found += 1;
    }
    assert_eq!(found, rig.lights.len());
}

/// The studio's tweaks on the command line: θ moves the key to the side it names (the
/// bundled scene's camera looks down -Z, so the image's right is +X, in the rig XML's
/// Unity frame too), the ratio sets fill = key ÷ ratio, colours arrive in linear RGB, the
/// setup switches; out-of-range values are usage errors naming the flag.
#[test]
fn tweaks_on_the_command_line_reach_the_rig() {
    let key = |xml: &str, name: &str| {
        let l = lights(xml);
        let n = l
            .iter()
            .find(|n| n.attribute("name") == Some(name))
            .unwrap_or_else(|| panic!("no {name} in {xml}"));
        let p = n.children().find(|c| c.has_tag_name("Position")).unwrap();
        let c = n.children().find(|c| c.has_tag_name("Colour")).unwrap();
        (
            attr(&p, "x"),
            attr(n, "illuminance"),
            [attr(&c, "r"), attr(&c, "g"), attr(&c, "b")],
        )
    };
    let right = stdout_of(elum().args(["rig", "--theta", "0", "--beta", "0.8"]));
    let left = stdout_of(elum().args(["rig", "--theta", "180", "--beta", "0.8"]));
    assert!(key(&right, "key").0 > 0.3, "{right}");
    assert!(key(&left, "key").0 < -0.3, "{left}");
    let tweaked = stdout_of(
        elum().args([
            "rig",
            "--scene",
            &crate::support::fixture("scenes/default-set/default-set-lamp.glb")
                .display()
                .to_string(),
            "--key-fill-ratio",
            "6",
            "--key-colour",
            "#FF8000",
            "--back-colour",
            "#0000ff",
        ]),
    );
    // Fitted (the default), the ratio is a goal read on the character: the fill moves
    // towards what the preview render reads, and <Fit ratio> says how near it came. The
    // tweak is never more than half undone (in stops): the key keeps sqrt(6) times the
    // fill's light (the Cornell box's flat-faced character reads harder than it is lit, so
    // the bound holds the fill here).
    let (_, k, kc) = key(&tweaked, "key");
    let (_, f, _) = key(&tweaked, "fill");
    assert!(k / f >= 6f64.sqrt() - 1e-6, "{k} / {f}");
    let doc = roxmltree::Document::parse(&tweaked).unwrap();
    let fit = doc
        .descendants()
        .find(|n| n.has_tag_name("Fit"))
        .expect("a <Fit> element");
    let ratio = attr(&fit, "ratio");
    // Within a factor of 2: the box's flat faces read the ratio across one face or two,
    // so the reading follows the fill only in part (docs/placement.md, "The fit").
    assert!(
        (0.5..=2.0).contains(&ratio),
        "the render's ratio / 6 = {ratio}"
    );
    // The paper's placement alone (--no-fit) sets fill = key ÷ ratio exactly.
    let placed = stdout_of(elum().args([
        "rig",
        "--no-fit",
        "--key-fill-ratio",
        "6",
        "--key-colour",
        "#FF8000",
        "--back-colour",
        "#0000ff",
    ]));
    assert!(!placed.contains("<Fit"), "{placed}");
    let (_, k, _) = key(&placed, "key");
    let (_, f, _) = key(&placed, "fill");
    assert!((k / f - 6.0).abs() < 1e-6, "{k} / {f}");
    assert_eq!(kc[0], 1.0);
    assert!((kc[1] - 0.215861).abs() < 1e-5, "{kc:?}");
    assert_eq!(key(&tweaked, "back").2, [0.0, 0.0, 1.0]);
    let cross = stdout_of(elum().args(["rig", "--setup", "cross-keys"]));
    assert!(cross.contains("setup=\"CrossKeys\""), "{cross}");
    for (args, says) in [
        (
            vec!["--key-fill-ratio", "50"],
            "--key-fill-ratio: 50 is not from 0.5 to 16",
        ),
        (vec!["--beta", "-3"], "--beta: -3 is not from -1 to 1"),
        (
            vec!["--setup", "cross-keys", "--key-fill-ratio", "3"],
            "--key-fill-ratio: cross keys have no key/fill ratio",
        ),
    ] {
        let err = stderr_of_usage(elum().arg("rig").args(&args));
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let out = elum()
        .args(["rig", "--key-colour", "red"])
        .assert()
        .failure()
        .code(2)
        .get_output()
        .clone();
    assert!(String::from_utf8_lossy(&out.stderr).contains("#rrggbb"));
    // A render that places no rig refuses tweaks rather than ignoring them.
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("r.xml");
    elum().args(["rig", "-o"]).arg(&rig).assert().success();
    let err = stderr_of_usage(
        elum()
            .args(["render", "--theta", "3", "--rig"])
            .arg(&rig)
            .arg("-o")
            .arg(dir.path().join("x.png")),
    );
    assert!(err.contains("places none"), "{err}");
}
