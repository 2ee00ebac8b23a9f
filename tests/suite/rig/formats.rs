//! Rig outputs: rig XML round trip (own reader and roxmltree), glTF and GLB read back with
//! the `gltf` crate, and every written glTF checked by the Khronos validator.

use elumination::geometry::{Quat, Vec3};
use elumination::protocol::Setup;
use elumination::rig::{self, Rig, RigContent, RigDocument, RigLight, RigTrack, Role};
use elumination::scene::{self, unity, LightKind, Scene};
use serde_json::Value;

use crate::support::external::{khronos_report, khronos_validate};

const PI: f64 = std::f64::consts::PI;

fn light(name: &str, role: Role, kind: LightKind, position: Vec3, target: Vec3) -> RigLight {
    RigLight {
        name: name.into(),
        role,
        kind,
        intensity: 15.36,
        range: 3.0,
        spot_angle: 63.20537,
        illuminance: 551.1,
        colour: [1.0, 0.8, 0.6],
        position,
        rotation: Quat::look_rotation(target - position, Vec3::Y),
        target,
        size: 0.0,
    }
}

/// A three-point rig around the Cornell box character: the key on the character's left as
/// the camera sees it (-X: the camera looks down internal -Z).
fn three_point(scene: &Scene, shift: f64) -> Rig {
    let t = scene.main_character().unwrap().position + Vec3::new(0.0, 0.5, 0.0);
    let mut fill = light(
        "fill",
        Role::Fill,
        LightKind::Point,
        Vec3::new(1.3 + shift, 1.4, 0.9),
        t,
    );
    fill.intensity = 7.5;
    fill.illuminance = 269.1;
    fill.colour = [0.2, 0.4, 1.0];
    let mut back = light(
        "back",
        Role::Back,
        LightKind::Directional,
        Vec3::new(0.4, 2.6, -1.5),
        t,
    );
    back.intensity = 1.25;
    back.illuminance = 134.5;
    // A sized fill (a 0.625 m disk, shifted per alternative), a point key.
    fill.size = 0.625 + shift;
    Rig {
        setup: Setup::ThreePoint {
            key_fill_ratio: 2.048,
        },
        lights: vec![
            light(
                "key",
                Role::Key,
                LightKind::Spot,
                Vec3::new(-1.2 - shift, 1.9, 0.4),
                t,
            ),
            fill,
            back,
        ],
        score: 0.125 + shift,
        // The fit's residuals, asymmetric, one of them absent: written and read back.
        fit: Some(rig::RigFit {
            steps: 3,
            direction: Some(12.5 + shift),
            off_axis: Some(4.25),
            ratio: None,
            ev: Some(-0.375),
            colour: Some(2.5),
            hardness: Some(-0.125),
            exposure: 0.0625,
            scene_lights: Some(0.5),
            millis: 312.5,
        }),
    }
}

fn doc(content: RigContent) -> RigDocument {
    RigDocument {
        scene: scene::DEFAULT_SCENE_NAME.into(),
        source: "fixtures/stills/test & \"quotes\".png".into(),
        content,
    }
}

fn track(scene: &Scene) -> RigTrack {
    let keys = (0..5)
        .map(|i| {
            let mut r = three_point(scene, 0.1 * f64::from(i));
            r.lights[0].intensity = 10.0 + f64::from(i);
            r.lights[0].illuminance = 100.0 * (10.0 + f64::from(i));
            r.lights[1].colour = [0.2, 0.4 + 0.1 * f64::from(i), 1.0];
            r.lights[0].spot_angle = 40.0 + 5.0 * f64::from(i);
            (0.5 * f64::from(i), r)
        })
        .collect();
    RigTrack {
        keys,
        cuts: vec![1.25],
    }
}

fn assert_lights_equal(a: &[RigLight], b: &[RigLight], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.role, y.role);
        assert_eq!(x.kind, y.kind);
        assert!((x.intensity - y.intensity).abs() < tol);
        assert!((x.range - y.range).abs() < tol);
        assert!((x.spot_angle - y.spot_angle).abs() < tol);
        assert!((x.size - y.size).abs() < tol, "{} size", x.name);
        for c in 0..3 {
            assert!((x.colour[c] - y.colour[c]).abs() < tol);
        }
        assert!(x.position.distance(y.position) < tol, "{x:?} vs {y:?}");
        assert!(x.target.distance(y.target) < tol);
        for v in [Vec3::X, Vec3::Y, Vec3::Z] {
            assert!(
                x.rotation.rotate(v).distance(y.rotation.rotate(v)) < tol,
                "{} rotation",
                x.name
            );
        }
    }
}

#[test]
fn rig_xml_round_trips_alternatives_and_tracks() {
    let s = scene::cornell_box();
    for d in [
        doc(RigContent::Alternatives(vec![
            three_point(&s, 0.0),
            three_point(&s, 0.3),
        ])),
        doc(RigContent::Track(track(&s))),
    ] {
        let text = rig::xml::write(&d);
        assert!(text.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        let back = rig::xml::read(&text).unwrap();
        assert_eq!(back.scene, d.scene);
        assert_eq!(back.source, d.source);
        match (&d.content, &back.content) {
            (RigContent::Alternatives(a), RigContent::Alternatives(b)) => {
                assert_eq!(a.len(), b.len());
                for (x, y) in a.iter().zip(b) {
                    assert_eq!(x.setup, y.setup);
                    assert!(
                        (x.score - y.score).abs() <= 1e-9,
                        "{} vs {}",
                        x.score,
                        y.score
                    );
                    assert_lights_equal(&x.lights, &y.lights, 1e-9);
                    // (The wall time stays out of files: the same input, the same file.)
                    let timeless = x.fit.map(|f| rig::RigFit { millis: 0.0, ..f });
                    assert_eq!(timeless, y.fit, "the <Fit> residuals read back as written");
                }
            }
            (RigContent::Track(a), RigContent::Track(b)) => {
                assert_eq!(a.cuts, b.cuts);
                assert_eq!(a.keys.len(), b.keys.len());
                for ((ta, x), (tb, y)) in a.keys.iter().zip(&b.keys) {
                    assert_eq!(ta, tb);
                    assert_lights_equal(&x.lights, &y.lights, 1e-9);
                }
            }
            _ => panic!("content kind changed"),
        }
    }
}

#[test]
fn rig_xml_reads_with_roxmltree_in_unity_convention() {
    let s = scene::cornell_box();
    let rig0 = three_point(&s, 0.0);
    let d = doc(RigContent::Alternatives(vec![rig0.clone()]));
    let text = rig::xml::write(&d);
    let x = roxmltree::Document::parse(&text).unwrap();
    let root = x.root_element();
    assert_eq!(root.tag_name().name(), "Rig");
    assert_eq!(root.attribute("convention"), Some("unity"));
    assert_eq!(root.attribute("handedness"), Some("left"));
    assert_eq!(root.attribute("source"), Some(d.source.as_str()));
    let alt = root
        .children()
        .find(|n| n.has_tag_name("Alternative"))
        .unwrap();
    assert_eq!(alt.attribute("rank"), Some("1"));
    assert_eq!(alt.attribute("setup"), Some("ThreePoint"));
    let key = alt
        .children()
        .find(|n| n.has_tag_name("Light") && n.attribute("role") == Some("key"))
        .unwrap();
    assert_eq!(key.attribute("type"), Some("spot"));
    assert_eq!(key.attribute("intensity"), Some("15.36"));
    let get = |tag: &str| {
        let n = key.children().find(|n| n.has_tag_name(tag)).unwrap();
        let f = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
        Vec3::new(f("x"), f("y"), f("z"))
    };
    // Unity z is the internal z negated.
    let k = &rig0.lights[0];
    assert!(get("Position").distance(Vec3::new(k.position.x, k.position.y, -k.position.z)) < 1e-12);
    assert!(get("Target").distance(Vec3::new(k.target.x, k.target.y, -k.target.z)) < 1e-12);
    // The Unity Euler angles aim Unity's +Z forward at the Unity target.
    let q = unity::euler_to_unity_quat(get("Rotation"));
    let fwd = q.rotate(Vec3::Z);
    let to_target = (get("Target") - get("Position")).normalized();
    assert!(fwd.dot(to_target) > (0.01f64).to_radians().cos());
}

#[test]
fn rig_xml_bad_input_is_reported_with_lines() {
    let good = rig::xml::write(&doc(RigContent::Alternatives(vec![three_point(
        &scene::cornell_box(),
        0.0,
    )])));
    let cases: Vec<(String, &str)> = vec![
        (good.replace("version=\"1\"", "version=\"7\""), "version 7"),
        (
            good.replace("intensity=\"15.36\"", "intensity=\"NaN\""),
            "line 5",
        ),
        (good.replace("role=\"fill\"", "role=\"rim\""), "rim"),
        (good.replace("size=\"0.625\"", "size=\"-0.5\""), "size -0.5"),
        (good.replace("</Alternative>", ""), "line"),
        (good.replace("rank=\"1\"", "rank=\"2\""), "ranks"),
        (
            "<?xml version=\"1.0\"?>\n<Rig version=\"1\"/>".into(),
            "no rig",
        ),
    ];
    for (text, needle) in cases {
        let e = rig::xml::read(&text).unwrap_err().to_string();
        assert!(e.contains(needle), "{e:?} should mention {needle:?}");
    }
}

/// Read a written glTF with the gltf crate and compare it to the rig.
fn check_gltf_rig(bytes: &[u8], scene_index: usize, expected: &Rig) {
    let g = gltf::Gltf::from_slice(bytes).expect("gltf crate reads the output");
    let sc = g.scenes().nth(scene_index).unwrap();
    let group = sc
        .nodes()
        .find(|n| {
            n.name()
                .is_some_and(|x| x.starts_with("alternative_") || x == "rig")
        })
        .unwrap();
    let nodes: Vec<gltf::Node> = group.children().collect();
    assert_eq!(nodes.len(), expected.lights.len());
    for (node, l) in nodes.iter().zip(&expected.lights) {
        assert_eq!(node.name(), Some(l.name.as_str()));
        let (t, r, _) = node.transform().decomposed();
        let pos = Vec3::new(t[0].into(), t[1].into(), t[2].into());
        assert!(pos.distance(l.position) < 1e-5, "{} position", l.name);
        let q = Quat {
            x: r[0].into(),
            y: r[1].into(),
            z: r[2].into(),
            w: r[3].into(),
        };
        let aim = q
            .forward()
            .dot((l.target - pos).normalized())
            .clamp(-1.0, 1.0);
        assert!(
            aim.acos().to_degrees() < 0.5,
            "{} aims {}° off",
            l.name,
            aim.acos().to_degrees()
        );
        let gl = node.light().unwrap();
        // Physical: candela = lux at the target x distance squared; lux for a directional.
        let want = match l.kind {
            LightKind::Directional => l.illuminance,
            _ => l.illuminance * (l.position - l.target).length().powi(2),
        };
        let got = f64::from(gl.intensity());
        assert!(
            (got - want).abs() < 1e-5 * want,
            "{}: {got} for {want}",
            l.name
        );
        for (c, want) in gl.color().iter().zip(l.colour) {
            assert!((f64::from(*c) - want).abs() < 1e-6);
        }
        // The emitter's diameter rides in the node's extras (KHR_lights_punctual has none).
        let extras: Value = node
            .extras()
            .as_ref()
            .map(|e| serde_json::from_str(e.get()).unwrap())
            .unwrap_or(Value::Null);
        match extras.get("areaSize").and_then(Value::as_f64) {
            Some(d) => assert!((d - l.size).abs() < 1e-9, "{}: areaSize {d}", l.name),
            None => assert_eq!(l.size, 0.0, "{}: no areaSize", l.name),
        }
        match (gl.kind(), l.kind) {
            (
                gltf::khr_lights_punctual::Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                },
                LightKind::Spot,
            ) => {
                let full = 2.0 * f64::from(outer_cone_angle).to_degrees();
                assert!(
                    (full - l.spot_angle).abs() < 1e-4,
                    "{full} vs {}",
                    l.spot_angle
                );
                assert!(inner_cone_angle < outer_cone_angle);
                assert!(f64::from(outer_cone_angle) <= PI / 2.0);
                // No range: the physical levels already fall off by inverse square, and
                // viewers disagree on a range (Blender ignores it, three.js cuts at it).
                assert!(gl.range().is_none());
            }
            (gltf::khr_lights_punctual::Kind::Point, LightKind::Point) => {
                assert!(gl.range().is_none());
            }
            (gltf::khr_lights_punctual::Kind::Directional, LightKind::Directional) => {
                assert!(gl.range().is_none());
            }
            _ => panic!("{}: light type changed", l.name),
        }
    }
}

#[test]
fn static_rig_gltf_and_glb_validate_and_read_back() {
    let s = scene::cornell_box();
    let r = three_point(&s, 0.0);
    let d = doc(RigContent::Alternatives(vec![r.clone()]));
    let dir = tempfile::tempdir().unwrap();
    let gltf_path = dir.path().join("rig.gltf");
    let text = rig::gltf::write_gltf(&s, &d).unwrap();
    std::fs::write(&gltf_path, &text).unwrap();
    let report = khronos_validate(&gltf_path);
    assert_eq!(report["info"]["hasDefaultScene"], true);
    check_gltf_rig(text.as_bytes(), 0, &r);

    let glb_path = dir.path().join("rig.glb");
    let glb = rig::gltf::write_glb(&s, &d).unwrap();
    std::fs::write(&glb_path, &glb).unwrap();
    let report = khronos_validate(&glb_path);
    assert_eq!(report["mimeType"], "model/gltf-binary");
    check_gltf_rig(&glb, 0, &r);
    // The renderer reads each light's size back from the file (the fill's 0.625 m).
    let rs = elumination::render::RenderScene::from_gltf_slice(&glb, None).unwrap();
    for l in &r.lights {
        let got = rs.lights.iter().find(|x| x.name == l.name).unwrap();
        assert!(
            (f64::from(got.size) - l.size).abs() < 1e-6,
            "{}: {}",
            l.name,
            got.size
        );
    }

    // The written file reads back as a scene: the same set, cameras and storyboard, with
    // the rig's lights added to the scene's own.
    for path in [&gltf_path, &glb_path] {
        let back = scene::load(path).unwrap();
        assert_eq!(back.bodies.len(), s.bodies.len());
        for (a, b) in s.bodies.iter().zip(&back.bodies) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.kind, b.kind);
            assert_eq!(a.surface, b.surface);
            assert!(a.position.distance(b.position) < 1e-5);
            assert!(a.dimension.distance(b.dimension) < 1e-5);
        }
        assert_eq!(back.storyboard, s.storyboard);
        assert_eq!(back.lights.len(), s.lights.len() + r.lights.len());
        let active = back.active_camera().unwrap();
        assert_eq!(active.name, "cam_main");
        assert!((active.yfov - 40.0).abs() < 1e-4);
    }
}

#[test]
fn alternatives_become_scenes_best_first() {
    let s = scene::cornell_box();
    let rigs = vec![
        three_point(&s, 0.0),
        three_point(&s, 0.25),
        three_point(&s, 0.5),
    ];
    let d = doc(RigContent::Alternatives(rigs.clone()));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("alternatives.gltf");
    let text = rig::gltf::write_gltf(&s, &d).unwrap();
    std::fs::write(&path, &text).unwrap();
    khronos_validate(&path);
    let g = gltf::Gltf::from_slice(text.as_bytes()).unwrap();
    assert_eq!(g.scenes().count(), 3);
    assert_eq!(g.default_scene().unwrap().index(), 0);
    for (i, r) in rigs.iter().enumerate() {
        check_gltf_rig(text.as_bytes(), i, r);
        let extras: Value =
            serde_json::from_str(g.scenes().nth(i).unwrap().extras().as_ref().unwrap().get())
                .unwrap();
        assert_eq!(extras["rank"], i + 1);
    }
}

/// Decode a float accessor of a `.gltf` with an embedded data: URI buffer (independent of
/// the writer's code: plain base64 and little-endian reads).
fn accessor_floats(root: &Value, index: usize) -> Vec<f32> {
    let acc = &root["accessors"][index];
    let view = &root["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
    let uri = root["buffers"][0]["uri"].as_str().unwrap();
    let b64 = uri.split_once("base64,").unwrap().1;
    let bytes = crate::support::decode_base64(b64);
    let off = view["byteOffset"].as_u64().unwrap_or(0) as usize
        + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
    let comps = match acc["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC3" => 3,
        "VEC4" => 4,
        t => panic!("{t}"),
    };
    let n = acc["count"].as_u64().unwrap() as usize * comps;
    (0..n)
        .map(|i| {
            let p = off + 4 * i;
            f32::from_le_bytes(bytes[p..p + 4].try_into().unwrap())
        })
        .collect()
}

#[test]
fn track_animates_lights_and_steps_at_cuts() {
    let s = scene::cornell_box();
    let t = track(&s);
    let d = doc(RigContent::Track(t.clone()));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("track.gltf");
    let text = rig::gltf::write_gltf(&s, &d).unwrap();
    std::fs::write(&path, &text).unwrap();
    khronos_validate(&path);
    let glb_path = dir.path().join("track.glb");
    std::fs::write(&glb_path, rig::gltf::write_glb(&s, &d).unwrap()).unwrap();
    khronos_validate(&glb_path);

    let root: Value = serde_json::from_str(&text).unwrap();
    let used: Vec<&str> = root["extensionsUsed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(used.contains(&"KHR_animation_pointer") && used.contains(&"KHR_lights_punctual"));
    let anim = &root["animations"][0];
    let channels = anim["channels"].as_array().unwrap();
    let samplers = anim["samplers"].as_array().unwrap();
    let key_node = root["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .position(|n| n["name"] == "key")
        .unwrap();
    let key_light = root["nodes"][key_node]["extensions"]["KHR_lights_punctual"]["light"]
        .as_u64()
        .unwrap();
    let find = |pred: &dyn Fn(&Value) -> bool| {
        let ch = channels.iter().find(|c| pred(&c["target"])).unwrap();
        let s = &samplers[ch["sampler"].as_u64().unwrap() as usize];
        (
            accessor_floats(&root, s["input"].as_u64().unwrap() as usize),
            accessor_floats(&root, s["output"].as_u64().unwrap() as usize),
        )
    };
    let (times, translation) =
        find(&|t: &Value| t["node"] == key_node && t["path"] == "translation");
    let pointer = format!("/extensions/KHR_lights_punctual/lights/{key_light}/intensity");
    let (itimes, intensity) =
        find(&|t: &Value| t["extensions"]["KHR_animation_pointer"]["pointer"] == pointer.as_str());
    assert_eq!(times, itimes);
    // Keys at 0, 0.5, 1.0, [hold 1.249], [cut 1.25], 1.5, 2.0.
    let expect_t = [0.0f32, 0.5, 1.0, 1.249, 1.25, 1.5, 2.0];
    assert_eq!(times.len(), expect_t.len());
    for (a, b) in times.iter().zip(expect_t) {
        assert!((a - b).abs() < 1e-6, "{times:?}");
    }
    // Before the cut the key holds key 2's state; from the cut it has key 3's.
    // Each sample is the candela of its key's illuminance at its key's distance.
    let candela = |k: usize| {
        let l = &t.keys[k].1.lights[0];
        l.illuminance * (l.position - l.target).length().powi(2)
    };
    let close =
        |i: usize, k: usize| (f64::from(intensity[i]) - candela(k)).abs() < 1e-4 * candela(k);
    assert!(close(2, 2) && close(3, 2), "{intensity:?}");
    assert!(close(4, 3) && close(5, 3), "{intensity:?}");
    assert!(candela(3) > candela(2));
    let key_x = |i: usize| f64::from(translation[3 * i]);
    assert!((key_x(3) - t.keys[2].1.lights[0].position.x).abs() < 1e-6);
    assert!((key_x(4) - t.keys[3].1.lights[0].position.x).abs() < 1e-6);
    // Spot cone animates too.
    let outer_ptr =
        format!("/extensions/KHR_lights_punctual/lights/{key_light}/spot/outerConeAngle");
    let (_, outer) = find(&|t: &Value| {
        t["extensions"]["KHR_animation_pointer"]["pointer"] == outer_ptr.as_str()
    });
    assert!((2.0 * f64::from(outer[0]).to_degrees() - 40.0).abs() < 1e-4);
    assert!((2.0 * f64::from(outer[6]).to_degrees() - 60.0).abs() < 1e-4);
    // The animated file still reads as a scene (animations are not needed for that).
    let back = scene::load(&path).unwrap();
    assert_eq!(back.lights.len(), s.lights.len() + 3);
}

#[test]
fn table16_lists_each_added_light() {
    let s = scene::cornell_box();
    let d = doc(RigContent::Alternatives(vec![three_point(&s, 0.0)]));
    let t = rig::report::table16(&d);
    let lines: Vec<&str> = t.lines().collect();
    // Two header lines, three lights, then the fit's residuals in words.
    assert_eq!(lines.len(), 2 + 3 + 1, "{t}");
    assert!(
        lines[5].contains(
            "fit: direction 12.5 deg, off axis 4.2 deg, -0.38 EV, colour 2.5 deg, hardness -0.12"
        ) && lines[5].contains("scene lights x0.500"),
        "{t}"
    );
    // The sized fill says how wide its disk is (0.625 m, exact in binary: "0.62"); the
    // point key says nothing.
    assert!(
        lines[3].contains("fill") && lines[3].ends_with("disk 0.62 m"),
        "{t}"
    );
    assert!(!lines[2].contains("disk"), "{t}");
    assert!(lines[1].contains("Spot Angle") && lines[1].contains("Intensity"));
    // Key at internal (-1.2, 1.9, 0.4): Unity (-1.200, 1.900, -0.400).
    assert!(
        lines[2].contains("key") && lines[2].contains("(-1.200, 1.900, -0.400)"),
        "{t}"
    );
    assert!(
        lines[2].contains("63.20537") && lines[2].contains("15.36"),
        "{t}"
    );
}

#[test]
fn validator_script_fails_on_a_broken_file() {
    // The same rig with its light's spot cone made invalid (outer > pi/2) and a node
    // pointing at a missing mesh: the script must exit non-zero and report errors, so the
    // passes above mean something.
    let s = scene::cornell_box();
    let d = doc(RigContent::Alternatives(vec![three_point(&s, 0.0)]));
    let mut root: Value = serde_json::from_str(&rig::gltf::write_gltf(&s, &d).unwrap()).unwrap();
    root["extensions"]["KHR_lights_punctual"]["lights"][1]["spot"]["outerConeAngle"] =
        serde_json::json!(2.0);
    root["nodes"][0]["mesh"] = serde_json::json!(999);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.gltf");
    std::fs::write(&path, serde_json::to_vec(&root).unwrap()).unwrap();
    let (status, report) = khronos_report(&path);
    assert_eq!(status.code(), Some(1));
    assert!(
        report["issues"]["numErrors"].as_u64().unwrap() >= 2,
        "{report:#}"
    );
}
