//! SPICE placement on the bundled default scene (the Cornell box) with the shipped fuzzy
//! systems: the full rig (grid, both FIS, bounce, shaping, search, merge) and the candidate
//! search alone (one light's ranked choices on the prepared grid). Run once with e.g.
//! `cargo bench --bench placement -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::geometry::Vec3;
use elumination::protocol::{
    Analysis, Colour, Direction, Hue, Setup, StencilInfo, ThresholdMethod,
};
use elumination::scene;
use elumination::spice::candidates::{self, Goal};
use elumination::spice::{self, Options, Planner, Systems};
use std::hint::black_box;

fn analysis() -> Analysis {
    Analysis {
        source: "bench".into(),
        width: 640,
        height: 480,
        timing: None,
        direction: Direction {
            theta: 30.0,
            beta: 0.6,
            confidence: 0.9,
            dominant: true,
        },
        entropy: 0.4,
        stencil: StencilInfo {
            threshold: 100,
            foreground: 0.3,
            method: ThresholdMethod::Otsu,
        },
        colour: Colour {
            average: Some([200, 150, 100]),
            chromatic: 0.6,
            hues: vec![Hue {
                degrees: 30.0,
                weight: 1.0,
            }],
        },
        setup: Setup::ThreePoint {
            key_fill_ratio: 2.0,
        },
        raw: None,
    }
}

fn bench(c: &mut Criterion) {
    let scene = scene::default_scene();
    let systems = Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    };
    let a = analysis();
    c.bench_function("full rig, default scene", |b| {
        b.iter(|| {
            let planner = Planner::new(black_box(&scene), systems, Options::default()).unwrap();
            black_box(planner.rigs(&a).unwrap())
        })
    });
    let planner = Planner::new(&scene, systems, Options::default()).unwrap();
    c.bench_function("rigs on a prepared planner (one analysis)", |b| {
        b.iter(|| black_box(planner.rigs(black_box(&a)).unwrap()))
    });
    let goal = Goal {
        target: planner.targets()[0].aim,
        direction: Vec3::new(0.5, 0.3, 0.8).normalized(),
        range: 3.0,
    };
    c.bench_function("candidate search alone (one light)", |b| {
        b.iter(|| black_box(candidates::choose(black_box(&goal), planner.grid(), 1, &[])))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
