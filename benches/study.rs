//! The study statistics: the exact Mann-Whitney p for 50 + 50 ratings (the recurrence, not
//! enumeration; target: milliseconds) against the normal approximation on the same samples
//! (the baseline), and a whole study's table.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::study::stats::{mann_whitney_u, Method};
use std::hint::black_box;

fn samples(n: usize, seed: u64, shift: f64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1_000_000) as f64 / 1e5 + shift
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let x = samples(50, 0x9e37_79b9, 0.5);
    let y = samples(50, 0x7f4a_7c15, 0.0);
    let mut g = c.benchmark_group("mann_whitney_50x50");
    g.bench_function("asymptotic (baseline)", |b| {
        b.iter(|| mann_whitney_u(black_box(&x), black_box(&y), Method::Asymptotic))
    });
    g.bench_function("exact", |b| {
        b.iter(|| mann_whitney_u(black_box(&x), black_box(&y), Method::Exact))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
