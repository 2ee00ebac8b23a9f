//! The study statistics:
//! - the exact Mann-Whitney p for 50 + 50 ratings (the recurrence, not enumeration; target:
//!   milliseconds) against the normal approximation on the same samples (the baseline);
//! - a whole study's table, as `elum study stats --format table` makes it from the long
//!   export: 30 participants rating 6 image sets on 6 mood categories, input and result
//!   (2,160 ratings), read from CSV, compared per set and category (Mann-Whitney U with
//!   scipy's choice of method, Wilcoxon on the pairs, Holm and Benjamini-Hochberg across
//!   the 36 rows) and laid out as text.

use criterion::{criterion_group, criterion_main, Criterion};
use elumination::study::ratings::read_long;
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

/// The long export of a finished study: one row per participant, set, category and image,
/// ratings 1-5 (the result rated a little higher on the even categories).
fn study_csv(participants: usize, sets: usize, categories: usize) -> String {
    let mut csv = String::from("participant,query,image_set,category,group,rating\n");
    let noise = samples(participants * sets * categories * 2, 0x2545_f491, 0.0);
    let mut k = 0;
    for p in 0..participants {
        for s in 0..sets {
            for c in 0..categories {
                for group in ["input", "result"] {
                    let lift = if group == "result" && c % 2 == 0 {
                        1.5
                    } else {
                        0.0
                    };
                    let rating = (1.0 + noise[k] / 2.5 + lift).floor().clamp(1.0, 5.0);
                    k += 1;
                    csv.push_str(&format!(
                        "p{p:02},{},set{s},mood{c},{group},{rating}\n",
                        p % 5
                    ));
                }
            }
        }
    }
    csv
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

    let csv = study_csv(30, 6, 6);
    let table = |text: &str| {
        let ratings = read_long(text).expect("the export reads");
        let rows = elumination::compare_ratings("bench.csv", &ratings, Method::Auto, 0.05)
            .expect("the study compares");
        elumination::study::table(&rows, 0.05)
    };
    assert_eq!(
        table(&csv).lines().count(),
        1 + 36 + 2,
        "a header, 36 rows, a blank line and the legend"
    );
    let mut g = c.benchmark_group("whole_study");
    g.bench_function("table, 30 participants x 6 sets x 6 categories", |b| {
        b.iter(|| table(black_box(&csv)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
