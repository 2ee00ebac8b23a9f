//! `elum fis export` and `elum fis eval`, run as a user would.

use crate::support::elum;
use elumination::fuzzy::fcl;
use elumination::spice::{bounce, decision};
use predicates::prelude::*;
use serde_json::Value;

/// `-i NAME=VALUE` arguments for the paper's scene 2 (char_rabbit) with the given current
/// intensity.
fn scene_2(current_intensity: f64) -> Vec<String> {
    [
        ("situation", 50.0),
        ("point_of_view", 40.0),
        ("current_intensity", current_intensity),
        ("camera_distance", 45.0),
        ("emotion", 75.0),
    ]
    .iter()
    .flat_map(|(n, x)| ["-i".to_string(), format!("{n}={x}")])
    .collect()
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).unwrap()
}

#[test]
fn export_fcl_to_stdout_and_file_reads_back_as_the_same_system() {
    let out = elum()
        .args(["fis", "export", "--system", "bounce", "--format", "fcl"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(&fcl::parse(&text).unwrap(), bounce::system());

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("decision.fcl");
    elum()
        .args(["fis", "export", "--system", "decision", "-o"])
        .arg(&path)
        .assert()
        .success()
        .stdout("");
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(&fcl::parse(&text).unwrap(), decision::system());
}

#[test]
fn export_fis() {
    elum()
        .args(["fis", "export", "--system", "decision", "--format", "fis"])
        .assert()
        .success()
        .stdout(predicate::str::contains("NumRules=4375"))
        .stdout(predicate::str::contains("DefuzzMethod='centroid'"))
        .stdout(predicate::str::contains(
            "[Output2]\nName='spot_angle'\nRange=[0 180]",
        ));
}

#[test]
fn eval_prints_outputs_as_json() {
    let out = elum()
        .args(["fis", "eval", "--system", "bounce"])
        .args([
            "--input",
            "colour=82.473",
            "--input",
            "gloss=65",
            "--input",
            "smoothness=60",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out.stdout);
    let expected = bounce::evaluate(82.473, 65.0, 60.0).unwrap();
    assert_eq!(v["system"], "bounce");
    // serde_json's default float parser may be one ulp off: compare closely, not exactly.
    assert!((v["outputs"]["bounce"].as_f64().unwrap() - expected.outputs[0]).abs() < 1e-9);
    assert_eq!(v["fired_rules"], expected.fired_rules);
    assert_eq!(v["clamped"], Value::Array(vec![]));
    assert!(v.get("rules").is_none());
}

#[test]
fn eval_explain_lists_fired_rules_and_clamping() {
    let out = elum()
        .args(["fis", "eval", "--system", "decision", "--explain"])
        .args(scene_2(130.0))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v = json(&out.stdout);
    let rules = v["rules"].as_array().unwrap();
    assert_eq!(rules.len() as u64, v["fired_rules"].as_u64().unwrap());
    assert!(!rules.is_empty() && rules.len() <= 32);
    let strengths: Vec<f64> = rules
        .iter()
        .map(|r| r["strength"].as_f64().unwrap())
        .collect();
    assert!(strengths.windows(2).all(|w| w[0] >= w[1]));
    assert!(rules[0]["rule"]
        .as_str()
        .unwrap()
        .starts_with("if situation is "));
    assert_eq!(v["clamped"][0]["input"], "current_intensity");
    assert_eq!(v["clamped"][0]["given"], 130.0);
    assert_eq!(v["clamped"][0]["used"], 100.0);
    assert_eq!(v["inputs"]["current_intensity"], 100.0);
    assert!(v["activations"]["spot_angle"]["very_wide"].is_number());
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("clamped to 100"), "{stderr}");
}

#[test]
fn eval_with_a_user_fcl_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gap.fcl");
    std::fs::write(
        &path,
        "FUNCTION_BLOCK gap
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x RANGE := (0 .. 10); TERM low := (0, 1) (3, 0); END_FUZZIFY
DEFUZZIFY y TERM a := (0, 0) (5, 1) (10, 0); METHOD : COG; DEFAULT := 2.5; END_DEFUZZIFY
RULEBLOCK r RULE 1 : IF x IS low THEN y IS a; END_RULEBLOCK
END_FUNCTION_BLOCK
",
    )
    .unwrap();
    let out = elum()
        .args(["fis", "eval", "--fcl"])
        .arg(&path)
        .args(["--input", "x=6"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v = json(&out.stdout);
    assert_eq!(v["outputs"]["y"], 2.5);
    assert_eq!(v["fired_rules"], 0);
    assert!(v["warnings"][0].as_str().unwrap().contains("no rule fired"));
}

#[test]
fn bad_fcl_gives_one_line_with_file_and_line_number() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.fcl");
    let text = fcl::write(bounce::system()).replace(
        "RULE 7 : if colour is very_dark and gloss is dull",
        "RULE 7 : if colour is very_dark and gloss is dusty",
    );
    let line = text.lines().position(|l| l.contains("dusty")).unwrap() + 1;
    std::fs::write(&path, text).unwrap();
    let out = elum()
        .args(["fis", "eval", "--fcl"])
        .arg(&path)
        .args(["-i", "colour=1", "-i", "gloss=1", "-i", "smoothness=1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        stderr,
        format!(
            "elum: {}: line {line}: rule 7: unknown term 'dusty' for variable 'gloss'\n",
            path.display()
        )
    );
    assert!(out.stdout.is_empty());
    elum()
        .args(["fis", "export", "--fcl"])
        .arg(&path)
        .assert()
        .failure()
        .stderr(predicate::str::contains(format!("line {line}: ")));
}

#[test]
fn bad_inputs_fail_cleanly() {
    let base = ["fis", "eval", "--system", "bounce"];
    // Unknown input, with the list of valid ones.
    elum()
        .args(base)
        .args(["-i", "colour=1", "-i", "gloss=1", "-i", "roughness=1"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "unknown input variable 'roughness'",
        ))
        .stderr(predicate::str::contains("colour, gloss, smoothness"));
    // Missing input.
    elum()
        .args(base)
        .args(["-i", "colour=1", "-i", "gloss=1"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("input 'smoothness' not given"));
    // Not a number, not NAME=VALUE, NaN.
    elum()
        .args(base)
        .args(["-i", "colour=bright"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("'bright' is not a number"));
    elum()
        .args(base)
        .args(["-i", "colour"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("is not NAME=VALUE"));
    elum()
        .args(base)
        .args(["-i", "colour=NaN", "-i", "gloss=1", "-i", "smoothness=1"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("not a finite number"));
    // Missing file.
    elum()
        .args(["fis", "export", "--fcl", "/nonexistent/x.fcl"])
        .assert()
        .failure()
        .stderr(predicate::str::starts_with("elum: /nonexistent/x.fcl: "));
    // No system at all.
    elum().args(["fis", "export"]).assert().failure();
}

#[test]
fn help_explains_every_flag() {
    let out = elum().args(["fis", "eval", "--help"]).output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    for flag in [
        "--system",
        "--fcl",
        "--input",
        "--explain",
        "bounce",
        "decision",
    ] {
        assert!(help.contains(flag), "eval --help lacks {flag}");
    }
    let out = elum().args(["fis", "export", "--help"]).output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    for flag in ["--system", "--fcl", "--format", "--output", "fis", "fcl"] {
        assert!(help.contains(flag), "export --help lacks {flag}");
    }
}

#[test]
fn fis_files_convert_back_to_fcl_and_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let fis_path = dir.path().join("decision.fis");
    elum()
        .args([
            "fis", "export", "--system", "decision", "--format", "fis", "-o",
        ])
        .arg(&fis_path)
        .assert()
        .success();
    let out = elum()
        .args(["fis", "export", "--fis"])
        .arg(&fis_path)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(
        &fcl::parse(std::str::from_utf8(&out.stdout).unwrap()).unwrap(),
        decision::system()
    );
    let out = elum()
        .args(["fis", "eval", "--fis"])
        .arg(&fis_path)
        .args(scene_2(30.0))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v = json(&out.stdout);
    let expected = decision::evaluate(50.0, 40.0, 30.0, 45.0, 75.0).unwrap();
    // serde_json's default float parser may be one ulp off: compare closely, not exactly.
    assert!((v["outputs"]["spot_angle"].as_f64().unwrap() - expected.outputs[1]).abs() < 1e-9);
    std::fs::write(&fis_path, "[System]\nType='sugeno'\n").unwrap();
    let out = elum()
        .args(["fis", "export", "--fis"])
        .arg(&fis_path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert_eq!(
        String::from_utf8(out.stderr).unwrap(),
        format!(
            "elum: {}: line 2: Type='sugeno' is not supported; this engine implements Type='mamdani'\n",
            fis_path.display()
        )
    );
}
