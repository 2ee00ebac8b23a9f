//! The 3-D scene the SPICE core lights: objects named by the paper's prefix convention
//! (Table 3), their attributes (Table 4) and the storyboard parameters (Tables 6 and 11).
//!
//! Everything here is in the internal frame (right-handed, +Y up, metres; see
//! [`crate::geometry`]). Readers convert from each file format's own convention.

use crate::geometry::{Aabb, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Object kinds of SPICE Table 3, with their name prefixes and tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObjectKind {
    /// `char_`, tag `Character`.
    Character,
    /// `supp_`, tag `Support`.
    Support,
    /// `cam_`, tag `Camera`.
    Camera,
    /// `lgt_`, tag `Light`.
    Light,
    /// `pln_`, tag `Plane`.
    Plane,
    /// `ui_`, tag `UI` (ignored by lighting).
    Ui,
}

/// Surface parameters of the bounce FIS (SPICE Table 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    /// Grey level of the surface colour, 0 (black) to 255 (white).
    pub colour: f64,
    /// Gloss level, 0-100.
    pub gloss: f64,
    /// Smoothness level, 0-100.
    pub smoothness: f64,
}

/// A character, support or plane: a box with a pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Body {
    pub name: String,
    pub kind: ObjectKind,
    /// Centre of the box.
    pub position: Vec3,
    pub rotation: Quat,
    /// Full extent of the box along its local axes (metres).
    pub dimension: Vec3,
    /// Surface parameters; `None` uses the scene's default surface.
    pub surface: Option<Surface>,
    /// Characters only: emotion 0 (very sad/angry) to 100 (very happy/calm).
    pub emotion: Option<f64>,
}

impl Body {
    /// World-space axis-aligned bounds of the (possibly rotated) box.
    pub fn bounds(&self) -> Aabb {
        let h = self.dimension * 0.5;
        let mut min = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut max = -min;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let c = self.position
                        + self
                            .rotation
                            .rotate(Vec3::new(h.x * sx, h.y * sy, h.z * sz));
                    min = min.min(c);
                    max = max.max(c);
                }
            }
        }
        Aabb { min, max }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    Directional,
    Point,
    Spot,
}

/// A light already in the scene (`lgt_`), or one the rig adds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneLight {
    pub name: String,
    pub kind: LightKind,
    pub position: Vec3,
    /// The light shines down its local -Z.
    pub rotation: Quat,
    /// Unity intensity units (the paper's); see `docs/rig.md` for conversions.
    pub intensity: f64,
    /// Linear RGB, each in [0, 1].
    pub colour: [f64; 3],
    /// Point and spot only (metres).
    pub range: Option<f64>,
    /// Spot only: full cone angle in degrees (Unity's spotAngle).
    pub spot_angle: Option<f64>,
}

/// A camera (`cam_`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub name: String,
    pub position: Vec3,
    /// The camera looks down its local -Z.
    pub rotation: Quat,
    /// Vertical field of view, degrees.
    pub yfov: f64,
    pub active: bool,
}

/// Storyboard parameters recorded by the paper's Parameter Extractor (SPICE Table 11).
/// `None` means "derive from the geometry" (see `docs/scene.md`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Storyboard {
    /// 0 (very quiet) to 100 (very crowded).
    pub situation: Option<f64>,
    /// 0 (bird view) to 100 (worm view).
    pub point_of_view: Option<f64>,
    /// 0 (extreme long shot) to 100 (extreme close-up).
    pub camera_distance: Option<f64>,
    /// 0 (very dark) to 100 (very bright).
    pub current_intensity: Option<f64>,
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub name: String,
    /// Characters, supports and planes.
    pub bodies: Vec<Body>,
    pub cameras: Vec<Camera>,
    pub lights: Vec<SceneLight>,
    pub storyboard: Storyboard,
    /// Surface used for bodies that do not name one.
    pub default_surface: Surface,
}

impl Scene {
    pub fn characters(&self) -> impl Iterator<Item = &Body> {
        self.bodies
            .iter()
            .filter(|b| b.kind == ObjectKind::Character)
    }
    pub fn active_camera(&self) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.active)
    }
}

pub mod gltf;
pub mod xml;
