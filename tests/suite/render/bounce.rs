//! The renderer's bounce beside SPICE's bounce FIS (issue 12, part 1): the share of the light
//! on a surface that it sends on to a neighbour, by the surface's grey level (SPICE Fig. 6's
//! axis: 0 black to 255 white).
//!
//! Rendered: a 1 cm patch 1 m over a wide floor of grey level c (sRGB-encoded, so albedo =
//! the sRGB decoding of c / 255), lit straight down by 100 lux, the patch facing the floor.
//! With one bounce the patch receives the floor's reflected light; the share reflected is
//! the patch's irradiance over the floor's. A Lambert floor reflects exactly its albedo, so
//! the rendered share must be the decoded grey within 1.5 % (this is asserted). SPICE's
//! bounce FIS (the shipped rules, default gloss and smoothness) is printed beside it; the
//! table is in docs/render.md.

use elumination::render::{self, Camera, Light, LightKind, Material, RenderOptions, SceneBuilder};
use elumination::FisRole;

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The patch's irradiance from the floor over the floor's own irradiance.
fn rendered_share(albedo: f32) -> f64 {
    let mut b = SceneBuilder::new();
    let floor = b.material(Material {
        specular: 0.0,
        ..Material::diffuse("floor", [albedo; 3])
    });
    let s = 20.0;
    let up = Some([[0.0, 1.0, 0.0]; 3]);
    b.triangle([[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s]], up, None, floor)
        .unwrap();
    b.triangle([[-s, 0.0, -s], [s, 0.0, s], [s, 0.0, -s]], up, None, floor)
        .unwrap();
    // A white Lambert patch: its radiance × π is its irradiance.
    let patch = b.material(Material {
        specular: 0.0,
        ..Material::diffuse("patch", [1.0; 3])
    });
    let p = 0.005;
    b.triangle(
        [[-p, 1.0, -p], [p, 1.0, p], [-p, 1.0, p]],
        None,
        None,
        patch,
    )
    .unwrap();
    b.triangle(
        [[-p, 1.0, -p], [p, 1.0, -p], [p, 1.0, p]],
        None,
        None,
        patch,
    )
    .unwrap();
    b.light(Light {
        name: "sun".into(),
        kind: LightKind::Directional,
        colour: [1.0; 3],
        intensity: 100.0,
        range: None,
        position: [0.0, 10.0, 0.0],
        direction: [0.0, -1.0, 0.0],
        size: 0.0,
    });
    let cam = b.camera(Camera::look_at(
        "up",
        [0.0, 0.9, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        0.05,
    ));
    b.activate(cam);
    let frame = render::render(
        &b.build(),
        &RenderOptions {
            width: 8,
            height: 8,
            samples: 1,
            bounces: 1,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let mean =
        frame.pixels().iter().map(|p| f64::from(p[1])).sum::<f64>() / frame.pixels().len() as f64;
    mean * std::f64::consts::PI / 100.0
}

#[test]
fn the_rendered_bounce_is_the_surfaces_albedo_beside_the_bounce_fis() {
    let fis = FisRole::Bounce.builtin();
    eprintln!("bounce: grey level | albedo (sRGB decoded) | rendered share | bounce FIS (gloss 50, smoothness 50)");
    for c in [0.0, 32.0, 64.0, 96.0, 128.0, 160.0, 192.0, 224.0, 255.0] {
        let albedo = srgb_to_linear(c / 255.0);
        let share = rendered_share(albedo as f32);
        let p = fis
            .evaluate_named(&[("colour", c), ("gloss", 50.0), ("smoothness", 50.0)])
            .unwrap()
            .outputs[0];
        eprintln!(
            "bounce: {c:>5.0} | {:>5.1} % | {:>5.1} % | {p:>5.1} %",
            100.0 * albedo,
            100.0 * share
        );
        assert!(
            (share - albedo).abs() <= 0.015 * albedo.max(0.01),
            "grey {c}: the render reflects {share}, the albedo is {albedo}"
        );
    }
}
