//! One evaluation of the SPICE decision FIS (5 inputs, 4,375 rules, two outputs) through
//! the term-tuple index, against the naive scan of every rule; the bounce FIS; parsing
//! the shipped decision FCL.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::fuzzy::fcl;
use elumination::spice::{bounce, decision};
use std::hint::black_box;

/// Inputs that fire 2 terms on every input (2^5 = 32 rules): the worst case for the index.
const SCENE: [f64; 5] = [55.0, 40.0, 30.0, 45.0, 65.0];

fn decision_fis(c: &mut Criterion) {
    let s = decision::system();
    assert_eq!(s.evaluate(&SCENE).unwrap().fired_rules, 32);
    let mut g = c.benchmark_group("decision_fis");
    g.bench_function("indexed", |b| b.iter(|| s.evaluate(black_box(&SCENE))));
    g.bench_function("naive_scan", |b| {
        b.iter(|| s.evaluate_naive(black_box(&SCENE)))
    });
    g.finish();
}

fn bounce_fis(c: &mut Criterion) {
    let s = bounce::system();
    let x = [82.473, 65.0, 60.0];
    c.bench_function("bounce_fis/indexed", |b| {
        b.iter(|| s.evaluate(black_box(&x)))
    });
}

fn parse_decision(c: &mut Criterion) {
    c.bench_function("fcl_parse/decision", |b| {
        b.iter(|| fcl::parse(black_box(decision::FCL)))
    });
}

criterion_group!(benches, decision_fis, bounce_fis, parse_decision);
criterion_main!(benches);
