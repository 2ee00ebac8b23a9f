//! glTF 2.0 scenes: the studio fixture (generated from studio.xml, validated), hand-built
//! files exercising every reader rule, external buffers, GLB, and malformed input.

use elumination::geometry::{Quat, Vec3};
use elumination::scene::{self, LightKind, ObjectKind, SceneError};
use serde_json::{json, Value};
use std::path::Path;

use crate::support::external::khronos_validate;
use crate::support::fixture;

fn same_rotation(a: Quat, b: Quat, tol: f64) -> bool {
    [Vec3::X, Vec3::Y, Vec3::Z]
        .iter()
        .all(|&v| a.rotate(v).distance(b.rotate(v)) < tol)
}

#[test]
fn studio_fixture_is_up_to_date_and_valid() {
    let source = scene::load(&fixture("scenes/studio.xml")).unwrap();
    let generated =
        elumination::rig::gltf::scene_to_gltf(&source, "fixtures/scenes/studio.xml").unwrap();
    let path = fixture("scenes/studio.gltf");
    if std::env::var_os("ELUM_REGENERATE").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "fixtures/scenes/studio.gltf is stale: run `ELUM_REGENERATE=1 cargo test --test suite scene::gltf`"
    );
    khronos_validate(&path);
}

#[test]
fn studio_gltf_reads_as_the_same_scene_as_studio_xml() {
    let x = scene::load(&fixture("scenes/studio.xml")).unwrap();
    let g = scene::load(&fixture("scenes/studio.gltf")).unwrap();
    assert_eq!(g.name, "studio");
    assert_eq!(x.bodies.len(), g.bodies.len());
    for (a, b) in x.bodies.iter().zip(&g.bodies) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.kind, b.kind);
        assert_eq!(a.surface, b.surface);
        assert_eq!(a.emotion, b.emotion);
        assert!(a.position.distance(b.position) < 1e-5, "{}", a.name);
        assert!(a.dimension.distance(b.dimension) < 1e-5, "{}", a.name);
        if a.kind != ObjectKind::Plane {
            assert!(same_rotation(a.rotation, b.rotation, 1e-5), "{}", a.name);
        }
    }
    assert_eq!(g.active_camera().unwrap().name, "cam_portrait");
    assert_eq!(g.cameras.len(), 2);
    for (a, b) in x.cameras.iter().zip(&g.cameras) {
        assert_eq!(a.active, b.active);
        assert!((a.yfov - b.yfov).abs() < 1e-4);
        assert!(same_rotation(a.rotation, b.rotation, 1e-5));
    }
    let (a, b) = (&x.lights[0], &g.lights[0]);
    assert_eq!(b.kind, LightKind::Spot);
    assert!((a.intensity - b.intensity).abs() < 1e-5);
    assert!((a.spot_angle.unwrap() - b.spot_angle.unwrap()).abs() < 1e-4);
    assert!((b.range.unwrap() - 5.0).abs() < 1e-6);
    for c in 0..3 {
        assert!((a.colour[c] - b.colour[c]).abs() < 1e-6);
    }
    assert!(same_rotation(a.rotation, b.rotation, 1e-5));
    assert_eq!(g.storyboard.situation, Some(30.0));
    assert_eq!(g.storyboard.camera_distance, Some(50.0));
    assert_eq!(g.default_surface, x.default_surface);
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn b64(data: &[u8]) -> String {
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for i in 0..4 {
            if i <= c.len() {
                s.push(B64[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Corners of an axis-aligned box as a triangle-less POSITION list (8 vertices).
fn box_positions(lo: [f32; 3], hi: [f32; 3]) -> Vec<u8> {
    let mut out = Vec::new();
    for x in [lo[0], hi[0]] {
        for y in [lo[1], hi[1]] {
            for z in [lo[2], hi[2]] {
                for v in [x, y, z] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    out
}

/// A hand-built scene: buffer 0 holds two boxes' positions (accessor 0: [-1,1]^3,
/// accessor 1: [0,2]x[0,1]x[0,3]).
fn handmade(buffer_uri: Option<String>) -> (Value, Vec<u8>) {
    let mut bin = box_positions([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
    bin.extend(box_positions([0.0, 0.0, 0.0], [2.0, 1.0, 3.0]));
    let mut buffer = json!({"byteLength": bin.len()});
    if let Some(uri) = buffer_uri {
        buffer["uri"] = json!(uri);
    }
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "scene": 0,
        "scenes": [{"name": "handmade", "nodes": [0, 3, 4, 5, 6, 7, 8, 9, 10],
                    "extras": {"situation": 70, "pointOfView": 20, "currentIntensity": 40,
                               "defaultSurface": {"colour": 100, "gloss": 50, "smoothness": 25}}}],
        "nodes": [
            {"name": "char_hero", "translation": [1.0, 0.0, 0.0], "children": [1, 2],
             "extras": {"emotion": 80, "surface": {"colour": 200, "gloss": 10, "smoothness": 90}}},
            {"mesh": 0, "translation": [0.0, 1.0, 0.0], "scale": [0.25, 0.5, 0.25]},
            {"mesh": 0, "translation": [0.0, 2.0, 0.0], "scale": [0.2, 0.2, 0.2]},
            // Unnamed node, mesh named supp_crate, matrix: rotate 90 deg about Y, scale 2,
            // translate (5, 0, -1).
            {"mesh": 1, "matrix": [0.0, 0.0, -2.0, 0.0,  0.0, 2.0, 0.0, 0.0,  2.0, 0.0, 0.0, 0.0,  5.0, 0.0, -1.0, 1.0]},
            {"name": "Wall", "mesh": 0, "translation": [0.0, 1.0, -6.0], "scale": [4.0, 1.0, 0.05]},
            {"name": "ground", "mesh": 0, "scale": [10.0, 0.01, 10.0], "extras": {"tag": "Plane"}},
            {"name": "ui_overlay", "mesh": 0},
            {"name": "cam_a", "camera": 0, "translation": [0.0, 1.5, 8.0]},
            {"name": "cam_b", "camera": 1, "translation": [0.0, 6.0, 6.0],
             "rotation": [-0.3826834323650898, 0.0, 0.0, 0.9238795325112867]},
            {"name": "lgt_bulb", "translation": [2.0, 3.0, 1.0],
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"translation": [-2.0, 3.0, 1.0], "rotation": [-s, 0.0, 0.0, s],
             "extensions": {"KHR_lights_punctual": {"light": 1}}}
        ],
        "cameras": [
            {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}},
            {"name": "overhead", "type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1},
             "extras": {"active": true}}
        ],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0}, "mode": 0}]},
            {"name": "supp_crate", "primitives": [{"attributes": {"POSITION": 1}, "mode": 0, "material": 0}]}
        ],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.2, 0.2, 1.0],
                                      "roughnessFactor": 0.3, "metallicFactor": 1.0}}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
             "min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 8, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [2.0, 1.0, 3.0]}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 96},
            {"buffer": 0, "byteOffset": 96, "byteLength": 96}
        ],
        "buffers": [buffer],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "intensity": 2.0 * std::f64::consts::PI, "color": [1.0, 0.5, 0.25]},
            {"name": "lgt_spot", "type": "spot", "intensity": 6.0, "range": 4.0,
             "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.4}}
        ]}}
    });
    (doc, bin)
}

fn check_handmade(s: &scene::Scene) {
    assert_eq!(s.name, "handmade");
    let names: Vec<&str> = s.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["char_hero", "supp_crate", "Wall", "ground"]);
    let hero = &s.bodies[0];
    assert_eq!(hero.kind, ObjectKind::Character);
    assert_eq!(hero.emotion, Some(80.0));
    assert_eq!(hero.surface.unwrap().smoothness, 90.0);
    // Children: [-0.25, 0.25] x [0.5, 1.5] x [-0.25, 0.25] and [-0.2, 0.2] x [1.8, 2.2] x
    // [-0.2, 0.2], moved by (1, 0, 0): the union box.
    let b = hero.bounds();
    assert!(b.min.distance(Vec3::new(0.75, 0.5, -0.25)) < 1e-6, "{b:?}");
    assert!(b.max.distance(Vec3::new(1.25, 2.2, 0.25)) < 1e-6, "{b:?}");
    // The crate: local [0,2]x[0,1]x[0,3], scaled 2, turned 90 deg
    // about Y (x -> -z, z -> x), moved to (5, 0, -1).
    let crate_ = &s.bodies[1];
    assert_eq!(crate_.kind, ObjectKind::Support);
    assert!(crate_.dimension.distance(Vec3::new(4.0, 2.0, 6.0)) < 1e-6);
    let cb = crate_.bounds();
    assert!(cb.min.distance(Vec3::new(5.0, 0.0, -5.0)) < 1e-6, "{cb:?}");
    assert!(cb.max.distance(Vec3::new(11.0, 2.0, -1.0)) < 1e-6, "{cb:?}");
    // Its surface comes from its material: linear grey 0.2 is sRGB 0.4845 (123.5 of
    // 255); roughness 0.3 is smoothness 70; a metal that smooth has gloss 70.
    let surf = crate_.surface.unwrap();
    let encoded = 1.055 * 0.2f64.powf(1.0 / 2.4) - 0.055;
    assert!((surf.colour - 255.0 * encoded).abs() < 1e-4, "{surf:?}");
    assert!((surf.smoothness - 70.0).abs() < 1e-4 && (surf.gloss - 70.0).abs() < 1e-4);
    // No material, no extras: the scene's default surface.
    assert_eq!(s.bodies[2].surface, None);
    assert_eq!(s.bodies[2].kind, ObjectKind::Support);
    assert_eq!(s.bodies[3].kind, ObjectKind::Plane);
    // The room is the plane's box.
    let room = s.bounds();
    assert!((room.max.x - 10.0).abs() < 1e-6 && (room.min.z + 10.0).abs() < 1e-6);
    // Camera flagged in its extras wins over the first; names from the node.
    assert_eq!(s.active_camera().unwrap().name, "cam_b");
    assert!((s.active_camera().unwrap().yfov - 1f64.to_degrees()).abs() < 1e-4);
    assert_eq!(s.cameras.iter().filter(|c| c.active).count(), 1);
    // Lights: 2 pi cd is SPICE intensity 2 pi x 4 pi / (lux per unit) (Eq. 1 then reads the
    // physical illuminance, docs/rig.md); no range becomes 10; the unnamed node takes
    // the light's name; spot angle is twice the outer cone.
    let bulb = &s.lights[0];
    assert_eq!(bulb.name, "lgt_bulb");
    assert_eq!(bulb.kind, LightKind::Point);
    let spice = 2.0 * std::f64::consts::PI * 4.0 * std::f64::consts::PI / 107.639_104;
    assert!((bulb.intensity - spice).abs() < 1e-6, "{}", bulb.intensity);
    assert_eq!(bulb.range, Some(10.0));
    assert_eq!(bulb.colour, [1.0, 0.5, 0.25]);
    let spot = &s.lights[1];
    assert_eq!(spot.name, "lgt_spot");
    assert!((spot.spot_angle.unwrap() - 2.0 * 0.4f64.to_degrees()).abs() < 1e-4);
    assert_eq!(spot.range, Some(4.0));
    assert!(spot.rotation.forward().distance(Vec3::new(0.0, -1.0, 0.0)) < 1e-6);
    assert_eq!(s.storyboard.situation, Some(70.0));
    assert_eq!(s.storyboard.point_of_view, Some(20.0));
    assert_eq!(s.storyboard.current_intensity, Some(40.0));
    assert_eq!(s.storyboard.camera_distance, None);
    assert_eq!(s.default_surface.colour, 100.0);
    // The overhead camera pitches 45 degrees down: high angle (25) if it were derived.
    let cam = s.active_camera().unwrap();
    assert!((scene::point_of_view_from_pitch(cam) - 25.0).abs() < 1e-4);
}

#[test]
fn reader_rules_with_embedded_external_and_binary_buffers() {
    let dir = tempfile::tempdir().unwrap();
    // Embedded data: URI.
    let (_, bin) = handmade(None);
    let (doc, _) = handmade(Some(format!(
        "data:application/octet-stream;base64,{}",
        b64(&bin)
    )));
    let p = dir.path().join("embedded.gltf");
    std::fs::write(&p, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    check_handmade(&scene::load(&p).unwrap());
    khronos_validate(&p);

    // External .bin next to the .gltf, in a subfolder with a space.
    let sub = dir.path().join("my scene");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("data.bin"), &bin).unwrap();
    let (doc, _) = handmade(Some("data.bin".into()));
    let p = sub.join("external.gltf");
    std::fs::write(&p, serde_json::to_vec(&doc).unwrap()).unwrap();
    check_handmade(&scene::load(&p).unwrap());
    // The external buffer is resolved: a missing one is an error.
    std::fs::remove_file(sub.join("data.bin")).unwrap();
    let e = scene::load(&p).unwrap_err();
    assert!(matches!(e, SceneError::Gltf { .. }), "{e}");

    // GLB: the same JSON with the buffer in the BIN chunk; an extension-less name.
    let (doc, _) = handmade(None);
    let mut json = serde_json::to_vec(&doc).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    let p = dir.path().join("binary-scene");
    std::fs::write(&p, &glb).unwrap();
    check_handmade(&scene::load(&p).unwrap());
    khronos_validate(&p);
}

fn load_json(dir: &Path, doc: &Value) -> Result<scene::Scene, SceneError> {
    let p = dir.join("case.gltf");
    std::fs::write(&p, serde_json::to_vec_pretty(doc).unwrap()).unwrap();
    scene::load(&p)
}

#[test]
fn malformed_gltf_gives_a_path_and_cause() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bin) = handmade(None);
    let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
    let good = handmade(Some(uri)).0;

    // JSON syntax: line and column.
    let p = dir.path().join("broken.gltf");
    std::fs::write(
        &p,
        "{\n  \"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [,]\n}",
    )
    .unwrap();
    let e = scene::load(&p).unwrap_err().to_string();
    assert!(e.starts_with("JSON line 3"), "{e}");

    // Index out of range: the JSON path of the bad reference.
    let mut d = good.clone();
    d["nodes"][4]["mesh"] = json!(9);
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("nodes[4].mesh"), "{e}");

    // A POSITION accessor that does not exist (gltf-json 1.4 would panic on it).
    let mut d = good.clone();
    d["meshes"][1]["primitives"][0]["attributes"]["POSITION"] = json!(7);
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(
        e.contains("meshes[1].primitives[0].attributes[\"POSITION\"]"),
        "{e}"
    );

    // Bad extras: the node and the key.
    let mut d = good.clone();
    d["nodes"][0]["extras"]["emotion"] = json!("happy");
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("nodes[0] 'char_hero'.extras.emotion"), "{e}");
    let mut d = good.clone();
    d["nodes"][5]["extras"]["tag"] = json!("Floor");
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("extras.tag") && e.contains("Floor"), "{e}");

    // A prefixed node without geometry.
    let mut d = good.clone();
    d["nodes"][0]["children"] = json!([]);
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("char_hero") && e.contains("mesh"), "{e}");

    // No camera, no character.
    let mut d = good.clone();
    d["scenes"][0]["nodes"] = json!([0, 3, 4, 5, 9]);
    assert!(matches!(
        load_json(dir.path(), &d).unwrap_err(),
        SceneError::NoActiveCamera(_)
    ));
    let mut d = good.clone();
    d["scenes"][0]["nodes"] = json!([3, 4, 5, 7, 8]);
    assert!(matches!(
        load_json(dir.path(), &d).unwrap_err(),
        SceneError::NoCharacter
    ));

    // The scene names its active camera: it wins over the flag; an unknown name is an error.
    let mut d = good.clone();
    d["scenes"][0]["extras"]["activeCamera"] = json!("cam_a");
    assert_eq!(
        load_json(dir.path(), &d)
            .unwrap()
            .active_camera()
            .unwrap()
            .name,
        "cam_a"
    );
    d["scenes"][0]["extras"]["activeCamera"] = json!("cam_z");
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(
        e.contains("scenes[0].extras.activeCamera") && e.contains("cam_z"),
        "{e}"
    );

    // Storyboard out of range.
    let mut d = good.clone();
    d["scenes"][0]["extras"]["situation"] = json!(140);
    let e = load_json(dir.path(), &d).unwrap_err();
    assert!(matches!(e, SceneError::OutOfRange { .. }), "{e}");

    // A cycle in the node hierarchy: an error, not a stack overflow.
    let mut d = good.clone();
    d["nodes"][1]["children"] = json!([0]);
    let e = load_json(dir.path(), &d).unwrap_err().to_string();
    assert!(e.contains("cycle"), "{e}");

    // Truncated GLB.
    let p = dir.path().join("cut.glb");
    std::fs::write(&p, b"glTF\x02\x00\x00\x00\xff\x00\x00\x00JS").unwrap();
    let e = scene::load(&p).unwrap_err();
    assert!(matches!(e, SceneError::Gltf { .. }), "{e}");

    // Not a scene at all.
    let p = dir.path().join("notes.txt");
    std::fs::write(&p, "hello").unwrap();
    assert!(matches!(
        scene::load(&p).unwrap_err(),
        SceneError::UnknownFormat
    ));
}

#[test]
fn active_camera_is_written_first_and_flagged() {
    let mut s = scene::load(&fixture("scenes/studio.xml")).unwrap();
    for c in &mut s.cameras {
        c.active = c.name == "cam_wide";
    }
    let text = elumination::rig::gltf::scene_to_gltf(&s, "test").unwrap();
    let root: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(root["cameras"][0]["name"], "cam_wide");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide.gltf");
    std::fs::write(&p, &text).unwrap();
    let back = scene::load(&p).unwrap();
    assert_eq!(back.active_camera().unwrap().name, "cam_wide");
    assert_eq!(back.cameras.iter().filter(|c| c.active).count(), 1);
}
