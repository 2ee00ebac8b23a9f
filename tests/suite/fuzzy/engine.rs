//! The Mamdani engine: exact centroid against numeric integration, hand-computed cases,
//! the no-rule-fired path, clamping, bad inputs, indexed versus naive evaluation, FCL
//! round trips on random systems.

use elumination::fuzzy::{
    fcl, Clause, Consequent, FuzzyError, Membership, Rule, System, Term, Variable,
};
use elumination::spice::decision;

use crate::support::Rng;

fn random_membership(rng: &mut Rng, lo: f64, hi: f64) -> Membership {
    let w = hi - lo;
    match rng.below(4) {
        0 => {
            let mut v = [
                rng.range(lo - 0.1 * w, hi),
                rng.range(lo, hi),
                rng.range(lo, hi + 0.1 * w),
            ];
            v.sort_by(f64::total_cmp);
            Membership::triangle(v[0], v[1] + 1e-9 * w, v[2] + 2e-9 * w).unwrap()
        }
        1 => {
            let mut v = [0.0; 4].map(|_| rng.range(lo, hi));
            v.sort_by(f64::total_cmp);
            Membership::trapezoid(v[0], v[1] + 1e-9 * w, v[2] + 2e-9 * w, v[3] + 3e-9 * w).unwrap()
        }
        2 => {
            let mut v = [rng.range(lo, hi), rng.range(lo, hi)];
            v.sort_by(f64::total_cmp);
            if rng.below(2) == 0 {
                Membership::left_shoulder(v[0], v[1] + 1e-9 * w).unwrap()
            } else {
                Membership::right_shoulder(v[0], v[1] + 1e-9 * w).unwrap()
            }
        }
        _ => {
            // An arbitrary point list, values anywhere in [0, 1].
            let n = 2 + rng.below(5);
            let mut xs: Vec<f64> = (0..n)
                .map(|_| rng.range(lo - 0.2 * w, hi + 0.2 * w))
                .collect();
            xs.sort_by(f64::total_cmp);
            for k in 1..n {
                if xs[k] <= xs[k - 1] {
                    xs[k] = xs[k - 1] + 1e-6 * w;
                }
            }
            Membership::from_points(xs.into_iter().map(|x| (x, rng.unit())).collect()).unwrap()
        }
    }
}

fn random_variable(rng: &mut Rng, name: &str) -> Variable {
    let lo = rng.range(-100.0, 100.0);
    let hi = lo + rng.range(1.0, 300.0);
    let n = 2 + rng.below(4);
    let terms = (0..n)
        .map(|k| Term::new(format!("t{k}"), random_membership(rng, lo, hi)))
        .collect();
    Variable::new(name, (lo, hi), terms)
}

/// A random system; `complete` gives one rule per term tuple (the indexed path).
fn random_system(rng: &mut Rng, complete: bool) -> System {
    let n_in = 1 + rng.below(3);
    let n_out = 1 + rng.below(2);
    let inputs: Vec<Variable> = (0..n_in)
        .map(|i| random_variable(rng, &format!("x{i}")))
        .collect();
    let outputs: Vec<Variable> = (0..n_out)
        .map(|i| random_variable(rng, &format!("y{i}")))
        .collect();
    let consequent = |rng: &mut Rng| -> Vec<Consequent> {
        let mut c = Vec::new();
        for (o, v) in outputs.iter().enumerate() {
            if n_out == 1 || rng.below(4) != 0 {
                c.push(Consequent {
                    output: o,
                    term: rng.below(v.terms.len()),
                });
            }
        }
        c
    };
    let mut rules = Vec::new();
    if complete {
        let sizes: Vec<usize> = inputs.iter().map(|v| v.terms.len()).collect();
        let cells: usize = sizes.iter().product();
        for cell in 0..cells {
            let mut rest = cell;
            let mut antecedent = Vec::new();
            for i in (0..n_in).rev() {
                antecedent.push(Clause {
                    input: i,
                    term: rest % sizes[i],
                    negated: false,
                });
                rest /= sizes[i];
            }
            antecedent.reverse();
            let mut c = consequent(rng);
            if c.is_empty() {
                c.push(Consequent { output: 0, term: 0 });
            }
            rules.push(Rule {
                number: cell + 1,
                antecedent,
                consequent: c,
                weight: 1.0,
            });
        }
    } else {
        for k in 0..1 + rng.below(12) {
            let mut antecedent = Vec::new();
            for (i, v) in inputs.iter().enumerate() {
                if rng.below(3) != 0 || (antecedent.is_empty() && i == n_in - 1) {
                    antecedent.push(Clause {
                        input: i,
                        term: rng.below(v.terms.len()),
                        negated: rng.below(5) == 0,
                    });
                }
            }
            let mut c = consequent(rng);
            if c.is_empty() {
                c.push(Consequent { output: 0, term: 0 });
            }
            let weight = if rng.below(3) == 0 { rng.unit() } else { 1.0 };
            rules.push(Rule {
                number: k + 1,
                antecedent,
                consequent: c,
                weight,
            });
        }
    }
    System::new("random", inputs, outputs, rules).unwrap()
}

/// Midpoint-rule centroid of the aggregated output set with `n` samples. The aggregated set
/// is built here from its definition (each term's membership clipped at its activation, the
/// maximum over terms), not by the engine.
fn numeric_centroid(s: &System, activations: &[f64], output: usize, n: usize) -> Option<f64> {
    let v = &s.outputs()[output];
    let aggregated = |z: f64| {
        v.terms
            .iter()
            .zip(activations)
            .map(|(t, &alpha)| t.membership.degree(z).min(alpha))
            .fold(0.0, f64::max)
    };
    let (lo, hi) = v.range;
    let h = (hi - lo) / n as f64;
    let (mut area, mut moment) = (0.0, 0.0);
    for k in 0..n {
        let z = lo + (k as f64 + 0.5) * h;
        let mu = aggregated(z);
        area += mu * h;
        moment += mu * z * h;
    }
    (area > 0.0).then(|| moment / area)
}

#[test]
fn exact_centroid_matches_100000_sample_integration_on_random_systems() {
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let mut compared = [0, 0];
    for round in 0..300 {
        let s = random_system(&mut rng, round % 2 == 0);
        for _ in 0..4 {
            let x: Vec<f64> = s
                .inputs()
                .iter()
                .map(|v| rng.range(v.range.0, v.range.1))
                .collect();
            let e = s.explain(&x).unwrap();
            for (o, v) in s.outputs().iter().enumerate() {
                let width = v.range.1 - v.range.0;
                match numeric_centroid(&s, &e.activations[o], o, 100_000) {
                    Some(z) => {
                        let got = e.evaluation.outputs[o];
                        assert!(
                            (got - z).abs() <= 1e-6 * width,
                            "round {round} output {o}: exact {got}, numeric {z}, range {width}"
                        );
                        compared[s.is_indexed() as usize] += 1;
                    }
                    None => assert_eq!(e.evaluation.outputs[o], v.no_rule_value()),
                }
            }
        }
    }
    // Both paths: rule scans (partial antecedents, NOT, weights) and the term-tuple index.
    assert!(
        compared[0] > 250 && compared[1] > 250,
        "comparisons {compared:?}"
    );
}

#[test]
fn indexed_and_naive_evaluation_agree() {
    let mut rng = Rng(0x0dd_ba11);
    for _ in 0..200 {
        let s = random_system(&mut rng, true);
        assert!(s.is_indexed());
        for _ in 0..5 {
            let x: Vec<f64> = s
                .inputs()
                .iter()
                .map(|v| rng.range(v.range.0 - 10.0, v.range.1 + 10.0))
                .collect();
            assert_eq!(s.evaluate(&x).unwrap(), s.evaluate_naive(&x).unwrap());
        }
    }
    let d = decision::system();
    for _ in 0..2000 {
        let x: Vec<f64> = (0..5).map(|_| rng.range(-5.0, 105.0)).collect();
        let fast = d.evaluate(&x).unwrap();
        let slow = d.evaluate_naive(&x).unwrap();
        assert_eq!(fast, slow, "{x:?}");
        assert!(fast.fired_rules <= 32);
    }
}

/// One input x in [0, 10] with low = (0,1)(10,0), high = (0,0)(10,1); one output y the same;
/// rules low -> low, high -> high.
fn two_rule_system() -> System {
    fcl::parse(
        "FUNCTION_BLOCK two
         VAR_INPUT x : REAL; END_VAR
         VAR_OUTPUT y : REAL; END_VAR
         FUZZIFY x RANGE := (0 .. 10); TERM low := (0, 1) (10, 0); TERM high := (0, 0) (10, 1); END_FUZZIFY
         DEFUZZIFY y RANGE := (0 .. 10); TERM low := (0, 1) (10, 0); TERM high := (0, 0) (10, 1);
           METHOD : COG; DEFAULT := 7; END_DEFUZZIFY
         RULEBLOCK r AND : MIN; ACT : MIN; ACCU : MAX;
           RULE 1 : IF x IS low THEN y IS low;
           RULE 2 : IF x IS high THEN y IS high;
         END_RULEBLOCK
         END_FUNCTION_BLOCK",
    )
    .unwrap()
}

#[test]
fn hand_computed_two_rule_case() {
    // x = 2: low fires at 0.8, high at 0.2. Aggregated set: 0.8 on [0, 2], 1 - z/10 on
    // [2, 8], 0.2 on [8, 10]. Area 1.6 + 3 + 0.4 = 5; moment 1.6 + 13.2 + 3.6 = 18.4.
    let s = two_rule_system();
    let e = s.evaluate(&[2.0]).unwrap();
    assert!(
        (e.outputs[0] - 18.4 / 5.0).abs() < 1e-12,
        "{}",
        e.outputs[0]
    );
    assert_eq!(e.fired_rules, 2);
    // Mirror symmetry: x = 8 gives 10 - 3.68.
    let m = s.evaluate(&[8.0]).unwrap();
    assert!((m.outputs[0] - (10.0 - 18.4 / 5.0)).abs() < 1e-12);
    // x = 0: only low fires, fully: centroid of the triangle (0,1)(10,0) = 10/3.
    let z = s.evaluate(&[0.0]).unwrap();
    assert!((z.outputs[0] - 10.0 / 3.0).abs() < 1e-12);
    assert_eq!(z.fired_rules, 1);
}

#[test]
fn explain_lists_fired_rules_strongest_first() {
    let s = two_rule_system();
    let e = s.explain(&[2.0]).unwrap();
    assert_eq!(e.fired.len(), 2);
    assert_eq!(e.fired[0].number, 1);
    assert!((e.fired[0].strength - 0.8).abs() < 1e-12);
    assert_eq!(e.fired[0].text, "if x is low then y is low");
    assert!((e.fired[1].strength - 0.2).abs() < 1e-12);
    assert_eq!(e.activations, vec![vec![0.8, 0.2]]);
}

#[test]
fn no_rule_fired_returns_the_default_with_a_warning() {
    let s = fcl::parse(
        "FUNCTION_BLOCK gap
         VAR_INPUT x : REAL; END_VAR
         VAR_OUTPUT y : REAL; END_VAR
         FUZZIFY x RANGE := (0 .. 10); TERM low := (0, 1) (3, 0); TERM high := (7, 0) (10, 1); END_FUZZIFY
         DEFUZZIFY y TERM a := (0, 0) (5, 1) (10, 0); METHOD : COG; DEFAULT := 2.5; END_DEFUZZIFY
         RULEBLOCK r RULE 1 : IF x IS low THEN y IS a; RULE 2 : IF x IS high THEN y IS a; END_RULEBLOCK
         END_FUNCTION_BLOCK",
    )
    .unwrap();
    let e = s.evaluate(&[5.0]).unwrap();
    assert_eq!(e.outputs, vec![2.5]);
    assert_eq!(e.fired_rules, 0);
    assert_eq!(e.warnings.len(), 1);
    assert!(e.warnings[0].contains("no rule fired"), "{}", e.warnings[0]);
    // Without DEFAULT the range midpoint is used (here the span of the terms, 0 .. 10).
    let text = fcl::write(&s).replace("DEFAULT := 2.5;", "");
    let no_default = fcl::parse(&text).unwrap();
    assert_eq!(no_default.evaluate(&[5.0]).unwrap().outputs, vec![5.0]);
    // And where a rule fires there is no warning.
    let ok = s.evaluate(&[1.0]).unwrap();
    assert!(ok.warnings.is_empty());
    assert!((ok.outputs[0] - 5.0).abs() < 1e-12);
}

#[test]
fn out_of_range_inputs_are_clamped_and_reported() {
    let s = two_rule_system();
    let e = s.evaluate(&[-3.0]).unwrap();
    assert_eq!(e.outputs, s.evaluate(&[0.0]).unwrap().outputs);
    assert_eq!(e.clamped.len(), 1);
    assert_eq!(e.clamped[0].input, "x");
    assert_eq!(e.clamped[0].given, -3.0);
    assert_eq!(e.clamped[0].used, 0.0);
    let hi = s.evaluate(&[12.5]).unwrap();
    assert_eq!(hi.clamped[0].used, 10.0);
    assert!(s.evaluate(&[10.0]).unwrap().clamped.is_empty());

    let d = decision::system();
    let e = d.evaluate(&[150.0, 50.0, -1.0, 50.0, 50.0]).unwrap();
    let names: Vec<&str> = e.clamped.iter().map(|c| c.input.as_str()).collect();
    assert_eq!(names, ["situation", "current_intensity"]);
    assert_eq!(
        e.outputs,
        d.evaluate(&[100.0, 50.0, 0.0, 50.0, 50.0]).unwrap().outputs
    );
}

#[test]
fn bad_inputs_are_errors() {
    let s = decision::system();
    assert_eq!(
        s.evaluate(&[1.0, 2.0]),
        Err(FuzzyError::WrongInputCount {
            expected: 5,
            given: 2
        })
    );
    match s.evaluate(&[50.0, f64::NAN, 50.0, 50.0, 50.0]) {
        Err(FuzzyError::NotFinite { input, .. }) => assert_eq!(input, "point_of_view"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        s.evaluate(&[50.0, 50.0, 50.0, f64::INFINITY, 50.0]),
        Err(FuzzyError::NotFinite { .. })
    ));
    let all = [
        ("situation", 50.0),
        ("point_of_view", 40.0),
        ("current_intensity", 30.0),
        ("camera_distance", 45.0),
        ("emotion", 75.0),
    ];
    assert_eq!(
        s.evaluate_named(&all).unwrap(),
        s.evaluate(&[50.0, 40.0, 30.0, 45.0, 75.0]).unwrap()
    );
    let mut reversed = all;
    reversed.reverse();
    assert_eq!(s.evaluate_named(&reversed), s.evaluate_named(&all));
    assert_eq!(
        s.evaluate_named(&[("mood", 1.0)]),
        Err(FuzzyError::UnknownInput("mood".into()))
    );
    assert_eq!(
        s.evaluate_named(&all[..4]),
        Err(FuzzyError::MissingInput("emotion".into()))
    );
    let mut twice = all.to_vec();
    twice.push(("emotion", 1.0));
    assert_eq!(
        s.evaluate_named(&twice),
        Err(FuzzyError::DuplicateInput("emotion".into()))
    );
}

#[test]
fn fcl_round_trip_on_random_systems() {
    let mut rng = Rng(7);
    for round in 0..200 {
        let s = random_system(&mut rng, round % 3 == 0);
        let text = fcl::write(&s);
        let again = fcl::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(again, s, "{text}");
        assert_eq!(fcl::write(&again), text);
    }
}

#[test]
fn rule_weights_scale_the_firing_strength() {
    let text = fcl::write(&two_rule_system()).replace(
        "RULE 2 : if x is high then y is high;",
        "RULE 2 : if x is high then y is high with 0.5;",
    );
    let s = fcl::parse(&text).unwrap();
    let e = s.explain(&[6.0]).unwrap();
    assert!((e.activations[0][1] - 0.3).abs() < 1e-12);
    assert!(fcl::write(&s).contains("with 0.5;"));
}

/// The same variable mirrored about its range centre and shifted by `shift`.
fn mirrored(v: &Variable, shift: f64) -> Variable {
    let (lo, hi) = v.range;
    let terms = v
        .terms
        .iter()
        .map(|t| {
            let mut pts: Vec<(f64, f64)> = t
                .membership
                .points()
                .iter()
                .map(|&(x, y)| (lo + hi - x + shift, y))
                .collect();
            pts.reverse();
            Term::new(t.name.clone(), Membership::from_points(pts).unwrap())
        })
        .collect();
    Variable::new(v.name.clone(), (lo + shift, hi + shift), terms)
}

#[test]
fn mirroring_and_shifting_a_system_mirrors_and_shifts_its_outputs() {
    let mut rng = Rng(0xfeed);
    for round in 0..100 {
        let s = random_system(&mut rng, round % 2 == 0);
        let shift = rng.range(-50.0, 50.0);
        let m = System::new(
            "mirror",
            s.inputs().iter().map(|v| mirrored(v, shift)).collect(),
            s.outputs().iter().map(|v| mirrored(v, -shift)).collect(),
            s.rules().to_vec(),
        )
        .unwrap();
        for _ in 0..5 {
            let x: Vec<f64> = s
                .inputs()
                .iter()
                .map(|v| rng.range(v.range.0, v.range.1))
                .collect();
            let mx: Vec<f64> = x
                .iter()
                .zip(s.inputs())
                .map(|(x, v)| v.range.0 + v.range.1 - x + shift)
                .collect();
            let a = s.evaluate(&x).unwrap();
            let b = m.evaluate(&mx).unwrap();
            assert_eq!(a.fired_rules, b.fired_rules);
            for ((za, zb), v) in a.outputs.iter().zip(&b.outputs).zip(s.outputs()) {
                let (lo, hi) = v.range;
                let expected = lo + hi - za - shift;
                assert!(
                    (zb - expected).abs() < 1e-9 * (hi - lo),
                    "{za} {zb} {expected}"
                );
            }
        }
    }
}
