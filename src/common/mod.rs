//! The shared leaves: small modules the stages, the front door and the applications use,
//! which use none of them. Re-exported at the crate root (`elumination::files`,
//! `elumination::geometry`, ...), so their paths stay short.

pub mod colour;
pub mod files;
#[cfg(feature = "figures")]
pub mod fonts;
pub mod geometry;
pub(crate) mod io_cause;
pub mod kelvin;
pub(crate) mod light_kind;
pub mod progress;
#[cfg(feature = "serving")]
pub mod serving;
pub(crate) mod simd;
pub mod units;
pub(crate) mod warning;
pub(crate) mod xmldom;
