//! The light rig the SPICE core builds, and its writers (rig XML, glTF 2.0).

use crate::geometry::{Quat, Vec3};
use crate::scene::LightKind;
use serde::{Deserialize, Serialize};

/// The part a light plays in the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Key,
    Fill,
    Back,
    CrossKey,
    Additional,
}

/// One light of a rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigLight {
    /// Node name: `key`, `fill`, `back`, `cross_key_1`, ...
    pub name: String,
    pub role: Role,
    pub kind: LightKind,
    /// Unity intensity units, as in the SPICE paper (needed intensity x range).
    pub intensity: f64,
    /// Metres.
    pub range: f64,
    /// Full cone angle in degrees (spot lights).
    pub spot_angle: f64,
    /// Linear RGB in [0, 1] (glTF's `color`).
    pub colour: [f64; 3],
    pub position: Vec3,
    /// Aims the light's local -Z exactly at `target`.
    pub rotation: Quat,
    pub target: Vec3,
}

/// A complete rig for one moment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// `ThreePoint` or `CrossKeys`.
    pub setup: crate::protocol::Setup,
    pub lights: Vec<RigLight>,
    /// Lower is better; used to rank alternatives.
    pub score: f64,
}

/// A rig keyed over time, from a video light track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigTrack {
    /// (time in seconds, rig) in time order; every rig has the same light names.
    pub keys: Vec<(f64, Rig)>,
    /// Times of hard cuts: values step there instead of blending.
    pub cuts: Vec<f64>,
}

pub mod gltf;
pub mod report;
pub mod xml;
