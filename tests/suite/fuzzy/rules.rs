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

/// SPICE Tables 1 and 2 as printed (Andreas et al.; the italics of Table 2 dropped).
const PAPER_TABLE_1: [&str; 6] = [
    "IF c is Very Dark AND g is Very Dull AND s is Very Rough THEN Bouncing Percentage is Very Low",
    "IF c is Very Dark AND g is Very Dull AND s is Rather Rough THEN Bouncing Percentage is Very Low",
    "IF c is Dark AND g is Dull AND s is Rough THEN Bouncing Percentage is Low",
    "IF c is Light AND g is Normal AND s is Normal THEN Bouncing Percentage is Quite High",
    "IF c is Bright AND g is Normal AND s is Quite Smooth THEN Bouncing Percentage is High",
    "IF c is Very Bright AND g is Quite Glossy AND s is Very Smooth THEN Bouncing Percentage is Very High",
];
const PAPER_TABLE_2: [&str; 5] = [
    "IF s is Very Quiet AND p is High Angle AND i is Very Dark AND c is Medium Long Shot AND e is Very Sad THEN Needed Intensity is Very Dark AND Spot Angle is Quite Narrow",
    "IF s is Neutral AND p is Eye Level AND i is Neutral AND c is Close Up AND e is Sad THEN Needed Intensity is Dark AND Spot Angle is Neutral",
    "IF s is Crowded AND p is Eye Level AND i is Bright AND c is Medium Shot AND e is Neutral THEN Needed Intensity is Bright AND Spot Angle is Very Wide",
    "IF s is Quiet AND p is Bird View AND i is Very Bright AND c is Extreme Long Shot AND e is Neutral THEN Needed Intensity is Bright AND Spot Angle is Very Wide",
    "IF s is Very Quiet AND p is Eye Level AND i is Neutral AND c is Big Close Up AND e is Very Angry THEN Needed Intensity is Bright AND Spot Angle is Very Narrow",
];

/// A printed rule as (antecedent, consequent) term names, through the label map of
/// docs/rules.md ("Published rules and how their labels map"); other labels are the term
/// names in lower case with underscores.
fn paper_rule(text: &str) -> (Vec<String>, Vec<String>) {
    let name = |clause: &str| {
        let label = clause.split(" is ").nth(1).expect("'X is Label'");
        match label {
            "Light" | "Normal" => "neutral".to_string(),
            "Rather Rough" => "rough".to_string(),
            "Quite Smooth" => "smooth".to_string(),
            "Quite Glossy" => "glossy".to_string(),
            "Quite High" => "medium".to_string(),
            "Quite Narrow" => "narrow".to_string(),
            "Very Angry" => "very_sad".to_string(),
            other => other.to_lowercase().replace(' ', "_"),
        }
    };
    let (ifs, thens) = text
        .strip_prefix("IF ")
        .and_then(|t| t.split_once(" THEN "))
        .expect("IF ... THEN ...");
    (
        ifs.split(" AND ").map(name).collect(),
        thens.split(" AND ").map(name).collect(),
    )
}

/// Every rule of `s` by term names: (antecedent, consequent).
fn rules_by_name(s: &System) -> Vec<(Vec<String>, Vec<String>)> {
    s.rules()
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let ifs = r.antecedent.iter();
            let ifs = ifs.map(|c| s.inputs()[c.input].terms[c.term].name.clone());
            let thens =
                (0..s.outputs().len()).map(|o| s.outputs()[o].terms[term_of(s, k, o)].name.clone());
            (ifs.collect(), thens.collect())
        })
        .collect()
}

/// Position of a term in its variable's term list as docs/rules.md's table gives it.
fn rank(terms: &[&str], name: &str) -> i64 {
    terms
        .iter()
        .position(|t| *t == name)
        .unwrap_or_else(|| panic!("{name}")) as i64
}

/// The rule bases derived a second time, by name, from the formulas docs/rules.md states
/// ("How the generator scores a rule"), in integer arithmetic where the formula allows,
/// with the paper's printed rules (not the crate's tables of them) where they override.
/// Independent of `src/spice/rules.rs`: only the shipped systems are read.
#[test]
fn the_rule_bases_are_the_documented_formulas_and_the_papers_rules() {
    const FIVE: [&str; 5] = ["very_dark", "dark", "neutral", "bright", "very_bright"];
    const BOUNCE: [&str; 5] = ["very_low", "low", "medium", "high", "very_high"];
    const GLOSS: [&str; 5] = ["very_dull", "dull", "neutral", "glossy", "very_glossy"];
    const SMOOTH: [&str; 5] = ["very_rough", "rough", "neutral", "smooth", "very_smooth"];
    const SITUATION: [&str; 5] = ["very_quiet", "quiet", "neutral", "crowded", "very_crowded"];
    const VIEW: [&str; 5] = [
        "bird_view",
        "high_angle",
        "eye_level",
        "low_angle",
        "worm_view",
    ];
    const DISTANCE: [&str; 7] = [
        "extreme_long_shot",
        "long_shot",
        "medium_long_shot",
        "medium_shot",
        "close_up",
        "big_close_up",
        "extreme_close_up",
    ];
    const EMOTION: [&str; 5] = ["very_sad", "sad", "neutral", "happy", "very_happy"];
    const SPOT: [&str; 5] = ["very_narrow", "narrow", "neutral", "wide", "very_wide"];
    // Rounded to the nearest term, halves up, clamped to 0..4: `quarters` is 4 x score.
    let level = |quarters: i64| (quarters + 2).div_euclid(4).clamp(0, 4) as usize;
    // The linear albedo of the grey at the colour term's peak (IEC 61966-2-1 decoding).
    let albedo = |c: i64| {
        let v = c as f64 / 4.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };

    let check = |s: &System, paper: &[&str], derive: &dyn Fn(&[String]) -> Vec<String>| {
        let printed: Vec<_> = paper.iter().map(|t| paper_rule(t)).collect();
        let mut overridden = 0;
        let mut found = 0;
        for (ifs, thens) in rules_by_name(s) {
            let want = match printed.iter().find(|(p, _)| *p == ifs) {
                Some((_, published)) => {
                    found += 1;
                    if *published != derive(&ifs) {
                        overridden += 1;
                    }
                    published.clone()
                }
                None => derive(&ifs),
            };
            assert_eq!(thens, want, "IF {ifs:?}");
        }
        assert_eq!(found, paper.len(), "every printed rule is in the rule base");
        overridden
    };

    let bounce = |t: &[String]| {
        let (c, g, sm) = (
            rank(&FIVE, &t[0]),
            rank(&GLOSS, &t[1]),
            rank(&SMOOTH, &t[2]),
        );
        let score = 4.0 * albedo(c) + (g + sm) as f64 / 6.0;
        vec![BOUNCE[(score + 0.5).floor().clamp(0.0, 4.0) as usize].to_string()]
    };
    // docs/rules.md: the formula reproduces all six Table 1 rules.
    assert_eq!(check(bounce::system(), &PAPER_TABLE_1, &bounce), 0);

    let decision = |t: &[String]| {
        let (s, p, i) = (
            rank(&SITUATION, &t[0]),
            rank(&VIEW, &t[1]),
            rank(&FIVE, &t[2]),
        );
        let (c, e) = (rank(&DISTANCE, &t[3]), rank(&EMOTION, &t[4]));
        // 2 + 0.5 (i - 2) + 0.5 (e - 2) + 0.25 (s - 2) - 0.25 max(p - 2, 0), times 4.
        let need = 8 + 2 * (i - 2) + 2 * (e - 2) + (s - 2) - (p - 2).max(0);
        // 2 + 0.5 (3 - c) + 0.5 (s - 2) + 0.25 (e - 2) + 0.25 (2 - p), times 4.
        let spot = 8 + 2 * (3 - c) + 2 * (s - 2) + (e - 2) + (2 - p);
        vec![FIVE[level(need)].to_string(), SPOT[level(spot)].to_string()]
    };
    // docs/rules.md's table: T2.2, T2.3 and T2.5 disagree with the scoring (T2.1 and T2.4
    // do not).
    assert_eq!(check(decision::system(), &PAPER_TABLE_2, &decision), 3);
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

/// The rules that fire at `x` and their strengths, worked out by hand from the term peaks
/// of docs/rules.md (uniform triangles crossing at 0.5: a term's degree is
/// `1 - |x - peak| / spacing`), against the engine's explanation, and each output term's
/// clip level (the strongest fired rule concluding it).
fn fires_as_the_partitions_say(s: &System, x: &[f64]) {
    let degrees: Vec<Vec<(usize, f64)>> = s
        .inputs()
        .iter()
        .zip(x)
        .map(|(v, &x)| {
            let (lo, hi) = v.range;
            let spacing = (hi - lo) / (v.terms.len() - 1) as f64;
            (0..v.terms.len())
                .map(|k| (k, 1.0 - (x - (lo + spacing * k as f64)).abs() / spacing))
                .filter(|&(_, d)| d > 1e-12)
                .collect()
        })
        .collect();
    // Every combination of active terms is a rule that fires, with the least degree.
    let mut want: Vec<(usize, f64)> = vec![(0, 1.0)];
    let mut stride = 1;
    for (i, active) in degrees.iter().enumerate().rev() {
        want = want
            .iter()
            .flat_map(|&(cell, strength)| {
                active
                    .iter()
                    .map(move |&(k, d)| (cell + k * stride, strength.min(d)))
            })
            .collect();
        stride *= s.inputs()[i].terms.len();
    }
    let e = s.explain(x).unwrap();
    assert_eq!(e.evaluation.fired_rules, want.len(), "{x:?}");
    assert!(e.evaluation.warnings.is_empty() && e.evaluation.clamped.is_empty());
    // Rule k of the shipped (complete, ordered) bases is antecedent cell k.
    let mut got: Vec<(usize, f64)> = e.fired.iter().map(|f| (f.index, f.strength)).collect();
    got.sort_by_key(|g| g.0);
    want.sort_by_key(|w| w.0);
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g.0, w.0, "{x:?}: fired {got:?}, want {want:?}");
        assert!(
            (g.1 - w.1).abs() < 1e-9,
            "{x:?}: rule {} strength {} vs {}",
            g.0,
            g.1,
            w.1
        );
    }
    for (o, clips) in e.activations.iter().enumerate() {
        for (term, &clip) in clips.iter().enumerate() {
            let strongest = want
                .iter()
                .filter(|&&(k, _)| term_of(s, k, o) == term)
                .map(|w| w.1)
                .fold(0.0, f64::max);
            assert!((clip - strongest).abs() < 1e-9, "output {o} term {term}");
        }
    }
}

#[test]
fn papers_scene_2_fires_the_rules_the_partitions_give() {
    // Table 11 (char_rabbit, emotion 75) and Table 6. The paper's own numbers (5.12,
    // 15.6973) come from membership functions it does not publish, so they cannot be
    // matched (docs/rules.md); what the shipped partitions give is checked by hand instead:
    // situation 50 and emotion 75 sit on a peak, the other three between two, so 8 rules
    // fire in each system.
    fires_as_the_partitions_say(decision::system(), &[50.0, 40.0, 30.0, 45.0, 75.0]);
    fires_as_the_partitions_say(bounce::system(), &[82.473, 65.0, 60.0]);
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
