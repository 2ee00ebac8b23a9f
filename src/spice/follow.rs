//! Continuous light placement for the keys of a shot (`docs/placement.md`, "Video tracks").
//!
//! The grid search snaps every light to a 0.5 m lattice, so a track placed key by key makes
//! the lights hop between lattice points. Inside a shot the lights are instead placed in
//! continuous space, each key from the one before:
//!
//! - **Goal direction.** The light's ideal direction (from the setup shaping), turned from
//!   the light's previous direction by at most the shot's turn limit: theta's step plus
//!   [`TURN_MARGIN`] degrees. The first key of a shot has no limit.
//! - **Distance.** Along the goal direction the light goes as far from the target as the
//!   range allows while the point stays valid as the grid's points are: inside the room,
//!   not within the clearance of any object's oriented box, not behind the rearmost object
//!   (computed exactly, ray against boxes). Walls and the room are convex, so this distance
//!   moves continuously with the direction.
//! - **Blocked.** When that point scores badly (the light would stand close to its target),
//!   directions round the goal are searched (rings of [`RING_STEP`] degrees) for the best
//!   score, inside the turn limit for a key that follows a previous one.
//! - **Not searched again** while a following light's ideal stays within
//!   [`RESEARCH_DEGREES`] of the ideal it was last searched for (a track sampled every
//!   millisecond): it keeps its previous place (unless its goal direction is exact).
//! - **Hold.** A following light keeps its place when moving would gain less than
//!   [`HOLD_TOLERANCE`] (so a light whose goal stands still does not drift round the rings),
//!   and never jumps inside its shot unless nothing within its turn limit is valid.
//!
//! The score is the grid's (`candidates::Goal::score`): `|ln(E/N)| + angle to the ideal`.

use super::candidates::{camera_depth, rearmost_depth, Goal};
use crate::common::geometry::{Aabb, Vec3};
use crate::scene::{Body, Camera};

/// Degrees a light may turn per key on top of theta's own step.
pub(crate) const TURN_MARGIN: f64 = 4.0;
/// A following light whose ideal moved less than this (degrees) since its place was last
/// searched for is not searched for again.
pub(crate) const RESEARCH_DEGREES: f64 = 0.5;
/// Angular step (degrees) of the search rings round a blocked direction.
pub(crate) const RING_STEP: f64 = 1.5;
/// Widest ring (degrees) of a free search.
pub(crate) const FREE_SEARCH: f64 = 90.0;
/// Score (radians) a light keeps its place by, against a better place the search finds.
pub(crate) const HOLD_TOLERANCE: f64 = 0.002;
/// A place scoring at most this (radians) is not searched round.
const GOOD_ENOUGH: f64 = 1e-3;
/// Nearest a light may stand to its target (metres).
const MIN_DISTANCE: f64 = 0.05;
/// Radians the rings' bound on a direction's angle to the ideal keeps in hand for rounding
/// (the angles themselves are good to about 1e-7: `acos` near 1).
const PRUNE_MARGIN: f64 = 1e-5;

/// One object's box grown by the clearance, in its own frame.
#[derive(Debug, Clone)]
struct Grown {
    position: Vec3,
    /// The body's rotation inverted: world to box frame.
    inverse: crate::common::geometry::Quat,
    half: Vec3,
    /// The square of the radius of a sphere round the box (its half diagonal, with a hair
    /// to spare for rounding): a line that passes farther from the centre misses the box.
    bound_sq: f64,
}

impl Grown {
    /// [`super::candidates::inside_body`] with the clearance, on the prepared box (the same
    /// arithmetic).
    fn contains(&self, p: Vec3) -> bool {
        let local = self.inverse.rotate(p - self.position);
        let h = self.half;
        local.x.abs() <= h.x && local.y.abs() <= h.y && local.z.abs() <= h.z
    }

    /// The distances `s` at which `target + dir s` is inside the box, `None` when never.
    fn interval(&self, target: Vec3, dir: Vec3) -> Option<(f64, f64)> {
        // Most boxes lie well off the line: the bounding sphere settles them without the
        // rotations of the exact test.
        let c = self.position - target;
        let (cd, dd) = (c.dot(dir), dir.dot(dir));
        if dd > 0.0 && c.dot(c) - cd * cd / dd > self.bound_sq {
            return None;
        }
        let o = self.inverse.rotate(target - self.position).to_array();
        let r = self.inverse.rotate(dir).to_array();
        let h = self.half.to_array();
        let (mut a, mut b) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            if r[k].abs() < 1e-15 {
                if o[k].abs() > h[k] {
                    return None;
                }
                continue;
            }
            let (u, v) = ((-h[k] - o[k]) / r[k], (h[k] - o[k]) / r[k]);
            a = a.max(u.min(v));
            b = b.min(u.max(v));
        }
        (a <= b).then_some((a, b))
    }
}

/// The valid space of a scene, as the candidate grid defines it.
#[derive(Debug, Clone)]
pub(crate) struct Space {
    room: Aabb,
    camera: Camera,
    rear: f64,
    boxes: Vec<Grown>,
}

/// A light placed in continuous space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    pub position: Vec3,
    /// Unit direction from the target.
    pub direction: Vec3,
    pub score: f64,
}

impl Space {
    pub(crate) fn new(room: Aabb, camera: &Camera, bodies: &[Body], clearance: f64) -> Space {
        Space {
            room,
            camera: camera.clone(),
            rear: rearmost_depth(camera, bodies),
            boxes: bodies
                .iter()
                .map(|b| {
                    let half = Vec3::new(
                        b.dimension.x.abs() * 0.5 + clearance,
                        b.dimension.y.abs() * 0.5 + clearance,
                        b.dimension.z.abs() * 0.5 + clearance,
                    );
                    let r = half.dot(half).sqrt() * (1.0 + 1e-9) + 1e-12;
                    Grown {
                        position: b.position,
                        inverse: b.rotation.conjugate(),
                        half,
                        bound_sq: r * r,
                    }
                })
                .collect(),
        }
    }

    /// Whether a light may stand at `p`: the grid's own tests.
    pub(crate) fn valid(&self, p: Vec3) -> bool {
        p.is_finite()
            && self.room.contains(p)
            && camera_depth(&self.camera, p) <= self.rear
            && !self.boxes.iter().any(|g| g.contains(p))
    }

    /// The largest distance `s` in `(MIN_DISTANCE, max]` at which `target + dir s` is valid,
    /// walking inwards past every grown box the point falls in.
    pub(crate) fn free_distance(&self, target: Vec3, dir: Vec3, max: f64) -> Option<f64> {
        if !dir.is_finite() || dir == Vec3::ZERO || !max.is_finite() {
            return None;
        }
        let (t, d) = (target.to_array(), dir.to_array());
        let (lo, hi) = (self.room.min.to_array(), self.room.max.to_array());
        let mut s = max;
        let mut enter = 0.0f64;
        for a in 0..3 {
            if d[a].abs() < 1e-15 {
                if t[a] < lo[a] || t[a] > hi[a] {
                    return None;
                }
                continue;
            }
            let (u, v) = ((lo[a] - t[a]) / d[a], (hi[a] - t[a]) / d[a]);
            s = s.min(u.max(v));
            enter = enter.max(u.min(v));
        }
        let along = dir.dot(self.camera.rotation.forward());
        if along > 0.0 {
            s = s.min((self.rear - camera_depth(&self.camera, target)) / along);
        }
        // Step inwards out of every grown box the point is in (slab test in the box's
        // frame); each step leaves one box for good, so boxes + 1 rounds settle it.
        for _ in 0..=self.boxes.len() {
            let inside = self
                .boxes
                .iter()
                .filter_map(|g| g.interval(target, dir))
                .find(|&(a, b)| a <= s && s <= b);
            match inside {
                Some((a, _)) => s = a - 1e-9 * (1.0 + a.abs()),
                None => break,
            }
        }
        let floor = enter.max(MIN_DISTANCE);
        // Rounding at a face: nudge inwards until the exact tests agree.
        for _ in 0..8 {
            if s.is_nan() || s <= floor {
                return None;
            }
            if self.valid(target + dir * s) {
                return Some(s);
            }
            s -= 1e-7 * (1.0 + s);
        }
        None
    }

    /// The light at its farthest valid place along `dir`, scored against `goal`.
    fn along(&self, goal: &Goal, dir: Vec3) -> Option<Placed> {
        // Just inside the range: at the range itself rounding can put the point past it.
        let s = self.free_distance(goal.target, dir, goal.range * (1.0 - 1e-12))?;
        let position = goal.target + dir * s;
        let score = goal.score(position)?;
        Some(Placed {
            position,
            direction: dir,
            score,
        })
    }

    /// The best place for `goal`: along `first`, else the best of it and the directions on
    /// rings round `centre` up to `widest` degrees.
    fn search(&self, goal: &Goal, first: Vec3, centre: Vec3, widest: f64) -> Option<Placed> {
        let best = self.along(goal, first);
        if best.is_some_and(|b| b.score <= GOOD_ENOUGH) {
            return best;
        }
        let mut best = self.rings(goal, best, centre, widest, RING_STEP, None);
        // Refined round the best ring direction, in finer rings that stay within `widest`
        // of `centre`: the place then moves with the goal by less than a ring step.
        for step in [RING_STEP / 3.0, RING_STEP / 9.0] {
            if let Some(b) = best {
                best = self.rings(
                    goal,
                    best,
                    b.direction,
                    step * 3.0,
                    step,
                    Some((centre, widest)),
                );
            }
        }
        best
    }

    /// `best`, or a better place along the directions on rings `step` degrees apart round
    /// `centre` up to `widest` degrees; with `within`, only directions at most that many
    /// degrees from that direction.
    fn rings(
        &self,
        goal: &Goal,
        mut best: Option<Placed>,
        centre: Vec3,
        widest: f64,
        step: f64,
        within: Option<(Vec3, f64)>,
    ) -> Option<Placed> {
        let cos_within = within.map(|(d, w)| (d, (w.to_radians()).cos() - 1e-12));
        // A place's score is its falloff (never negative) plus its angle to the ideal, and a
        // direction on the ring at `a` from `centre` lies at least `a - offset` from the
        // ideal: once that bound passes the best score, no ring farther out can beat it.
        let offset = angle(centre, goal.direction);
        for (a, ring) in Rings::new(centre, widest, step) {
            if best.is_some_and(|b| a - offset - PRUNE_MARGIN > b.score) {
                break;
            }
            for d in ring {
                if cos_within.is_some_and(|(w, c)| w.dot(d) < c) {
                    continue;
                }
                if let Some(p) = self.along(goal, d) {
                    if best.is_none_or(|b| p.score < b.score) {
                        best = Some(p);
                    }
                }
            }
        }
        best
    }

    /// The best free place for `goal`: its ideal direction, else the best of the rings round
    /// it.
    pub(crate) fn place_free(&self, goal: &Goal) -> Option<Placed> {
        self.search(goal, goal.direction, goal.direction, FREE_SEARCH)
    }

    /// The place of a light that followed `trail` to the key before and may turn by at most
    /// `limit` radians: along its ideal direction turned from its previous direction by at
    /// most the limit when that is exact; else, while its ideal stays within
    /// [`RESEARCH_DEGREES`] of the ideal it was last searched for, its previous place; else the best of the rings within the limit round its previous
    /// direction, held by [`HOLD_TOLERANCE`]. With the ideal direction it was searched for;
    /// `None` when nothing in the limit is valid.
    pub(crate) fn place_following(
        &self,
        goal: &Goal,
        trail: &Trail,
        limit: f64,
    ) -> Option<(Placed, Vec3)> {
        let previous = trail.direction;
        let centre = turn_towards(previous, goal.direction, limit);
        let towards = self.along(goal, centre);
        if let Some(t) = towards.filter(|t| t.score <= GOOD_ENOUGH) {
            return Some((t, goal.direction));
        }
        let stay = self.along(goal, previous);
        let better = |a: Option<Placed>, b: Option<Placed>| match (a, b) {
            (Some(a), Some(b)) if a.score <= b.score + HOLD_TOLERANCE => Some(a),
            (a, None) => a,
            (_, b) => b,
        };
        if angle(trail.searched, goal.direction) < RESEARCH_DEGREES.to_radians() {
            if let Some(p) = stay {
                return Some((p, trail.searched));
            }
        }
        // The rings round `previous` up to the limit: every direction within it.
        let moved = self.search(goal, centre, previous, limit.to_degrees());
        // Stay where it was unless moving scores better: a light whose goal does not move
        // does not drift round the search's rings.
        better(stay, moved).map(|p| (p, goal.direction))
    }
}

/// Where a light stood at the key before, for the next key of its shot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trail {
    /// Unit direction from its target.
    pub direction: Vec3,
    /// The ideal direction its place was last searched for.
    pub searched: Vec3,
}

/// Angle (radians) between unit vectors.
pub(crate) fn angle(a: Vec3, b: Vec3) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos()
}

/// `from` turned towards `to` (unit vectors) by at most `limit` radians.
pub(crate) fn turn_towards(from: Vec3, to: Vec3, limit: f64) -> Vec3 {
    let a = angle(from, to);
    if a <= limit {
        return to;
    }
    let mut w = to - from * from.dot(to);
    if w.length() < 1e-9 {
        w = perpendiculars(from).0;
    }
    let w = w.normalized();
    let (s, c) = limit.sin_cos();
    (from * c + w * s).normalized()
}

/// Two unit vectors perpendicular to `d` and to each other.
/// The search's rings round `centre`, innermost first: each ring's angle from `centre`
/// (radians) and its unit directions, `step` degrees apart up to `widest` degrees.
struct Rings {
    centre: Vec3,
    e1: Vec3,
    e2: Vec3,
    step: f64,
    widest: f64,
    ring: usize,
    last: usize,
}

impl Rings {
    fn new(centre: Vec3, widest: f64, step: f64) -> Rings {
        let (e1, e2) = perpendiculars(centre);
        Rings {
            centre,
            e1,
            e2,
            step,
            widest,
            ring: 0,
            last: (widest / step - 1e-9).ceil().max(1.0) as usize,
        }
    }
}

impl Iterator for Rings {
    type Item = (f64, Vec<Vec3>);

    fn next(&mut self) -> Option<(f64, Vec<Vec3>)> {
        if self.ring > self.last {
            return None;
        }
        let ring = self.ring;
        self.ring += 1;
        let a = (ring as f64 * self.step).min(self.widest).to_radians();
        let (sa, ca) = a.sin_cos();
        // An even count: the rings of a mirrored direction are the mirrored rings.
        let count = if ring == 0 {
            1
        } else {
            ((std::f64::consts::TAU * sa / self.step.to_radians() / 2.0).ceil() as usize)
                .clamp(4, 120)
                * 2
        };
        let (c, e1, e2) = (self.centre, self.e1, self.e2);
        let directions = (0..count)
            .map(|j| {
                let phi = std::f64::consts::TAU * j as f64 / count as f64;
                (c * ca + (e1 * phi.cos() + e2 * phi.sin()) * sa).normalized()
            })
            .collect();
        Some((a, directions))
    }
}

fn perpendiculars(d: Vec3) -> (Vec3, Vec3) {
    let helper = if d.y.abs() < 0.9 { Vec3::Y } else { Vec3::X };
    let e1 = helper.cross(d).normalized();
    let e2 = d.cross(e1).normalized();
    (e1, e2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::Quat;
    use crate::scene::ObjectKind;

    fn space(bodies: Vec<Body>) -> Space {
        let camera = Camera {
            name: "cam".into(),
            position: Vec3::new(0.0, 1.0, 4.0),
            rotation: Quat::look_rotation(Vec3::new(0.0, 0.0, -1.0), Vec3::Y),
            yfov: 50.0,
            active: true,
        };
        let room = Aabb {
            min: Vec3::new(-2.0, 0.0, -3.0),
            max: Vec3::new(2.0, 3.0, 5.0),
        };
        Space::new(room, &camera, &bodies, 0.25)
    }

    fn cube(name: &str, pos: [f64; 3], size: f64, turn: f64) -> Body {
        Body {
            name: name.into(),
            kind: ObjectKind::Support,
            position: Vec3::from_array(pos),
            rotation: Quat::from_axis_angle(Vec3::Y, turn.to_radians()),
            dimension: Vec3::new(size, size, size),
            surface: None,
            emotion: None,
        }
    }

    #[test]
    fn a_line_meets_a_turned_box_exactly_where_points_along_it_fall_inside() {
        // The bounding-sphere cull may only skip lines that miss: lines through, grazing
        // and missing a box turned 30 degrees, from targets inside and outside it.
        let s = space(vec![cube("supp_a", [0.3, 1.1, -0.2], 0.6, 30.0)]);
        let g = &s.boxes[0];
        let mut hits = 0;
        for (i, t) in [[0.0, 1.0, 0.0], [1.4, 0.6, 0.9], [-1.0, 2.2, -1.5]]
            .into_iter()
            .enumerate()
        {
            let t = Vec3::from_array(t);
            for k in 0..400 {
                let (a, b) = (k as f64 * 0.37 + i as f64, k as f64 * 0.61);
                let dir = Vec3::new(a.cos() * b.sin(), b.cos(), a.sin() * b.sin());
                let inside = (-4000..=4000)
                    .map(|j| t + dir * (j as f64 * 1e-3))
                    .any(|p| g.contains(p));
                match g.interval(t, dir) {
                    Some((lo, hi)) => {
                        hits += 1;
                        assert!(g.contains(t + dir * (0.5 * (lo + hi))), "{t:?} {dir:?}");
                    }
                    None => assert!(!inside, "missed a line through the box: {t:?} {dir:?}"),
                }
            }
        }
        assert!(
            hits > 100 && hits < 1200,
            "{hits} of 1200 lines meet the box"
        );
    }

    #[test]
    fn free_distance_stops_at_walls_boxes_and_the_rearmost_depth() {
        let s = space(vec![cube("supp_a", [0.0, 1.0, 0.0], 0.4, 30.0)]);
        let t = Vec3::new(0.0, 1.0, 0.0);
        // Towards +x the wall at 2 ends it; the target's own grown box (0.45 half) is left.
        let d = s.free_distance(t, Vec3::X, 3.0).unwrap();
        assert!((d - 2.0).abs() < 1e-6, "{d}");
        // Up: the ceiling at 3 (2 m above).
        let d = s.free_distance(t, Vec3::Y, 3.0).unwrap();
        assert!((d - 2.0).abs() < 1e-6, "{d}");
        // Towards the camera: the range.
        assert!((s.free_distance(t, Vec3::Z, 3.0).unwrap() - 3.0).abs() < 1e-9);
        // Away from the camera: the rearmost corner (the box's turned corner, deeper than the
        // target by its half diagonal only).
        let d = s.free_distance(t, -Vec3::Z, 3.0);
        assert!(d.is_none(), "{d:?}");
        // A box in the way at x = 1.5: the light stops in front of its grown box.
        let s = space(vec![cube("supp_b", [1.5, 1.0, 0.0], 0.5, 0.0)]);
        let d = s.free_distance(t, Vec3::X, 3.0).unwrap();
        assert!((d - 1.0).abs() < 1e-6, "{d}");
        assert!(s.valid(t + Vec3::X * d));
        assert!(!s.valid(t + Vec3::X * (d + 1e-3)));
    }

    #[test]
    fn free_distance_agrees_with_the_point_tests() {
        let s = space(vec![
            cube("supp_a", [0.8, 1.2, 0.6], 0.5, 20.0),
            cube("supp_b", [-0.9, 0.5, 1.0], 0.7, 50.0),
        ]);
        let t = Vec3::new(0.0, 1.0, 0.5);
        for i in 0..400 {
            let a = i as f64 * 0.7;
            let dir = Vec3::new(a.cos(), (a * 0.37).sin(), (a * 1.3).sin()).normalized();
            match s.free_distance(t, dir, 3.0) {
                Some(d) => {
                    assert!(d <= 3.0 && s.valid(t + dir * d), "{dir:?} {d}");
                    // Farther points along the ray up to the range are invalid.
                    for k in 1..20 {
                        let e = d + (3.0 - d) * k as f64 / 20.0;
                        if e - d > 1e-4 {
                            assert!(!s.valid(t + dir * e), "{dir:?}: {e} valid past {d}");
                        }
                    }
                }
                None => {
                    for k in 1..40 {
                        let e = 3.0 * k as f64 / 40.0;
                        assert!(e <= MIN_DISTANCE || !s.valid(t + dir * e), "{dir:?} {e}");
                    }
                }
            }
        }
    }

    #[test]
    fn valid_is_the_grids_test() {
        let bodies = vec![
            cube("supp_a", [0.8, 1.2, 0.6], 0.5, 20.0),
            cube("supp_b", [-0.9, 0.5, 1.0], 0.7, 50.0),
        ];
        let s = space(bodies.clone());
        let rear = rearmost_depth(&s.camera, &bodies);
        for i in 0..4000 {
            let a = i as f64 * 0.37;
            let p = Vec3::new(
                2.3 * a.sin(),
                1.6 + 1.7 * (a * 0.71).cos(),
                1.0 + 4.5 * (a * 1.3).sin(),
            );
            let grid = s.room.contains(p)
                && camera_depth(&s.camera, p) <= rear
                && !bodies
                    .iter()
                    .any(|b| super::super::candidates::inside_body(b, p, 0.25));
            assert_eq!(s.valid(p), grid, "{p:?}");
        }
    }

    #[test]
    fn turning_is_limited_and_exact() {
        let a = Vec3::X;
        let b = Vec3::Z;
        let c = turn_towards(a, b, 10f64.to_radians());
        assert!((angle(a, c).to_degrees() - 10.0).abs() < 1e-9);
        assert!((angle(c, b).to_degrees() - 80.0).abs() < 1e-9);
        assert_eq!(turn_towards(a, b, 2.0), b);
        // Opposite directions still turn by the limit.
        let c = turn_towards(a, -a, 0.1);
        assert!((angle(a, c) - 0.1).abs() < 1e-9);
    }

    #[test]
    fn a_following_light_stays_within_its_limit() {
        let s = space(vec![cube("supp_b", [1.5, 1.0, 0.0], 0.5, 0.0)]);
        let t = Vec3::new(0.0, 1.0, 0.0);
        let goal = Goal {
            target: t,
            direction: Vec3::X,
            range: 3.0,
        };
        let previous = Vec3::new(1.0, 0.0, 1.0).normalized();
        let limit = 5f64.to_radians();
        let trail = Trail {
            direction: previous,
            searched: previous,
        };
        let (p, searched) = s.place_following(&goal, &trail, limit).unwrap();
        assert_eq!(searched, goal.direction);
        assert!(angle(previous, p.direction) <= limit + 1e-9);
        assert!(s.valid(p.position));
        // Free, it gets round the box: a better score than straight at it.
        let free = s.place_free(&goal).unwrap();
        let straight = s.along(&goal, Vec3::X).unwrap();
        assert!(free.score < straight.score, "{free:?} {straight:?}");
        assert!(s.valid(free.position));
    }

    #[test]
    fn the_rings_stop_early_only_where_no_farther_ring_could_win() {
        // Every direction of every ring scored (no bound), against the pruned search, for
        // goals blocked by boxes, near walls, and free, with centres on and off the ideal.
        let s = space(vec![
            cube("supp_a", [0.9, 1.2, 0.1], 0.7, 20.0),
            cube("supp_b", [-0.8, 0.6, -0.9], 0.5, 45.0),
            cube("supp_c", [0.0, 2.2, 0.6], 0.4, 0.0),
        ]);
        let mut pruned_early = 0;
        for k in 0..60 {
            let (a, b) = (k as f64 * 0.73, 0.3 + k as f64 * 0.41 % 2.6);
            let direction = Vec3::new(a.cos() * b.sin(), b.cos(), a.sin() * b.sin()).normalized();
            let goal = Goal {
                target: Vec3::new(0.1 * (k % 5) as f64, 1.0, -0.2),
                direction,
                range: 1.0 + (k % 4) as f64,
            };
            let centre = if k % 3 == 0 {
                turn_towards(direction, Vec3::Y, 0.3)
            } else {
                direction
            };
            let (widest, step) = (FREE_SEARCH, RING_STEP * (1 + k % 3) as f64);
            let start = s.along(&goal, direction);
            let mut every = start;
            let mut scored = 0;
            for (_, ring) in Rings::new(centre, widest, step) {
                for d in ring {
                    scored += 1;
                    if let Some(p) = s.along(&goal, d) {
                        if every.is_none_or(|b| p.score < b.score) {
                            every = Some(p);
                        }
                    }
                }
            }
            let pruned = s.rings(&goal, start, centre, widest, step, None);
            assert_eq!(pruned, every, "goal {k}: {goal:?}");
            // How many would the bound have skipped: it must skip some, or it proves nothing.
            let bound = every.map_or(f64::INFINITY, |b| b.score + angle(centre, direction));
            if Rings::new(centre, widest, step).any(|(a, _)| a > bound + 1e-3) && scored > 1 {
                pruned_early += 1;
            }
        }
        assert!(
            pruned_early >= 20,
            "only {pruned_early} of 60 searches stop early"
        );
    }
}
