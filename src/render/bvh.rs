//! The acceleration structure: a bounding volume hierarchy over triangles, built with the
//! surface area heuristic over binned centroids, flattened into 32-byte nodes.
//!
//! * Build: each node's triangles are binned by centroid into [`BINS`] slabs along each
//!   axis; the split plane with the lowest SAH cost (traversal 1, triangle test 1) wins,
//!   and a node becomes a leaf when no split beats testing its triangles (at most
//!   [`MAX_LEAF`] of them; a larger node whose centroids coincide is split at the middle
//!   of its list). Iterative, so deep trees do not overflow the stack.
//! * Traversal: slab test against each child, nearer child first, pruned by the closest
//!   hit so far ([`Bvh::intersect`]); shadow rays go into the nearer child first too and
//!   stop at the first hit ([`Bvh::occluded`]). Triangles are tested with Möller–Trumbore, both faces.
//! * Shadow rays of a small scene (up to [`PREPARED_LIMIT`] triangles) go through the same
//!   tree regrouped four children a node ([`wide`]), with the same answers.
//!
//! Our own rather than the `bvh` crate (0.12): that crate brings a second `nalgebra`
//! (0.34, with serde; `imageproc` already pulls 0.35) and its traversal yields every
//! shape whose box the ray crosses, leaving the closest-hit pruning to the caller.

use super::math::{Ray, V3};

mod wide;

/// Centroid bins per axis in the SAH build.
pub(super) const BINS: usize = 16;
/// Most triangles in a leaf.
pub(super) const MAX_LEAF: usize = 8;
/// From this depth on, nodes are split at the middle of their list instead of by SAH, so
/// the tree is at most `SAH_DEPTH + 32` deep and the traversal stack cannot overflow.
const SAH_DEPTH: usize = 48;
/// Traversal stack size (one deferred child per level).
const STACK: usize = SAH_DEPTH + 40;
/// Up to this many triangles, the hierarchy also keeps each triangle as the test wants it
/// (a vertex and two edges, 36 bytes), in tree order: one load per test instead of three
/// indices and three vertices, about 5–10 % of a render's time. A bigger scene computes
/// them per test, for memory. Either way the edges are the same bits.
pub(super) const PREPARED_LIMIT: usize = 1 << 18;

#[derive(Debug, Clone, Copy)]
struct Aabb {
    min: V3,
    max: V3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: V3::splat(f32::INFINITY),
        max: V3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, p: V3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn join(&mut self, o: &Aabb) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn area(&self) -> f32 {
        let d = self.max - self.min;
        if d.x < 0.0 {
            return 0.0;
        }
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

/// A node: bounds, and either two children (`count == 0`: children at `first` and
/// `first + 1`) or a leaf of `count` triangles from slot `first`.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    first: u32,
    max: [f32; 3],
    count: u32,
}

/// A triangle as the intersection test wants it: a vertex and two edges.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tri {
    v0: V3,
    e1: V3,
    e2: V3,
}

/// The closest intersection: distance along the ray, barycentrics of vertices 1 and 2, and
/// the index of the triangle in the list the BVH was built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub prim: u32,
}

/// A ray prepared for box tests.
struct RayBox {
    origin: V3,
    inv: V3,
}

impl RayBox {
    fn new(ray: &Ray) -> Self {
        // A zero component would give 0 × ∞ = NaN for an origin on a slab plane.
        let safe = |d: f32| {
            if d.abs() < 1e-20 {
                1e-20f32.copysign(d)
            } else {
                d
            }
        };
        let d = ray.dir;
        RayBox {
            origin: ray.origin,
            inv: V3::new(1.0 / safe(d.x), 1.0 / safe(d.y), 1.0 / safe(d.z)),
        }
    }

    /// Entry distance into the node's box within [t_min, t_max], or `None`.
    #[inline]
    fn enter(&self, n: &Node, t_min: f32, t_max: f32) -> Option<f32> {
        let mut lo = t_min;
        let mut hi = t_max;
        for a in 0..3 {
            let t1 = (n.min[a] - self.origin[a]) * self.inv[a];
            let t2 = (n.max[a] - self.origin[a]) * self.inv[a];
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
        (lo <= hi).then_some(lo)
    }
}

/// Möller–Trumbore, both faces: (t, u, v) when the ray crosses the triangle inside
/// (t_min, t_max).
#[inline]
fn hit_tri(tri: &Tri, ray: &Ray, t_max: f32) -> Option<(f32, f32, f32)> {
    let p = ray.dir.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det.abs() < 1e-20 {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri.v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(tri.e1);
    let v = ray.dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    (t > ray.t_min && t < t_max).then_some((t, u, v))
}

/// A built hierarchy. The triangles are stored in tree order, as vertex indices into
/// shared single-precision positions (a mesh's vertex is stored once, not once per
/// triangle); a test computes the triangle's edges from them, the same bits a stored edge
/// would have. Small scenes keep those edges as well ([`PREPARED_LIMIT`]). `prim` maps a
/// slot back to the list built from; empty, it is the identity (the caller put its own
/// per-triangle data in tree order, [`Bvh::build_indexed`]).
#[derive(Debug, Clone)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    positions: Vec<V3>,
    tris: Vec<[u32; 3]>,
    /// Slot k's triangle as the test wants it, when the scene is small enough; else empty.
    prepared: Vec<Tri>,
    /// The same tree, four children a node, for the shadow rays of a small scene
    /// ([`wide`]); else empty.
    wide: Vec<wide::Wide>,
    prim: Vec<u32>,
}

/// What the build reads: the triangles. Their bounds and centroids (the bounds'
/// midpoints) are computed from the vertices where they are needed rather than stored: on
/// a big mesh a stored box per triangle would be the build's largest array.
struct Build<'a> {
    positions: &'a [V3],
    tris: &'a [[u32; 3]],
}

/// Put `v` in the order `order` gives, in place: afterwards `v[k]` is what `v[order[k]]`
/// was. `order` is a permutation of `0..v.len()`.
pub(super) fn permute<T: Copy>(v: &mut [T], order: &[u32]) {
    debug_assert_eq!(v.len(), order.len());
    let mut done = vec![0u64; v.len().div_ceil(64)];
    for start in 0..v.len() {
        if done[start / 64] & (1 << (start % 64)) != 0 {
            continue;
        }
        let first = v[start];
        let mut k = start;
        loop {
            done[k / 64] |= 1 << (k % 64);
            let from = order[k] as usize;
            if from == start {
                v[k] = first;
                break;
            }
            v[k] = v[from];
            k = from;
        }
    }
}

impl Bvh {
    /// Build over `triangles` (three vertices each). Triangles are referred to by their
    /// index in this slice.
    #[cfg(test)]
    pub(crate) fn build(triangles: &[[V3; 3]]) -> Bvh {
        let positions = triangles.iter().flatten().copied().collect();
        let tris = (0..triangles.len() as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        let (mut bvh, order) = Self::build_indexed(positions, tris);
        bvh.prim = order;
        bvh
    }

    /// Build over indexed triangles: `tris` are indices into `positions`. Returns the
    /// hierarchy, whose hits name triangles by their slot in tree order, and that order:
    /// slot `k` holds triangle `order[k]` of `tris`, so per-triangle data put in the same
    /// order ([`permute`]) is found by a hit's `prim`.
    pub(crate) fn build_indexed(positions: Vec<V3>, tris: Vec<[u32; 3]>) -> (Bvh, Vec<u32>) {
        let prepare = tris.len() <= PREPARED_LIMIT;
        Self::build_indexed_with(positions, tris, prepare)
    }

    /// [`Bvh::build_indexed`], keeping the prepared triangles or not as `prepare` says.
    fn build_indexed_with(
        positions: Vec<V3>,
        mut tris: Vec<[u32; 3]>,
        prepare: bool,
    ) -> (Bvh, Vec<u32>) {
        let n = tris.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let ctx = Build {
            positions: &positions,
            tris: &tris,
        };
        let mut nodes: Vec<Node> = Vec::with_capacity(if n == 0 { 1 } else { 2 * n - 1 });
        nodes.push(Node {
            min: [0.0; 3],
            first: 0,
            max: [0.0; 3],
            count: n as u32,
        });
        // (node index, start, end) still to process.
        let mut todo = vec![(0usize, 0usize, n, 0usize)];
        while let Some((ni, start, end, depth)) = todo.pop() {
            let mut bb = Aabb::EMPTY;
            let mut cb = Aabb::EMPTY;
            for &i in &order[start..end] {
                let b = ctx.bounds(i);
                bb.join(&b);
                cb.grow((b.min + b.max) * 0.5);
            }
            let count = end - start;
            nodes[ni].min = if count == 0 {
                [0.0; 3]
            } else {
                bb.min.to_array()
            };
            nodes[ni].max = if count == 0 {
                [-1.0; 3]
            } else {
                bb.max.to_array()
            };
            let mid = if count <= 2 {
                None
            } else if depth >= SAH_DEPTH {
                (count > MAX_LEAF).then_some(start + count / 2)
            } else {
                ctx.split(&mut order[start..end], &bb, &cb)
                    .map(|m| start + m)
                    .or_else(|| (count > MAX_LEAF).then_some(start + count / 2))
            };
            match mid {
                Some(mid) if mid > start && mid < end => {
                    let left = nodes.len();
                    for _ in 0..2 {
                        nodes.push(Node {
                            min: [0.0; 3],
                            first: 0,
                            max: [0.0; 3],
                            count: 0,
                        });
                    }
                    nodes[ni].first = left as u32;
                    nodes[ni].count = 0;
                    todo.push((left, start, mid, depth + 1));
                    todo.push((left + 1, mid, end, depth + 1));
                }
                _ => {
                    nodes[ni].first = start as u32;
                    nodes[ni].count = count as u32;
                }
            }
        }
        nodes.shrink_to_fit();
        permute(&mut tris, &order);
        tris.shrink_to_fit();
        let mut positions = positions;
        positions.shrink_to_fit();
        let mut bvh = Bvh {
            nodes,
            positions,
            tris,
            prepared: Vec::new(),
            wide: Vec::new(),
            prim: Vec::new(),
        };
        if prepare {
            bvh.prepared = (0..bvh.tris.len()).map(|k| bvh.computed(k)).collect();
            bvh.wide = wide::collapse(&bvh.nodes);
        }
        (bvh, order)
    }

    /// Bytes the hierarchy holds on the heap (its arrays' capacities).
    pub(crate) fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.nodes.capacity() * size_of::<Node>()
            + self.positions.capacity() * size_of::<V3>()
            + self.tris.capacity() * size_of::<[u32; 3]>()
            + self.prepared.capacity() * size_of::<Tri>()
            + self.wide.capacity() * size_of::<wide::Wide>()
            + self.prim.capacity() * size_of::<u32>()
    }

    /// Shadow rays through the binary tree alone, the wide one dropped: the baseline of
    /// `benches/render.rs`.
    #[cfg(feature = "bench")]
    pub(crate) fn drop_wide(&mut self) {
        self.wide = Vec::new();
    }

    /// Number of triangles.
    pub(crate) fn len(&self) -> usize {
        self.tris.len()
    }

    /// The vertex indices of the triangle in slot `slot` (a hit's `prim` when the build
    /// left `prim` empty).
    #[inline]
    pub(crate) fn vertices(&self, slot: u32) -> [u32; 3] {
        self.tris[slot as usize]
    }

    /// The triangle in slot `k` from its vertices.
    #[inline(always)]
    fn computed(&self, k: usize) -> Tri {
        let [a, b, c] = self.tris[k].map(|i| self.positions[i as usize]);
        Tri {
            v0: a,
            e1: b - a,
            e2: c - a,
        }
    }

    #[inline]
    fn prim(&self, k: usize) -> u32 {
        if self.prim.is_empty() {
            k as u32
        } else {
            self.prim[k]
        }
    }

    /// Closest hit of `ray` within (t_min, t_max).
    pub(crate) fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if self.tris.is_empty() {
            return None;
        }
        // One traversal per way of getting a triangle, chosen once per ray.
        if self.prepared.is_empty() {
            self.intersect_by(ray, |k| self.computed(k))
        } else {
            self.intersect_by(ray, |k| self.prepared[k])
        }
    }

    /// [`Bvh::intersect`] with slot k's triangle from `tri`.
    #[inline(always)]
    fn intersect_by(&self, ray: &Ray, tri: impl Fn(usize) -> Tri) -> Option<Hit> {
        let rb = RayBox::new(ray);
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = &self.nodes[0];
        rb.enter(node, ray.t_min, t_max)?;
        loop {
            if node.count > 0 {
                let first = node.first as usize;
                for k in first..first + node.count as usize {
                    if let Some((t, u, v)) = hit_tri(&tri(k), ray, t_max) {
                        t_max = t;
                        best = Some(Hit {
                            t,
                            u,
                            v,
                            prim: self.prim(k),
                        });
                    }
                }
            } else {
                let l = node.first as usize;
                let (a, b) = (&self.nodes[l], &self.nodes[l + 1]);
                let ta = rb.enter(a, ray.t_min, t_max);
                let tb = rb.enter(b, ray.t_min, t_max);
                match (ta, tb) {
                    (Some(x), Some(y)) => {
                        let (near, far) = if x <= y { (l, l + 1) } else { (l + 1, l) };
                        if sp < stack.len() {
                            stack[sp] = far as u32;
                            sp += 1;
                        }
                        node = &self.nodes[near];
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next node still worth visiting.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let cand = &self.nodes[stack[sp] as usize];
                if rb.enter(cand, ray.t_min, t_max).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }

    /// Whether anything lies on `ray` within (t_min, t_max): the shadow test.
    pub(crate) fn occluded(&self, ray: &Ray) -> bool {
        if self.tris.is_empty() {
            return false;
        }
        if self.prepared.is_empty() {
            self.occluded_by(ray, |k| self.computed(k))
        } else if self.wide.is_empty() {
            self.occluded_by(ray, |k| self.prepared[k])
        } else {
            wide::occluded(&self.wide, ray, |k| self.prepared[k])
                .unwrap_or_else(|| self.occluded_by(ray, |k| self.prepared[k]))
        }
    }

    /// [`Bvh::occluded`] with slot k's triangle from `tri`.
    #[inline(always)]
    fn occluded_by(&self, ray: &Ray, tri: impl Fn(usize) -> Tri) -> bool {
        let rb = RayBox::new(ray);
        let (t_min, t_max) = (ray.t_min, ray.t_max);
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = &self.nodes[0];
        if rb.enter(node, t_min, t_max).is_none() {
            return false;
        }
        loop {
            if node.count > 0 {
                let first = node.first as usize;
                if (first..first + node.count as usize)
                    .any(|k| hit_tri(&tri(k), ray, t_max).is_some())
                {
                    return true;
                }
            } else {
                // Into the nearer child the ray enters, the other kept for later: any hit
                // ends the search, and one near the ray's start is the likelier.
                let l = node.first as usize;
                let (a, b) = (&self.nodes[l], &self.nodes[l + 1]);
                match (rb.enter(a, t_min, t_max), rb.enter(b, t_min, t_max)) {
                    (Some(x), Some(y)) => {
                        let (near, far) = if x <= y { (l, l + 1) } else { (l + 1, l) };
                        if sp < stack.len() {
                            stack[sp] = far as u32;
                            sp += 1;
                        }
                        node = &self.nodes[near];
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = &self.nodes[stack[sp] as usize];
        }
    }
}

impl Build<'_> {
    /// Bounds of triangle `i`.
    #[inline]
    fn bounds(&self, i: u32) -> Aabb {
        let mut b = Aabb::EMPTY;
        for &k in &self.tris[i as usize] {
            b.grow(self.positions[k as usize]);
        }
        b
    }

    /// Centroid of triangle `i`'s bounds.
    #[inline]
    fn centroid(&self, i: u32) -> V3 {
        let b = self.bounds(i);
        (b.min + b.max) * 0.5
    }

    /// Partition `order` at the best SAH plane and return the split position, or `None`
    /// when a leaf is cheaper (or the centroids coincide).
    fn split(&self, order: &mut [u32], bb: &Aabb, cb: &Aabb) -> Option<usize> {
        let count = order.len();
        let leaf_cost = count as f32;
        let parent_area = bb.area().max(f32::MIN_POSITIVE);
        // The best split so far: (cost, axis, plane).
        let mut best: Option<(f32, usize, f32)> = None;
        // Each axis's binning: its low end and bins per metre, where the centroids spread.
        let binning: [Option<(f32, f32)>; 3] = std::array::from_fn(|axis| {
            let (lo, hi) = (cb.min[axis], cb.max[axis]);
            if hi - lo <= 0.0 {
                None
            } else {
                Some((lo, BINS as f32 / (hi - lo)))
            }
        });
        // One pass bins every axis: a triangle's box is computed once, not once per axis.
        let mut all_bins = [[(Aabb::EMPTY, 0usize); BINS]; 3];
        if binning.iter().any(Option::is_some) {
            for &i in order.iter() {
                let bounds = self.bounds(i);
                let c = (bounds.min + bounds.max) * 0.5;
                for (axis, bins) in all_bins.iter_mut().enumerate() {
                    if let Some((lo, scale)) = binning[axis] {
                        let b = (((c[axis] - lo) * scale) as usize).min(BINS - 1);
                        bins[b].0.join(&bounds);
                        bins[b].1 += 1;
                    }
                }
            }
        }
        for (axis, bins) in all_bins.iter().enumerate() {
            let Some((lo, scale)) = binning[axis] else {
                continue;
            };
            // Sweep: areas and counts left of each plane, then right of it.
            let mut left_area = [0.0f32; BINS - 1];
            let mut left_count = [0usize; BINS - 1];
            let mut acc = Aabb::EMPTY;
            let mut n = 0;
            for k in 0..BINS - 1 {
                acc.join(&bins[k].0);
                n += bins[k].1;
                left_area[k] = acc.area();
                left_count[k] = n;
            }
            let mut acc = Aabb::EMPTY;
            let mut n = 0;
            for k in (1..BINS).rev() {
                acc.join(&bins[k].0);
                n += bins[k].1;
                let (nl, nr) = (left_count[k - 1], n);
                if nl == 0 || nr == 0 {
                    continue;
                }
                let cost =
                    1.0 + (left_area[k - 1] * nl as f32 + acc.area() * nr as f32) / parent_area;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, lo + k as f32 / scale));
                }
            }
        }
        let (cost, axis, plane) = best?;
        if cost >= leaf_cost && count <= MAX_LEAF {
            return None;
        }
        // Partition by the same binning rule that chose the plane.
        let (lo, hi) = (cb.min[axis], cb.max[axis]);
        let scale = BINS as f32 / (hi - lo);
        let split_bin = ((plane - lo) * scale).round() as usize;
        let mut i = 0;
        let mut j = count;
        while i < j {
            let c = self.centroid(order[i])[axis];
            let b = (((c - lo) * scale) as usize).min(BINS - 1);
            if b < split_bin {
                i += 1;
            } else {
                j -= 1;
                order.swap(i, j);
            }
        }
        (i > 0 && i < count).then_some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Rng;

    /// A point in the cube of side `s` around the origin (also `wide`'s tests').
    pub(super) fn rand_v(r: &mut Rng, s: f32) -> V3 {
        V3::new(
            (r.unit() as f32 - 0.5) * s,
            (r.unit() as f32 - 0.5) * s,
            (r.unit() as f32 - 0.5) * s,
        )
    }

    fn brute(tris: &[[V3; 3]], ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        for (i, t) in tris.iter().enumerate() {
            let tri = Tri {
                v0: t[0],
                e1: t[1] - t[0],
                e2: t[2] - t[0],
            };
            if let Some((t, u, v)) = hit_tri(&tri, ray, t_max) {
                t_max = t;
                best = Some(Hit {
                    t,
                    u,
                    v,
                    prim: i as u32,
                });
            }
        }
        best
    }

    fn random_scene(r: &mut Rng, n: usize) -> Vec<[V3; 3]> {
        (0..n)
            .map(|_| {
                let c = rand_v(r, 10.0);
                [c + rand_v(r, 1.0), c + rand_v(r, 1.0), c + rand_v(r, 1.0)]
            })
            .collect()
    }

    #[test]
    fn closest_hit_equals_brute_force_on_random_triangles() {
        let mut r = Rng(0x9e37_79b9_7f4a_7c15);
        let tris = random_scene(&mut r, 500);
        let bvh = Bvh::build(&tris);
        assert_eq!(bvh.len(), 500);
        let mut hits = 0;
        for _ in 0..600 {
            let origin = rand_v(&mut r, 14.0);
            // Aim at a random triangle half the time, so most rays hit something.
            let dir = if r.unit() < 0.5 {
                let t = &tris[(r.unit() * tris.len() as f64) as usize];
                ((t[0] + t[1] + t[2]) * (1.0 / 3.0) - origin).normalized()
            } else {
                rand_v(&mut r, 2.0).normalized()
            };
            let ray = Ray {
                origin,
                dir,
                t_min: 1e-4,
                t_max: f32::INFINITY,
            };
            let a = bvh.intersect(&ray);
            let b = brute(&tris, &ray);
            match (a, b) {
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert!((a.t - b.t).abs() <= 1e-5 * b.t.max(1.0), "{a:?} vs {b:?}");
                    assert_eq!(a.prim, b.prim, "{a:?} vs {b:?}");
                }
                (None, None) => {}
                other => panic!("BVH and brute force disagree: {other:?}"),
            }
            assert_eq!(bvh.occluded(&ray), b.is_some());
            // A shortened ray is occluded only when the closest hit lies on it.
            if let Some(b) = b {
                let short = Ray {
                    t_max: b.t * 0.999,
                    ..ray
                };
                assert!(!bvh.occluded(&short));
                assert!(bvh.intersect(&short).is_none());
                let reaching = Ray {
                    t_max: b.t * 1.001,
                    ..ray
                };
                assert!(bvh.occluded(&reaching));
            }
        }
        assert!(hits > 250, "only {hits} rays hit: the test is too easy");
    }

    #[test]
    fn permute_puts_each_slot_where_the_order_says() {
        let mut r = Rng(0x5eed);
        for n in [0usize, 1, 2, 65, 300] {
            let mut order: Vec<u32> = (0..n as u32).collect();
            for i in (1..n).rev() {
                order.swap(i, (r.unit() * (i + 1) as f64) as usize % (i + 1));
            }
            let v: Vec<u64> = (0..n as u64).map(|k| k * 7 + 3).collect();
            let mut w = v.clone();
            permute(&mut w, &order);
            for k in 0..n {
                assert_eq!(w[k], v[order[k] as usize]);
            }
        }
    }

    #[test]
    fn indexed_hits_are_brute_force_bit_for_bit_through_the_order() {
        // A bumpy grid of shared vertices: each hit of the indexed BVH, with its edges
        // computed per test (a big scene) or prepared (a small one), has the bits of the
        // brute-force test of the triangle written out, and its slot maps back to that
        // triangle through the returned order.
        let mut r = Rng(0x1234_5678);
        let (w, h) = (14u32, 10u32);
        let positions: Vec<V3> = (0..(w + 1) * (h + 1))
            .map(|k| {
                let (x, y) = ((k % (w + 1)) as f32, (k / (w + 1)) as f32);
                V3::new(x * 0.3 - 2.0, y * 0.25 - 1.2, r.unit() as f32 * 0.3)
            })
            .collect();
        let mut tris = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let a = y * (w + 1) + x;
                let b = a + w + 1;
                tris.push([a, b, a + 1]);
                tris.push([a + 1, b, b + 1]);
            }
        }
        let written: Vec<[V3; 3]> = tris
            .iter()
            .map(|t| t.map(|k| positions[k as usize]))
            .collect();
        for prepare in [false, true] {
            let (bvh, order) = Bvh::build_indexed_with(positions.clone(), tris.clone(), prepare);
            assert_eq!(bvh.len(), written.len());
            assert_eq!(bvh.prepared.len(), if prepare { written.len() } else { 0 });
            let mut r = Rng(0x9abc_def0);
            indexed_rays_hit_as_brute_force(&bvh, &order, &written, &mut r);
        }
        // The build chooses by size.
        let (small, _) = Bvh::build_indexed(positions, tris);
        assert_eq!(small.prepared.len(), written.len());
    }

    /// 500 random rays: each hit of `bvh` (built from `written` in `order`) has the bits of
    /// the brute-force test, and shadow rays agree.
    fn indexed_rays_hit_as_brute_force(bvh: &Bvh, order: &[u32], written: &[[V3; 3]], r: &mut Rng) {
        let mut hits = 0;
        for _ in 0..500 {
            let origin = V3::new(0.0, 0.0, 3.0) + rand_v(r, 2.0);
            let target = rand_v(r, 4.0);
            let ray = Ray {
                origin,
                dir: (V3::new(target.x, target.y * 0.6, 0.0) - origin).normalized(),
                t_min: 1e-4,
                t_max: f32::INFINITY,
            };
            match (bvh.intersect(&ray), brute(written, &ray)) {
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert_eq!(order[a.prim as usize], b.prim, "{a:?} vs {b:?}");
                    assert_eq!(
                        [a.t, a.u, a.v].map(f32::to_bits),
                        [b.t, b.u, b.v].map(f32::to_bits)
                    );
                }
                (None, None) => {}
                other => panic!("BVH and brute force disagree: {other:?}"),
            }
            assert_eq!(bvh.occluded(&ray), brute(written, &ray).is_some());
        }
        assert!(hits > 200, "only {hits} rays hit");
    }

    #[test]
    fn coincident_centroids_and_tiny_inputs_build() {
        // 40 copies of one triangle: centroids coincide, so the build splits by list order.
        let t = [
            V3::new(0.0, 0.0, 0.0),
            V3::new(1.0, 0.0, 0.0),
            V3::new(0.0, 1.0, 0.0),
        ];
        let bvh = Bvh::build(&vec![t; 40]);
        let ray = Ray {
            origin: V3::new(0.2, 0.2, 1.0),
            dir: V3::new(0.0, 0.0, -1.0),
            t_min: 0.0,
            t_max: f32::INFINITY,
        };
        let h = bvh.intersect(&ray).expect("hit");
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!(bvh.nodes.iter().all(|n| n.count as usize <= MAX_LEAF));
        assert!(Bvh::build(&[]).intersect(&ray).is_none());
        assert!(!Bvh::build(&[]).occluded(&ray));
        assert!(Bvh::build(&[t]).occluded(&ray));
    }

    #[test]
    fn axis_parallel_ray_through_a_slab_plane_hits() {
        // The ray runs exactly in the plane x = 0 where boxes begin: no NaN in the slab test.
        let tris = vec![
            [
                V3::new(0.0, -1.0, -1.0),
                V3::new(1.0, -1.0, -1.0),
                V3::new(0.0, 1.0, -1.0),
            ],
            [
                V3::new(-1.0, -1.0, -2.0),
                V3::new(0.0, -1.0, -2.0),
                V3::new(0.0, 1.0, -2.0),
            ],
            [
                V3::new(5.0, 5.0, 5.0),
                V3::new(6.0, 5.0, 5.0),
                V3::new(5.0, 6.0, 5.0),
            ],
        ];
        let bvh = Bvh::build(&tris);
        let ray = Ray {
            origin: V3::new(0.0, 0.0, 0.0),
            dir: V3::new(0.0, 0.0, -1.0),
            t_min: 0.0,
            t_max: f32::INFINITY,
        };
        let h = bvh.intersect(&ray).expect("hit on the edge x = 0");
        assert_eq!(h.prim, 0);
    }
}
