//! FIS 1, the bounce FIS: the percentage of incoming light a surface reflects (SPICE
//! Section 3.2, Eq. 7), from its colour, gloss and smoothness.
//!
//! Inputs, in order: `colour` (grey level 0-255, 0 black, 255 white), `gloss` (0-100),
//! `smoothness` (0-100). Output: `bounce` (percentage 0-100). 125 rules, shipped in
//! `rules/bounce.fcl` and embedded here; see `docs/rules.md`.

use crate::fuzzy::{Evaluation, FuzzyError, System};
use std::sync::OnceLock;

/// The shipped rule base (FCL), embedded in the binary.
pub const FCL: &str = include_str!("../../rules/bounce.fcl");

/// Index of the `colour` input.
pub const COLOUR: usize = 0;
/// Index of the `gloss` input.
pub const GLOSS: usize = 1;
/// Index of the `smoothness` input.
pub const SMOOTHNESS: usize = 2;

/// The embedded bounce FIS, parsed once.
pub fn system() -> &'static System {
    static SYSTEM: OnceLock<System> = OnceLock::new();
    SYSTEM.get_or_init(|| super::rules::parse_embedded(FCL, "rules/bounce.fcl"))
}

/// Bounce percentage (0-100) of a surface: `colour` 0-255, `gloss` and `smoothness` 0-100.
pub fn evaluate(colour: f64, gloss: f64, smoothness: f64) -> Result<Evaluation, FuzzyError> {
    system().evaluate(&[colour, gloss, smoothness])
}
