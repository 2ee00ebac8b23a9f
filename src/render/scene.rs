//! The render scene: world-space triangles with per-vertex normals and UVs, materials,
//! textures, lights and cameras, with its BVH built once. Built from a glTF 2.0 document
//! (`.gltf` or `.glb`), from the bundled box scenes through the rig's glTF writer, or by
//! hand with [`SceneBuilder`].
//!
//! What is read from glTF (documented in `docs/render.md`):
//! * the default scene (else the first, or the one asked for) and its whole node
//!   hierarchy, TRS or matrix transforms composed in double precision;
//! * mesh primitives of mode TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN (points and lines
//!   are skipped with a warning): POSITION (required), NORMAL (else flat normals), the
//!   TEXCOORD set the base colour texture names, indices (else sequential);
//! * metallic-roughness materials: `baseColorFactor`, `baseColorTexture` (sRGB decoded to
//!   linear, bilinear, the sampler's wrap modes), `metallicFactor`, `roughnessFactor`; a
//!   primitive without a material gets glTF's default material (white, metallic 1,
//!   roughness 1). Alpha, emission, normal maps and other extensions are not read;
//! * perspective and orthographic cameras (the aspect is the output's);
//! * `KHR_lights_punctual` lights at their node's world position, shining down its −Z.
//!
//! Triangles of zero area (see [`DEGENERATE_RATIO`]) are skipped and counted
//! ([`RenderScene::degenerate_triangles`]) with a warning: boxes of zero thickness, which
//! the rig writer uses for planes, have them on every side face. Non-finite coordinates,
//! missing buffers and out-of-range indices are errors.

use super::bvh::Bvh;
use super::camera::{Camera, Projection};
use super::lights::{Light, LightKind};
use super::math::{self, Mat4, V3};
use super::RenderError;
use crate::scene::gltf::BinChunk;
use serde_json::Value;
use std::borrow::Cow;
use std::path::Path;

/// A triangle is degenerate (skipped) when twice its area is at most this fraction of its
/// longest edge squared: its smallest height is under 10⁻⁷ of its longest edge (or it is
/// zero in single precision).
pub const DEGENERATE_RATIO: f64 = 1e-7;

/// Deepest node hierarchy followed (a deeper one is almost surely a cycle).
const MAX_DEPTH: usize = 256;

/// How a texture coordinate outside [0, 1] is folded back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// Tiles the texture (glTF's `REPEAT`, the default).
    Repeat,
    /// Holds the edge texel (glTF's `CLAMP_TO_EDGE`).
    Clamp,
    /// Tiles with every other copy mirrored (glTF's `MIRRORED_REPEAT`).
    Mirror,
}

/// A decoded texture: linear RGB texels, rows from the top.
#[derive(Debug, Clone)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width × height` texels, row by row from the top-left.
    pub texels: Vec<[f32; 3]>,
    /// How `u` (glTF's S) outside [0, 1] is folded back.
    pub wrap_s: Wrap,
    /// How `v` (glTF's T) outside [0, 1] is folded back.
    pub wrap_t: Wrap,
}

impl Texture {
    fn wrap(c: f32, n: u32, mode: Wrap) -> u32 {
        let n_i = n as i64;
        let i = c.floor() as i64;
        let j = match mode {
            Wrap::Repeat => i.rem_euclid(n_i),
            Wrap::Clamp => i.clamp(0, n_i - 1),
            Wrap::Mirror => {
                let m = i.rem_euclid(2 * n_i);
                if m < n_i {
                    m
                } else {
                    2 * n_i - 1 - m
                }
            }
        };
        j as u32
    }

    /// Bilinear sample at texture coordinates (u, v), glTF's convention: (0, 0) is the
    /// top-left corner of the image.
    pub(crate) fn sample(&self, u: f32, v: f32) -> V3 {
        let n = self.width as usize * self.height as usize;
        if n == 0 || self.texels.len() != n || !u.is_finite() || !v.is_finite() {
            return V3::ONE;
        }
        let x = u * self.width as f32 - 0.5;
        let y = v * self.height as f32 - 0.5;
        let (fx, fy) = (x - x.floor(), y - y.floor());
        let x0 = Self::wrap(x, self.width, self.wrap_s);
        let x1 = Self::wrap(x + 1.0, self.width, self.wrap_s);
        let y0 = Self::wrap(y, self.height, self.wrap_t);
        let y1 = Self::wrap(y + 1.0, self.height, self.wrap_t);
        let t = |x: u32, y: u32| {
            V3::from_array(self.texels[y as usize * self.width as usize + x as usize])
        };
        let top = t(x0, y0).lerp(t(x1, y0), fx);
        let bottom = t(x0, y1).lerp(t(x1, y1), fx);
        top.lerp(bottom, fy)
    }
}

/// A metallic-roughness material.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// The material's name (the glTF material's; `default` for glTF's default material).
    pub name: String,
    /// Linear RGB `baseColorFactor` (alpha ignored).
    pub base_colour: [f32; 3],
    /// Index into [`RenderScene::textures`], multiplied with `base_colour`.
    pub base_colour_texture: Option<usize>,
    /// glTF's `metallicFactor`, in [0, 1]: 0 a dielectric, 1 a metal.
    pub metallic: f32,
    /// glTF's `roughnessFactor`, in [0, 1]: 0 a mirror, 1 fully rough.
    pub roughness: f32,
    /// Dielectric specular weight: 1 for glTF materials, 0 for a pure Lambert surface.
    pub specular: f32,
}

impl Default for Material {
    /// glTF's default material: white, metallic 1, roughness 1.
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_colour: [1.0; 3],
            base_colour_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            specular: 1.0,
        }
    }
}

impl Material {
    /// A matte grey dielectric with the given linear albedo, roughness 1.
    pub fn diffuse(name: &str, albedo: [f32; 3]) -> Self {
        Material {
            name: name.into(),
            base_colour: albedo,
            base_colour_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            specular: 1.0,
        }
    }
}

/// The shading data, compact (issue 23, part 4): per vertex the shading normal and UV,
/// shared by every triangle that uses the vertex (the BVH holds each triangle's vertex
/// indices); per triangle its unit geometric normal; the materials by runs of consecutive
/// triangles. Triangles are in the BVH's tree order (a hit's `prim` is the slot).
#[derive(Debug, Clone, Default)]
pub(crate) struct Shading {
    /// Unit shading normal per vertex, rounded from double precision; zero where the
    /// triangle's geometric normal stands in (no NORMAL, or one of zero length).
    normals: Vec<V3>,
    /// UV per vertex, or empty when no vertex has one (every UV is then (0, 0)).
    uvs: Vec<[f32; 2]>,
    /// Unit geometric normal of each triangle (counter-clockwise winding), computed in
    /// double precision from the unrounded world positions.
    geometric: Vec<V3>,
    /// (first triangle, material) of each run of triangles with one material, ascending.
    runs: Vec<(u32, u32)>,
}

impl Shading {
    /// Bytes held on the heap (the arrays' capacities).
    fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.normals.capacity() + self.geometric.capacity()) * size_of::<V3>()
            + self.uvs.capacity() * size_of::<[f32; 2]>()
            + self.runs.capacity() * size_of::<(u32, u32)>()
    }

    /// Unit geometric normal of triangle `t`.
    #[inline]
    pub(crate) fn geometric(&self, t: u32) -> V3 {
        self.geometric[t as usize]
    }

    /// Shading normals at the vertices `idx` of triangle `t`.
    #[inline]
    pub(crate) fn normals(&self, t: u32, idx: [u32; 3]) -> [V3; 3] {
        let ng = self.geometric[t as usize];
        idx.map(|i| {
            let n = self.normals[i as usize];
            if n == V3::ZERO {
                ng
            } else {
                n
            }
        })
    }

    /// UVs at the vertices `idx`.
    #[inline]
    pub(crate) fn uvs(&self, idx: [u32; 3]) -> [[f32; 2]; 3] {
        if self.uvs.is_empty() {
            return [[0.0; 2]; 3];
        }
        idx.map(|i| self.uvs[i as usize])
    }

    /// Material of triangle `t`.
    #[inline]
    pub(crate) fn material(&self, t: u32) -> u32 {
        let k = self.runs.partition_point(|r| r.0 <= t);
        self.runs[k - 1].1
    }

    /// Put the per-triangle data in the BVH's tree order: slot `k` gets triangle
    /// `order[k]`'s.
    fn reorder(&mut self, order: &[u32]) {
        super::bvh::permute(&mut self.geometric, order);
        let old = std::mem::take(&mut self.runs);
        let material = |t: u32| old[old.partition_point(|r| r.0 <= t) - 1].1;
        for (k, &t) in order.iter().enumerate() {
            let m = material(t);
            if self.runs.last().is_none_or(|r| r.1 != m) {
                self.runs.push((k as u32, m));
            }
        }
    }

    /// Keep the UVs in step with `count` vertices added from `base` on: given ones are
    /// appended; without, zeros are, once any vertex has a UV.
    fn push_uvs(&mut self, base: usize, count: usize, uvs: Option<&[[f32; 2]]>, hint: usize) {
        match uvs {
            Some(uvs) => {
                if self.uvs.is_empty() {
                    let _ = self.uvs.try_reserve_exact(hint.max(base + count));
                    self.uvs.resize(base, [0.0; 2]);
                }
                self.uvs.extend_from_slice(uvs);
            }
            None if !self.uvs.is_empty() => self.uvs.resize(base + count, [0.0; 2]),
            None => {}
        }
    }

    fn shrink(&mut self) {
        self.normals.shrink_to_fit();
        self.uvs.shrink_to_fit();
        self.geometric.shrink_to_fit();
        self.runs.shrink_to_fit();
    }
}

/// Everything the renderer needs, in world space (metres).
#[derive(Debug, Clone)]
pub struct RenderScene {
    pub(crate) bvh: Bvh,
    pub(crate) shading: Shading,
    /// The materials, indexed by the triangles.
    pub materials: Vec<Material>,
    /// The decoded textures, indexed by [`Material::base_colour_texture`].
    pub textures: Vec<Texture>,
    /// The lights; they may be replaced between frames (the geometry may not).
    pub lights: Vec<Light>,
    /// The cameras, world space.
    pub cameras: Vec<Camera>,
    /// Index into `cameras` of the one rendered by default.
    pub active_camera: Option<usize>,
    /// Non-fatal findings (skipped primitives, degenerate triangles), one line each.
    pub warnings: Vec<String>,
    degenerate: usize,
    bounds: Option<([f32; 3], [f32; 3])>,
}

impl RenderScene {
    /// Bytes the scene's geometry holds on the heap: the BVH (nodes, vertices, triangles)
    /// and the shading data (normals, UVs, geometric normals, material runs), not the
    /// textures, materials, lights or cameras. About 90 bytes per triangle on a big mesh
    /// whose vertices are shared (`docs/render.md`, Memory).
    pub fn geometry_bytes(&self) -> usize {
        self.bvh.heap_bytes() + self.shading.heap_bytes()
    }

    /// Triangles rendered.
    pub fn triangle_count(&self) -> usize {
        self.bvh.len()
    }

    /// Degenerate triangles skipped while building.
    pub fn degenerate_triangles(&self) -> usize {
        self.degenerate
    }

    /// World bounds of the geometry (`None` without triangles).
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        self.bounds
    }

    /// The camera named `name`.
    pub fn camera(&self, name: &str) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.name == name)
    }

    /// Read a glTF 2.0 document (`.gltf` JSON or `.glb` bytes) and render its default
    /// scene (else its first). `base_dir` resolves external buffers and images; without
    /// it only embedded data can be read.
    pub fn from_gltf_slice(bytes: &[u8], base_dir: Option<&Path>) -> Result<Self, RenderError> {
        Self::from_gltf_slice_scene(bytes, base_dir, None)
    }

    /// As [`RenderScene::from_gltf_slice`], rendering glTF scene `scene` (for example one
    /// alternative rig of several) when given.
    pub fn from_gltf_slice_scene(
        bytes: &[u8],
        base_dir: Option<&Path>,
        scene: Option<usize>,
    ) -> Result<Self, RenderError> {
        Ok(load_gltf(bytes, base_dir, scene)?.build())
    }

    /// Shadow rays through the binary tree alone (a small scene's wide tree dropped): the
    /// baseline of `benches/render.rs`.
    #[cfg(feature = "bench")]
    #[doc(hidden)]
    pub fn without_wide_shadow_tree(&mut self) {
        self.bvh.drop_wide();
    }

    /// As [`RenderScene::from_gltf_slice`] of the `.glb` of `json` and the binary chunk
    /// `bin` (a glTF document held in parts, as `scene::gltf::GltfFile` holds it), without
    /// writing the `.glb`: a borrowed chunk is read where it is, an owned one is let go of
    /// once the meshes are read, before the BVH is built (a big scene's peak memory).
    pub(crate) fn from_gltf_parts(
        json: &Value,
        bin: Option<Cow<[u8]>>,
        base_dir: Option<&Path>,
    ) -> Result<Self, RenderError> {
        let document = parse_value(json.clone())?;
        Ok(load_document(&document, bin, base_dir, None)?.build())
    }

    /// Read a `.gltf` or `.glb` file; external resources resolve next to it.
    pub fn from_gltf_path(path: &Path) -> Result<Self, RenderError> {
        let bytes = std::fs::read(path)
            .map_err(|e| RenderError::Io(crate::common::io_cause::io_cause(&e)))?;
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_gltf_slice(&bytes, Some(base))
    }

    /// The box set of a scene (scene XML or a bundled scene) with its own lights and
    /// cameras, through the rig's glTF writer: one path serves both.
    pub fn from_scene(scene: &crate::scene::Scene) -> Result<Self, RenderError> {
        let text = crate::rig::gltf::scene_to_gltf(scene, "")?;
        Self::from_gltf_slice(text.as_bytes(), None)
    }

    /// A scene lit by a rig: the rig's glTF (the box set, its cameras and lights, the best
    /// alternative or a track's first key), read back.
    pub fn from_rig(
        scene: &crate::scene::Scene,
        rig: &crate::rig::RigDocument,
    ) -> Result<Self, RenderError> {
        let text = crate::rig::gltf::write_gltf(scene, rig)?;
        Self::from_gltf_slice(text.as_bytes(), None)
    }
}

/// Builds a [`RenderScene`] by hand (tests, tools, the glTF reader).
#[derive(Debug, Default)]
pub struct SceneBuilder {
    /// World positions per vertex (the BVH's once it is built).
    positions: Vec<V3>,
    /// The vertex indices of each triangle, in the order added (the BVH's once built).
    tris: Vec<[u32; 3]>,
    shading: Shading,
    /// Vertices the whole scene will have, when known (the glTF reader counts them first).
    vertex_hint: usize,
    materials: Vec<Material>,
    textures: Vec<Texture>,
    lights: Vec<Light>,
    cameras: Vec<Camera>,
    active_camera: Option<usize>,
    warnings: Vec<String>,
    degenerate: usize,
}

impl SceneBuilder {
    /// An empty scene: no triangles, materials, lights or cameras.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a material; returns its index.
    pub fn material(&mut self, m: Material) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Add a texture; returns its index. Its texel count must be width × height.
    pub fn texture(&mut self, t: Texture) -> Result<usize, RenderError> {
        if t.texels.len() as u64 != u64::from(t.width) * u64::from(t.height) {
            return Err(gerr(
                "texture",
                format!(
                    "{} texels for a {}x{} texture",
                    t.texels.len(),
                    t.width,
                    t.height
                ),
            ));
        }
        self.textures.push(t);
        Ok(self.textures.len() - 1)
    }

    /// Add a light.
    pub fn light(&mut self, l: Light) -> &mut Self {
        self.lights.push(l);
        self
    }

    /// Add a camera; the first one added is active unless [`SceneBuilder::activate`]
    /// says otherwise.
    pub fn camera(&mut self, c: Camera) -> usize {
        self.cameras.push(c);
        if self.active_camera.is_none() {
            self.active_camera = Some(0);
        }
        self.cameras.len() - 1
    }

    /// Render through camera `camera` (an index from [`SceneBuilder::camera`]) by default;
    /// an index out of range is ignored.
    pub fn activate(&mut self, camera: usize) -> &mut Self {
        if camera < self.cameras.len() {
            self.active_camera = Some(camera);
        }
        self
    }

    /// Add one world-space triangle with optional per-vertex normals and UVs. Returns
    /// `false` (and counts it) when it is degenerate; non-finite input is an error.
    pub fn triangle(
        &mut self,
        p: [[f32; 3]; 3],
        normals: Option<[[f32; 3]; 3]>,
        uvs: Option<[[f32; 2]; 3]>,
        material: usize,
    ) -> Result<bool, RenderError> {
        let pd = p.map(|v| v.map(f64::from));
        let nd = normals.map(|n| n.map(|v| v.map(f64::from)));
        if nd.is_some_and(|n| n.iter().flatten().any(|v| !v.is_finite())) {
            return Err(non_finite("triangle"));
        }
        // Three vertices of its own, let go of again when the triangle is not kept.
        let base = self.positions.len();
        for (k, &v) in pd.iter().enumerate() {
            self.positions.push(math::v3(v));
            self.shading.normals.push(match nd {
                Some(n) => math::v3(math::normalize(n[k])),
                None => V3::ZERO,
            });
        }
        self.shading
            .push_uvs(base, 3, uvs.as_ref().map(|u| &u[..]), 0);
        let b = base as u32;
        let kept = self.indexed_triangle(pd, [b, b + 1, b + 2], material, "triangle");
        if !matches!(kept, Ok(true)) {
            self.positions.truncate(base);
            self.shading.normals.truncate(base);
            if !self.shading.uvs.is_empty() {
                self.shading.uvs.truncate(base);
            }
        }
        kept
    }

    /// Add the triangle of vertices `idx` (already added; their shading normals are NaN
    /// where the normal was not finite) at the double-precision world positions `p` (those
    /// vertices' positions before rounding). Returns `false` (and counts it) when it is
    /// degenerate; non-finite input is an error.
    fn indexed_triangle(
        &mut self,
        p: [[f64; 3]; 3],
        idx: [u32; 3],
        material: usize,
        at: &str,
    ) -> Result<bool, RenderError> {
        if p.iter().flatten().any(|v| !v.is_finite())
            || idx
                .iter()
                .any(|&i| self.shading.normals[i as usize].x.is_nan())
        {
            return Err(non_finite(at));
        }
        if material >= self.materials.len() {
            return Err(RenderError::Gltf {
                path: at.to_string(),
                message: format!(
                    "material {material} does not exist ({} materials)",
                    self.materials.len()
                ),
            });
        }
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let (e1, e2, e3) = (sub(p[1], p[0]), sub(p[2], p[0]), sub(p[2], p[1]));
        let c = math::cross(e1, e2);
        let area2 = math::dot(c, c).sqrt();
        let longest = math::dot(e1, e1)
            .max(math::dot(e2, e2))
            .max(math::dot(e3, e3));
        let ng = math::v3(math::normalize(c));
        if area2 <= DEGENERATE_RATIO * longest || longest == 0.0 || ng == V3::ZERO {
            self.degenerate += 1;
            return Ok(false);
        }
        let t = self.tris.len() as u32;
        if self
            .shading
            .runs
            .last()
            .is_none_or(|r| r.1 != material as u32)
        {
            self.shading.runs.push((t, material as u32));
        }
        self.tris.push(idx);
        self.shading.geometric.push(ng);
        Ok(true)
    }

    /// Build the BVH and finish. A warning counts the degenerate triangles skipped.
    pub fn build(mut self) -> RenderScene {
        if self.degenerate > 0 {
            self.warnings.push(format!(
                "skipped {} degenerate (zero-area) triangle{}",
                self.degenerate,
                if self.degenerate == 1 { "" } else { "s" }
            ));
        }
        let positions = std::mem::take(&mut self.positions);
        let tris = std::mem::take(&mut self.tris);
        let bounds = tris
            .iter()
            .flatten()
            .map(|&i| positions[i as usize])
            .fold(None, |acc, p| {
                Some(match acc {
                    None => (p, p),
                    Some((lo, hi)) => (V3::min(lo, p), V3::max(hi, p)),
                })
            });
        let (bvh, order) = Bvh::build_indexed(positions, tris);
        self.shading.reorder(&order);
        drop(order);
        self.shading.shrink();
        RenderScene {
            bvh,
            shading: self.shading,
            materials: self.materials,
            textures: self.textures,
            lights: self.lights,
            cameras: self.cameras,
            active_camera: self.active_camera,
            warnings: self.warnings,
            degenerate: self.degenerate,
            bounds: bounds.map(|(lo, hi)| (lo.to_array(), hi.to_array())),
        }
    }
}

fn non_finite(at: &str) -> RenderError {
    RenderError::NonFinite {
        at: at.to_string(),
        what: "a vertex position or normal".into(),
    }
}

// ---------------------------------------------------------------------------------------
// glTF

fn gerr(path: impl Into<String>, message: impl Into<String>) -> RenderError {
    RenderError::Gltf {
        path: path.into(),
        message: message.into(),
    }
}

fn json_error(e: serde_json::Error) -> RenderError {
    RenderError::NotGltf(format!("JSON line {} column {}: {e}", e.line(), e.column()))
}

fn map_gltf_error(e: gltf::Error) -> RenderError {
    match e {
        gltf::Error::Validation(errs) => {
            let (path, cause) = crate::scene::gltf::validation_fault(&errs);
            gerr(path, cause)
        }
        gltf::Error::Deserialize(e) => json_error(e),
        gltf::Error::Binary(e) => RenderError::NotGltf(format!("GLB: {e}")),
        other => gerr("$", other.to_string()),
    }
}

/// Parse and validate. Animations are dropped first: they play no part in a still, and
/// the `gltf` crate (1.4) rejects `KHR_animation_pointer` channels, which the rig's tracks
/// use. A `.glb`'s binary chunk is borrowed, not copied.
fn parse(bytes: &[u8]) -> Result<(gltf::Document, BinChunk<'_>), RenderError> {
    let (json, blob): (Cow<[u8]>, Option<Cow<[u8]>>) = if bytes.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(bytes).map_err(map_gltf_error)?;
        (glb.json, glb.bin)
    } else {
        (Cow::Borrowed(bytes), None)
    };
    let value: Value = serde_json::from_slice(&json).map_err(json_error)?;
    Ok((parse_value(value)?, blob))
}

/// [`parse`] of the JSON document as a value.
fn parse_value(mut value: Value) -> Result<gltf::Document, RenderError> {
    if !value.is_object() {
        return Err(RenderError::NotGltf("the JSON is not an object".into()));
    }
    if let Some(o) = value.as_object_mut() {
        o.remove("animations");
    }
    let root: gltf::json::Root = serde_json::from_value(value).map_err(json_error)?;
    check_indices(&root)?;
    gltf::Document::from_json(root).map_err(map_gltf_error)
}

/// The document's buffers, as `gltf::import_buffers` reads them (each padded to a
/// multiple of 4 bytes, at least as long as it says), but with the binary chunk `blob`
/// borrowed where it need not be padded.
fn import_buffers<'a>(
    document: &gltf::Document,
    base: Option<&Path>,
    mut blob: Option<Cow<'a, [u8]>>,
) -> Result<Vec<Cow<'a, [u8]>>, RenderError> {
    let fail = |e: gltf::Error| gerr("buffers", e.to_string());
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => {
                let mut data = blob.take().ok_or_else(|| fail(gltf::Error::MissingBlob))?;
                if !data.len().is_multiple_of(4) {
                    let owned = data.to_mut();
                    while !owned.len().is_multiple_of(4) {
                        owned.push(0);
                    }
                }
                data
            }
            source => Cow::Owned(
                gltf::buffer::Data::from_source_and_blob(source, base, &mut None)
                    .map_err(fail)?
                    .0,
            ),
        };
        if data.len() < buffer.length() {
            return Err(fail(gltf::Error::BufferLength {
                buffer: buffer.index(),
                expected: buffer.length(),
                actual: data.len(),
            }));
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// gltf-json 1.4's validation panics on an attribute index out of range: check them first.
fn check_indices(root: &gltf::json::Root) -> Result<(), RenderError> {
    crate::scene::gltf::attribute_index_fault(root)
        .map_or(Ok(()), |(path, message)| Err(gerr(path, message)))
}

fn extras_of(raw: &gltf::json::Extras) -> Option<Value> {
    raw.as_ref()
        .and_then(|r| serde_json::from_str::<Value>(r.get()).ok())
        .filter(Value::is_object)
}

/// Check an accessor the reader will decode: its element type, a count of at least one,
/// and no sparse storage (not supported here).
fn check_accessor(
    acc: &gltf::Accessor,
    what: &str,
    dims: &[gltf::accessor::Dimensions],
    types: &[gltf::accessor::DataType],
) -> Result<(), RenderError> {
    let path = format!("accessors[{}]", acc.index());
    if acc.count() == 0 {
        return Err(gerr(path, format!("{what}: count is 0")));
    }
    if acc.sparse().is_some() {
        return Err(gerr(
            path,
            format!("{what}: sparse accessors are not supported"),
        ));
    }
    if !dims.contains(&acc.dimensions()) || !types.contains(&acc.data_type()) {
        return Err(gerr(
            path,
            format!(
                "{what}: unexpected element type {:?} {:?}",
                acc.data_type(),
                acc.dimensions()
            ),
        ));
    }
    if acc.view().is_none() {
        return Err(gerr(path, format!("{what}: no bufferView")));
    }
    Ok(())
}

fn short(path: String, what: &str) -> RenderError {
    gerr(
        path,
        format!("{what}: the accessor reaches past its buffer view or buffer"),
    )
}

/// Minimal base64 (RFC 4648, standard alphabet, padding optional) for `data:` URIs.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Some(out)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16);
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The encoded bytes of image `image`.
fn image_bytes(
    image: &gltf::Image,
    buffers: &[Cow<[u8]>],
    base: Option<&Path>,
) -> Result<Vec<u8>, RenderError> {
    let path = format!("images[{}]", image.index());
    match image.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers
                .get(view.buffer().index())
                .ok_or_else(|| gerr(&path, "buffer missing"))?;
            data.get(view.offset()..view.offset() + view.length())
                .map(<[u8]>::to_vec)
                .ok_or_else(|| gerr(&path, "the buffer view reaches past its buffer"))
        }
        gltf::image::Source::Uri { uri, .. } => {
            if let Some(rest) = uri.strip_prefix("data:") {
                let (head, data) = rest
                    .split_once(',')
                    .ok_or_else(|| gerr(&path, "malformed data: URI"))?;
                if !head.ends_with(";base64") {
                    return Err(gerr(&path, "data: URI is not base64"));
                }
                base64_decode(data).ok_or_else(|| gerr(&path, "bad base64 in the data: URI"))
            } else {
                let Some(base) = base else {
                    return Err(gerr(
                        &path,
                        format!("external image \"{uri}\" and no directory to find it in"),
                    ));
                };
                let file = base.join(percent_decode(uri));
                std::fs::read(&file).map_err(|e| {
                    gerr(
                        &path,
                        format!(
                            "\"{}\": {}",
                            file.display(),
                            crate::common::io_cause::io_cause(&e)
                        ),
                    )
                })
            }
        }
    }
}

fn wrap_mode(m: gltf::texture::WrappingMode) -> Wrap {
    match m {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// A primitive's indices: read from their accessor, or sequential without one.
enum Indices<I> {
    Read(I),
    Sequential(std::ops::Range<u32>),
}

impl<I: Iterator<Item = u32>> Iterator for Indices<I> {
    type Item = u32;
    fn next(&mut self) -> Option<u32> {
        match self {
            Indices::Read(i) => i.next(),
            Indices::Sequential(r) => r.next(),
        }
    }
}

/// Random access to a POSITION accessor's elements where they lie in their buffer: the
/// same f32 values the `gltf` reader yields, without a copy of them all. The accessor has
/// been checked (VEC3 of f32, not sparse, and read whole once).
struct PositionsAt<'a> {
    data: &'a [u8],
    stride: usize,
}

impl<'a> PositionsAt<'a> {
    fn new(acc: &gltf::Accessor, buffers: &'a [Cow<'a, [u8]>]) -> Option<Self> {
        let view = acc.view()?;
        let stride = view.stride().unwrap_or(12);
        let start = view.offset() + acc.offset();
        let len = stride
            .checked_mul(acc.count().checked_sub(1)?)?
            .checked_add(12)?;
        let data = buffers
            .get(view.buffer().index())?
            .get(start..start.checked_add(len)?)?;
        Some(PositionsAt { data, stride })
    }

    fn get(&self, k: usize) -> [f32; 3] {
        let at = k * self.stride;
        let c = |i: usize| {
            let b = &self.data[at + 4 * i..at + 4 * i + 4];
            f32::from_le_bytes([b[0], b[1], b[2], b[3]])
        };
        [c(0), c(1), c(2)]
    }
}

struct Loader<'a> {
    buffers: &'a [Cow<'a, [u8]>],
    base: Option<&'a Path>,
    b: SceneBuilder,
    /// glTF material index → builder material (and its texture set); `None` = default.
    materials: std::collections::HashMap<Option<usize>, (usize, u32)>,
    /// (texture index) → builder texture.
    textures: std::collections::HashMap<usize, usize>,
    camera_flags: Vec<bool>,
    skipped_modes: usize,
}

impl Loader<'_> {
    fn texture(&mut self, tex: &gltf::Texture) -> Result<usize, RenderError> {
        if let Some(&t) = self.textures.get(&tex.index()) {
            return Ok(t);
        }
        let image = tex.source();
        let bytes = image_bytes(&image, self.buffers, self.base)?;
        let decoded = image::load_from_memory(&bytes)
            .map_err(|e| gerr(format!("images[{}]", image.index()), e.to_string()))?;
        let rgb = decoded.to_rgb32f();
        let (w, h) = rgb.dimensions();
        let texels = rgb
            .pixels()
            .map(|p| {
                p.0.map(|c| crate::common::colour::srgb_to_linear(c.clamp(0.0, 1.0)))
            })
            .collect();
        let sampler = tex.sampler();
        let t = self.b.texture(Texture {
            width: w,
            height: h,
            texels,
            wrap_s: wrap_mode(sampler.wrap_s()),
            wrap_t: wrap_mode(sampler.wrap_t()),
        })?;
        self.textures.insert(tex.index(), t);
        Ok(t)
    }

    /// The builder material of a glTF material and the TEXCOORD set its base colour
    /// texture reads.
    fn material(&mut self, m: &gltf::Material) -> Result<(usize, u32), RenderError> {
        if let Some(&v) = self.materials.get(&m.index()) {
            return Ok(v);
        }
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let (texture, set) = match pbr.base_color_texture() {
            Some(info) => (Some(self.texture(&info.texture())?), info.tex_coord()),
            None => (None, 0),
        };
        let mat = Material {
            name: m
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| match m.index() {
                    Some(i) => format!("material {i}"),
                    None => "default".into(),
                }),
            base_colour: [r, g, b],
            base_colour_texture: texture,
            metallic: pbr.metallic_factor().clamp(0.0, 1.0),
            roughness: pbr.roughness_factor().clamp(0.0, 1.0),
            specular: 1.0,
        };
        if mat.base_colour.iter().any(|c| !c.is_finite()) {
            return Err(RenderError::NonFinite {
                at: format!("materials[{}]", m.index().unwrap_or(0)),
                what: "baseColorFactor".into(),
            });
        }
        let v = (self.b.material(mat), set);
        self.materials.insert(m.index(), v);
        Ok(v)
    }

    fn node(&mut self, node: &gltf::Node, parent: &Mat4, depth: usize) -> Result<(), RenderError> {
        let label = match node.name() {
            Some(n) => format!("nodes[{}] '{n}'", node.index()),
            None => format!("nodes[{}]", node.index()),
        };
        if depth > MAX_DEPTH {
            return Err(gerr(
                label,
                format!("node hierarchy deeper than {MAX_DEPTH} (a cycle?)"),
            ));
        }
        let world = parent.mul(&Mat4::from_f32(node.transform().matrix()));
        if !world.is_finite() {
            return Err(RenderError::NonFinite {
                at: label,
                what: "the world transform".into(),
            });
        }
        if let Some(mesh) = node.mesh() {
            self.mesh(&mesh, &world)?;
        }
        if let Some(cam) = node.camera() {
            self.camera(node, &cam, &world);
        }
        if let Some(light) = node.light() {
            self.light(node, &light, &world);
        }
        for child in node.children() {
            self.node(&child, &world, depth + 1)?;
        }
        Ok(())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, world: &Mat4) -> Result<(), RenderError> {
        use gltf::accessor::{DataType as D, Dimensions as Dim};
        use gltf::mesh::Mode;
        let nm = world.normal_matrix();
        for prim in mesh.primitives() {
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            let mode = prim.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                self.skipped_modes += 1;
                continue;
            }
            let (material, set) = self.material(&prim.material())?;
            let pos_acc = prim
                .get(&gltf::Semantic::Positions)
                .ok_or_else(|| gerr(&at, "no POSITION attribute"))?;
            check_accessor(&pos_acc, "POSITION", &[Dim::Vec3], &[D::F32])?;
            let buffers = self.buffers;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            // Nothing per vertex or per index is collected here but what must be: on a big
            // mesh such copies were most of the reader's peak memory. The positions are read
            // where they lie in the buffer (checked whole by `read_positions`).
            let positions = reader
                .read_positions()
                .ok_or_else(|| short(format!("accessors[{}]", pos_acc.index()), "POSITION"))?;
            let vertex_count = positions.len();
            let local = PositionsAt::new(&pos_acc, buffers)
                .ok_or_else(|| short(format!("accessors[{}]", pos_acc.index()), "POSITION"))?;
            let normals =
                match prim.get(&gltf::Semantic::Normals) {
                    Some(acc) => {
                        check_accessor(&acc, "NORMAL", &[Dim::Vec3], &[D::F32])?;
                        Some(reader.read_normals().ok_or_else(|| {
                            short(format!("accessors[{}]", acc.index()), "NORMAL")
                        })?)
                    }
                    None => None,
                };
            let uvs: Option<Vec<[f32; 2]>> = match prim.get(&gltf::Semantic::TexCoords(set)) {
                Some(acc) if self.b.materials[material].base_colour_texture.is_some() => {
                    check_accessor(&acc, "TEXCOORD", &[Dim::Vec2], &[D::F32, D::U8, D::U16])?;
                    Some(
                        reader
                            .read_tex_coords(set)
                            .ok_or_else(|| {
                                short(format!("accessors[{}]", acc.index()), "TEXCOORD")
                            })?
                            .into_f32()
                            .collect(),
                    )
                }
                _ => None,
            };
            // The indices, read afresh for each pass.
            let indices = || {
                Ok::<_, RenderError>(match prim.indices() {
                    Some(acc) => {
                        check_accessor(&acc, "indices", &[Dim::Scalar], &[D::U8, D::U16, D::U32])?;
                        Indices::Read(
                            reader
                                .read_indices()
                                .ok_or_else(|| {
                                    short(format!("accessors[{}]", acc.index()), "indices")
                                })?
                                .into_u32(),
                        )
                    }
                    None => Indices::Sequential(0..vertex_count as u32),
                })
            };
            indices()?;
            for (name, len) in [
                ("NORMAL", normals.as_ref().map(ExactSizeIterator::len)),
                ("TEXCOORD", uvs.as_ref().map(Vec::len)),
            ] {
                if let Some(len) = len {
                    if len != vertex_count {
                        return Err(gerr(
                            &at,
                            format!("{name} has {len} elements, POSITION {vertex_count}"),
                        ));
                    }
                }
            }
            if let Some(bad) = indices()?.find(|&i| i as usize >= vertex_count) {
                return Err(gerr(
                    &at,
                    format!("index {bad} is out of range ({vertex_count} vertices)"),
                ));
            }
            // The vertices, in world space: positions rounded to single precision for the
            // BVH, shading normals (NaN marks one that is not finite: an error if a
            // triangle uses it); the double-precision positions are computed again per
            // triangle from the file's, as many times as the vertex is used.
            let base = self.b.positions.len();
            if base + vertex_count > u32::MAX as usize {
                return Err(gerr(&at, "more than 2^32 vertices in the scene"));
            }
            let b = &mut self.b;
            b.positions
                .extend(positions.map(|p| math::v3(world.point(p.map(f64::from)))));
            match normals {
                Some(ns) => b.shading.normals.extend(ns.map(|n| {
                    let wn = math::normalize(math::mul3(&nm, n.map(f64::from)));
                    if wn.iter().all(|v| v.is_finite()) {
                        math::v3(math::normalize(wn))
                    } else {
                        V3::splat(f32::NAN)
                    }
                })),
                None => b.shading.normals.resize(base + vertex_count, V3::ZERO),
            }
            let hint = b.vertex_hint;
            b.shading.push_uvs(base, vertex_count, uvs.as_deref(), hint);
            drop(uvs);
            let wp = |i: u32| world.point(local.get(i as usize).map(f64::from));
            let mut add = |t: [u32; 3]| {
                b.indexed_triangle(t.map(wp), t.map(|i| base as u32 + i), material, &at)
            };
            let mut ids = indices()?;
            match mode {
                Mode::Triangles => {
                    while let (Some(i), Some(j), Some(k)) = (ids.next(), ids.next(), ids.next()) {
                        add([i, j, k])?;
                    }
                }
                Mode::TriangleStrip => {
                    if let (Some(mut p), Some(mut q)) = (ids.next(), ids.next()) {
                        for (n, r) in ids.enumerate() {
                            // Triangle n + 2 of the strip: every other one turned round.
                            if n % 2 == 0 {
                                add([p, q, r])?;
                            } else {
                                add([q, p, r])?;
                            }
                            (p, q) = (q, r);
                        }
                    }
                }
                _ => {
                    if let (Some(first), Some(mut q)) = (ids.next(), ids.next()) {
                        for r in ids {
                            add([first, q, r])?;
                            q = r;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn camera(&mut self, node: &gltf::Node, cam: &gltf::Camera, world: &Mat4) {
        let (projection, znear) = match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                (Projection::Perspective { yfov: p.yfov() }, p.znear())
            }
            gltf::camera::Projection::Orthographic(o) => (
                Projection::Orthographic {
                    ymag: o.ymag().abs(),
                },
                o.znear(),
            ),
        };
        // Orthonormal axes from the world matrix (Gram–Schmidt, keeping its handedness).
        let f = math::normalize(world.axis(2).map(|v| -v));
        let c0 = world.axis(0);
        let r = math::normalize({
            let k = math::dot(c0, f);
            [c0[0] - k * f[0], c0[1] - k * f[1], c0[2] - k * f[2]]
        });
        let c1 = world.axis(1);
        let u = math::normalize({
            let (kf, kr) = (math::dot(c1, f), math::dot(c1, r));
            [
                c1[0] - kf * f[0] - kr * r[0],
                c1[1] - kf * f[1] - kr * r[1],
                c1[2] - kf * f[2] - kr * r[2],
            ]
        });
        let name = node
            .name()
            .or(cam.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("camera {}", cam.index()));
        let active_in = |e: &Option<Value>| {
            e.as_ref()
                .and_then(|e| e.get("active"))
                .and_then(Value::as_bool)
                .unwrap_or(false)
        };
        let flagged = active_in(&extras_of(node.extras())) || active_in(&extras_of(cam.extras()));
        self.b.cameras.push(Camera {
            name,
            position: math::v3(world.translation()).to_array(),
            right: math::v3(r).to_array(),
            up: math::v3(u).to_array(),
            forward: math::v3(f).to_array(),
            projection,
            znear: if znear.is_finite() && znear > 0.0 {
                znear
            } else {
                0.0
            },
        });
        self.camera_flags.push(flagged);
    }

    fn light(&mut self, node: &gltf::Node, light: &gltf::khr_lights_punctual::Light, world: &Mat4) {
        use gltf::khr_lights_punctual::Kind;
        let kind = match light.kind() {
            Kind::Directional => LightKind::Directional,
            Kind::Point => LightKind::Point,
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            },
        };
        let name = node
            .name()
            .or(light.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("light {}", light.index()));
        let dir = math::normalize(world.axis(2).map(|v| -v));
        self.b.lights.push(Light {
            name,
            kind,
            colour: light.color(),
            intensity: light.intensity(),
            range: match kind {
                LightKind::Directional => None,
                _ => light.range().filter(|r| *r > 0.0),
            },
            position: math::v3(world.translation()).to_array(),
            direction: math::v3(dir).to_array(),
            size: area_size(&extras_of(node.extras())),
        });
    }
}

/// The emitter diameter (metres) a light node's extras give (`areaSize`, as the rig writer
/// and the Blender add-on name it); 0 for none or a value that is no size.
fn area_size(extras: &Option<Value>) -> f32 {
    extras
        .as_ref()
        .and_then(|e| e.get("areaSize"))
        .and_then(Value::as_f64)
        .filter(|d| d.is_finite() && *d > 0.0 && *d <= crate::common::units::MAX_EMITTER_SIZE)
        .map_or(0.0, |d| d as f32)
}

/// The vertices and triangles (at most) the meshes under `node` add to `acc`, counted
/// from the accessors that fit in their buffer views; `None` past [`MAX_DEPTH`].
fn count_geometry(node: &gltf::Node, depth: usize, acc: (usize, usize)) -> Option<(usize, usize)> {
    use gltf::mesh::Mode;
    if depth > MAX_DEPTH {
        return None;
    }
    let fits = |a: &gltf::Accessor| {
        a.view().is_some_and(|v| {
            let stride = v.stride().unwrap_or(a.size());
            a.count() > 0
                && a.offset()
                    .saturating_add(stride.saturating_mul(a.count() - 1))
                    .saturating_add(a.size())
                    <= v.length()
                && v.offset().saturating_add(v.length()) <= v.buffer().length()
        })
    };
    let (mut vertices, mut triangles) = acc;
    for prim in node.mesh().iter().flat_map(|m| m.primitives()) {
        let Some(pos) = prim.get(&gltf::Semantic::Positions).filter(|a| fits(a)) else {
            continue;
        };
        let n = match prim.indices() {
            Some(i) if fits(&i) => i.count(),
            Some(_) => continue,
            None => pos.count(),
        };
        let t = match prim.mode() {
            Mode::Triangles => n / 3,
            Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
            _ => continue,
        };
        vertices = vertices.saturating_add(pos.count());
        triangles = triangles.saturating_add(t);
    }
    let mut acc = (vertices, triangles);
    for child in node.children() {
        acc = count_geometry(&child, depth + 1, acc)?;
    }
    Some(acc)
}

/// Read glTF `bytes` into a builder: everything but the BVH. The bytes may go before it
/// is built.
fn load_gltf(
    bytes: &[u8],
    base: Option<&Path>,
    scene_index: Option<usize>,
) -> Result<SceneBuilder, RenderError> {
    let (document, blob) = parse(bytes)?;
    load_document(&document, blob, base, scene_index)
}

/// [`load_gltf`] of a parsed document and its binary chunk.
fn load_document(
    document: &gltf::Document,
    blob: Option<Cow<[u8]>>,
    base: Option<&Path>,
    scene_index: Option<usize>,
) -> Result<SceneBuilder, RenderError> {
    let gscene = match scene_index {
        Some(i) => document.scenes().nth(i).ok_or_else(|| {
            gerr(
                "scenes",
                format!("no scene {i} (the file has {})", document.scenes().len()),
            )
        })?,
        None => document
            .default_scene()
            .or_else(|| document.scenes().next())
            .ok_or_else(|| gerr("scenes", "the file has no scene"))?,
    };
    let buffers = import_buffers(document, base, blob)?;
    let mut loader = Loader {
        buffers: &buffers,
        base,
        b: SceneBuilder::new(),
        materials: Default::default(),
        textures: Default::default(),
        camera_flags: Vec::new(),
        skipped_modes: 0,
    };
    // Room for every vertex and triangle at once, so the big arrays are neither copied
    // nor doubled while they grow.
    let mut count = Some((0, 0));
    for node in gscene.nodes() {
        count = count.and_then(|c| count_geometry(&node, 0, c));
    }
    if let Some((vertices, triangles)) = count {
        loader.b.vertex_hint = vertices;
        let _ = loader.b.positions.try_reserve_exact(vertices);
        // A hint only: what cannot be had now is asked for as the arrays grow.
        let _ = loader.b.tris.try_reserve_exact(triangles);
        let _ = loader.b.shading.normals.try_reserve_exact(vertices);
        let _ = loader.b.shading.geometric.try_reserve_exact(triangles);
    }
    for node in gscene.nodes() {
        loader.node(&node, &Mat4::IDENTITY, 0)?;
    }
    for l in &loader.b.lights {
        let finite = l.colour.iter().all(|c| c.is_finite())
            && l.intensity.is_finite()
            && l.position.iter().all(|c| c.is_finite())
            && l.direction.iter().all(|c| c.is_finite());
        if !finite {
            return Err(RenderError::NonFinite {
                at: format!("light '{}'", l.name),
                what: "intensity, colour or transform".into(),
            });
        }
    }
    // Active camera: the scene's `extras.activeCamera`, else one flagged active, else the
    // first (the scene reader's rule, docs/scene.md).
    let sx = extras_of(gscene.extras());
    let named = sx
        .as_ref()
        .and_then(|e| e.get("activeCamera"))
        .and_then(Value::as_str)
        .and_then(|n| loader.b.cameras.iter().position(|c| c.name == n));
    let flagged = loader.camera_flags.iter().position(|f| *f);
    loader.b.active_camera = named
        .or(flagged)
        .or((!loader.b.cameras.is_empty()).then_some(0));
    if loader.skipped_modes > 0 {
        loader.b.warnings.push(format!(
            "skipped {} point or line primitive{}",
            loader.skipped_modes,
            if loader.skipped_modes == 1 { "" } else { "s" }
        ));
    }
    Ok(loader.b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_decodes() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("AAEC").unwrap(), vec![0, 1, 2]);
        assert!(base64_decode("a*b").is_none());
        assert_eq!(percent_decode("my%20file.png"), "my file.png");
        assert_eq!(percent_decode("50%"), "50%");
    }

    #[test]
    fn texture_wraps_and_filters() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![[0.0; 3], [1.0; 3]],
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Clamp,
        };
        // Texel centres give the texels; halfway between them, the mean.
        assert_eq!(t.sample(0.25, 0.5).x, 0.0);
        assert_eq!(t.sample(0.75, 0.5).x, 1.0);
        assert!((t.sample(0.5, 0.5).x - 0.5).abs() < 1e-6);
        // Repeat: u = 1.25 is u = 0.25.
        assert_eq!(t.sample(1.25, 0.5).x, 0.0);
        assert_eq!(Texture::wrap(-1.0, 4, Wrap::Mirror), 0);
        assert_eq!(Texture::wrap(4.0, 4, Wrap::Mirror), 3);
        assert_eq!(Texture::wrap(-3.0, 4, Wrap::Clamp), 0);
    }
}
