//! FIS 2, the decision FIS: how much light a character needs and how wide the added
//! spot should be (SPICE Section 3.3), from the storyboard's situation, point of view,
//! current intensity, camera distance and emotion.
//!
//! Inputs, in order, all 0-100: `situation` (very quiet .. very crowded), `point_of_view`
//! (bird view .. worm view), `current_intensity` (very dark .. very bright),
//! `camera_distance` (extreme long shot .. extreme close-up, seven terms), `emotion`
//! (very sad/angry .. very happy/calm). Outputs: `needed_intensity` (0-20, intensity on
//! the character's surface in Unity units) and `spot_angle` (0-180 degrees, full cone).
//! 4,375 rules, shipped in `rules/decision.fcl` and embedded here; see `docs/rules.md`.

use crate::fuzzy::{Evaluation, FuzzyError, System};
use std::sync::OnceLock;

/// The shipped rule base (FCL), embedded in the binary.
pub const FCL: &str = include_str!("../../rules/decision.fcl");

/// Index of the `situation` input (0-100: very quiet .. very crowded).
pub const SITUATION: usize = 0;
/// Index of the `point_of_view` input (0-100: bird view .. worm view).
pub const POINT_OF_VIEW: usize = 1;
/// Index of the `current_intensity` input (0-100: very dark .. very bright).
pub const CURRENT_INTENSITY: usize = 2;
/// Index of the `camera_distance` input (0-100: extreme long shot .. extreme close-up).
pub const CAMERA_DISTANCE: usize = 3;
/// Index of the `emotion` input (0-100: very sad/angry .. very happy/calm).
pub const EMOTION: usize = 4;
/// Index of the `needed_intensity` output.
pub const NEEDED_INTENSITY: usize = 0;
/// Index of the `spot_angle` output.
pub const SPOT_ANGLE: usize = 1;

/// The embedded decision FIS, parsed once.
pub fn system() -> &'static System {
    static SYSTEM: OnceLock<System> = OnceLock::new();
    SYSTEM.get_or_init(|| super::rules::parse_embedded(FCL, "rules/decision.fcl"))
}

/// Evaluates the decision FIS: outputs `[needed_intensity, spot_angle]`.
pub fn evaluate(
    situation: f64,
    point_of_view: f64,
    current_intensity: f64,
    camera_distance: f64,
    emotion: f64,
) -> Result<Evaluation, FuzzyError> {
    system().evaluate(&[
        situation,
        point_of_view,
        current_intensity,
        camera_distance,
        emotion,
    ])
}
