//! The documented generator of the two SPICE rule bases (`rules/bounce.fcl`,
//! `rules/decision.fcl`).
//!
//! The paper (Andreas et al., SPICE, Section 3.2-3.3) uses 125 and 4,375 rules but
//! publishes only examples: Table 1 (6 bounce rules) and Table 2 (5 decision rules). The
//! other rules come from scoring functions written down here and argued in
//! `docs/rules.md`; a published rule overrides the generated consequent of its
//! antecedent. Term sets are uniform overlapping triangles with shoulders at the ends
//! ([`uniform_partition`]); the paper's membership figures are missing.
//!
//! Regenerate the shipped files with `cargo run --features generators --bin gen-rules`.

use crate::fuzzy::{self, uniform_partition, Clause, Consequent, Rule, System, Term, Variable};

/// A linguistic variable of the SPICE systems: name, range and term names, in order.
#[derive(Debug, Clone, Copy)]
pub struct TermSet {
    /// The variable's name in the FCL (`colour`, `needed_intensity`, ...).
    pub name: &'static str,
    /// Its universe of discourse, (low, high).
    pub range: (f64, f64),
    /// Its term names, low to high.
    pub terms: &'static [&'static str],
}

const FIVE_LEVELS: [&str; 5] = ["very_dark", "dark", "neutral", "bright", "very_bright"];

/// FIS 1 inputs: surface colour (grey level 0-255), gloss (0-100), smoothness (0-100).
pub const BOUNCE_INPUTS: [TermSet; 3] = [
    TermSet {
        name: "colour",
        range: (0.0, 255.0),
        terms: &FIVE_LEVELS,
    },
    TermSet {
        name: "gloss",
        range: (0.0, 100.0),
        terms: &["very_dull", "dull", "neutral", "glossy", "very_glossy"],
    },
    TermSet {
        name: "smoothness",
        range: (0.0, 100.0),
        terms: &["very_rough", "rough", "neutral", "smooth", "very_smooth"],
    },
];

/// FIS 1 output: the bounce (reflected-light) percentage, 0-100.
pub const BOUNCE_OUTPUT: TermSet = TermSet {
    name: "bounce",
    range: (0.0, 100.0),
    terms: &["very_low", "low", "medium", "high", "very_high"],
};

/// FIS 2 inputs, all 0-100: situation, point of view, current intensity, camera distance
/// (seven shot sizes, long to close), emotion (sad/angry to happy/calm).
pub const DECISION_INPUTS: [TermSet; 5] = [
    TermSet {
        name: "situation",
        range: (0.0, 100.0),
        terms: &["very_quiet", "quiet", "neutral", "crowded", "very_crowded"],
    },
    TermSet {
        name: "point_of_view",
        range: (0.0, 100.0),
        terms: &[
            "bird_view",
            "high_angle",
            "eye_level",
            "low_angle",
            "worm_view",
        ],
    },
    TermSet {
        name: "current_intensity",
        range: (0.0, 100.0),
        terms: &FIVE_LEVELS,
    },
    TermSet {
        name: "camera_distance",
        range: (0.0, 100.0),
        terms: &[
            "extreme_long_shot",
            "long_shot",
            "medium_long_shot",
            "medium_shot",
            "close_up",
            "big_close_up",
            "extreme_close_up",
        ],
    },
    TermSet {
        name: "emotion",
        range: (0.0, 100.0),
        terms: &["very_sad", "sad", "neutral", "happy", "very_happy"],
    },
];

/// FIS 2 outputs: needed intensity (0-20, Unity intensity units on the surface) and spot
/// angle (0-180 degrees, full cone angle as Unity's spotAngle).
pub const DECISION_OUTPUTS: [TermSet; 2] = [
    TermSet {
        name: "needed_intensity",
        range: (0.0, 20.0),
        terms: &FIVE_LEVELS,
    },
    TermSet {
        name: "spot_angle",
        range: (0.0, 180.0),
        terms: &["very_narrow", "narrow", "neutral", "wide", "very_wide"],
    },
];

/// A rule printed in the paper, mapped onto this crate's term names.
#[derive(Debug, Clone, Copy)]
pub struct PublishedRule {
    /// 1 for Table 1 (bounce FIS), 2 for Table 2 (decision FIS).
    pub table: u8,
    /// The rule's number in its table, 1-based.
    pub number: u8,
    /// Term index per input, in declared order.
    pub antecedent: &'static [usize],
    /// Term index per output, in declared order.
    pub consequent: &'static [usize],
    /// The rule as printed.
    pub paper: &'static str,
}

/// SPICE Table 1, mapped: "Rather Rough" = rough, "Light" = neutral colour (it sits
/// between Dark and Bright in the table's order), "Normal" = neutral, "Quite Smooth" =
/// smooth, "Quite Glossy" = glossy, "Quite High" = medium (between Low and High).
pub const TABLE_1: [PublishedRule; 6] = [
    PublishedRule { table: 1, number: 1, antecedent: &[0, 0, 0], consequent: &[0],
        paper: "IF c is Very Dark AND g is Very Dull AND s is Very Rough THEN Bouncing Percentage is Very Low" },
    PublishedRule { table: 1, number: 2, antecedent: &[0, 0, 1], consequent: &[0],
        paper: "IF c is Very Dark AND g is Very Dull AND s is Rather Rough THEN Bouncing Percentage is Very Low" },
    PublishedRule { table: 1, number: 3, antecedent: &[1, 1, 1], consequent: &[1],
        paper: "IF c is Dark AND g is Dull AND s is Rough THEN Bouncing Percentage is Low" },
    PublishedRule { table: 1, number: 4, antecedent: &[2, 2, 2], consequent: &[2],
        paper: "IF c is Light AND g is Normal AND s is Normal THEN Bouncing Percentage is Quite High" },
    PublishedRule { table: 1, number: 5, antecedent: &[3, 2, 3], consequent: &[3],
        paper: "IF c is Bright AND g is Normal AND s is Quite Smooth THEN Bouncing Percentage is High" },
    PublishedRule { table: 1, number: 6, antecedent: &[4, 3, 4], consequent: &[4],
        paper: "IF c is Very Bright AND g is Quite Glossy AND s is Very Smooth THEN Bouncing Percentage is Very High" },
];

/// SPICE Table 2, mapped: "Quite Narrow" = narrow, "Very Angry" = very_sad (the paper's
/// term is "very sad/angry").
pub const TABLE_2: [PublishedRule; 5] = [
    PublishedRule { table: 2, number: 1, antecedent: &[0, 1, 0, 2, 0], consequent: &[0, 1],
        paper: "IF s is Very Quiet AND p is High Angle AND i is Very Dark AND c is Medium Long Shot AND e is Very Sad THEN Needed Intensity is Very Dark AND Spot Angle is Quite Narrow" },
    PublishedRule { table: 2, number: 2, antecedent: &[2, 2, 2, 4, 1], consequent: &[1, 2],
        paper: "IF s is Neutral AND p is Eye Level AND i is Neutral AND c is Close Up AND e is Sad THEN Needed Intensity is Dark AND Spot Angle is Neutral" },
    PublishedRule { table: 2, number: 3, antecedent: &[3, 2, 3, 3, 2], consequent: &[3, 4],
        paper: "IF s is Crowded AND p is Eye Level AND i is Bright AND c is Medium Shot AND e is Neutral THEN Needed Intensity is Bright AND Spot Angle is Very Wide" },
    PublishedRule { table: 2, number: 4, antecedent: &[1, 0, 4, 0, 2], consequent: &[3, 4],
        paper: "IF s is Quiet AND p is Bird View AND i is Very Bright AND c is Extreme Long Shot AND e is Neutral THEN Needed Intensity is Bright AND Spot Angle is Very Wide" },
    PublishedRule { table: 2, number: 5, antecedent: &[0, 2, 2, 5, 0], consequent: &[3, 0],
        paper: "IF s is Very Quiet AND p is Eye Level AND i is Neutral AND c is Big Close Up AND e is Very Angry THEN Needed Intensity is Bright AND Spot Angle is Very Narrow" },
];

/// Rounds a score on the 0..4 term scale to a term index (halves round up).
fn level(score: f64) -> usize {
    (score + 0.5).floor().clamp(0.0, 4.0) as usize
}

/// Bounce FIS consequent (0 very_low .. 4 very_high) for term indices (colour, gloss,
/// smoothness), each 0..4.
///
/// Colour sets the diffuse share: the linear albedo of the grey at the colour term's peak
/// (grey `255 k / 4`), scaled to the 0..4 output scale (albedo 1 = very_high). Grey levels
/// are sRGB-encoded, so mid grey 127.5 reflects only 21 % (the paper's photometer
/// experiment, Fig. 6, found colour the dominant factor). Gloss and smoothness add the
/// specular share that Table 1 credits, one sixth of a step per term each:
/// `score = 4 albedo(c) + (g + s) / 6`, so gloss and smoothness together lift a surface by
/// at most 1 1/3 steps (a black surface never bounces more than "low"). This reproduces
/// all six Table 1 rules without overrides.
pub fn bounce_score(colour: usize, gloss: usize, smoothness: usize) -> usize {
    // The linear reflectance of the encoded grey: what a photometer measures off it.
    let albedo = crate::common::colour::srgb_to_linear_f64(colour as f64 / 4.0);
    level(4.0 * albedo + (gloss + smoothness) as f64 / 6.0)
}

/// Decision FIS needed-intensity consequent (0 very_dark .. 4 very_bright) for term indices
/// (situation 0..4, point of view 0..4, current intensity 0..4, camera distance 0..6,
/// emotion 0..4). See docs/rules.md for the reasoning behind each weight; in short, the
/// added light keeps the scene's established key (the published rules pair a very dark
/// scene with a very dark need and bright scenes with bright needs), mood moves it towards
/// low key (sad/angry) or high key (happy/calm), crowds need more light to read, and low
/// angles are kept dimmer for drama. Shot size does not change the level on the surface
/// (it changes the cone: see [`spot_angle_score`]).
pub fn needed_intensity_score(s: usize, p: usize, i: usize, _c: usize, e: usize) -> usize {
    let (s, p, i, e) = (s as f64, p as f64, i as f64, e as f64);
    let score = 2.0
        + 0.5 * (i - 2.0) // keep the scene's key: dark scenes stay dark, bright ones bright
        + 0.5 * (e - 2.0) // mood: sad/angry is low-key, happy/calm high-key
        + 0.25 * (s - 2.0) // crowded scenes need more light to read; quiet ones stay dim
        - 0.25 * (p - 2.0).max(0.0); // low angles and worm views: dramatic, dimmer
    level(score)
}

/// Decision FIS spot-angle consequent (0 very_narrow .. 4 very_wide), same arguments.
pub fn spot_angle_score(s: usize, p: usize, _i: usize, c: usize, e: usize) -> usize {
    let (s, p, c, e) = (s as f64, p as f64, c as f64, e as f64);
    let score = 2.0
        + 0.5 * (3.0 - c) // wide shots cover more of the set: wider cones; close-ups narrow
        + 0.5 * (s - 2.0) // crowded scenes need wide coverage, quiet ones a pool of light
        + 0.25 * (e - 2.0) // sad/angry moods want tight dramatic pools of light
        + 0.25 * (2.0 - p); // high angles and bird views see the floor around: wider pools
    level(score)
}

fn variable(t: &TermSet) -> Variable {
    // The term sets are constants with at least two terms and lo < hi, so the partition
    // always exists; an empty term list would make System::new report the problem.
    let shapes = uniform_partition(t.range.0, t.range.1, t.terms.len()).unwrap_or_default();
    Variable::new(
        t.name,
        t.range,
        t.terms
            .iter()
            .zip(shapes)
            .map(|(n, m)| Term::new(*n, m))
            .collect(),
    )
}

/// All term-index tuples of `sizes`, first input slowest.
fn tuples(sizes: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]];
    for &n in sizes {
        out = out
            .into_iter()
            .flat_map(|t| {
                (0..n).map(move |k| {
                    let mut u = t.clone();
                    u.push(k);
                    u
                })
            })
            .collect();
    }
    out
}

fn generate(
    name: &str,
    inputs: &[TermSet],
    outputs: &[TermSet],
    published: &[PublishedRule],
    score: impl Fn(&[usize]) -> Vec<usize>,
) -> Result<System, fuzzy::FuzzyError> {
    let sizes: Vec<usize> = inputs.iter().map(|t| t.terms.len()).collect();
    let rules = tuples(&sizes)
        .into_iter()
        .enumerate()
        .map(|(k, tuple)| {
            let cons = published
                .iter()
                .find(|p| p.antecedent == tuple.as_slice())
                .map_or_else(|| score(&tuple), |p| p.consequent.to_vec());
            Rule {
                number: k + 1,
                antecedent: tuple
                    .iter()
                    .enumerate()
                    .map(|(input, &term)| Clause {
                        input,
                        term,
                        negated: false,
                    })
                    .collect(),
                consequent: cons
                    .iter()
                    .enumerate()
                    .map(|(output, &term)| Consequent { output, term })
                    .collect(),
                weight: 1.0,
            }
        })
        .collect();
    System::new(
        name,
        inputs.iter().map(variable).collect(),
        outputs.iter().map(variable).collect(),
        rules,
    )
}

/// The bounce FIS (FIS 1) as the generator builds it: 125 rules.
pub fn bounce_system() -> Result<System, fuzzy::FuzzyError> {
    generate("bounce", &BOUNCE_INPUTS, &[BOUNCE_OUTPUT], &TABLE_1, |t| {
        vec![bounce_score(t[0], t[1], t[2])]
    })
}

/// The decision FIS (FIS 2) as the generator builds it: 4,375 rules.
pub fn decision_system() -> Result<System, fuzzy::FuzzyError> {
    generate(
        "decision",
        &DECISION_INPUTS,
        &DECISION_OUTPUTS,
        &TABLE_2,
        |t| {
            vec![
                needed_intensity_score(t[0], t[1], t[2], t[3], t[4]),
                spot_angle_score(t[0], t[1], t[2], t[3], t[4]),
            ]
        },
    )
}

/// Parses a rule base embedded in the binary. The shipped files are generated and tested
/// (`tests/suite/fuzzy/rules.rs`), so a failure here is a build defect, not bad user input.
pub(crate) fn parse_embedded(fcl: &str, file: &str) -> System {
    match fuzzy::fcl::parse(fcl) {
        Ok(s) => s,
        Err(e) => panic!("the embedded {file} is invalid: {e}"),
    }
}

fn header(what: &str, published: &[PublishedRule]) -> String {
    let mut h = format!(
        "(* SPICE {what}. Generated by src/spice/rules.rs; do not edit by hand:\n   \
         regenerate with `cargo run --features generators --bin gen-rules`. Reasoning: docs/rules.md.\n   \
         Mamdani: AND = min, implication = min, aggregation = max, exact centroid.\n   \
         Published rules (they override the generated consequent of their antecedent):\n"
    );
    for p in published {
        h.push_str(&format!(
            "     Table {} rule {}: {}\n",
            p.table, p.number, p.paper
        ));
    }
    h.push_str("*)\n");
    h
}

/// The text of `rules/bounce.fcl`.
pub fn bounce_fcl() -> Result<String, fuzzy::FuzzyError> {
    Ok(header("FIS 1 (bounce)", &TABLE_1) + &fuzzy::fcl::write(&bounce_system()?))
}

/// The text of `rules/decision.fcl`.
pub fn decision_fcl() -> Result<String, fuzzy::FuzzyError> {
    Ok(header("FIS 2 (decision)", &TABLE_2) + &fuzzy::fcl::write(&decision_system()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_rounds_halves_up_and_clamps() {
        assert_eq!(level(-1.0), 0);
        assert_eq!(level(0.49), 0);
        assert_eq!(level(0.5), 1);
        assert_eq!(level(3.5), 4);
        assert_eq!(level(9.0), 4);
    }
}
