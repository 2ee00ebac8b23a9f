//! Helpers shared by the scene and rig format tests: the Khronos validator runner.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Run the Khronos validator through scripts/validate-gltf.mjs; fail with its messages.
pub fn khronos_validate(file: &Path) -> Value {
    let module = root().join("node_modules/gltf-validator");
    assert!(
        module.exists(),
        "node_modules/gltf-validator is missing: run `npm ci` in {} (needs Node.js)",
        root().display()
    );
    let out = Command::new("node")
        .arg(root().join("scripts/validate-gltf.mjs"))
        .arg(file)
        .output()
        .expect("cannot run `node`: install Node.js to run the glTF validator tests");
    let report: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "validator printed no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let issues = &report["issues"];
    let errors: Vec<&Value> = issues["messages"]
        .as_array()
        .map(|m| m.iter().filter(|m| m["severity"] == 0).collect())
        .unwrap_or_default();
    assert!(
        out.status.success() && issues["numErrors"] == 0,
        "Khronos validator found errors in {}: {errors:#?}",
        file.display()
    );
    // Warnings are not tolerated either: they are what viewers trip on.
    assert_eq!(
        issues["numWarnings"],
        0,
        "validator warnings in {}: {:#?}",
        file.display(),
        issues["messages"]
    );
    report
}
