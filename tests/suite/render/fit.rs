//! The fit of the rig to the reference (docs/placement.md, "The fit"), checked on what the
//! user gets: the written file rendered again and read by the analyser, the scene's own
//! lights as `--scene-lights` says, the paper's placement with `--no-fit`.

use crate::support::{elum, fixture};
use elumination::analysis::{self, Params};
use elumination::render::{RenderOptions, ToneMapping};
use elumination::{
    analyse, light_scene, load_scene, render_scene, AnalyseOptions, LightOptions, Reference,
    RigFormat,
};
use serde_json::Value;

fn lamp_room() -> std::path::PathBuf {
    fixture("scenes/default-set/default-set-lamp.glb")
}

fn glb_json(bytes: &[u8]) -> Value {
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

/// The frame EV the analyser reads on a render of `doc` at `size` and `samples`.
fn render_ev(
    scene: &elumination::LoadedScene,
    doc: &elumination::RigDocument,
    size: (u32, u32),
    samples: u32,
) -> f64 {
    let options = RenderOptions {
        width: size.0,
        height: size.1,
        samples,
        ..RenderOptions::default()
    };
    let frame = render_scene(scene, Some(doc), &options).unwrap();
    let img = frame.to_rgb8(&ToneMapping::default());
    let decoded = analysis::from_rgb8(&img).unwrap();
    let report = analysis::analyse(&decoded, "render", &Params::default()).unwrap();
    report.analysis.light.unwrap().frame_level_ev
}

/// The rendered file reads as bright as the reference (the fit's exposure carries into the
/// written rig, the lamp's shared factor included), at the preview's settings and at a
/// larger, antialiased size; without the fit it does not.
#[test]
fn the_written_rig_renders_as_bright_as_the_reference() {
    let scene = load_scene(Some(&lamp_room())).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let goal = lighting.analyses[0].light.as_ref().unwrap().frame_level_ev;
    let fitted = light_scene(&scene, &lighting, "still", &LightOptions::default()).unwrap();
    let fit = fitted.document.best().and_then(|r| r.fit).expect("fitted");
    assert!(fit.ev.unwrap().abs() < 0.05, "{fit:?}");
    for (size, samples, tolerance) in [((192, 108), 1, 0.1), ((320, 180), 4, 0.25)] {
        let ev = render_ev(&scene, &fitted.document, size, samples);
        assert!(
            (ev - goal).abs() < tolerance,
            "{size:?}: the render reads {ev:.2} EV, the reference {goal:.2}"
        );
    }
    let placed = light_scene(
        &scene,
        &lighting,
        "still",
        &LightOptions {
            fit: None,
            ..LightOptions::default()
        },
    )
    .unwrap();
    assert!(placed.document.best().unwrap().fit.is_none());
    let ev = render_ev(&scene, &placed.document, (192, 108), 1);
    assert!(
        (ev - goal).abs() > 0.5,
        "the paper's placement alone reads {ev:.2} EV, the reference {goal:.2}: the check would not see the fit"
    );
}

/// `--scene-lights keep` leaves the user's lamp as it is, `off` sets it to 0, `fit` (the
/// default) scales it by the factor the rig reports and keeps its level in the extras, so
/// that re-rigging the file starts from the user's own levels.
#[test]
fn scene_lights_keep_off_and_fit() {
    let dir = tempfile::tempdir().unwrap();
    let input = lamp_room();
    let original = glb_json(&std::fs::read(&input).unwrap());
    let own = original["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"]
        .as_f64()
        .unwrap();
    let rig = |mode: &str| {
        let out = dir.path().join(format!("{mode}.glb"));
        elum()
            .args(["rig", "--scene-lights", mode, "--scene"])
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        glb_json(&std::fs::read(&out).unwrap())
    };
    let lamp = |doc: &Value| {
        doc["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"]
            .as_f64()
            .unwrap()
    };
    let keep = rig("keep");
    assert_eq!(lamp(&keep), own);
    assert!(keep["asset"]["extras"]["elumination"]["userLightIntensities"].is_null());
    let off = rig("off");
    assert_eq!(lamp(&off), 0.0);
    assert_eq!(
        off["asset"]["extras"]["elumination"]["sceneLights"]["factor"],
        0.0
    );
    assert_eq!(
        off["asset"]["extras"]["elumination"]["userLightIntensities"][0],
        own
    );
    let fit = rig("fit");
    let factor = fit["asset"]["extras"]["elumination"]["sceneLights"]["factor"]
        .as_f64()
        .expect("the factor");
    assert!(factor > 0.0 && factor < 4.0, "{factor}");
    assert!(
        (lamp(&fit) - factor * own).abs() < 1e-9 * own,
        "{} vs {factor} x {own}",
        lamp(&fit)
    );
    // The rig taken off again (as a re-rig does): the user's file, exactly.
    let fitted = dir.path().join("fit.glb");
    let (stripped, _) = elumination::without_rig(load_scene(Some(&fitted)).unwrap()).unwrap();
    let bytes = elumination::write_scene_alone(&stripped).unwrap();
    let back = glb_json(&bytes);
    assert_eq!(
        back["extensions"]["KHR_lights_punctual"]["lights"],
        original["extensions"]["KHR_lights_punctual"]["lights"]
    );
    // Unknown modes are a usage error naming the flag.
    let bad = elum()
        .args(["rig", "--scene-lights", "dim"])
        .assert()
        .code(2);
    let stderr = String::from_utf8(bad.get_output().stderr.clone()).unwrap();
    assert!(stderr.contains("--scene-lights"), "{stderr}");
}

/// A θ tweak is the fit's goal: round the clock, the preview render, read again as a new
/// reference is read, shows the asked direction within 30° (the direction search;
/// `docs/placement.md`, "The fit"), and the key stays on the asked side of the character
/// (the search never flips it to where a reading happens to agree).
#[test]
fn a_theta_tweak_is_the_direction_the_render_reads() {
    let scene = load_scene(Some(&lamp_room())).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let mut seen = Vec::new();
    for theta in [0.0f64, 45.0, 135.0, 180.0, 225.0, 315.0] {
        let tweaks = elumination::Tweaks {
            theta: Some(theta),
            beta: Some(0.8),
            ..Default::default()
        };
        let tweaked = elumination::apply_tweaks(&lighting, &tweaks).unwrap();
        let lit = light_scene(&scene, &tweaked, "still", &LightOptions::default()).unwrap();
        let rig = lit.document.best().unwrap();
        let fit = rig.fit.expect("fitted");
        let residual = fit.direction.expect("a direction residual");
        seen.push((theta, residual));
        assert!(residual <= 30.0, "θ {theta}: {fit:?}");
        let key = rig.lights.iter().find(|l| l.name == "key").unwrap();
        let side = key.position.x - key.target.x;
        let asked = theta.to_radians().cos();
        assert!(
            side * asked > 0.0,
            "θ {theta}: the key is at x {side:+.2} from the character"
        );
    }
    eprintln!("θ asked, residual read on the preview: {seen:?}");
    // The same input gives the same rig (the fit counts steps; it has no clock).
    let again = light_scene(&scene, &lighting, "still", &LightOptions::default()).unwrap();
    let once = light_scene(&scene, &lighting, "still", &LightOptions::default()).unwrap();
    assert_eq!(
        elumination::write_rig(&again.document, &scene, RigFormat::Xml).unwrap(),
        elumination::write_rig(&once.document, &scene, RigFormat::Xml).unwrap()
    );
}

/// The direction search keeps the key in front of the character's plane where the goal's
/// key is not behind it. A Blender frame of the light bench (a key in front, plaster set)
/// once came out with its key turned behind the bust by the refinement, the bust in
/// silhouette (docs/placement.md, "The fit", step 4).
#[test]
fn the_search_keeps_the_key_in_front_of_the_character() {
    let scene = load_scene(Some(&lamp_room())).unwrap();
    let camera = scene
        .scene
        .active_camera()
        .expect("the room has a camera")
        .position;
    for frame in ["plaster_08.png", "brick_17.png"] {
        let reference = Reference::File(fixture(&format!("bench/light/{frame}")));
        let lighting = analyse(&reference, &AnalyseOptions::default())
            .unwrap()
            .lighting;
        let lit = light_scene(&scene, &lighting, frame, &LightOptions::default()).unwrap();
        let rig = lit.document.best().unwrap();
        let key = rig
            .lights
            .iter()
            .find(|l| l.name == "key" || l.name == "cross_key_1")
            .unwrap();
        let towards_key = key.position - key.target;
        let towards_camera = camera - key.target;
        assert!(
            towards_key.dot(towards_camera) > 0.0,
            "{frame}: the key at {:?} is behind the character (target {:?}, camera {camera:?})",
            key.position,
            key.target
        );
    }
}

/// The key leads: whatever ratio the reference reads, the fitted fill never puts more light
/// on the character than the key (a flat reference once drove the fill to 4x the key, and
/// the render then read the light from the fill's side). Benchmark frames with and without
/// a fill, in the room with its lamp.
#[test]
fn the_fitted_fill_never_outshines_the_key() {
    use elumination::rig::Role;
    let scene = load_scene(Some(&lamp_room())).unwrap();
    let mut with_fill = 0;
    for frame in [
        "plaster_03",
        "brick_13",
        "wallpaper_17",
        "plaster_21",
        "brick_14",
        "plaster_12",
    ] {
        let path = fixture(&format!("bench/light/{frame}.png"));
        let lighting = analyse(&Reference::File(path), &AnalyseOptions::default())
            .unwrap()
            .lighting;
        let lit = light_scene(&scene, &lighting, frame, &LightOptions::default()).unwrap();
        let rig = lit.document.best().expect("a rig");
        let most = |roles: &[Role]| {
            rig.lights
                .iter()
                .filter(|l| roles.contains(&l.role))
                .map(|l| l.illuminance)
                .fold(0.0, f64::max)
        };
        let (key, fill) = (most(&[Role::Key, Role::CrossKey]), most(&[Role::Fill]));
        assert!(key > 0.0, "{frame}: no key");
        if fill > 0.0 {
            with_fill += 1;
        }
        assert!(
            fill <= key * 1.000_001,
            "{frame}: the fill delivers {fill:.1} lx, the key {key:.1} lx"
        );
    }
    assert!(with_fill >= 2, "only {with_fill} of the rigs have a fill");
}
