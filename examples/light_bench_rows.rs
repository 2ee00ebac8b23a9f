//! Prints the light benchmark's frames one per row: the truth beside what is read.
//! `cargo run --release --example light_bench_rows [-- --masks]`
use elumination::analysis::{self, Params, SubjectSpec};
use std::path::Path;

fn main() {
    let masks = std::env::args().any(|a| a == "--masks");
    let dir = Path::new("fixtures/bench/light");
    let text = std::fs::read_to_string(dir.join("truth.json")).expect("truth.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    println!("file phi alpha ratio hard | tilt off ratio hardness conf | dtilt doff");
    for f in v.as_array().expect("list") {
        let file = f["file"].as_str().unwrap_or_default();
        let decoded = analysis::decode_file(&dir.join(file), &Default::default()).expect("decode");
        let subject = if masks {
            elumination::read_subject_mask(&dir.join(f["mask"].as_str().unwrap_or_default()))
                .expect("mask")
        } else {
            SubjectSpec::Auto
        };
        let params = Params {
            subject,
            ..Params::default()
        };
        let report = analysis::analyse(&decoded, file, &params).expect("analyse");
        let Some(l) = report.analysis.light else {
            continue;
        };
        let phi = f["phi_deg"].as_f64().unwrap_or(0.0);
        let alpha = f["alpha_deg"].as_f64().unwrap_or(0.0);
        let ratio = f["key_fill_ratio"].as_f64().unwrap_or(0.0);
        let hard = f["hardness"].as_str().unwrap_or("-");
        let dt = ((l.theta() - phi).rem_euclid(360.0) + 540.0).rem_euclid(360.0) - 180.0;
        println!(
            "{file} {phi:.0} {alpha:.0} {ratio:.0} {hard} | {:.0} {:.0} {:.2} {:.2} {:.2} | {dt:.0} {:.0}",
            l.theta(),
            l.off_axis(),
            l.key_fill_ratio,
            l.hardness,
            l.confidence.direction,
            l.off_axis() - alpha
        );
    }
}
