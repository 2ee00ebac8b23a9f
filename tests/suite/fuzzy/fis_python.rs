//! Independent check of the `.fis` export: a separate brute-force Mamdani evaluator in
//! Python (tests/suite/support/fis_eval.py, MATLAB semantics, sampled centroid; standard
//! library only) reads the exported file and must agree with the engine. Without python3
//! the tests fail, saying what to install (`support::external`).

use elumination::fuzzy::{fis, System};
use elumination::spice::{bounce, decision};
use std::io::Write;
use std::process::{Command, Stdio};

use crate::support::{external, root};

fn check(s: &System, points: &[Vec<f64>]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("system.fis");
    std::fs::write(&path, fis::write(s)).unwrap();
    let mut child = external::spawn(
        Command::new("python3")
            .arg(root().join("tests/suite/support/fis_eval.py"))
            .arg(&path)
            .arg("20000")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let mut input = String::new();
    for p in points {
        let line: Vec<String> = p.iter().map(|x| x.to_string()).collect();
        input.push_str(&line.join(" "));
        input.push('\n');
    }
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "fis_eval.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), points.len());
    for (p, line) in points.iter().zip(lines) {
        let theirs: Vec<f64> = serde_json::from_str(line).unwrap();
        let ours = s.evaluate(p).unwrap().outputs;
        for ((a, b), v) in ours.iter().zip(&theirs).zip(s.outputs()) {
            let width = v.range.1 - v.range.0;
            // 20,000 midpoint samples: error well below 1e-4 of the range.
            assert!(
                (a - b).abs() < 1e-4 * width,
                "{p:?}: engine {a}, python {b}"
            );
        }
    }
}

#[test]
fn exported_bounce_fis_evaluates_the_same_in_an_independent_reader() {
    let pts: Vec<Vec<f64>> = [
        [82.473, 65.0, 60.0],
        [0.0, 0.0, 0.0],
        [255.0, 100.0, 100.0],
        [200.0, 13.0, 88.0],
        [300.0, -5.0, 50.0],
    ]
    .iter()
    .map(|p| p.to_vec())
    .collect();
    check(bounce::system(), &pts);
}

#[test]
fn exported_decision_fis_evaluates_the_same_in_an_independent_reader() {
    let pts: Vec<Vec<f64>> = [
        [50.0, 40.0, 30.0, 45.0, 75.0],
        [55.0, 40.0, 30.0, 45.0, 65.0],
        [0.0, 25.0, 0.0, 33.0, 0.0],
        [100.0, 100.0, 100.0, 100.0, 100.0],
        [12.0, 87.0, 61.0, 5.0, 39.0],
    ]
    .iter()
    .map(|p| p.to_vec())
    .collect();
    check(decision::system(), &pts);
}
