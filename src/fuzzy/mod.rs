//! A general Mamdani fuzzy inference engine with FCL (IEC 61131-7) and MATLAB `.fis` I/O.
//!
//! - [`Membership`]: piecewise-linear membership functions (triangle, trapezoid, shoulders,
//!   point lists).
//! - [`System`]: any number of inputs and outputs; AND = min, implication = min,
//!   aggregation = max, centre-of-gravity defuzzification computed exactly from the
//!   piecewise-linear aggregated set ([`centroid`]).
//! - Complete rule bases (every rule names every input once) are indexed by their
//!   term tuple: an evaluation visits only the combinations of active terms (at most 2^n
//!   with overlapping triangles) instead of scanning all rules.
//! - [`fcl`]: reader with line-numbered errors, writer stating every method.
//! - [`fis`]: MATLAB / Octave / fuzzylite `.fis` writer and reader.
//!
//! Inputs outside a variable's range are clamped and reported; NaN or infinite inputs are
//! errors. When no rule fires for an output, its FCL `DEFAULT` (else the range midpoint) is
//! returned with a warning: never NaN. See `docs/fuzzy.md`.

pub(crate) mod centroid;
pub mod fcl;
pub mod fis;
mod membership;
mod system;

pub use membership::{uniform_partition, Membership, Shape};
pub use system::{
    Clamp, Clause, Consequent, Evaluation, Explanation, FiredRule, Rule, System, Term, Variable,
};

/// Errors of the fuzzy engine. The Display is the cause; callers add the file name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FuzzyError {
    /// Bad FCL text, with the 1-based line it was found on.
    #[error("line {line}: {message}")]
    Fcl { line: usize, message: String },
    /// Bad MATLAB `.fis` text, with the 1-based line it was found on.
    #[error("line {line}: {message}")]
    Fis { line: usize, message: String },
    #[error("expected {expected} inputs, got {given}")]
    WrongInputCount { expected: usize, given: usize },
    #[error("unknown input variable '{0}'")]
    UnknownInput(String),
    #[error("input '{0}' given more than once")]
    DuplicateInput(String),
    #[error("input '{0}' not given")]
    MissingInput(String),
    #[error("input '{input}' is not a finite number ({value})")]
    NotFinite { input: String, value: f64 },
    /// Bad membership function points.
    #[error("bad points: {0}")]
    BadPoints(String),
    /// A system that cannot be built (bad range, duplicate names, bad rule indices...).
    #[error("invalid system: {0}")]
    Invalid(String),
}
