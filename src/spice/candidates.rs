//! Candidate points (SPICE Section 3.4): the grid of possible light positions, the points
//! SPICE drops, the score of a light at a point, and the paper's merge rule (Eq. 15).
//!
//! - The grid spans the room at `spacing` (0.5 m by default) on x, y and z.
//! - A **point budget** caps the grid: when `room / spacing` would give more points than the
//!   budget, the spacing is coarsened until it fits and a warning says so.
//! - Dropped: points inside any object (every body's oriented box grown by a clearance) and
//!   points behind the rearmost object as seen from the active camera (deeper along the
//!   camera's view axis than the deepest corner of any body).
//! - Score (lower is better) of a light at `p` for a target `t` that needs intensity `N`:
//!   `|ln(E(p) / N)| + angle(p - t, ideal direction)` (radians). `E(p)` is the inverse-square
//!   law of Eq. 1 normalised so that the paper's intensity `N x range` delivers `N` at one
//!   range (the paper's "distance = range" rule); it is zero beyond the range.
//! - Merge: the best points are those within a tolerance of the best score (half a grid
//!   step, as an angle at one range); with one point use it; with two take the valid grid
//!   point nearest their middle; with three the one nearest their centre of gravity (Eq. 15);
//!   with more keep the three best and proceed as with three.

// The items the criterion benches time (`__bench`, feature `bench`) are public there only.
#![cfg_attr(not(feature = "bench"), allow(unreachable_pub))]

use crate::common::geometry::{Aabb, Vec3};
use crate::scene::{Body, Camera};
use std::cmp::Ordering::{Equal, Less};

/// Default grid spacing (metres), as in the paper.
pub(crate) const DEFAULT_SPACING: f64 = 0.5;
/// Default point budget: the largest grid built before the spacing is coarsened.
pub(crate) const DEFAULT_POINT_BUDGET: usize = 250_000;
/// Default clearance (metres) kept between a light and any object's box.
pub(crate) const DEFAULT_CLEARANCE: f64 = 0.25;

/// The candidate grid after SPICE's eliminations.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The spacing actually used (coarser than asked when the budget forced it).
    pub spacing: f64,
    /// Points of the full grid (before eliminations).
    pub total: usize,
    /// Points that survived: outside every object, not behind the rearmost object.
    pub points: Vec<Vec3>,
    /// Set when the point budget coarsened the grid.
    pub warning: Option<String>,
}

/// The room's lattice at a spacing, cut to a region: its origin (the lattice is centred in
/// the room, so the margins on both sides are equal) and the index range `lo..=hi` on each
/// axis that falls inside `region` (empty when `lo > hi`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lattice {
    origin: Vec3,
    spacing: f64,
    lo: [i64; 3],
    hi: [i64; 3],
}

/// Largest index range handled on one axis (a guard against absurd rooms).
const AXIS_LIMIT: f64 = 1e12;

impl Lattice {
    fn new(room: &Aabb, region: &Aabb, spacing: f64) -> Lattice {
        let (rmin, rmax) = (room.min.to_array(), room.max.to_array());
        let (gmin, gmax) = (region.min.to_array(), region.max.to_array());
        let mut origin = [0.0; 3];
        let mut lo = [0i64; 3];
        let mut hi = [-1i64; 3];
        for a in 0..3 {
            let size = (rmax[a] - rmin[a]).max(0.0);
            let n = (size / spacing + 1e-9).floor().min(AXIS_LIMIT);
            origin[a] = rmin[a] + (size - n * spacing) * 0.5;
            let first = ((gmin[a].max(rmin[a]) - origin[a]) / spacing - 1e-9)
                .ceil()
                .max(0.0);
            let last = ((gmax[a].min(rmax[a]) - origin[a]) / spacing + 1e-9)
                .floor()
                .min(n);
            if first.is_finite() && last.is_finite() {
                lo[a] = first as i64;
                hi[a] = last as i64;
            }
        }
        Lattice {
            origin: Vec3::from_array(origin),
            spacing,
            lo,
            hi,
        }
    }

    fn count(&self) -> usize {
        (0..3).fold(1usize, |acc, a| {
            let n = (self.hi[a] - self.lo[a] + 1).max(0) as u64;
            acc.saturating_mul(usize::try_from(n).unwrap_or(usize::MAX))
        })
    }

    fn point(&self, i: i64, j: i64, k: i64) -> Vec3 {
        self.origin + Vec3::new(i as f64, j as f64, k as f64) * self.spacing
    }
}

/// The spacing to use so that the room's lattice, cut to `region`, has at most `budget`
/// points, and a warning when it had to coarsen `spacing`.
pub(crate) fn budget_spacing(
    room: &Aabb,
    region: &Aabb,
    spacing: f64,
    budget: usize,
) -> (f64, Option<String>) {
    let budget = budget.max(1);
    let asked = Lattice::new(room, region, spacing).count();
    if asked <= budget {
        return (spacing, None);
    }
    // Start from the cube-root estimate and step up until it fits.
    let mut s = spacing * (asked as f64 / budget as f64).cbrt();
    while Lattice::new(room, region, s).count() > budget {
        s *= 1.02;
    }
    let used = Lattice::new(room, region, s).count();
    (
        s,
        Some(format!(
            "the candidate grid at spacing {spacing} m would have {asked} points, over the \
             budget of {budget}; coarsened to spacing {s:.3} m ({used} points)"
        )),
    )
}

/// True when `p` lies inside `body`'s oriented box grown by `clearance` on every side.
pub(crate) fn inside_body(body: &Body, p: Vec3, clearance: f64) -> bool {
    let local = body.rotation.conjugate().rotate(p - body.position);
    let h = body.dimension * 0.5;
    local.x.abs() <= h.x.abs() + clearance
        && local.y.abs() <= h.y.abs() + clearance
        && local.z.abs() <= h.z.abs() + clearance
}

/// Depth of a point along the camera's view axis (metres in front of the camera).
pub(crate) fn camera_depth(camera: &Camera, p: Vec3) -> f64 {
    (p - camera.position).dot(camera.rotation.forward())
}

/// Depth of the rearmost object seen from `camera`: the deepest corner of any body
/// (infinite when there is no body, so nothing is "behind").
pub(crate) fn rearmost_depth(camera: &Camera, bodies: &[Body]) -> f64 {
    if bodies.is_empty() {
        return f64::INFINITY;
    }
    bodies
        .iter()
        .flat_map(|b| {
            let bb = b.bounds();
            let mut corners = [Vec3::ZERO; 8];
            for (i, c) in corners.iter_mut().enumerate() {
                *c = Vec3::new(
                    if i & 1 == 0 { bb.min.x } else { bb.max.x },
                    if i & 2 == 0 { bb.min.y } else { bb.max.y },
                    if i & 4 == 0 { bb.min.z } else { bb.max.z },
                );
            }
            corners.map(|c| camera_depth(camera, c))
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Build the candidate grid over `room`, cut to `region` (the part of the room where a light
/// can matter: within one range of a character), and drop the points SPICE drops.
pub(crate) fn build(
    room: &Aabb,
    region: &Aabb,
    bodies: &[Body],
    camera: &Camera,
    spacing: f64,
    clearance: f64,
    budget: usize,
) -> Grid {
    let (spacing, warning) = budget_spacing(room, region, spacing, budget);
    let lattice = Lattice::new(room, region, spacing);
    let rear = rearmost_depth(camera, bodies);
    let mut points = Vec::new();
    for i in lattice.lo[0]..=lattice.hi[0] {
        for j in lattice.lo[1]..=lattice.hi[1] {
            for k in lattice.lo[2]..=lattice.hi[2] {
                let p = lattice.point(i, j, k);
                if camera_depth(camera, p) > rear {
                    continue;
                }
                if bodies.iter().any(|b| inside_body(b, p, clearance)) {
                    continue;
                }
                points.push(p);
            }
        }
    }
    Grid {
        spacing,
        total: lattice.count(),
        points,
        warning,
    }
}

/// What a light placed for one target must achieve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The point the light aims at.
    pub target: Vec3,
    /// Unit direction from the target towards the ideal light position.
    pub direction: Vec3,
    /// Light range (metres); the ideal distance.
    pub range: f64,
}

impl Goal {
    /// Delivered / needed intensity for a light at `p` (0 beyond the range).
    pub fn delivery_ratio(&self, p: Vec3) -> f64 {
        let d = p.distance(self.target);
        if d > self.range || d <= 0.0 {
            0.0
        } else {
            (self.range / d).powi(2)
        }
    }

    /// Score of a light at `p` (lower is better); `None` when it delivers nothing.
    pub fn score(&self, p: Vec3) -> Option<f64> {
        self.reach(p)
            .map(|(falloff, dir)| falloff + angle_off(dir, self.direction))
    }

    /// The part of the score that does not depend on the direction: `|ln(E(p) / N)|` and
    /// the unit direction from the target to `p`; `None` when `p` delivers nothing.
    fn reach(&self, p: Vec3) -> Option<(f64, Vec3)> {
        let ratio = self.delivery_ratio(p);
        if ratio <= 0.0 {
            return None;
        }
        Some((ratio.ln().abs(), (p - self.target).normalized()))
    }
}

/// Angle (radians) between the unit vectors `dir` and `ideal`.
fn angle_off(dir: Vec3, ideal: Vec3) -> f64 {
    dir.dot(ideal).clamp(-1.0, 1.0).acos()
}

/// A merged light position and its score (the best score of the points merged into it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    pub position: Vec3,
    pub score: f64,
}

/// The valid point nearest `to` (Eq. 15). The reference the tests hold the search to.
#[cfg(test)]
pub(crate) fn nearest(points: &[Vec3], to: Vec3) -> Option<Vec3> {
    points
        .iter()
        .copied()
        .min_by(|a, b| a.distance(to).total_cmp(&b.distance(to)))
}

/// The paper's merge rule over the best points (sorted best first): one → itself; two → the
/// valid point nearest their middle; three → nearest their centre of gravity; more → the
/// first three, as with three. The reference the tests hold the search to.
#[cfg(test)]
pub(crate) fn merge(best: &[Vec3], valid: &[Vec3]) -> Option<Vec3> {
    match best {
        [] => None,
        [one] => Some(*one),
        _ => {
            let kept = &best[..best.len().min(3)];
            let sum = kept.iter().fold(Vec3::ZERO, |acc, &p| acc + p);
            nearest(valid, sum / kept.len() as f64)
        }
    }
}

/// Up to `n` distinct choices for one light, best first. Each is the merge of the best
/// remaining points; points within one grid step of an earlier choice are excluded, so the
/// choices differ by at least a grid step. `taken` positions (other lights) are excluded too.
// The tests and the benches (`__bench`) call it; the planner uses [`Reach::choose`].
#[cfg_attr(not(any(test, feature = "bench")), allow(dead_code))]
pub fn choose(goal: &Goal, grid: &Grid, n: usize, taken: &[Vec3]) -> Vec<Choice> {
    Reach::new(goal.target, goal.range, grid, taken).choose(goal.direction, n)
}

/// The grid points that can light one target at one range, with the part of their score
/// that does not depend on the light's direction: prepared once per target, then
/// [`Reach::choose`] searches them for any direction with the result of [`choose`].
#[derive(Debug, Clone, PartialEq)]
pub struct Reach {
    range: f64,
    spacing: f64,
    /// In grid order: the points within range (not taken), their unit direction from the
    /// target and their `|ln(E / N)|`.
    points: Vec<Vec3>,
    dirs: Vec<Vec3>,
    falloff: Vec<f64>,
}

/// Margin (radians) first allowed above the best point's score when only the points whose
/// angle alone cannot exceed a bound are scored; doubled until the search fits.
const FIRST_MARGIN: f64 = 0.5;

impl Reach {
    /// The grid's points that reach `target` (within `range` metres of it, and not at it),
    /// less those within half a grid step of a `taken` position (another light), ready for
    /// [`Reach::choose`].
    pub fn new(target: Vec3, range: f64, grid: &Grid, taken: &[Vec3]) -> Reach {
        let goal = Goal {
            target,
            direction: Vec3::ZERO,
            range,
        };
        let step = grid.spacing;
        let mut reach = Reach {
            range,
            spacing: step,
            points: Vec::new(),
            dirs: Vec::new(),
            falloff: Vec::new(),
        };
        for &p in &grid.points {
            if !taken.iter().all(|t| t.distance(p) > 0.5 * step) {
                continue;
            }
            if let Some((falloff, dir)) = goal.reach(p) {
                reach.points.push(p);
                reach.dirs.push(dir);
                reach.falloff.push(falloff);
            }
        }
        reach
    }

    /// [`Goal::score`] of point `i` for the ideal direction `ideal`.
    fn score(&self, i: usize, ideal: Vec3) -> f64 {
        self.falloff[i] + angle_off(self.dirs[i], ideal)
    }

    /// Up to `n` distinct choices for a light from the ideal direction `ideal` (unit, from the
    /// target), best first: the result of [`choose`] for the same goal.
    ///
    /// [`choose`] scores and sorts every point; this scores only the points whose angle
    /// alone stays under a bound (the score is that angle plus a non-negative term), and
    /// checks that every point a choice looks at is among them, else searches again with a
    /// wider bound (at last every point). Points are ranked by score, then grid order, as
    /// the stable sort of [`choose`] ranks them.
    pub fn choose(&self, ideal: Vec3, n: usize) -> Vec<Choice> {
        let Some(nearest) = (0..self.points.len())
            .max_by(|&a, &b| self.dirs[a].dot(ideal).total_cmp(&self.dirs[b].dot(ideal)))
        else {
            return Vec::new();
        };
        let tolerance = 0.5 * self.spacing / self.range.max(self.spacing);
        let floor = self.score(nearest, ideal) + tolerance;
        let mut margin = FIRST_MARGIN;
        loop {
            let bound = floor + margin;
            // A bound past 3 radians leaves out too little to matter: score every point.
            let bound = (bound.is_finite() && bound < 3.0).then_some(bound);
            if let Some(found) = self.search(ideal, n, tolerance, bound) {
                return found;
            }
            margin *= 2.0;
        }
    }

    /// The search over the points whose angle may be at most `bound` (all when `None`);
    /// `None` when a choice would need a point beyond it.
    fn search(
        &self,
        ideal: Vec3,
        n: usize,
        tolerance: f64,
        bound: Option<f64>,
    ) -> Option<Vec<Choice>> {
        // Left out: cos(angle) below cos(bound) by more than rounding, so angle > bound and
        // the score too. (A NaN is kept and scored.)
        let cos_limit = bound.map(|b| b.cos() - 1e-9);
        let scored: Vec<(f64, usize)> = (0..self.points.len())
            .filter(|&i| {
                cos_limit.is_none_or(|c| self.dirs[i].dot(ideal).partial_cmp(&c) != Some(Less))
            })
            .map(|i| (self.score(i, ideal), i))
            .collect();
        let apart = Apart::new(self.spacing * 0.999);
        let mut out: Vec<Choice> = Vec::new();
        while out.len() < n {
            let free = |i: usize| out.iter().all(|c| apart.far(c.position, self.points[i]));
            // The first three free points in rank order, by one scan (no sort needed).
            let mut top: Vec<(f64, usize)> = Vec::with_capacity(4);
            for &(s, i) in &scored {
                if top.len() == 3 && !ranks_before((s, i), top[2]) {
                    continue;
                }
                if !free(i) {
                    continue;
                }
                let at = top.partition_point(|&t| ranks_before(t, (s, i)));
                top.insert(at, (s, i));
                top.truncate(3);
            }
            let Some(&(best_score, first)) = top.first() else {
                // Out of points: the search is over only when every point was scored.
                return match bound {
                    Some(_) => None,
                    None => Some(out),
                };
            };
            let within = best_score + tolerance;
            // Every point scoring up to `within` must have been scored.
            if bound.is_some_and(|b| !matches!(within.partial_cmp(&b), Some(Less | Equal))) {
                return None;
            }
            // A NaN score merges nothing, and ends the search as in `choose`.
            if !matches!(best_score.partial_cmp(&within), Some(Less | Equal)) {
                break;
            }
            let best: Vec<usize> = top
                .iter()
                .take_while(|(s, _)| *s <= within)
                .map(|&(_, i)| i)
                .collect();
            let position = if best.len() == 1 {
                self.points[first]
            } else {
                let sum = best.iter().fold(Vec3::ZERO, |acc, &i| acc + self.points[i]);
                self.nearest_free(sum / best.len() as f64, first, &free, ideal)
            };
            out.push(Choice {
                position,
                score: best_score,
            });
        }
        Some(out)
    }

    /// The free point nearest `to` (Eq. 15), the best ranked on a tie; `first` is a free
    /// point. Points clearly farther than `first` are passed over on their squared distance.
    fn nearest_free(
        &self,
        to: Vec3,
        first: usize,
        free: &dyn Fn(usize) -> bool,
        ideal: Vec3,
    ) -> Vec3 {
        let sq = |i: usize| {
            let d = self.points[i] - to;
            d.dot(d)
        };
        let limit = sq(first) * (1.0 + 1e-9);
        let rank = |i: usize| (self.score(i, ideal), i);
        let mut winner = (sq(first).sqrt(), first);
        for i in 0..self.points.len() {
            if sq(i) > limit || i == winner.1 || !free(i) {
                continue;
            }
            let d = sq(i).sqrt();
            let better = match d.total_cmp(&winner.0) {
                std::cmp::Ordering::Less => true,
                std::cmp::Ordering::Greater => false,
                std::cmp::Ordering::Equal => ranks_before(rank(i), rank(winner.1)),
            };
            if better {
                winner = (d, i);
            }
        }
        self.points[winner.1]
    }
}

/// Rank order of (score, grid index): the order of a stable sort by score.
fn ranks_before(a: (f64, usize), b: (f64, usize)) -> bool {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).is_lt()
}

/// "At least `limit` apart" as `a.distance(b) >= limit` decides it, on the squared distance
/// unless it is within rounding of the limit.
struct Apart {
    limit: f64,
    below: f64,
    above: f64,
}

impl Apart {
    fn new(limit: f64) -> Apart {
        let sq = limit * limit;
        Apart {
            limit,
            below: sq * (1.0 - 1e-9),
            above: sq * (1.0 + 1e-9),
        }
    }

    fn far(&self, a: Vec3, b: Vec3) -> bool {
        let d = a - b;
        let sq = d.dot(d);
        if sq > self.above {
            true
        } else if sq < self.below {
            false
        } else {
            a.distance(b) >= self.limit
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::Quat;
    use crate::scene::ObjectKind;

    fn cube(pos: Vec3, size: f64) -> Body {
        Body {
            name: "supp_box".into(),
            kind: ObjectKind::Support,
            position: pos,
            rotation: Quat::IDENTITY,
            dimension: Vec3::new(size, size, size),
            surface: None,
            emotion: None,
        }
    }

    fn camera_at(pos: Vec3, look: Vec3) -> Camera {
        Camera {
            name: "cam".into(),
            position: pos,
            rotation: Quat::look_rotation(look - pos, Vec3::Y),
            yfov: 50.0,
            active: true,
        }
    }

    #[test]
    fn merge_one_two_three_and_more() {
        let valid: Vec<Vec3> = (0..5)
            .flat_map(|i| (0..5).map(move |k| Vec3::new(i as f64 * 0.5, 0.0, k as f64 * 0.5)))
            .collect();
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(0.0, 0.0, 1.5);
        let d = Vec3::new(2.0, 0.0, 2.0);
        assert_eq!(merge(&[], &valid), None);
        assert_eq!(merge(&[b], &valid), Some(b));
        // Two: middle (0.5, 0, 0) is a grid point.
        assert_eq!(merge(&[a, b], &valid), Some(Vec3::new(0.5, 0.0, 0.0)));
        // Three: centre of gravity (1/3, 0, 0.5) → nearest grid point (0.5, 0, 0.5).
        assert_eq!(merge(&[a, b, c], &valid), Some(Vec3::new(0.5, 0.0, 0.5)));
        // Four: the fourth (far) point is ignored.
        assert_eq!(merge(&[a, b, c, d], &valid), Some(Vec3::new(0.5, 0.0, 0.5)));
        // The middle must be a valid point: without (0.5,0,0) the nearest valid one wins.
        let holed: Vec<Vec3> = valid
            .iter()
            .copied()
            .filter(|p| *p != Vec3::new(0.5, 0.0, 0.0))
            .collect();
        let m = merge(&[a, b], &holed).unwrap();
        assert!((m.distance(Vec3::new(0.5, 0.0, 0.0)) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn point_budget_coarsens() {
        let room = Aabb {
            min: Vec3::ZERO,
            max: Vec3::new(100.0, 20.0, 100.0),
        };
        let (s, w) = budget_spacing(&room, &room, 0.5, 1_000_000);
        // 201 * 41 * 201 = 1.66 M points at 0.5 m: over budget.
        assert_eq!(Lattice::new(&room, &room, 0.5).count(), 201 * 41 * 201);
        assert!(s > 0.5);
        assert!(Lattice::new(&room, &room, s).count() <= 1_000_000);
        assert!(w.unwrap().contains("coarsened"));
        let (s2, w2) = budget_spacing(&room, &room, 0.5, 2_000_000);
        assert_eq!(s2, 0.5);
        assert!(w2.is_none());
        // Cut to a 6 m region the same room fits easily: 13 x 13 x 13.
        let region = Aabb {
            min: Vec3::new(47.0, 7.0, 47.0),
            max: Vec3::new(53.0, 13.0, 53.0),
        };
        assert_eq!(Lattice::new(&room, &region, 0.5).count(), 13 * 13 * 13);
        // An absurd room never loops forever or overflows.
        let huge = Aabb {
            min: Vec3::ZERO,
            max: Vec3::new(1e9, 1e9, 1e9),
        };
        let (s3, _) = budget_spacing(&huge, &huge, 0.5, 1000);
        assert!(Lattice::new(&huge, &huge, s3).count() <= 1000);
    }

    #[test]
    fn insides_use_the_oriented_box() {
        let mut b = cube(Vec3::ZERO, 2.0);
        b.rotation = Quat::from_axis_angle(Vec3::Y, 45f64.to_radians());
        // (0.9, 0, 0.9) is inside the axis-aligned box of size 2 but outside the box turned
        // by 45 degrees (its half-diagonal along x+z is 1.0 < 1.27).
        assert!(!inside_body(&b, Vec3::new(0.9, 0.0, 0.9), 0.0));
        assert!(inside_body(&b, Vec3::new(1.35, 0.0, 0.0), 0.0));
        assert!(!inside_body(&b, Vec3::new(1.35, 0.0, 0.0) * 1.2, 0.0));
        assert!(inside_body(&b, Vec3::new(1.35, 0.0, 0.0) * 1.2, 0.25));
    }

    #[test]
    fn grid_drops_insides_and_behind_rearmost() {
        let room = Aabb {
            min: Vec3::new(-3.0, 0.0, -3.0),
            max: Vec3::new(3.0, 3.0, 3.0),
        };
        let boxes = vec![cube(Vec3::new(0.0, 0.5, 0.0), 1.0)];
        let cam = camera_at(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 0.5, 0.0));
        let g = build(&room, &room, &boxes, &cam, 0.5, 0.25, 100_000);
        assert_eq!(g.total, 13 * 7 * 13);
        let rear = rearmost_depth(&cam, &boxes);
        assert!(!g.points.is_empty());
        for p in &g.points {
            assert!(!inside_body(&boxes[0], *p, 0.25));
            assert!(camera_depth(&cam, *p) <= rear);
            assert!(room.contains(*p));
        }
        assert!(g.points.len() < g.total);
    }

    /// The first implementation of [`choose`]: score and sort every point, filter the
    /// remaining ones again for each choice.
    fn choose_by_sorting(goal: &Goal, grid: &Grid, n: usize, taken: &[Vec3]) -> Vec<Choice> {
        let step = grid.spacing;
        let tolerance = 0.5 * step / goal.range.max(step);
        let mut scored: Vec<(Vec3, f64)> = grid
            .points
            .iter()
            .filter(|p| taken.iter().all(|t| t.distance(**p) > 0.5 * step))
            .filter_map(|&p| goal.score(p).map(|s| (p, s)))
            .collect();
        scored.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut out: Vec<Choice> = Vec::new();
        while out.len() < n {
            let remaining: Vec<&(Vec3, f64)> = scored
                .iter()
                .filter(|(p, _)| out.iter().all(|c| c.position.distance(*p) >= step * 0.999))
                .collect();
            let Some(&&(_, best_score)) = remaining.first() else {
                break;
            };
            let best: Vec<Vec3> = remaining
                .iter()
                .take_while(|(_, s)| *s <= best_score + tolerance)
                .take(3)
                .map(|(p, _)| *p)
                .collect();
            let pool: Vec<Vec3> = remaining.iter().map(|(p, _)| *p).collect();
            let Some(position) = merge(&best, &pool) else {
                break;
            };
            out.push(Choice {
                position,
                score: best_score,
            });
        }
        out
    }

    #[test]
    fn prepared_search_chooses_what_sorting_every_point_chose() {
        let mut state = 7u64;
        let mut unit = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let room = Aabb {
            min: Vec3::new(-3.0, 0.0, -3.0),
            max: Vec3::new(3.0, 3.0, 3.0),
        };
        let cam = camera_at(Vec3::new(0.0, 1.5, 3.0), Vec3::new(0.0, 1.0, 0.0));
        let boxes = vec![cube(Vec3::new(0.0, 0.9, 0.0), 0.8)];
        let mut checked = 0;
        for (spacing, range) in [(0.5, 3.0), (0.25, 2.0), (0.7, 1.2), (0.5, 8.0)] {
            let grid = build(&room, &room, &boxes, &cam, spacing, 0.25, 100_000);
            for round in 0..60 {
                // Grid points as targets make the distances of neighbours tie exactly.
                let target = if round % 3 == 0 {
                    grid.points[round * 7 % grid.points.len()]
                } else {
                    Vec3::new(unit() * 2.0 - 1.0, unit() * 2.0, unit() * 2.0 - 1.0)
                };
                // Axis directions (ties between symmetric points) and random ones.
                let direction = match round % 4 {
                    0 => Vec3::X,
                    1 => Vec3::new(0.0, 1.0, 1.0).normalized(),
                    _ => Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5).normalized(),
                };
                let goal = Goal {
                    target,
                    direction,
                    range,
                };
                let taken: Vec<Vec3> = if round % 5 == 0 {
                    choose_by_sorting(&goal, &grid, 2, &[])
                        .iter()
                        .map(|c| c.position)
                        .collect()
                } else {
                    Vec::new()
                };
                for n in [1, 3, 6, 40] {
                    let want = choose_by_sorting(&goal, &grid, n, &taken);
                    assert_eq!(
                        choose(&goal, &grid, n, &taken),
                        want,
                        "spacing {spacing}, range {range}, round {round}, n {n}"
                    );
                    checked += want.len();
                }
            }
        }
        assert!(checked > 1000, "{checked}");
    }

    #[test]
    fn a_nan_direction_chooses_nothing_either_way() {
        let room = Aabb {
            min: Vec3::new(-2.0, 0.0, -2.0),
            max: Vec3::new(2.0, 2.0, 2.0),
        };
        let cam = camera_at(Vec3::new(0.0, 1.0, 2.0), Vec3::ZERO);
        let grid = build(&room, &room, &[], &cam, 0.5, 0.25, 100_000);
        let goal = Goal {
            target: Vec3::new(0.0, 1.0, 0.0),
            direction: Vec3::new(f64::NAN, 0.0, 0.0),
            range: 3.0,
        };
        assert_eq!(
            choose(&goal, &grid, 3, &[]),
            choose_by_sorting(&goal, &grid, 3, &[])
        );
    }

    #[test]
    fn choose_finds_the_ideal_and_distinct_alternatives() {
        let room = Aabb {
            min: Vec3::new(-4.0, 0.0, -4.0),
            max: Vec3::new(4.0, 4.0, 4.0),
        };
        let cam = camera_at(Vec3::new(0.0, 1.0, 4.0), Vec3::ZERO);
        let g = build(&room, &room, &[], &cam, 0.5, 0.25, 100_000);
        let goal = Goal {
            target: Vec3::new(0.0, 1.0, 0.0),
            direction: Vec3::X,
            range: 3.0,
        };
        let picks = choose(&goal, &g, 3, &[]);
        assert_eq!(picks.len(), 3);
        assert!(picks[0].position.distance(Vec3::new(3.0, 1.0, 0.0)) < 1e-9);
        for (i, a) in picks.iter().enumerate() {
            for b in &picks[i + 1..] {
                assert!(a.position.distance(b.position) >= 0.5 - 1e-9);
            }
        }
        assert!(picks[0].score <= picks[1].score && picks[1].score <= picks[2].score);
        // Taken positions are avoided.
        let other = choose(&goal, &g, 1, &[picks[0].position]);
        assert_ne!(other[0].position, picks[0].position);
    }

    #[test]
    fn delivery_is_paper_normalised_inverse_square() {
        let goal = Goal {
            target: Vec3::ZERO,
            direction: Vec3::Y,
            range: 3.0,
        };
        assert!((goal.delivery_ratio(Vec3::new(0.0, 3.0, 0.0)) - 1.0).abs() < 1e-12);
        assert!((goal.delivery_ratio(Vec3::new(0.0, 1.5, 0.0)) - 4.0).abs() < 1e-12);
        assert_eq!(goal.delivery_ratio(Vec3::new(0.0, 3.01, 0.0)), 0.0);
        assert_eq!(goal.score(Vec3::new(0.0, 3.0, 0.0)), Some(0.0));
    }
}
