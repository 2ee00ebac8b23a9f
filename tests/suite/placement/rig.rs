//! Placement on scenes built in code: invariants, theta's side, key/fill ratio, intensity
//! rule, alternatives and tracks.

use crate::support::scenes::*;
use elumination::protocol::{Cut, Lighting, Setup};
use elumination::rig::Role;
use elumination::spice::{plan, plan_track, Options, Planner, SpiceError, Systems};

fn systems() -> Systems<'static> {
    Systems {
        bounce: &fixed_bounce,
        decision: &fixed_decision,
    }
}

#[test]
fn three_point_rig_satisfies_every_invariant() {
    let scene = cornell();
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    for theta in [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0] {
        for beta in [0.0, 0.5, 1.0] {
            let p = planner
                .rigs(&analysis(theta, beta, three_point(3.0)))
                .unwrap();
            let rig = &p.rigs[0];
            let names: Vec<&str> = rig.lights.iter().map(|l| l.name.as_str()).collect();
            assert_eq!(names, ["key", "fill", "back"], "theta {theta} beta {beta}");
            assert_rig_invariants(&scene, &planner, rig);
        }
    }
}

#[test]
fn cross_keys_rig_satisfies_every_invariant() {
    let scene = cornell();
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    let p = planner
        .rigs(&analysis(20.0, 0.5, Setup::CrossKeys))
        .unwrap();
    let rig = &p.rigs[0];
    assert_eq!(rig.lights.len(), 2);
    assert!(rig.lights.iter().all(|l| l.role == Role::CrossKey));
    assert_rig_invariants(&scene, &planner, rig);
    // Opposite diagonals: on opposite sides of the subject in x and in depth.
    let t = rig.lights[0].target;
    let (a, b) = (rig.lights[0].position - t, rig.lights[1].position - t);
    assert!(a.x * b.x < 0.0 && a.z * b.z < 0.0, "{a:?} {b:?}");
}

#[test]
fn key_sits_on_the_side_theta_names_seen_from_the_camera() {
    let scene = cornell();
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    let cam = planner.camera().clone();
    for beta in [0.5, 0.9] {
        for (theta, want_right, want_up) in [
            (0.0, Some(true), None),
            (90.0, None, Some(true)),
            (180.0, Some(false), None),
            (270.0, None, Some(false)),
        ] {
            let p = planner
                .rigs(&analysis(theta, beta, three_point(2.0)))
                .unwrap();
            let key = &p.rigs[0].lights[0];
            assert_eq!(key.role, Role::Key);
            let (right, up) = image_offset(&cam, key.target, key.position);
            if let Some(r) = want_right {
                assert_eq!(right > 0.1, r, "theta {theta}: right offset {right}");
                assert_eq!(right < -0.1, !r, "theta {theta}: right offset {right}");
                assert!(right.abs() > up.abs(), "theta {theta}: mostly sideways");
            }
            if let Some(u) = want_up {
                assert_eq!(up > 0.1, u, "theta {theta}: up offset {up}");
                assert_eq!(up < -0.1, !u, "theta {theta}: up offset {up}");
                assert!(up.abs() > right.abs(), "theta {theta}: mostly vertical");
            }
            // The fill is on the other side.
            let fill = &p.rigs[0].lights[1];
            let (fr, fu) = image_offset(&cam, fill.target, fill.position);
            if want_right.is_some() {
                assert!(fr * right < 0.0, "theta {theta}: fill {fr} key {right}");
            } else {
                assert!(fu * up < 0.0, "theta {theta}: fill {fu} key {up}");
            }
        }
    }
}

#[test]
fn intensity_is_needed_times_range_and_higher_ratio_dims_the_fill() {
    let scene = cornell();
    let mut last_fill = f64::INFINITY;
    for range in [2.0, 3.0] {
        let options = Options {
            range,
            ..Options::default()
        };
        let planner = Planner::new(&scene, systems(), options).unwrap();
        let needed = planner.targets()[0].needed_intensity;
        assert_eq!(needed, 8.0);
        last_fill = f64::INFINITY;
        for ratio in [1.5, 2.0, 4.0, 8.0] {
            let p = planner
                .rigs(&analysis(30.0, 0.6, three_point(ratio)))
                .unwrap();
            let rig = &p.rigs[0];
            let key = &rig.lights[0];
            let fill = &rig.lights[1];
            assert!((key.intensity - needed * range).abs() < 1e-12);
            assert!((fill.intensity - needed / ratio * range).abs() < 1e-12);
            assert_eq!(key.range, range);
            assert_eq!(key.spot_angle, 55.0);
            assert!(fill.intensity < last_fill, "ratio {ratio}");
            last_fill = fill.intensity;
        }
    }
    assert!(last_fill.is_finite());
}

#[test]
fn colours_follow_the_analysis() {
    let scene = cornell();
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    let p = planner
        .rigs(&analysis(30.0, 0.6, three_point(2.0)))
        .unwrap();
    let rig = &p.rigs[0];
    let key = rig.lights[0].colour;
    // Average #c89664 is warm: red brightest (1 after normalising), then green, then blue.
    assert_eq!(key[0], 1.0);
    assert!(key[1] > key[2]);
    let lin = |v: f64| ((v / 255.0 + 0.055) / 1.055f64).powf(2.4);
    assert!((key[1] - lin(150.0) / lin(200.0)).abs() < 1e-5);
    // Fill is the second hue (220°, blue): blue brightest.
    assert_eq!(rig.lights[1].colour[2], 1.0);
    // Back is the dominant hue (30°, orange): red brightest, green above blue.
    let back = rig.lights[2].colour;
    assert_eq!(back[0], 1.0);
    assert!(back[1] > back[2]);
}

#[test]
fn alternatives_are_ranked_and_distinct() {
    let scene = cornell();
    let options = Options {
        alternatives: 5,
        ..Options::default()
    };
    let planner = Planner::new(&scene, systems(), options).unwrap();
    let p = planner
        .rigs(&analysis(45.0, 0.5, three_point(2.0)))
        .unwrap();
    assert_eq!(p.rigs.len(), 5);
    for w in p.rigs.windows(2) {
        assert!(w[0].score <= w[1].score);
    }
    let spacing = planner.grid().spacing;
    for (i, a) in p.rigs.iter().enumerate() {
        assert_rig_invariants(&scene, &planner, a);
        for b in &p.rigs[i + 1..] {
            let moved = a
                .lights
                .iter()
                .zip(&b.lights)
                .any(|(x, y)| x.position.distance(y.position) >= spacing - 1e-9);
            assert!(moved, "two alternatives differ by less than a grid step");
        }
    }
    // The best alternative is the single best rig.
    let single = Planner::new(&scene, systems(), Options::default())
        .unwrap()
        .rigs(&analysis(45.0, 0.5, three_point(2.0)))
        .unwrap();
    assert_eq!(single.rigs[0], p.rigs[0]);
}

#[test]
fn secondary_characters_get_additional_lights() {
    let mut scene = cornell();
    scene.bodies.push(body(
        "char_friend",
        elumination::scene::ObjectKind::Character,
        [-1.3, 0.8, -0.5],
        [0.5, 1.6, 0.4],
    ));
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    assert_eq!(
        planner.targets()[0].name,
        "char_subject",
        "main = the first character"
    );
    let p = planner.rigs(&analysis(0.0, 0.5, three_point(2.0))).unwrap();
    let rig = &p.rigs[0];
    assert_eq!(rig.lights.len(), 4);
    let extra = &rig.lights[3];
    assert_eq!(extra.role, Role::Additional);
    assert_eq!(
        extra.target,
        elumination::geometry::Vec3::new(-1.3, 0.8, -0.5)
    );
    assert_rig_invariants(&scene, &planner, rig);
}

#[test]
fn track_keys_follow_analysis_times_and_pass_cuts() {
    let scene = cornell();
    let mut lighting = Lighting::new(vec![
        timed(analysis(0.0, 0.5, three_point(2.0)), 0.0, 0.5, 0),
        timed(analysis(20.0, 0.5, three_point(2.0)), 0.5, 0.5, 0),
        timed(analysis(40.0, 0.5, three_point(2.0)), 1.0, 0.0, 0),
        timed(analysis(200.0, 0.5, Setup::CrossKeys), 1.2, 0.4, 1),
        timed(analysis(220.0, 0.5, Setup::CrossKeys), 1.6, 0.0, 1),
    ]);
    lighting.cuts.push(Cut {
        source: "clip".into(),
        time: 1.2,
        frame: 30,
    });
    let out = plan_track(&scene, &lighting, systems(), Options::default()).unwrap();
    let times: Vec<f64> = out.track.keys.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, [0.0, 0.5, 1.0, 1.2, 1.6]);
    assert_eq!(out.track.cuts, [1.2]);
    let names = |i: usize| -> Vec<String> {
        out.track.keys[i]
            .1
            .lights
            .iter()
            .map(|l| l.name.clone())
            .collect()
    };
    for i in 1..times.len() {
        assert_eq!(names(i), names(0), "every key has the same light names");
    }
    // Before the cut the cross keys are dark; after it the three-point lights are.
    let intensity = |i: usize, n: &str| {
        out.track.keys[i]
            .1
            .lights
            .iter()
            .find(|l| l.name == n)
            .unwrap()
            .intensity
    };
    assert_eq!(intensity(0, "cross_key_1"), 0.0);
    assert!(intensity(0, "key") > 0.0);
    assert_eq!(intensity(3, "key"), 0.0);
    assert!(intensity(3, "cross_key_1") > 0.0);
    // The key follows theta: it moves between the first and third keys.
    assert_ne!(
        out.track.keys[0].1.lights[0].position,
        out.track.keys[2].1.lights[0].position
    );
}

#[test]
fn track_rejects_untimed_or_backwards_analyses() {
    let scene = cornell();
    let lighting = Lighting::new(vec![
        timed(analysis(0.0, 0.5, three_point(2.0)), 1.0, 0.5, 0),
        timed(analysis(0.0, 0.5, three_point(2.0)), 0.5, 0.5, 0),
    ]);
    let err = plan_track(&scene, &lighting, systems(), Options::default()).unwrap_err();
    assert!(
        matches!(err, SpiceError::InvalidTrack { index: 1, .. }),
        "{err}"
    );
    let lighting = Lighting::new(vec![
        analysis(0.0, 0.5, three_point(2.0)),
        analysis(0.0, 0.5, three_point(2.0)),
    ]);
    let err = plan_track(&scene, &lighting, systems(), Options::default()).unwrap_err();
    assert!(err.to_string().contains("no timing"), "{err}");
    let err = plan_track(
        &scene,
        &Lighting::new(vec![]),
        systems(),
        Options::default(),
    )
    .unwrap_err();
    assert!(matches!(err, SpiceError::NoAnalysis));
}

#[test]
fn bad_scenes_are_typed_errors() {
    let mut scene = cornell();
    scene.cameras[0].active = false;
    assert!(matches!(
        Planner::new(&scene, systems(), Options::default()),
        Err(SpiceError::NoActiveCamera)
    ));
    let mut scene = cornell();
    scene.bodies.retain(|b| !b.name.starts_with("char_"));
    assert!(matches!(
        Planner::new(&scene, systems(), Options::default()),
        Err(SpiceError::NoCharacter)
    ));
    let mut scene = cornell();
    scene.bodies[0].position.x = f64::NAN;
    let err = Planner::new(&scene, systems(), Options::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the position of pln_floor is not a finite number"
    );
    let bad_fis = |_: &[f64]| vec![f64::NAN, 3.0];
    let err = Planner::new(
        &cornell(),
        Systems {
            bounce: &fixed_bounce,
            decision: &bad_fis,
        },
        Options::default(),
    )
    .unwrap_err();
    assert!(matches!(err, SpiceError::Fis { .. }));
    for bad in [
        Options {
            grid_spacing: 0.0,
            ..Options::default()
        },
        Options {
            range: f64::NAN,
            ..Options::default()
        },
        Options {
            alternatives: 0,
            ..Options::default()
        },
    ] {
        assert!(matches!(
            Planner::new(&cornell(), systems(), bad),
            Err(SpiceError::InvalidOption { .. })
        ));
    }
}

#[test]
fn point_budget_coarsens_and_warns() {
    let scene = cornell();
    let options = Options {
        point_budget: 500,
        ..Options::default()
    };
    let p = plan(
        &scene,
        &analysis(0.0, 0.5, three_point(2.0)),
        systems(),
        options,
    )
    .unwrap();
    assert!(
        p.warnings.iter().any(|w| w.contains("coarsened")),
        "{:?}",
        p.warnings
    );
    let planner = Planner::new(&scene, systems(), options).unwrap();
    assert!(planner.grid().total <= 500);
    assert!(planner.grid().spacing > 0.5);
    assert_rig_invariants(&scene, &planner, &p.rigs[0]);
}

#[test]
fn decision_fis_sees_storyboard_and_derived_inputs() {
    use std::cell::RefCell;
    let seen = RefCell::new(Vec::new());
    let recording = |x: &[f64]| {
        seen.borrow_mut().push(x.to_vec());
        vec![5.12, 63.2]
    };
    let mut scene = cornell();
    Planner::new(
        &scene,
        Systems {
            bounce: &fixed_bounce,
            decision: &recording,
        },
        Options::default(),
    )
    .unwrap();
    let first = seen.borrow()[0].clone();
    assert_eq!(first[0], 50.0);
    assert_eq!(first[1], 40.0);
    assert_eq!(first[3], 45.0);
    assert_eq!(first[4], 60.0, "the character's emotion");
    // Current intensity from the light model: ceiling light 8 at 3.9 m above a face that
    // looks at the camera (nearly horizontal): small but positive.
    assert!(first[2] > 0.0 && first[2] < 5.0, "{}", first[2]);
    // A storyboard value wins.
    scene.storyboard.current_intensity = Some(30.0);
    seen.borrow_mut().clear();
    Planner::new(
        &scene,
        Systems {
            bounce: &fixed_bounce,
            decision: &recording,
        },
        Options::default(),
    )
    .unwrap();
    assert_eq!(seen.borrow()[0][2], 30.0);
}

#[test]
fn a_floor_only_scene_still_has_room_above() {
    let mut scene = cornell();
    scene
        .bodies
        .retain(|b| b.name == "pln_floor" || !b.name.starts_with("pln_"));
    let planner = Planner::new(&scene, systems(), Options::default()).unwrap();
    assert!(planner.room().max.y > 3.0, "{:?}", planner.room());
    let p = planner
        .rigs(&analysis(90.0, 0.6, three_point(2.0)))
        .unwrap();
    assert_eq!(p.rigs[0].lights.len(), 3);
    assert_rig_invariants(&scene, &planner, &p.rigs[0]);
    // The key from the top sits above the subject.
    let key = &p.rigs[0].lights[0];
    assert!(key.position.y > key.target.y + 1.0, "{:?}", key.position);
}
