//! Shadow rays through a tree of four children a node, for small scenes.
//!
//! The binary tree's nodes are regrouped so that each wide node holds up to four of them:
//! a node's two children, and in place of an interior child its own two, the largest box
//! opened first. The children's boxes are stored one axis bound per array, so a ray tests
//! all four side by side. A shadow ray of the bundled room visits 12.4 binary nodes and
//! tests 1.0 triangle on average: the traversal is bound by its box tests and their
//! branches, which this halves.
//!
//! The answer is the binary traversal's, bit for bit. Each box is tested with the same
//! arithmetic ([`RayBox::enter`]), and a box inside another gives an interval inside the
//! other's, since rounding is monotonic. So a child's box passes only where its parent's
//! does, and skipping the grouped parents tests the same leaves. The tests hold the two
//! traversals to each other on random rays.

use super::{hit_tri, Node, RayBox, Tri};
use crate::render::math::Ray;

/// Children a wide node holds at most.
const WIDTH: usize = 4;
/// Wide nodes a traversal keeps for later; a ray that needs more is answered by the
/// binary traversal ([`occluded`] returns `None`).
const STACK: usize = 64;

/// Up to [`WIDTH`] children: their boxes by axis, and what each is.
#[derive(Debug, Clone)]
pub(super) struct Wide {
    min: [[f32; WIDTH]; 3],
    max: [[f32; WIDTH]; 3],
    /// A leaf child: its first triangle's slot; an interior one: its wide node's index.
    child: [u32; WIDTH],
    /// A leaf child's triangles; 0 for an interior child.
    count: [u32; WIDTH],
    /// Children in use, the first `len`.
    len: u32,
}

impl Wide {
    const UNUSED: Wide = Wide {
        min: [[0.0; WIDTH]; 3],
        max: [[0.0; WIDTH]; 3],
        child: [0; WIDTH],
        count: [0; WIDTH],
        len: 0,
    };
}

fn area(n: &Node) -> f32 {
    let d = [0, 1, 2].map(|a| (n.max[a] - n.min[a]).max(0.0));
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

/// The wide tree of the binary `nodes` (root first); empty when the root is a leaf (or
/// the tree is empty, a lone root of no triangles).
pub(super) fn collapse(nodes: &[Node]) -> Vec<Wide> {
    if nodes.len() < 3 || nodes[0].count > 0 {
        return Vec::new();
    }
    let mut wide = vec![Wide::UNUSED];
    // (an interior binary node, the wide node it becomes)
    let mut todo = vec![(0usize, 0usize)];
    while let Some((b, w)) = todo.pop() {
        let first = nodes[b].first as usize;
        let mut kids = vec![first, first + 1];
        while kids.len() < WIDTH {
            let Some(open) = (0..kids.len())
                .filter(|&i| nodes[kids[i]].count == 0)
                .max_by(|&i, &j| area(&nodes[kids[i]]).total_cmp(&area(&nodes[kids[j]])))
            else {
                break;
            };
            let k = nodes[kids[open]].first as usize;
            kids[open] = k;
            kids.insert(open + 1, k + 1);
        }
        let mut node = Wide::UNUSED;
        node.len = kids.len() as u32;
        for (s, &k) in kids.iter().enumerate() {
            for a in 0..3 {
                node.min[a][s] = nodes[k].min[a];
                node.max[a][s] = nodes[k].max[a];
            }
            if nodes[k].count > 0 {
                node.child[s] = nodes[k].first;
                node.count[s] = nodes[k].count;
            } else {
                node.child[s] = wide.len() as u32;
                wide.push(Wide::UNUSED);
                todo.push((k, node.child[s] as usize));
            }
        }
        wide[w] = node;
    }
    wide.shrink_to_fit();
    wide
}

impl RayBox {
    /// [`RayBox::enter`] of each of `n`'s children, whether the ray enters it.
    #[inline(always)]
    fn enters(&self, n: &Wide, t_min: f32, t_max: f32) -> [bool; WIDTH] {
        let mut lo = [t_min; WIDTH];
        let mut hi = [t_max; WIDTH];
        for a in 0..3 {
            for s in 0..WIDTH {
                let t1 = (n.min[a][s] - self.origin[a]) * self.inv[a];
                let t2 = (n.max[a][s] - self.origin[a]) * self.inv[a];
                lo[s] = lo[s].max(t1.min(t2));
                hi[s] = hi[s].min(t1.max(t2));
            }
        }
        std::array::from_fn(|s| lo[s] <= hi[s])
    }
}

/// Whether anything in `wide` (slot k's triangle from `tri`) lies on `ray` within its
/// (t_min, t_max); `None` when the ray needs more than [`STACK`] deferred nodes.
#[inline(always)]
pub(super) fn occluded(wide: &[Wide], ray: &Ray, tri: impl Fn(usize) -> Tri) -> Option<bool> {
    let rb = RayBox::new(ray);
    let (t_min, t_max) = (ray.t_min, ray.t_max);
    let mut stack = [0u32; STACK];
    let mut sp = 0usize;
    let mut node = 0usize;
    loop {
        let n = &wide[node];
        let enters = rb.enters(n, t_min, t_max);
        let mut next = None;
        for (s, &enter) in enters.iter().enumerate().take(n.len as usize) {
            if !enter {
                continue;
            }
            let count = n.count[s] as usize;
            if count > 0 {
                let first = n.child[s] as usize;
                if (first..first + count).any(|k| hit_tri(&tri(k), ray, t_max).is_some()) {
                    return Some(true);
                }
            } else if next.is_none() {
                next = Some(n.child[s] as usize);
            } else {
                if sp == STACK {
                    return None;
                }
                stack[sp] = n.child[s];
                sp += 1;
            }
        }
        node = match next {
            Some(c) => c,
            None if sp == 0 => return Some(false),
            None => {
                sp -= 1;
                stack[sp] as usize
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::rand_v as v;
    use super::super::Bvh;
    use crate::render::math::{Ray, V3};
    use crate::testing::Rng;

    /// Random rays, a third aimed at a vertex (where a ray grazes the boxes' faces), a
    /// third at a triangle's centre, the rest anywhere, each also cut short at a random
    /// length: the wide traversal answers as the binary one, every time.
    #[test]
    fn the_wide_tree_answers_every_shadow_ray_as_the_binary_one() {
        let mut r = Rng(0x051a_d0e5);
        for (n, spread) in [(3usize, 2.0f32), (40, 6.0), (700, 10.0), (5000, 30.0)] {
            let tris: Vec<[V3; 3]> = (0..n)
                .map(|_| {
                    let c = v(&mut r, spread);
                    [c + v(&mut r, 1.0), c + v(&mut r, 1.0), c + v(&mut r, 1.0)]
                })
                .collect();
            let bvh = Bvh::build(&tris);
            assert!(!bvh.wide.is_empty(), "{n} triangles");
            let (mut occluded, mut free) = (0, 0);
            for i in 0..3000 {
                let origin = v(&mut r, spread * 1.5);
                let t = &tris[(r.unit() * n as f64) as usize % n];
                let dir = match i % 3 {
                    0 => t[(i / 3) % 3] - origin,
                    1 => (t[0] + t[1] + t[2]) * (1.0 / 3.0) - origin,
                    _ => v(&mut r, 2.0),
                }
                .normalized();
                for t_max in [f32::INFINITY, r.unit() as f32 * spread] {
                    let ray = Ray {
                        origin,
                        dir,
                        t_min: 1e-4,
                        t_max,
                    };
                    let wide = super::occluded(&bvh.wide, &ray, |k| bvh.prepared[k]);
                    let binary = bvh.occluded_by(&ray, |k| bvh.prepared[k]);
                    assert_eq!(wide, Some(binary), "{n} triangles, ray {ray:?}");
                    if binary {
                        occluded += 1;
                    } else {
                        free += 1;
                    }
                }
            }
            // Both answers are common, so the comparison says something.
            assert!(occluded > 300 && free > 300, "{occluded} / {free}");
        }
    }

    #[test]
    fn every_binary_leaf_is_in_the_wide_tree_once() {
        let mut r = Rng(0xfeed);
        let tris: Vec<[V3; 3]> = (0..900)
            .map(|_| {
                let c = v(&mut r, 12.0);
                [c + v(&mut r, 1.0), c + v(&mut r, 1.0), c + v(&mut r, 1.0)]
            })
            .collect();
        let bvh = Bvh::build(&tris);
        let mut covered = vec![0u32; tris.len()];
        for w in &bvh.wide {
            assert!((2..=4).contains(&w.len), "{} children", w.len);
            for s in 0..w.len as usize {
                if w.count[s] > 0 {
                    let first = w.child[s] as usize;
                    for c in &mut covered[first..first + w.count[s] as usize] {
                        *c += 1;
                    }
                } else {
                    assert!((w.child[s] as usize) < bvh.wide.len());
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
        // Four children a node at most: about a third as many nodes as the binary tree.
        assert!(
            bvh.wide.len() * 2 < bvh.nodes.len(),
            "{} / {}",
            bvh.wide.len(),
            bvh.nodes.len()
        );
    }
}
