//! The big sphere's `.glb`, for `examples/big_scene` and the memory test
//! (`tests/suite/render/memory.rs`).

use serde_json::json;

/// A UV sphere of radius `r`: positions, normals, UVs (per vertex) and triangle indices,
/// counter-clockwise seen from outside; the poles' zero-area triangles are left out.
fn uv_sphere(r: f32, rings: u32, segments: u32) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>) {
    let (mut p, mut n, mut uv, mut idx) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..=rings {
        let v = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let u = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let d = [v.sin() * u.cos(), v.cos(), -v.sin() * u.sin()];
            n.extend(d);
            p.extend(d.map(|c| c * r));
            uv.extend([j as f32 / segments as f32, i as f32 / rings as f32]);
        }
    }
    let row = segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (i * row + j, (i + 1) * row + j);
            if i > 0 {
                idx.extend([a, b, a + 1]);
            }
            if i + 1 < rings {
                idx.extend([a + 1, b, b + 1]);
            }
        }
    }
    (p, n, uv, idx)
}

fn checker_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(64, 64, |x, y| {
        if (x / 8 + y / 8) % 2 == 0 {
            image::Rgb([200, 180, 160])
        } else {
            image::Rgb([90, 110, 130])
        }
    });
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .expect("PNG encoding in memory");
    out
}

fn glb(json: &serde_json::Value, mut bin: Vec<u8>) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).expect("JSON");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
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

/// What [`sphere_glb`] made.
pub struct Sphere {
    /// The `.glb`.
    pub bytes: Vec<u8>,
    /// Its triangles.
    pub triangles: usize,
    /// Its vertices.
    pub vertices: usize,
    /// Rings and segments.
    pub rings: u32,
    /// Segments around.
    pub segments: u32,
}

/// A UV sphere of about `triangles` triangles (at least 8) as a `.glb`: normals, UVs,
/// a 64 × 64 checker texture when `texture`, the character `char_sphere` and `cam_main`.
pub fn sphere_glb(triangles: u64, texture: bool) -> Sphere {
    // 2 · rings · segments − 2 · segments triangles with segments = 2 · rings: 4 r² − 4 r.
    let rings = ((1.0 + (1.0 + triangles as f64).sqrt()) / 2.0)
        .round()
        .max(2.0) as u32;
    let segments = 2 * rings;
    let (p, n, uv, idx) = uv_sphere(1.0, rings, segments);
    let count = p.len() / 3;
    let mut bin: Vec<u8> = Vec::with_capacity(count * 32 + idx.len() * 4);
    bin.extend(p.iter().flat_map(|f| f.to_le_bytes()));
    let n_at = bin.len();
    bin.extend(n.iter().flat_map(|f| f.to_le_bytes()));
    let uv_at = bin.len();
    bin.extend(uv.iter().flat_map(|f| f.to_le_bytes()));
    let idx_at = bin.len();
    bin.extend(idx.iter().flat_map(|i| i.to_le_bytes()));
    let idx_end = bin.len();
    let mut views = vec![
        json!({"buffer": 0, "byteOffset": 0, "byteLength": n_at, "target": 34962}),
        json!({"buffer": 0, "byteOffset": n_at, "byteLength": uv_at - n_at, "target": 34962}),
        json!({"buffer": 0, "byteOffset": uv_at, "byteLength": idx_at - uv_at, "target": 34962}),
        json!({"buffer": 0, "byteOffset": idx_at, "byteLength": idx_end - idx_at, "target": 34963}),
    ];
    let mut material = json!({"name": "sphere", "pbrMetallicRoughness": {
        "baseColorFactor": [0.6, 0.6, 0.6, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.6}});
    let mut extra = serde_json::Map::new();
    if texture {
        let png = checker_png();
        let png_at = bin.len();
        bin.extend_from_slice(&png);
        views.push(json!({"buffer": 0, "byteOffset": png_at, "byteLength": png.len()}));
        material["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
        extra.insert(
            "images".into(),
            json!([{"bufferView": 4, "mimeType": "image/png"}]),
        );
        extra.insert("textures".into(), json!([{"source": 0, "sampler": 0}]));
        extra.insert("samplers".into(), json!([{}]));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "elumination examples/big_scene.rs"},
        "scene": 0,
        "scenes": [{"name": "big sphere", "nodes": [0, 1]}],
        "nodes": [
            {"name": "char_sphere", "mesh": 0, "translation": [0.0, 1.0, 0.0]},
            {"name": "cam_main", "camera": 0, "translation": [0.0, 1.0, 6.0]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.05}}],
        "materials": [material],
        "meshes": [{"name": "sphere", "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3, "material": 0}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3",
             "min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]},
            {"bufferView": 1, "componentType": 5126, "count": count, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": count, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    if let Some(o) = doc.as_object_mut() {
        o.extend(extra);
    }
    Sphere {
        bytes: glb(&doc, bin),
        triangles: idx.len() / 3,
        vertices: count,
        rings,
        segments,
    }
}
