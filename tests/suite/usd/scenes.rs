//! USD in: a USD scene lit with a light layer over it (the round trip), USD scenes in the
//! crate format and as a package, a clip's track as time samples, and malformed USD files.

use elumination::protocol::{self, Cut, Lighting, Setup};
use elumination::rig::RigContent;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

use super::inspect::{assert_valid, distance, floats, inspect};
use crate::support::elum;
use crate::support::external::output;
use crate::support::scenes::{analysis, three_point, timed};

/// A small USD scene written by hand the way a DCC would: Z up, centimetres, a character
/// (`char_hero`, a box 40 cm wide, 180 cm tall), a floor, a camera and a lamp, each with
/// its own transform ops.
const SHOT: &str = r#"#usda 1.0
(
    defaultPrim = "set"
    metersPerUnit = 0.01
    upAxis = "Z"
)

def Xform "set" (
    kind = "assembly"
)
{
    def Xform "char_hero"
    {
        double3 xformOp:translate = (50, -20, 0)
        float xformOp:rotateZ = 30
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateZ"]

        def Mesh "body"
        {
            float3[] extent = [(-20, -15, 0), (20, 15, 180)]
            int[] faceVertexCounts = [4, 4]
            int[] faceVertexIndices = [0, 1, 2, 3, 4, 5, 6, 7]
            point3f[] points = [(-20, -15, 0), (20, -15, 0), (20, 15, 0), (-20, 15, 0), (-20, -15, 180), (20, -15, 180), (20, 15, 180), (-20, 15, 180)]
            uniform token subdivisionScheme = "none"
        }
    }

    def Mesh "supp_floor"
    {
        float3[] extent = [(-300, -300, 0), (300, 300, 0)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-300, -300, 0), (300, -300, 0), (300, 300, 0), (-300, 300, 0)]
        uniform token subdivisionScheme = "none"
    }

    def Camera "cam_main"
    {
        float focalLength = 35
        float horizontalAperture = 36
        float verticalAperture = 24
        float2 clippingRange = (1, 100000)
        double3 xformOp:translate = (0, -500, 160)
        float3 xformOp:rotateXYZ = (90, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
    }

    def SphereLight "lgt_lamp"
    {
        float inputs:intensity = 3000
        float inputs:radius = 5
        double3 xformOp:translate = (-150, 100, 220)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// usd-core re-encodes `from` as `to` (`.usdc`, or a `.usdz` package).
fn reencode(from: &Path, to: &Path) {
    let script = "from pxr import Usd, UsdUtils\nimport sys\nf, t = sys.argv[1], sys.argv[2]\n\
         ok = UsdUtils.CreateNewUsdzPackage(f, t) if t.endswith('.usdz') else Usd.Stage.Open(f).Export(t)\n\
         sys.exit(0 if ok else 1)\n";
    let out = output(
        Command::new("python3")
            .args(["-c", script])
            .arg(from)
            .arg(to),
    );
    assert!(
        out.status.success(),
        "usd-core could not write {}: {}",
        to.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every attribute of every prim in `report`, by path (what "unchanged" compares).
fn prims(report: &Value) -> Vec<(String, Value)> {
    report["prims"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["path"].as_str().unwrap().to_string(), p.clone()))
        .collect()
}

#[test]
fn usd_scene_in_light_layer_out_user_prims_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let shot = write(dir.path(), "shot.usda", SHOT);
    let user = inspect(&shot);
    let usdc = dir.path().join("shot.usdc");
    reencode(&shot, &usdc);
    let usdz = dir.path().join("shot.usdz");
    reencode(&shot, &usdz);
    let mut positions: Vec<Vec<f64>> = Vec::new();
    for (scene, out_name) in [
        (&shot, "lights.usda"),
        (&usdc, "lights-c.usdc"),
        (&usdz, "lights-z.usda"),
    ] {
        let out = dir.path().join(out_name);
        let before = std::fs::read(scene).unwrap();
        elum()
            .args(["rig", "--scene"])
            .arg(scene)
            .args(["--no-fit", "-o"])
            .arg(&out)
            .assert()
            .success();
        // The user's file is neither copied nor changed.
        assert_eq!(std::fs::read(scene).unwrap(), before);
        let report = inspect(&out);
        assert_valid(&report, out_name);
        let name = scene.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(
            report["subLayers"],
            serde_json::json!([format!("./{name}")]),
            "{out_name}"
        );
        assert_eq!(report["defaultPrim"], "/set");
        // The composed stage has the user's prims, every attribute as it was.
        let composed = prims(&report);
        for (path, prim) in prims(&user) {
            let got = composed
                .iter()
                .find(|(p, _)| *p == path)
                .unwrap_or_else(|| panic!("{out_name}: the user's {path} is gone"));
            assert_eq!(&got.1, &prim, "{out_name}: {path} changed");
        }
        // The layer adds only the rig.
        for (path, _) in &composed {
            assert!(
                path.starts_with("/set") || path.starts_with("/elumination_rig"),
                "{out_name}: {path}"
            );
        }
        // The rig lights the character the reader found: in metres, Y up, the hero
        // standing at (0.5, 0, 0.2) (Z up, cm: (50, -20, 0)), 1.8 m tall.
        let lights = report["lights"].as_array().unwrap();
        let rig: Vec<&Value> = lights
            .iter()
            .filter(|l| l["path"].as_str().unwrap().starts_with("/elumination_rig/"))
            .collect();
        assert!(rig.len() >= 2, "{out_name}: {rig:#?}");
        // The rig's prims carry their target; it is on the hero, in the layer's frame.
        let layer_text = if out_name.ends_with(".usda") {
            std::fs::read_to_string(&out).unwrap()
        } else {
            String::new()
        };
        if !layer_text.is_empty() {
            assert!(layer_text.contains("subLayers = [@./"), "{layer_text}");
            assert!(
                !layer_text.contains("supp_floor"),
                "the layer copies nothing"
            );
        }
        positions.push(floats(&rig[0]["position"]));
    }
    // A light layer is not a package: it refers to the user's file outside it.
    let refused = elum()
        .args(["rig", "--no-fit", "--scene"])
        .arg(&shot)
        .arg("-o")
        .arg(dir.path().join("lights.usdz"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains(".usda or .usdc"), "{err}");
    assert!(!dir.path().join("lights.usdz").exists());
    // The three encodings of one scene give one rig.
    for p in &positions[1..] {
        assert!(distance(p, &positions[0]) < 1e-3, "{positions:?}");
    }
}

#[test]
fn usd_scene_reads_units_axes_and_names() {
    let dir = tempfile::tempdir().unwrap();
    let shot = write(dir.path(), "shot.usda", SHOT);
    let out = dir.path().join("rig.xml");
    elum()
        .args(["rig", "--scene"])
        .arg(&shot)
        .args(["--no-fit", "-o"])
        .arg(&out)
        .assert()
        .success();
    let doc = elumination::read_rig(&out).unwrap();
    let rig = doc.best().unwrap();
    // The targets are on the hero: internal frame (Y up, metres), the hero's box spans
    // x 0.5 ± 0.25, z 0.2 ± 0.25 (rotated 30°), y 0 to 1.8.
    for l in &rig.lights {
        let t = l.target;
        assert!(
            (t.x - 0.5).abs() < 0.3 && (t.z - 0.2).abs() < 0.3 && (0.0..=1.8).contains(&t.y),
            "{}: target {t:?}",
            l.name
        );
    }
    // The scene's own lamp is read (a SphereLight of radius 5 cm... in cm: 0.05 m).
    let scene = elumination::load_scene(Some(&shot)).unwrap();
    assert_eq!(scene.scene.lights.len(), 1);
    let lamp = &scene.scene.lights[0];
    assert_eq!(lamp.name, "lgt_lamp");
    assert!(
        distance(&lamp.position.to_array(), &[-1.5, 2.2, -1.0]) < 1e-6,
        "{:?}",
        lamp.position
    );
    let cam = scene.scene.active_camera().unwrap();
    assert_eq!(cam.name, "cam_main");
    assert!(
        distance(&cam.position.to_array(), &[0.0, 1.6, 5.0]) < 1e-6,
        "{:?}",
        cam.position
    );
    // yfov = 2 atan(12 / 35), in degrees (the scene's convention).
    assert!(
        (cam.yfov - 2.0 * (12.0f64 / 35.0).atan().to_degrees()).abs() < 1e-4,
        "{}",
        cam.yfov
    );
    assert!(scene.scene.bodies.iter().any(|b| b.name == "char_hero"));
    assert!(scene.scene.bodies.iter().any(|b| b.name == "supp_floor"));
}

#[test]
fn usd_malformed_files_give_one_line_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [
        (
            "broken.usda",
            &b"#usda 1.0\ndef Xform \"a\" {\n  double3 xformOp:translate = (1, 2\n"[..],
        ),
        ("junk.usdc", &b"PXR-USDC not really a crate file"[..]),
        ("junk.usdz", &b"PK\x03\x04 not a zip"[..]),
        ("empty.usda", &b""[..]),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let out = elum().args(["rig", "--scene"]).arg(&path).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with(&format!("elum: {}: ", path.display())),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    // A stage with no character is refused as a scene, naming the file.
    let path = write(
        dir.path(),
        "nobody.usda",
        "#usda 1.0\n(\n    upAxis = \"Y\"\n)\ndef Camera \"cam\"\n{\n}\n",
    );
    let out = elum().args(["rig", "--scene"]).arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with(&format!("elum: {}: ", path.display())),
        "{err}"
    );
    assert!(err.contains("character"), "{err}");
}

#[test]
fn usd_a_track_is_time_samples_with_cuts_held() {
    let dir = tempfile::tempdir().unwrap();
    let setup = three_point(2.0);
    let mut doc = Lighting::new(vec![
        timed(analysis(10.0, 0.3, setup), 0.0, 0.4, 0),
        timed(analysis(40.0, 0.5, setup), 0.4, 0.4, 0),
        timed(analysis(170.0, -0.4, setup), 0.8, 0.4, 1),
        timed(analysis(150.0, -0.2, setup), 1.2, 0.4, 1),
    ]);
    doc.cuts.push(Cut {
        source: "clip.mp4".into(),
        time: 0.8,
        frame: 20,
    });
    let light = dir.path().join("track.xml");
    std::fs::write(&light, protocol::xml::to_string(&doc)).unwrap();
    // The track's rig as USDA and as rig XML (read back), from the same flags.
    let rig_track = |name: &str, flags: &[&str]| {
        let usda = dir.path().join(format!("{name}.usda"));
        let xml = dir.path().join(format!("{name}-rig.xml"));
        for out in [&usda, &xml] {
            elum()
                .args(["rig", "--no-fit"])
                .args(flags)
                .arg("--lighting")
                .arg(&light)
                .arg("-o")
                .arg(out)
                .assert()
                .success();
        }
        let RigContent::Track(track) = elumination::read_rig(&xml).unwrap().content else {
            panic!("a track")
        };
        (usda, track)
    };
    let (usda, track) = rig_track("track", &[]);
    let track = &track;
    let report = inspect(&usda);
    assert_valid(&report, "track");
    // Keys at 0, 0.4, 0.8 and 1.2 s fall on whole frames at 25 fps.
    assert_eq!(report["timeCodesPerSecond"], 25.0);
    assert_eq!(report["startTimeCode"], 0.0);
    assert_eq!(report["endTimeCode"], 30.0);
    let lights = report["lights"].as_array().unwrap();
    let key = lights
        .iter()
        .find(|l| l["path"] == "/elumination_rig/key")
        .expect("the key light");
    let samples = key["samples"]["xformOp:translate"].as_array().unwrap();
    let times: Vec<f64> = samples.iter().map(|s| s[0].as_f64().unwrap()).collect();
    // One sample per key, and the outgoing key held 1 ms (0.025 time codes) before the cut.
    let want = [0.0, 10.0, 20.0 - 0.025, 20.0, 30.0];
    assert_eq!(times.len(), want.len(), "{times:?}");
    for (t, w) in times.iter().zip(want) {
        assert!((t - w).abs() < 1e-9, "{times:?}");
    }
    let at = |i: usize| floats(&samples[i][1]);
    let key_pos = |k: usize| {
        track.keys[k]
            .1
            .lights
            .iter()
            .find(|l| l.name == "key")
            .unwrap()
            .position
            .to_array()
    };
    assert!(distance(&at(0), &key_pos(0)) < 0.01);
    assert!(distance(&at(1), &key_pos(1)) < 0.01);
    // Held: the sample just before the cut is key 1's, the one at the cut key 2's.
    assert_eq!(at(2), at(1));
    assert!(distance(&at(3), &key_pos(2)) < 0.01);
    assert!(distance(&at(4), &key_pos(3)) < 0.01);
    assert!(
        distance(&at(2), &at(3)) > 0.05,
        "the cut moves the key: {:?} {:?}",
        at(2),
        at(3)
    );
    // The level is time-sampled too, in the documented units.
    let intensity = key["samples"]["inputs:intensity"].as_array().unwrap();
    assert_eq!(intensity.len(), want.len());
    assert_eq!(key["type"], "SphereLight");
    // Sized lights (`--light-size`): the key is a DiskLight whose radius is sampled with its
    // level, each sample half the rig XML's size at that key, and each level the key's
    // candela over the disk's area.
    let (soft_usda, soft_track) = rig_track("soft", &["--light-size", "15"]);
    let report = inspect(&soft_usda);
    assert_valid(&report, "sized track");
    let lights = report["lights"].as_array().unwrap();
    let key = lights
        .iter()
        .find(|l| l["path"] == "/elumination_rig/key")
        .expect("the key light");
    assert_eq!(key["type"], "DiskLight");
    let radius = key["samples"]["inputs:radius"].as_array().unwrap();
    let level = key["samples"]["inputs:intensity"].as_array().unwrap();
    assert_eq!(radius.len(), want.len());
    for (i, k) in [0usize, 1, 1, 2, 3].iter().enumerate() {
        let l = soft_track.keys[*k]
            .1
            .lights
            .iter()
            .find(|l| l.name == "key")
            .unwrap();
        let r = radius[i][1].as_f64().unwrap();
        assert!(
            (r - l.size / 2.0).abs() < 1e-5,
            "key {k}: radius {r}, size {}",
            l.size
        );
        let candela = level[i][1].as_f64().unwrap() * std::f64::consts::PI * r * r;
        let want_cd = elumination::rig::gltf::rig_light_intensity(l);
        assert!(
            (candela - want_cd).abs() <= 1e-5 * want_cd,
            "key {k}: {candela} cd vs {want_cd}"
        );
    }
    let _ = Setup::CrossKeys;
}
