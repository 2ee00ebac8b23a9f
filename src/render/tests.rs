//! Whole-renderer tests: analytic radiance, shadows, symmetry, glTF reading, limits.

use super::math::V3;
use super::*;
use std::f32::consts::PI;

const W: u32 = 64;
const H: u32 = 48;

fn opts() -> RenderOptions {
    RenderOptions {
        width: W,
        height: H,
        samples: 1,
        ..RenderOptions::default()
    }
}

/// A 40 m square floor at y = 0 with a pure Lambert material of albedo `rho`.
fn floor(rho: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let m = b.material(Material {
        specular: 0.0,
        ..Material::diffuse("floor", [rho; 3])
    });
    let s = 20.0;
    let n = Some([[0.0, 1.0, 0.0]; 3]);
    b.triangle([[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s]], n, None, m)
        .unwrap();
    b.triangle([[-s, 0.0, -s], [s, 0.0, s], [s, 0.0, -s]], n, None, m)
        .unwrap();
    b
}

/// A camera at height `h` above the origin looking straight down, picture up = −Z.
fn down_camera(h: f32) -> Camera {
    Camera::look_at("down", [0.0, h, 0.0], [0.0; 3], [0.0, 0.0, -1.0], 0.9)
}

fn point(name: &str, at: [f32; 3], cd: f32, range: Option<f32>) -> Light {
    Light {
        name: name.into(),
        kind: LightKind::Point,
        colour: [1.0; 3],
        intensity: cd,
        range,
        position: at,
        direction: [0.0, -1.0, 0.0],
        size: 0.0,
    }
}

/// Where the centre of pixel (x, y) sees the floor y = 0.
fn floor_point(cam: &Camera, x: u32, y: u32) -> V3 {
    let r = cam.ray(x as f32 + 0.5, y as f32 + 0.5, W, H);
    let t = -r.origin.y / r.dir.y;
    r.origin + r.dir * t
}

fn px(f: &Frame, x: u32, y: u32) -> f32 {
    f.pixel(x, y).unwrap()[0]
}

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / b.abs().max(1e-12)
}

#[test]
fn point_light_above_a_lambert_plane_gives_rho_i_over_pi_d2() {
    let (rho, cd, d) = (0.8f32, 500.0f32, 2.0f32);
    let mut b = floor(rho);
    b.light(point("p", [0.0, d, 0.0], cd, None));
    let cam = down_camera(1.0);
    b.camera(cam.clone());
    let scene = b.build();
    let f = render(&scene, &opts()).unwrap();
    let expect = rho * cd / (PI * d * d);
    let got = px(&f, W / 2, H / 2);
    assert!(rel(got, expect) < 0.01, "{got} vs {expect}");
    // Every pixel against the exact formula at the point it sees.
    for (x, y) in [(0, 0), (10, 40), (63, 5), (40, 30)] {
        let p = floor_point(&cam, x, y);
        let r2 = p.x * p.x + p.z * p.z + d * d;
        let cos = d / r2.sqrt();
        let e = rho / PI * cd * cos / r2;
        assert!(
            rel(px(&f, x, y), e) < 1e-3,
            "({x},{y}) {} vs {e}",
            px(&f, x, y)
        );
    }
}

#[test]
fn cosine_law_at_an_oblique_angle() {
    let (rho, cd) = (0.5f32, 100.0f32);
    // Light 1.5 m up and 1.5 m to the side: 45° incidence at the origin.
    let mut b = floor(rho);
    b.light(point("p", [1.5, 1.5, 0.0], cd, None));
    b.camera(down_camera(1.0));
    let f = render(&b.build(), &opts()).unwrap();
    let cam = down_camera(1.0);
    let p = floor_point(&cam, W / 2, H / 2);
    let l = V3::new(1.5, 1.5, 0.0) - p;
    let r = l.length();
    let expect = rho / PI * cd * (l.y / r) / (r * r);
    assert!(rel(px(&f, W / 2, H / 2), expect) < 1e-3);
    // And about cos 45° / 4.5 m² of the light straight above.
    let rough = rho / PI * cd * std::f32::consts::FRAC_1_SQRT_2 / 4.5;
    assert!(rel(px(&f, W / 2, H / 2), rough) < 0.03);
}

#[test]
fn spot_falloff_between_the_cones_matches_the_specification() {
    let (rho, cd, d) = (0.6f32, 200.0f32, 2.0f32);
    let (inner, outer) = (0.15f32, 0.35f32);
    let mut b = floor(rho);
    b.light(Light {
        kind: LightKind::Spot {
            inner_cone_angle: inner,
            outer_cone_angle: outer,
        },
        ..point("spot", [0.0, d, 0.0], cd, None)
    });
    let cam = down_camera(1.0);
    b.camera(cam.clone());
    let f = render(&b.build(), &opts()).unwrap();
    let mut between = 0;
    for x in 0..W {
        let y = H / 2;
        let p = floor_point(&cam, x, y);
        let to_p = p - V3::new(0.0, d, 0.0);
        let r = to_p.length();
        let cos_theta = -to_p.y / r;
        let theta = cos_theta.acos();
        // The specification's sample code.
        let scale = 1.0 / (inner.cos() - outer.cos()).max(0.001);
        let a = (cos_theta * scale - outer.cos() * scale).clamp(0.0, 1.0);
        let expect = rho / PI * cd * a * a * cos_theta / (r * r);
        let got = px(&f, x, y);
        if theta > inner && theta < outer {
            between += 1;
            assert!(
                (got - expect).abs() <= 1e-3 * expect.max(1e-3),
                "θ {theta}: {got} vs {expect}"
            );
        }
        if theta >= outer {
            assert_eq!(got, 0.0, "outside the cone at θ {theta}");
        }
    }
    assert!(between >= 6, "only {between} pixels between the cones");
}

#[test]
fn range_window_applies_only_with_a_range() {
    let (rho, cd, d, range) = (0.7f32, 80.0f32, 1.0f32, 2.0f32);
    // The camera above the light (cameras are not geometry) sees out to r ≈ 2.2 m.
    let cam = down_camera(3.0);
    let frame_for = |range: Option<f32>| {
        let mut b = floor(rho);
        b.light(point("p", [0.0, d, 0.0], cd, range));
        b.camera(cam.clone());
        render(&b.build(), &opts()).unwrap()
    };
    let with = frame_for(Some(range));
    let without = frame_for(None);
    let mut cut = 0;
    for x in 0..W {
        let y = H / 2;
        let p = floor_point(&cam, x, y);
        let r2 = p.x * p.x + p.z * p.z + d * d;
        let r = r2.sqrt();
        let plain = rho / PI * cd * (d / r) / r2;
        let window = (1.0 - (r / range).powi(4)).clamp(0.0, 1.0);
        assert!(rel(px(&without, x, y), plain) < 1e-3);
        let got = px(&with, x, y);
        if r < range {
            assert!((got - plain * window).abs() <= 1e-3 * plain, "r {r}: {got}");
        } else {
            cut += 1;
            assert_eq!(got, 0.0, "beyond the range at r {r}");
        }
    }
    assert!(cut > 0, "the picture should reach beyond the range");
}

/// A 0.4 m square blocker at height 1 m centred at (cx, 1, 0).
fn blocker(b: &mut SceneBuilder, cx: f32) {
    let m = b.material(Material::diffuse("blocker", [0.5; 3]));
    let (y, s) = (1.0, 0.2);
    b.triangle(
        [[cx - s, y, -s], [cx - s, y, s], [cx + s, y, s]],
        None,
        None,
        m,
    )
    .unwrap();
    b.triangle(
        [[cx - s, y, -s], [cx + s, y, s], [cx + s, y, -s]],
        None,
        None,
        m,
    )
    .unwrap();
}

/// The pixel of a ground point seen by a camera looking down from (0, 3, 0).
fn pixel_of(cam: &Camera, p: [f32; 3]) -> (u32, u32) {
    let (x, y) = cam.project(p, W, H).unwrap();
    (x as u32, y as u32)
}

#[test]
fn a_blocker_casts_a_hard_shadow_that_follows_the_light() {
    let cam = Camera::look_at("c", [0.3, 3.0, 1.5], [0.3, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0);
    let shot = |light_x: f32, shadows: bool| {
        let mut b = floor(0.8);
        blocker(&mut b, 0.0);
        b.light(point("p", [light_x, 2.0, 0.0], 100.0, None));
        b.camera(cam.clone());
        render(&b.build(), &RenderOptions { shadows, ..opts() }).unwrap()
    };
    // Light above the blocker: the shadow is centred under it, at (0, 0, 0).
    // Light at x = 1: the shadow centre is where the line from the light through the
    // blocker's centre meets the floor: x = 0 - (1 - 0) * 1 / (2 - 1) = -1.
    let a = shot(0.0, true);
    let b = shot(1.0, true);
    // The shadows are 0.8 m squares (the blocker is halfway down); z = 0.2 is 0.2 m
    // inside them, and the camera sees the floor there past the blocker.
    let under = pixel_of(&cam, [0.0, 0.0, 0.2]);
    let moved = pixel_of(&cam, [-1.0, 0.0, 0.2]);
    let floor_seen = |f: &Frame, p: (u32, u32)| px(f, p.0, p.1);
    assert_eq!(floor_seen(&a, under), 0.0, "shadow under the blocker");
    assert!(floor_seen(&a, moved) > 0.0, "lit away from the blocker");
    assert_eq!(
        floor_seen(&b, moved),
        0.0,
        "the shadow moved with the light"
    );
    assert!(floor_seen(&b, under) > 0.0, "the old shadow is lit");
    // Without shadows nothing is black there.
    let c = shot(0.0, false);
    assert!(floor_seen(&c, under) > 0.0);
}

#[test]
fn a_mirror_symmetric_scene_renders_mirror_symmetric() {
    // Floor, a back wall and a box, all symmetric about x = 0; the camera on the axis.
    let build = |light_x: f32| {
        let mut b = floor(0.6);
        let m = b.material(Material {
            roughness: 0.4,
            ..Material::diffuse("wall", [0.3, 0.5, 0.7])
        });
        let z = -3.0;
        b.triangle(
            [[-4.0, 0.0, z], [4.0, 0.0, z], [4.0, 4.0, z]],
            None,
            None,
            m,
        )
        .unwrap();
        b.triangle(
            [[-4.0, 0.0, z], [4.0, 4.0, z], [-4.0, 4.0, z]],
            None,
            None,
            m,
        )
        .unwrap();
        // A box-ish wedge in the middle: one triangle symmetric about x = 0.
        b.triangle(
            [[-0.5, 0.0, -1.0], [0.5, 0.0, -1.0], [0.0, 1.2, -1.2]],
            None,
            None,
            m,
        )
        .unwrap();
        b.light(point("p", [light_x, 2.0, 0.5], 150.0, None));
        b.camera(Camera::look_at(
            "c",
            [0.0, 1.5, 3.0],
            [0.0, 0.8, -1.0],
            [0.0, 1.0, 0.0],
            0.9,
        ));
        render(&b.build(), &opts()).unwrap()
    };
    let left = build(-1.3);
    let right = build(1.3);
    let mut asym = 0.0f64;
    let mut diff = 0.0f64;
    let mut bad = 0;
    for y in 0..H {
        for x in 0..W {
            let m = W - 1 - x;
            let (a, b) = (left.pixel(x, y).unwrap(), right.pixel(m, y).unwrap());
            for c in 0..3 {
                diff += f64::from((a[c] - b[c]).abs());
                if (a[c] - b[c]).abs() > 1e-3 * a[c].abs().max(1e-3) {
                    bad += 1;
                }
                asym += f64::from((a[c] - left.pixel(m, y).unwrap()[c]).abs());
            }
        }
    }
    assert!(
        asym > 10.0 * diff.max(1e-6),
        "the light on one side must break symmetry: {asym} vs {diff}"
    );
    assert!(
        bad <= (W * H * 3 / 200) as usize,
        "{bad} channels differ from their mirror"
    );
}

#[test]
fn oversize_pictures_are_refused_before_allocating() {
    let scene = floor(0.5).build();
    let huge = RenderOptions {
        width: 100_000,
        height: 100_000,
        ..opts()
    };
    match render(&scene, &huge) {
        Err(RenderError::TooManyPixels {
            width: 100_000,
            height: 100_000,
            limit,
        }) => assert_eq!(limit, MAX_PIXELS),
        other => panic!("expected TooManyPixels, got {other:?}"),
    }
    // u32 × u32 does not overflow the check.
    let wide = RenderOptions {
        width: u32::MAX,
        height: u32::MAX,
        ..opts()
    };
    assert!(matches!(
        render(&scene, &wide),
        Err(RenderError::TooManyPixels { .. })
    ));
    let empty = RenderOptions { width: 0, ..opts() };
    assert!(matches!(
        render(&scene, &empty),
        Err(RenderError::EmptySize { .. })
    ));
    let none = RenderOptions {
        samples: 0,
        ..opts()
    };
    assert!(matches!(
        render(&scene, &none),
        Err(RenderError::Samples { .. })
    ));
    let nan = RenderOptions {
        ambient: [f32::NAN, 0.0, 0.0],
        ..opts()
    };
    assert!(matches!(
        render(&scene, &nan),
        Err(RenderError::NonFinite { .. })
    ));
    let msg = render(&scene, &huge).unwrap_err().to_string();
    assert_eq!(msg, "100000x100000 is more than the 67108864-pixel limit");
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("m", [0.5; 3]));
    // Collinear points, a repeated vertex, and a valid triangle.
    assert!(!b
        .triangle([[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], None, None, m)
        .unwrap());
    assert!(!b
        .triangle([[0.0; 3], [0.0; 3], [0.0, 1.0, 0.0]], None, None, m)
        .unwrap());
    // A sliver 1e-9 m high on a 1 m base: below the 1e-7 ratio.
    assert!(!b
        .triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.5, 1e-9, 0.0]], None, None, m)
        .unwrap());
    assert!(b
        .triangle([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], None, None, m)
        .unwrap());
    let s = b.build();
    assert_eq!(s.degenerate_triangles(), 3);
    assert_eq!(s.triangle_count(), 1);
    assert_eq!(
        s.warnings,
        vec!["skipped 3 degenerate (zero-area) triangles"]
    );
    // Non-finite input is an error, not a skip.
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("m", [0.5; 3]));
    assert!(matches!(
        b.triangle(
            [[f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            None,
            None,
            m
        ),
        Err(RenderError::NonFinite { .. })
    ));
    // The box set writes each plane (zero thickness) as one quad: nothing degenerate.
    let scene = RenderScene::from_scene(&crate::scene::cornell_box()).unwrap();
    assert_eq!(scene.degenerate_triangles(), 0);
    assert_eq!(scene.triangle_count(), 5 * 2 + 12);
}

// ---------------------------------------------------------------------------------------
// glTF documents written by hand

fn b64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF with a unit cube mesh, one node per (translation, colour) box, a camera node
/// with the given translation and rotation quaternion, and a directional light.
fn boxes_gltf(
    boxes: &[([f32; 3], [f32; 3])],
    cam_t: [f32; 3],
    cam_q: [f32; 4],
    extra: &str,
) -> String {
    let mut pos: Vec<f32> = Vec::new();
    let mut idx: Vec<u16> = Vec::new();
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, u, v) in faces {
        let base = (pos.len() / 3) as u16;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            for k in 0..3 {
                pos.push(0.5 * (n[k] + su * u[k] + sv * v[k]));
            }
        }
        idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    let mut bin: Vec<u8> = pos.iter().flat_map(|f| f.to_le_bytes()).collect();
    let pos_len = bin.len();
    bin.extend(idx.iter().flat_map(|i| i.to_le_bytes()));
    let idx_len = bin.len() - pos_len;
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
    for (i, (t, c)) in boxes.iter().enumerate() {
        materials.push(format!(
            r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[{},{},{},1],"metallicFactor":0,"roughnessFactor":1}}}}"#,
            c[0], c[1], c[2]
        ));
        nodes.push(format!(
            r#"{{"name":"box{i}","mesh":{i},"translation":[{},{},{}]}}"#,
            t[0], t[1], t[2]
        ));
    }
    let meshes: Vec<String> = (0..boxes.len())
        .map(|i| {
            format!(
                r#"{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":{i}}}]}}"#
            )
        })
        .collect();
    let n = boxes.len();
    nodes.push(format!(
        r#"{{"name":"cam","camera":0,"translation":[{},{},{}],"rotation":[{},{},{},{}]}}"#,
        cam_t[0], cam_t[1], cam_t[2], cam_q[0], cam_q[1], cam_q[2], cam_q[3]
    ));
    nodes.push(
        r#"{"name":"sun","extensions":{"KHR_lights_punctual":{"light":0}},"rotation":[-0.3826834,0,0,0.9238795]}"#
            .to_string(),
    );
    let scene_nodes: Vec<String> = (0..n + 2).map(|i| i.to_string()).collect();
    format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_lights_punctual"],
"extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"directional","intensity":1000}}]}}}},
"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"materials":[{}],
"cameras":[{{"type":"perspective","perspective":{{"yfov":0.8,"znear":0.05}}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":24,"type":"VEC3","min":[-0.5,-0.5,-0.5],"max":[0.5,0.5,0.5]}},
{{"bufferView":1,"componentType":5123,"count":36,"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pos_len}}},{{"buffer":0,"byteOffset":{pos_len},"byteLength":{idx_len}}}],
"buffers":[{{"byteLength":{}{}}}]}}"#,
        scene_nodes.join(","),
        nodes.join(","),
        meshes.join(","),
        materials.join(","),
        bin.len(),
        if extra.is_empty() {
            format!(
                r#","uri":"data:application/octet-stream;base64,{}""#,
                b64(&bin)
            )
        } else {
            extra.to_string()
        }
    )
}

/// Mean linear RGB of the left and right thirds of the picture.
fn sides(f: &Frame) -> ([f32; 3], [f32; 3]) {
    let mut l = [0.0f32; 3];
    let mut r = [0.0f32; 3];
    for y in 0..f.height() {
        for x in 0..f.width() {
            let p = f.pixel(x, y).unwrap();
            let target = if x < f.width() / 3 {
                &mut l
            } else if x >= 2 * f.width() / 3 {
                &mut r
            } else {
                continue;
            };
            for c in 0..3 {
                target[c] += p[c];
            }
        }
    }
    (l, r)
}

#[test]
fn a_gltf_camera_keeps_left_on_the_left() {
    let boxes = [
        ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    ];
    // Camera at z = +4 with identity rotation: it looks down −Z at both boxes; the red
    // box (x = −1) is on the left of the picture.
    let text = boxes_gltf(&boxes, [0.0, 0.0, 4.0], [0.0, 0.0, 0.0, 1.0], "");
    let scene = RenderScene::from_gltf_slice(text.as_bytes(), None).unwrap();
    assert_eq!(scene.cameras.len(), 1);
    assert_eq!(scene.lights.len(), 1);
    assert_eq!(scene.triangle_count(), 24);
    // The sun node is pitched −45° about X: −Z turns down towards −Y.
    let d = scene.lights[0].direction;
    assert!((d[1] + std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-5 && (d[2] - d[1]).abs() < 1e-5);
    let f = render(&scene, &opts()).unwrap();
    let (l, r) = sides(&f);
    assert!(l[0] > 10.0 * l[1] && l[0] > 0.0, "left is red: {l:?}");
    assert!(r[1] > 10.0 * r[0] && r[1] > 0.0, "right is green: {r:?}");
    // Turned 180° about Y and placed at z = −4, the camera looks back along +Z: now the
    // red box is on the right.
    let text = boxes_gltf(&boxes, [0.0, 0.0, -4.0], [0.0, 1.0, 0.0, 0.0], "");
    let scene = RenderScene::from_gltf_slice(text.as_bytes(), None).unwrap();
    let f = render(
        &scene,
        &RenderOptions {
            ambient: [1.0; 3],
            ..opts()
        },
    )
    .unwrap();
    let (l, r) = sides(&f);
    assert!(r[0] > 10.0 * r[1], "right is red from behind: {r:?}");
    assert!(l[1] > 10.0 * l[0], "left is green from behind: {l:?}");
}

#[test]
fn gltf_errors_are_typed() {
    let boxes = [([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])];
    // External buffer that does not exist.
    let dir = tempfile::tempdir().unwrap();
    let text = boxes_gltf(
        &boxes,
        [0.0, 0.0, 4.0],
        [0.0, 0.0, 0.0, 1.0],
        r#","uri":"missing.bin""#,
    );
    match RenderScene::from_gltf_slice(text.as_bytes(), Some(dir.path())) {
        Err(RenderError::Gltf { path, .. }) => assert_eq!(path, "buffers"),
        other => panic!("expected a buffers error, got {other:?}"),
    }
    // No directory to resolve it in.
    assert!(matches!(
        RenderScene::from_gltf_slice(text.as_bytes(), None),
        Err(RenderError::Gltf { .. })
    ));
    // Not glTF at all.
    assert!(matches!(
        RenderScene::from_gltf_slice(b"\x89PNG garbage", None),
        Err(RenderError::NotGltf(_))
    ));
    assert!(matches!(
        RenderScene::from_gltf_slice(b"[1, 2]", None),
        Err(RenderError::NotGltf(_))
    ));
    // An index past the vertices.
    let good = boxes_gltf(&boxes, [0.0, 0.0, 4.0], [0.0, 0.0, 0.0, 1.0], "");
    let bad = good.replace(r#""count":24"#, r#""count":20"#);
    let err = RenderScene::from_gltf_slice(bad.as_bytes(), None).unwrap_err();
    assert!(err.to_string().contains("out of range"), "{err}");
    // A POSITION attribute pointing at no accessor.
    let bad = good.replace(r#""POSITION":0"#, r#""POSITION":9"#);
    let err = RenderScene::from_gltf_slice(bad.as_bytes(), None).unwrap_err();
    assert!(err.to_string().contains("does not exist"), "{err}");
    // An unknown camera name.
    let scene = RenderScene::from_gltf_slice(good.as_bytes(), None).unwrap();
    let err = render(
        &scene,
        &RenderOptions {
            camera: Some("nope".into()),
            ..opts()
        },
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "no camera named \"nope\" (the scene has: cam)"
    );
    // From a file, with its buffer next to it.
    let path = dir.path().join("scene.gltf");
    std::fs::write(&path, &good).unwrap();
    assert_eq!(
        RenderScene::from_gltf_path(&path).unwrap().triangle_count(),
        12
    );
    assert!(matches!(
        RenderScene::from_gltf_path(&dir.path().join("none.gltf")),
        Err(RenderError::Io(_))
    ));
}

#[test]
fn base_colour_texture_is_srgb_decoded() {
    // A 1×1 PNG texture of sRGB 188 (linear 0.5) on a box lit by ambient light only.
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_pixel(1, 1, image::Rgb([188, 188, 188]))
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    let boxes = [([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])];
    let text = boxes_gltf(&boxes, [0.0, 0.0, 3.0], [0.0, 0.0, 0.0, 1.0], "")
        .replace(
            r#""metallicFactor":0"#,
            r#""baseColorTexture":{"index":0},"metallicFactor":0"#,
        )
        .replace(
            r#""attributes":{"POSITION":0}"#,
            r#""attributes":{"POSITION":0,"TEXCOORD_0":2}"#,
        )
        .replace(
            r#""type":"SCALAR"}],"#,
            r#""type":"SCALAR"},{"componentType":5126,"count":24,"type":"VEC2","bufferView":0}],"#,
        )
        .replacen(
            r#""scene":0,"#,
            &format!(
                r#""scene":0,"textures":[{{"source":0}}],"images":[{{"uri":"data:image/png;base64,{}"}}],"#,
                b64(png.get_ref())
            ),
            1,
        );
    let scene = RenderScene::from_gltf_slice(text.as_bytes(), None).unwrap();
    assert_eq!(scene.textures.len(), 1);
    let t = scene.textures[0].texels[0][0];
    assert!((t - 0.5029).abs() < 1e-3, "{t}");
    let mut o = opts();
    o.ambient = [1.0; 3];
    let mut scene = scene;
    scene.lights.clear();
    let f = render(&scene, &o).unwrap();
    // Ambient radiance 1 on diffuse colour 0.5 gives 0.5 at the centre.
    assert!((px(&f, W / 2, H / 2) - t).abs() < 1e-4);
}

#[test]
fn png_of_a_render_reads_back() {
    let mut b = floor(0.8);
    b.light(point("p", [0.0, 2.0, 0.0], 500.0 * 4.0, None));
    b.camera(down_camera(1.0));
    let f = render(&b.build(), &opts()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.png");
    let tone = ToneMapping::default();
    f.to_png(&path, &tone).unwrap();
    let back = image::open(&path).unwrap().to_rgb8();
    assert_eq!(back.dimensions(), (W, H));
    // 500 lux at the centre: middle grey, ACES-mapped 0.267, sRGB ≈ 0.55 → 141.
    let c = back.get_pixel(W / 2, H / 2).0[0];
    let expect = (tone.encode(0.8 * 500.0 / PI) * 255.0 + 0.5) as u8;
    assert_eq!(c, expect);
    assert!((135..=147).contains(&c), "{c}");
    let exr = dir.path().join("r.exr");
    f.to_exr(&exr).unwrap();
    let back = image::open(&exr).unwrap().to_rgb32f();
    assert_eq!(
        back.get_pixel(W / 2, H / 2).0,
        f.pixel(W / 2, H / 2).unwrap()
    );
}

#[test]
fn antialiasing_averages_an_edge() {
    // Half the picture is a lit floor, half black sky: the edge pixels take values
    // between, and the totals agree with one sample per pixel to a few percent.
    let mut b = floor(0.5);
    b.light(Light {
        kind: LightKind::Directional,
        ..point("sun", [0.0; 3], 100.0, None)
    });
    b.camera(Camera::look_at(
        "c",
        [0.0, 1.0, 0.0],
        [0.0, 1.0, -5.0],
        [0.0, 1.0, 0.0],
        0.8,
    ));
    let scene = b.build();
    let one = render(&scene, &opts()).unwrap();
    let aa = render(
        &scene,
        &RenderOptions {
            samples: 16,
            ..opts()
        },
    )
    .unwrap();
    let lit = 0.5 / PI * 100.0;
    let between = aa
        .pixels()
        .iter()
        .filter(|p| p[0] > 0.05 * lit && p[0] < 0.95 * lit)
        .count();
    assert!(between >= W as usize / 2, "{between} edge pixels");
    let (m1, m2) = (one.mean_luminance(), aa.mean_luminance());
    assert!(rel(m2, m1) < 0.05, "{m1} vs {m2}");
    // Deterministic: the same picture twice.
    assert_eq!(
        aa,
        render(
            &scene,
            &RenderOptions {
                samples: 16,
                ..opts()
            }
        )
        .unwrap()
    );
}

#[test]
fn the_bundled_scene_rigged_from_the_default_still_renders_lit() {
    let scene = crate::scene::cornell_box();
    let decoded = crate::analysis::decode_bytes(
        crate::analysis::DEFAULT_STILL,
        &crate::analysis::DecodeLimits::default(),
    )
    .unwrap();
    let report = crate::analysis::analyse(
        &decoded,
        crate::analysis::DEFAULT_STILL_NAME,
        &crate::analysis::Params::default(),
    )
    .unwrap();
    let systems = crate::spice::Systems {
        bounce: crate::spice::bounce::system(),
        decision: crate::spice::decision::system(),
    };
    let placed = crate::spice::plan(
        &scene,
        &report.analysis,
        systems,
        crate::spice::Options::default(),
    )
    .unwrap();
    let doc = crate::rig::RigDocument {
        scene: crate::scene::DEFAULT_SCENE_NAME.into(),
        source: crate::analysis::DEFAULT_STILL_NAME.into(),
        content: crate::rig::RigContent::Alternatives(placed.rigs),
    };
    let rs = RenderScene::from_rig(&scene, &doc).unwrap();
    assert!(rs.lights.len() >= 3, "the scene's light and the rig's");
    assert_eq!(rs.cameras[rs.active_camera.unwrap()].name, "cam_main");
    let o = RenderOptions {
        width: 96,
        height: 54,
        samples: 1,
        ..Default::default()
    };
    let f = render(&rs, &o).unwrap();
    let lit = f
        .pixels()
        .iter()
        .filter(|p| Frame::luminance_of(**p) > 0.0)
        .count();
    assert!(lit > f.pixels().len() / 2, "{lit} lit pixels");
    // Shadows: where the figure blocks a light, pixels are much darker than without
    // shadow rays.
    let open = render(
        &rs,
        &RenderOptions {
            shadows: false,
            ..o
        },
    )
    .unwrap();
    let shadowed = f
        .pixels()
        .iter()
        .zip(open.pixels())
        .filter(|(a, b)| Frame::luminance_of(**a) < 0.5 * Frame::luminance_of(**b))
        .count();
    assert!(shadowed >= 5, "{shadowed} shadowed pixels");
}

#[test]
fn adaptive_antialiasing_matches_full_supersampling() {
    // Geometry edges (the blocker, the floor's horizon) and a hard shadow edge.
    let mut b = floor(0.8);
    blocker(&mut b, 0.0);
    b.light(point("p", [0.7, 2.0, 0.3], 100.0, None));
    b.camera(Camera::look_at(
        "c",
        [0.3, 2.0, 3.0],
        [0.0, 0.5, 0.0],
        [0.0, 1.0, 0.0],
        1.0,
    ));
    let scene = b.build();
    let o = RenderOptions {
        samples: 4,
        ..opts()
    };
    let adaptive = render(&scene, &o).unwrap();
    let full = render(
        &scene,
        &RenderOptions {
            adaptive: false,
            ..o.clone()
        },
    )
    .unwrap();
    let reference = render(
        &scene,
        &RenderOptions {
            samples: 64,
            adaptive: false,
            ..o
        },
    )
    .unwrap();
    let same = adaptive
        .pixels()
        .iter()
        .zip(full.pixels())
        .filter(|(a, f)| a == f)
        .count();
    let n = adaptive.pixels().len();
    // Refined pixels take the very same stratified samples as full supersampling.
    assert!(same > n / 50, "edges were refined: {same} of {n}");
    assert!(same < n / 2, "smooth pixels were not: {same} of {n}");
    // Against a 64-sample reference the adaptive picture is as good as 4 samples
    // everywhere, and no kept centre sample is far off.
    let err = |f: &Frame| -> (f64, f32) {
        let mut sum = 0.0f64;
        let mut worst = 0.0f32;
        for (a, r) in f.pixels().iter().zip(reference.pixels()) {
            for c in 0..3 {
                sum += f64::from((a[c] - r[c]).abs());
                worst = worst.max((a[c] - r[c]).abs());
            }
        }
        (sum, worst)
    };
    let (ea, _) = err(&adaptive);
    let (ef, _) = err(&full);
    assert!(ea <= 1.25 * ef, "adaptive error {ea} vs full {ef}");
    let lit = 0.8 / PI * 100.0 / 4.0;
    for ((a, f), r) in adaptive
        .pixels()
        .iter()
        .zip(full.pixels())
        .zip(reference.pixels())
    {
        if a != f {
            for c in 0..3 {
                assert!((a[c] - r[c]).abs() < 0.03 * lit, "{a:?} vs reference {r:?}");
            }
        }
    }
}

/// Fraction of a disk of radius `r` on the far side of a chord at signed distance `c` from
/// its centre (the part with coordinate > c).
fn disk_fraction_beyond(c: f32, r: f32) -> f32 {
    let c = c.clamp(-r, r);
    (r * r * (c / r).acos() - c * (r * r - c * c).sqrt()) / (PI * r * r)
}

#[test]
fn soft_shadows_have_an_umbra_and_a_penumbra_as_the_geometry_says() {
    // A sphere light of radius 0.1 m at (0, 2, 0) over the 0.4 m blocker at height 1: the
    // hard shadow's edge is at x = 0.4 on the floor; from a floor point at x the light's
    // points u (across x) are hidden when the line crosses y = 1 inside the blocker, u <
    // 0.4 − x: umbra for x < 0.3, penumbra to x = 0.5, and half lit at the hard edge.
    let cam = Camera::look_at("c", [0.3, 3.0, 1.5], [0.3, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0);
    let shot = |soft: f32, shadows: bool| {
        let mut b = floor(0.8);
        blocker(&mut b, 0.0);
        b.light(point("p", [0.0, 2.0, 0.0], 100.0, None));
        b.camera(cam.clone());
        render(
            &b.build(),
            &RenderOptions {
                shadows,
                soft_shadow_radius: soft,
                ..opts()
            },
        )
        .unwrap()
    };
    let (soft, hard, open) = (shot(0.1, true), shot(0.0, true), shot(0.0, false));
    let mut checked = (0, 0, 0);
    for x in 0..W {
        let y = pixel_of(&cam, [0.0, 0.0, 0.0]).1;
        let p = floor_point(&cam, x, y);
        if p.z.abs() > 0.05 || p.x < 0.0 {
            continue;
        }
        let unshadowed = px(&open, x, y);
        let lit = px(&soft, x, y) / unshadowed;
        let expect = disk_fraction_beyond(0.4 - p.x, 0.1);
        assert!(
            (lit - expect).abs() <= 0.1,
            "x = {:.3}: {lit:.3} of the light seen, {expect:.3} expected",
            p.x
        );
        if p.x < 0.28 {
            assert_eq!(px(&soft, x, y), 0.0, "umbra at x = {}", p.x);
            checked.0 += 1;
        } else if p.x > 0.32 && p.x < 0.48 {
            assert!(lit > 0.0 && lit < 1.0, "penumbra at x = {}: {lit}", p.x);
            // The hard shadow is all or nothing there.
            let h = px(&hard, x, y) / unshadowed;
            assert!(h == 0.0 || (h - 1.0).abs() < 1e-6);
            checked.1 += 1;
        } else if p.x > 0.52 {
            assert!((lit - 1.0).abs() < 1e-6, "lit at x = {}", p.x);
            checked.2 += 1;
        }
    }
    assert!(
        checked.0 > 0 && checked.1 > 0 && checked.2 > 0,
        "{checked:?}"
    );
}

#[test]
fn one_bounce_off_a_lit_floor_is_its_albedo_times_the_floors_irradiance() {
    // A small patch 1 m over a wide Lambert floor (albedo 0.5) lit straight down by 100 lux,
    // the patch facing the floor (no direct light): the floor's radiance 0.5 · 100 / π
    // fills the patch's hemisphere, so one bounce gives the patch (albedo 0.8, Lambert)
    // 0.8 · 0.5 · 100 / π cd/m²; without bounces it is black.
    let shot = |bounces: u32| {
        let mut b = floor(0.5);
        let m = b.material(Material {
            specular: 0.0,
            ..Material::diffuse("patch", [0.8; 3])
        });
        // 1 cm: its own shadow on the floor is too small for any indirect ray to meet.
        let s = 0.005;
        b.triangle([[-s, 1.0, -s], [s, 1.0, s], [-s, 1.0, s]], None, None, m)
            .unwrap();
        b.triangle([[-s, 1.0, -s], [s, 1.0, -s], [s, 1.0, s]], None, None, m)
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
        let c = b.camera(Camera::look_at(
            "up",
            [0.0, 0.9, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, -1.0],
            0.05,
        ));
        b.activate(c);
        render(
            &b.build(),
            &RenderOptions {
                width: 8,
                height: 8,
                samples: 1,
                bounces,
                ..RenderOptions::default()
            },
        )
        .unwrap()
    };
    let expect = 0.8 * 0.5 * 100.0 / PI;
    let one = shot(1);
    // Each pixel's 16 stratified rays; one may meet the patch's own 1 cm shadow on the
    // floor straight below it (real, and left out of the analytic value): the mean is
    // within 1 %, every pixel within one ray (1/16).
    let mean = one.pixels().iter().map(|p| p[0]).sum::<f32>() / one.pixels().len() as f32;
    assert!(rel(mean, expect) < 0.01, "{mean} vs {expect}");
    for p in one.pixels() {
        assert!(
            p[0] >= expect * (1.0 - 1.0 / 16.0) - 1e-4 && p[0] <= expect * 1.001,
            "{}",
            p[0]
        );
    }
    assert!(shot(0).pixels().iter().all(|p| p[0] == 0.0));
    // The bounce is the same with two bounces (the patch sends back almost nothing).
    let two = shot(2);
    assert!(rel(two.pixels()[27][0], one.pixels()[27][0]) < 0.02);
}

#[test]
fn a_lights_own_size_softens_its_shadow_as_the_renders_radius_does_and_takes_precedence() {
    // The blocker's shadow from a light 0.2 m wide (its `size`, as a rig's `areaSize`
    // gives it) is the shadow of the render's soft-shadow radius 0.1 m, pixel for pixel;
    // the light's own size wins over a render-wide radius, and a second light without a
    // size keeps that radius.
    let cam = Camera::look_at("c", [0.3, 3.0, 1.5], [0.3, 0.0, 0.0], [0.0, 1.0, 0.0], 1.0);
    let shot = |lights: Vec<Light>, soft: f32| {
        let mut b = floor(0.8);
        blocker(&mut b, 0.0);
        for l in lights {
            b.light(l);
        }
        b.camera(cam.clone());
        render(
            &b.build(),
            &RenderOptions {
                soft_shadow_radius: soft,
                ..opts()
            },
        )
        .unwrap()
    };
    let sized = |d: f32| Light {
        size: d,
        ..point("p", [0.0, 2.0, 0.0], 100.0, None)
    };
    let by_size = shot(vec![sized(0.2)], 0.0);
    let by_radius = shot(vec![sized(0.0)], 0.1);
    let hard = shot(vec![sized(0.0)], 0.0);
    assert_eq!(by_size.pixels(), by_radius.pixels());
    assert_ne!(by_size.pixels(), hard.pixels());
    // Its own 0.2 m over a render-wide 0.4 m radius: still the 0.1 m shadow.
    assert_eq!(shot(vec![sized(0.2)], 0.4).pixels(), by_size.pixels());
    // A light of no size beside it takes the render's radius, not the other's size.
    let other = point("q", [0.5, 2.0, 0.2], 50.0, None);
    let pair = shot(vec![sized(0.2), other.clone()], 0.0);
    let pair_soft_other = shot(vec![sized(0.2), other], 0.3);
    assert_ne!(pair.pixels(), pair_soft_other.pixels());
}

#[test]
fn bad_soft_shadow_radius_and_bounces_are_refused() {
    for (r, n) in [(-0.1, 0), (f32::NAN, 0), (0.0, MAX_BOUNCES + 1)] {
        let o = RenderOptions {
            soft_shadow_radius: r,
            bounces: n,
            ..opts()
        };
        assert!(o.check().is_err(), "{r} {n}");
    }
}

#[test]
fn lighting_kept_surfaces_gives_the_one_sample_render_bit_for_bit() {
    // The fit's previews light the camera's first surfaces again and again: they must be
    // the pixels a one-sample render without bounces makes, in every shading path (hard
    // and soft shadows, ambient light, a spot, the background where nothing is hit).
    let cam = Camera::look_at("c", [0.3, 3.0, 1.5], [0.3, 0.0, 0.0], [0.0, 1.0, 0.0], 1.4);
    let mut b = floor(0.8);
    blocker(&mut b, 0.0);
    b.camera(cam.clone());
    let scene = b.build();
    let spot = Light {
        kind: LightKind::Spot {
            inner_cone_angle: 0.2,
            outer_cone_angle: 0.5,
        },
        direction: [0.2, -1.0, 0.1],
        ..point("s", [-0.7, 2.5, 0.4], 300.0, Some(8.0))
    };
    let lights = [point("p", [0.6, 2.0, -0.3], 100.0, None), spot];
    for (soft, ambient) in [(0.0, [0.0; 3]), (0.25, [0.02, 0.05, 0.01])] {
        let o = RenderOptions {
            soft_shadow_radius: soft,
            ambient,
            background: [0.1, 0.2, 0.3],
            ..opts()
        };
        let surfaces = Surfaces::new(&scene, &cam, &o).unwrap();
        for lit in [&lights[..1], &lights[1..], &lights[..]] {
            let want = render_lit(&scene, lit, &cam, &o).unwrap();
            let got = render_lit_on(&scene, &surfaces, lit, &o).unwrap();
            assert_eq!((got.width, got.height), (W, H));
            assert!(
                want.pixels() == got.pixels(),
                "soft {soft}: the pixels differ"
            );
            assert!(want.pixels().iter().any(|p| p[0] > 0.0), "something is lit");
        }
    }
}
