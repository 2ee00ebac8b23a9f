//! The shipped SPICE rule bases: they parse, have the paper's rule counts, contain the
//! published example rules, match the generator, and behave sensibly.

use elumination::fuzzy::{fcl, System};
use elumination::spice::{bounce, decision, rules};

fn term_of(s: &System, rule: usize, output: usize) -> usize {
    s.rules()[rule]
        .consequent
        .iter()
        .find(|c| c.output == output)
        .map(|c| c.term)
        .expect("every shipped rule has a consequent for every output")
}

/// The rule whose antecedent is exactly `tuple` (term index per input).
fn rule_for(s: &System, tuple: &[usize]) -> Option<usize> {
    s.rules().iter().position(|r| {
        r.antecedent.len() == tuple.len()
            && r.antecedent
                .iter()
                .all(|c| !c.negated && tuple[c.input] == c.term)
    })
}

#[test]
fn embedded_rule_bases_parse_with_the_papers_rule_counts() {
    let b = bounce::system();
    assert_eq!(b.rule_count(), 125);
    assert_eq!(b.input_names(), ["colour", "gloss", "smoothness"]);
    assert_eq!(b.output_names(), ["bounce"]);
    let d = decision::system();
    assert_eq!(d.rule_count(), 4375);
    assert_eq!(
        d.input_names(),
        [
            "situation",
            "point_of_view",
            "current_intensity",
            "camera_distance",
            "emotion"
        ]
    );
    assert_eq!(d.output_names(), ["needed_intensity", "spot_angle"]);
    assert_eq!(d.inputs()[3].terms.len(), 7);
    assert_eq!(d.outputs()[0].range, (0.0, 20.0));
    assert_eq!(d.outputs()[1].range, (0.0, 180.0));
    assert!(b.is_indexed() && d.is_indexed());
}

#[test]
fn committed_fcl_files_match_the_generator() {
    let hint = "rules/*.fcl is out of date with src/spice/rules.rs: run `cargo run --features generators --bin gen-rules` and commit the result";
    assert!(bounce::FCL == rules::bounce_fcl().unwrap(), "{hint}");
    assert!(decision::FCL == rules::decision_fcl().unwrap(), "{hint}");
    assert_eq!(*bounce::system(), rules::bounce_system().unwrap());
    assert_eq!(*decision::system(), rules::decision_system().unwrap());
}

#[test]
fn every_term_combination_has_exactly_one_rule() {
    for s in [bounce::system(), decision::system()] {
        let sizes: Vec<usize> = s.inputs().iter().map(|v| v.terms.len()).collect();
        let cells: usize = sizes.iter().product();
        assert_eq!(s.rule_count(), cells);
        let mut seen = vec![false; cells];
        for r in s.rules() {
            assert_eq!(r.antecedent.len(), sizes.len());
            let mut cell = 0;
            for (i, c) in r.antecedent.iter().enumerate() {
                assert_eq!(c.input, i);
                cell = cell * sizes[i] + c.term;
            }
            assert!(!seen[cell], "two rules share an antecedent");
            seen[cell] = true;
            assert_eq!(r.consequent.len(), s.outputs().len());
        }
    }
}

#[test]
fn published_table_1_rules_are_in_the_bounce_rule_base() {
    let s = bounce::system();
    let idx = |v: usize, name: &str| s.inputs()[v].term_index(name).unwrap();
    let check = |tuple: [usize; 3], out: &str| {
        let r = rule_for(s, &tuple).unwrap();
        assert_eq!(
            s.outputs()[0].terms[term_of(s, r, 0)].name,
            out,
            "{tuple:?}"
        );
    };
    // By name, as mapped in docs/rules.md.
    check(
        [
            idx(0, "very_dark"),
            idx(1, "very_dull"),
            idx(2, "very_rough"),
        ],
        "very_low",
    );
    check(
        [idx(0, "very_dark"), idx(1, "very_dull"), idx(2, "rough")],
        "very_low",
    );
    check([idx(0, "dark"), idx(1, "dull"), idx(2, "rough")], "low");
    check(
        [idx(0, "neutral"), idx(1, "neutral"), idx(2, "neutral")],
        "medium",
    );
    check(
        [idx(0, "bright"), idx(1, "neutral"), idx(2, "smooth")],
        "high",
    );
    check(
        [
            idx(0, "very_bright"),
            idx(1, "glossy"),
            idx(2, "very_smooth"),
        ],
        "very_high",
    );
    for p in rules::TABLE_1 {
        let r = rule_for(s, p.antecedent).unwrap();
        assert_eq!(term_of(s, r, 0), p.consequent[0]);
    }
}

#[test]
fn published_table_2_rules_are_in_the_decision_rule_base() {
    let s = decision::system();
    let check = |names: [&str; 5], need: &str, spot: &str| {
        let tuple: Vec<usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| s.inputs()[i].term_index(n).unwrap())
            .collect();
        let r = rule_for(s, &tuple).unwrap();
        assert_eq!(
            s.outputs()[0].terms[term_of(s, r, 0)].name,
            need,
            "{names:?}"
        );
        assert_eq!(
            s.outputs()[1].terms[term_of(s, r, 1)].name,
            spot,
            "{names:?}"
        );
    };
    check(
        [
            "very_quiet",
            "high_angle",
            "very_dark",
            "medium_long_shot",
            "very_sad",
        ],
        "very_dark",
        "narrow",
    );
    check(
        ["neutral", "eye_level", "neutral", "close_up", "sad"],
        "dark",
        "neutral",
    );
    check(
        ["crowded", "eye_level", "bright", "medium_shot", "neutral"],
        "bright",
        "very_wide",
    );
    check(
        [
            "quiet",
            "bird_view",
            "very_bright",
            "extreme_long_shot",
            "neutral",
        ],
        "bright",
        "very_wide",
    );
    check(
        [
            "very_quiet",
            "eye_level",
            "neutral",
            "big_close_up",
            "very_sad",
        ],
        "bright",
        "very_narrow",
    );
    for p in rules::TABLE_2 {
        let r = rule_for(s, p.antecedent).unwrap();
        assert_eq!(term_of(s, r, 0), p.consequent[0]);
        assert_eq!(term_of(s, r, 1), p.consequent[1]);
    }
}

#[test]
fn published_rules_override_the_scoring_only_where_they_disagree() {
    // The rule base equals the scoring functions everywhere except at published antecedents.
    let s = decision::system();
    let mut overridden = 0;
    for (k, r) in s.rules().iter().enumerate() {
        let t: Vec<usize> = r.antecedent.iter().map(|c| c.term).collect();
        let scored = [
            rules::needed_intensity_score(t[0], t[1], t[2], t[3], t[4]),
            rules::spot_angle_score(t[0], t[1], t[2], t[3], t[4]),
        ];
        let got = [term_of(s, k, 0), term_of(s, k, 1)];
        if got != scored {
            overridden += 1;
            assert!(
                rules::TABLE_2.iter().any(|p| p.antecedent == t.as_slice()),
                "rule {k}"
            );
        }
    }
    assert!(overridden <= rules::TABLE_2.len());
    let b = bounce::system();
    for (k, r) in b.rules().iter().enumerate() {
        let t: Vec<usize> = r.antecedent.iter().map(|c| c.term).collect();
        if term_of(b, k, 0) != rules::bounce_score(t[0], t[1], t[2]) {
            assert!(rules::TABLE_1.iter().any(|p| p.antecedent == t.as_slice()));
        }
    }
}

#[test]
fn shipped_fcl_round_trips() {
    for s in [bounce::system(), decision::system()] {
        let again = fcl::parse(&fcl::write(s)).unwrap();
        assert_eq!(&again, s);
    }
}

#[test]
fn brighter_glossier_smoother_surfaces_bounce_more() {
    let b = bounce::system();
    // The rule table is non-decreasing along every input.
    for k in 0..b.rule_count() {
        let t: Vec<usize> = b.rules()[k].antecedent.iter().map(|c| c.term).collect();
        for i in 0..3 {
            if t[i] < 4 {
                let mut u = t.clone();
                u[i] += 1;
                let up = rule_for(b, &u).unwrap();
                assert!(term_of(b, up, 0) >= term_of(b, k, 0), "{t:?} -> {u:?}");
            }
        }
    }
    // At the term peaks one rule fires alone, so the crisp output is monotonic there.
    let at = |c: f64, g: f64, s: f64| b.evaluate(&[c, g, s]).unwrap().outputs[0];
    let peaks = |v: usize| -> Vec<f64> {
        let (lo, hi) = b.inputs()[v].range;
        (0..5).map(|k| lo + (hi - lo) * k as f64 / 4.0).collect()
    };
    for &g in &peaks(1) {
        for &s in &peaks(2) {
            let v: Vec<f64> = peaks(0).iter().map(|&c| at(c, g, s)).collect();
            assert!(v.windows(2).all(|w| w[1] >= w[0]), "g {g} s {s}: {v:?}");
        }
    }
    // Between peaks Mamdani COG may dip slightly (docs/fuzzy.md), but never by much.
    let mut worst: f64 = 0.0;
    for gi in 0..=10 {
        for si in 0..=10 {
            let (g, s) = (gi as f64 * 10.0, si as f64 * 10.0);
            let mut last = at(0.0, g, s);
            for k in 1..=51 {
                let v = at(k as f64 * 5.0, g, s);
                worst = worst.max(last - v);
                last = v;
            }
        }
    }
    assert!(worst < 1.0, "largest dip along colour {worst}");
    assert!(at(255.0, 100.0, 100.0) > 80.0);
    assert!(at(0.0, 0.0, 0.0) < 20.0);
    assert!(at(200.0, 80.0, 80.0) > at(60.0, 20.0, 20.0) + 30.0);
}

#[test]
fn decision_outputs_follow_the_documented_tendencies() {
    let d = decision::system();
    let at = |x: [f64; 5]| d.evaluate(&x).unwrap().outputs;
    // Mood raises the needed intensity...
    let sad = at([75.0, 50.0, 50.0, 50.0, 0.0])[0];
    let happy = at([75.0, 50.0, 50.0, 50.0, 100.0])[0];
    assert!(happy > sad + 4.0, "{sad} {happy}");
    // ... the added light keeps the scene's key ...
    let dark = at([75.0, 50.0, 0.0, 50.0, 50.0])[0];
    let bright = at([75.0, 50.0, 100.0, 50.0, 50.0])[0];
    assert!(bright > dark + 4.0, "{dark} {bright}");
    // ... crowds need more light than quiet scenes, low angles are dimmer ...
    let quiet = at([0.0, 50.0, 50.0, 50.0, 50.0])[0];
    let crowd = at([100.0, 50.0, 50.0, 50.0, 50.0])[0];
    assert!(crowd > quiet + 2.0, "{quiet} {crowd}");
    let eye = at([50.0, 50.0, 50.0, 50.0, 75.0])[0];
    let worm = at([50.0, 100.0, 50.0, 50.0, 75.0])[0];
    assert!(eye > worm + 2.0, "{eye} {worm}");
    // ... close-ups want narrower spots than long shots, crowds wider than quiet scenes.
    let long = at([50.0, 50.0, 50.0, 0.0, 50.0])[1];
    let close = at([50.0, 50.0, 50.0, 100.0, 50.0])[1];
    assert!(long > close + 60.0, "{long} {close}");
    let quiet = at([0.0, 50.0, 50.0, 50.0, 75.0])[1];
    let crowded = at([100.0, 50.0, 50.0, 50.0, 75.0])[1];
    assert!(crowded > quiet + 40.0, "{quiet} {crowded}");
}

#[test]
fn papers_scene_2_gives_defined_outputs_in_range() {
    // Table 11 (char_rabbit, emotion 75) and Table 6; the paper's own numbers (5.12,
    // 15.6973) come from membership functions it does not publish (docs/rules.md).
    let d = decision::evaluate(50.0, 40.0, 30.0, 45.0, 75.0).unwrap();
    assert!(d.warnings.is_empty() && d.clamped.is_empty());
    assert!(d.fired_rules >= 1 && d.fired_rules <= 32);
    assert!((0.0..=20.0).contains(&d.outputs[0]));
    assert!((0.0..=180.0).contains(&d.outputs[1]));
    let b = bounce::evaluate(82.473, 65.0, 60.0).unwrap();
    assert_eq!(b.fired_rules, 8);
    // A dark grey reflects little however glossy and smooth: mostly "low" (centroid 25 %),
    // partly "medium". The paper's 15.6973 % needs its unpublished membership functions.
    assert!(
        b.outputs[0] > 25.0 && b.outputs[0] < 40.0,
        "{}",
        b.outputs[0]
    );
    let e = bounce::system().explain(&[82.473, 65.0, 60.0]).unwrap();
    assert!(e.activations[0][1] > e.activations[0][2]);
}

#[test]
fn the_scoring_reproduces_most_published_rules_on_its_own() {
    // docs/rules.md: the scoring functions were chosen to agree with the published
    // examples where a simple monotone reading can; the rest are overrides.
    for p in rules::TABLE_1 {
        let a = p.antecedent;
        assert_eq!(
            rules::bounce_score(a[0], a[1], a[2]),
            p.consequent[0],
            "Table 1 rule {}",
            p.number
        );
    }
    let agree = |f: fn(usize, usize, usize, usize, usize) -> usize, out: usize| {
        rules::TABLE_2
            .iter()
            .filter(|p| {
                let a = p.antecedent;
                f(a[0], a[1], a[2], a[3], a[4]) == p.consequent[out]
            })
            .count()
    };
    assert_eq!(agree(rules::needed_intensity_score, 0), 3);
    assert_eq!(agree(rules::spot_angle_score, 1), 3);
}
