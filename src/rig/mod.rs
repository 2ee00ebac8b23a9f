//! The light rig the SPICE core builds, and its writers (rig XML, glTF 2.0).

use crate::common::geometry::{Quat, Vec3};
use crate::scene::LightKind;
use serde::{Deserialize, Serialize};

/// The part a light plays in the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The key light: the main light, from the analysis's θ and β.
    Key,
    /// The fill light: the key mirrored through the camera axis, at the key's level over
    /// the key/fill ratio.
    Fill,
    /// The back (rim) light: behind the character, raised, at half the key's level.
    Back,
    /// One of the two keys of a cross-key setup (`cross_key_1`, `cross_key_2`).
    CrossKey,
    /// The light of a character after the main one (`additional_K`), in the key's
    /// direction.
    Additional,
}

/// One light of a rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigLight {
    /// Node name: `key`, `fill`, `back`, `cross_key_1`, ...
    pub name: String,
    /// The part it plays (key, fill, back, cross key, additional).
    pub role: Role,
    /// Point, spot or directional.
    pub kind: LightKind,
    /// Unity intensity units, as in the SPICE paper (needed intensity x range).
    pub intensity: f64,
    /// Metres.
    pub range: f64,
    /// Full cone angle in degrees (spot lights).
    pub spot_angle: f64,
    /// The light's physical level: illuminance in lux it delivers at `target`
    /// (`crate::common::units`; the glTF intensity is this × distance² in candela).
    pub illuminance: f64,
    /// Linear RGB in [0, 1] (glTF's `color`).
    pub colour: [f64; 3],
    /// Where the light stands: internal frame (right-handed, +Y up, glTF's), metres.
    pub position: Vec3,
    /// Aims the light's local -Z exactly at `target`.
    pub rotation: Quat,
    /// The point it aims at, usually on its character: internal frame, metres.
    pub target: Vec3,
    /// The emitter's diameter in metres: a disk facing `target` whose size softens the
    /// shadows (the fit sets the key's from the reference's hardness, `docs/placement.md`).
    /// 0: a point (hard shadows), as SPICE places every light.
    #[serde(default)]
    pub size: f64,
}

/// The largest angular diameter (degrees) of a rig light seen from its target
/// ([`Rig::with_light_angle`]): a 1.5 m softbox 2 m away.
pub const MAX_LIGHT_ANGLE: f64 = 41.0;

/// Whether `light` takes a rig's light size: every light but a directional one (a sun's size
/// is an angle already, and SPICE places none).
pub fn sized(light: &RigLight) -> bool {
    light.kind != LightKind::Directional
}

/// The emitter diameter (metres) of a light `distance` metres from its target whose disk
/// spans `angle` degrees there.
pub fn size_for_angle(angle: f64, distance: f64) -> f64 {
    2.0 * distance * (0.5 * angle.to_radians()).tan()
}

/// A complete rig for one moment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// `ThreePoint` or `CrossKeys`.
    pub setup: crate::protocol::Setup,
    /// The rig's lights, each named by its role (`key`, `fill`, `cross_key_1`, ...).
    pub lights: Vec<RigLight>,
    /// Lower is better; used to rank alternatives.
    pub score: f64,
    /// How well the rig's preview render reads like the reference, when it was fitted
    /// ([`crate::fit`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<RigFit>,
}

impl Rig {
    /// The rig with every sized light ([`sized`]) a disk spanning `angle` degrees seen from
    /// its target, each at its own distance (0: points).
    pub fn with_light_angle(&self, angle: f64) -> Rig {
        let mut out = self.clone();
        for l in out.lights.iter_mut().filter(|l| sized(l)) {
            l.size = if angle > 0.0 {
                size_for_angle(angle, (l.position - l.target).length())
            } else {
                0.0
            };
        }
        out
    }
}

/// What the fit left (`docs/placement.md`, "The fit"): the residuals of the preview
/// render's reading against the reference's, and the factors it set. A residual is `None`
/// where the reference gave nothing to aim at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct RigFit {
    /// Placements tried.
    pub steps: u32,
    /// Image-plane direction residual, degrees (unsigned).
    pub direction: Option<f64>,
    /// Off-axis residual, degrees (unsigned).
    pub off_axis: Option<f64>,
    /// Key/fill ratio read on the render over the goal's.
    pub ratio: Option<f64>,
    /// Frame EV of the render minus the reference's.
    pub ev: Option<f64>,
    /// Angle between the render's light colour and the reference's, degrees.
    pub colour: Option<f64>,
    /// Hardness read on the render minus the reference's, in [-1, 1] (the key's size;
    /// `None` where the reference's hardness was too unsure to aim at, or the render was not
    /// read at the analyser's scale).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hardness: Option<f64>,
    /// Factor on every placed rig light's level.
    pub exposure: f64,
    /// Factor on the scene's own lights (`None`: the scene has none).
    pub scene_lights: Option<f64>,
    /// Wall time of the fit, milliseconds (in `--report` and the studio; not written into
    /// files, which stay the same from run to run).
    #[serde(skip)]
    pub millis: f64,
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
pub mod merge;
pub mod report;
pub mod timeline;
pub mod xml;

impl Role {
    /// Name used in the rig XML `role` attribute and glTF extras.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Key => "key",
            Role::Fill => "fill",
            Role::Back => "back",
            Role::CrossKey => "cross_key",
            Role::Additional => "additional",
        }
    }

    /// Read a `role` name (`key`, `fill`, `back`, `cross_key`, `additional`), case and
    /// surrounding space ignored.
    pub fn parse(s: &str) -> Option<Role> {
        [
            Role::Key,
            Role::Fill,
            Role::Back,
            Role::CrossKey,
            Role::Additional,
        ]
        .into_iter()
        .find(|r| r.as_str().eq_ignore_ascii_case(s.trim()))
    }
}

/// What a rig file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RigContent {
    /// Rigs for a still, ranked best first (at least one).
    Alternatives(Vec<Rig>),
    /// A rig keyed over time, from a video light track.
    Track(RigTrack),
}

/// A rig file: the rig(s) for one scene and one light analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigDocument {
    /// The scene the rig was built for (file path or [`crate::scene::DEFAULT_SCENE_NAME`]).
    pub scene: String,
    /// Where the lighting came from (light XML path, image or video, or a builtin name).
    pub source: String,
    /// The rig alternatives of a still, or the keyed track of a clip.
    pub content: RigContent,
}

impl RigDocument {
    /// The factor the fit set on the scene's own lights: the best rig's, or for a track the
    /// median key's (`None` when not fitted or the scene has no lights).
    pub fn scene_light_factor(&self) -> Option<f64> {
        match &self.content {
            RigContent::Alternatives(v) => {
                v.first().and_then(|r| r.fit).and_then(|f| f.scene_lights)
            }
            RigContent::Track(t) => {
                let mut f: Vec<f64> = t
                    .keys
                    .iter()
                    .filter_map(|(_, r)| r.fit.and_then(|f| f.scene_lights))
                    .collect();
                f.sort_by(f64::total_cmp);
                f.get(f.len() / 2).copied()
            }
        }
    }

    /// The best rig: the first alternative, or the first key of a track.
    pub fn best(&self) -> Option<&Rig> {
        match &self.content {
            RigContent::Alternatives(v) => v.first(),
            RigContent::Track(t) => t.keys.first().map(|(_, r)| r),
        }
    }
}

/// Errors of the rig readers and writers. The Display is the cause only.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// Malformed or invalid rig XML, with the 1-based line of the fault.
    #[error("line {line}: {message}")]
    Xml {
        /// The 1-based line of the fault.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// A rig XML whose `version` this build does not read.
    #[error("rig XML version {found} is not supported (this build reads version {supported})")]
    Version {
        /// The version the file gives.
        found: String,
        /// The version this build reads.
        supported: String,
    },
    /// A rig XML with no rig in it (neither alternatives nor a track).
    #[error("the rig document holds no rig")]
    Empty,
    /// A NaN or infinite number in a rig being written (`at` names the light and key).
    #[error("{at}: {field} is not a finite number")]
    NonFinite {
        /// Which light, and which key of a track.
        at: String,
        /// Which number.
        field: String,
    },
    /// A track whose keys do not share one set of light names, or whose times go backwards.
    #[error("track: {0}")]
    Track(String),
    /// A glTF that cannot be read or written (the cause).
    #[error("glTF output: {0}")]
    Gltf(String),
    /// An external buffer or image of the user's glTF that cannot be carried over.
    #[error("{uri}: {message}")]
    Resource {
        /// The resource's URI, as the glTF gives it.
        uri: String,
        /// Why it cannot be carried over.
        message: String,
    },
}
