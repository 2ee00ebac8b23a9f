//! The ground-truth benchmark of the light read on the subject (`fixtures/bench/light/`):
//! Blender renders of three modelled rooms with a character, lit by one key (and in half
//! the frames a fill) at known directions, ratios, colour temperatures and sizes
//! (`generators/blender/light_bench.py`; `fixtures/README.md`). Every frame is analysed as a
//! user's still would be (the subject found automatically), and the errors are held to the
//! targets of `docs/analysis.md`, beside the paper's theta and the average colour for
//! comparison. `cargo test --test suite light_bench -- --nocapture` prints the table.

use crate::support::fixture;
use elumination::analysis::{self, Params, SubjectSpec};
use elumination::kelvin;
use serde_json::Value;
use std::collections::BTreeMap;

struct Frame {
    file: String,
    scene: String,
    key: [f64; 3],
    phi: f64,
    rgb: [f64; 3],
    ratio: Option<f64>,
    hard: bool,
    lux: f64,
    mask: String,
    /// The character's head and shoulders, `[x, y, w, h]` in pixels (truth.json's `subject_box`).
    subject_box: [f64; 4],
}

fn frames() -> Vec<Frame> {
    let path = fixture("bench/light/truth.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let v: Value = serde_json::from_str(&text).expect("truth.json parses");
    let list = v
        .as_array()
        .or_else(|| v["frames"].as_array())
        .expect("a list of frames");
    let triple = |v: &Value| -> [f64; 3] {
        let a = v.as_array().expect("three numbers");
        [0, 1, 2].map(|i| a[i].as_f64().expect("a number"))
    };
    list.iter()
        .map(|f| Frame {
            file: f["file"].as_str().expect("file").to_string(),
            scene: f["scene"].as_str().expect("scene").to_string(),
            key: triple(&f["key_direction_camera"]),
            phi: f["phi_deg"].as_f64().expect("phi"),
            rgb: triple(&f["key_rgb_linear"]),
            ratio: f["key_fill_ratio"].as_f64(),
            hard: f["hardness"].as_str() == Some("hard"),
            lux: f["key_lux_at_subject"].as_f64().unwrap_or(0.0),
            mask: f["mask"].as_str().unwrap_or_default().to_string(),
            subject_box: ["x", "y", "w", "h"]
                .map(|k| f["subject_box"][k].as_f64().expect("subject_box")),
        })
        .collect()
}

fn circular(a: f64, b: f64) -> f64 {
    ((a - b).rem_euclid(360.0) + 540.0).rem_euclid(360.0) - 180.0
}

fn angle3(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let n = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (dot / (n(a) * n(b))).clamp(-1.0, 1.0).acos().to_degrees()
}

fn percentile(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return f64::NAN;
    }
    let k = ((s.len() - 1) as f64 * p).round() as usize;
    s[k]
}

/// One frame's readings.
struct Reading {
    tilt_err: f64,
    dir_err: f64,
    paper_tilt_err: f64,
    paper_dir_err: f64,
    colour_err: f64,
    average_err: f64,
    ratio: f64,
    hardness: f64,
    level: f64,
    /// Intersection over union of the reported subject box and the truth's head and shoulders.
    subject_iou: f64,
}

/// Intersection over union of two `[x, y, w, h]` boxes.
fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let h = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    let inter = w.max(0.0) * h.max(0.0);
    inter / (a[2] * a[3] + b[2] * b[3] - inter)
}

fn read(f: &Frame, spec: &SubjectSpec) -> Reading {
    let path = fixture(&format!("bench/light/{}", f.file));
    let decoded = analysis::decode_file(&path, &Default::default()).expect("frame decodes");
    let params = Params {
        subject: spec.clone(),
        ..Params::default()
    };
    let report = analysis::analyse(&decoded, &f.file, &params).expect("frame analyses");
    let a = &report.analysis;
    let l = a.light.expect("the light is read");
    let truth_tilt = f.key[1].atan2(f.key[0]).to_degrees();
    assert!(
        (circular(truth_tilt, f.phi)).abs() < 1e-3,
        "{}: phi",
        f.file
    );
    let d = &a.direction;
    let b = d.beta.clamp(0.0, 1.0);
    let t = d.theta.to_radians();
    let paper = [b * t.cos(), b * t.sin(), (1.0 - b * b).sqrt()];
    let average = a
        .colour
        .average
        .map(|c| c.map(|v| elumination::colour::srgb8_to_linear(v) as f64))
        .unwrap_or([1.0; 3]);
    Reading {
        tilt_err: circular(l.theta(), f.phi).abs(),
        dir_err: angle3(l.direction, f.key),
        paper_tilt_err: circular(d.theta, f.phi).abs(),
        paper_dir_err: angle3(paper, f.key),
        colour_err: kelvin::recovery_angle(l.rgb, f.rgb),
        average_err: kelvin::recovery_angle(average, f.rgb),
        ratio: l.key_fill_ratio,
        hardness: l.hardness,
        level: l.key_level_ev,
        subject_iou: iou(
            [l.subject.x, l.subject.y, l.subject.w, l.subject.h],
            f.subject_box,
        ),
    }
}

/// The share of (hard, soft) pairs of one scene whose hardness is ordered right.
fn ordered(frames: &[Frame], readings: &[Reading]) -> f64 {
    let (mut right, mut all) = (0usize, 0usize);
    for (i, a) in frames.iter().enumerate() {
        for (j, b) in frames.iter().enumerate() {
            if a.scene == b.scene && a.hard && !b.hard {
                all += 1;
                if readings[i].hardness > readings[j].hardness {
                    right += 1;
                }
            }
        }
    }
    right as f64 / all.max(1) as f64
}

struct Table {
    tilt_median: f64,
    tilt_p90: f64,
    dir_median: f64,
    colour_median: f64,
    colour_worst: f64,
    ratio_median_factor: f64,
    hard_ordered: f64,
    subject_iou_median: f64,
}

fn table(frames: &[Frame], readings: &[Reading], label: &str) -> Table {
    let col = |f: &dyn Fn(&Reading) -> f64| readings.iter().map(f).collect::<Vec<f64>>();
    let tilt = col(&|r| r.tilt_err);
    let dir = col(&|r| r.dir_err);
    let colour = col(&|r| r.colour_err);
    let ratio_err: Vec<f64> = frames
        .iter()
        .zip(readings)
        .filter_map(|(f, r)| f.ratio.map(|gt| (r.ratio / gt).ln().abs()))
        .collect();
    let t = Table {
        tilt_median: percentile(&tilt, 0.5),
        tilt_p90: percentile(&tilt, 0.9),
        dir_median: percentile(&dir, 0.5),
        colour_median: percentile(&colour, 0.5),
        colour_worst: percentile(&colour, 1.0),
        ratio_median_factor: percentile(&ratio_err, 0.5).exp(),
        hard_ordered: ordered(frames, readings),
        subject_iou_median: percentile(&col(&|r| r.subject_iou), 0.5),
    };
    let paper_tilt = col(&|r| r.paper_tilt_err);
    let paper_dir = col(&|r| r.paper_dir_err);
    let average = col(&|r| r.average_err);
    println!("light bench, subject {label}, {} frames", frames.len());
    println!("| what | target | light on the subject | paper's theta / average colour |");
    println!("|---|---|---|---|");
    println!(
        "| image-plane direction error, median | <= 10° | {:.1}° | {:.1}° |",
        t.tilt_median,
        percentile(&paper_tilt, 0.5)
    );
    println!(
        "| image-plane direction error, 90th percentile | <= 25° | {:.1}° | {:.1}° |",
        t.tilt_p90,
        percentile(&paper_tilt, 0.9)
    );
    println!(
        "| 3-D direction error, median | <= 20° | {:.1}° | {:.1}° (theta, beta) |",
        t.dir_median,
        percentile(&paper_dir, 0.5)
    );
    println!(
        "| colour recovery angle, median | <= 3° | {:.2}° | {:.2}° |",
        t.colour_median,
        percentile(&average, 0.5)
    );
    println!(
        "| colour recovery angle, worst | <= 8° | {:.2}° | {:.2}° |",
        t.colour_worst,
        percentile(&average, 1.0)
    );
    println!(
        "| key/fill ratio, median factor | <= 1.5 | {:.2} | - |",
        t.ratio_median_factor
    );
    println!(
        "| hard vs soft ordered right | >= 90 % | {:.0} % | - |",
        100.0 * t.hard_ordered
    );
    println!(
        "| subject box against the head and shoulders, median IoU | - | {:.2} | - |",
        t.subject_iou_median
    );
    t
}

#[test]
fn the_light_read_on_the_subject_beats_the_papers_reading_on_the_benchmark() {
    let frames = frames();
    assert!(frames.len() >= 72, "{} frames", frames.len());
    let readings: Vec<Reading> = frames.iter().map(|f| read(f, &SubjectSpec::Auto)).collect();
    let mut per_scene: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for (f, r) in frames.iter().zip(&readings) {
        per_scene.entry(&f.scene).or_default().push(r.tilt_err);
    }
    for (scene, errs) in &per_scene {
        println!("{scene}: image-plane median {:.1}°", percentile(errs, 0.5));
    }
    // Within a scene a brighter key reads brighter.
    for scene in per_scene.keys() {
        let pairs: Vec<(f64, f64)> = frames
            .iter()
            .zip(&readings)
            .filter(|(f, _)| f.scene == *scene)
            .map(|(f, r)| (f.lux.max(1e-9).log2(), r.level))
            .collect();
        let n = pairs.len() as f64;
        let (mx, my) = (
            pairs.iter().map(|p| p.0).sum::<f64>() / n,
            pairs.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let cov: f64 = pairs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let vx: f64 = pairs.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let vy: f64 = pairs.iter().map(|p| (p.1 - my).powi(2)).sum();
        println!("{scene}: level correlation {:.2}", cov / (vx * vy).sqrt());
    }
    let t = table(&frames, &readings, "found automatically");
    // The targets for the direction are met on the subject found automatically and
    // are held as they are (measured: tilt median 7.8°, p90 21.7°, 3-D median 16.3°). The
    // others are not met yet (docs/analysis.md, "The light on the subject": the table and
    // what is missing); what is held for them is what the method does today, so that a
    // change that reads the light worse fails (colour median 4.05°, worst 11.9°, ratio
    // x2.34, hard/soft 84 %). It must also beat the paper's whole-frame theta and the
    // average colour on the same frames.
    let paper_tilt: Vec<f64> = readings.iter().map(|r| r.paper_tilt_err).collect();
    let average: Vec<f64> = readings.iter().map(|r| r.average_err).collect();
    let paper_dir: Vec<f64> = readings.iter().map(|r| r.paper_dir_err).collect();
    assert!(
        t.tilt_median < percentile(&paper_tilt, 0.5),
        "image-plane median {:.1}° is not below the paper's {:.1}°",
        t.tilt_median,
        percentile(&paper_tilt, 0.5)
    );
    assert!(
        t.tilt_median <= 10.0,
        "image-plane median {:.1}°",
        t.tilt_median
    );
    assert!(t.tilt_p90 <= 25.0, "image-plane p90 {:.1}°", t.tilt_p90);
    assert!(t.dir_median <= 20.0, "3-D median {:.1}°", t.dir_median);
    // The subject found is the character: its box overlaps the head and shoulders (median
    // IoU 0.56, and 2 of the 72 frames miss the character, taking the blue books; with the
    // mean-colour saliency alone 0.22 and 13 frames, taking the poster, the plant or the
    // books).
    assert!(
        t.subject_iou_median >= 0.45,
        "subject box median IoU {:.2}",
        t.subject_iou_median
    );
    assert!(
        t.ratio_median_factor <= 2.8,
        "ratio median factor {:.2}",
        t.ratio_median_factor
    );
    assert!(
        t.hard_ordered >= 0.78,
        "hard vs soft, found subject: {:.0} %",
        100.0 * t.hard_ordered
    );
    assert!(
        t.dir_median < percentile(&paper_dir, 0.5),
        "3-D median {:.1}° is not below theta and beta's {:.1}°",
        t.dir_median,
        percentile(&paper_dir, 0.5)
    );
    assert!(
        t.colour_median < 0.5 * percentile(&average, 0.5),
        "colour median {:.2}° is not under half the average colour's {:.2}°",
        t.colour_median,
        percentile(&average, 0.5)
    );
    assert!(
        t.colour_median <= 4.5,
        "colour median {:.2}°",
        t.colour_median
    );
    assert!(
        t.colour_worst <= 13.0,
        "colour worst {:.2}°",
        t.colour_worst
    );
    // With the masks the benchmark rendered (the user's --subject-mask), for the table.
    let masked: Vec<Reading> = frames
        .iter()
        .map(|f| {
            let spec = elumination::read_subject_mask(&fixture(&format!("bench/light/{}", f.mask)))
                .expect("the bench's mask reads");
            read(f, &spec)
        })
        .collect();
    let m = table(&frames, &masked, "given as masks");
    assert!(
        m.tilt_median <= t.tilt_median + 2.0,
        "a true mask reads worse: {:.1}°",
        m.tilt_median
    );
    // On the true masks the 3-D target is met (14.5° measured): how far round the key is,
    // read from where the shading turns, on a diffuse sphere's scale.
    assert!(
        m.dir_median <= 20.0,
        "3-D median on the masks {:.1}°",
        m.dir_median
    );
    // The hardness is read on the subject's interior (its silhouette, sharp whatever the
    // light, left out): on the true masks 88 % of the hard/soft pairs are ordered right
    // (55 % before the interior). On the subject found automatically 84 %, read inside what
    // was salient rather than its hull (70 % on the hull, whose background holds the
    // bookcase's and the wall's edges; 56 % with the mean-colour saliency alone).
    assert!(
        m.hard_ordered >= 0.8,
        "hard vs soft on the masks: {:.0} %",
        100.0 * m.hard_ordered
    );
}
