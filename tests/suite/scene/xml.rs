//! Native scene XML: round trips, the reader's rules, and one clear error per bad input.

use elumination::geometry::Vec3;
use elumination::scene::{self, LightKind, ObjectKind, SceneError};

use crate::support::fixture;

const MINIMAL: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Scene name="minimal">
  <Object name="char_a">
    <Position x="0" y="1" z="0"/>
    <Dimension x="0.5" y="2" z="0.5"/>
  </Object>
  <Object name="cam_only">
    <Position x="0" y="1" z="-4"/>
  </Object>
</Scene>
"#;

fn same_rotation(a: elumination::geometry::Quat, b: elumination::geometry::Quat) -> bool {
    [Vec3::X, Vec3::Y, Vec3::Z]
        .iter()
        .all(|&v| a.rotate(v).distance(b.rotate(v)) < 1e-9)
}

#[test]
fn fixtures_round_trip_through_the_writer() {
    for name in ["cornell-box.xml", "spice-scene2.xml", "studio.xml"] {
        let path = fixture("scenes").join(name);
        let a = scene::load(&path).unwrap();
        let text = scene::to_xml_string(&a);
        assert!(text.starts_with("<?xml"));
        // An independent parser accepts it.
        roxmltree::Document::parse(&text).unwrap();
        let b = scene::from_xml_str(&text).unwrap();
        assert_eq!(a.name, b.name);
        assert_eq!(a.storyboard, b.storyboard);
        assert_eq!(a.default_surface, b.default_surface);
        assert_eq!(a.bodies.len(), b.bodies.len());
        for (x, y) in a.bodies.iter().zip(&b.bodies) {
            assert_eq!(x.name, y.name);
            assert_eq!(x.kind, y.kind);
            assert_eq!(x.position, y.position);
            assert_eq!(x.dimension, y.dimension);
            assert_eq!(x.surface, y.surface);
            assert_eq!(x.emotion, y.emotion);
            assert!(same_rotation(x.rotation, y.rotation), "{}", x.name);
        }
        assert_eq!(a.cameras.len(), b.cameras.len());
        for (x, y) in a.cameras.iter().zip(&b.cameras) {
            assert_eq!((&x.name, x.active, x.yfov), (&y.name, y.active, y.yfov));
            assert_eq!(x.position, y.position);
            assert!(same_rotation(x.rotation, y.rotation));
        }
        for (x, y) in a.lights.iter().zip(&b.lights) {
            assert_eq!(x.name, y.name);
            assert_eq!(x.kind, y.kind);
            assert_eq!(x.intensity, y.intensity);
            assert_eq!(x.range, y.range);
            assert_eq!(x.spot_angle, y.spot_angle);
            assert_eq!(x.colour, y.colour);
            assert_eq!(x.position, y.position);
            assert!(same_rotation(x.rotation, y.rotation));
        }
        // Writing is stable: the second write equals the first.
        assert_eq!(scene::to_xml_string(&b), text, "{name}");
    }
}

#[test]
fn reader_rules() {
    // A lone camera with no `active` attribute is the active one; Rotation defaults to
    // identity (looking down Unity +Z = internal -Z).
    let s = scene::from_xml_str(MINIMAL).unwrap();
    let cam = s.active_camera().unwrap();
    assert_eq!(cam.name, "cam_only");
    assert_eq!(cam.yfov, 60.0);
    assert!(cam.rotation.forward().distance(Vec3::new(0.0, 0.0, -1.0)) < 1e-12);
    assert!(cam.position.distance(Vec3::new(0.0, 1.0, 4.0)) < 1e-12);

    // Tags override prefixes; ui_ objects are skipped; shot size names; hex colours are
    // sRGB; a spot without range/spotAngle gets Unity's defaults; camera pointOfView
    // fills the storyboard.
    let text = r##"<Scene>
      <Storyboard shotSize="close-up"/>
      <Object name="hero" tag="Character"><Position x="0" y="1" z="0"/><Dimension x="1" y="2" z="1"/></Object>
      <Object name="char_statue" tag="support"><Position x="2" y="1" z="0"/><Dimension x="1" y="2" z="1"/></Object>
      <Object name="ui_hud"><Position x="0" y="0" z="0"/></Object>
      <Object name="cam_1" active="true" pointOfView="35"><Position x="0" y="1" z="-4"/></Object>
      <Object name="cam_2" active="false"><Position x="0" y="1" z="-8"/></Object>
      <Object name="lgt_s" type="Spot" intensity="2"><Position x="0" y="3" z="0"/><Colour hex="#808080"/></Object>
    </Scene>"##;
    let s = scene::from_xml_str(text).unwrap();
    assert_eq!(s.bodies.len(), 2);
    assert_eq!(s.bodies[0].kind, ObjectKind::Character);
    assert_eq!(s.bodies[1].kind, ObjectKind::Support);
    assert_eq!(s.storyboard.camera_distance, Some(400.0 / 6.0));
    assert_eq!(s.storyboard.point_of_view, Some(35.0));
    assert_eq!(s.active_camera().unwrap().name, "cam_1");
    let l = &s.lights[0];
    assert_eq!(l.kind, LightKind::Spot);
    assert_eq!((l.range, l.spot_angle), (Some(10.0), Some(30.0)));
    // sRGB 128/255 is linear 0.2158605.
    assert!((l.colour[0] - 0.215_860_5).abs() < 1e-6);

    // Entities, comments and processing instructions are fine.
    let s = scene::from_xml_str(&MINIMAL.replace(
        "  <Object name=\"cam_only\">",
        "  <!-- the <only> camera -->\n  <?editor keep?>\n  <Object name=\"cam_only\">",
    ))
    .unwrap();
    assert_eq!(s.cameras.len(), 1);
    let s = scene::from_xml_str(&MINIMAL.replace("name=\"minimal\"", "name=\"R&amp;D\"")).unwrap();
    assert_eq!(s.name, "R&D");
    let round = scene::from_xml_str(&scene::to_xml_string(&s)).unwrap();
    assert_eq!(round.name, "R&D");
}

fn error_of(text: &str) -> SceneError {
    scene::from_xml_str(text).unwrap_err()
}

#[test]
fn bad_input_gives_one_clear_error_each() {
    // Malformed XML: the line of the fault.
    let broken = MINIMAL.replace(
        "</Object>\n  <Object name=\"cam_only\">",
        "</Objet>\n  <Object name=\"cam_only\">",
    );
    match error_of(&broken) {
        SceneError::Xml { line, message } => {
            assert_eq!(line, 6, "{message}");
        }
        e => panic!("{e:?}"),
    }
    let e = error_of("<Scene>\n<Object name=\"char_a\">\n").to_string();
    assert!(e.starts_with("line 3"), "{e}");

    // Unknown attributes and elements are typos worth a line number.
    let e = error_of(&MINIMAL.replace("<Dimension x", "<Dimension w=\"1\" x")).to_string();
    assert!(e.starts_with("line 5:") && e.contains("'w'"), "{e}");
    let e = error_of(&MINIMAL.replace(
        "<Object name=\"char_a\">",
        "<Object name=\"char_a\"><Scale x=\"1\" y=\"1\" z=\"1\"/>",
    ))
    .to_string();
    assert!(e.contains("Scale") && e.contains("char_a"), "{e}");
    let e = error_of(&MINIMAL.replace("char_a", "hero")).to_string();
    assert!(e.contains("prefix"), "{e}");
    let e = error_of(&MINIMAL.replace("y=\"2\"", "y=\"tall\"")).to_string();
    assert!(e.starts_with("line 5:") && e.contains("tall"), "{e}");

    // NaN and infinity: their own error, with the line.
    for bad in ["NaN", "inf", "-infinity"] {
        match error_of(&MINIMAL.replace("z=\"-4\"", &format!("z=\"{bad}\""))) {
            SceneError::NonFinite { at, field, value } => {
                assert_eq!(at, "line 8");
                assert!(field.contains("Position"));
                assert_eq!(value, bad);
            }
            e => panic!("{e:?}"),
        }
    }

    // Cameras: none, none active, several active.
    let no_cam = MINIMAL.replace(
        "  <Object name=\"cam_only\">\n    <Position x=\"0\" y=\"1\" z=\"-4\"/>\n  </Object>\n",
        "",
    );
    assert!(matches!(error_of(&no_cam), SceneError::NoActiveCamera(_)));
    let inactive = MINIMAL.replace("name=\"cam_only\"", "name=\"cam_only\" active=\"false\"");
    let e = error_of(&inactive);
    assert!(matches!(e, SceneError::NoActiveCamera(_)), "{e:?}");
    let two = MINIMAL.replace(
        "</Scene>",
        "  <Object name=\"cam_b\" active=\"true\"><Position x=\"1\" y=\"1\" z=\"-4\"/></Object>\n</Scene>",
    );
    let e = error_of(&two.replace("name=\"cam_only\"", "name=\"cam_only\" active=\"true\""));
    match e {
        SceneError::SeveralActiveCameras(names) => assert_eq!(names, ["cam_only", "cam_b"]),
        e => panic!("{e:?}"),
    }
    // Two cameras, none marked: neither counts.
    assert!(matches!(
        error_of(&two.replace(" active=\"true\"", "")),
        SceneError::NoActiveCamera(_)
    ));

    // No character.
    let no_char = MINIMAL.replace("char_a", "supp_a");
    assert!(matches!(error_of(&no_char), SceneError::NoCharacter));

    // Out-of-range storyboard and surface values.
    let e = error_of(&MINIMAL.replace(
        "<Object name=\"char_a\">",
        "<Storyboard situation=\"120\"/><Object name=\"char_a\">",
    ));
    assert!(matches!(e, SceneError::OutOfRange { .. }), "{e:?}");
    let e = error_of(&MINIMAL.replace(
        "<Dimension",
        "<Surface colour=\"300\" gloss=\"1\" smoothness=\"1\"/><Dimension",
    ));
    assert!(e.to_string().contains("colour"), "{e}");
    let e = error_of(&MINIMAL.replace("y=\"2\"", "y=\"-2\""));
    assert!(matches!(e, SceneError::OutOfRange { .. }), "{e:?}");
    // Coordinates beyond 1000 km are a unit error.
    let e = error_of(&MINIMAL.replace("z=\"-4\"", "z=\"-4e7\""));
    match e {
        SceneError::OutOfRange { at, field, .. } => {
            assert_eq!((at.as_str(), field.as_str()), ("cam_only", "position.z"));
        }
        e => panic!("{e:?}"),
    }

    // Versions and conventions this build does not read.
    let e = error_of(&MINIMAL.replace("<Scene name", "<Scene version=\"2\" name")).to_string();
    assert!(e.contains("version 2"), "{e}");
    let e =
        error_of(&MINIMAL.replace("<Scene name", "<Scene convention=\"gltf\" name")).to_string();
    assert!(e.contains("convention"), "{e}");
    // Not a scene.
    let e = error_of("<Rig version=\"1\"/>").to_string();
    assert!(e.contains("<Scene>"), "{e}");
}

#[test]
fn loader_sniffs_content_not_extension() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scene.gltf"); // XML content under a glTF name
    std::fs::write(&p, MINIMAL).unwrap();
    assert_eq!(scene::load(&p).unwrap().name, "minimal");
    // A nameless scene is named after its file.
    let p = dir.path().join("my-set.xml");
    std::fs::write(&p, MINIMAL.replace(" name=\"minimal\"", "")).unwrap();
    assert_eq!(scene::load(&p).unwrap().name, "my-set");
    // UTF-8 byte order mark.
    let p = dir.path().join("bom.xml");
    std::fs::write(&p, format!("\u{feff}{MINIMAL}")).unwrap();
    assert!(scene::load(&p).is_ok());
    // Missing file: an I/O error whose Display is the cause only.
    let e = scene::load(&dir.path().join("absent.xml")).unwrap_err();
    assert!(matches!(e, SceneError::Io(_)));
    assert!(!e.to_string().contains("absent.xml"), "{e}");
}
