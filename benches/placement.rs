//! SPICE placement on the bundled Cornell box (`scene::cornell_box()`) with the shipped fuzzy
//! systems:
//! - the full rig: a planner made (grid, targets), then its rigs for one analysis (both
//!   FIS, bounce, shaping, the grid search, the continuous placement along each light's
//!   ideal direction with its rings when blocked (`spice::follow`), the better of the two
//!   kept, merge). The continuous placement is most of the time (about three quarters in
//!   `perf`, in `Space::along`);
//! - the rigs on a prepared planner, one analysis (a still's rig; a track's keys inside a
//!   shot mostly skip the grid and the ring search, so a key costs less);
//! - the candidate search for one light, `candidates::choose`: the target's reach prepared
//!   (the points in range and the direction-free part of their score,
//!   `candidates::Reach::new`), then searched;
//! - the bare search on a reach prepared beforehand (`Reach::choose`), which is what the
//!   planner repeats per light once a target's reach exists.
//!
//! Run once with e.g. `cargo bench --bench placement -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::__bench::candidates::{self, Goal, Reach};
use elumination::geometry::Vec3;
use elumination::scene;
use elumination::spice::{self, Options, Planner, Systems};
use std::hint::black_box;

#[path = "../tests/suite/support/mod.rs"]
mod support;

fn bench(c: &mut Criterion) {
    let scene = scene::cornell_box();
    let systems = Systems {
        bounce: spice::bounce::system(),
        decision: spice::decision::system(),
    };
    let a = support::scenes::analysis(30.0, 0.6, support::scenes::three_point(2.0));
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
    c.bench_function(
        "candidate search with its reach prepared (one light)",
        |b| b.iter(|| black_box(candidates::choose(black_box(&goal), planner.grid(), 1, &[]))),
    );
    let reach = Reach::new(goal.target, goal.range, planner.grid(), &[]);
    c.bench_function("candidate search on a prepared reach (one light)", |b| {
        b.iter(|| black_box(reach.choose(black_box(goal.direction), 1)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
