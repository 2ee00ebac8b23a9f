//! glTF 2.0 output of a rig with `KHR_lights_punctual` (documented in `docs/rig.md`).
//!
//! * The set: every body as a unit cube mesh scaled to its dimension (a plane of zero
//!   thickness gets scale 0 on that axis), with a grey material from its surface; node
//!   `extras` keep the tag, surface and emotion so the file reads back as the same scene.
//! * Every camera (perspective, `yfov` in radians); the active one has `extras.active`.
//! * The scene's own lights (`lgt_...`) and the rig's lights, each on its own node, aimed
//!   down the node's -Z exactly at the target (`look_rotation` with +Y up: the roll of a
//!   light is irrelevant to a round cone). Light nodes are named after the rig light
//!   (`key`, `fill`, `back`, `cross_key_1`, ...).
//! * Units are physical (`crate::common::units`): a rig light's candela = its illuminance at the
//!   target × distance² (lux for a directional one); a scene light's intensity converts by
//!   the one calibration `units::unity_to_physical`. Colours are linear RGB; spot
//!   `outerConeAngle` = spotAngle / 2 (clamped to π/2), `innerConeAngle` =
//!   [`SPOT_INNER_FRACTION`] × outer. `asset.extras.exposure` says which exposure each
//!   viewer needs ([`exposure_hint`]).
//! * Alternatives: one glTF scene per alternative, `scenes[0]` (the default) the best; the
//!   set, cameras and scene lights are root nodes shared by every scene, each scene adds
//!   its own group node `alternative_N` holding its lights.
//! * A track: one scene, one group node `rig`, and one animation `light_track`: core
//!   translation/rotation channels on the light nodes, and `KHR_animation_pointer`
//!   channels for intensity, colour and spot cone angles. All samplers are LINEAR and share
//!   one time accessor; at a cut the outgoing state is held until [`CUT_HOLD`] seconds
//!   before the cut and the incoming state starts at the cut, so nothing blends across it.

use super::{Rig, RigContent, RigDocument, RigError, RigLight};
use crate::common::colour::srgb_to_linear_f64;
use crate::common::geometry::{Quat, Vec3};
use crate::common::units;
use crate::scene::gltf::unity_to_gltf_intensity;
use crate::scene::{LightKind, Scene, SceneLight, Surface};
use serde_json::{json, Map, Value};

/// Inner cone angle as a fraction of the outer one (Unity URP's default inner angle for its
/// default 30° spot is 21.8°, a fraction of 0.73; Blender shows `blend = 1 - 0.75 = 0.25`,
/// three.js `penumbra = 0.25`).
pub const SPOT_INNER_FRACTION: f64 = 0.75;

/// Seconds before a cut at which the outgoing state is held (1 ms: under a frame at any
/// frame rate).
pub const CUT_HOLD: f64 = 1e-3;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;

/// Binary buffer and the JSON arrays that describe it.
pub(super) struct Builder {
    /// Index of the glTF buffer the bytes go to.
    pub(super) buffer: usize,
    pub(super) bin: Vec<u8>,
    pub(super) views: Vec<Value>,
    pub(super) accessors: Vec<Value>,
    /// Extras written on every view and accessor (how merged additions are marked).
    pub(super) extras: Option<Value>,
}

impl Builder {
    pub(super) fn new(buffer: usize, extras: Option<Value>) -> Builder {
        Builder {
            buffer,
            bin: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
            extras,
        }
    }

    pub(super) fn align(&mut self) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
    }

    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.align();
        let mut v =
            json!({"buffer": self.buffer, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        if let Some(e) = &self.extras {
            v["extras"] = e.clone();
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    /// A float accessor of `ty` ("SCALAR", "VEC3", "VEC4") with min/max.
    pub(super) fn floats(
        &mut self,
        data: &[f32],
        ty: &str,
        comps: usize,
        target: Option<u32>,
    ) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut min = vec![f32::INFINITY; comps];
        let mut max = vec![f32::NEG_INFINITY; comps];
        for chunk in data.chunks(comps) {
            for (i, v) in chunk.iter().enumerate() {
                min[i] = min[i].min(*v);
                max[i] = max[i].max(*v);
            }
        }
        let mut a = json!({
            "bufferView": view, "componentType": FLOAT, "count": data.len() / comps,
            "type": ty, "min": min, "max": max
        });
        if let Some(e) = &self.extras {
            a["extras"] = e.clone();
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u16]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        let max = data.iter().copied().max().unwrap_or(0);
        let min = data.iter().copied().min().unwrap_or(0);
        self.accessors.push(json!({
            "bufferView": view, "componentType": UNSIGNED_SHORT, "count": data.len(),
            "type": "SCALAR", "min": [min], "max": [max]
        }));
        self.accessors.len() - 1
    }
}

/// Unit cube centred on the origin: 24 vertices (flat normals), 36 indices, CCW outside.
fn unit_cube() -> (Vec<f32>, Vec<f32>, Vec<u16>) {
    let mut pos = Vec::new();
    let mut nrm = Vec::new();
    let mut idx = Vec::new();
    // For each face: normal n and two tangents u, v with u x v = n.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, u, v) in faces {
        let base = u16::try_from(pos.len() / 3).unwrap_or(0);
        for (su, sv) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            for k in 0..3 {
                pos.push(0.5 * (n[k] + su * u[k] + sv * v[k]));
                nrm.push(n[k]);
            }
        }
        idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (pos, nrm, idx)
}

/// A box of `dimension` centred on the origin (the unit cube's vertices scaled, so the node
/// needs no scale: a plane's zero thickness would make its matrix singular, which Blender
/// shades black). Faces of zero area are left out, and of a plane's two coincident faces
/// only the one facing +axis is kept (the material is double-sided).
fn box_mesh(dimension: Vec3) -> (Vec<f32>, Vec<f32>, Vec<u16>) {
    let (pos, nrm, idx) = unit_cube();
    let dim = [dimension.x as f32, dimension.y as f32, dimension.z as f32];
    let (mut p, mut n, mut ix) = (Vec::new(), Vec::new(), Vec::new());
    for face in 0..6 {
        let normal = &nrm[face * 12..face * 12 + 3];
        let axis = (0..3).find(|&k| normal[k] != 0.0).unwrap_or(0);
        let spans_zero = (0..3).any(|k| k != axis && dim[k] == 0.0);
        let second_of_plane = dim[axis] == 0.0 && normal[axis] < 0.0;
        if spans_zero || second_of_plane {
            continue;
        }
        let base = u16::try_from(p.len() / 3).unwrap_or(0);
        for v in 0..4 {
            let at = face * 12 + v * 3;
            p.extend((0..3).map(|k| pos[at + k] * dim[k]));
            n.extend_from_slice(&nrm[at..at + 3]);
        }
        ix.extend(
            idx[face * 6..face * 6 + 6]
                .iter()
                .map(|&i| i - (face as u16) * 4 + base),
        );
    }
    if ix.is_empty() {
        // A line or a point: the degenerate box, so the body still reads back.
        let p = pos
            .iter()
            .enumerate()
            .map(|(i, v)| v * dim[i % 3])
            .collect();
        return (p, nrm, idx);
    }
    (p, n, ix)
}

fn f32s(v: &[f64]) -> Vec<f32> {
    // glTF stores single precision floats.
    v.iter().map(|&x| x as f32).collect()
}

fn finite(at: &str, field: &str, values: &[f64]) -> Result<(), RigError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RigError::NonFinite {
            at: at.to_string(),
            field: field.to_string(),
        })
    }
}

/// The node rotation that aims -Z from `position` at `target` (the rig's own rotation when
/// they coincide).
pub(crate) fn aim(position: Vec3, target: Vec3, fallback: Quat) -> Quat {
    let d = target - position;
    if d.length() > 1e-9 {
        Quat::look_rotation(d, Vec3::Y)
    } else {
        fallback.normalized()
    }
}

fn surface_json(s: &Surface) -> Value {
    json!({"colour": s.colour, "gloss": s.gloss, "smoothness": s.smoothness})
}

/// One `KHR_lights_punctual` light definition; `intensity` in glTF's unit (candela, or lux
/// for a directional light).
fn light_def(
    name: &str,
    kind: LightKind,
    intensity: f64,
    colour: [f64; 3],
    range: Option<f64>,
    spot_angle: Option<f64>,
) -> Result<Value, RigError> {
    finite(name, "intensity", &[intensity])?;
    finite(name, "colour", &colour)?;
    if intensity < 0.0 || colour.iter().any(|c| *c < 0.0) {
        return Err(RigError::Gltf(format!(
            "light '{name}': intensity and colour must not be negative"
        )));
    }
    let mut l = Map::new();
    l.insert("name".into(), json!(name));
    l.insert("type".into(), json!(kind.as_str()));
    l.insert("color".into(), json!(f32s(&colour)));
    l.insert("intensity".into(), json!(intensity as f32));
    if kind != LightKind::Directional {
        if let Some(r) = range {
            finite(name, "range", &[r])?;
            if r <= 0.0 {
                return Err(RigError::Gltf(format!(
                    "light '{name}': range {r} must be positive"
                )));
            }
            l.insert("range".into(), json!(r as f32));
        }
    }
    if kind == LightKind::Spot {
        let (inner, outer) = cone(spot_angle.unwrap_or(crate::scene::xml::DEFAULT_SPOT_ANGLE));
        finite(name, "spot angle", &[outer])?;
        l.insert(
            "spot".into(),
            json!({"innerConeAngle": inner as f32, "outerConeAngle": outer as f32}),
        );
    }
    Ok(Value::Object(l))
}

/// A rig light's glTF intensity: candela = its illuminance at the target × distance²
/// (`units::candela_for`), lux for a directional light.
pub fn rig_light_intensity(l: &RigLight) -> f64 {
    match l.kind {
        LightKind::Directional => l.illuminance,
        LightKind::Point | LightKind::Spot => {
            units::candela_for(l.illuminance, (l.position - l.target).length())
        }
    }
}

/// The `KHR_lights_punctual` definition of a rig light.
pub(super) fn rig_light_def(l: &RigLight) -> Result<Value, RigError> {
    finite(&l.name, "illuminance", &[l.illuminance])?;
    finite(&l.name, "range", &[l.range])?;
    // No `range`: the physical level already falls off by inverse square, and viewers
    // disagree on one (Blender ignores it, three.js cuts the light off there). SPICE's
    // Unity range stays in the rig XML and the node's extras.
    light_def(
        &l.name,
        l.kind,
        rig_light_intensity(l),
        l.colour,
        None,
        Some(l.spot_angle),
    )
}

/// The node of a rig light whose definition is `light`: aimed at the target, with the rig's
/// values in `extras` (merged with `more`).
pub(super) fn rig_light_node(
    l: &RigLight,
    light: usize,
    more: Option<(&str, Value)>,
) -> Result<Value, RigError> {
    finite(&l.name, "position", &l.position.to_array())?;
    finite(&l.name, "target", &l.target.to_array())?;
    finite(&l.name, "rotation", &l.rotation.to_array())?;
    let mut extras = json!({
        "tag": "Light", "role": l.role.as_str(),
        "target": l.target.to_array(),
        "unityIntensity": l.intensity, "spotAngle": l.spot_angle, "range": l.range,
        "illuminance": l.illuminance
    });
    if l.size > 0.0 {
        // The emitter's diameter: Blender's add-on makes it a disk area light of this size;
        // `elum render` softens its shadows by it (KHR_lights_punctual has no size).
        extras["areaSize"] = json!(l.size);
    }
    if let Some((k, v)) = more {
        extras[k] = v;
    }
    let (t, r) = trs(l.position, aim(l.position, l.target, l.rotation));
    Ok(json!({
        "name": l.name, "translation": t, "rotation": r,
        "extensions": {"KHR_lights_punctual": {"light": light}},
        "extras": extras
    }))
}

/// The exposure hint written into `asset.extras.exposure`: which exposure shows these
/// physical levels well in each viewer (`docs/rig.md`, "Physical levels").
pub fn exposure_hint() -> Value {
    json!({
        "units": "KHR_lights_punctual: candela (point, spot), lux (directional), real-world levels",
        "keyTargetLux": units::KEY_TARGET_LUX,
        "blender": "exposure 0 (default view transform), importer lighting mode Standard (physical, 683 lm/W)",
        "linearExposure": units::VIEWER_EXPOSURE,
        "exposureEV": units::VIEWER_EXPOSURE.log2(),
        "threejs": {"toneMappingExposure": units::VIEWER_EXPOSURE},
        "khronosSampleViewer": {"exposure": units::VIEWER_EXPOSURE},
        "elumRender": {"exposureEV": 0.0}
    })
}

/// (inner, outer) cone angles in radians of a Unity full spot angle in degrees.
pub fn cone(spot_angle_deg: f64) -> (f64, f64) {
    let outer = (spot_angle_deg.to_radians() * 0.5).clamp(1e-4, std::f64::consts::FRAC_PI_2);
    (outer * SPOT_INNER_FRACTION, outer)
}

fn trs(position: Vec3, rotation: Quat) -> (Vec<f32>, Vec<f32>) {
    let q = rotation.normalized();
    (f32s(&position.to_array()), f32s(&[q.x, q.y, q.z, q.w]))
}

struct Doc {
    b: Builder,
    nodes: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
}

impl Doc {
    fn new() -> Doc {
        Doc {
            b: Builder::new(0, None),
            nodes: Vec::new(),
            meshes: Vec::new(),
            materials: Vec::new(),
            cameras: Vec::new(),
            lights: Vec::new(),
        }
    }

    /// The document root over everything added, with the `scenes` (the first the default)
    /// and the track's `animation`; and the binary buffer.
    fn into_gltf(
        mut self,
        doc: &RigDocument,
        scenes: Vec<Value>,
        animation: Option<Value>,
    ) -> (Value, Vec<u8>) {
        self.b.align();
        let mut used = Vec::new();
        if !self.lights.is_empty() {
            used.push("KHR_lights_punctual");
        }
        if animation.is_some() {
            used.push("KHR_animation_pointer");
        }
        let mut asset_extras = json!({
            "scene": doc.scene, "source": doc.source,
            "exposure": exposure_hint(),
            "spotInnerFraction": SPOT_INNER_FRACTION
        });
        if let Some(f) = doc.scene_light_factor() {
            // The fit's shared factor on the scene's own lights (docs/placement.md, "The
            // fit"), for a file merged into the scene elsewhere (--lights-only).
            asset_extras["sceneLights"] = json!({"factor": f});
        }
        if let Some(fit) = doc.best().and_then(|r| r.fit) {
            asset_extras["fit"] = json!(fit);
        }
        let mut root = json!({
            "asset": {
                "version": "2.0",
                "generator": concat!("elumination ", env!("CARGO_PKG_VERSION")),
                "extras": asset_extras
            },
            "extensionsUsed": used,
            "scene": 0,
            "scenes": scenes,
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.b.accessors,
            "bufferViews": self.b.views,
            "buffers": [{"byteLength": self.b.bin.len()}],
        });
        if let Some(obj) = root.as_object_mut() {
            if !self.lights.is_empty() {
                obj.insert(
                    "extensions".into(),
                    json!({"KHR_lights_punctual": {"lights": self.lights}}),
                );
            }
            if used.is_empty() {
                obj.remove("extensionsUsed");
            }
            // The validator refuses empty arrays and buffers (a lights-only file of a
            // still has no geometry and no animation).
            for key in ["meshes", "materials", "accessors", "bufferViews"] {
                if obj
                    .get(key)
                    .and_then(Value::as_array)
                    .is_some_and(Vec::is_empty)
                {
                    obj.remove(key);
                }
            }
            if self.b.bin.is_empty() {
                obj.remove("buffers");
            }
            if !self.cameras.is_empty() {
                obj.insert("cameras".into(), Value::Array(self.cameras));
            }
            if let Some(animation) = animation {
                obj.insert("animations".into(), json!([animation]));
            }
        }
        (root, self.b.bin)
    }

    fn node(&mut self, v: Value) -> usize {
        self.nodes.push(v);
        self.nodes.len() - 1
    }

    /// Set, cameras and the scene's own lights: the root nodes every glTF scene shares.
    fn set(&mut self, scene: &Scene, set: Set) -> Result<Vec<usize>, RigError> {
        let mut roots = Vec::new();
        if set == Set::Boxes && !scene.bodies.is_empty() {
            roots = self.boxes(scene)?;
        }
        self.cameras_of(scene, &mut roots)?;
        if set == Set::Boxes {
            for l in &scene.lights {
                roots.push(self.scene_light(l)?);
            }
        }
        Ok(roots)
    }

    /// Every body as a unit cube scaled to its dimension.
    fn boxes(&mut self, scene: &Scene) -> Result<Vec<usize>, RigError> {
        let mut roots = Vec::new();
        for body in &scene.bodies {
            let at = body.name.as_str();
            finite(at, "position", &body.position.to_array())?;
            finite(at, "rotation", &body.rotation.to_array())?;
            finite(at, "dimension", &body.dimension.to_array())?;
            let (pos, nrm, idx) = box_mesh(body.dimension);
            let p = self.b.floats(&pos, "VEC3", 3, Some(ARRAY_BUFFER));
            let n = self.b.floats(&nrm, "VEC3", 3, Some(ARRAY_BUFFER));
            let i = self.b.indices(&idx);
            let surface = body.surface.unwrap_or(scene.default_surface);
            let grey = srgb_to_linear_f64((surface.colour / 255.0).clamp(0.0, 1.0)) as f32;
            self.materials.push(json!({
                "name": body.name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [grey, grey, grey, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": (1.0 - surface.smoothness / 100.0).clamp(0.0, 1.0) as f32
                },
                "doubleSided": true
            }));
            self.meshes.push(json!({
                "name": body.name,
                "primitives": [{
                    "attributes": {"POSITION": p, "NORMAL": n},
                    "indices": i,
                    "material": self.materials.len() - 1
                }]
            }));
            let mut extras = Map::new();
            extras.insert("tag".into(), json!(body.kind.tag()));
            // `null`: the scene's default surface (not the material's, on reading back).
            extras.insert(
                "surface".into(),
                body.surface.as_ref().map_or(Value::Null, surface_json),
            );
            if let Some(e) = body.emotion {
                extras.insert("emotion".into(), json!(e));
            }
            let (t, r) = trs(body.position, body.rotation);
            let node = json!({
                "name": body.name, "mesh": self.meshes.len() - 1,
                "translation": t, "rotation": r,
                "extras": extras
            });
            roots.push(self.node(node));
        }
        Ok(roots)
    }

    /// Every camera, the active one first (viewers that take `cameras[0]` show the right
    /// view).
    fn cameras_of(&mut self, scene: &Scene, roots: &mut Vec<usize>) -> Result<(), RigError> {
        let mut cams: Vec<&crate::scene::Camera> = scene.cameras.iter().collect();
        cams.sort_by_key(|c| !c.active);
        for cam in cams {
            finite(&cam.name, "position", &cam.position.to_array())?;
            finite(&cam.name, "rotation", &cam.rotation.to_array())?;
            finite(&cam.name, "field of view", &[cam.yfov])?;
            self.cameras.push(json!({
                "name": cam.name, "type": "perspective",
                "perspective": {"yfov": cam.yfov.to_radians() as f32, "znear": 0.05}
            }));
            let (t, r) = trs(cam.position, cam.rotation);
            let node = json!({
                "name": cam.name, "camera": self.cameras.len() - 1,
                "translation": t, "rotation": r,
                "extras": {"tag": "Camera", "active": cam.active}
            });
            roots.push(self.node(node));
        }
        Ok(())
    }

    fn scene_light(&mut self, l: &SceneLight) -> Result<usize, RigError> {
        finite(&l.name, "position", &l.position.to_array())?;
        finite(&l.name, "rotation", &l.rotation.to_array())?;
        self.lights.push(light_def(
            &l.name,
            l.kind,
            unity_to_gltf_intensity(l.kind, l.intensity),
            l.colour,
            l.range,
            l.spot_angle,
        )?);
        Ok(self.light_node(&l.name, l.position, l.rotation, json!({"tag": "Light"})))
    }

    /// A node for the light just pushed onto `self.lights`.
    fn light_node(&mut self, name: &str, position: Vec3, rotation: Quat, extras: Value) -> usize {
        let (t, r) = trs(position, rotation);
        let light = self.lights.len() - 1;
        self.node(json!({
            "name": name, "translation": t, "rotation": r,
            "extensions": {"KHR_lights_punctual": {"light": light}},
            "extras": extras
        }))
    }

    fn rig_light(&mut self, l: &RigLight) -> Result<usize, RigError> {
        self.lights.push(rig_light_def(l)?);
        let node = rig_light_node(l, self.lights.len() - 1, None)?;
        Ok(self.node(node))
    }

    fn rig_group(&mut self, name: &str, rig: &Rig) -> Result<(usize, Vec<usize>), RigError> {
        let lights = rig
            .lights
            .iter()
            .map(|l| self.rig_light(l))
            .collect::<Result<Vec<_>, _>>()?;
        // glTF forbids an empty `children` array (a rig of no lights: the scene alone).
        let group = if lights.is_empty() {
            self.node(json!({ "name": name }))
        } else {
            self.node(json!({"name": name, "children": lights}))
        };
        Ok((group, lights))
    }
}

fn storyboard_extras(scene: &Scene) -> Map<String, Value> {
    let mut m = Map::new();
    for (k, v) in scene.storyboard.named_values() {
        if let Some(v) = v {
            m.insert(k.into(), json!(v));
        }
    }
    m.insert(
        "defaultSurface".into(),
        surface_json(&scene.default_surface),
    );
    if let Some(cam) = scene.active_camera() {
        m.insert("activeCamera".into(), json!(cam.name));
    }
    m
}

fn setup_json(rig: &Rig) -> Value {
    match rig.setup {
        crate::protocol::Setup::ThreePoint { key_fill_ratio } => {
            json!({"setup": "ThreePoint", "keyFillRatio": key_fill_ratio})
        }
        crate::protocol::Setup::CrossKeys => json!({"setup": "CrossKeys"}),
    }
}

/// Sample times and the key each sample shows, with cut holds inserted.
pub(super) fn track_samples(keys: &[(f64, Rig)], cuts: &[f64]) -> Vec<(f32, usize)> {
    let mut out: Vec<(f32, usize)> = Vec::new();
    let push = |out: &mut Vec<(f32, usize)>, t: f64, k: usize| {
        let t = t as f32;
        if out.last().is_none_or(|(last, _)| t > *last) {
            out.push((t, k));
        }
    };
    for (k, (t, _)) in keys.iter().enumerate() {
        if k > 0 {
            let prev = keys[k - 1].0;
            if let Some(&c) = cuts.iter().find(|&&c| c > prev && c <= *t) {
                if c - CUT_HOLD > prev {
                    push(&mut out, c - CUT_HOLD, k - 1);
                }
                if c < *t {
                    push(&mut out, c, k);
                }
            }
        }
        push(&mut out, *t, k);
    }
    out
}

/// What of the scene goes into a written glTF besides the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Set {
    /// The bodies as boxes, the cameras and the scene's own lights.
    Boxes,
    /// Only the cameras (`--lights-only`: the rig's lights and the cameras, to merge into
    /// another file).
    CamerasOnly,
}

/// The glTF container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// `.gltf` JSON, buffers embedded as `data:` URIs.
    Gltf,
    /// Binary `.glb`.
    Glb,
}

/// A rig document as a new glTF file: the set as `set` says, the rig, in `container`.
pub fn write(
    scene: &Scene,
    doc: &RigDocument,
    set: Set,
    container: Container,
) -> Result<Vec<u8>, RigError> {
    let (mut root, bin) = build_with(scene, doc, set)?;
    let bin = (!bin.is_empty()).then_some(bin);
    match container {
        Container::Glb => glb(&root, bin),
        Container::Gltf => {
            if let Some(bin) = bin {
                root["buffers"] = json!([{
                    "byteLength": bin.len(),
                    "uri": format!("data:application/octet-stream;base64,{}", base64(&bin))
                }]);
            }
            serde_json::to_vec_pretty(&root).map_err(|e| RigError::Gltf(e.to_string()))
        }
    }
}

/// The glTF JSON and binary buffer of a rig document: the set (shared root nodes), then one
/// glTF scene per alternative or one animated scene for a track, then the document root.
fn build_with(scene: &Scene, doc: &RigDocument, set: Set) -> Result<(Value, Vec<u8>), RigError> {
    let mut d = Doc::new();
    let roots = d.set(scene, set)?;
    let base_extras = storyboard_extras(scene);
    let (scenes, animation) = match &doc.content {
        RigContent::Alternatives(rigs) => (
            alternative_scenes(&mut d, scene, &roots, &base_extras, rigs)?,
            None,
        ),
        RigContent::Track(track) => {
            let (scene, animation) = track_scene(&mut d, scene, &roots, &base_extras, track)?;
            (vec![scene], Some(animation))
        }
    };
    Ok(d.into_gltf(doc, scenes, animation))
}

/// One glTF scene per alternative, the best first (`alternative_N` groups over the shared
/// roots); a scene of the set alone when there is none.
fn alternative_scenes(
    d: &mut Doc,
    scene: &Scene,
    roots: &[usize],
    base_extras: &Map<String, Value>,
    rigs: &[Rig],
) -> Result<Vec<Value>, RigError> {
    let mut scenes = Vec::new();
    if rigs.is_empty() {
        let mut extras = base_extras.clone();
        extras.insert("rank".into(), json!(0));
        scenes.push(json!({"name": scene.name, "nodes": roots, "extras": extras}));
    }
    for (i, rig) in rigs.iter().enumerate() {
        let name = format!("alternative_{}", i + 1);
        let (group, _) = d.rig_group(&name, rig)?;
        let mut nodes = roots.to_vec();
        nodes.push(group);
        let mut extras = base_extras.clone();
        extras.insert("rank".into(), json!(i + 1));
        extras.insert("score".into(), json!(rig.score));
        if let Value::Object(s) = setup_json(rig) {
            extras.extend(s);
        }
        let label = if i == 0 {
            format!("{} ({name}, best)", scene.name)
        } else {
            format!("{} ({name})", scene.name)
        };
        scenes.push(json!({"name": label, "nodes": nodes, "extras": extras}));
    }
    Ok(scenes)
}

/// Refuses a track whose keys do not all have the first key's lights (same names and types,
/// same order), whose key times are not finite, or do not increase. Returns the first key.
pub(super) fn check_track(track: &super::RigTrack) -> Result<&Rig, RigError> {
    let Some((_, first)) = track.keys.first() else {
        return Err(RigError::Empty);
    };
    for (t, rig) in &track.keys {
        finite("track", "key time", &[*t])?;
        let same = rig.lights.len() == first.lights.len()
            && rig
                .lights
                .iter()
                .zip(&first.lights)
                .all(|(a, b)| a.name == b.name && a.kind == b.kind);
        if !same {
            return Err(RigError::Track(format!(
                "the key at {t} s does not have the first key's lights (same names and types)"
            )));
        }
    }
    if track.keys.windows(2).any(|w| w[1].0 <= w[0].0) {
        return Err(RigError::Track("key times must increase".into()));
    }
    Ok(first)
}

/// The scene of a track (its first key's lights in a `rig` group) and its `light_track`
/// animation: translation and rotation channels on each light node, `KHR_animation_pointer`
/// channels for intensity, colour and (spots) the cone angles.
fn track_scene(
    d: &mut Doc,
    scene: &Scene,
    roots: &[usize],
    base_extras: &Map<String, Value>,
    track: &super::RigTrack,
) -> Result<(Value, Value), RigError> {
    let first = check_track(track)?;
    let first_light = d.lights.len();
    let (group, light_nodes) = d.rig_group("rig", first)?;
    let mut nodes = roots.to_vec();
    nodes.push(group);
    let mut extras = base_extras.clone();
    extras.insert("cuts".into(), json!(track.cuts));
    let gltf_scene = json!({"name": scene.name, "nodes": nodes, "extras": extras});
    let animation = track_animation(&mut d.b, track, &light_nodes, first_light)?;
    Ok((gltf_scene, animation.into_json("light_track")))
}

/// The animation of a track whose first key's lights are on `light_nodes`, their
/// definitions from `first_light` on: accessors go to `b`.
pub(super) fn track_animation(
    b: &mut Builder,
    track: &super::RigTrack,
    light_nodes: &[usize],
    first_light: usize,
) -> Result<Animation, RigError> {
    let first = check_track(track)?;
    let samples = track_samples(&track.keys, &track.cuts);
    let times: Vec<f32> = samples.iter().map(|(t, _)| *t).collect();
    let mut animation = Animation::new(b.floats(&times, "SCALAR", 1, None));
    for (j, &node) in light_nodes.iter().enumerate() {
        let curves = LightCurves::sample(track, &samples, j)?;
        let spot = first.lights.get(j).map(|l| l.kind) == Some(LightKind::Spot);
        animation.add_light(b, node, first_light + j, curves, spot);
    }
    Ok(animation)
}

/// The values of one light at every sample time of a track, as glTF stores them.
struct LightCurves {
    translation: Vec<f32>,
    rotation: Vec<f32>,
    intensity: Vec<f32>,
    colour: Vec<f32>,
    outer: Vec<f32>,
    inner: Vec<f32>,
}

impl LightCurves {
    /// Light `j` of the key each sample shows. Successive rotations are kept in the same
    /// hemisphere of quaternions, so that linear interpolation takes the short way.
    fn sample(
        track: &super::RigTrack,
        samples: &[(f32, usize)],
        j: usize,
    ) -> Result<LightCurves, RigError> {
        let mut c = LightCurves {
            translation: Vec::new(),
            rotation: Vec::new(),
            intensity: Vec::new(),
            colour: Vec::new(),
            outer: Vec::new(),
            inner: Vec::new(),
        };
        let mut prev_q: Option<Quat> = None;
        for &(_, k) in samples {
            let Some(l) = track.keys.get(k).and_then(|(_, r)| r.lights.get(j)) else {
                return Err(RigError::Track("key without this light".into()));
            };
            finite(&l.name, "position", &l.position.to_array())?;
            finite(&l.name, "illuminance", &[l.illuminance])?;
            finite(&l.name, "colour", &l.colour)?;
            finite(&l.name, "spot angle", &[l.spot_angle])?;
            c.translation.extend(f32s(&l.position.to_array()));
            let mut q = aim(l.position, l.target, l.rotation);
            if let Some(p) = prev_q {
                if p.x * q.x + p.y * q.y + p.z * q.z + p.w * q.w < 0.0 {
                    q = Quat {
                        x: -q.x,
                        y: -q.y,
                        z: -q.z,
                        w: -q.w,
                    };
                }
            }
            prev_q = Some(q);
            c.rotation.extend(f32s(&q.to_array()));
            c.intensity.push(rig_light_intensity(l) as f32);
            c.colour.extend(f32s(&l.colour));
            let (i, o) = cone(l.spot_angle);
            c.inner.push(i as f32);
            c.outer.push(o as f32);
        }
        Ok(c)
    }
}

/// A glTF animation under construction: LINEAR samplers sharing one time accessor.
pub(super) struct Animation {
    input: usize,
    samplers: Vec<Value>,
    channels: Vec<Value>,
}

impl Animation {
    fn new(input: usize) -> Animation {
        Animation {
            input,
            samplers: Vec::new(),
            channels: Vec::new(),
        }
    }

    /// A sampler over `data` (`ty`, `comps` floats per sample) and its channel to `target`.
    fn add(&mut self, b: &mut Builder, data: &[f32], ty: &str, comps: usize, target: Value) {
        let output = b.floats(data, ty, comps, None);
        self.samplers
            .push(json!({"input": self.input, "output": output, "interpolation": "LINEAR"}));
        self.channels
            .push(json!({"sampler": self.samplers.len() - 1, "target": target}));
    }

    /// The channels of one light: its node's translation and rotation, and through
    /// `KHR_animation_pointer` the light's intensity, colour and, for a spot, cone angles.
    fn add_light(
        &mut self,
        b: &mut Builder,
        node: usize,
        light: usize,
        c: LightCurves,
        spot: bool,
    ) {
        self.add(
            b,
            &c.translation,
            "VEC3",
            3,
            json!({"node": node, "path": "translation"}),
        );
        self.add(
            b,
            &c.rotation,
            "VEC4",
            4,
            json!({"node": node, "path": "rotation"}),
        );
        let pointer = |p: String| json!({"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": p}}});
        let base = format!("/extensions/KHR_lights_punctual/lights/{light}");
        self.add(
            b,
            &c.intensity,
            "SCALAR",
            1,
            pointer(format!("{base}/intensity")),
        );
        self.add(b, &c.colour, "VEC3", 3, pointer(format!("{base}/color")));
        if spot {
            self.add(
                b,
                &c.outer,
                "SCALAR",
                1,
                pointer(format!("{base}/spot/outerConeAngle")),
            );
            self.add(
                b,
                &c.inner,
                "SCALAR",
                1,
                pointer(format!("{base}/spot/innerConeAngle")),
            );
        }
    }

    pub(super) fn into_json(self, name: &str) -> Value {
        json!({"name": name, "samplers": self.samplers, "channels": self.channels})
    }
}

pub(crate) fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (i, shift) in [18u32, 12, 6, 0].into_iter().enumerate() {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[((n >> shift) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The rig as `.gltf` JSON with its buffer embedded as a `data:` URI.
pub fn write_gltf(scene: &Scene, doc: &RigDocument) -> Result<String, RigError> {
    let bytes = write(scene, doc, Set::Boxes, Container::Gltf)?;
    String::from_utf8(bytes).map_err(|e| RigError::Gltf(e.to_string()))
}

/// The rig as a binary `.glb` (JSON chunk and BIN chunk).
pub fn write_glb(scene: &Scene, doc: &RigDocument) -> Result<Vec<u8>, RigError> {
    write(scene, doc, Set::Boxes, Container::Glb)
}

/// A GLB of a JSON root and its binary chunk (buffer 0 without a `uri`), if any.
pub(crate) fn glb(root: &Value, bin: Option<Vec<u8>>) -> Result<Vec<u8>, RigError> {
    let mut json = serde_json::to_vec(root).map_err(|e| RigError::Gltf(e.to_string()))?;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin;
    if let Some(bin) = bin.as_mut() {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
    }
    let total = 12 + 8 + json.len() + bin.as_ref().map_or(0, |b| 8 + b.len());
    let len32 = |n: usize| {
        u32::try_from(n).map_err(|_| RigError::Gltf("the GLB would exceed 4 GiB".into()))
    };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&len32(total)?.to_le_bytes());
    out.extend_from_slice(&len32(json.len())?.to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if let Some(bin) = bin {
        out.extend_from_slice(&len32(bin.len())?.to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

/// Only the scene (set, cameras, scene lights, storyboard extras), as `.gltf` JSON: how
/// `fixtures/scenes/studio.gltf` is made from `studio.xml`.
pub fn scene_to_gltf(scene: &Scene, source: &str) -> Result<String, RigError> {
    write_gltf(
        scene,
        &RigDocument {
            scene: scene.name.clone(),
            source: source.to_string(),
            content: RigContent::Alternatives(Vec::new()),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), enc);
        }
    }

    #[test]
    fn cube_faces_point_outwards() {
        let (pos, nrm, idx) = unit_cube();
        for tri in idx.chunks(3) {
            let v = |i: u16| {
                let i = usize::from(i) * 3;
                Vec3::new(pos[i].into(), pos[i + 1].into(), pos[i + 2].into())
            };
            let (a, b, c) = (v(tri[0]), v(tri[1]), v(tri[2]));
            let n = (b - a).cross(c - a);
            let i = usize::from(tri[0]) * 3;
            let expect = Vec3::new(nrm[i].into(), nrm[i + 1].into(), nrm[i + 2].into());
            assert!(n.dot(expect) > 0.0);
            assert!(((a + b + c) / 3.0).dot(expect) > 0.0);
        }
    }

    #[test]
    fn box_meshes_are_baked_and_planes_are_one_quad() {
        let (p, n, i) = box_mesh(Vec3::new(2.0, 3.0, 4.0));
        assert_eq!((p.len(), n.len(), i.len()), (72, 72, 36));
        let max = |k: usize| p.iter().skip(k).step_by(3).fold(f32::MIN, |a, &b| a.max(b));
        assert_eq!((max(0), max(1), max(2)), (1.0, 1.5, 2.0));
        // A floor: zero height, one upward quad.
        let (p, n, i) = box_mesh(Vec3::new(4.0, 0.0, 4.0));
        assert_eq!((p.len(), i.len()), (12, 6));
        assert!(n.chunks(3).all(|v| v == [0.0, 1.0, 0.0]));
        assert!(p.iter().skip(1).step_by(3).all(|&y| y == 0.0));
        assert!(i.iter().all(|&k| k < 4));
        // A wall facing Z.
        let (_, n, _) = box_mesh(Vec3::new(4.0, 3.0, 0.0));
        assert!(n.chunks(3).all(|v| v == [0.0, 0.0, 1.0]));
        // A line keeps the degenerate box.
        assert_eq!(box_mesh(Vec3::new(0.0, 0.0, 1.0)).2.len(), 36);
    }

    #[test]
    fn cone_angles() {
        let (i, o) = cone(60.0);
        assert!((o - 30f64.to_radians()).abs() < 1e-12);
        assert!((i - 0.75 * o).abs() < 1e-12);
        assert_eq!(cone(270.0).1, std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn cut_holds_the_outgoing_state() {
        let rig = Rig {
            setup: crate::protocol::Setup::CrossKeys,
            lights: Vec::new(),
            score: 0.0,
            fit: None,
        };
        let keys: Vec<(f64, Rig)> = [0.0, 1.0, 2.0, 3.0]
            .into_iter()
            .map(|t| (t, rig.clone()))
            .collect();
        // A cut between keys 1 and 2, and one exactly at key 3.
        let s = track_samples(&keys, &[1.5, 3.0]);
        let expect: Vec<(f32, usize)> = vec![
            (0.0, 0),
            (1.0, 1),
            ((1.5 - CUT_HOLD) as f32, 1),
            (1.5, 2),
            (2.0, 2),
            ((3.0 - CUT_HOLD) as f32, 2),
            (3.0, 3),
        ];
        assert_eq!(s, expect);
    }
}
