//! Mood user studies (E-Lumination §4): the ratings of input images and of the renders of
//! their automatically lit scenes, compared per image set and mood category.
//!
//! Modules, in the order a study goes:
//! - [`design`]: `study.json` (image sets, fillers, mood categories, Likert labels,
//!   queries) and the seeded orderings of the queries.
//! - [`make`]: `elum study make`, a study directory built from inputs and their results.
//! - [`store`]: the answers in SQLite (`DIR/answers.sqlite`), as the study server
//!   ([`crate::study_server`]) stores them.
//! - [`export`]: the stored answers as CSV, in the long or the wide format.
//! - [`ratings`]: the long-format CSV of the answers read back (one row per rating), from
//!   `elum study export` or another survey tool.
//! - [`stats`]: the Mann-Whitney U test (Figure 4), the Wilcoxon signed-rank test for the
//!   paired design, effect sizes and multiple-testing adjustments.
//! - [`figure`]: Figure 4 as SVG, and as PNG with the `figures` feature.
//! - `scipy_check` (tests only): the statistics checked against scipy.stats.
//!
//! [`compare`] runs the tests of a whole study: one [`Comparison`] per image set and
//! category.

pub mod design;
pub mod export;
pub mod figure;
pub mod make;
pub mod ratings;
pub mod stats;
pub mod store;

#[cfg(test)]
mod scipy_check;

use ratings::{Group, Rating};
use serde::Serialize;
use stats::Method;
use std::collections::HashMap;

/// Errors of the study tools. The Display is the cause only; callers prefix the file.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A malformed ratings file, with the 1-based line of the fault.
    #[error("line {line}: {message}")]
    Ratings {
        /// The 1-based line of the fault (1: the header).
        line: usize,
        /// What is wrong on it.
        message: String,
    },
    /// The ratings hold no pair of an input and a result to compare.
    #[error("no ratings to compare")]
    NoRatings,
    /// A `--columns` key that is not a column of the long format.
    #[error(
        "'{key}' is not a column of the long format (those are participant, query, \
         image_set, category, group, rating)"
    )]
    UnknownColumn {
        /// The unknown key.
        key: String,
    },
    /// A `--columns` item that is not `OURS=THEIRS`.
    #[error("'{item}' is not OURS=THEIRS (e.g. participant=resp_id)")]
    ColumnMapping {
        /// The item as given.
        item: String,
    },
    /// A column of ours mapped twice.
    #[error("'{key}' is mapped twice")]
    ColumnMappedTwice {
        /// Our column mapped twice.
        key: String,
    },
    /// Two columns of ours would be read from one of the file's.
    #[error("'{first}' and '{second}' would both be read from the column '{theirs}'")]
    ColumnShared {
        /// Ours: the first of the two.
        first: String,
        /// Ours: the second of the two.
        second: String,
        /// The file's column both would be read from.
        theirs: String,
    },
    /// A significance level `alpha` outside (0, 1).
    #[error("alpha must be in (0, 1), got {0}")]
    InvalidAlpha(f64),
    /// `study.json` is malformed or inconsistent.
    #[error("{message}")]
    Design {
        /// What is wrong, naming the field.
        message: String,
    },
    /// The answers database failed (SQLite's message).
    #[error("the answers database: {0}")]
    Database(String),
    /// `study.json` changed since answers were stored under it.
    #[error(
        "the study's images, categories or queries changed after {participants} participants \
         answered; restore study.json, or make a new study directory"
    )]
    Changed {
        /// How many participants have answers stored.
        participants: u64,
    },
    /// No answers database yet.
    #[error("no answers yet (the study has not been served)")]
    NoAnswers,
    /// `elum study make` would replace a study that has answers.
    #[error(
        "holds the answers of {participants} participants; refusing to replace it (choose \
         another directory)"
    )]
    HasAnswers {
        /// How many participants have answers stored.
        participants: u64,
    },
    /// `elum study make` would write into a directory that is not a study.
    #[error("exists and is not an elum study (no study.json); choose a new or empty directory")]
    NotAStudy,
    /// A study directory exists; `--replace` is needed.
    #[error("already holds a study (without answers); pass --replace to replace it")]
    Exists,
    /// An image a study cannot show.
    #[error("{0}")]
    Image(String),
}

/// The Wilcoxon signed-rank test of one image set and category, over the participants who
/// rated both images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairedTest {
    /// Participants who rated both the input and the result.
    pub pairs: usize,
    /// min(R+, R−).
    pub statistic: f64,
    /// Two-sided p-value of the Wilcoxon signed-rank test.
    pub p: f64,
    /// How `p` was computed: `exact` or `asymptotic`.
    pub method: &'static str,
}

/// The comparison of the input's and the result's ratings on one mood category.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The image set's name (the ratings' `image_set` column).
    pub image_set: String,
    /// The mood category's name (the ratings' `category` column).
    pub category: String,
    /// Ratings of the input image.
    pub n1: usize,
    /// Ratings of the result.
    pub n2: usize,
    /// U of the input group (scipy's `mannwhitneyu(input, result).statistic`).
    pub u1: f64,
    /// min(U1, n1·n2 − U1), the U of the paper's Figure 4.
    pub u: f64,
    /// n1·n2/2: where `u` would sit if the two groups were rated alike.
    pub u_max: f64,
    /// Two-sided p of the Mann-Whitney U test.
    pub p: f64,
    /// `exact` or `asymptotic`.
    pub method: &'static str,
    /// Rank-biserial correlation: positive when the input was rated higher.
    pub rank_biserial: f64,
    /// Holm-adjusted p across the whole table.
    pub p_holm: f64,
    /// Benjamini-Hochberg-adjusted p across the whole table.
    pub p_bh: f64,
    /// p ≤ alpha: the moods differ (red in Figure 4).
    pub significant: bool,
    /// The paired test; `None` when no participant rated both images.
    pub wilcoxon: Option<PairedTest>,
}

/// Compare the input and result ratings of every image set and category (in the order
/// they first appear), at significance level `alpha`.
pub fn compare(
    ratings: &[Rating],
    method: Method,
    alpha: f64,
) -> Result<Vec<Comparison>, StudyError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(StudyError::InvalidAlpha(alpha));
    }
    if ratings.is_empty() {
        return Err(StudyError::NoRatings);
    }
    // (set, category) in first-appearance order → the ratings of each group, by participant.
    let mut order: Vec<(String, String)> = Vec::new();
    type Cell = [Vec<(String, f64)>; 2];
    let mut cells: HashMap<(String, String), Cell> = HashMap::new();
    for r in ratings {
        let key = (r.image_set.clone(), r.category.clone());
        let cell = cells.entry(key.clone()).or_insert_with(|| {
            order.push(key);
            [Vec::new(), Vec::new()]
        });
        let side = usize::from(r.group == Group::Result);
        cell[side].push((r.participant.clone(), f64::from(r.value)));
    }
    let mut rows = Vec::new();
    for key in order {
        let [input, result] = &cells[&key];
        let x: Vec<f64> = input.iter().map(|(_, v)| *v).collect();
        let y: Vec<f64> = result.iter().map(|(_, v)| *v).collect();
        let Some(mw) = stats::mann_whitney_u(&x, &y, method) else {
            // One group was never rated: nothing to compare for this cell.
            continue;
        };
        let wilcoxon = paired(input, result).map(|w| PairedTest {
            pairs: w.pairs,
            statistic: w.statistic,
            p: w.p,
            method: w.method.as_str(),
        });
        rows.push(Comparison {
            image_set: key.0,
            category: key.1,
            n1: mw.n1,
            n2: mw.n2,
            u1: mw.u1,
            u: mw.u,
            u_max: (mw.n1 * mw.n2) as f64 / 2.0,
            p: mw.p,
            method: mw.method.as_str(),
            rank_biserial: mw.rank_biserial,
            p_holm: 0.0,
            p_bh: 0.0,
            significant: mw.p <= alpha,
            wilcoxon,
        });
    }
    if rows.is_empty() {
        return Err(StudyError::NoRatings);
    }
    let ps: Vec<f64> = rows.iter().map(|r| r.p).collect();
    for ((row, h), b) in rows
        .iter_mut()
        .zip(stats::holm(&ps))
        .zip(stats::benjamini_hochberg(&ps))
    {
        row.p_holm = h;
        row.p_bh = b;
    }
    Ok(rows)
}

/// The Wilcoxon test over participants who rated both sides (each side's first rating).
fn paired(input: &[(String, f64)], result: &[(String, f64)]) -> Option<stats::Wilcoxon> {
    let mut by_participant: HashMap<&str, f64> = HashMap::new();
    for (p, v) in result {
        by_participant.entry(p.as_str()).or_insert(*v);
    }
    let mut seen = std::collections::HashSet::new();
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for (p, v) in input {
        if let Some(r) = by_participant.get(p.as_str()) {
            if seen.insert(p.as_str()) {
                x.push(*v);
                y.push(*r);
            }
        }
    }
    stats::wilcoxon(&x, &y)
}

/// A p-value as people read one: plain decimals with three significant digits
/// (`0.388`, `0.0312`, `0.00123`), scientific notation only below 0.0001 (`4.00e-5`).
pub fn p_plain(p: f64) -> String {
    if !p.is_finite() {
        return "-".into();
    }
    if p != 0.0 && p < 1e-4 {
        return format!("{p:.2e}");
    }
    let decimals = if p >= 0.1 || p == 0.0 {
        3
    } else {
        // Three significant digits: 0.0312 has 4 decimals, 0.00123 has 5.
        (2.0 - p.log10().floor()) as usize
    };
    format!("{p:.decimals$}")
}

/// The table of [`compare`] as aligned text, with a legend for `*` (raw p ≤ `alpha`).
pub fn table(rows: &[Comparison], alpha: f64) -> String {
    let mut out = format!(
        "{:<16} {:<12} {:>4} {:>4} {:>8} {:>8} {:>10} {:>10} {:>6} {:>10} {:>10}\n",
        "image_set",
        "category",
        "n1",
        "n2",
        "U1",
        "U",
        "p",
        "method",
        "r_rb",
        "p_holm",
        "wilcoxon_p"
    );
    for r in rows {
        out.push_str(&format!(
            "{:<16} {:<12} {:>4} {:>4} {:>8} {:>8} {:>10} {:>10} {:>6.3} {:>10} {:>10}{}\n",
            r.image_set,
            r.category,
            r.n1,
            r.n2,
            r.u1,
            r.u,
            p_plain(r.p),
            r.method,
            r.rank_biserial,
            p_plain(r.p_holm),
            r.wilcoxon.map_or("-".to_string(), |w| p_plain(w.p)),
            if r.significant { "  *" } else { "" }
        ));
    }
    out.push_str(&format!(
        "\n*  p <= {} (Mann-Whitney U, uncorrected; p_holm is the Holm-adjusted p across the \
         table, wilcoxon_p the paired test where participants rated both images)\n",
        p_plain(alpha)
    ));
    out
}

#[cfg(test)]
mod tests {

    #[test]
    fn p_values_print_as_plain_decimals_and_scientific_only_below_a_ten_thousandth() {
        for (p, text) in [
            (0.38798, "0.388"),
            (0.03123, "0.0312"),
            (0.001234, "0.00123"),
            (0.0001234, "0.000123"),
            (0.00004, "4.00e-5"),
            (1.0, "1.000"),
            (0.05, "0.0500"),
            (0.0, "0.000"),
        ] {
            assert_eq!(p_plain(p), text, "{p}");
        }
        assert_eq!(p_plain(f64::NAN), "-");
    }

    use super::*;

    fn rating(p: &str, set: &str, cat: &str, group: Group, v: u8) -> Rating {
        Rating {
            participant: p.into(),
            query: Some("q1".into()),
            image_set: set.into(),
            category: cat.into(),
            group,
            value: v,
        }
    }

    #[test]
    fn one_row_per_set_and_category_in_first_seen_order() {
        let mut r = Vec::new();
        for (i, p) in ["a", "b", "c", "d"].iter().enumerate() {
            let v = i as u8 + 1;
            r.push(rating(p, "s2", "Sad", Group::Input, v));
            r.push(rating(p, "s2", "Sad", Group::Result, 5 - i as u8));
            r.push(rating(p, "s1", "Joyful", Group::Input, v));
            r.push(rating(p, "s1", "Joyful", Group::Result, v));
        }
        let rows = compare(&r, Method::Auto, 0.05).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (rows[0].image_set.as_str(), rows[0].category.as_str()),
            ("s2", "Sad")
        );
        assert_eq!(rows[1].u1, 8.0, "identical groups: U = n1 n2 / 2");
        assert_eq!(rows[1].u, rows[1].u_max);
        assert_eq!(rows[1].wilcoxon.unwrap().pairs, 4);
        assert!(rows.iter().all(|c| c.p_holm >= c.p && c.p_bh >= c.p));
    }

    #[test]
    fn alpha_and_empty_input_are_checked() {
        assert!(matches!(
            compare(&[], Method::Auto, 0.05),
            Err(StudyError::NoRatings)
        ));
        let r = [rating("a", "s", "c", Group::Input, 3)];
        assert!(matches!(
            compare(&r, Method::Auto, 1.5),
            Err(StudyError::InvalidAlpha(_))
        ));
        // Only one group rated: nothing to compare.
        assert!(matches!(
            compare(&r, Method::Auto, 0.05),
            Err(StudyError::NoRatings)
        ));
    }
}
