//! `elum render` cross-checked against Blender Cycles (issue 12, part 5): the same rig glTF
//! (the Blender-exported room lit by a rig) rendered twice to linear EXR with the same
//! camera and size, direct light only and hard shadows: by `render_scene`, and by Blender
//! 3.4 (`scripts/blender_render.py` with `direct_only`: the importer's defaults, Cycles
//! `max_bounces` 0, every light's `shadow_soft_size` 0). The luminances, each divided by
//! its mean, must correlate at 0.95 or more; the ratio of the means must be Blender's
//! 683 lm/W within 10 % (our EXR is cd/m²; Blender's is its watts-based scene-linear value).

use crate::support::external::blender_render;
use crate::support::fixture;
use elumination::render::{RenderOptions, LUMENS_PER_WATT};
use elumination::{
    analyse, light_scene, load_scene, render_scene, write_rig, AnalyseOptions, LightOptions,
    Reference, RigFormat,
};
use serde_json::json;

const W: u32 = 240;
const H: u32 = 135;

fn luminance(img: &image::Rgb32FImage) -> Vec<f64> {
    img.pixels()
        .map(|p| 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]))
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Pearson correlation.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ma, mb) = (mean(a), mean(b));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    ab / (aa * bb).sqrt()
}

/// Average `img` over `k` × `k` blocks (both renderers filter pixels differently: Blender's
/// 1.5-pixel Blackman-Harris film filter, our box; blocks compare the light, not the filter).
fn blocks(v: &[f64], k: u32) -> Vec<f64> {
    let (bw, bh) = (W / k, H / k);
    let mut out = vec![0.0; (bw * bh) as usize];
    for y in 0..bh * k {
        for x in 0..bw * k {
            out[((y / k) * bw + x / k) as usize] += v[(y * W + x) as usize];
        }
    }
    out
}

#[test]
fn elum_render_matches_blender_cycles_direct_light() {
    let dir = tempfile::tempdir().unwrap();
    let scene = load_scene(Some(&fixture("scenes/blender/room-lamp.glb"))).unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let lit = light_scene(&scene, &lighting, "builtin", &LightOptions::default()).unwrap();
    let glb = dir.path().join("lit.glb");
    std::fs::write(
        &glb,
        write_rig(&lit.document, &scene, RigFormat::Glb).unwrap(),
    )
    .unwrap();

    let ours = render_scene(
        &scene,
        Some(&lit.document),
        &RenderOptions {
            width: W,
            height: H,
            samples: 16,
            adaptive: false,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let ours =
        image::Rgb32FImage::from_raw(W, H, ours.pixels().iter().flatten().copied().collect())
            .unwrap();

    let exr = dir.path().join("blender.exr");
    let jobs = json!([{
        "input": glb, "camera": "cam_main", "width": W, "height": H, "samples": 32,
        "exr": exr, "direct_only": true
    }]);
    blender_render(dir.path(), &jobs);
    let theirs = image::open(&exr).unwrap().to_rgb32f();
    assert_eq!(theirs.dimensions(), (W, H));

    let (a, b) = (luminance(&ours), luminance(&theirs));
    let ratio = mean(&a) / mean(&b);
    let norm = |v: &[f64]| {
        let m = mean(v);
        v.iter().map(|x| x / m).collect::<Vec<_>>()
    };
    let r_pixels = correlation(&norm(&a), &norm(&b));
    let r_blocks = correlation(&blocks(&a, 3), &blocks(&b, 3));
    eprintln!(
        "blender cross-check: mean {:.3} cd/m² (ours) / {:.5} (Blender) = {ratio:.1} \
         (683 expected); correlation per pixel {r_pixels:.4}, per 3x3 block {r_blocks:.4}",
        mean(&a),
        mean(&b)
    );
    assert!(
        (ratio / LUMENS_PER_WATT as f64 - 1.0).abs() <= 0.10,
        "ratio of the means {ratio} is not 683 within 10 %"
    );
    assert!(r_pixels >= 0.95, "per-pixel correlation {r_pixels}");
}
