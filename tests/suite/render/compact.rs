//! The compact render scene (issue 23, part 4: shared vertices, materials by runs, the
//! build's temporaries let go of early) renders the same pixels, bit for bit, as the
//! per-triangle scene before it. The golden digests below were taken with the code before
//! the change (commit 47a8c44, this file's `scene_glb` and `digest` built against it) and
//! are compared exactly: any change of a single pixel's last bit fails.
//!
//! The scene covers what the compact form stores differently: indexed triangles sharing
//! vertices, a vertex normal of zero length (the geometric normal stands in), a primitive
//! without normals, UVs read through a texture, two primitives of one mesh with other
//! materials (runs), a triangle strip and a fan without indices, a degenerate triangle
//! (skipped), a mesh instanced twice (once mirrored, non-uniformly scaled), point, spot and
//! directional lights; rendered with adaptive antialiasing and with a bounce of indirect
//! light.

use elumination::render::{self, RenderOptions, RenderScene};
use serde_json::json;

/// Positions, normals, UVs and u16 indices of a mesh.
type Mesh = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<u16>);

/// A UV sphere: positions, normals, UVs, u16 indices.
fn sphere(rings: u32, segments: u32) -> Mesh {
    let (mut p, mut n, mut uv, mut idx) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..=rings {
        let v = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let u = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let d = [v.sin() * u.cos(), v.cos(), -v.sin() * u.sin()];
            // Every 7th normal of zero length: the triangle's geometric normal stands in.
            n.push(if (i * (segments + 1) + j) % 7 == 3 {
                [0.0; 3]
            } else {
                d
            });
            p.push(d.map(|c| c * 0.5));
            uv.push([j as f32 / segments as f32 * 2.0, i as f32 / rings as f32]);
        }
    }
    let row = segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (i * row + j, (i + 1) * row + j);
            idx.extend([a, b, a + 1, a + 1, b, b + 1].map(|k| k as u16));
        }
    }
    (p, n, uv, idx)
}

fn checker_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(16, 16, |x, y| {
        if (x / 4 + y / 4) % 2 == 0 {
            image::Rgb([220, 190, 150])
        } else {
            image::Rgb([40, 90, 160])
        }
    });
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

/// The test scene as a `.glb`.
pub fn scene_glb() -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut view = |bin: &mut Vec<u8>, bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    let (p, n, uv, idx) = sphere(10, 20);
    let vp = view(&mut bin, &f32s(p.as_flattened()));
    let vn = view(&mut bin, &f32s(n.as_flattened()));
    let vuv = view(&mut bin, &f32s(uv.as_flattened()));
    let vidx = view(
        &mut bin,
        &idx.iter()
            .flat_map(|i| i.to_le_bytes())
            .collect::<Vec<u8>>(),
    );
    // The floor: a quad of two triangles, indexed, with normals, another material.
    let floor_p: [[f32; 3]; 4] = [
        [-3.0, 0.0, -3.0],
        [3.0, 0.0, -3.0],
        [3.0, 0.0, 3.0],
        [-3.0, 0.0, 3.0],
    ];
    let floor_n = [[0.0f32, 1.0, 0.0]; 4];
    let vfp = view(&mut bin, &f32s(floor_p.as_flattened()));
    let vfn = view(&mut bin, &f32s(floor_n.as_flattened()));
    let vfi = view(&mut bin, &[0u8, 3, 2, 0, 2, 1]);
    // A wavy strip without normals or indices.
    let strip: Vec<[f32; 3]> = (0..14)
        .map(|k| {
            let x = -1.2 + 0.2 * (k / 2) as f32;
            let y = 0.3 + 0.5 * (k % 2) as f32;
            [x, y, 0.15 * (3.0 * x).sin()]
        })
        .collect();
    let vs = view(&mut bin, &f32s(strip.as_flattened()));
    // A fan with normals, u8 indices and one degenerate triangle (a repeated index).
    let mut fan_p = vec![[0.0f32, 0.0, 0.0]];
    let mut fan_n = vec![[0.0f32, 0.0, 1.0]];
    for k in 0..9 {
        let a = k as f32 * 0.6;
        fan_p.push([0.6 * a.cos(), 0.6 * a.sin(), 0.05 * k as f32]);
        fan_n.push([0.2 * a.cos(), 0.2 * a.sin(), 1.0]);
    }
    let vfanp = view(&mut bin, &f32s(fan_p.as_flattened()));
    let vfann = view(&mut bin, &f32s(fan_n.as_flattened()));
    let vfani = view(&mut bin, &[0u8, 1, 2, 3, 3, 4, 5, 6, 7, 8, 9]);
    let png = checker_png();
    let vpng = view(&mut bin, &png);
    let sphere_count = p.len();
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "color": [1.0, 0.9, 0.8], "intensity": 40.0},
            {"type": "spot", "color": [0.6, 0.7, 1.0], "intensity": 60.0,
             "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}},
            {"type": "directional", "color": [1.0, 1.0, 1.0], "intensity": 0.8}
        ]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4, 5, 6, 7]}],
        "nodes": [
            {"name": "char_ball", "mesh": 0, "translation": [0.0, 0.9, 0.0],
             "rotation": [0.0, 0.38268343, 0.0, 0.9238795]},
            {"name": "ball_mirrored", "mesh": 0, "translation": [1.3, 0.5, 0.4],
             "scale": [-0.6, 0.8, 0.5]},
            {"name": "strip", "mesh": 1, "translation": [0.0, 0.0, -1.2]},
            {"name": "fan", "mesh": 2, "translation": [-1.4, 0.8, 0.6],
             "rotation": [0.2588190, 0.0, 0.0, 0.9659258]},
            {"name": "cam", "camera": 0, "translation": [0.3, 1.4, 4.2],
             "rotation": [-0.0871557, 0.0, 0.0, 0.9961947]},
            {"name": "key", "translation": [2.0, 3.0, 2.5],
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "spot", "translation": [-2.0, 2.5, 2.0],
             "rotation": [-0.2705981, -0.2705981, -0.0, 0.9238795],
             "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"name": "sun", "rotation": [-0.5, 0.3, 0.1, 0.8062258],
             "extensions": {"KHR_lights_punctual": {"light": 2}}}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}}],
        "materials": [
            {"name": "checker", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1.0],
             "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.5}},
            {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.45, 0.4, 1.0],
             "metallicFactor": 0.0, "roughnessFactor": 0.9}},
            {"name": "metal", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.3, 1.0],
             "metallicFactor": 0.7, "roughnessFactor": 0.3}}
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 10497, "wrapT": 33071}],
        "images": [{"bufferView": vpng, "mimeType": "image/png"}],
        "meshes": [
            {"name": "ball", "primitives": [
                {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3,
                 "material": 0},
                {"attributes": {"POSITION": 4, "NORMAL": 5}, "indices": 6, "material": 1}
            ]},
            {"name": "strip", "primitives": [
                {"attributes": {"POSITION": 7}, "mode": 5, "material": 2}
            ]},
            {"name": "fan", "primitives": [
                {"attributes": {"POSITION": 8, "NORMAL": 9}, "indices": 10, "mode": 6,
                 "material": 1}
            ]}
        ],
        "accessors": [
            {"bufferView": vp, "componentType": 5126, "count": sphere_count, "type": "VEC3",
             "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
            {"bufferView": vn, "componentType": 5126, "count": sphere_count, "type": "VEC3"},
            {"bufferView": vuv, "componentType": 5126, "count": sphere_count, "type": "VEC2"},
            {"bufferView": vidx, "componentType": 5123, "count": idx.len(), "type": "SCALAR"},
            {"bufferView": vfp, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-3.0, 0.0, -3.0], "max": [3.0, 0.0, 3.0]},
            {"bufferView": vfn, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": vfi, "componentType": 5121, "count": 6, "type": "SCALAR"},
            {"bufferView": vs, "componentType": 5126, "count": strip.len(), "type": "VEC3",
             "min": [-1.2, 0.3, -0.15], "max": [0.0, 0.8, 0.15]},
            {"bufferView": vfanp, "componentType": 5126, "count": fan_p.len(), "type": "VEC3",
             "min": [-0.6, -0.6, 0.0], "max": [0.6, 0.6, 0.4]},
            {"bufferView": vfann, "componentType": 5126, "count": fan_n.len(), "type": "VEC3"},
            {"bufferView": vfani, "componentType": 5121, "count": 11, "type": "SCALAR"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    let mut text = serde_json::to_vec(&doc).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// FNV-1a over the triangle counts and every pixel's bits.
pub fn digest(scene: &RenderScene, frame: &render::Frame) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(&(scene.triangle_count() as u64).to_le_bytes());
    eat(&(scene.degenerate_triangles() as u64).to_le_bytes());
    for p in frame.pixels() {
        for c in p {
            eat(&c.to_bits().to_le_bytes());
        }
    }
    h
}

/// The renders compared: adaptive antialiasing (4 samples), and 1 sample with one bounce.
pub fn renders() -> Vec<(&'static str, RenderOptions)> {
    vec![
        (
            "adaptive",
            RenderOptions {
                width: 160,
                height: 120,
                ..RenderOptions::default()
            },
        ),
        (
            "bounce",
            RenderOptions {
                width: 96,
                height: 72,
                samples: 1,
                bounces: 1,
                ..RenderOptions::default()
            },
        ),
    ]
}

/// Digests with the per-triangle scene before the compact one (commit 47a8c44).
const GOLDEN: [(&str, u64); 2] = [
    ("adaptive", 0xb6b3_bf18_e861_fbb9),
    ("bounce", 0x7c02_53a6_9de3_134f),
];

#[test]
fn the_compact_scene_renders_the_same_bits_as_before() {
    let scene = RenderScene::from_gltf_slice(&scene_glb(), None).unwrap();
    assert!(scene.degenerate_triangles() > 0, "the fan's");
    for ((name, options), (golden_name, golden)) in renders().into_iter().zip(GOLDEN) {
        assert_eq!(name, golden_name);
        let frame = render::render(&scene, &options).unwrap();
        let lit = frame.pixels().iter().filter(|p| p.iter().any(|&c| c > 0.0));
        assert!(
            lit.count() > frame.pixels().len() / 2,
            "{name}: mostly dark"
        );
        assert_eq!(
            digest(&scene, &frame),
            golden,
            "{name}: the render differs from the per-triangle scene's"
        );
    }
}
