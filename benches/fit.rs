//! The fit to the reference (docs/placement.md, "The fit") on the Blender-made room with
//! its lamp (`fixtures/scenes/default-set/default-set-lamp.glb`), from the bundled still,
//! through the library's front door, against its baseline in the same run:
//! - `light_scene` with the fit off (the paper's placement alone: the same scene, analysis
//!   and placement work the fit starts from);
//! - `light_scene` with the fit on (the default): the placement plus the preview renders
//!   and readings.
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
