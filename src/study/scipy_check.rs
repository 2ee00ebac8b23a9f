//! The study statistics against scipy.stats on generated samples: with and without ties,
//! small and large. Needs python3 with numpy and scipy (`scripts/setup.sh` installs them);
//! fails loudly without them.

use super::stats::{mann_whitney_u, wilcoxon, Method};
use crate::testing::Rng;
use serde_json::json;

// Written for the integration suite, where its items are public.
#[allow(unreachable_pub)]
#[path = "../../tests/suite/support/scipy.rs"]
mod runner;
use runner::scipy;

/// Likert ratings 1-5 (many ties), or distinct reals (no ties).
fn sample(rng: &mut Rng, n: usize, ties: bool, shift: f64) -> Vec<f64> {
    (0..n)
        .map(|_| {
            if ties {
                (1.0 + (rng.unit() * 5.0 + shift).floor()).clamp(1.0, 5.0)
            } else {
                rng.unit() * 10.0 + shift
            }
        })
        .collect()
}

fn close(ours: f64, theirs: f64, rel: f64) -> bool {
    ours == theirs || (ours - theirs).abs() <= rel * theirs.abs().max(1e-300)
}

#[test]
fn mann_whitney_and_wilcoxon_agree_with_scipy() {
    let mut rng = Rng(0x5eed_57a7);
    let mut cases = Vec::new();
    let mut inputs = Vec::new();
    let sizes = [
        (3, 4),
        (5, 5),
        (8, 8),
        (6, 12),
        (8, 30),
        (9, 9),
        (13, 13),
        (20, 25),
        (30, 30),
        (50, 50),
        (60, 45),
    ];
    for &(n1, n2) in &sizes {
        for ties in [false, true] {
            for (shift, method) in [
                (0.0, Method::Auto),
                (1.5, Method::Auto),
                (0.7, Method::Exact),
                (0.7, Method::Asymptotic),
            ] {
                if method == Method::Exact && (ties || n1 * n2 > 3000) {
                    continue;
                }
                let x = sample(&mut rng, n1, ties, shift);
                let y = sample(&mut rng, n2, ties, 0.0);
                cases.push(json!({"x": x, "y": y, "method": method.as_str()}));
                inputs.push((x, y, method));
            }
        }
    }
    let reference = scipy(&cases);
    assert_eq!(reference.len(), inputs.len());
    let mut checked_exact = 0;
    // The largest relative differences seen, (exact, asymptotic), for the record.
    let mut worst = [0.0f64; 2];
    let relative = |a: f64, b: f64| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
    for ((x, y, method), r) in inputs.iter().zip(&reference) {
        let ours = mann_whitney_u(x, y, *method).expect("valid samples");
        let (u1, p) = (r["u1"].as_f64().unwrap(), r["p"].as_f64().unwrap());
        assert_eq!(ours.u1, u1, "U1 of {x:?} vs {y:?}");
        let exact = ours.method == Method::Exact;
        let slot = &mut worst[usize::from(!exact)];
        *slot = slot.max(relative(ours.p, p));
        let tolerance = if exact {
            checked_exact += 1;
            1e-9
        } else {
            1e-6
        };
        assert!(
            close(ours.p, p, tolerance),
            "p {} vs scipy {p} ({:?}, n {}+{}, method {:?})",
            ours.p,
            ours.method,
            x.len(),
            y.len(),
            method
        );
        if let (Some(ws), Some(wp)) = (r.get("w_statistic"), r.get("w_p")) {
            let w = wilcoxon(x, y).expect("paired");
            assert_eq!(w.statistic, ws.as_f64().unwrap(), "Wilcoxon statistic");
            let tolerance = if w.method == Method::Exact {
                1e-9
            } else {
                1e-6
            };
            assert!(
                close(w.p, wp.as_f64().unwrap(), tolerance),
                "Wilcoxon p {} vs scipy {} (n {}, {:?})",
                w.p,
                wp,
                x.len(),
                w.method
            );
        }
    }
    assert!(checked_exact >= 10, "only {checked_exact} exact cases");
    eprintln!(
        "scipy agreement: {} cases ({checked_exact} exact), U equal in all; largest relative p \
         difference {:.1e} exact, {:.1e} asymptotic",
        inputs.len(),
        worst[0],
        worst[1]
    );
}
