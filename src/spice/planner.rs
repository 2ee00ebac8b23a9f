//! The [`Planner`]: a scene prepared once (camera, candidate grid, the decision per
//! character), then shaped and placed rigs for any number of analyses, ranked, with the
//! other setup and the other height band as alternatives (`docs/placement.md`).

use super::{
    aim, candidates, check_scene, follow, intensity, room_bounds, shaping, situation_from_count,
    Options, SpiceError, Systems, Target,
};
use crate::common::geometry::{Aabb, Vec3};
use crate::protocol::{Analysis, Setup};
use crate::rig::{Rig, RigLight};
use crate::scene::{Body, Camera, LightKind, Scene};

/// Neutral value (0-100) used for a storyboard parameter the scene neither gives nor lets us
/// derive (emotion of a character without one).
pub const NEUTRAL: f64 = 50.0;

/// A scene prepared for rigging: camera, candidate grid and the decision per character are
/// computed once; [`Planner::rigs`] then shapes and places rigs for any analysis.
#[derive(Debug, Clone)]
pub struct Planner {
    camera: Camera,
    room: Aabb,
    grid: candidates::Grid,
    /// The main character first (the scene's main character), then the others.
    targets: Vec<Target>,
    /// Per target: the grid points within range, prepared for the candidate search.
    reach: Vec<candidates::Reach>,
    /// The valid space in continuous coordinates (for the keys of a shot).
    space: follow::Space,
    options: Options,
    warnings: Vec<String>,
}

/// Ranked rigs for one analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Best first; `score` ascending.
    pub rigs: Vec<Rig>,
    /// What the placement warned about (coarsened grid, derived values, setups), one line
    /// each.
    pub warnings: Vec<String>,
}

impl Planner {
    /// Check the scene, build the candidate grid and run both FIS for every character.
    pub fn new(scene: &Scene, systems: Systems<'_>, options: Options) -> Result<Self, SpiceError> {
        options.validate()?;
        check_scene(scene)?;
        let camera = scene
            .active_camera()
            .cloned()
            .ok_or(SpiceError::NoActiveCamera)?;
        let mut warnings = Vec::new();
        let room = room_bounds(scene, options.range);
        // Only the part of the room within one range of a character can hold a light.
        let reach = Vec3::new(options.range, options.range, options.range);
        let region = scene
            .characters()
            .map(|c| Aabb {
                min: c.position - reach,
                max: c.position + reach,
            })
            .reduce(|a, b| a.union(&b))
            .ok_or(SpiceError::NoCharacter)?;
        let grid = candidates::build(
            &room,
            &region,
            &scene.bodies,
            &camera,
            options.grid_spacing,
            options.clearance,
            options.point_budget,
        );
        if let Some(w) = &grid.warning {
            warnings.push(w.clone());
        }
        let storyboard = scene.derived_storyboard();
        // The main character first (the scene's: the first `char_` object), then the others.
        let main = scene.main_character().ok_or(SpiceError::NoCharacter)?;
        let characters: Vec<&Body> = std::iter::once(main)
            .chain(scene.characters().filter(|c| !std::ptr::eq(*c, main)))
            .collect();
        let situation = storyboard
            .situation
            .unwrap_or_else(|| situation_from_count(characters.len()));
        let mut targets = Vec::with_capacity(characters.len());
        for c in characters {
            let surface = intensity::surface_light(scene, c, camera.position, systems.bounce)?;
            let current = storyboard
                .current_intensity
                .unwrap_or_else(|| intensity::current_intensity(surface.total()));
            let inputs = [
                situation,
                storyboard.point_of_view.unwrap_or(NEUTRAL),
                current,
                storyboard.camera_distance.unwrap_or(NEUTRAL),
                c.emotion.unwrap_or(NEUTRAL),
            ];
            let (out, notes) = systems.decision.infer_noting(&inputs)?;
            warnings.extend(
                notes
                    .into_iter()
                    .map(|n| format!("decision FIS for {}: {n}", c.name)),
            );
            let (Some(&needed), Some(&spot)) = (out.first(), out.get(1)) else {
                return Err(SpiceError::Fis {
                    system: "decision".into(),
                    message: format!("expected 2 outputs, got {}", out.len()),
                });
            };
            if !needed.is_finite() || !spot.is_finite() {
                return Err(SpiceError::Fis {
                    system: "decision".into(),
                    message: format!("outputs are not finite ({needed}, {spot})"),
                });
            }
            targets.push(Target {
                name: c.name.clone(),
                aim: c.position,
                surface,
                inputs,
                needed_intensity: needed.max(0.0),
                spot_angle: spot.clamp(1.0, 179.0),
            });
        }
        let reach = targets
            .iter()
            .map(|t| candidates::Reach::new(t.aim, options.range, &grid, &[]))
            .collect();
        let space = follow::Space::new(room, &camera, &scene.bodies, options.clearance);
        Ok(Planner {
            camera,
            room,
            grid,
            space,
            targets,
            reach,
            options,
            warnings,
        })
    }

    /// The characters to light, the main one first, each with its FIS 2 decision.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }
    /// The candidate grid after SPICE's eliminations.
    pub fn grid(&self) -> &candidates::Grid {
        &self.grid
    }
    /// The room the grid fills ([`super::room_bounds`]): internal frame, metres.
    pub fn room(&self) -> Aabb {
        self.room
    }
    /// The scene's active camera, from which the rig is planned.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }
    /// The placement settings, as checked.
    pub fn options(&self) -> &Options {
        &self.options
    }
    /// Warnings from preparing the scene (coarsened grid, derived values).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The lights the analysis asks for, each with its goal: the setup for the main character
    /// and one `additional` light per other character, in the key's camera-relative direction.
    fn wanted(&self, analysis: &Analysis) -> Vec<(shaping::IdealLight, usize)> {
        let mut out = Vec::new();
        for (i, t) in self.targets.iter().enumerate() {
            let frame = shaping::CameraFrame::new(&self.camera, t.aim);
            let ideals = shaping::ideal_lights(
                &analysis.setup,
                &analysis.direction,
                &analysis.colour,
                analysis.light.as_ref(),
                &frame,
            );
            if i == 0 {
                out.extend(ideals.into_iter().map(|l| (l, i)));
            } else if let Some(first) = ideals.into_iter().next() {
                out.push((
                    shaping::IdealLight {
                        name: format!("additional_{i}"),
                        role: crate::rig::Role::Additional,
                        weight: 1.0,
                        ..first
                    },
                    i,
                ));
            }
        }
        out
    }

    /// Ranked rigs (up to `options.alternatives`) for one analysis: the best rig, and for
    /// more than one the designer alternatives (`docs/placement.md`, Alternatives).
    pub fn rigs(&self, analysis: &Analysis) -> Result<Placement, SpiceError> {
        let n = self.options.alternatives;
        if n > 1 {
            return self.designer_rigs(&effective(analysis), n);
        }
        self.best(analysis)
    }

    /// The best rig alone for one analysis, whatever `options.alternatives` asks: the
    /// first of [`Planner::rigs`]' ranked rigs (the designer alternatives' rank 1 is this
    /// rig), without the alternatives' placements. The fit's search reads this one.
    pub fn best(&self, analysis: &Analysis) -> Result<Placement, SpiceError> {
        let analysis = &*effective(analysis);
        let mut warnings = Vec::new();
        let rig = self.best_rig(analysis, &mut warnings)?;
        Ok(Placement {
            rigs: rig.into_iter().collect(),
            warnings,
        })
    }

    /// The best rig for a still: the continuous placement (each light along its ideal
    /// direction as far as the range allows, searched round when blocked; [`follow`]) or the
    /// grid's best, whichever scores lower. The continuous one puts the key on θ's own
    /// direction instead of the nearest grid point's (the closed loop of
    /// `tests/suite/render/closed_loop.rs` reads θ back within 15° this way, not on the
    /// grid).
    fn best_rig(
        &self,
        analysis: &Analysis,
        warnings: &mut Vec<String>,
    ) -> Result<Option<Rig>, SpiceError> {
        let grid = self
            .grid_rigs(self.wanted(analysis), analysis.setup, 1, None, warnings)?
            .into_iter()
            .next();
        let continuous = self
            .follow(analysis, &std::collections::HashMap::new(), None, warnings)
            .ok()
            .map(|(rig, _)| rig)
            .filter(|r| !r.lights.is_empty());
        Ok(match (grid, continuous) {
            (Some(g), Some(c)) => Some(if c.score <= g.score { c } else { g }),
            (g, c) => g.or(c),
        })
    }

    /// The `n` best rigs of one set of wanted lights on the grid: each light's ranked
    /// choices (`n + 2`; with `apart`, only choices at least that many degrees apart seen
    /// from the target), combined by lowest score sum, no two lights on one point.
    fn grid_rigs(
        &self,
        wanted: Vec<(shaping::IdealLight, usize)>,
        setup: crate::protocol::Setup,
        n: usize,
        apart: Option<f64>,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<Rig>, SpiceError> {
        let range = self.options.range;
        let mut lights: Vec<(shaping::IdealLight, &Target, Vec<candidates::Choice>)> = Vec::new();
        for (ideal, ti) in wanted {
            let (Some(target), Some(reach)) = (self.targets.get(ti), self.reach.get(ti)) else {
                continue;
            };
            // `candidates::choose` for the goal (target.aim, ideal.direction, range), on the
            // points prepared once per target.
            let choices = match apart {
                None => reach.choose(ideal.direction, n + 2),
                Some(degrees) => clusters(
                    reach.choose(ideal.direction, 4 * n + 8),
                    target.aim,
                    degrees,
                    n + 2,
                ),
            };
            if choices.is_empty() {
                left_out(warnings, range, &target.name, &ideal.name);
                continue;
            }
            lights.push((ideal, target, choices));
        }
        if lights.is_empty() {
            return Err(self.no_valid_position(range));
        }
        let option_lists: Vec<Vec<f64>> = lights
            .iter()
            .map(|(_, _, c)| c.iter().map(|c| c.score).collect())
            .collect();
        let positions: Vec<Vec<Vec3>> = lights
            .iter()
            .map(|(_, _, c)| c.iter().map(|c| c.position).collect())
            .collect();
        let min_gap = 0.5 * self.grid.spacing;
        let combos = k_best(&option_lists, n, |idx| {
            // No two lights of one rig on the same point.
            for a in 0..idx.len() {
                for b in a + 1..idx.len() {
                    if positions[a][idx[a]].distance(positions[b][idx[b]]) < min_gap {
                        return false;
                    }
                }
            }
            true
        });
        let rigs = combos
            .into_iter()
            .map(|(score, idx)| Rig {
                setup,
                score,
                fit: None,
                lights: lights
                    .iter()
                    .zip(&idx)
                    .map(|((ideal, target, choices), &k)| {
                        let position = choices[k].position;
                        make_light(ideal, target, position, range)
                    })
                    .collect(),
            })
            .collect::<Vec<_>>();
        if rigs.len() < n && apart.is_none() {
            warnings.push(format!(
                "only {} distinct rigs fit this scene ({} asked)",
                rigs.len(),
                n
            ));
        }
        Ok(rigs)
    }
}

/// Of ranked choices, the first and each later one at least `degrees` (seen from `target`)
/// from every one kept before it; at most `n`.
fn clusters(
    choices: Vec<candidates::Choice>,
    target: Vec3,
    degrees: f64,
    n: usize,
) -> Vec<candidates::Choice> {
    let dir = |c: &candidates::Choice| (c.position - target).normalized();
    let mut kept: Vec<candidates::Choice> = Vec::new();
    for c in choices {
        if kept.len() >= n {
            break;
        }
        let d = dir(&c);
        if kept
            .iter()
            .all(|k| follow::angle(dir(k), d).to_degrees() >= degrees)
        {
            kept.push(c);
        }
    }
    kept
}

impl Planner {
    /// The rig for one key of a shot, placed in continuous space (see [`follow`]).
    /// `previous` holds each light's trail (its direction from its target at the key before,
    /// in the same shot); `limit` is the turn allowed since then (radians), `None` at a
    /// shot's first key. Returns the rig and each light's trail, for the next key.
    pub(crate) fn follow(
        &self,
        analysis: &Analysis,
        previous: &std::collections::HashMap<String, follow::Trail>,
        limit: Option<f64>,
        warnings: &mut Vec<String>,
    ) -> Result<(Rig, Vec<(String, follow::Trail)>), SpiceError> {
        let analysis = &*effective(analysis);
        let range = self.options.range;
        let mut lights = Vec::new();
        let mut directions = Vec::new();
        let mut score = 0.0;
        for (ideal, ti) in self.wanted(analysis) {
            let (Some(target), Some(reach)) = (self.targets.get(ti), self.reach.get(ti)) else {
                continue;
            };
            let goal = candidates::Goal {
                target: target.aim,
                direction: ideal.direction,
                range,
            };
            let held = match (previous.get(&ideal.name), limit) {
                (Some(trail), Some(limit)) => self.space.place_following(&goal, trail, limit),
                _ => None,
            };
            // A following light never jumps inside its shot unless nothing in its turn
            // limit is valid (then it takes the best free place).
            let placed = match held {
                Some(h) => Some(h),
                None => self.place_free(&goal, reach).map(|p| (p, goal.direction)),
            };
            let Some((placed, searched)) = placed else {
                left_out(warnings, range, &target.name, &ideal.name);
                continue;
            };
            score += placed.score;
            directions.push((
                ideal.name.clone(),
                follow::Trail {
                    direction: placed.direction,
                    searched,
                },
            ));
            lights.push(make_light(&ideal, target, placed.position, range));
        }
        if lights.is_empty() {
            return Err(self.no_valid_position(range));
        }
        Ok((
            Rig {
                setup: analysis.setup,
                lights,
                score,
                fit: None,
            },
            directions,
        ))
    }

    /// The best place for a goal with no history: the continuous search round its ideal
    /// direction, or the best grid choice when that scores better (or finds nothing).
    fn place_free(
        &self,
        goal: &candidates::Goal,
        reach: &candidates::Reach,
    ) -> Option<follow::Placed> {
        let continuous = self.space.place_free(goal);
        if continuous.is_some_and(|c| c.score <= 1e-3) {
            return continuous;
        }
        let grid = reach.choose(goal.direction, 1).first().and_then(|c| {
            let score = goal.score(c.position)?;
            Some(follow::Placed {
                position: c.position,
                direction: (c.position - goal.target).normalized(),
                score,
            })
        });
        match (continuous, grid) {
            (Some(c), Some(g)) if g.score < c.score => Some(g),
            (Some(c), _) => Some(c),
            (None, g) => g,
        }
    }
}

/// Two rigs a designer would tell apart: different setups, or some light both have (same
/// name, same target) at least this many degrees apart, seen from its target.
pub const DISTINCT_DEGREES: f64 = 15.0;
/// Degrees a height-band alternative raises (or, from high up, lowers) its keys.
pub const HEIGHT_BAND_DEGREES: f64 = 25.0;
/// Highest key elevation (degrees) a height-band alternative raises to; above it lowers.
pub const HIGHEST_KEY: f64 = 70.0;
/// The other setup is offered when the entropy is within this of the selector's band
/// (0.6, 0.65].
pub const NEAR_BAND: f64 = 0.1;
/// Score added to a rig of the other setup: this, plus [`OTHER_SETUP_PER_ENTROPY`] times
/// the entropy's distance outside the selector's band [0.6, 0.65] (0 inside it).
pub const OTHER_SETUP_PENALTY: f64 = 0.25;
/// Score added per unit of the entropy's distance outside the selector's band (see
/// [`OTHER_SETUP_PENALTY`]).
pub const OTHER_SETUP_PER_ENTROPY: f64 = 5.0;

/// The ways an alternative varies the analysed setup (`docs/placement.md`, Alternatives).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Variant {
    mirrored: bool,
    height: bool,
    other_setup: bool,
}

impl Planner {
    /// No light of a rig found a position within `range` metres of its target (named by the
    /// first target, the main character).
    fn no_valid_position(&self, range: f64) -> SpiceError {
        let target = self
            .targets
            .first()
            .map(|t| t.name.clone())
            .unwrap_or_default();
        SpiceError::NoValidPosition { target, range }
    }

    /// The wanted lights of a variant of the analysis.
    fn variant_lights(&self, analysis: &Analysis, v: Variant) -> Vec<(shaping::IdealLight, usize)> {
        let mut lights = self.wanted(analysis);
        for (ideal, ti) in &mut lights {
            let Some(t) = self.targets.get(*ti) else {
                continue;
            };
            if v.mirrored {
                let r = shaping::CameraFrame::new(&self.camera, t.aim).right;
                ideal.direction =
                    (ideal.direction - r * (2.0 * ideal.direction.dot(r))).normalized();
            }
            if v.height
                && matches!(
                    ideal.role,
                    crate::rig::Role::Key | crate::rig::Role::CrossKey
                )
            {
                ideal.direction = other_height_band(ideal.direction);
            }
        }
        lights
    }

    /// Designer alternatives (`n` > 1): the analysed setup's best rigs over distinct
    /// candidate clusters, the key mirrored to the other side of the camera axis, the keys
    /// in another height band, and the other setup when the entropy is near the selector's
    /// band; ranked by score, each at least [`DISTINCT_DEGREES`] from every better one.
    fn designer_rigs(&self, analysis: &Analysis, n: usize) -> Result<Placement, SpiceError> {
        let mut warnings = Vec::new();
        let base = self.wanted(analysis);
        let goals: std::collections::HashMap<String, candidates::Goal> = base
            .iter()
            .filter_map(|(ideal, ti)| {
                let t = self.targets.get(*ti)?;
                Some((
                    ideal.name.clone(),
                    candidates::Goal {
                        target: t.aim,
                        direction: ideal.direction,
                        range: self.options.range,
                    },
                ))
            })
            .collect();
        let other = other_setup(analysis);
        // Per variant, in the order a designer would look at them: the analysed setup's
        // rigs (rank 1 first, then other candidate clusters), the other setup, the key
        // mirrored, the keys in another height band, then their combinations.
        let variants = [
            (false, false, false),
            (false, false, true),
            (true, false, false),
            (false, true, false),
            (true, true, false),
            (true, false, true),
            (false, true, true),
            (true, true, true),
        ];
        let mut groups: Vec<Vec<Rig>> = Vec::with_capacity(variants.len());
        // The other setup's rigs score from the analysed setup's best: their own placement
        // score and the penalty on top.
        let mut best_score = 0.0;
        for (mirrored, height, other_setup) in variants {
            let Some(alt) = (if other_setup {
                other.as_ref()
            } else {
                Some(analysis)
            }) else {
                continue;
            };
            let v = Variant {
                mirrored,
                height,
                other_setup,
            };
            let lights = self.variant_lights(alt, v);
            let mut rigs =
                self.grid_rigs(lights, alt.setup, n, Some(DISTINCT_DEGREES), &mut warnings)?;
            for rig in &mut rigs {
                if other_setup {
                    rig.score += best_score
                        + OTHER_SETUP_PENALTY
                        + OTHER_SETUP_PER_ENTROPY * outside_band(analysis.entropy);
                } else if mirrored || height {
                    // Scored by the analysed setup's own goals.
                    rig.score = rig
                        .lights
                        .iter()
                        .map(|l| {
                            goals
                                .get(&l.name)
                                .and_then(|g| g.score(l.position))
                                .unwrap_or(std::f64::consts::PI)
                        })
                        .sum();
                }
            }
            if groups.is_empty() {
                // Rank 1 is the single best rig (continuous or grid, `best_rig`).
                if let Some(best) = self.best_rig(analysis, &mut warnings)? {
                    if rigs.is_empty() {
                        rigs.push(best);
                    } else {
                        rigs[0] = best;
                    }
                }
                best_score = rigs.first().map_or(0.0, |r| r.score);
            }
            rigs.sort_by(|a, b| a.score.total_cmp(&b.score));
            groups.push(rigs);
        }
        // Round by round, each variant's best rig not too close to one already picked; then
        // ranked by score.
        let mut picked: Vec<Rig> = Vec::with_capacity(n);
        let mut next = vec![0usize; groups.len()];
        while picked.len() < n {
            let mut any = false;
            for (g, rigs) in groups.iter().enumerate() {
                if picked.len() >= n {
                    break;
                }
                while let Some(rig) = rigs.get(next[g]) {
                    next[g] += 1;
                    if picked.iter().all(|r| distinct(r, rig)) {
                        picked.push(rig.clone());
                        any = true;
                        break;
                    }
                }
            }
            if !any {
                break;
            }
        }
        // Stable: rank 1 stays first on a tie.
        picked.sort_by(|a, b| a.score.total_cmp(&b.score));
        let rigs = picked;
        if rigs.len() < n {
            warnings.push(format!(
                "only {} distinct rigs fit this scene ({} asked)",
                rigs.len(),
                n
            ));
        }
        Ok(Placement { rigs, warnings })
    }
}

/// The analysis with the other setup, when its entropy is within [`NEAR_BAND`] of the
/// selector's band.
fn other_setup(analysis: &Analysis) -> Option<Analysis> {
    use crate::analysis::setup::{key_fill_ratio, CROSS_KEYS_ABOVE, THREE_POINT_AT_OR_BELOW};
    let e = analysis.entropy;
    let near = THREE_POINT_AT_OR_BELOW - NEAR_BAND..=CROSS_KEYS_ABOVE + NEAR_BAND;
    if !near.contains(&e) {
        return None;
    }
    let setup = match analysis.setup {
        crate::protocol::Setup::ThreePoint { .. } => crate::protocol::Setup::CrossKeys,
        crate::protocol::Setup::CrossKeys => crate::protocol::Setup::ThreePoint {
            key_fill_ratio: key_fill_ratio(e),
        },
    };
    Some(Analysis {
        setup,
        ..analysis.clone()
    })
}

/// How far `entropy` lies outside the selector's band [0.6, 0.65] (0 inside).
fn outside_band(entropy: f64) -> f64 {
    use crate::analysis::setup::{CROSS_KEYS_ABOVE, THREE_POINT_AT_OR_BELOW};
    (THREE_POINT_AT_OR_BELOW - entropy)
        .max(entropy - CROSS_KEYS_ABOVE)
        .max(0.0)
}

/// A direction raised by [`HEIGHT_BAND_DEGREES`], or lowered by as much when that would
/// take it above [`HIGHEST_KEY`]; its compass bearing kept.
fn other_height_band(d: Vec3) -> Vec3 {
    let elevation = d.y.clamp(-1.0, 1.0).asin().to_degrees();
    let to = if elevation + HEIGHT_BAND_DEGREES <= HIGHEST_KEY {
        elevation + HEIGHT_BAND_DEGREES
    } else {
        elevation - HEIGHT_BAND_DEGREES
    };
    let h = Vec3::new(d.x, 0.0, d.z).normalized();
    if h == Vec3::ZERO {
        return d;
    }
    let (s, c) = to.to_radians().sin_cos();
    (h * c + Vec3::Y * s).normalized()
}

/// Whether two rigs differ by setup or by [`DISTINCT_DEGREES`] in some light both have.
pub fn distinct(a: &Rig, b: &Rig) -> bool {
    if std::mem::discriminant(&a.setup) != std::mem::discriminant(&b.setup) {
        return true;
    }
    a.lights.iter().any(|l| {
        b.lights
            .iter()
            .find(|m| m.name == l.name && m.target == l.target)
            .is_some_and(|m| {
                let (x, y) = (
                    (l.position - l.target).normalized(),
                    (m.position - m.target).normalized(),
                );
                x.dot(y).clamp(-1.0, 1.0).acos().to_degrees() >= DISTINCT_DEGREES
            })
    })
}

/// The added light: needed intensity x range (the paper's rule), FIS 2's spot angle, aimed
/// exactly at the target.
fn make_light(
    ideal: &shaping::IdealLight,
    target: &Target,
    position: Vec3,
    range: f64,
) -> RigLight {
    let needed = target.needed_intensity * ideal.weight;
    // The physical level: FIS 2's needed intensity, raised so that the key dominates the
    // light the scene already puts on the character (crate::common::units::KEY_OVER_EXISTING).
    let level = target
        .needed_intensity
        .max(crate::common::units::KEY_OVER_EXISTING * target.surface.total())
        * ideal.weight;
    RigLight {
        illuminance: crate::common::units::lux(level),
        name: ideal.name.clone(),
        role: ideal.role,
        kind: LightKind::Spot,
        intensity: needed * range,
        range,
        spot_angle: target.spot_angle,
        colour: ideal.colour,
        position,
        rotation: aim(position, target.aim),
        target: target.aim,
        size: 0.0,
    }
}

/// The warning for a light no valid point within `range` of its target could take (once).
fn left_out(warnings: &mut Vec<String>, range: f64, target: &str, light: &str) {
    let w = format!(
        "no valid candidate point within {range} m of {target} for the {light} light; it is \
         left out"
    );
    if !warnings.contains(&w) {
        warnings.push(w);
    }
}

/// The `k` lowest-sum picks of one option per list (each list sorted ascending), best first,
/// that `allowed` accepts. Best-first search over index vectors.
fn k_best(
    lists: &[Vec<f64>],
    k: usize,
    allowed: impl Fn(&[usize]) -> bool,
) -> Vec<(f64, Vec<usize>)> {
    use std::collections::{BTreeSet, BinaryHeap};
    #[derive(PartialEq)]
    struct Node(f64, Vec<usize>);
    impl Eq for Node {}
    impl PartialOrd for Node {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Node {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            // Min-heap on the score, then on the indices for determinism.
            o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
        }
    }
    let sum = |idx: &[usize]| -> f64 { idx.iter().zip(lists).map(|(&i, l)| l[i]).sum() };
    let mut out = Vec::new();
    if lists.iter().any(|l| l.is_empty()) {
        return out;
    }
    let start = vec![0; lists.len()];
    let mut heap = BinaryHeap::new();
    let mut seen = BTreeSet::new();
    heap.push(Node(sum(&start), start.clone()));
    seen.insert(start);
    // Bound the search so a crowded scene where few picks are allowed cannot run away.
    let mut budget = 100_000usize;
    while let Some(Node(score, idx)) = heap.pop() {
        if out.len() >= k || budget == 0 {
            break;
        }
        budget -= 1;
        for j in 0..idx.len() {
            if idx[j] + 1 < lists[j].len() {
                let mut next = idx.clone();
                next[j] += 1;
                if seen.insert(next.clone()) {
                    heap.push(Node(sum(&next), next));
                }
            }
        }
        if allowed(&idx) {
            out.push((score, idx));
        }
    }
    out
}

/// The analysis as the planner reads it: a three-point setup's key/fill ratio is the one
/// read on the subject when that is confident enough ([`shaping::MIN_RATIO_CONFIDENCE`]),
/// so that the rig's lights and its reported ratio agree.
fn effective(analysis: &Analysis) -> std::borrow::Cow<'_, Analysis> {
    match (&analysis.setup, &analysis.light) {
        (Setup::ThreePoint { .. }, Some(l))
            if l.confidence.key_fill_ratio >= shaping::MIN_RATIO_CONFIDENCE
                && l.key_fill_ratio.is_finite() =>
        {
            let mut a = analysis.clone();
            a.setup = Setup::ThreePoint {
                key_fill_ratio: l.key_fill_ratio.max(1.0),
            };
            std::borrow::Cow::Owned(a)
        }
        _ => std::borrow::Cow::Borrowed(analysis),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_best_enumerates_sums_in_order_and_skips_disallowed() {
        let lists = vec![vec![0.0, 1.0, 5.0], vec![0.0, 2.0]];
        let all = k_best(&lists, 10, |_| true);
        let sums: Vec<f64> = all.iter().map(|(s, _)| *s).collect();
        assert_eq!(sums, [0.0, 1.0, 2.0, 3.0, 5.0, 7.0]);
        assert_eq!(all[1].1, [1, 0]);
        let no_diagonal = k_best(&lists, 3, |idx| idx[0] != idx[1]);
        let picks: Vec<Vec<usize>> = no_diagonal.into_iter().map(|(_, i)| i).collect();
        assert_eq!(picks, [vec![1, 0], vec![0, 1], vec![2, 0]]);
        assert!(k_best(&[vec![], vec![1.0]], 3, |_| true).is_empty());
    }
}
