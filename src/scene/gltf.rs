//! glTF 2.0 scenes (`.gltf` with embedded or external buffers, `.glb`) read into the SPICE
//! data model. glTF is right-handed, +Y up, metres, like the internal frame: no flip.
//!
//! * Object kinds come from the node name's Table 3 prefix, else the mesh name's prefix;
//!   `extras.tag` (`"Character"`, ...) overrides both. A prefixed node takes in the meshes
//!   of its whole subtree. Mesh nodes outside any prefixed node are obstacles: supports.
//! * A body's box is the mesh bounds (POSITION accessor min/max, which the spec requires)
//!   through the node's world transform: for a node whose own mesh
//!   is its only geometry, an oriented box (rotation and scale of the node); for a subtree
//!   of several meshes, the world-axis-aligned box around them all.
//! * Cameras are glTF perspective cameras (orthographic ones are skipped). The active one is
//!   the camera the scene's `extras.activeCamera` names, else the one whose node or camera
//!   `extras` say `"active": true`, else the first.
//! * Lights are `KHR_lights_punctual`; intensities go back to the Unity-like scale with
//!   [`gltf_to_unity_intensity`] (the physical calibration of `crate::common::units`), spot angle =
//!   2 × outer cone angle.
//! * Storyboard values: scene `extras` (`situation`, `pointOfView`, `cameraDistance` or
//!   `shotSize`, `currentIntensity`, `defaultSurface`); node `extras` (`emotion`,
//!   `surface: {colour, gloss, smoothness}`, `tag`).

use super::{Body, Camera, LightKind, ObjectKind, Scene, SceneError, SceneLight, Storyboard};
use super::{Surface, DEFAULT_SCENE_NAME};
use crate::common::geometry::{Quat, Vec3};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// SPICE (Unity-like) intensity to the `KHR_lights_punctual` unit of `kind`: candela for
/// point and spot lights, lux for directional ones ([`crate::common::units::unity_to_physical`]).
pub fn unity_to_gltf_intensity(kind: LightKind, unity: f64) -> f64 {
    crate::common::units::unity_to_physical(kind, unity)
}

/// `KHR_lights_punctual` intensity back to SPICE's scale.
pub fn gltf_to_unity_intensity(kind: LightKind, gltf: f64) -> f64 {
    crate::common::units::physical_to_unity(kind, gltf)
}

type Mat4 = [[f64; 4]; 4]; // column-major: m[col][row]

fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (c, col) in r.iter_mut().enumerate() {
        for (row, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][row] * b[c][k]).sum();
        }
    }
    r
}

fn mat_point(m: &Mat4, p: Vec3) -> Vec3 {
    Vec3::new(
        m[0][0] * p.x + m[1][0] * p.y + m[2][0] * p.z + m[3][0],
        m[0][1] * p.x + m[1][1] * p.y + m[2][1] * p.z + m[3][1],
        m[0][2] * p.x + m[1][2] * p.y + m[2][2] * p.z + m[3][2],
    )
}

fn identity() -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (i, col) in m.iter_mut().enumerate() {
        col[i] = 1.0;
    }
    m
}

/// Translation, rotation and per-axis scale of an affine matrix (a mirrored matrix gets a
/// negative X scale so the rotation stays proper).
fn decompose(m: &Mat4) -> (Vec3, Quat, Vec3) {
    let t = Vec3::new(m[3][0], m[3][1], m[3][2]);
    let col = |c: usize| Vec3::new(m[c][0], m[c][1], m[c][2]);
    let (cx, cy, cz) = (col(0), col(1), col(2));
    let mut s = Vec3::new(cx.length(), cy.length(), cz.length());
    if cx.cross(cy).dot(cz) < 0.0 {
        s.x = -s.x;
    }
    let nx = if s.x != 0.0 { cx / s.x } else { Vec3::X };
    let ny = if s.y != 0.0 { cy / s.y } else { Vec3::Y };
    let nz = if s.z != 0.0 { cz / s.z } else { nx.cross(ny) };
    let q = Quat::from_basis(nx, ny, nz);
    (t, q, Vec3::new(s.x.abs(), s.y, s.z))
}

fn local_matrix(node: &gltf::Node) -> Mat4 {
    let m = node.transform().matrix();
    let mut r = [[0.0; 4]; 4];
    for c in 0..4 {
        for row in 0..4 {
            r[c][row] = f64::from(m[c][row]);
        }
    }
    r
}

fn extras_of(raw: &gltf::json::Extras) -> Option<Value> {
    raw.as_ref()
        .and_then(|r| serde_json::from_str::<Value>(r.get()).ok())
        .filter(Value::is_object)
}

fn gerr(path: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError::Gltf {
        path: path.into(),
        message: message.into(),
    }
}

fn extra_number(extras: &Option<Value>, key: &str, path: &str) -> Result<Option<f64>, SceneError> {
    match extras.as_ref().and_then(|e| e.get(key)) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Number(n)) => n
            .as_f64()
            .map(Some)
            .ok_or_else(|| gerr(format!("{path}.extras.{key}"), "not a number")),
        Some(other) => Err(gerr(
            format!("{path}.extras.{key}"),
            format!("expected a number, found {other}"),
        )),
    }
}

fn extra_surface(v: &Value, path: &str) -> Result<Surface, SceneError> {
    let get = |k: &str| {
        v.get(k)
            .and_then(Value::as_f64)
            .ok_or_else(|| gerr(format!("{path}.{k}"), "missing or not a number"))
    };
    Ok(Surface {
        colour: get("colour")?,
        gloss: get("gloss")?,
        smoothness: get("smoothness")?,
    })
}

/// Surface parameters from the first primitive's PBR material, when it has no base colour
/// texture (a texture's colours are unknown without decoding it): grey level = the
/// sRGB-encoded Rec. 709 luminance of `baseColorFactor` × 255; smoothness =
/// (1 − roughness) × 100; gloss = smoothness × (0.5 + 0.5 × metallic) (a rough metal is
/// not glossy; a smooth dielectric is half as glossy as a smooth metal). Meshes without a
/// material use the scene's default surface.
fn surface_from_material(mesh: &gltf::Mesh) -> Option<Surface> {
    let prim = mesh.primitives().next()?;
    let material = prim.material();
    material.index()?;
    let pbr = material.pbr_metallic_roughness();
    if pbr.base_color_texture().is_some() {
        return None;
    }
    let [r, g, b, _] = pbr.base_color_factor();
    let y = 0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b);
    let encoded = crate::common::colour::linear_to_srgb_f64(y);
    let smoothness = (1.0 - f64::from(pbr.roughness_factor())).clamp(0.0, 1.0) * 100.0;
    let metallic = f64::from(pbr.metallic_factor()).clamp(0.0, 1.0);
    Some(Surface {
        colour: (encoded * 255.0).clamp(0.0, 255.0),
        gloss: smoothness * (0.5 + 0.5 * metallic),
        smoothness,
    })
}

/// A node's surface: `extras.surface` (`null` = the scene's default surface), else its
/// material's.
fn node_surface(
    node: &gltf::Node,
    extras: &Option<Value>,
    label: &str,
) -> Result<Option<Surface>, SceneError> {
    match extras.as_ref().and_then(|e| e.get("surface")) {
        Some(Value::Null) => Ok(None),
        Some(v) => Ok(Some(extra_surface(v, &format!("{label}.extras.surface"))?)),
        None => Ok(node.mesh().and_then(|m| surface_from_material(&m))),
    }
}

fn node_label(node: &gltf::Node) -> String {
    match node.name() {
        Some(n) => format!("nodes[{}] '{n}'", node.index()),
        None => format!("nodes[{}]", node.index()),
    }
}

/// Deepest node hierarchy read (a deeper one is almost surely a cycle).
const MAX_DEPTH: usize = 256;

fn too_deep(node: &gltf::Node) -> SceneError {
    gerr(
        node_label(node),
        format!("node hierarchy deeper than {MAX_DEPTH} (a cycle?)"),
    )
}

/// Local-space bounds of a mesh from its POSITION accessors' min/max.
fn mesh_bounds(mesh: &gltf::Mesh) -> Result<Option<(Vec3, Vec3)>, SceneError> {
    let mut acc: Option<(Vec3, Vec3)> = None;
    for prim in mesh.primitives() {
        let Some(pos) = prim.get(&gltf::Semantic::Positions) else {
            continue;
        };
        let path = format!("accessors[{}]", pos.index());
        let as3 = |v: Option<Value>| -> Option<Vec3> {
            let a = v?;
            let a = a.as_array()?;
            Some(Vec3::new(
                a.first()?.as_f64()?,
                a.get(1)?.as_f64()?,
                a.get(2)?.as_f64()?,
            ))
        };
        // The spec requires min/max on POSITION (and the gltf crate's validation
        // enforces it), so the bounds never need the vertex data.
        let (Some(lo), Some(hi)) = (as3(pos.min()), as3(pos.max())) else {
            return Err(gerr(path, "POSITION accessor has no min/max"));
        };
        if !lo.is_finite() || !hi.is_finite() {
            return Err(SceneError::NonFinite {
                at: path,
                field: "POSITION min/max".into(),
                value: format!("{lo:?} {hi:?}"),
            });
        }
        acc = Some(match acc {
            None => (lo, hi),
            Some((a, b)) => (a.min(lo), b.max(hi)),
        });
    }
    Ok(acc)
}

/// World-space points of the mesh boxes in a subtree (8 corners per mesh).
fn subtree_corners(
    node: &gltf::Node,
    world: &Mat4,
    depth: usize,
    out: &mut Vec<Vec3>,
    meshes: &mut usize,
) -> Result<(), SceneError> {
    if depth > MAX_DEPTH {
        return Err(too_deep(node));
    }
    if let Some(mesh) = node.mesh() {
        if let Some((lo, hi)) = mesh_bounds(&mesh)? {
            *meshes += 1;
            for x in [lo.x, hi.x] {
                for y in [lo.y, hi.y] {
                    for z in [lo.z, hi.z] {
                        out.push(mat_point(world, Vec3::new(x, y, z)));
                    }
                }
            }
        }
    }
    for child in node.children() {
        let w = mat_mul(world, &local_matrix(&child));
        subtree_corners(&child, &w, depth + 1, out, meshes)?;
    }
    Ok(())
}

struct Walk {
    bodies: Vec<Body>,
    cameras: Vec<(Camera, bool)>,
    lights: Vec<SceneLight>,
}

impl Walk {
    fn visit(&mut self, node: &gltf::Node, parent: &Mat4, depth: usize) -> Result<(), SceneError> {
        if depth > 256 {
            return Err(gerr(
                node_label(node),
                "node hierarchy is too deep (a cycle?)",
            ));
        }
        let world = mat_mul(parent, &local_matrix(node));
        let label = node_label(node);
        let mut m_finite = true;
        for col in &world {
            for v in col {
                m_finite &= v.is_finite();
            }
        }
        if !m_finite {
            return Err(SceneError::NonFinite {
                at: label,
                field: "world transform".into(),
                value: "NaN or infinity".into(),
            });
        }
        let (_, r, s) = decompose(&world);
        let extras = extras_of(node.extras());
        let name = node.name().unwrap_or_default().to_string();
        self.camera_and_light(node, &world);

        let tag = extras
            .as_ref()
            .and_then(|e| e.get("tag"))
            .and_then(Value::as_str);
        let kind = match tag {
            Some(t) => Some(ObjectKind::from_tag(t).ok_or_else(|| {
                gerr(
                    format!("{label}.extras.tag"),
                    format!("unknown tag \"{t}\""),
                )
            })?),
            None => ObjectKind::from_name(&name).or_else(|| {
                node.mesh()
                    .and_then(|m| m.name().and_then(ObjectKind::from_name))
            }),
        };
        match kind {
            Some(k @ (ObjectKind::Character | ObjectKind::Support | ObjectKind::Plane)) => {
                let body_name = if name.is_empty() {
                    node.mesh()
                        .and_then(|m| m.name().map(str::to_string))
                        .unwrap_or_else(|| format!("{}{}", k.prefix(), node.index()))
                } else {
                    name
                };
                let surface = node_surface(node, &extras, &label)?;
                let emotion = extra_number(&extras, "emotion", &label)?;
                let only_own = node.children().len() == 0;
                let body = if only_own {
                    let Some(mesh) = node.mesh() else {
                        return Err(gerr(
                            label,
                            "a character, support or plane node needs a mesh",
                        ));
                    };
                    let Some((lo, hi)) = mesh_bounds(&mesh)? else {
                        return Err(gerr(label, "mesh has no POSITION attribute"));
                    };
                    let centre = (lo + hi) * 0.5;
                    let size = hi - lo;
                    Body {
                        name: body_name,
                        kind: k,
                        position: mat_point(&world, centre),
                        rotation: r,
                        dimension: Vec3::new(size.x * s.x, size.y * s.y, size.z * s.z),
                        surface,
                        emotion,
                    }
                } else {
                    let mut corners = Vec::new();
                    let mut meshes = 0;
                    subtree_corners(node, &world, depth, &mut corners, &mut meshes)?;
                    if meshes == 0 {
                        return Err(gerr(label, "no mesh in this node or its children"));
                    }
                    let lo = corners
                        .iter()
                        .copied()
                        .reduce(Vec3::min)
                        .unwrap_or_default();
                    let hi = corners
                        .iter()
                        .copied()
                        .reduce(Vec3::max)
                        .unwrap_or_default();
                    Body {
                        name: body_name,
                        kind: k,
                        position: (lo + hi) * 0.5,
                        rotation: Quat::IDENTITY,
                        dimension: hi - lo,
                        surface,
                        emotion,
                    }
                };
                self.bodies.push(body);
                // The subtree belongs to this object; still look for cameras and lights.
                for child in node.children() {
                    self.visit_non_geometry(&child, &world, depth + 1)?;
                }
                return Ok(());
            }
            Some(ObjectKind::Ui) => return Ok(()),
            _ => {}
        }
        if kind.is_none() && node.mesh().is_some() && node.light().is_none() {
            // Unnamed geometry: an obstacle (support) with an oriented box.
            if let Some(mesh) = node.mesh() {
                if let Some((lo, hi)) = mesh_bounds(&mesh)? {
                    let size = hi - lo;
                    let body_name = if !name.is_empty() {
                        name
                    } else {
                        mesh.name()
                            .map(str::to_string)
                            .unwrap_or_else(|| format!("supp_node{}", node.index()))
                    };
                    self.bodies.push(Body {
                        name: body_name,
                        kind: ObjectKind::Support,
                        position: mat_point(&world, (lo + hi) * 0.5),
                        rotation: r,
                        dimension: Vec3::new(size.x * s.x, size.y * s.y, size.z * s.z),
                        surface: node_surface(node, &extras, &label)?,
                        emotion: None,
                    });
                }
            }
        }
        for child in node.children() {
            self.visit(&child, &world, depth + 1)?;
        }
        Ok(())
    }

    /// Record the node's own camera and light (if any) at its world transform.
    fn camera_and_light(&mut self, node: &gltf::Node, world: &Mat4) {
        let (t, r, _) = decompose(world);
        let extras = extras_of(node.extras());
        let name = node.name().unwrap_or_default().to_string();

        if let Some(cam) = node.camera() {
            if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                let active_in = |e: &Option<Value>| {
                    e.as_ref()
                        .and_then(|e| e.get("active"))
                        .and_then(Value::as_bool)
                        .unwrap_or(false)
                };
                let flagged = active_in(&extras) || active_in(&extras_of(cam.extras()));
                let cname = if !name.is_empty() {
                    name.clone()
                } else {
                    cam.name()
                        .map(str::to_string)
                        .unwrap_or_else(|| format!("cam_{}", cam.index()))
                };
                self.cameras.push((
                    Camera {
                        name: cname,
                        position: t,
                        rotation: r,
                        yfov: f64::from(p.yfov()).to_degrees(),
                        active: false,
                    },
                    flagged,
                ));
            }
        }
        if let Some(light) = node.light() {
            let (kind, spot) = match light.kind() {
                gltf::khr_lights_punctual::Kind::Directional => (LightKind::Directional, None),
                gltf::khr_lights_punctual::Kind::Point => (LightKind::Point, None),
                gltf::khr_lights_punctual::Kind::Spot {
                    outer_cone_angle, ..
                } => (
                    LightKind::Spot,
                    Some(2.0 * f64::from(outer_cone_angle).to_degrees()),
                ),
            };
            let lname = if !name.is_empty() {
                name.clone()
            } else {
                light
                    .name()
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("lgt_{}", light.index()))
            };
            let c = light.color();
            let range = match kind {
                LightKind::Directional => None,
                // glTF's "no range" is infinite; Unity needs one: use the scene XML default.
                _ => Some(
                    light
                        .range()
                        .map(f64::from)
                        .unwrap_or(super::xml::DEFAULT_RANGE),
                ),
            };
            self.lights.push(SceneLight {
                name: lname,
                kind,
                position: t,
                rotation: r,
                intensity: gltf_to_unity_intensity(kind, f64::from(light.intensity())),
                colour: [f64::from(c[0]), f64::from(c[1]), f64::from(c[2])],
                range,
                spot_angle: spot,
            });
        }
    }

    /// Inside a prefixed object's subtree: only cameras and lights count.
    fn visit_non_geometry(
        &mut self,
        node: &gltf::Node,
        parent: &Mat4,
        depth: usize,
    ) -> Result<(), SceneError> {
        if depth > 256 {
            return Err(gerr(
                node_label(node),
                "node hierarchy is too deep (a cycle?)",
            ));
        }
        let world = mat_mul(parent, &local_matrix(node));
        self.camera_and_light(node, &world);
        for child in node.children() {
            self.visit_non_geometry(&child, &world, depth + 1)?;
        }
        Ok(())
    }
}

/// The first of the `gltf` crate's validation errors as (JSON path, cause, with the count
/// of the others). Shared by the scene reader and the renderer's.
pub(crate) fn validation_fault(
    errs: &[(gltf::json::Path, gltf::json::validation::Error)],
) -> (String, String) {
    match errs.first() {
        Some((path, err)) => (
            path.to_string(),
            if errs.len() > 1 {
                format!("{err} (and {} more errors)", errs.len() - 1)
            } else {
                err.to_string()
            },
        ),
        None => ("$".into(), "invalid glTF".into()),
    }
}

fn map_gltf_error(e: gltf::Error) -> SceneError {
    match e {
        gltf::Error::Validation(errs) => {
            let (path, cause) = validation_fault(&errs);
            gerr(path, cause)
        }
        gltf::Error::Deserialize(e) => json_error(e),
        gltf::Error::Binary(e) => gerr("GLB", e.to_string()),
        other => gerr("$", other.to_string()),
    }
}

/// A glTF document's binary chunk, where it has one: borrowed from a file held in memory,
/// or owned when it had to be made (a rig's buffer appended to the user's).
pub type BinChunk<'a> = Option<std::borrow::Cow<'a, [u8]>>;

/// A glTF file as read: its JSON, the binary chunk of a `.glb`, and the folder that its
/// relative URIs resolve against. The front door keeps it so that a rig can be written back
/// into the user's own document (`rig::merge`).
#[derive(Debug, Clone, PartialEq)]
pub struct GltfFile {
    /// The JSON document (an object), with the key order of the file.
    pub json: Value,
    /// The GLB `BIN` chunk (buffer 0 without a `uri`), when the file is a `.glb`.
    pub bin: Option<Vec<u8>>,
    /// Where relative `uri`s are resolved: the file's folder.
    pub base: Option<PathBuf>,
}

impl GltfFile {
    /// Split a `.glb` or parse `.gltf` JSON; nothing is validated yet beyond the JSON being
    /// an object.
    pub fn from_slice(bytes: &[u8], base: Option<&Path>) -> Result<GltfFile, SceneError> {
        let (json, bin) = if bytes.starts_with(b"glTF") {
            let glb = gltf::binary::Glb::from_slice(bytes).map_err(map_gltf_error)?;
            let json: Value = serde_json::from_slice(&glb.json).map_err(json_error)?;
            (json, glb.bin.map(std::borrow::Cow::into_owned))
        } else {
            let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
            (serde_json::from_slice(body).map_err(json_error)?, None)
        };
        if !json.is_object() {
            return Err(gerr("$", "the glTF JSON is not an object"));
        }
        Ok(GltfFile {
            json,
            bin,
            base: base.map(Path::to_path_buf),
        })
    }
}

/// Extensions the `gltf` crate (1.4, with our features) accepts in `extensionsRequired`.
const PARSER_EXTENSIONS: [&str; 1] = ["KHR_lights_punctual"];

/// Parse and validate the glTF document for reading a scene. What plays no part in a scene
/// is left out of the parser's copy: animations (the `gltf` crate 1.4 rejects
/// `KHR_animation_pointer` channels, which have no target node) and required extensions the
/// parser does not know (a Draco-compressed mesh still has the POSITION accessor's min and
/// max, which is all the scene needs; the mesh itself is never decoded).
fn parse_document(file: &GltfFile) -> Result<gltf::Document, SceneError> {
    let mut value = file.json.clone();
    if let Some(o) = value.as_object_mut() {
        o.remove("animations");
        if let Some(Value::Array(required)) = o.get_mut("extensionsRequired") {
            required.retain(|e| e.as_str().is_some_and(|e| PARSER_EXTENSIONS.contains(&e)));
        }
        give_compressed_accessors_a_view(o);
    }
    let root: gltf::json::Root = serde_json::from_value(value).map_err(json_error)?;
    check_attribute_indices(&root)?;
    gltf::Document::from_json(root).map_err(map_gltf_error)
}

/// An accessor whose data is compressed by an extension (Draco) has no buffer view, only
/// its count, type and min/max; `gltf` 1.4 refuses it ("Missing data"). The parser's copy
/// gets one zero-filled buffer holding a view for each: their values are never read (the
/// scene needs only the bounds), and the user's document is not touched.
fn give_compressed_accessors_a_view(o: &mut serde_json::Map<String, Value>) {
    let size = |a: &Value| -> Option<usize> {
        let comps = match a.get("type")?.as_str()? {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" | "MAT2" => 4,
            "MAT3" => 12, // column-padded for 1- and 2-byte components; the upper bound
            "MAT4" => 16,
            _ => return None,
        };
        let bytes = match a.get("componentType")?.as_u64()? {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            _ => 4,
        };
        Some(a.get("count")?.as_u64()? as usize * comps * bytes)
    };
    let Some(accessors) = o.get("accessors").and_then(Value::as_array) else {
        return;
    };
    let missing: Vec<(usize, usize)> = accessors
        .iter()
        .enumerate()
        .filter(|(_, a)| a.get("bufferView").is_none() && a.get("sparse").is_none())
        .filter_map(|(i, a)| size(a).map(|n| (i, n)))
        .collect();
    if missing.is_empty() {
        return;
    }
    let buffer = o
        .get("buffers")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    let mut views = Vec::new();
    let mut total = 0usize;
    for &(_, n) in &missing {
        views.push(
            serde_json::json!({"buffer": buffer, "byteOffset": total, "byteLength": n.max(1)}),
        );
        total += n.max(1).div_ceil(4) * 4;
    }
    let first_view = o
        .get("bufferViews")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    if let Some(Value::Array(list)) = o.get_mut("accessors") {
        for (k, &(i, _)) in missing.iter().enumerate() {
            list[i]["bufferView"] = serde_json::json!(first_view + k);
        }
    }
    let zeros = "A".repeat(total.div_ceil(3) * 4);
    if let Value::Array(list) = o
        .entry("bufferViews")
        .or_insert_with(|| Value::Array(Vec::new()))
    {
        list.extend(views);
    }
    if let Value::Array(list) = o
        .entry("buffers")
        .or_insert_with(|| Value::Array(Vec::new()))
    {
        list.push(serde_json::json!({
            "byteLength": total,
            "uri": format!("data:application/octet-stream;base64,{zeros}")
        }));
    }
}

/// gltf-json 1.4's validation indexes `accessors` with a primitive's POSITION index
/// before checking it, and panics when it is out of range: check every attribute first.
fn check_attribute_indices(root: &gltf::json::Root) -> Result<(), SceneError> {
    attribute_index_fault(root).map_or(Ok(()), |(path, message)| Err(gerr(path, message)))
}

/// The first primitive attribute whose accessor does not exist, as (JSON path, cause):
/// checked before `gltf::Document::from_json`, which would panic on it. Shared by the scene
/// reader and the renderer's.
pub(crate) fn attribute_index_fault(root: &gltf::json::Root) -> Option<(String, String)> {
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    let name = match semantic {
                        gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        gltf::json::validation::Checked::Invalid => "?".to_string(),
                    };
                    return Some((
                        format!("meshes[{mi}].primitives[{pi}].attributes[\"{name}\"]"),
                        format!(
                            "accessor {} does not exist ({} accessors)",
                            index.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    None
}

fn json_error(e: serde_json::Error) -> SceneError {
    if e.line() == 0 {
        // From a parsed value (no position): the message names the field.
        return gerr("$", e.to_string());
    }
    gerr(
        format!("JSON line {} column {}", e.line(), e.column()),
        e.to_string(),
    )
}

/// Read a glTF 2.0 scene from `.gltf` JSON or `.glb` bytes. `base` resolves external
/// buffers, which must exist and be long enough. The result is validated.
pub fn from_slice(
    bytes: &[u8],
    base: Option<&Path>,
    fallback_name: &str,
) -> Result<Scene, SceneError> {
    from_file(&GltfFile::from_slice(bytes, base)?, fallback_name)
}

/// Read the scene of a glTF file already split ([`GltfFile::from_slice`]).
pub fn from_file(file: &GltfFile, fallback_name: &str) -> Result<Scene, SceneError> {
    let document = parse_document(file)?;
    let base = file.base.as_deref();
    let blob = file.bin.clone();
    let gscene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| gerr("scenes", "the file has no scene"))?;
    let scene_path = format!("scenes[{}]", gscene.index());
    let sx = extras_of(gscene.extras());
    // Resolve every buffer (data: URIs, external files relative to `base`, the GLB chunk)
    // and check its length, so a broken file is reported even though only accessor
    // min/max values are needed.
    gltf::import_buffers(&document, base, blob).map_err(|e| gerr("buffers", e.to_string()))?;
    let mut walk = Walk {
        bodies: Vec::new(),
        cameras: Vec::new(),
        lights: Vec::new(),
    };
    let id = identity();
    for node in gscene.nodes() {
        walk.visit(&node, &id, 0)?;
    }
    let mut camera_distance = extra_number(&sx, "cameraDistance", &scene_path)?;
    if let Some(shot) = sx
        .as_ref()
        .and_then(|e| e.get("shotSize"))
        .and_then(Value::as_str)
    {
        camera_distance = Some(super::shot_size_value(shot).ok_or_else(|| {
            gerr(
                format!("{scene_path}.extras.shotSize"),
                format!("unknown shot size \"{shot}\""),
            )
        })?);
    }
    let storyboard = Storyboard {
        situation: extra_number(&sx, "situation", &scene_path)?,
        point_of_view: extra_number(&sx, "pointOfView", &scene_path)?,
        camera_distance,
        current_intensity: extra_number(&sx, "currentIntensity", &scene_path)?,
    };
    let default_surface = match sx.as_ref().and_then(|e| e.get("defaultSurface")) {
        Some(v) => extra_surface(v, &format!("{scene_path}.extras.defaultSurface"))?,
        None => Surface::default(),
    };
    // Active camera: named by the scene's `extras.activeCamera`, else flagged
    // `"active": true` in node or camera extras, else the first.
    let named = match sx.as_ref().and_then(|e| e.get("activeCamera")) {
        None | Some(Value::Null) => None,
        Some(Value::String(name)) => Some(
            walk.cameras
                .iter()
                .position(|(c, _)| c.name == *name)
                .ok_or_else(|| {
                    gerr(
                        format!("{scene_path}.extras.activeCamera"),
                        format!("no perspective camera named \"{name}\" in the scene"),
                    )
                })?,
        ),
        Some(other) => {
            return Err(gerr(
                format!("{scene_path}.extras.activeCamera"),
                format!("expected a camera name, found {other}"),
            ))
        }
    };
    let flagged = walk.cameras.iter().position(|(_, f)| *f);
    let active_index = named.or(flagged).or(if walk.cameras.is_empty() {
        None
    } else {
        Some(0)
    });
    let cameras = walk
        .cameras
        .into_iter()
        .enumerate()
        .map(|(i, (mut c, _))| {
            c.active = Some(i) == active_index;
            c
        })
        .collect();
    let name = gscene
        .name()
        .map(str::to_string)
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| {
            if fallback_name.is_empty() {
                DEFAULT_SCENE_NAME.to_string()
            } else {
                fallback_name.to_string()
            }
        });
    let scene = Scene {
        name,
        bodies: walk.bodies,
        cameras,
        lights: walk.lights,
        storyboard,
        default_surface,
    };
    scene.validate()?;
    Ok(scene)
}
