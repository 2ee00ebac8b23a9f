//! The asymmetric scene: a light on the character's left, as the camera sees it, stays on
//! the left in every format: scene XML (Unity, left-handed), the internal frame, the scene
//! XML written back, glTF (right-handed), rig XML (Unity) and rig glTF.
//!
//! Each format is checked with its own convention's maths: in Unity's left-handed frame the
//! camera looks down local +Z and `right = up × forward`; in the right-handed frames it
//! looks down local -Z and `right = forward × up`.

use elumination::geometry::{Quat, Vec3};
use elumination::protocol::Setup;
use elumination::rig::{self, Rig, RigContent, RigDocument, RigLight, Role};
use elumination::scene::{self, unity, LightKind};

/// Camera yawed 30 degrees and pitched 10 down so no axis lines up with the view; the
/// character slightly right of centre; `lgt_left` 1.5 m to the camera's left of it (in
/// Unity: char - 1.5 * right, right = (cos 30, 0, -sin 30)), `lgt_right` to the right.
const SCENE: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Scene name="asymmetric" convention="unity">
  <Object name="char_a"><Position x="0.5" y="0.85" z="0.5"/><Dimension x="0.5" y="1.7" z="0.3"/></Object>
  <Object name="cam_main" active="true" fieldOfView="50">
    <Position x="-1.5" y="1.6" z="-3"/><Rotation x="10" y="30" z="0"/>
  </Object>
  <Object name="lgt_left" type="point" intensity="3"><Position x="-0.799038" y="2" z="1.25"/></Object>
  <Object name="lgt_right" type="point" intensity="1"><Position x="1.799038" y="2" z="-0.25"/></Object>
</Scene>
"#;

/// Horizontal image coordinate (tan of the angle right of the view axis).
fn image_x(d: Vec3, fwd: Vec3, right: Vec3) -> f64 {
    assert!(d.dot(fwd) > 0.0, "behind the camera");
    d.dot(right) / d.dot(fwd)
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    a.cross(b)
}

/// Unity frame: numbers as written in a Unity-convention file.
fn unity_side(cam_pos: Vec3, cam_euler: Vec3, char_pos: Vec3, light_pos: Vec3) -> f64 {
    let q = unity::euler_to_unity_quat(cam_euler);
    let fwd = q.rotate(Vec3::Z);
    let up = q.rotate(Vec3::Y);
    let right = cross(up, fwd);
    image_x(light_pos - cam_pos, fwd, right) - image_x(char_pos - cam_pos, fwd, right)
}

/// Right-handed frame (internal, glTF).
fn rh_side(cam_pos: Vec3, cam_rot: Quat, char_pos: Vec3, light_pos: Vec3) -> f64 {
    let fwd = cam_rot.rotate(-Vec3::Z);
    let up = cam_rot.rotate(Vec3::Y);
    let right = cross(fwd, up);
    image_x(light_pos - cam_pos, fwd, right) - image_x(char_pos - cam_pos, fwd, right)
}

fn xyz(node: roxmltree::Node, tag: &str) -> Vec3 {
    let n = node.children().find(|c| c.has_tag_name(tag)).unwrap();
    let f = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    Vec3::new(f("x"), f("y"), f("z"))
}

fn object<'a>(doc: &'a roxmltree::Document, name: &str) -> roxmltree::Node<'a, 'a> {
    doc.descendants()
        .find(|n| n.attribute("name") == Some(name))
        .unwrap()
}

/// (left, right) sides in a Unity-convention XML read with roxmltree.
fn sides_in_unity_xml(text: &str, left: &str, right: &str) -> (f64, f64) {
    let doc = roxmltree::Document::parse(text).unwrap();
    let scene_doc = roxmltree::Document::parse(SCENE).unwrap();
    let cam = object(&scene_doc, "cam_main");
    let ch = object(&scene_doc, "char_a");
    let pos = |n: &str| xyz(object(&doc, n), "Position");
    let side = |n: &str| {
        unity_side(
            xyz(cam, "Position"),
            xyz(cam, "Rotation"),
            xyz(ch, "Position"),
            pos(n),
        )
    };
    (side(left), side(right))
}

#[test]
fn left_stays_left_in_every_format() {
    // 1. The source file, in Unity's own maths.
    let (l, r) = sides_in_unity_xml(SCENE, "lgt_left", "lgt_right");
    assert!(l < -0.1 && r > 0.1, "source: {l} {r}");

    // 2. The internal frame.
    let s = scene::from_xml_str(SCENE).unwrap();
    let cam = s.active_camera().unwrap();
    let ch = s.main_character().unwrap().position;
    let side = |name: &str| {
        let l = s.lights.iter().find(|l| l.name == name).unwrap();
        rh_side(cam.position, cam.rotation, ch, l.position)
    };
    assert!(side("lgt_left") < -0.1 && side("lgt_right") > 0.1);
    // The same image coordinates as in Unity: the mirror keeps the picture.
    assert!((side("lgt_left") - l).abs() < 1e-9 && (side("lgt_right") - r).abs() < 1e-9);

    // 3. Scene XML written back, read with roxmltree in Unity's maths.
    let written = scene::to_xml_string(&s);
    let doc = roxmltree::Document::parse(&written).unwrap();
    let cam_node = object(&doc, "cam_main");
    let ch_node = object(&doc, "char_a");
    for (name, sign) in [("lgt_left", -1.0), ("lgt_right", 1.0)] {
        let v = unity_side(
            xyz(cam_node, "Position"),
            xyz(cam_node, "Rotation"),
            xyz(ch_node, "Position"),
            xyz(object(&doc, name), "Position"),
        );
        assert!(v * sign > 0.1, "scene XML {name}: {v}");
    }

    // 4. glTF scene, read with the gltf crate in right-handed maths.
    let gltf_text = rig::gltf::scene_to_gltf(&s, "test").unwrap();
    let g = gltf::Gltf::from_slice(gltf_text.as_bytes()).unwrap();
    let node = |name: &str| g.nodes().find(|n| n.name() == Some(name)).unwrap();
    let trs = |name: &str| {
        let (t, r, _) = node(name).transform().decomposed();
        (
            Vec3::new(t[0].into(), t[1].into(), t[2].into()),
            Quat {
                x: r[0].into(),
                y: r[1].into(),
                z: r[2].into(),
                w: r[3].into(),
            },
        )
    };
    let (cp, cr) = trs("cam_main");
    let (chp, _) = trs("char_a");
    let gl = |n: &str| rh_side(cp, cr, chp, trs(n).0);
    assert!(gl("lgt_left") < -0.1 && gl("lgt_right") > 0.1);

    // 5. Rig XML: a key on the left and a fill on the right, read with roxmltree.
    let mk = |name: &str, role: Role, from: &str| {
        let p = s.lights.iter().find(|l| l.name == from).unwrap().position;
        RigLight {
            name: name.into(),
            role,
            kind: LightKind::Spot,
            intensity: 10.0,
            range: 3.0,
            spot_angle: 45.0,
            illuminance: 358.8,
            colour: [1.0, 1.0, 1.0],
            position: p,
            rotation: Quat::look_rotation(ch - p, Vec3::Y),
            target: ch,
            size: 0.0,
        }
    };
    let d = RigDocument {
        scene: "asymmetric".into(),
        source: "test".into(),
        content: RigContent::Alternatives(vec![Rig {
            setup: Setup::ThreePoint {
                key_fill_ratio: 2.0,
            },
            lights: vec![
                mk("key", Role::Key, "lgt_left"),
                mk("fill", Role::Fill, "lgt_right"),
            ],
            score: 0.0,
            fit: None,
        }]),
    };
    let rig_xml = rig::xml::write(&d);
    let (l, r) = sides_in_unity_xml(&rig_xml, "key", "fill");
    assert!(l < -0.1 && r > 0.1, "rig XML: {l} {r}");
    // And the Unity rotation of each light aims its +Z at the character.
    let rx = roxmltree::Document::parse(&rig_xml).unwrap();
    let key = object(&rx, "key");
    let fwd = unity::euler_to_unity_quat(xyz(key, "Rotation")).rotate(Vec3::Z);
    let want = (xyz(key, "Target") - xyz(key, "Position")).normalized();
    assert!(fwd.dot(want) > 1.0 - 1e-9);

    // 6. Rig glTF.
    let text = rig::gltf::write_gltf(&s, &d).unwrap();
    let g = gltf::Gltf::from_slice(text.as_bytes()).unwrap();
    let pos = |name: &str| {
        let n = g.nodes().find(|n| n.name() == Some(name)).unwrap();
        let t = n.transform().decomposed().0;
        Vec3::new(t[0].into(), t[1].into(), t[2].into())
    };
    assert!(rh_side(cp, cr, chp, pos("key")) < -0.1);
    assert!(rh_side(cp, cr, chp, pos("fill")) > 0.1);
}

#[test]
fn unity_to_internal_conversion_is_a_mirror_in_z() {
    // Asymmetric values: every component different, so a swapped or missed sign shows.
    let s = scene::from_xml_str(SCENE).unwrap();
    let cam = s.active_camera().unwrap();
    assert!(cam.position.distance(Vec3::new(-1.5, 1.6, 3.0)) < 1e-12);
    // Unity forward of Euler (10, 30, 0): (cos10 sin30, -sin10, cos10 cos30); internal
    // negates z.
    let (s10, c10) = 10f64.to_radians().sin_cos();
    let (s30, c30) = 30f64.to_radians().sin_cos();
    let want = Vec3::new(c10 * s30, -s10, -(c10 * c30));
    assert!(
        cam.rotation.forward().distance(want) < 1e-12,
        "{:?}",
        cam.rotation.forward()
    );
    // Quaternion map (x, y, z, w) -> (-x, -y, z, w).
    let qu = unity::euler_to_unity_quat(Vec3::new(10.0, 30.0, 0.0));
    let qi = unity::rotation_from_unity(qu);
    assert_eq!((qi.x, qi.y, qi.z, qi.w), (-qu.x, -qu.y, qu.z, qu.w));
    assert_eq!(unity::rotation_to_unity(qi), qu);
}
