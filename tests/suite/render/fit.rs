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
use palette::FromColor;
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
        let options = LightOptions {
            tweaks,
            ..LightOptions::default()
        };
        let lit = light_scene(&scene, &lighting, "still", &options).unwrap();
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

/// Issue 19, item 4: two lights of different colours stay two colours on the character.
/// An orange key and a blue fill at 1:1 on the bundled bust, against the same rig in white
/// (the back light white in both): per half of the bust, the coloured render over the
/// white one is the light's colour there, free of the skin's and the shirt's. The key's
/// half reads orange and the fill's half blue, not one blend.
#[test]
fn two_colours_stay_two_colours_on_the_character() {
    use elumination::render::{self, RenderScene};
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (320u32, 180u32);
    let render = |key: &str, fill: &str| {
        let exr = dir.path().join(format!("{}-{}.exr", &key[1..], &fill[1..]));
        elum()
            .args(["render", "--key-colour", key, "--fill-colour", fill])
            .args(["--back-colour", "#ffffff", "--key-fill-ratio", "1"])
            .args(["--size", "320x180", "--samples", "4", "-o"])
            .arg(&exr)
            .assert()
            .success();
        let picture = image::open(&exr).unwrap().to_rgb32f();
        assert_eq!(picture.dimensions(), (w, h));
        picture
    };
    let coloured = render("#ff8000", "#0060ff");
    let white = render("#ffffff", "#ffffff");
    // The bust's pixels: the first hits inside its bounds (the scene's Unity frame has z
    // mirrored against the render's glTF frame).
    let scene = load_scene(None).unwrap();
    let b = scene.scene.main_character().unwrap().bounds();
    let (lo, hi) = (
        [b.min.x, b.min.y, -b.max.z].map(|v| v as f32),
        [b.max.x, b.max.y, -b.min.z].map(|v| v as f32),
    );
    let rs = RenderScene::from_gltf_slice(elumination::scene::DEFAULT_SCENE_GLB, None).unwrap();
    let options = RenderOptions {
        width: w,
        height: h,
        ..RenderOptions::default()
    };
    let camera = render::choose_camera(&rs, &options).unwrap();
    let hits = render::hit_points(&rs, &camera, w, h).unwrap();
    let inside = |p: [f32; 3]| (0..3).all(|i| p[i] >= lo[i] - 0.01 && p[i] <= hi[i] + 0.01);
    let pixels: Vec<(u32, u32)> = (0..w * h)
        .filter(|&i| hits[i as usize].is_some_and(inside))
        .map(|i| (i % w, i / w))
        .collect();
    assert!(
        pixels.len() > 2000,
        "the bust covers {} pixels",
        pixels.len()
    );
    // Per half (left, right of the bust's centre column): the sums of both renders.
    let centre = pixels.iter().map(|p| f64::from(p.0)).sum::<f64>() / pixels.len() as f64;
    let mut sums = [[[0.0f64; 3]; 2]; 2];
    for &(x, y) in &pixels {
        let side = usize::from(f64::from(x) > centre);
        for (k, picture) in [&coloured, &white].into_iter().enumerate() {
            for (c, v) in sums[side][k].iter_mut().zip(picture.get_pixel(x, y).0) {
                *c += f64::from(v);
            }
        }
    }
    let light = |side: usize| -> [f64; 3] {
        let [c, w] = sums[side];
        [c[0] / w[0], c[1] / w[1], c[2] / w[2]]
    };
    // Which half is the key's: the rig's key is on the camera's left or right.
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let lit = light_scene(&scene, &lighting, "still", &LightOptions::default()).unwrap();
    let key = lit.document.best().unwrap().lights[0].position.x;
    let (key_half, fill_half) = if key < 0.0 {
        (light(0), light(1))
    } else {
        (light(1), light(0))
    };
    let hue = |c: [f64; 3]| {
        palette::Hsv::from_color(palette::LinSrgb::new(c[0], c[1], c[2]))
            .hue
            .into_positive_degrees()
    };
    let (kh, fh) = (hue(key_half), hue(fill_half));
    eprintln!(
        "two colours: the light on the key half {key_half:.3?} (hue {kh:.0}°), on the fill half {fill_half:.3?} (hue {fh:.0}°)"
    );
    // #ff8000 is 30° (orange), #0060ff 217° (blue). At 1:1 each half has some of the other
    // light (the key half turns pinker), but one blend would give both halves one hue
    // between them: each half's hue stays within 60° of its light's, and apart.
    let apart = |a: f64, b: f64| crate::support::angle_diff(a, b).abs();
    assert!(key_half[0] > 2.0 * key_half[2], "key half {key_half:?}");
    assert!(fill_half[2] > 2.0 * fill_half[0], "fill half {fill_half:?}");
    assert!(apart(kh, 30.0) < 60.0, "key half {kh:.0}°");
    assert!(apart(fh, 217.0) < 60.0, "fill half {fh:.0}°");
    assert!(
        apart(kh, fh) > 90.0,
        "key half {kh:.0}°, fill half {fh:.0}°"
    );
}

/// With `--fit-light-size`, the lights' size follows the reference's hardness: a hard
/// reference keeps points, a softer one gets larger disks, and the fit's own reading of the
/// render at the analyser's scale lands near the goal where the set can show it
/// (docs/placement.md, "The lights' size"). Off by default, the lights stay points.
#[test]
fn the_fitted_light_size_follows_the_references_hardness() {
    let scene = load_scene(None).unwrap();
    let base = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let with_hardness = |h: f64| {
        let mut l = base.clone();
        let light = l.analyses[0].light.as_mut().unwrap();
        light.hardness = h;
        light.confidence.hardness = 1.0;
        l
    };
    let sized = |h: f64, on: bool| {
        let options = LightOptions {
            fit: Some(elumination::fit::FitOptions {
                light_size: on,
                ..Default::default()
            }),
            ..LightOptions::default()
        };
        let lit = light_scene(&scene, &with_hardness(h), "still", &options).unwrap();
        let rig = lit.document.best().unwrap().clone();
        let key = rig.lights.iter().find(|l| l.name == "key").unwrap().size;
        (key, rig.fit.and_then(|f| f.hardness))
    };
    assert_eq!(sized(0.9, false), (0.0, None));
    let (hard, hard_residual) = sized(1.0, true);
    assert_eq!(hard, 0.0);
    assert!(hard_residual.unwrap().abs() <= 0.03, "{hard_residual:?}");
    let (mid, mid_residual) = sized(0.93, true);
    let (soft, soft_residual) = sized(0.86, true);
    eprintln!("key size for hardness 1.0, 0.93, 0.86: {hard} {mid} {soft} m; residuals {mid_residual:?} {soft_residual:?}");
    assert!(0.0 < mid && mid < soft, "{mid} {soft}");
    for r in [mid_residual, soft_residual] {
        assert!(r.unwrap().abs() <= 0.05, "{r:?}");
    }
}
