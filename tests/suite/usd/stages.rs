//! USD stages of a glTF scene (`docs/usd.md`): the Blender room in every encoding, checked
//! by Pixar's USD library against the glTF rig of the same run; a clip's track as time
//! samples.

use serde_json::Value;
use std::path::Path;

use super::inspect::{assert_valid, distance, floats, gltf_facts, inspect, GltfLight};
use crate::support::{elum, fixture};

/// The sphere radius the USD writer uses (`elumination::usd::lux::SPHERE_RADIUS`), stated
/// here on its own so that a change of the writer's convention fails the test.
const RADIUS: f64 = 0.05;

fn rig(scene: &Path, out: &Path, extra: &[&str]) {
    elum()
        .args(["rig", "--scene"])
        .arg(scene)
        .args(["--no-fit"])
        .args(extra)
        .arg("-o")
        .arg(out)
        .assert()
        .success();
}

/// The USD light of a glTF rig light: at the same place (1 cm), aimed the same way, with
/// the documented level and the same colour.
pub fn check_light(usd: &Value, g: &GltfLight, what: &str) {
    let pos = floats(&usd["position"]);
    assert!(
        distance(&pos, &g.position) < 0.01,
        "{what}: {} at {pos:?}, the glTF's at {:?}",
        g.name,
        g.position
    );
    let fwd = floats(&usd["forward"]);
    assert!(
        distance(&fwd, &g.forward) < 1e-3,
        "{what}: {} aims {fwd:?}, the glTF's {:?}",
        g.name,
        g.forward
    );
    let l = usd["intensity"].as_f64().unwrap() * 2f64.powf(usd["exposure"].as_f64().unwrap());
    match g.kind {
        "directional" => {
            assert_eq!(usd["type"], "DistantLight", "{what}");
            assert_eq!(usd["normalize"], true, "{what}");
            // Normalised: the illuminance in lux.
            assert!(
                (l - g.intensity).abs() <= 1e-5 * g.intensity,
                "{what}: {} is {l} lux, the glTF's {}",
                g.name,
                g.intensity
            );
        }
        kind => {
            assert_eq!(usd["type"], "SphereLight", "{what}");
            assert_eq!(usd["normalize"], false, "{what}");
            assert_eq!(usd["treatAsPoint"], true, "{what}");
            let r = usd["radius"].as_f64().unwrap();
            assert!((r - RADIUS).abs() < 1e-7, "{what}: radius {r}");
            // A sphere of luminance L nits and radius r: L π r² candela.
            let candela = l * std::f64::consts::PI * r * r;
            assert!(
                (candela - g.intensity).abs() <= 1e-5 * g.intensity,
                "{what}: {} is {candela} cd, the glTF's {}",
                g.name,
                g.intensity
            );
            if kind == "spot" {
                assert_eq!(usd["hasShaping"], true, "{what}");
                let cone = usd["coneAngle"].as_f64().unwrap();
                let outer = g.outer_cone.unwrap().to_degrees();
                assert!(
                    (cone - outer).abs() < 1e-3,
                    "{what}: cone {cone}° vs {outer}°"
                );
                let soft = usd["coneSoftness"].as_f64().unwrap();
                assert!((soft - 0.25).abs() < 1e-6, "{what}: softness {soft}");
            }
        }
    }
    // The colour: inputs:color × the blackbody of inputs:colorTemperature, as usd-core
    // computes it, is the glTF's colour (up to the two blackbody tables' difference).
    assert_eq!(usd["enableColorTemperature"], true, "{what}");
    let k = usd["colorTemperature"].as_f64().unwrap();
    assert!((1000.0..=10000.0).contains(&k), "{what}: {k} K");
    let c = floats(&usd["color"]);
    let b = floats(&usd["blackbody"]);
    let shown: Vec<f64> = (0..3).map(|i| c[i] * b[i]).collect();
    let peak = g.colour.iter().cloned().fold(0.0, f64::max);
    for i in 0..3 {
        assert!(
            (shown[i] - g.colour[i]).abs() <= 0.03 * peak,
            "{what}: {} shows {shown:?} ({k} K × {c:?}), the glTF's colour is {:?}",
            g.name,
            g.colour
        );
    }
}

#[test]
fn usd_room_in_every_encoding_matches_the_gltf_rig() {
    let dir = tempfile::tempdir().unwrap();
    let room = fixture("scenes/blender/room-lamp.glb");
    let glb = dir.path().join("lit.glb");
    rig(&room, &glb, &[]);
    let facts = gltf_facts(&glb);
    assert!(facts.rig.len() >= 2, "the glTF rig has lights");
    for ext in ["usda", "usdc", "usdz"] {
        let out = dir.path().join(format!("lit.{ext}"));
        rig(&room, &out, &[]);
        let bytes = std::fs::read(&out).unwrap();
        eprintln!("room-lamp as .{ext}: {} bytes", bytes.len());
        match ext {
            "usda" => assert!(bytes.starts_with(b"#usda 1.0")),
            "usdc" => assert!(bytes.starts_with(b"PXR-USDC")),
            _ => assert!(bytes.starts_with(b"PK\x03\x04")),
        }
        let report = inspect(&out);
        assert_valid(&report, ext);
        eprintln!(
            "room-lamp as .{ext}: {} validators, findings {}",
            report["validation"]["validators"], report["validation"]["findings"]
        );
        assert_eq!(report["upAxis"], "Y");
        assert_eq!(report["metersPerUnit"], 1.0);
        assert_eq!(report["defaultPrim"], "/scene");
        // Every mesh of the input, with normals and UVs.
        let meshes = report["meshes"].as_array().unwrap();
        assert_eq!(meshes.len(), facts.primitives, "{ext}: meshes {meshes:#?}");
        for name in &facts.mesh_names {
            let id: String = name
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                .collect();
            assert!(
                meshes
                    .iter()
                    .any(|m| m["path"].as_str().unwrap().contains(&format!("/{id}"))),
                "{ext}: no mesh for the glTF's {name}"
            );
        }
        for m in meshes {
            assert!(m["faces"].as_u64().unwrap() > 0, "{m}");
            assert_eq!(m["normals"], m["points"], "{m}");
            assert!(
                m["material"].as_str().unwrap().starts_with("/scene/Looks/"),
                "{m}"
            );
        }
        // The cameras.
        assert_eq!(
            report["cameras"].as_array().unwrap().len(),
            facts.cameras,
            "{ext}"
        );
        // Where they stand, and their field of view: 2 atan(verticalAperture / 2 /
        // focalLength) is glTF's yfov.
        for (at, yfov) in &facts.camera_views {
            let cam = report["cameras"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| distance(&floats(&c["position"]), at) < 0.01)
                .unwrap_or_else(|| panic!("{ext}: no camera at {at:?}"));
            let f = cam["focalLength"].as_f64().unwrap();
            let v = cam["verticalAperture"].as_f64().unwrap();
            let fov = 2.0 * (v / 2.0 / f).atan();
            assert!((fov - yfov).abs() < 1e-5, "{ext}: {fov} rad, glTF {yfov}");
        }
        // Each rig light.
        let lights = report["lights"].as_array().unwrap();
        for g in &facts.rig {
            let usd = lights
                .iter()
                .find(|l| l["path"] == format!("/elumination_rig/{}", g.name))
                .unwrap_or_else(|| panic!("{ext}: no USD light for the rig's {}", g.name));
            check_light(usd, g, ext);
        }
        let rig_lights = lights
            .iter()
            .filter(|l| l["path"].as_str().unwrap().starts_with("/elumination_rig/"))
            .count();
        assert_eq!(rig_lights, facts.rig.len(), "{ext}");
    }
    // The room's textures: beside the .usda, inside the .usdz.
    let textures: Vec<_> = std::fs::read_dir(dir.path().join("lit_textures"))
        .expect("the .usda's textures folder")
        .collect();
    assert!(!textures.is_empty());
}

#[test]
fn usd_lights_only_is_the_rig_alone() {
    let dir = tempfile::tempdir().unwrap();
    let room = fixture("scenes/blender/room-lamp.glb");
    let out = dir.path().join("rig.usda");
    rig(&room, &out, &["--lights-only"]);
    let report = inspect(&out);
    assert_valid(&report, "lights only");
    assert!(report["meshes"].as_array().unwrap().is_empty());
    assert_eq!(report["defaultPrim"], "/elumination_rig");
    assert!(!report["lights"].as_array().unwrap().is_empty());
}

#[test]
fn usd_alternatives_are_inactive_scopes() {
    let dir = tempfile::tempdir().unwrap();
    let room = fixture("scenes/blender/room-lamp.glb");
    let out = dir.path().join("rigs.usdc");
    rig(&room, &out, &["--alternatives", "3"]);
    let report = inspect(&out);
    assert_valid(&report, "alternatives");
    let prims = report["prims"].as_array().unwrap();
    let scope = |name: &str| {
        prims
            .iter()
            .find(|p| p["path"] == format!("/{name}"))
            .unwrap_or_else(|| panic!("no /{name}"))
            .clone()
    };
    assert_eq!(scope("elumination_rig")["active"], true);
    for k in [2, 3] {
        let s = scope(&format!("elumination_rig_{k}"));
        assert_eq!(s["active"], false, "{s}");
        assert_eq!(s["type"], "Scope");
    }
    // Only the best rig lights the stage.
    let lit: Vec<&Value> = report["lights"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["path"].as_str().unwrap().starts_with("/elumination_rig"))
        .collect();
    assert!(lit
        .iter()
        .all(|l| l["path"].as_str().unwrap().starts_with("/elumination_rig/")));
}

/// With `--light-size`, each rig light is a `DiskLight` of half the glTF's `areaSize`, at the
/// glTF's place and aim, whose luminance × π r² is the glTF's candela (`docs/usd.md`).
#[test]
fn usd_sized_lights_are_disk_lights_of_the_gltfs_size() {
    let dir = tempfile::tempdir().unwrap();
    let room = fixture("scenes/blender/room-lamp.glb");
    let glb = dir.path().join("soft.glb");
    rig(&room, &glb, &["--light-size", "20"]);
    let facts = gltf_facts(&glb);
    let bytes = std::fs::read(&glb).unwrap();
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    let area_size = |name: &str| {
        json["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["name"] == name && n["extras"]["areaSize"].is_number())
            .and_then(|n| n["extras"]["areaSize"].as_f64())
    };
    let out = dir.path().join("soft.usda");
    rig(&room, &out, &["--light-size", "20"]);
    let report = inspect(&out);
    assert_valid(&report, "sized lights");
    let lights = report["lights"].as_array().unwrap();
    let mut disks = 0;
    for g in facts.rig.iter().filter(|g| g.kind != "directional") {
        let size = area_size(&g.name).unwrap_or_else(|| panic!("{}: no areaSize", g.name));
        let usd = lights
            .iter()
            .find(|l| l["path"] == format!("/elumination_rig/{}", g.name))
            .unwrap_or_else(|| panic!("no USD light for the rig's {}", g.name));
        assert_eq!(usd["type"], "DiskLight", "{}", g.name);
        assert_eq!(usd["normalize"], false);
        let r = usd["radius"].as_f64().unwrap();
        assert!(
            (r - size / 2.0).abs() < 1e-6,
            "{}: radius {r}, areaSize {size}",
            g.name
        );
        let pos = floats(&usd["position"]);
        assert!(distance(&pos, &g.position) < 0.01, "{}", g.name);
        assert!(distance(&floats(&usd["forward"]), &g.forward) < 1e-3);
        let l = usd["intensity"].as_f64().unwrap() * 2f64.powf(usd["exposure"].as_f64().unwrap());
        let candela = l * std::f64::consts::PI * r * r;
        assert!(
            (candela - g.intensity).abs() <= 1e-5 * g.intensity,
            "{}: {candela} cd, the glTF's {}",
            g.name,
            g.intensity
        );
        if g.kind == "spot" {
            assert_eq!(usd["hasShaping"], true);
        }
        disks += 1;
    }
    assert!(disks >= 2, "{disks} disks");
}
