//! The SPICE placement core (Andreas et al.): from a light analysis and a 3-D scene to a rig.
//!
//! Stages, in order:
//! - [`bounce`]: FIS 1, the bounce percentage of a surface (colour, gloss, smoothness).
//! - `intensity`: light arriving on a character's camera-facing surface: direct (Eq. 1)
//!   plus bounced (Eq. 7).
//! - [`decision`]: FIS 2, needed intensity and spot angle from situation, point of view,
//!   current intensity, camera distance and emotion.
//! - `candidates`: the candidate-point grid and search (Sections 3.4, Eq. 15).
//! - `shaping`: the reference's setup (three-point or cross keys, theta, beta, key/fill
//!   ratio, colours) turned into ideal light positions, then placed and ranked.
//! - `track`: a video light track turned into a keyed rig.
//! - [`rules`]: the documented generator of the two rule bases shipped in `rules/*.fcl`.
//!
//! The entry points are [`Planner`] (`planner.rs`: prepare a scene once, then rig any number
//! of analyses), [`plan`] (one analysis, ranked alternatives) and [`plan_track`] (a timed
//! light track).
//! `docs/placement.md` documents the model, units and every departure from the paper.

pub mod bounce;
pub(crate) mod candidates;
pub mod decision;
pub(crate) mod follow;
pub(crate) mod intensity;
mod planner;
pub mod rules;
pub(crate) mod shaping;
/// The back light's level as a fraction of the key's.
pub use shaping::BACK_WEIGHT;
pub(crate) mod track;

use crate::common::geometry::{Aabb, Quat, Vec3};
use crate::protocol::Analysis;
use crate::rig::RigTrack;
use crate::scene::{Body, ObjectKind, Scene};

pub use planner::{
    distinct, Placement, Planner, DISTINCT_DEGREES, HEIGHT_BAND_DEGREES, HIGHEST_KEY, NEAR_BAND,
    NEUTRAL, OTHER_SETUP_PENALTY, OTHER_SETUP_PER_ENTROPY,
};
pub use track::plan_track;

/// Errors of the placement core. Display is the cause only.
#[derive(Debug, thiserror::Error)]
pub enum SpiceError {
    /// The scene names no active camera, so there is no point of view to light for.
    #[error("the scene has no active camera")]
    NoActiveCamera,
    /// The scene has no character to light.
    #[error("the scene has no character (no object named char_... or tagged Character)")]
    NoCharacter,
    /// A number of the scene or the analysis is NaN or infinite.
    #[error("{what} is not a finite number")]
    NotFinite {
        /// Which number, and whose (an object, the camera, a light).
        what: String,
    },
    /// A placement option out of its range.
    #[error("{name}: {message}")]
    InvalidOption {
        /// The option, named as its CLI flag (`grid-spacing`, `range`, ...).
        name: &'static str,
        /// What its values must be.
        message: String,
    },
    /// A fuzzy system failed to evaluate.
    #[error("{system} FIS: {message}")]
    Fis {
        /// The system's name (bounce or decision).
        system: String,
        /// The fuzzy engine's cause.
        message: String,
    },
    /// The light document holds no analysis to place a rig for.
    #[error("the light document holds no analysis")]
    NoAnalysis,
    /// An analysis of a track without a time, or with a time before the one before it.
    #[error("analysis {index}: {message}")]
    InvalidTrack {
        /// The analysis, 0-based in document order.
        index: usize,
        /// What is wrong with its timing.
        message: String,
    },
    /// No candidate point is within one range of a light's target and clear of the objects.
    #[error("no candidate point can light {target} within range {range} m: the room is too small or too crowded")]
    NoValidPosition {
        /// The character the light was for.
        target: String,
        /// The light range searched, metres.
        range: f64,
    },
}

/// A fuzzy inference system as the placement core uses it: inputs in declared order, outputs
/// in declared order. Implemented by [`crate::fuzzy::System`] and by plain closures (tests).
pub trait Inference {
    /// The outputs for `inputs` (both in declared order); the remarks are dropped.
    fn infer(&self, inputs: &[f64]) -> Result<Vec<f64>, SpiceError> {
        self.infer_noting(inputs).map(|(outputs, _)| outputs)
    }

    /// The outputs and the system's remarks (clamped inputs, no rule fired).
    fn infer_noting(&self, inputs: &[f64]) -> Result<(Vec<f64>, Vec<String>), SpiceError>;
}

impl<F: Fn(&[f64]) -> Vec<f64>> Inference for F {
    fn infer_noting(&self, inputs: &[f64]) -> Result<(Vec<f64>, Vec<String>), SpiceError> {
        Ok((self(inputs), Vec::new()))
    }
}

impl Inference for crate::fuzzy::System {
    fn infer_noting(&self, inputs: &[f64]) -> Result<(Vec<f64>, Vec<String>), SpiceError> {
        let e = self.evaluate(inputs).map_err(|e| SpiceError::Fis {
            system: self.name().to_string(),
            message: e.to_string(),
        })?;
        let mut notes: Vec<String> = e
            .clamped
            .iter()
            .map(|c| {
                format!(
                    "{} {} is outside its range; {} used",
                    c.input, c.given, c.used
                )
            })
            .collect();
        notes.extend(e.warnings);
        Ok((e.outputs, notes))
    }
}

/// The two fuzzy systems SPICE uses.
#[derive(Clone, Copy)]
pub struct Systems<'a> {
    /// FIS 1: [colour, gloss, smoothness] → [bounce %].
    pub bounce: &'a dyn Inference,
    /// FIS 2: [situation, point of view, current intensity, camera distance, emotion] →
    /// [needed intensity 0-20, spot angle 0-180].
    pub decision: &'a dyn Inference,
}

/// Placement settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Candidate grid spacing, metres (paper: 0.5).
    pub grid_spacing: f64,
    /// Range of every added light, metres (paper: 3). Also the ideal light distance.
    pub range: f64,
    /// Clearance kept between a light and every object's box, metres.
    pub clearance: f64,
    /// Largest candidate grid before the spacing is coarsened.
    pub point_budget: usize,
    /// Number of ranked alternative rigs to return (at least 1).
    pub alternatives: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            grid_spacing: candidates::DEFAULT_SPACING,
            range: 3.0,
            clearance: candidates::DEFAULT_CLEARANCE,
            point_budget: candidates::DEFAULT_POINT_BUDGET,
            alternatives: 1,
        }
    }
}

/// Smallest candidate grid spacing, metres.
pub const MIN_GRID_SPACING: f64 = 0.01;
/// Smallest light range, metres.
pub const MIN_RANGE: f64 = 0.01;
/// Smallest candidate point budget.
pub const MIN_POINT_BUDGET: usize = 8;

impl Options {
    /// Refuse options the placement cannot use (non-finite, or spacing and range under
    /// [`MIN_GRID_SPACING`] and [`MIN_RANGE`], a negative clearance, alternatives outside 1 to
    /// [`MAX_ALTERNATIVES`], a budget under [`MIN_POINT_BUDGET`] points), with a
    /// [`SpiceError::InvalidOption`] that names the option as its CLI flag does
    /// (`grid-spacing`, `range`, `clearance`, `alternatives`, `point-budget`).
    pub fn validate(&self) -> Result<(), SpiceError> {
        let positive = |name: &'static str, v: f64, min: f64| {
            if v.is_finite() && v >= min {
                Ok(())
            } else {
                Err(SpiceError::InvalidOption {
                    name,
                    message: format!("must be a finite number >= {min}, got {v}"),
                })
            }
        };
        positive("grid-spacing", self.grid_spacing, MIN_GRID_SPACING)?;
        positive("range", self.range, MIN_RANGE)?;
        positive("clearance", self.clearance, 0.0)?;
        if self.alternatives == 0 || self.alternatives > MAX_ALTERNATIVES {
            return Err(SpiceError::InvalidOption {
                name: "alternatives",
                message: format!("must be 1 to {MAX_ALTERNATIVES}, got {}", self.alternatives),
            });
        }
        if self.point_budget < MIN_POINT_BUDGET {
            return Err(SpiceError::InvalidOption {
                name: "point-budget",
                message: format!(
                    "must be at least {MIN_POINT_BUDGET}, got {}",
                    self.point_budget
                ),
            });
        }
        Ok(())
    }
}

/// Most alternatives one call returns.
pub const MAX_ALTERNATIVES: usize = 100;

/// The decision for one character.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The character's object name in the scene.
    pub name: String,
    /// The point lights aim at: the centre of the character's box.
    pub aim: Vec3,
    /// Light on its camera-facing surface (Eq. 1 + Eq. 7).
    pub surface: intensity::SurfaceLight,
    /// FIS 2 inputs: situation, point of view, current intensity, camera distance, emotion.
    pub inputs: [f64; 5],
    /// FIS 2 outputs.
    pub needed_intensity: f64,
    /// FIS 2 output: the spot's full cone angle, degrees (0-180).
    pub spot_angle: f64,
}

/// Rotation that points a light's local -Z from `from` at `to`, keeping +Y up.
pub fn aim(from: Vec3, to: Vec3) -> Quat {
    Quat::look_rotation(to - from, Vec3::Y)
}

/// One analysis → ranked alternatives.
pub fn plan(
    scene: &Scene,
    analysis: &Analysis,
    systems: Systems<'_>,
    options: Options,
) -> Result<Placement, SpiceError> {
    let planner = Planner::new(scene, systems, options)?;
    let mut placement = planner.rigs(analysis)?;
    let mut warnings = planner.warnings().to_vec();
    warnings.append(&mut placement.warnings);
    placement.warnings = warnings;
    Ok(placement)
}

/// A keyed rig from a light document (see `track`).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackPlacement {
    /// The rig keyed at each analysis's time, with the document's cuts.
    pub track: RigTrack,
    /// What the placement warned about, one line each.
    pub warnings: Vec<String>,
}

/// The scene checks placement needs: an active camera, a character, finite numbers.
pub fn check_scene(scene: &Scene) -> Result<(), SpiceError> {
    let finite = |what: String, v: Vec3| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(SpiceError::NotFinite { what })
        }
    };
    for b in &scene.bodies {
        finite(format!("the position of {}", b.name), b.position)?;
        finite(format!("the dimension of {}", b.name), b.dimension)?;
        if !b.rotation.is_finite() {
            return Err(SpiceError::NotFinite {
                what: format!("the rotation of {}", b.name),
            });
        }
    }
    for c in &scene.cameras {
        finite(format!("the position of {}", c.name), c.position)?;
        if !c.rotation.is_finite() {
            return Err(SpiceError::NotFinite {
                what: format!("the rotation of {}", c.name),
            });
        }
    }
    for l in &scene.lights {
        finite(format!("the position of {}", l.name), l.position)?;
        if !l.rotation.is_finite() || !l.intensity.is_finite() {
            return Err(SpiceError::NotFinite {
                what: format!("the rotation or intensity of {}", l.name),
            });
        }
    }
    if scene.active_camera().is_none() {
        return Err(SpiceError::NoActiveCamera);
    }
    if scene.characters().next().is_none() {
        return Err(SpiceError::NoCharacter);
    }
    Ok(())
}

/// The room the grid fills: [`Scene::bounds`], the planes' box, when the planes enclose the
/// characters. A side the planes leave open (no plane reaches past the characters there: a
/// scene with only a floor is open above; one without planes is open everywhere) extends to
/// the outermost object, camera or light on that side plus one light range.
pub fn room_bounds(scene: &Scene, range: f64) -> Aabb {
    let mut everything: Vec<Aabb> = scene.bodies.iter().map(Body::bounds).collect();
    everything.extend(scene.cameras.iter().map(|c| Aabb {
        min: c.position,
        max: c.position,
    }));
    everything.extend(scene.lights.iter().map(|l| Aabb {
        min: l.position,
        max: l.position,
    }));
    let union = |boxes: &mut dyn Iterator<Item = Aabb>| boxes.reduce(|a, b| a.union(&b));
    let Some(all) = union(&mut everything.iter().copied()) else {
        return scene.bounds();
    };
    let planes = union(
        &mut scene
            .bodies
            .iter()
            .filter(|b| b.kind == ObjectKind::Plane)
            .map(Body::bounds),
    );
    let characters = union(&mut scene.characters().map(Body::bounds)).unwrap_or(all);
    let Some(planes) = planes else {
        let grow = Vec3::new(range, range, range);
        return Aabb {
            min: all.min - grow,
            max: all.max + grow,
        };
    };
    let (mut lo, mut hi) = (planes.min.to_array(), planes.max.to_array());
    let (all_lo, all_hi) = (all.min.to_array(), all.max.to_array());
    let (c_lo, c_hi) = (characters.min.to_array(), characters.max.to_array());
    for a in 0..3 {
        if hi[a] < c_hi[a] {
            hi[a] = all_hi[a] + range;
        }
        if lo[a] > c_lo[a] {
            lo[a] = all_lo[a] - range;
        }
    }
    // A wall (a plane thin across an axis) beyond the characters closes the room on that
    // side, even where another plane (a floor larger than the room) reaches further: a
    // light behind it could not reach the character (found by the fit: a key placed
    // behind the default set's right wall, over its wider floor).
    for p in scene.bodies.iter().filter(|b| b.kind == ObjectKind::Plane) {
        let b = p.bounds();
        let (b_lo, b_hi) = (b.min.to_array(), b.max.to_array());
        for a in 0..3 {
            if b_hi[a] - b_lo[a] > WALL_THICKNESS {
                continue;
            }
            if b_lo[a] >= c_hi[a] {
                hi[a] = hi[a].min(b_lo[a]);
            } else if b_hi[a] <= c_lo[a] {
                lo[a] = lo[a].max(b_hi[a]);
            }
        }
    }
    Aabb {
        min: Vec3::from_array(lo),
        max: Vec3::from_array(hi),
    }
}

/// A plane at most this thick across an axis (metres) is a wall across that axis.
pub const WALL_THICKNESS: f64 = 0.05;

/// Situation (0-100) when the storyboard gives none: crowding from the number of characters
/// (1: quiet 25, 2: neutral 50, 3-4: crowded 75, 5+: very crowded 100).
pub fn situation_from_count(characters: usize) -> f64 {
    match characters {
        0 | 1 => 25.0,
        2 => 50.0,
        3 | 4 => 75.0,
        _ => 100.0,
    }
}

#[cfg(test)]
mod planner_tests;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_refused_with_the_option_name() {
        assert!(Options::default().validate().is_ok());
        let base = Options::default;
        for (opts, option, words) in [
            (
                Options {
                    grid_spacing: 0.0,
                    ..base()
                },
                "grid-spacing",
                ">= 0.01, got 0",
            ),
            (
                Options {
                    range: f64::NAN,
                    ..base()
                },
                "range",
                "got NaN",
            ),
            (
                Options {
                    clearance: -1.0,
                    ..base()
                },
                "clearance",
                ">= 0, got -1",
            ),
            (
                Options {
                    alternatives: 0,
                    ..base()
                },
                "alternatives",
                "1 to 100, got 0",
            ),
            (
                Options {
                    alternatives: 101,
                    ..base()
                },
                "alternatives",
                "got 101",
            ),
            (
                Options {
                    point_budget: 7,
                    ..base()
                },
                "point-budget",
                "at least 8, got 7",
            ),
        ] {
            match opts.validate() {
                Err(e @ SpiceError::InvalidOption { name, .. }) => {
                    assert_eq!(name, option);
                    let text = e.to_string();
                    assert!(text.starts_with(&format!("{option}: must be")), "{text}");
                    assert!(text.contains(words), "{text:?} should say {words}");
                }
                other => panic!("{opts:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn open_sets_grow_by_one_range() {
        let body = Body {
            name: "char_a".into(),
            kind: ObjectKind::Character,
            position: Vec3::new(1.0, 1.0, -2.0),
            rotation: Quat::IDENTITY,
            dimension: Vec3::new(1.0, 2.0, 1.0),
            surface: None,
            emotion: None,
        };
        let mut scene = Scene {
            name: "open".into(),
            bodies: vec![body.clone()],
            cameras: vec![],
            lights: vec![],
            storyboard: Default::default(),
            default_surface: crate::scene::Surface {
                colour: 128.0,
                gloss: 50.0,
                smoothness: 50.0,
            },
        };
        let room = room_bounds(&scene, 3.0);
        assert_eq!(room.min, Vec3::new(-2.5, -3.0, -5.5));
        assert_eq!(room.max, Vec3::new(4.5, 5.0, 1.5));
        // A floor alone closes the room below and round the sides, not above: the room rises
        // one range above the highest object.
        scene.bodies.push(Body {
            name: "pln_floor".into(),
            kind: ObjectKind::Plane,
            position: Vec3::ZERO,
            dimension: Vec3::new(10.0, 0.0, 10.0),
            ..body.clone()
        });
        let room = room_bounds(&scene, 3.0);
        assert_eq!(room.min, Vec3::new(-5.0, 0.0, -5.0));
        assert_eq!(room.max, Vec3::new(5.0, 5.0, 5.0));
        // A ceiling closes it: the planes' box.
        scene.bodies.push(Body {
            name: "pln_ceiling".into(),
            kind: ObjectKind::Plane,
            position: Vec3::new(0.0, 4.0, 0.0),
            dimension: Vec3::new(10.0, 0.0, 10.0),
            ..body
        });
        let room = room_bounds(&scene, 3.0);
        assert_eq!(room, scene.bounds());
        assert_eq!(room.max, Vec3::new(5.0, 4.0, 5.0));
    }

    #[test]
    fn situation_from_crowding() {
        assert_eq!(situation_from_count(1), 25.0);
        assert_eq!(situation_from_count(2), 50.0);
        assert_eq!(situation_from_count(4), 75.0);
        assert_eq!(situation_from_count(9), 100.0);
    }
}
