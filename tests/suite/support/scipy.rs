//! scipy's Mann-Whitney U and Wilcoxon of each case (`scripts/scipy_study_check.py`), run by
//! python3. Depends on serde_json and std alone, so that the library's unit tests include
//! this file too (`src/study/scipy_check.rs`) and both crates share one runner.

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

/// Each case's results as the script prints them, in order.
pub fn scipy(cases: &[Value]) -> Vec<Value> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/scipy_study_check.py");
    let mut child = Command::new("python3")
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 is needed for the scipy check: run ./scripts/setup.sh");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(Value::Array(cases.to_vec()).to_string().as_bytes())
        .expect("write cases");
    let out = child.wait_with_output().expect("python3 ran");
    assert!(
        out.status.success(),
        "the scipy check failed (install numpy and scipy: ./scripts/setup.sh): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice::<Vec<Value>>(&out.stdout).expect("JSON from scipy")
}
