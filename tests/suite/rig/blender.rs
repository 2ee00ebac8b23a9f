//! The rig's exposure, checked where users open it: Blender 3.4 (Debian's `blender`),
//! headless Cycles, the glTF importer's default settings, the default view transform
//! (`scripts/blender_render.py`). Three scenes: the bundled room with a bust, a Blender-exported
//! room without lights and the same room with a 400 W practical lamp
//! (fixtures/scenes/blender/). One Blender run renders all four pictures (the lamp room
//! also alone, unrigged) at 320 × 180 with 16 samples, and a mask of the character in each.
//!
//! Checked on the character's pixels: the mean sRGB value is in [0.2, 0.85] with at most 5%
//! clipped; in the lamp room the rig (fitted, the default) leads the character's shading:
//! its key side over its fill side is at least 2× what the lamp alone gives there;
//! in the three rigged scenes the key side of the character is brighter than the fill side (measured
//! on the scene-linear EXR, and printed beside the key/fill ratio asked for).

use crate::support::external::blender_render;
use crate::support::fixture;
use elumination::geometry::Vec3;
use elumination::rig::Role;
use elumination::{
    analyse, light_scene, load_scene, write_rig, AnalyseOptions, LightOptions, Reference, RigFormat,
};
use serde_json::json;
use std::path::{Path, PathBuf};

struct Case {
    name: &'static str,
    /// The file Blender opens.
    file: PathBuf,
    character: &'static str,
    /// Which way the key is, +1 to the camera's right, -1 to its left (None: unrigged).
    key_side: Option<f64>,
    ratio_asked: Option<f64>,
}

/// Rig `scene` (None: the bundled room with a bust) from the bundled still into `dir`.
fn rigged(scene: Option<&Path>, dir: &Path, name: &'static str, character: &'static str) -> Case {
    let loaded = load_scene(scene).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let lit = light_scene(&loaded, &lighting, "builtin", &LightOptions::default()).unwrap();
    let file = dir.join(format!("{name}.glb"));
    std::fs::write(
        &file,
        write_rig(&lit.document, &loaded, RigFormat::Glb).unwrap(),
    )
    .unwrap();
    let rig = lit.document.best().unwrap();
    let key = rig.lights.iter().find(|l| l.role == Role::Key).unwrap();
    let camera = loaded.scene.active_camera().unwrap();
    let right = camera.rotation.rotate(Vec3::X);
    let ratio_asked = match rig.setup {
        elumination::protocol::Setup::ThreePoint { key_fill_ratio } => Some(key_fill_ratio),
        elumination::protocol::Setup::CrossKeys => None,
    };
    Case {
        name,
        file,
        character,
        key_side: Some((key.position - key.target).dot(right).signum()),
        ratio_asked,
    }
}

struct Measure {
    mean_srgb: f64,
    clipped: f64,
    key_over_fill: f64,
}

fn measure(dir: &Path, case: &Case) -> Measure {
    let png = image::open(dir.join(format!("{}.png", case.name)))
        .unwrap()
        .to_rgb8();
    let mask = image::open(dir.join(format!("{}-mask.png", case.name)))
        .unwrap()
        .to_rgba8();
    let exr = image::open(dir.join(format!("{}.exr", case.name)))
        .unwrap()
        .to_rgb32f();
    assert_eq!(png.dimensions(), mask.dimensions());
    let pixels: Vec<(u32, u32)> = mask
        .enumerate_pixels()
        .filter(|(_, _, p)| p[3] >= 128)
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(
        pixels.len() > 300,
        "{}: the character covers {} pixels",
        case.name,
        pixels.len()
    );
    let n = pixels.len() as f64;
    let mut sum = 0.0;
    let mut clipped = 0usize;
    for &(x, y) in &pixels {
        let p = png.get_pixel(x, y);
        sum += p.0.iter().map(|&c| f64::from(c) / 255.0).sum::<f64>() / 3.0;
        clipped += usize::from(p.0.contains(&255));
    }
    // Key side against fill side: the character's pixels either side of its centre column.
    let centre = pixels.iter().map(|p| f64::from(p.0)).sum::<f64>() / n;
    let side = case.key_side.unwrap_or(1.0);
    let (mut key, mut kn, mut fill, mut fn_) = (0.0, 0.0, 0.0, 0.0);
    for &(x, y) in &pixels {
        let p = exr.get_pixel(x, y).0;
        let lum = 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]);
        if (f64::from(x) - centre) * side > 0.0 {
            key += lum;
            kn += 1.0;
        } else {
            fill += lum;
            fn_ += 1.0;
        }
    }
    Measure {
        mean_srgb: sum / n,
        clipped: clipped as f64 / n,
        key_over_fill: (key / kn) / (fill / fn_),
    }
}

#[test]
fn rigs_render_well_exposed_in_blender_at_its_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let room = fixture("scenes/blender/room.glb");
    let lamp_room = fixture("scenes/blender/room-lamp.glb");
    let cases = [
        rigged(None, d, "default-set", "char_bust"),
        rigged(Some(&room), d, "room", "char_monkey"),
        rigged(Some(&lamp_room), d, "lamp-room", "char_monkey"),
        Case {
            name: "lamp-alone",
            file: lamp_room.clone(),
            character: "char_monkey",
            key_side: None,
            ratio_asked: None,
        },
    ];
    let jobs: Vec<_> = cases
        .iter()
        .map(|c| {
            json!({
                "input": c.file, "camera": "cam_main", "character": c.character,
                "width": 320, "height": 180, "samples": 16,
                "png": d.join(format!("{}.png", c.name)),
                "exr": d.join(format!("{}.exr", c.name)),
                "mask": d.join(format!("{}-mask.png", c.name)),
            })
        })
        .collect();
    blender_render(d, &serde_json::Value::Array(jobs));
    let m: Vec<Measure> = cases.iter().map(|c| measure(d, c)).collect();
    for (c, m) in cases.iter().zip(&m) {
        eprintln!(
            "blender exposure: {:<10} mean sRGB {:.3}, clipped {:.1}%, key/fill side {:.2} (ratio asked {})",
            c.name,
            m.mean_srgb,
            100.0 * m.clipped,
            m.key_over_fill,
            c.ratio_asked.map_or("-".to_string(), |r| format!("{r:.2}"))
        );
    }
    for (c, m) in cases.iter().zip(&m).take(3) {
        assert!(
            (0.2..=0.85).contains(&m.mean_srgb),
            "{}: mean sRGB {}",
            c.name,
            m.mean_srgb
        );
        assert!(m.clipped <= 0.05, "{}: {} clipped", c.name, m.clipped);
    }
    // The fit matches the reference's brightness (it may lower the lamp), so the rig
    // need not raise the room; it must lead the character's shading: the key side over
    // the fill side at least twice what the lamp alone gives on the same sides.
    let lead = m[2].key_over_fill / m[3].key_over_fill;
    assert!(
        lead >= 2.0,
        "the rig turns the lamp room's shading only {lead:.2}x"
    );
    for (c, m) in cases.iter().zip(&m).take(3) {
        assert!(
            m.key_over_fill > 1.0,
            "{}: key side / fill side {}",
            c.name,
            m.key_over_fill
        );
    }
}
