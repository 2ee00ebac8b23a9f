//! The closed loop, the project's own test of lighting by example: a reference of a diffuse
//! sphere lit from 12 azimuths; a sphere scene rigged from each (SPICE); the rig rendered
//! (`render_scene`); the render analysed again. θ of the render must be within 15° of the
//! reference's at every azimuth (issue 12, part 4). The table is printed for docs/render.md.

use crate::support::angle_diff;
use crate::support::images::{light_dir, sphere};
use elumination::protocol::Setup;
use elumination::render::RenderOptions;
use elumination::{
    analyse, light_scene, load_scene, render_scene, write_render, AnalyseOptions, LightOptions,
    PictureFormat, Reference,
};
use serde_json::json;
use std::io::Cursor;

/// A UV sphere of radius `r` (positions, normals, indices).
fn uv_sphere(r: f32, rings: u32, segments: u32) -> (Vec<f32>, Vec<f32>, Vec<u16>) {
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=rings {
        let v = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let u = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let d = [v.sin() * u.cos(), v.cos(), -v.sin() * u.sin()];
            n.extend(d);
            p.extend(d.map(|c| c * r));
        }
    }
    let row = segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (i * row + j, (i + 1) * row + j);
            // Counter-clockwise seen from outside.
            idx.extend([a, b, a + 1, a + 1, b, b + 1].map(|k| k as u16));
        }
    }
    (p, n, idx)
}

/// A glTF scene: the grey sphere `char_sphere` (radius 0.5, centre 1 m up) and the camera
/// `cam_main` 4 m in front of it looking down -Z; no lights, nothing else.
fn sphere_scene(dir: &std::path::Path) -> std::path::PathBuf {
    let (p, n, idx) = uv_sphere(0.5, 48, 96);
    let mut bin: Vec<u8> = Vec::new();
    bin.extend(p.iter().flat_map(|f| f.to_le_bytes()));
    bin.extend(n.iter().flat_map(|f| f.to_le_bytes()));
    let idx_at = bin.len();
    bin.extend(idx.iter().flat_map(|i| i.to_le_bytes()));
    let count = p.len() / 3;
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"name": "sphere", "nodes": [0, 1]}],
        "nodes": [
            {"name": "char_sphere", "mesh": 0, "translation": [0.0, 1.0, 0.0]},
            {"name": "cam_main", "camera": 0, "translation": [0.0, 1.0, 4.0]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.05}}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1.0],
                        "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1},
                                    "indices": 2, "material": 0}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3",
             "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
            {"bufferView": 0, "byteOffset": count * 12, "componentType": 5126, "count": count,
             "type": "VEC3"},
            {"bufferView": 1, "componentType": 5123, "count": idx.len(), "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": idx_at},
            {"buffer": 0, "byteOffset": idx_at, "byteLength": idx.len() * 2}
        ],
        "buffers": [{"byteLength": bin.len(),
                     "uri": format!("data:application/octet-stream;base64,{}", crate::support::encode_base64(&bin))}]
    });
    let path = dir.join("sphere.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

fn png(img: &image::RgbImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

#[test]
fn the_render_of_a_rig_reads_back_the_references_light() {
    let dir = tempfile::tempdir().unwrap();
    let scene = load_scene(Some(&sphere_scene(dir.path()))).unwrap();
    let options = RenderOptions {
        width: 320,
        height: 240,
        samples: 4,
        ..RenderOptions::default()
    };
    let mut rows = Vec::new();
    for k in 0..12 {
        let theta = 30.0 * f64::from(k);
        // The reference: a grey Lambertian sphere, the light 55° off the view axis.
        let reference = sphere(320, 240, light_dir(theta, 55.0), [0.6; 3], 0.02, 0.6);
        let analysed = analyse(
            &Reference::StillBytes {
                name: format!("sphere-{theta}.png"),
                bytes: png(&reference),
            },
            &AnalyseOptions::default(),
        )
        .unwrap()
        .lighting;
        let asked = &analysed.analyses[0];
        let lit = light_scene(&scene, &analysed, "reference", &LightOptions::default()).unwrap();
        if std::env::var_os("ELUM_DEBUG_LOOP").is_some() {
            for l in &lit.document.best().unwrap().lights {
                let d = l.position - l.target;
                eprintln!(
                    "  θ {theta}: {} at image azimuth {:.1}° elevation-ish z {:.2}, {:.0} lux",
                    l.name,
                    d.y.atan2(d.x).to_degrees().rem_euclid(360.0),
                    d.z,
                    l.illuminance
                );
            }
        }
        let frame = render_scene(&scene, Some(&lit.document), &options).unwrap();
        let render = write_render(&frame, PictureFormat::Png, 0.0).unwrap();
        std::fs::write(dir.path().join(format!("render-{theta}.png")), &render).unwrap();
        let back = analyse(
            &Reference::StillBytes {
                name: format!("render-{theta}.png"),
                bytes: render,
            },
            &AnalyseOptions::default(),
        )
        .unwrap()
        .lighting;
        let got = &back.analyses[0];
        let ratio = |s: &Setup| match s {
            Setup::ThreePoint { key_fill_ratio } => format!("three-point {key_fill_ratio:.2}"),
            Setup::CrossKeys => "cross keys".to_string(),
        };
        rows.push((
            theta,
            asked.direction.theta,
            got.direction.theta,
            ratio(&asked.setup),
            ratio(&got.setup),
        ));
    }
    eprintln!("closed loop: light azimuth | reference θ | render θ | error | reference setup | render setup");
    for (t, a, g, sa, sg) in &rows {
        eprintln!(
            "closed loop: {t:>5.0}° | {a:>7.1}° | {g:>7.1}° | {:>5.1}° | {sa} | {sg}",
            angle_diff(*a, *g).abs()
        );
    }
    if std::env::var_os("ELUM_KEEP_RENDERS").is_some() {
        let keep = dir.keep();
        eprintln!("closed loop: renders kept in {}", keep.display());
    }
    for (t, a, g, _, _) in &rows {
        assert!(
            angle_diff(*a, *g).abs() <= 15.0,
            "light from {t}°: the reference reads θ = {a:.1}°, its render {g:.1}°"
        );
    }
}
