//! The fit to the reference (docs/placement.md, "The fit") on the Blender-made room with
//! its lamp (`fixtures/scenes/default-set/default-set-lamp.glb`), from the bundled still,
//! through the library's front door, against its baseline in the same run:
//! - `light_scene` with the fit off (the paper's placement alone: the same scene, analysis
//!   and placement work the fit starts from);
//! - `light_scene` with the fit on (the default): the placement plus the preview renders
//!   and readings;
//! - the fit with the lights' size searched too (`--fit-light-size`), against the default.
//!
//! The ratio of the two is the fit's cost over the placement; the target is a still's fit
//! in at most 2 s on the 2-core machine. Run once with e.g.
//! `cargo bench --bench fit -- --warm-up-time 1 --measurement-time 10`.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::{analyse, light_scene, load_scene, AnalyseOptions, LightOptions, Reference};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let scene = load_scene(Some(Path::new(
        "fixtures/scenes/default-set/default-set-lamp.glb",
    )))
    .unwrap();
    let lighting = analyse(&Reference::Default, &AnalyseOptions::default())
        .unwrap()
        .lighting;
    let placed_only = LightOptions {
        fit: None,
        ..LightOptions::default()
    };
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("placement alone (baseline)", |b| {
        b.iter(|| {
            black_box(light_scene(&scene, black_box(&lighting), "still", &placed_only).unwrap())
        })
    });
    g.bench_function("placement + fit (default)", |b| {
        b.iter(|| {
            black_box(
                light_scene(
                    &scene,
                    black_box(&lighting),
                    "still",
                    &LightOptions::default(),
                )
                .unwrap(),
            )
        })
    });
    // The lights' size searched too (`--fit-light-size`), for a reference read at hardness
    // 0.9 with full confidence: the size stage's renders at the analyser's working width.
    // Its baseline is the default fit above (the hardness changes nothing else).
    let mut soft = lighting.clone();
    if let Some(l) = soft.analyses[0].light.as_mut() {
        l.hardness = 0.9;
        l.confidence.hardness = 1.0;
    }
    let sized = LightOptions {
        fit: Some(elumination::fit::FitOptions {
            light_size: true,
            ..Default::default()
        }),
        ..LightOptions::default()
    };
    g.bench_function("placement + fit + light size (hardness 0.9)", |b| {
        b.iter(|| black_box(light_scene(&scene, black_box(&soft), "still", &sized).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
