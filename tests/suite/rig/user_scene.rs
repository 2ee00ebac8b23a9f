//! The rig written into the user's own glTF: Blender-exported files
//! (fixtures/scenes/blender/, made by make_room.py) come back whole with the rig added, and
//! with the rig removed they equal the input. Every output passes the Khronos validator.
//!
//! The files are read back here with their own small GLB splitter and base64 decoder, and
//! the rig is removed by the markers docs/rig.md documents (`extras.elumination`), not by
//! any code of the library.

use crate::support::external::khronos_validate;
use crate::support::{elum, fixture};
use elumination::protocol::{Analysis, Cut, Timing};
use elumination::{
    analyse, light_scene, load_scene, write_rig, write_rig_lights, AnalyseOptions, LightOptions,
    Lighting, Reference, RigFormat,
};
use serde_json::{json, Value};
use std::path::Path;

fn glb_parts(bytes: &[u8]) -> (Value, Option<Vec<u8>>) {
    assert_eq!(&bytes[0..4], b"glTF");
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    assert_eq!(u32_at(8), bytes.len(), "GLB length field");
    let json_len = u32_at(12);
    assert_eq!(&bytes[16..20], b"JSON");
    let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let at = 20 + json_len;
    let bin = (at < bytes.len()).then(|| {
        assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
        bytes[at + 8..at + 8 + u32_at(at)].to_vec()
    });
    (json, bin)
}

fn data_uri_bytes(uri: &str) -> (String, Vec<u8>) {
    let rest = uri.strip_prefix("data:").expect("a data: URI");
    let (mime, data) = rest.split_once(";base64,").expect("base64 data URI");
    (mime.to_string(), crate::support::decode_base64(data))
}

fn marked(v: &Value) -> bool {
    v.get("extras").and_then(|e| e.get("elumination")).is_some()
}

/// Drop every element marked `extras.elumination` from `key` (they must come last).
fn drop_marked(obj: &mut serde_json::Map<String, Value>, key: &str) -> usize {
    let Some(list) = obj.get_mut(key).and_then(Value::as_array_mut) else {
        return 0;
    };
    let keep = list.iter().take_while(|v| !marked(v)).count();
    assert!(
        list[keep..].iter().all(marked),
        "{key}: the additions are not all after the user's"
    );
    list.truncate(keep);
    if list.is_empty() {
        obj.remove(key);
    }
    keep
}

/// The document with the rig removed, by the documented markers.
fn strip_rig(mut doc: Value) -> Value {
    restore_user_levels(&mut doc);
    let obj = doc.as_object_mut().unwrap();
    let nodes = drop_marked(obj, "nodes");
    drop_marked(obj, "scenes");
    for scene in obj["scenes"].as_array_mut().unwrap() {
        if let Some(n) = scene.get_mut("nodes").and_then(Value::as_array_mut) {
            n.retain(|i| i.as_u64().unwrap() < nodes as u64);
        }
    }
    drop_marked(obj, "animations");
    drop_marked(obj, "accessors");
    drop_marked(obj, "bufferViews");
    drop_marked(obj, "buffers");
    let mut lights_left = 0;
    if let Some(ext) = obj.get_mut("extensions").and_then(Value::as_object_mut) {
        if let Some(khr) = ext
            .get_mut("KHR_lights_punctual")
            .and_then(Value::as_object_mut)
        {
            drop_marked(khr, "lights");
            lights_left = khr
                .get("lights")
                .and_then(Value::as_array)
                .map_or(0, Vec::len);
            if khr.is_empty() {
                ext.remove("KHR_lights_punctual");
            }
        }
        if ext.is_empty() {
            obj.remove("extensions");
        }
    }
    let pointer_left = obj
        .get("animations")
        .map(|a| a.to_string().contains("KHR_animation_pointer"))
        .unwrap_or(false);
    if let Some(used) = obj.get_mut("extensionsUsed").and_then(Value::as_array_mut) {
        used.retain(|u| {
            (u != "KHR_lights_punctual" || lights_left > 0)
                && (u != "KHR_animation_pointer" || pointer_left)
        });
        if used.is_empty() {
            obj.remove("extensionsUsed");
        }
    }
    // A GLB's rig data follows the user's bytes in the binary chunk.
    if let Some(n) = obj["asset"]["extras"]["elumination"].get("userBinByteLength") {
        obj["buffers"][0]["byteLength"] = n.clone();
    }
    let asset = obj["asset"].as_object_mut().unwrap();
    if let Some(extras) = asset.get_mut("extras").and_then(Value::as_object_mut) {
        extras.remove("elumination");
        if extras.is_empty() {
            asset.remove("extras");
        }
    }
    doc
}

/// The user's light levels as `asset.extras.elumination.userLightIntensities` keeps them
/// (the fit scales the user's lights by one shared factor; docs/rig.md), put back: a
/// `null` was no `intensity` at all (glTF's default 1).
fn restore_user_levels(doc: &mut Value) {
    let Some(levels) = doc["asset"]["extras"]["elumination"]["userLightIntensities"]
        .as_array()
        .cloned()
    else {
        return;
    };
    let lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array_mut()
        .expect("levels kept for lights that exist");
    for (l, old) in lights.iter_mut().zip(levels) {
        let o = l.as_object_mut().unwrap();
        if old.is_null() {
            o.remove("intensity");
        } else {
            o.insert("intensity".into(), old);
        }
    }
}

fn lit(scene: &Path, alternatives: usize, format: RigFormat) -> Vec<u8> {
    let loaded = load_scene(Some(scene)).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let mut options = LightOptions::default();
    options.placement.alternatives = alternatives;
    let lit = light_scene(&loaded, &lighting, "builtin:default-still", &options).unwrap();
    write_rig(&lit.document, &loaded, format).unwrap()
}

fn validate(bytes: &[u8], name: &str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    khronos_validate(&path)
}

/// The rig group of the default scene and its light nodes.
fn rig_group(doc: &Value, name: &str) -> Vec<Value> {
    let scene = &doc["scenes"][doc["scene"].as_u64().unwrap_or(0) as usize];
    let nodes = doc["nodes"].as_array().unwrap();
    let group = scene["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| &nodes[i.as_u64().unwrap() as usize])
        .find(|n| n["name"] == name)
        .unwrap_or_else(|| panic!("no root node {name} in the default scene"));
    group["children"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| nodes[i.as_u64().unwrap() as usize].clone())
        .collect()
}

#[test]
fn a_blender_glb_comes_back_whole_and_equals_the_input_without_the_rig() {
    let input = fixture("scenes/blender/room-lamp.glb");
    let (original, original_bin) = glb_parts(&std::fs::read(&input).unwrap());
    let out = lit(&input, 1, RigFormat::Glb);
    validate(&out, "lit.glb");
    let (doc, bin) = glb_parts(&out);
    // The binary chunk byte for byte (GLB pads it to 4 bytes; Blender already did).
    assert_eq!(bin, original_bin);
    let lights = rig_group(&doc, "elumination_rig");
    let roles: Vec<&str> = lights
        .iter()
        .map(|l| l["extras"]["role"].as_str().unwrap())
        .collect();
    assert_eq!(roles, ["key", "fill", "back"]);
    // The user's lamp is still light 0, at the fit's shared factor of its level (which
    // the rig reports; its own level is kept in the extras), and the meshes, textures and
    // materials are all there with their indices.
    let lamp = &doc["extensions"]["KHR_lights_punctual"]["lights"][0];
    let own = &original["extensions"]["KHR_lights_punctual"]["lights"][0];
    assert_eq!(lamp["name"], own["name"]);
    let kept = doc["asset"]["extras"]["elumination"]["userLightIntensities"][0].clone();
    assert_eq!(kept, own["intensity"], "the lamp's own level is kept");
    let factor = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "elumination_rig")
        .map(|n| n["extras"]["elumination"]["fit"]["sceneLights"].as_f64())
        .expect("the rig group");
    let factor = factor.expect("the fit reports its factor on the scene's lights");
    let scaled = lamp["intensity"].as_f64().unwrap();
    assert!(
        (scaled - factor * own["intensity"].as_f64().unwrap()).abs() <= 1e-9 * scaled.abs(),
        "{scaled} = {factor} x the lamp's own level"
    );
    let mut restored = doc.clone();
    restore_user_levels(&mut restored);
    assert_eq!(
        restored["extensions"]["KHR_lights_punctual"]["lights"][0],
        *own
    );
    for key in [
        "meshes",
        "materials",
        "textures",
        "images",
        "samplers",
        "cameras",
    ] {
        assert_eq!(doc[key], original[key], "{key}");
    }
    assert_eq!(strip_rig(doc), original);
}

#[test]
fn external_buffers_and_images_are_embedded_byte_for_byte() {
    let input = fixture("scenes/blender/room-lamp.gltf");
    let original: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    let out = lit(&input, 1, RigFormat::Gltf);
    // Validated alone in an empty folder: nothing outside the file is needed.
    validate(&out, "lit.gltf");
    let mut doc: Value = serde_json::from_slice(&out).unwrap();
    for (key, mime) in [
        ("buffers", "application/octet-stream"),
        ("images", "image/png"),
    ] {
        let uri = original[key][0]["uri"].as_str().unwrap();
        let (got_mime, bytes) = data_uri_bytes(doc[key][0]["uri"].as_str().unwrap());
        assert_eq!(got_mime, mime);
        assert_eq!(
            bytes,
            std::fs::read(fixture("scenes/blender").join(uri)).unwrap(),
            "{key}[0] = {uri}"
        );
        doc[key][0]["uri"] = json!(uri);
    }
    assert_eq!(strip_rig(doc), original);
}

#[test]
fn a_glb_written_as_gltf_carries_its_binary_chunk_as_a_data_uri() {
    let input = fixture("scenes/blender/room.glb");
    let (original, bin) = glb_parts(&std::fs::read(&input).unwrap());
    let out = lit(&input, 1, RigFormat::Gltf);
    validate(&out, "lit.gltf");
    let mut doc: Value = serde_json::from_slice(&out).unwrap();
    let length = original["buffers"][0]["byteLength"].as_u64().unwrap() as usize;
    let (_, bytes) = data_uri_bytes(doc["buffers"][0]["uri"].as_str().unwrap());
    assert_eq!(bytes, bin.unwrap()[..length]);
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    assert_eq!(strip_rig(doc), original);
}

#[test]
fn alternatives_are_scenes_over_the_users_own_roots() {
    let input = fixture("scenes/blender/room.glb");
    let (original, _) = glb_parts(&std::fs::read(&input).unwrap());
    let out = lit(&input, 3, RigFormat::Glb);
    validate(&out, "alternatives.glb");
    let (doc, _) = glb_parts(&out);
    let scenes = doc["scenes"].as_array().unwrap();
    assert_eq!(scenes.len(), 3);
    let user_roots = original["scenes"][0]["nodes"].as_array().unwrap();
    for (rank, scene) in scenes.iter().enumerate() {
        let roots = scene["nodes"].as_array().unwrap();
        assert_eq!(&roots[..roots.len() - 1], &user_roots[..], "scene {rank}");
        let group = &doc["nodes"][roots.last().unwrap().as_u64().unwrap() as usize];
        let expect = if rank == 0 {
            "elumination_rig".to_string()
        } else {
            format!("elumination_rig_{}", rank + 1)
        };
        assert_eq!(group["name"], expect.as_str());
        assert_eq!(group["extras"]["elumination"]["rank"], rank + 1);
    }
    assert_eq!(
        scenes[2]["extras"]["elumination"]["alternative"], 3,
        "{:#}",
        scenes[2]
    );
    assert_eq!(strip_rig(doc), original);
}

/// A three-key track (two shots) from the bundled still's analysis, θ turning.
fn short_track() -> Lighting {
    let mut lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let still: Analysis = lighting.analyses[0].clone();
    lighting.analyses = (0..3)
        .map(|k| {
            let mut a = still.clone();
            a.source = "clip.mp4".into();
            a.direction.theta += 10.0 * k as f64;
            a.timing = Some(Timing {
                time: 0.5 * k as f64,
                delta_time: 0.5,
                frame: 12 * k,
                interpolated: false,
                segment: u32::from(k >= 2),
            });
            a
        })
        .collect();
    lighting.cuts = vec![Cut {
        source: "clip.mp4".into(),
        time: 1.0,
        frame: 24,
    }];
    lighting
}

#[test]
fn a_track_animates_the_rig_inside_the_users_file() {
    let input = fixture("scenes/blender/room-lamp.glb");
    let (original, original_bin) = glb_parts(&std::fs::read(&input).unwrap());
    let loaded = load_scene(Some(&input)).unwrap();
    let lit = light_scene(
        &loaded,
        &short_track(),
        "clip.mp4",
        &LightOptions::default(),
    )
    .unwrap();
    let out = write_rig(&lit.document, &loaded, RigFormat::Glb).unwrap();
    validate(&out, "track.glb");
    let (doc, bin) = glb_parts(&out);
    let (bin, original_bin) = (bin.unwrap(), original_bin.unwrap());
    assert!(bin.len() > original_bin.len());
    assert_eq!(
        bin[..original_bin.len()],
        original_bin[..],
        "the user's bytes first"
    );
    let animation = doc["animations"].as_array().unwrap().last().unwrap();
    assert_eq!(animation["name"], "elumination_light_track");
    // Its accessors are the file's last, in the binary chunk after the user's bytes.
    assert_eq!(doc["buffers"].as_array().unwrap().len(), 1);
    assert_eq!(doc["buffers"][0]["byteLength"], bin.len());
    for s in animation["samplers"].as_array().unwrap() {
        let a = &doc["accessors"][s["output"].as_u64().unwrap() as usize];
        let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        assert_eq!(view["buffer"], 0);
        assert!(view["byteOffset"].as_u64().unwrap() as usize >= original_bin.len());
    }
    let used = doc["extensionsUsed"].as_array().unwrap();
    assert!(used.contains(&json!("KHR_animation_pointer")));
    // Pointers address the rig's own lights (after the user's lamp).
    let text = animation.to_string();
    assert!(text.contains("/extensions/KHR_lights_punctual/lights/1/intensity"));
    assert!(!text.contains("/extensions/KHR_lights_punctual/lights/0/"));
    assert_eq!(strip_rig(doc), original);
}

#[test]
fn rig_lights_are_physical_candela_for_their_illuminance() {
    // The paper's placement alone: the fill delivers the key's lux ÷ the ratio exactly
    // (the fit would move it to a ratio read on the character).
    let scene = fixture("scenes/blender/room.glb");
    let loaded = load_scene(Some(&scene)).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let options = LightOptions {
        fit: None,
        ..LightOptions::default()
    };
    let placed = light_scene(&loaded, &lighting, "builtin:default-still", &options).unwrap();
    let out = write_rig(&placed.document, &loaded, RigFormat::Glb).unwrap();
    let (doc, _) = glb_parts(&out);
    let defs = doc["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array()
        .unwrap();
    let lights = rig_group(&doc, "elumination_rig");
    let mut lux = std::collections::HashMap::new();
    for node in &lights {
        let def = &defs[node["extensions"]["KHR_lights_punctual"]["light"]
            .as_u64()
            .unwrap() as usize];
        let at: Vec<f64> = serde_json::from_value(node["translation"].clone()).unwrap();
        let target: Vec<f64> = serde_json::from_value(node["extras"]["target"].clone()).unwrap();
        let d2: f64 = at.iter().zip(&target).map(|(a, b)| (a - b) * (a - b)).sum();
        let e = node["extras"]["illuminance"].as_f64().unwrap();
        let cd = def["intensity"].as_f64().unwrap();
        assert!((cd - e * d2).abs() < 1e-4 * cd, "{}: {cd} cd", node["name"]);
        lux.insert(node["extras"]["role"].as_str().unwrap().to_string(), e);
    }
    let ratio = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "elumination_rig")
        .unwrap()["extras"]["elumination"]["keyFillRatio"]
        .as_f64()
        .unwrap();
    assert!((lux["key"] / lux["fill"] - ratio).abs() < 1e-9 * ratio);
    // Real cinematography levels: hundreds to thousands of lux.
    assert!((200.0..5000.0).contains(&lux["key"]), "{lux:?}");
}

#[test]
fn lights_only_holds_the_cameras_and_the_rig_alone() {
    let input = fixture("scenes/blender/room-lamp.glb");
    let loaded = load_scene(Some(&input)).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let lit = light_scene(&loaded, &lighting, "still", &LightOptions::default()).unwrap();
    let out = write_rig_lights(&lit.document, &loaded, RigFormat::Glb).unwrap();
    validate(&out, "lights.glb");
    let (doc, _) = glb_parts(&out);
    assert!(doc.get("meshes").is_none(), "no meshes");
    let names: Vec<&str> = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect();
    assert!(names.contains(&"cam_main"), "{names:?}");
    assert!(
        !names.contains(&"lgt_lamp"),
        "the scene's own lamp is left out"
    );
    for role in ["key", "fill", "back"] {
        assert!(names.contains(&role), "{names:?}");
    }
    assert!(out.len() < 8 * 1024, "{} bytes", out.len());
}

#[test]
fn lights_only_through_the_command_line_and_its_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lights.gltf");
    elum()
        .args(["rig", "--scene"])
        .arg(fixture("scenes/blender/room.glb"))
        .arg("--lights-only")
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    khronos_validate(&out);
    let stderr = elum()
        .args(["rig", "--lights-only"])
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    let stderr = String::from_utf8(stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("--lights-only"), "{stderr}");
}

/// A mesh the library cannot decode (a Draco-compressed one: its POSITION accessor has no
/// buffer view, only the min and max glTF requires) still places lights, and is written
/// back untouched.
#[test]
fn a_mesh_known_only_by_its_accessor_bounds_still_places_lights() {
    let (mut doc, bin) = glb_parts(&std::fs::read(fixture("scenes/blender/room.glb")).unwrap());
    let monkey = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "char_monkey")
        .unwrap()["mesh"]
        .as_u64()
        .unwrap() as usize;
    let prim = &mut doc["meshes"][monkey]["primitives"][0];
    let position = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
    prim["extensions"] = json!({"KHR_draco_mesh_compression": {
        "bufferView": 0, "attributes": {"POSITION": 0}
    }});
    doc["accessors"][position]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    doc["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    doc["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("draco.gltf");
    let mut with_bin = doc.clone();
    with_bin["buffers"][0]["uri"] = json!("draco.bin");
    std::fs::write(&input, serde_json::to_vec(&with_bin).unwrap()).unwrap();
    std::fs::write(dir.path().join("draco.bin"), bin.unwrap()).unwrap();

    let loaded = load_scene(Some(&input)).unwrap();
    let character = loaded.scene.main_character().unwrap();
    assert_eq!(character.name, "char_monkey");
    let out = lit(&input, 1, RigFormat::Gltf);
    let mut back: Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(rig_group(&back, "elumination_rig").len(), 3);
    back["buffers"][0]["uri"] = json!("draco.bin");
    assert_eq!(strip_rig(back), with_bin);
}

#[test]
fn a_missing_external_file_is_one_line_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("room-lamp.gltf");
    std::fs::copy(fixture("scenes/blender/room-lamp.gltf"), &input).unwrap();
    std::fs::copy(
        fixture("scenes/blender/room-lamp.bin"),
        dir.path().join("room-lamp.bin"),
    )
    .unwrap();
    // The texture is missing: the scene reads (it needs no pixels), writing the rig fails.
    let out = dir.path().join("lit.gltf");
    let assert = elum()
        .args(["rig", "--scene"])
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(1);
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("room-lamp.gltf") && stderr.contains("wall_bricks.png"));
    assert!(!stderr.contains("os error"), "{stderr}");
    assert!(!out.exists(), "no partial output");
    // The buffer missing: the scene itself cannot be read.
    std::fs::remove_file(dir.path().join("room-lamp.bin")).unwrap();
    let assert = elum().args(["rig", "--scene"]).arg(&input).assert().code(1);
    let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("room-lamp.gltf"), "{stderr}");
}

/// A `.gltf` with external files written as `.glb`: its buffer becomes the binary chunk and
/// its texture moves into the chunk (a GLB holds no URIs without a validator warning).
#[test]
fn a_gltf_with_external_files_becomes_a_proper_glb() {
    let input = fixture("scenes/blender/room-lamp.gltf");
    let original: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    let out = lit(&input, 1, RigFormat::Glb);
    validate(&out, "lit.glb");
    let (mut doc, bin) = glb_parts(&out);
    let bin = bin.unwrap();
    let external = std::fs::read(fixture("scenes/blender/room-lamp.bin")).unwrap();
    assert_eq!(
        bin[..external.len()],
        external[..],
        "the .bin is the chunk's start"
    );
    assert!(doc["buffers"][0].get("uri").is_none());
    let image = &doc["images"][0];
    assert!(image.get("uri").is_none());
    assert_eq!(image["mimeType"], "image/png");
    let view = &doc["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
    let (at, len) = (
        view["byteOffset"].as_u64().unwrap() as usize,
        view["byteLength"].as_u64().unwrap() as usize,
    );
    let png = std::fs::read(fixture("scenes/blender/wall_bricks.png")).unwrap();
    assert_eq!(bin[at..at + len], png[..]);
    // Put the URIs back: the rest is the input.
    doc["buffers"][0]["uri"] = original["buffers"][0]["uri"].clone();
    doc["images"][0] = original["images"][0].clone();
    assert_eq!(strip_rig(doc), original);
}

/// Re-rigging a file `elum rig` wrote replaces its rig: the rigged file, stripped by the
/// library, is the user's file again (JSON and binary chunk), so rigging it gives exactly
/// what rigging the original gives, for alternatives and for a track, in both containers.
#[test]
fn rigging_a_rigged_file_replaces_its_rig() {
    let input = fixture("scenes/blender/room-lamp.glb");
    let original = load_scene(Some(&input)).unwrap();
    let still = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let mut three = LightOptions::default();
    three.placement.alternatives = 3;
    let dir = tempfile::tempdir().unwrap();
    for (lighting, options, format, name) in [
        (&still, &three, RigFormat::Glb, "alternatives.glb"),
        (
            &short_track(),
            &LightOptions::default(),
            RigFormat::Glb,
            "track.glb",
        ),
        (
            &short_track(),
            &LightOptions::default(),
            RigFormat::Gltf,
            "track.gltf",
        ),
    ] {
        let once = light_scene(&original, lighting, "ref", options).unwrap();
        let bytes = write_rig(&once.document, &original, format).unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        let rigged = load_scene(Some(&path)).unwrap();
        assert!(rigged.scene.lights.len() > original.scene.lights.len());
        let (stripped, remark) = elumination::without_rig(rigged).unwrap();
        let remark = remark.expect("a remark says the rig goes");
        assert!(remark.contains("the new rig replaces it"), "{remark}");
        // A GLB comes back as the user's file exactly; a .gltf output of a GLB carries the
        // user's chunk as buffer 0's data: URI (docs/rig.md), so it is checked by the
        // re-rig below.
        if format == RigFormat::Glb {
            let (got, want) = (
                stripped.gltf.as_ref().unwrap(),
                original.gltf.as_ref().unwrap(),
            );
            assert!(got.json == want.json, "{name}: not the user's JSON again");
            assert!(
                got.bin == want.bin,
                "{name}: not the user's binary chunk again"
            );
        }
        assert_eq!(stripped.scene.lights.len(), original.scene.lights.len());
        // Rigging the rigged file gives the same file but for the scene's name (its path).
        let twice = light_scene(&stripped, lighting, "ref", options).unwrap();
        let again = write_rig(&twice.document, &stripped, format).unwrap();
        let parts = |b: &[u8]| {
            let (mut json, bin) = match format {
                RigFormat::Glb => glb_parts(b),
                _ => (serde_json::from_slice(b).unwrap(), None),
            };
            json["asset"]["extras"]["elumination"]["scene"] = Value::Null;
            (json, bin)
        };
        let (a, b) = (parts(&again), parts(&bytes));
        assert!(a == b, "{name}: rigging the rigged file gives another file");
    }
    // A node the user added after the rig (an edit since): the rig cannot be told apart
    // safely, so it stays, with a remark.
    let once = light_scene(&original, &still, "ref", &three).unwrap();
    let mut json: Value =
        serde_json::from_slice(&write_rig(&once.document, &original, RigFormat::Gltf).unwrap())
            .unwrap();
    json["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "added_later"}));
    let edited = dir.path().join("edited.gltf");
    std::fs::write(&edited, serde_json::to_vec(&json).unwrap()).unwrap();
    let loaded = load_scene(Some(&edited)).unwrap();
    let lights = loaded.scene.lights.len();
    let (kept, remark) = elumination::without_rig(loaded).unwrap();
    let remark = remark.expect("a remark");
    assert!(remark.contains("edited since"), "{remark}");
    assert_eq!(kept.scene.lights.len(), lights);
    // A file with no rig comes back untouched, with no remark.
    let (same, remark) = elumination::without_rig(original.clone()).unwrap();
    assert!(remark.is_none());
    assert_eq!(same.gltf, original.gltf);
    // Through the command line: one warning, and one rig in the output.
    let lit = dir.path().join("lit.glb");
    elum()
        .args(["rig", "--scene"])
        .arg(&input)
        .arg("-o")
        .arg(&lit)
        .assert()
        .success();
    let again = dir.path().join("again.glb");
    let out = elum()
        .args(["rig", "--scene"])
        .arg(&lit)
        .arg("-o")
        .arg(&again)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("carries a rig elumination wrote"), "{err}");
    let (doc, _) = glb_parts(&std::fs::read(&again).unwrap());
    validate(&std::fs::read(&again).unwrap(), "again.glb");
    let groups = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n["name"] == "elumination_rig")
        .count();
    assert_eq!(groups, 1);
}
