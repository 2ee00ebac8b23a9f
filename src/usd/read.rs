//! A USD stage (USDA, USDC or USDZ, composed by the `openusd` crate) read as the scene to
//! light (`docs/usd.md`, "USD scenes").
//!
//! The composed prims are laid out as an in-memory glTF document, one node per prim with
//! its local transform, and read by the glTF scene reader, so a USD scene follows exactly
//! the naming rules of `docs/scene.md` (`char_`, `supp_`, `pln_`, `cam_`, `lgt_`, the
//! character parts, the active camera):
//!
//! * a `Mesh` (or `Points`) gives its points' bounds;
//! * a `Camera` gives its vertical field of view, `2 atan(verticalAperture / 2 /
//!   focalLength)`;
//! * a `SphereLight` gives a point light, or a spot with `ShapingAPI`'s cone, of
//!   `L × 2^exposure × π r²` candela (the inverse of [`super::lux`]); a `DistantLight`
//!   gives a directional light of `L × 2^exposure` lux (normalised, as written here) or
//!   `L × 2^exposure × π sin²(angle / 2)` (not normalised);
//! * transforms: the `xformOpOrder` ops `translate`, `scale`, `orient`, `rotateX/Y/Z`,
//!   `rotateXYZ` (and the other orders) and `transform`, with `!resetXformStack!`;
//!   `upAxis = "Z"` stages are turned to Y up and `metersPerUnit` scales to metres;
//! * prims under an earlier `/elumination_rig...` scope are left out (a light layer read
//!   again lights the scene afresh).

use super::UsdError;
use crate::common::geometry::{Quat, Vec3};
use crate::scene::Scene;
use openusd::sdf::Value;
use serde_json::{json, Value as Json};
use std::path::Path;

/// A USD scene read for lighting.
#[derive(Debug, Clone)]
pub struct UsdScene {
    /// The scene in the internal frame.
    pub scene: Scene,
    /// The stage's default prim, when it names one.
    pub default_prim: Option<String>,
}

/// True for a USD file name (`.usda`, `.usdc`, `.usdz`, `.usd`, any case).
pub fn is_usd(path: &Path) -> bool {
    crate::common::files::extension(path)
        .as_deref()
        .and_then(super::Encoding::from_extension)
        .is_some()
}

/// 4x4 matrix acting on column vectors, row-major.
type Mat = [[f64; 4]; 4];

const IDENTITY: Mat = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

fn mul(a: &Mat, b: &Mat) -> Mat {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn translation(t: [f64; 3]) -> Mat {
    let mut m = IDENTITY;
    for k in 0..3 {
        m[k][3] = t[k];
    }
    m
}

fn scaling(s: [f64; 3]) -> Mat {
    let mut m = IDENTITY;
    for k in 0..3 {
        m[k][k] = s[k];
    }
    m
}

fn rotation(q: Quat) -> Mat {
    let q = q.normalized();
    let x = q.rotate(Vec3::X);
    let y = q.rotate(Vec3::Y);
    let z = q.rotate(Vec3::Z);
    [
        [x.x, y.x, z.x, 0.0],
        [x.y, y.y, z.y, 0.0],
        [x.z, y.z, z.z, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn axis_rotation(axis: char, degrees: f64) -> Mat {
    let v = match axis {
        'X' => Vec3::X,
        'Y' => Vec3::Y,
        _ => Vec3::Z,
    };
    rotation(Quat::from_axis_angle(v, degrees.to_radians()))
}

fn vec3(v: &Value) -> Option<[f64; 3]> {
    match v {
        Value::Vec3d(v) => Some([v.x, v.y, v.z]),
        Value::Vec3f(v) => Some([f64::from(v.x), f64::from(v.y), f64::from(v.z)]),
        Value::Double(d) => Some([*d; 3]),
        Value::Float(f) => Some([f64::from(*f); 3]),
        _ => None,
    }
}

fn scalar(v: &Value) -> Option<f64> {
    match v {
        Value::Double(d) => Some(*d),
        Value::Float(f) => Some(f64::from(*f)),
        Value::Int(i) => Some(f64::from(*i)),
        _ => None,
    }
}

fn boolean(v: &Value) -> Option<bool> {
    match v {
        Value::Bool(b) => Some(*b),
        _ => None,
    }
}

struct Reader {
    stage: openusd::usd::Stage,
}

impl Reader {
    fn value(&self, prim: &str, attr: &str) -> Option<Value> {
        self.stage
            .attribute(format!("{prim}.{attr}").as_str())
            .get::<Value>()
            .ok()
            .flatten()
    }

    fn number(&self, prim: &str, attr: &str) -> Option<f64> {
        self.value(prim, attr).as_ref().and_then(scalar)
    }

    /// The prim's local transform (column vectors) and whether it resets the parent's.
    fn local(&self, prim: &str) -> Result<(Mat, bool), UsdError> {
        let order = match self.value(prim, "xformOpOrder") {
            Some(Value::TokenVec(t)) => t.iter().map(|t| t.as_str().to_string()).collect(),
            _ => Vec::<String>::new(),
        };
        let mut m = IDENTITY;
        let mut reset = false;
        for op in &order {
            if op == "!resetXformStack!" {
                m = IDENTITY;
                reset = true;
                continue;
            }
            let (inverse, name) = match op.strip_prefix("!invert!") {
                Some(rest) => (true, rest),
                None => (false, op.as_str()),
            };
            let kind = name
                .strip_prefix("xformOp:")
                .map(|k| k.split(':').next().unwrap_or(k))
                .unwrap_or("");
            let bad =
                || UsdError::Scene(format!("{prim}: xform op {name} has no value of its type"));
            let v = self.value(prim, name).ok_or_else(bad)?;
            let mut op_m = match kind {
                "translate" => translation(vec3(&v).ok_or_else(bad)?),
                "scale" => scaling(vec3(&v).ok_or_else(bad)?),
                "orient" => {
                    let q = match v {
                        Value::Quatf(q) => Quat {
                            w: f64::from(q.w),
                            x: f64::from(q.x),
                            y: f64::from(q.y),
                            z: f64::from(q.z),
                        },
                        Value::Quatd(q) => Quat {
                            w: q.w,
                            x: q.x,
                            y: q.y,
                            z: q.z,
                        },
                        _ => return Err(bad()),
                    };
                    rotation(q)
                }
                "rotateX" | "rotateY" | "rotateZ" => {
                    let a = scalar(&v).ok_or_else(bad)?;
                    axis_rotation(kind.chars().last().unwrap_or('Z'), a)
                }
                "transform" => match v {
                    // USD's row-vector matrix, transposed.
                    Value::Matrix4d(openusd::gf::Matrix4d(a)) => {
                        std::array::from_fn(|i| std::array::from_fn(|j| a[j * 4 + i]))
                    }
                    _ => return Err(bad()),
                },
                k if k.starts_with("rotate") && k.len() == 9 => {
                    // rotateXYZ: X first, then Y, then Z (about the parent's axes).
                    let a = vec3(&v).ok_or_else(bad)?;
                    let mut r = IDENTITY;
                    for axis in k[6..].chars() {
                        let angle = match axis {
                            'X' => a[0],
                            'Y' => a[1],
                            _ => a[2],
                        };
                        r = mul(&axis_rotation(axis, angle), &r);
                    }
                    r
                }
                _ => {
                    return Err(UsdError::Scene(format!(
                        "{prim}: xform op {name} is not one this reader knows"
                    )))
                }
            };
            if inverse {
                op_m = invert(&op_m).ok_or_else(bad)?;
            }
            m = mul(&m, &op_m);
        }
        Ok((m, reset))
    }
}

/// The inverse of an affine matrix (`None` when singular).
fn invert(m: &Mat) -> Option<Mat> {
    let a = |i: usize, j: usize| m[i][j];
    let det = a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1))
        - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0))
        + a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
    if det.abs() < 1e-15 {
        return None;
    }
    let mut r = IDENTITY;
    for (i, row) in r.iter_mut().enumerate().take(3) {
        for (j, cell) in row.iter_mut().enumerate().take(3) {
            let (i1, i2) = ((j + 1) % 3, (j + 2) % 3);
            let (j1, j2) = ((i + 1) % 3, (i + 2) % 3);
            *cell = (a(i1, j1) * a(i2, j2) - a(i1, j2) * a(i2, j1)) / det;
        }
    }
    for row in r.iter_mut().take(3) {
        row[3] = -(0..3).map(|k| row[k] * m[k][3]).sum::<f64>();
    }
    Some(r)
}

/// Read the USD stage at `path` as a scene.
pub fn scene(path: &Path) -> Result<UsdScene, UsdError> {
    let text = path.to_string_lossy().into_owned();
    if let Err(e) = std::fs::metadata(path) {
        return Err(UsdError::Malformed(crate::common::io_cause::io_cause(&e)));
    }
    fn one_line<E: std::fmt::Display>(e: E) -> UsdError {
        UsdError::Malformed(format!("{e:#}").replace(['\n', '\r'], " "))
    }
    let stage = std::panic::catch_unwind(|| openusd::usd::Stage::open(&text))
        .map_err(|_| UsdError::Malformed("the USD reader failed on this file".into()))?
        .map_err(one_line)?;
    let reader = Reader { stage };
    let mut paths = Vec::new();
    reader
        .stage
        .traverse(openusd::usd::PrimPredicate::DEFAULT, |p| {
            paths.push(p.clone())
        })
        .map_err(one_line)?;
    let default_prim = reader.stage.default_prim().map(|t| t.as_str().to_string());
    let glb = to_gltf(&reader, &paths)?;
    let fallback = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let scene = crate::scene::gltf::from_slice(&glb, None, &fallback)
        .map_err(|e| UsdError::Scene(e.to_string()))?;
    Ok(UsdScene {
        scene,
        default_prim,
    })
}

fn to_gltf(reader: &Reader, paths: &[openusd::sdf::Path]) -> Result<Vec<u8>, UsdError> {
    let mut nodes: Vec<Json> = Vec::new();
    let mut meshes: Vec<Json> = Vec::new();
    let mut accessors: Vec<Json> = Vec::new();
    let mut cameras: Vec<Json> = Vec::new();
    let mut lights: Vec<Json> = Vec::new();
    let mut bin: Vec<u8> = Vec::new();
    let mut index: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut roots: Vec<usize> = Vec::new();
    let up_z = matches!(
        reader.stage.stage_metadata("upAxis").ok().flatten(),
        Some(Value::Token(t)) if t.as_str() == "Z"
    );
    // USD's fallback unit is the centimetre.
    let meters = reader
        .stage
        .stage_metadata("metersPerUnit")
        .ok()
        .flatten()
        .as_ref()
        .and_then(scalar)
        .filter(|m| m.is_finite() && *m > 0.0)
        .unwrap_or(0.01);
    let mut world_fix = scaling([meters; 3]);
    if up_z {
        // Z up to Y up: -90° about X.
        world_fix = mul(&axis_rotation('X', -90.0), &world_fix);
    }
    for path in paths {
        let p = path.as_str().to_string();
        if p.split('/')
            .nth(1)
            .is_some_and(|top| top.starts_with(super::RIG_SCOPE))
        {
            continue;
        }
        let prim = reader.stage.prim(path.clone());
        let ty = prim
            .type_name()
            .ok()
            .flatten()
            .map(|t| t.as_str().to_string())
            .unwrap_or_default();
        let (local, reset) = reader.local(&p)?;
        let parent = path
            .parent()
            .map(|q| q.as_str().to_string())
            .and_then(|q| index.get(&q).copied());
        // A root prim (or one that resets the stack: taken as a root) is placed in the
        // world's frame, in metres and Y up.
        let parent = if reset { None } else { parent };
        let local = if parent.is_none() {
            mul(&world_fix, &local)
        } else {
            local
        };
        let name = path.name().unwrap_or("prim").to_string();
        let mut node = json!({ "name": name });
        if local != IDENTITY {
            let cols: Vec<f64> = (0..16).map(|k| local[k % 4][k / 4]).collect();
            node["matrix"] = json!(cols);
        }
        match ty.as_str() {
            "Mesh" | "Points" => {
                if let Some(Value::Vec3fVec(points)) = reader.value(&p, "points") {
                    if !points.is_empty() {
                        let mut lo = [f32::INFINITY; 3];
                        let mut hi = [f32::NEG_INFINITY; 3];
                        for v in &points {
                            for (k, c) in [v.x, v.y, v.z].into_iter().enumerate() {
                                lo[k] = lo[k].min(c);
                                hi[k] = hi[k].max(c);
                            }
                        }
                        let offset = bin.len();
                        for v in lo.iter().chain(hi.iter()) {
                            bin.extend_from_slice(&v.to_le_bytes());
                        }
                        accessors.push(json!({
                            "bufferView": accessors.len(), "componentType": 5126, "count": 2,
                            "type": "VEC3", "min": lo, "max": hi, "byteOffset": 0,
                            "_offset": offset
                        }));
                        meshes.push(json!({
                            "name": name,
                            "primitives": [{"attributes": {"POSITION": accessors.len() - 1}, "mode": 0}]
                        }));
                        node["mesh"] = json!(meshes.len() - 1);
                    }
                }
            }
            "Camera" => {
                let focal = reader.number(&p, "focalLength").unwrap_or(50.0);
                let vap = reader.number(&p, "verticalAperture").unwrap_or(15.2908);
                let hap = reader.number(&p, "horizontalAperture").unwrap_or(20.955);
                let yfov = 2.0 * (vap / 2.0 / focal.max(1e-9)).atan();
                cameras.push(json!({
                    "name": name, "type": "perspective",
                    "perspective": {"yfov": yfov, "znear": 0.01, "aspectRatio": hap / vap.max(1e-9)}
                }));
                node["camera"] = json!(cameras.len() - 1);
            }
            "SphereLight" | "DistantLight" | "DiskLight" | "RectLight" => {
                let l = 2f64.powf(reader.number(&p, "inputs:exposure").unwrap_or(0.0))
                    * reader.number(&p, "inputs:intensity").unwrap_or(1.0);
                let colour = reader
                    .value(&p, "inputs:color")
                    .as_ref()
                    .and_then(vec3)
                    .unwrap_or([1.0; 3]);
                let normalize = reader
                    .value(&p, "inputs:normalize")
                    .as_ref()
                    .and_then(boolean)
                    .unwrap_or(false);
                let pi = std::f64::consts::PI;
                let mut light = match ty.as_str() {
                    "DistantLight" => {
                        let angle = reader.number(&p, "inputs:angle").unwrap_or(0.53);
                        let e = if normalize {
                            l
                        } else {
                            l * pi * (angle.to_radians() / 2.0).sin().powi(2)
                        };
                        json!({"type": "directional", "intensity": e})
                    }
                    _ => {
                        let area = match ty.as_str() {
                            "SphereLight" => {
                                let r = reader.number(&p, "inputs:radius").unwrap_or(0.5);
                                pi * r * r
                            }
                            "DiskLight" => {
                                let r = reader.number(&p, "inputs:radius").unwrap_or(0.5);
                                pi * r * r
                            }
                            _ => {
                                reader.number(&p, "inputs:width").unwrap_or(1.0)
                                    * reader.number(&p, "inputs:height").unwrap_or(1.0)
                            }
                        };
                        let i = if normalize { l / 4.0 } else { l * area };
                        json!({"type": "point", "intensity": i})
                    }
                };
                if let Some(cone) = reader.number(&p, "inputs:shaping:cone:angle") {
                    if cone < 90.0 && light["type"] == "point" {
                        let outer = cone.to_radians();
                        let soft = reader
                            .number(&p, "inputs:shaping:cone:softness")
                            .unwrap_or(0.0)
                            .clamp(0.0, 1.0);
                        light = json!({
                            "type": "spot", "intensity": light["intensity"],
                            "spot": {"outerConeAngle": outer, "innerConeAngle": outer * (1.0 - soft)}
                        });
                    }
                }
                light["name"] = json!(name);
                light["color"] = json!(colour);
                lights.push(light);
                node["extensions"] = json!({"KHR_lights_punctual": {"light": lights.len() - 1}});
            }
            _ => {}
        }
        let at = nodes.len();
        nodes.push(node);
        index.insert(p.clone(), at);
        match parent {
            Some(up) => {
                let children = nodes[up]
                    .as_object_mut()
                    .expect("nodes are objects")
                    .entry("children")
                    .or_insert_with(|| json!([]));
                if let Some(list) = children.as_array_mut() {
                    list.push(json!(at));
                }
            }
            None => roots.push(at),
        }
    }
    // One buffer view per accessor.
    let mut views = Vec::new();
    for a in &mut accessors {
        let offset = a["_offset"].as_u64().unwrap_or(0);
        if let Some(o) = a.as_object_mut() {
            o.remove("_offset");
        }
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": 24}));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "elumination USD reader"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
    });
    if !meshes.is_empty() {
        doc["meshes"] = json!(meshes);
        doc["accessors"] = json!(accessors);
        doc["bufferViews"] = json!(views);
        doc["buffers"] = json!([{"byteLength": bin.len()}]);
    }
    if !cameras.is_empty() {
        doc["cameras"] = json!(cameras);
    }
    if !lights.is_empty() {
        doc["extensionsUsed"] = json!(["KHR_lights_punctual"]);
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    }
    crate::rig::gltf::glb(&doc, (!bin.is_empty()).then_some(bin))
        .map_err(|e| UsdError::Scene(e.to_string()))
}
