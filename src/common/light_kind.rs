//! The three kinds of light every file format names (`directional`, `point`, `spot`): a leaf
//! that the scene, the rig and the physical units share without importing each other.

use serde::{Deserialize, Serialize};

/// A light's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    /// Parallel rays from one direction (a sun): no position, no falloff.
    Directional,
    /// Light from a point in every direction, with a range (metres).
    Point,
    /// A point light limited to a cone, with a range and a full cone angle.
    Spot,
}

impl LightKind {
    /// Lower-case name used in every file format (`directional`, `point`, `spot`).
    pub fn as_str(self) -> &'static str {
        match self {
            LightKind::Directional => "directional",
            LightKind::Point => "point",
            LightKind::Spot => "spot",
        }
    }

    /// Parse a light type name (case-insensitive).
    pub fn parse(s: &str) -> Option<LightKind> {
        [LightKind::Directional, LightKind::Point, LightKind::Spot]
            .into_iter()
            .find(|k| k.as_str().eq_ignore_ascii_case(s.trim()))
    }
}
