//! The SPICE placement core (Andreas et al.): from a light analysis and a 3-D scene to a rig.
//!
//! Stages, in order:
//! - [`bounce`]: FIS 1, the bounce percentage of a surface (colour, gloss, smoothness).
//! - [`intensity`]: light arriving on a character's camera-facing surface: direct (Eq. 1)
//!   plus bounced (Eq. 7).
//! - [`decision`]: FIS 2, needed intensity and spot angle from situation, point of view,
//!   current intensity, camera distance and emotion.
//! - [`candidates`]: the candidate-point grid and search (Sections 3.4, Eq. 15).
//! - [`shaping`]: the reference's setup (three-point or cross keys, theta, beta, key/fill
//!   ratio, colours) turned into ideal light positions, then placed and ranked.
//! - [`rules`]: the documented generator of the two rule bases shipped in `rules/*.fcl`.

pub mod bounce;
pub mod candidates;
pub mod decision;
pub mod intensity;
pub mod rules;
pub mod shaping;
