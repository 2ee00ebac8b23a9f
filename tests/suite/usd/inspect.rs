//! What the USD tests share: Pixar's USD library (the `usd-core` package, installed by
//! `scripts/setup.sh`) run on a file by `inspect_usd.py`, and the glTF rig of the same run
//! read back for comparison.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

use crate::support::external::output;
use crate::support::root;

/// usd-core's report on `file` (validators, stage metadata, meshes, cameras, lights).
/// Fails when python3 or usd-core is missing.
pub fn inspect(file: &Path) -> Value {
    let script = root().join("tests/suite/usd/inspect_usd.py");
    let out = output(Command::new("python3").arg(&script).arg(file));
    assert!(
        out.status.success(),
        "usd-core could not inspect {} (install it: scripts/setup.sh, `pip install usd-core==26.11`): {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).expect("JSON from inspect_usd.py");
    assert_eq!(
        report["opened"],
        true,
        "usd-core could not open {}",
        file.display()
    );
    report
}

/// The validators' findings of type Error.
pub fn validation_errors(report: &Value) -> Vec<Value> {
    report["validation"]["findings"]
        .as_array()
        .expect("findings")
        .iter()
        .filter(|f| f["type"] == "Error")
        .cloned()
        .collect()
}

/// Asserts usd-core's validators (all of them) find no error.
pub fn assert_valid(report: &Value, what: &str) {
    assert!(
        report["validation"]["validators"].as_u64().unwrap_or(0) >= 20,
        "{what}: too few validators ran: {}",
        report["validation"]
    );
    let errors = validation_errors(report);
    assert!(
        errors.is_empty(),
        "{what}: UsdValidation errors: {errors:#?}"
    );
}

/// 4x4 column-major matrix product.
fn mul(a: &[f64; 16], b: &[f64; 16]) -> [f64; 16] {
    let mut m = [0.0; 16];
    for c in 0..4 {
        for r in 0..4 {
            m[c * 4 + r] = (0..4).map(|k| a[k * 4 + r] * b[c * 4 + k]).sum();
        }
    }
    m
}

/// A glTF light of the rig, as the glTF of the same run has it.
#[derive(Debug, Clone)]
pub struct GltfLight {
    pub name: String,
    pub kind: &'static str,
    pub position: [f64; 3],
    pub forward: [f64; 3],
    pub intensity: f64,
    pub colour: [f64; 3],
    pub outer_cone: Option<f64>,
}

/// What the test compares in a glTF: its rig's lights (under `elumination_rig`), the
/// number of triangle primitives and of cameras.
pub struct GltfFacts {
    pub rig: Vec<GltfLight>,
    pub primitives: usize,
    pub cameras: usize,
    /// Each camera's world position and vertical field of view (radians).
    pub camera_views: Vec<([f64; 3], f64)>,
    pub mesh_names: Vec<String>,
}

pub fn gltf_facts(file: &Path) -> GltfFacts {
    let (doc, _, _) = gltf::import(file).expect("the glTF of the same run reads");
    let scene = doc.default_scene().expect("a default scene");
    let mut facts = GltfFacts {
        rig: Vec::new(),
        primitives: 0,
        cameras: 0,
        camera_views: Vec::new(),
        mesh_names: Vec::new(),
    };
    let identity = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let mut stack: Vec<(gltf::Node, [f64; 16], bool)> =
        scene.nodes().map(|n| (n, identity, false)).collect();
    while let Some((node, parent, in_rig)) = stack.pop() {
        let m = node.transform().matrix();
        let local: [f64; 16] = std::array::from_fn(|i| f64::from(m[i / 4][i % 4]));
        let world = mul(&parent, &local);
        let rig = in_rig || node.name() == Some("elumination_rig");
        if let Some(mesh) = node.mesh() {
            facts.primitives += mesh
                .primitives()
                .filter(|p| p.mode() == gltf::mesh::Mode::Triangles)
                .count();
            facts.mesh_names.push(mesh.name().unwrap_or("").to_string());
        }
        if let Some(cam) = node.camera() {
            facts.cameras += 1;
            if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                facts
                    .camera_views
                    .push(([world[12], world[13], world[14]], f64::from(p.yfov())));
            }
        }
        if let (Some(light), true) = (node.light(), rig) {
            let (kind, outer) = match light.kind() {
                gltf::khr_lights_punctual::Kind::Directional => ("directional", None),
                gltf::khr_lights_punctual::Kind::Point => ("point", None),
                gltf::khr_lights_punctual::Kind::Spot {
                    outer_cone_angle, ..
                } => ("spot", Some(f64::from(outer_cone_angle))),
            };
            let f = [-world[8], -world[9], -world[10]];
            let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            facts.rig.push(GltfLight {
                name: node.name().unwrap_or("").to_string(),
                kind,
                position: [world[12], world[13], world[14]],
                forward: f.map(|c| c / n),
                intensity: f64::from(light.intensity()),
                colour: light.color().map(f64::from),
                outer_cone: outer,
            });
        }
        for c in node.children() {
            stack.push((c, world, rig));
        }
    }
    facts
}

pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

pub fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}
