//! A general Mamdani fuzzy inference engine with FCL (IEC 61131-7) and MATLAB `.fis` I/O.
//!
//! - [`Membership`]: piecewise-linear membership functions (triangle, trapezoid, shoulders,
//!   point lists).
//! - [`System`]: any number of inputs and outputs; AND = min, implication = min,
//!   aggregation = max, centre-of-gravity defuzzification computed exactly from the
//!   piecewise-linear aggregated set (`centroid`).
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
    Fcl {
        /// 1-based line of the fault.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// Bad MATLAB `.fis` text, with the 1-based line it was found on.
    #[error("line {line}: {message}")]
    Fis {
        /// 1-based line of the fault.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// An evaluation was handed another number of input values than the system has inputs.
    #[error("expected {expected} inputs, got {given}")]
    WrongInputCount {
        /// The system's number of inputs.
        expected: usize,
        /// The number of values given.
        given: usize,
    },
    /// A named input that is no input variable of the system; the name.
    #[error("unknown input variable '{0}'")]
    UnknownInput(String),
    /// A named input given twice; the name.
    #[error("input '{0}' given more than once")]
    DuplicateInput(String),
    /// An input variable of the system with no value given; its name.
    #[error("input '{0}' not given")]
    MissingInput(String),
    /// An input value that is NaN or infinite.
    #[error("input '{input}' is not a finite number ({value})")]
    NotFinite {
        /// The input variable's name.
        input: String,
        /// The value given.
        value: f64,
    },
    /// Bad membership function points.
    #[error("bad points: {0}")]
    BadPoints(String),
    /// A system that cannot be built (bad range, duplicate names, bad rule indices...).
    #[error("invalid system: {0}")]
    Invalid(String),
}
