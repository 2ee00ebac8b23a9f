//! The bundled scene fixtures load, validate and hold the paper's numbers.

use elumination::geometry::Vec3;
use elumination::scene::{self, LightKind, ObjectKind};

use crate::support::fixture;

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-9
}

#[test]
fn the_bundled_default_is_the_room_with_a_bust() {
    let bytes = std::fs::read(fixture("scenes/default-set/default-set.glb")).unwrap();
    assert_eq!(scene::DEFAULT_SCENE_GLB, &bytes[..]);
    let s = scene::default_scene();
    s.validate().unwrap();
    let (from_file, _) = scene::read(&fixture("scenes/default-set/default-set.glb")).unwrap();
    assert_eq!(s.bodies, from_file.bodies);
    assert_eq!(s.cameras, from_file.cameras);
    // One character, the bust, in front of the camera; no lights of its own.
    let names: Vec<&str> = s.characters().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["char_bust"]);
    assert!(s.lights.is_empty(), "{:?}", s.lights);
    assert_eq!(s.cameras.len(), 1);
    let bust = s.main_character().unwrap().bounds();
    // The head's top is about 1.8 m up (the head's centre at 1.58 m in make_default_set.py).
    assert!((1.6..2.0).contains(&bust.max.y), "{bust:?}");
    // The bust has a face: at least 500 triangles in the render's mesh.
    let rs =
        elumination::render::RenderScene::from_gltf_slice(scene::DEFAULT_SCENE_GLB, None).unwrap();
    assert!(rs.triangle_count() > 10_000, "{}", rs.triangle_count());
}

#[test]
fn the_cornell_box_fixture_is_bundled() {
    let s = scene::load(&fixture("scenes/cornell-box.xml")).unwrap();
    assert_eq!(s, scene::cornell_box());
    assert_eq!(
        scene::CORNELL_BOX_XML,
        std::fs::read_to_string(fixture("scenes/cornell-box.xml")).unwrap()
    );
    let planes = s
        .bodies
        .iter()
        .filter(|b| b.kind == ObjectKind::Plane)
        .count();
    assert_eq!(planes, 5);
    assert_eq!(s.characters().count(), 1);
    assert_eq!(s.cameras.len(), 1);
    assert_eq!(s.lights.len(), 1);
    // The room is the planes' box: x in [-2, 2], y in [0, 3], Unity z in [-2, 2].
    let b = s.bounds();
    assert!(close(b.min, Vec3::new(-2.0, 0.0, -2.0)), "{b:?}");
    assert!(close(b.max, Vec3::new(2.0, 3.0, 2.0)), "{b:?}");
    // The character is inside the room, the camera outside its open side.
    let ch = s.main_character().unwrap();
    assert!(b.contains(ch.position));
    assert!(!b.contains(s.active_camera().unwrap().position));
    // The camera looks into the room (internal -Z is Unity +Z, towards the back wall).
    let f = s.active_camera().unwrap().rotation.forward();
    assert!(f.z < -0.99, "{f:?}");
}

#[test]
fn spice_scene2_holds_the_papers_values() {
    let s = scene::load(&fixture("scenes/spice-scene2.xml")).unwrap();
    let light = s.lights.iter().find(|l| l.name == "lgt_top").unwrap();
    // Unity (-2.76, 5.28, -0.33) is internal (-2.76, 5.28, 0.33).
    assert!(close(light.position, Vec3::new(-2.76, 5.28, 0.33)));
    assert_eq!(light.intensity, 8.0);
    assert_eq!(light.kind, LightKind::Point);
    let boy = s.bodies.iter().find(|b| b.name == "char_boy").unwrap();
    assert!(close(boy.position, Vec3::new(0.053, 0.649, -0.273)));
    assert_eq!(boy.emotion, Some(55.0));
    let rabbit = s.bodies.iter().find(|b| b.name == "char_rabbit").unwrap();
    assert_eq!(rabbit.emotion, Some(75.0));
    // The rabbit's pivot (-4.5, 0.03, 0.51) is the bottom centre of its box.
    let rb = rabbit.bounds();
    assert!((rb.min.y - 0.03).abs() < 1e-9);
    assert!((rabbit.position.x + 4.5).abs() < 1e-12 && (rabbit.position.z + 0.51).abs() < 1e-12);
    assert_eq!(
        s.bodies
            .iter()
            .filter(|b| b.kind == ObjectKind::Support && b.name.contains("mushroom"))
            .count(),
        3
    );
    assert_eq!(s.default_surface.colour, 82.473);
    assert_eq!(s.default_surface.gloss, 65.0);
    assert_eq!(s.default_surface.smoothness, 60.0);
    let sb = s.storyboard;
    assert_eq!(sb.situation, Some(50.0));
    assert_eq!(sb.point_of_view, Some(40.0));
    assert_eq!(sb.current_intensity, Some(30.0));
    assert_eq!(sb.camera_distance, Some(45.0));
    // Stated values are not overridden by the derivation.
    assert_eq!(s.derived_storyboard(), sb);
    // Everything sits inside the room of planes.
    let room = s.bounds();
    for b in &s.bodies {
        assert!(room.contains(b.position), "{} outside the room", b.name);
    }
    assert!(room.contains(light.position));
}

#[test]
fn cornell_box_storyboard_is_derived() {
    let s = scene::cornell_box();
    assert_eq!(s.storyboard.point_of_view, None);
    assert_eq!(s.storyboard.camera_distance, None);
    let d = s.derived_storyboard();
    // Camera pitched 5 degrees down: (90 - 5) / 180 * 100.
    let pov = d.point_of_view.unwrap();
    assert!((pov - 85.0 / 1.8).abs() < 1e-9, "{pov}");
    // 5.5 m along the axis (cos 5 deg) with a 40 degree lens frames about 3.99 m: 2.35
    // figure heights, between a long shot and an extreme long shot.
    let cd = d.camera_distance.unwrap();
    assert!(cd > 0.0 && cd < 100.0 / 6.0, "{cd}");
    assert_eq!(d.current_intensity, None);
}

#[test]
fn camera_distance_is_derived_per_character() {
    let mut s = scene::cornell_box();
    let mut far = s.main_character().unwrap().clone();
    far.name = "char_far".into();
    far.position.z -= 1.0; // deeper into the room, away from the camera
    s.bodies.push(far);
    let near = s.bodies.iter().find(|b| b.name == "char_figure").unwrap();
    let far = s.bodies.iter().find(|b| b.name == "char_far").unwrap();
    let dn = s.derived_storyboard_for(near).camera_distance.unwrap();
    let df = s.derived_storyboard_for(far).camera_distance.unwrap();
    assert!(df < dn, "{df} !< {dn}");
    // The scene-level derivation uses the main character (the first).
    assert_eq!(s.derived_storyboard().camera_distance, Some(dn));
    // Point of view does not depend on the character.
    assert_eq!(
        s.derived_storyboard_for(near).point_of_view,
        s.derived_storyboard_for(far).point_of_view
    );
}
