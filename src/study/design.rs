//! A study's design: `study.json` (the image sets, the fillers, the mood categories with
//! their adjectives, the Likert labels and the queries) and the orderings of the queries.
//!
//! The defaults are E-Lumination's (§4): six categories after Hevner's adjective circle,
//! each listed with its adjectives, rated on the five-point Likert scale "Strongly
//! disagree" … "Strongly agree". `study.json` may be edited (the wording, the adjectives,
//! the consent text) before the study is served; the parts answers are stored against
//! (image names, category names, the queries) are then frozen ([`Study::fingerprint`]).

use super::StudyError;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, HashSet};

/// The `format` of a `study.json` this version writes and reads.
pub const FORMAT: &str = "elum-study/1";

/// A mood category: its name (the ratings' `category` column) and the adjectives shown.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Category {
    /// The category's name: the ratings' `category` column, and the heading shown.
    pub name: String,
    /// The adjectives shown under its name.
    pub adjectives: Vec<String>,
}

/// The paper's six categories (E-Lumination §4, after Hevner's adjective circle), each named
/// by its first adjective.
pub fn paper_categories() -> Vec<Category> {
    const LISTS: [&[&str]; 6] = [
        &[
            "Sad",
            "Tragic",
            "Melancholic",
            "Depressing",
            "Gloomy",
            "Dark",
        ],
        &["Dreamy", "Imaginary", "Tender", "Sentimental", "Longing"],
        &["Calm", "Serene", "Tranquil", "Quiet", "Soothing"],
        &["Happy", "Bright", "Merry", "Joyous", "Cheerful"],
        &[
            "Exciting",
            "Agitative",
            "Impetuous",
            "Dangerous",
            "Thrilling",
        ],
        &["Scary", "Frightening", "Terrifying", "Alarming", "Shocking"],
    ];
    LISTS
        .iter()
        .map(|l| Category {
            name: l[0].to_string(),
            adjectives: l.iter().map(|a| a.to_string()).collect(),
        })
        .collect()
}

/// The paper's five Likert labels, from rating 1 to rating 5.
pub const PAPER_LIKERT: [&str; 5] = [
    "Strongly disagree",
    "Disagree",
    "Neither agree nor disagree",
    "Agree",
    "Strongly agree",
];

/// The question above the categories (the paper asked to rate the mood of the image, and
/// nothing about its lighting).
pub const DEFAULT_QUESTION: &str =
    "How well does each group of words describe the mood of this image?";

/// The consent page's paragraphs; a researcher replaces them with the text their ethics
/// board approved.
pub fn default_consent() -> Vec<String> {
    [
        "You are invited to take part in a study of how images convey a mood. You will see a \
         series of images and rate, for each, how well six groups of words describe its mood.",
        "Taking part is voluntary and you may stop at any time. Your answers are anonymous: \
         they are stored under a random number kept in a cookie of your browser, with no \
         name, no network address, no browser details and no time of day.",
        "If you stop, you can come back later with the same browser and continue where you \
         left off.",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// An input image and the render of its automatically lit scene.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSet {
    /// The set's name (the ratings' `image_set` column).
    pub name: String,
    /// The input's file name in `DIR/images/`.
    pub input: String,
    /// The result's file name in `DIR/images/`.
    pub result: String,
}

/// What a study's image is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The input of set `k` (an index into [`Study::sets`]).
    Input(usize),
    /// The result of set `k`.
    Result(usize),
    /// Rated, but in no set.
    Filler,
}

/// `DIR/study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// [`FORMAT`].
    pub format: String,
    /// The study's title on its pages (empty: a default title).
    #[serde(default)]
    pub title: String,
    /// The seed the queries were drawn with (`elum study make --seed`).
    pub seed: u64,
    /// The consent page, one paragraph per entry.
    #[serde(default = "default_consent")]
    pub consent: Vec<String>,
    /// The question above each image's categories.
    #[serde(default = "default_question")]
    pub question: String,
    /// The image sets: each an input image and the render of its automatically lit scene.
    pub sets: Vec<ImageSet>,
    /// Images rated but in no set (file names in `DIR/images/`).
    #[serde(default)]
    pub fillers: Vec<String>,
    /// The mood categories each image is rated on.
    pub categories: Vec<Category>,
    /// The labels of ratings 1 to 5.
    pub likert: Vec<String>,
    /// One array per query: every image's file name, in the order shown.
    pub queries: Vec<Vec<String>>,
    /// Where each image came from (informational): the path given to `elum study make`, or
    /// how the result was rendered.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sources: BTreeMap<String, String>,
}

fn default_question() -> String {
    DEFAULT_QUESTION.to_string()
}

/// A file name `DIR/images/` may hold: no separators, no leading dot, printable.
pub fn safe_file_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 200
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
}

impl Study {
    /// Every image, in study order: each set's input and result, then the fillers.
    pub fn images(&self) -> Vec<&str> {
        let mut v: Vec<&str> = Vec::new();
        for s in &self.sets {
            v.push(&s.input);
            v.push(&s.result);
        }
        v.extend(self.fillers.iter().map(String::as_str));
        v
    }

    /// What each image is, by file name.
    pub fn roles(&self) -> HashMap<&str, Role> {
        let mut m = HashMap::new();
        for (k, s) in self.sets.iter().enumerate() {
            m.insert(s.input.as_str(), Role::Input(k));
            m.insert(s.result.as_str(), Role::Result(k));
        }
        for f in &self.fillers {
            m.insert(f.as_str(), Role::Filler);
        }
        m
    }

    /// Read and check `study.json` text.
    pub fn from_json(text: &str) -> Result<Study, StudyError> {
        let study: Study = serde_json::from_str(text).map_err(|e| StudyError::Design {
            message: format!("line {}: {e}", e.line()),
        })?;
        study.check()?;
        Ok(study)
    }

    /// The JSON text of `study.json`.
    pub fn to_json(&self) -> String {
        let mut t = serde_json::to_string_pretty(self).unwrap_or_default();
        t.push('\n');
        t
    }

    /// Refuse a design the server cannot serve or the export cannot map.
    pub fn check(&self) -> Result<(), StudyError> {
        let bad = |message: String| Err(StudyError::Design { message });
        if self.format != FORMAT {
            return bad(format!(
                "format '{}' is not '{FORMAT}' (made by another version?)",
                self.format
            ));
        }
        // Names that must be present, not blank and unique.
        let named = |what: &str, names: &mut dyn Iterator<Item = &str>| {
            let mut seen = HashSet::new();
            let mut any = false;
            for n in names {
                any = true;
                if n.trim().is_empty() || !seen.insert(n) {
                    return bad(format!("{what} name '{n}' is empty or not unique"));
                }
            }
            if any {
                Ok(())
            } else {
                bad(format!("no {what}s"))
            }
        };
        named("image set", &mut self.sets.iter().map(|s| s.name.as_str()))?;
        named(
            "category",
            &mut self.categories.iter().map(|c| c.name.as_str()),
        )?;
        let images = self.images();
        let mut seen = HashSet::new();
        for i in &images {
            if !safe_file_name(i) {
                return bad(format!(
                    "image name '{i}' is not a plain file name (letters, digits, '.', '-', '_')"
                ));
            }
            if !seen.insert(*i) {
                return bad(format!("image '{i}' is listed twice"));
            }
        }
        if self.likert.len() != 5 {
            return bad(format!(
                "likert has {} labels; the ratings run from 1 to 5, so it needs 5",
                self.likert.len()
            ));
        }
        if self.queries.is_empty() {
            return bad("no queries".into());
        }
        for (q, order) in self.queries.iter().enumerate() {
            let mut in_query = HashSet::new();
            for i in order {
                if !seen.contains(i.as_str()) {
                    return bad(format!(
                        "queries[{q}]: '{i}' is not one of the study's images"
                    ));
                }
                if !in_query.insert(i.as_str()) {
                    return bad(format!("queries[{q}]: '{i}' is shown twice"));
                }
            }
            if in_query.len() != images.len() {
                return bad(format!(
                    "queries[{q}] shows {} of the {} images; every query shows them all",
                    in_query.len(),
                    images.len()
                ));
            }
        }
        Ok(())
    }

    /// What answers are stored against: the sets, fillers, category names, Likert count and
    /// queries (not the wording, the adjectives or the consent text, which may be edited at
    /// any time). The answers database refuses a study whose fingerprint changed once
    /// answers exist.
    pub fn fingerprint(&self) -> String {
        let names: Vec<&str> = self.categories.iter().map(|c| c.name.as_str()).collect();
        serde_json::json!({
            "sets": self.sets,
            "fillers": self.fillers,
            "categories": names,
            "likert": self.likert.len(),
            "queries": self.queries,
        })
        .to_string()
    }
}

// ---------------------------------------------------------------------------------------
// Orderings
// ---------------------------------------------------------------------------------------

/// SplitMix64 (Steele, Lea and Flood's generator, as used to seed xoshiro): the study's
/// seeded randomness. Small and fixed here, so that a seed gives the same study with every
/// version of every dependency.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The generator for a user's `seed`, scrambled first: SplitMix64 steps its state by a
    /// fixed increment, so seeds in the same progression (0, γ, 2γ, …) would otherwise give
    /// streams that are shifted copies of each other.
    pub fn seeded(seed: u64) -> SplitMix64 {
        let mut scramble = SplitMix64(seed ^ 0x5851_F42D_4C95_7F2D);
        SplitMix64(scramble.next_u64())
    }

    /// The next 64 bits of the stream (SplitMix64's step and output mix).
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n` ≥ 1), without modulo bias (rejection).
    pub fn below(&mut self, n: usize) -> usize {
        let n = n.max(1) as u64;
        let limit = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next_u64();
            if x < limit {
                return (x % n) as usize;
            }
        }
    }

    /// Fisher-Yates.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

/// How a block of orderings was built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Construction {
    /// A random Latin rectangle found by randomised search.
    Random,
    /// Distinct cyclic shifts of one random circular arrangement (the fallback).
    Cyclic,
    /// Cyclic shifts, where no ordering can keep every input away from its result (fewer
    /// than four images in a one-set study).
    Unavoidable,
}

/// The orderings of a study's queries, as indices into its images.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Orderings {
    /// One ordering per query: indices into the study's images, in the order shown.
    pub queries: Vec<Vec<usize>>,
    /// How each block of (at most as many as there are images) queries was built.
    pub construction: Vec<Construction>,
}

/// Queries of `n` images, `count` of them, drawn from `seed`. `partner[i]` is the image
/// that must not stand next to image `i` (an input's result, a result's input), if any.
///
/// # What is guaranteed, and why
///
/// Every query is a permutation of the `n` images. Let the queries be the rows of a
/// `count × n` array, `Q[q][p]` the image query `q` shows at position `p`.
///
/// 1. **No image at the same position in two queries when `count ≤ n`**: the rows form a
///    *Latin rectangle* (every column holds distinct images). For `count > n` the queries
///    come in blocks of at most `n` rows, each block a Latin rectangle, so an image stands
///    at one position in at most ⌈count/n⌉ queries, the least possible.
/// 2. **No input next to its own result** (`partner`) in any query, whenever that is
///    possible at all.
///
/// Each block is built in one of two ways:
///
/// - *Randomised search* (tried first, a bounded number of times): the rows are filled
///   position by position, each position drawing at random among the images not yet in the
///   row, not yet at that position in an earlier row (1), and not the partner of the image
///   before it (2), backtracking on a dead end, within a step budget. What it returns
///   satisfies (1) and (2) by construction, and the order in which images follow each
///   other varies from query to query (cyclic shifts alone keep it the same).
/// - *Cyclic shifts* (when the search runs out of budget, which happens only for dense
///   cases such as a full Latin square of sets only): a random circular arrangement `c` of
///   the images in which no partners are neighbours (wrapping around included), and `rows`
///   distinct shifts `s_q` drawn at random; `Q[q][p] = c[(p + s_q) mod n]`. (1): if
///   `Q[q][p] = Q[r][p]` then `p + s_q ≡ p + s_r (mod n)`, so `s_q = s_r` and `q = r`. Each
///   row is a permutation, since `p ↦ p + s_q` is a bijection of ℤₙ. (2): the neighbours
///   `Q[q][p], Q[q][p+1]` are `c[j], c[j+1 mod n]`, neighbours on the circle, which are
///   never partners.
///
///   Such a circular arrangement exists whenever `k ≥ 2` sets, or `k = 1` with at least
///   two other images: with inputs `I₁…I_k`, results `R₁…R_k` and fillers `F…`, the circle
///   `I₁ … I_k R₁ … R_k F…` has as neighbours only two inputs, two results, fillers, `I_k`
///   next to `R₁` and (around) `I₁` next to `R_k` or a filler, all of different sets when
///   `k ≥ 2`; for `k = 1`, `I₁ F₁ R₁ F₂ …` puts a filler on either side of `I₁`. A random
///   circle is drawn first (rejection sampling, bounded); this construction, with the sets
///   in random order, is the guaranteed end.
///
/// Otherwise (one set and at most one other image: on a circle of at most three, everyone
/// is everyone's neighbour) the block is cyclic shifts of a random circle, (1) still holds,
/// and the block is marked [`Construction::Unavoidable`].
pub fn orderings(n: usize, partner: &[Option<usize>], count: usize, seed: u64) -> Orderings {
    let mut rng = SplitMix64::seeded(seed);
    let mut queries = Vec::with_capacity(count);
    let mut construction = Vec::new();
    if n == 0 {
        return Orderings {
            queries: vec![Vec::new(); count],
            construction,
        };
    }
    while queries.len() < count {
        let rows = (count - queries.len()).min(n);
        let (block, how) = latin_block(n, partner, rows, &mut rng);
        queries.extend(block);
        construction.push(how);
    }
    Orderings {
        queries,
        construction,
    }
}

/// Attempts of the randomised search per block, and its step budget per attempt (times
/// rows × n).
const SEARCH_ATTEMPTS: usize = 24;
const SEARCH_STEPS: usize = 40;

fn latin_block(
    n: usize,
    partner: &[Option<usize>],
    rows: usize,
    rng: &mut SplitMix64,
) -> (Vec<Vec<usize>>, Construction) {
    let partner_of = |i: usize| partner.get(i).copied().flatten();
    for _ in 0..SEARCH_ATTEMPTS {
        let mut budget = SEARCH_STEPS * rows * n;
        if let Some(block) = search(n, &partner_of, rows, rng, &mut budget) {
            return (block, Construction::Random);
        }
    }
    cyclic_block(n, &partner_of, rows, rng)
}

/// The fallback of [`orderings`]: distinct random cyclic shifts of a random circle.
fn cyclic_block(
    n: usize,
    partner_of: &dyn Fn(usize) -> Option<usize>,
    rows: usize,
    rng: &mut SplitMix64,
) -> (Vec<Vec<usize>>, Construction) {
    let (circle, how) = match circle(n, partner_of, rng) {
        Some(c) => (c, Construction::Cyclic),
        None => {
            let mut c: Vec<usize> = (0..n).collect();
            rng.shuffle(&mut c);
            (c, Construction::Unavoidable)
        }
    };
    let mut shifts: Vec<usize> = (0..n).collect();
    rng.shuffle(&mut shifts);
    let block = shifts[..rows]
        .iter()
        .map(|s| (0..n).map(|p| circle[(p + s) % n]).collect())
        .collect();
    (block, how)
}

/// The randomised search for a Latin rectangle of `rows` rows with no partners adjacent;
/// `None` when `budget` steps run out.
fn search(
    n: usize,
    partner_of: &dyn Fn(usize) -> Option<usize>,
    rows: usize,
    rng: &mut SplitMix64,
    budget: &mut usize,
) -> Option<Vec<Vec<usize>>> {
    // used_at[p * n + i]: image i already stands at position p in an earlier row.
    let mut used_at = vec![false; n * n];
    let mut block = Vec::with_capacity(rows);
    for _ in 0..rows {
        let row = search_row(n, partner_of, &used_at, rng, budget)?;
        for (p, &i) in row.iter().enumerate() {
            used_at[p * n + i] = true;
        }
        block.push(row);
    }
    Some(block)
}

fn search_row(
    n: usize,
    partner_of: &dyn Fn(usize) -> Option<usize>,
    used_at: &[bool],
    rng: &mut SplitMix64,
    budget: &mut usize,
) -> Option<Vec<usize>> {
    let mut row: Vec<usize> = Vec::with_capacity(n);
    let mut in_row = vec![false; n];
    // For each filled position, the candidates still to try there (shuffled).
    let mut stack: Vec<Vec<usize>> = Vec::with_capacity(n);
    let candidates = |row: &[usize], in_row: &[bool], rng: &mut SplitMix64| {
        let p = row.len();
        let before = row.last().copied();
        let mut c: Vec<usize> = (0..n)
            .filter(|&i| {
                !in_row[i] && !used_at[p * n + i] && before.is_none_or(|b| partner_of(b) != Some(i))
            })
            .collect();
        rng.shuffle(&mut c);
        c
    };
    stack.push(candidates(&row, &in_row, rng));
    while let Some(top) = stack.last_mut() {
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        match top.pop() {
            Some(i) => {
                row.push(i);
                in_row[i] = true;
                if row.len() == n {
                    return Some(row);
                }
                let next = candidates(&row, &in_row, rng);
                stack.push(next);
            }
            None => {
                stack.pop();
                if let Some(i) = row.pop() {
                    in_row[i] = false;
                } else {
                    return None;
                }
            }
        }
    }
    None
}

/// No two neighbours on the circle `c` (the last next to the first) are partners.
fn no_neighbouring_partners(c: &[usize], partner_of: &dyn Fn(usize) -> Option<usize>) -> bool {
    (0..c.len()).all(|j| partner_of(c[j]) != Some(c[(j + 1) % c.len()]))
}

/// A random circular arrangement of `0..n` with no partners neighbours (the last next to
/// the first too); `None` when none exists.
fn circle(
    n: usize,
    partner_of: &dyn Fn(usize) -> Option<usize>,
    rng: &mut SplitMix64,
) -> Option<Vec<usize>> {
    let ok = |c: &[usize]| no_neighbouring_partners(c, partner_of);
    let mut c: Vec<usize> = (0..n).collect();
    for _ in 0..2000 {
        rng.shuffle(&mut c);
        if ok(&c) {
            return Some(c);
        }
    }
    constructed_circle(n, partner_of, rng)
}

/// The construction of the proof of [`orderings`]: inputs, then results, then the others,
/// the sets in a random order (an image whose partner comes later counts as the input).
fn constructed_circle(
    n: usize,
    partner_of: &dyn Fn(usize) -> Option<usize>,
    rng: &mut SplitMix64,
) -> Option<Vec<usize>> {
    let ok = |c: &[usize]| no_neighbouring_partners(c, partner_of);
    let mut sets: Vec<(usize, usize)> = (0..n)
        .filter_map(|i| partner_of(i).filter(|&j| j > i).map(|j| (i, j)))
        .collect();
    rng.shuffle(&mut sets);
    let mut others: Vec<usize> = (0..n).filter(|&i| partner_of(i).is_none()).collect();
    rng.shuffle(&mut others);
    let c: Vec<usize> = match sets.as_slice() {
        [] => others,
        [(a, b)] if others.len() >= 2 => {
            let mut c = vec![*a, others[0], *b];
            c.extend(&others[1..]);
            c
        }
        [_] => return None,
        _ => sets
            .iter()
            .map(|s| s.0)
            .chain(sets.iter().map(|s| s.1))
            .chain(others)
            .collect(),
    };
    ok(&c).then_some(c)
}

/// Places where an input stands next to its own result, over all queries.
pub fn adjacent_partners(queries: &[Vec<usize>], partner: &[Option<usize>]) -> usize {
    queries
        .iter()
        .flat_map(|q| q.windows(2))
        .filter(|w| partner.get(w[0]).copied().flatten() == Some(w[1]))
        .count()
}

/// The most queries that show one image at one position.
pub fn max_same_position(queries: &[Vec<usize>]) -> usize {
    let mut counts: HashMap<(usize, usize), usize> = HashMap::new();
    for q in queries {
        for (p, &i) in q.iter().enumerate() {
            *counts.entry((p, i)).or_default() += 1;
        }
    }
    counts.values().copied().max().unwrap_or(0)
}

/// The partner table of a study with `sets` sets (images `2k`, `2k + 1`) and `fillers`
/// fillers after them, as [`Study::images`] orders them.
pub fn partners(sets: usize, fillers: usize) -> Vec<Option<usize>> {
    let mut p = vec![None; 2 * sets + fillers];
    for k in 0..sets {
        p[2 * k] = Some(2 * k + 1);
        p[2 * k + 1] = Some(2 * k);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(sets: usize, fillers: usize, count: usize, seed: u64) -> Orderings {
        let n = 2 * sets + fillers;
        let partner = partners(sets, fillers);
        let o = orderings(n, &partner, count, seed);
        assert_eq!(o.queries.len(), count);
        for q in &o.queries {
            let mut s = q.clone();
            s.sort_unstable();
            assert_eq!(s, (0..n).collect::<Vec<_>>(), "not a permutation: {q:?}");
        }
        assert!(
            max_same_position(&o.queries) <= count.div_ceil(n),
            "seed {seed}: {:?}",
            o.queries
        );
        if !o.construction.contains(&Construction::Unavoidable) {
            assert_eq!(adjacent_partners(&o.queries, &partner), 0, "seed {seed}");
        }
        o
    }

    #[test]
    fn the_paper_shape_is_a_latin_rectangle_without_neighbouring_partners() {
        for seed in 0..300 {
            let o = check(6, 3, 5, seed);
            assert_eq!(o.construction, vec![Construction::Random]);
            assert_eq!(max_same_position(&o.queries), 1);
        }
    }

    #[test]
    fn dense_and_tiny_shapes_fall_back_but_keep_both_properties() {
        let mut how = HashSet::new();
        for seed in 0..100 {
            for (sets, fillers, count) in [(6, 0, 12), (2, 0, 4), (1, 2, 4), (3, 0, 6), (2, 1, 9)] {
                how.extend(check(sets, fillers, count, seed).construction);
            }
        }
        assert!(!how.contains(&Construction::Unavoidable), "{how:?}");
    }

    #[test]
    fn one_set_with_one_filler_cannot_avoid_neighbours_and_says_so() {
        let o = check(1, 1, 3, 7);
        assert_eq!(o.construction, vec![Construction::Unavoidable]);
        assert_eq!(max_same_position(&o.queries), 1);
        // A single query of three can still be I F R.
        let o = check(1, 1, 1, 7);
        assert_eq!(o.construction, vec![Construction::Random]);
    }

    #[test]
    fn a_seed_gives_one_design_and_seeds_differ() {
        let p = partners(6, 3);
        assert_eq!(orderings(15, &p, 5, 42), orderings(15, &p, 5, 42));
        assert_ne!(
            orderings(15, &p, 5, 42).queries,
            orderings(15, &p, 5, 43).queries
        );
    }

    #[test]
    fn the_fallback_and_its_guaranteed_circle_are_valid() {
        let mut rng = SplitMix64(1);
        for seed in 0..50 {
            for (sets, fillers) in [(2, 0), (3, 0), (6, 0), (1, 2), (1, 5), (4, 3), (0, 3)] {
                let n = 2 * sets + fillers;
                let p = partners(sets, fillers);
                let c = constructed_circle(n, &|i| p[i], &mut rng).expect("a circle");
                let mut sorted = c.clone();
                sorted.sort_unstable();
                assert_eq!(sorted, (0..n).collect::<Vec<_>>());
                assert!((0..n).all(|j| p[c[j]] != Some(c[(j + 1) % n])), "{c:?}");
                let mut rng = SplitMix64(seed);
                let (block, how) = cyclic_block(n, &|i| p[i], n, &mut rng);
                assert_eq!(how, Construction::Cyclic);
                assert_eq!(max_same_position(&block), 1);
                assert_eq!(adjacent_partners(&block, &p), 0);
            }
        }
        let p = partners(1, 1);
        assert!(constructed_circle(3, &|i| p[i], &mut rng).is_none());
        assert!(circle(3, &|i| p[i], &mut rng).is_none());
    }

    #[test]
    fn study_json_round_trips_and_is_checked() {
        let study = Study {
            format: FORMAT.into(),
            title: "t".into(),
            seed: 1,
            consent: default_consent(),
            question: DEFAULT_QUESTION.into(),
            sets: vec![ImageSet {
                name: "set1".into(),
                input: "a.png".into(),
                result: "b.png".into(),
            }],
            fillers: vec!["c.jpg".into()],
            categories: paper_categories(),
            likert: PAPER_LIKERT.iter().map(|s| s.to_string()).collect(),
            queries: vec![vec!["a.png".into(), "c.jpg".into(), "b.png".into()]],
            sources: BTreeMap::new(),
        };
        assert_eq!(Study::from_json(&study.to_json()).unwrap(), study);
        let mut bad = study.clone();
        bad.queries[0].pop();
        let e = bad.check().unwrap_err().to_string();
        assert!(e.contains("shows 2 of the 3 images"), "{e}");
        let mut bad = study.clone();
        bad.fillers[0] = "../x.jpg".into();
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("plain file name"));
        let mut bad = study.clone();
        bad.likert.pop();
        assert!(bad.check().is_err());
        // The wording may change; what answers are stored against may not.
        let mut edited = study.clone();
        edited.categories[0].adjectives.push("Blue".into());
        edited.question = "?".into();
        assert_eq!(edited.fingerprint(), study.fingerprint());
        edited.queries[0].swap(0, 1);
        assert_ne!(edited.fingerprint(), study.fingerprint());
        let cats = paper_categories();
        assert_eq!(cats.len(), 6);
        assert_eq!(cats[4].adjectives[1], "Agitative");
    }
}
