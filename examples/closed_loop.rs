//! The closed loop on real references (issue 19's bench; `docs/placement.md`, "The fit"):
//! each reference is rigged into a Blender-made room with its own lamp, without and with
//! the fit, rendered by `elum render`'s renderer, and the render analysed again as a new
//! reference would be. Prints a Markdown table (before / after per reference, then the
//! shares within the targets) and writes a side-by-side sheet per reference (reference |
//! placed | fitted) to the output folder.
//!
//! ```sh
//! ./scripts/fetch-references.sh            # OpenCV's sample photos and clip frames
//! cargo run --release --example closed_loop -- target/references/photos/* \
//!     target/references/frames/* --out target/closed-loop
//! ```
//!
//! Options: `--scene FILE` (default the room with its lamp,
//! `fixtures/scenes/default-set/default-set-lamp.glb`), `--out DIR`, `--size WxH`
//! (default 480x270), `--samples N` (default 4), `--fit-light-size` (the fit sizes the lights
//! for the reference's hardness, `docs/placement.md`).

use elumination::analysis::{self, Params};
use elumination::render::{RenderOptions, ToneMapping};
use elumination::{AnalyseOptions, LightOptions, Reference};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// What one picture reads: image-plane direction (degrees), frame EV, light colour,
/// hardness (with its confidence).
#[derive(Debug, Clone, Copy)]
struct Read {
    theta: f64,
    ev: f64,
    rgb: [f64; 3],
    hardness: (f64, f64),
}

fn read_image(img: &image::RgbImage, name: &str) -> Result<Read, String> {
    let decoded = analysis::from_rgb8(img).map_err(|e| format!("{name}: {e}"))?;
    let report = analysis::analyse(&decoded, name, &Params::default())
        .map_err(|e| format!("{name}: {e}"))?;
    let light = report
        .analysis
        .light
        .ok_or_else(|| format!("{name}: no light reading"))?;
    Ok(Read {
        theta: light.theta(),
        ev: light.frame_level_ev,
        rgb: light.rgb,
        hardness: (light.hardness, light.confidence.hardness),
    })
}

fn angle(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

struct Row {
    name: String,
    before: (f64, f64, f64),
    after: (f64, f64, f64),
    fit_ms: f64,
    /// The fit's own direction residual on its preview (degrees), when it read one.
    preview: Option<f64>,
    /// The reference's hardness where it is sure enough to aim at; the renders' before and
    /// after; the fitted key's diameter (metres).
    hardness: (Option<f64>, f64, f64, f64),
}

fn run() -> Result<(), String> {
    let mut files = Vec::new();
    let mut scene_path = PathBuf::from("fixtures/scenes/default-set/default-set-lamp.glb");
    let mut out = PathBuf::from("target/closed-loop");
    let (mut w, mut h, mut samples) = (480u32, 270u32, 4u32);
    let mut fit_light_size = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--scene" => scene_path = args.next().ok_or("--scene needs a file")?.into(),
            "--out" => out = args.next().ok_or("--out needs a folder")?.into(),
            "--size" => {
                let s = args.next().ok_or("--size needs WxH")?;
                let (a, b) = s.split_once('x').ok_or("--size: WxH")?;
                w = a.parse().map_err(|_| "--size: WxH")?;
                h = b.parse().map_err(|_| "--size: WxH")?;
            }
            "--samples" => {
                samples = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--samples needs a number")?
            }
            "--fit-light-size" => fit_light_size = true,
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.is_empty() {
        return Err("give reference files (./scripts/fetch-references.sh fetches some)".into());
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let scene = elumination::load_scene(Some(&scene_path)).map_err(|e| e.to_string())?;
    let options = RenderOptions {
        width: w,
        height: h,
        samples,
        ..RenderOptions::default()
    };
    let tone = ToneMapping::default();
    let mut rows = Vec::new();
    for file in &files {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let reference = Reference::File(file.clone());
        let analysed = match elumination::analyse(&reference, &AnalyseOptions::default()) {
            Ok(a) => a,
            Err(e) => {
                eprintln!("skipped: {e}");
                continue;
            }
        };
        let lighting = analysed.lighting;
        let goal = lighting.analyses[0]
            .light
            .as_ref()
            .ok_or_else(|| format!("{name}: no light reading"))?;
        let goal = Read {
            theta: goal.theta(),
            ev: goal.frame_level_ev,
            rgb: goal.rgb,
            hardness: (goal.hardness, goal.confidence.hardness),
        };
        let mut key_size = 0.0;
        let mut pictures = Vec::new();
        let mut reads = Vec::new();
        let mut fit_ms = 0.0;
        let mut preview = None;
        for fit in [false, true] {
            let lo = LightOptions {
                fit: fit.then(|| elumination::fit::FitOptions {
                    light_size: fit_light_size,
                    ..Default::default()
                }),
                ..LightOptions::default()
            };
            let lit = elumination::light_scene(&scene, &lighting, &name, &lo)
                .map_err(|e| e.to_string())?;
            if let Some(f) = lit.document.best().and_then(|r| r.fit) {
                fit_ms = f.millis;
                preview = f.direction;
            }
            if let Some(k) = lit.document.best().and_then(|r| r.lights.first()) {
                key_size = k.size;
            }
            let frame = elumination::render_scene(&scene, Some(&lit.document), &options)
                .map_err(|e| e.to_string())?;
            let img = frame.to_rgb8(&tone);
            reads.push(read_image(&img, &name)?);
            pictures.push(img);
        }
        let m = |r: &Read| {
            (
                angle(r.theta, goal.theta),
                r.ev - goal.ev,
                elumination::kelvin::recovery_angle(r.rgb, goal.rgb),
            )
        };
        rows.push(Row {
            name: name.clone(),
            before: m(&reads[0]),
            after: m(&reads[1]),
            fit_ms,
            preview,
            hardness: (
                (goal.hardness.1 >= elumination::fit::size::MIN_HARDNESS_CONFIDENCE)
                    .then_some(goal.hardness.0),
                reads[0].hardness.0,
                reads[1].hardness.0,
                key_size,
            ),
        });
        // The sheet: reference | placed | fitted, each letterboxed to the render's size.
        let ref_img = image::open(file)
            .map_err(|e| format!("{name}: {e}"))?
            .to_rgb8();
        let mut sheet = image::RgbImage::new(3 * w, h);
        image::imageops::replace(
            &mut sheet,
            &elumination::movie::letterbox(&ref_img, w, h),
            0,
            0,
        );
        image::imageops::replace(&mut sheet, &pictures[0], i64::from(w), 0);
        image::imageops::replace(&mut sheet, &pictures[1], 2 * i64::from(w), 0);
        let path = out.join(format!(
            "{}.png",
            Path::new(&name).with_extension("").display()
        ));
        sheet
            .save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("{name}: done");
    }
    println!("| reference | direction before / after (deg) | EV before / after | colour before / after (deg) | hardness: reference, before / after | key size (m) | fit ms | the fit's preview residual (deg) |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {:.0} / {:.0} | {:+.2} / {:+.2} | {:.1} / {:.1} | {}, {:.2} / {:.2} | {:.2} | {:.0} | {} |",
            r.name,
            r.before.0,
            r.after.0,
            r.before.1,
            r.after.1,
            r.before.2,
            r.after.2,
            r.hardness.0.map_or("-".to_string(), |h| format!("{h:.2}")),
            r.hardness.1,
            r.hardness.2,
            r.hardness.3,
            r.fit_ms,
            r.preview.map_or("-".to_string(), |d| format!("{d:.0}"))
        );
    }
    let n = rows.len().max(1) as f64;
    let share = |f: &dyn Fn(&Row) -> bool| 100.0 * rows.iter().filter(|r| f(r)).count() as f64 / n;
    println!();
    println!("| target | before | after |");
    println!("|---|---|---|");
    println!(
        "| direction within 20 deg (>= 80 %) | {:.0} % | {:.0} % |",
        share(&|r| r.before.0 <= 20.0),
        share(&|r| r.after.0 <= 20.0)
    );
    println!(
        "| frame EV within 0.5 (>= 90 %) | {:.0} % | {:.0} % |",
        share(&|r| r.before.1.abs() <= 0.5),
        share(&|r| r.after.1.abs() <= 0.5)
    );
    println!(
        "| colour within 5 deg (>= 80 %) | {:.0} % | {:.0} % |",
        share(&|r| r.before.2 <= 5.0),
        share(&|r| r.after.2 <= 5.0)
    );
    // How the renders' hardness follows the references' (where sure enough): Spearman's rank
    // correlation, before and after the fit.
    let aimed: Vec<&Row> = rows.iter().filter(|r| r.hardness.0.is_some()).collect();
    let goal_h: Vec<f64> = aimed.iter().filter_map(|r| r.hardness.0).collect();
    let before_h: Vec<f64> = aimed.iter().map(|r| r.hardness.1).collect();
    let after_h: Vec<f64> = aimed.iter().map(|r| r.hardness.2).collect();
    println!(
        "| hardness follows the reference's (Spearman, {} references) | {:.2} | {:.2} |",
        aimed.len(),
        spearman(&goal_h, &before_h),
        spearman(&goal_h, &after_h)
    );
    let mut ms: Vec<f64> = rows.iter().map(|r| r.fit_ms).collect();
    ms.sort_by(f64::total_cmp);
    if let (Some(med), Some(max)) = (ms.get(ms.len() / 2), ms.last()) {
        println!(
            "\nfit time: median {med:.0} ms, worst {max:.0} ms ({} references)",
            rows.len()
        );
    }
    Ok(())
}

/// Ranks of `v` (ties take their mean rank).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut out = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        for &k in &idx[i..=j] {
            out[k] = 0.5 * (i + j) as f64;
        }
        i = j + 1;
    }
    out
}

/// Spearman's rank correlation of `a` and `b` (0 where either is constant).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len().max(1) as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    if va <= 0.0 || vb <= 0.0 {
        0.0
    } else {
        cov / (va * vb).sqrt()
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("closed_loop: {e}");
            ExitCode::FAILURE
        }
    }
}
