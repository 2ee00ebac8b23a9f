//! SPICE placement: the full rig of a scene (grid, both FIS, shaping, search) and the
//! candidate search alone (one light's ranked choices on a prepared grid).

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::geometry::Vec3;
use elumination::spice::candidates::{self, Goal};
use elumination::spice::{Options, Planner, Systems};
use std::hint::black_box;

#[path = "../tests/placement_common/mod.rs"]
mod fixtures;

fn bench(c: &mut Criterion) {
    let scene = fixtures::cornell();
    let systems = Systems {
        bounce: &fixtures::fixed_bounce,
        decision: &fixtures::fixed_decision,
    };
    let analysis = fixtures::analysis(30.0, 0.6, fixtures::three_point(2.0));
    c.bench_function("full rig (code-built cornell box)", |b| {
        b.iter(|| {
            let planner = Planner::new(black_box(&scene), systems, Options::default()).unwrap();
            black_box(planner.rigs(&analysis).unwrap())
        })
    });
    let planner = Planner::new(&scene, systems, Options::default()).unwrap();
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
