//! Placement on the scene fixtures (`fixtures/scenes/*.xml|gltf|glb`, plus a glTF written
//! from the SPICE scene 2 fixture and read back) with the shipped fuzzy systems.

use crate::support::fixture;
use crate::support::scenes::*;
use elumination::protocol::Setup;
use elumination::rig::Role;
use elumination::scene::{self, Scene};
use elumination::spice::{self, Options, Planner, Systems};
use std::path::PathBuf;

fn shipped() -> Systems<'static> {
    Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    }
}

/// Every scene fixture, plus SPICE scene 2 converted to glTF and loaded back.
fn scenes() -> Vec<(String, Scene)> {
    let mut out = Vec::new();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(fixture("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("xml" | "gltf" | "glb")
            )
        })
        .collect();
    paths.sort();
    assert!(paths.len() >= 2, "scene fixtures missing: {paths:?}");
    for p in paths {
        let s = scene::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        s.validate().unwrap();
        out.push((p.display().to_string(), s));
    }
    let scene2 = scene::load(&fixture("scenes/spice-scene2.xml")).unwrap();
    let gltf = elumination::rig::gltf::scene_to_gltf(&scene2, "test").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene2.gltf");
    std::fs::write(&path, gltf).unwrap();
    let back = scene::load(&path).unwrap();
    out.push(("spice-scene2 via glTF".into(), back));
    out
}

#[test]
fn every_light_is_valid_on_every_fixture() {
    for (name, s) in scenes() {
        let planner = Planner::new(&s, shipped(), Options::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        for setup in [three_point(2.5), Setup::CrossKeys] {
            for theta in [0.0, 60.0, 90.0, 180.0, 230.0, 270.0] {
                let a = analysis(theta, 0.7, setup);
                let p = planner
                    .rigs(&a)
                    .unwrap_or_else(|e| panic!("{name} theta {theta}: {e}"));
                let rig = &p.rigs[0];
                let wanted = match setup {
                    Setup::ThreePoint { .. } => 3,
                    Setup::CrossKeys => 2,
                } + planner.targets().len()
                    - 1;
                assert_eq!(rig.lights.len(), wanted, "{name}: {:?}", p.warnings);
                assert_rig_invariants(&s, &planner, rig);
            }
        }
    }
}

#[test]
fn key_side_follows_theta_on_every_fixture() {
    for (name, s) in scenes() {
        let planner = Planner::new(&s, shipped(), Options::default()).unwrap();
        let cam = planner.camera().clone();
        for (theta, axis, sign) in [
            (0.0, 0, 1.0),
            (90.0, 1, 1.0),
            (180.0, 0, -1.0),
            (270.0, 1, -1.0),
        ] {
            let p = planner
                .rigs(&analysis(theta, 0.8, three_point(2.0)))
                .unwrap();
            let key = &p.rigs[0].lights[0];
            assert_eq!(key.role, Role::Key);
            let (right, up) = image_offset(&cam, key.target, key.position);
            let along = if axis == 0 { right } else { up };
            assert!(
                along * sign > 0.0,
                "{name}: theta {theta}: key offset right {right}, up {up}"
            );
        }
    }
}

#[test]
fn intensity_is_needed_times_range_with_the_shipped_fis() {
    for (name, s) in scenes() {
        for range in [3.0, 2.5] {
            let options = Options {
                range,
                ..Options::default()
            };
            let planner = Planner::new(&s, shipped(), options).unwrap();
            let mut previous_fill = f64::INFINITY;
            for ratio in [1.0, 2.0, 3.5, 5.0] {
                let p = planner
                    .rigs(&analysis(40.0, 0.5, three_point(ratio)))
                    .unwrap();
                for l in &p.rigs[0].lights {
                    let t = planner
                        .targets()
                        .iter()
                        .find(|t| t.aim == l.target)
                        .unwrap();
                    let weight = match l.role {
                        Role::Fill => 1.0 / ratio,
                        Role::Back => elumination::spice::BACK_WEIGHT,
                        _ => 1.0,
                    };
                    let want = t.needed_intensity * weight * range;
                    assert!(
                        (l.intensity - want).abs() < 1e-9,
                        "{name}: {} {} vs {want}",
                        l.name,
                        l.intensity
                    );
                    assert_eq!(l.spot_angle, t.spot_angle);
                }
                let fill = p.rigs[0]
                    .lights
                    .iter()
                    .find(|l| l.role == Role::Fill)
                    .unwrap();
                assert!(fill.intensity < previous_fill || ratio == 1.0, "{name}");
                previous_fill = fill.intensity;
            }
        }
    }
}

#[test]
fn scene2_feeds_table_11_to_the_decision_fis() {
    let s = scene::load(&fixture("scenes/spice-scene2.xml")).unwrap();
    let planner = Planner::new(&s, shipped(), Options::default()).unwrap();
    let names: Vec<&str> = planner.targets().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["char_boy", "char_rabbit"]);
    let boy = &planner.targets()[0].inputs;
    let rabbit = &planner.targets()[1].inputs;
    assert_eq!(boy, &[50.0, 40.0, 30.0, 45.0, 55.0]);
    assert_eq!(rabbit, &[50.0, 40.0, 30.0, 45.0, 75.0]);
    // The FIS outputs are what the shipped decision system says for those inputs.
    let direct = spice::decision::system().evaluate(rabbit).unwrap().outputs;
    assert_eq!(planner.targets()[1].needed_intensity, direct[0]);
    assert_eq!(planner.targets()[1].spot_angle, direct[1]);
    // A rig with one additional light for the rabbit, aimed at it.
    let p = planner
        .rigs(&analysis(30.0, 0.5, three_point(2.0)))
        .unwrap();
    let extra = p.rigs[0]
        .lights
        .iter()
        .find(|l| l.role == Role::Additional)
        .unwrap();
    assert_eq!(extra.target, planner.targets()[1].aim);
}

// `default_scene_without_storyboard_values_derives_them` is a unit test of the planner
// (src/spice/planner_tests.rs): it needs `spice::intensity`, which is internal.

#[test]
fn fis_remarks_become_warnings() {
    let mut s = scene::cornell_box();
    for b in &mut s.bodies {
        if b.name.starts_with("char_") {
            b.emotion = Some(150.0);
        }
    }
    let planner = Planner::new(&s, shipped(), Options::default()).unwrap();
    assert!(
        planner
            .warnings()
            .iter()
            .any(|w| w.starts_with("decision FIS for char_") && w.contains("150")),
        "{:?}",
        planner.warnings()
    );
}
