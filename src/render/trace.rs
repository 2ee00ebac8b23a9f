//! The integrator: per pixel, stratified camera rays; per hit, direct light from every
//! punctual light with one hard-shadow ray each; rows in parallel with rayon.
//!
//! * Samples: `samples = 1` takes the pixel centre; a square count `k²` takes a jittered
//!   `k × k` grid; any other count `n` takes n-rooks (Latin hypercube) samples, one per
//!   column and row stratum of an `n × n` grid, the rows permuted per pixel. The jitter
//!   comes from a hash of the pixel, sample and seed: the same picture on any number of
//!   threads.
//! * Surfaces are shaded on both sides (the side facing the ray, as Cycles does); the
//!   shading normal is flipped with the geometric one. A light below the geometric
//!   surface contributes nothing.
//! * Shadow rays leave the hit point offset by `SHADOW_OFFSET × (1 + |p|∞)` along the
//!   geometric normal on the light's side and stop that far short of the light.

use super::camera::{Camera, RayGen};
use super::lights::PreparedLight;
use super::math::{Ray, V3};
use super::scene::RenderScene;
use super::shade::{brdf_cos, SurfaceSample};
use super::RenderOptions;
use rayon::prelude::*;

/// Relative offset of shadow-ray origins (metres per metre of coordinate magnitude).
pub const SHADOW_OFFSET: f32 = 1e-4;

/// A 32-bit integer hash (xorshift-multiply rounds).
#[inline]
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x21f0_aaad);
    x ^= x >> 15;
    x = x.wrapping_mul(0x735a_2d97);
    x ^= x >> 15;
    x
}

#[inline]
fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

fn gcd(mut a: u32, mut b: u32) -> u32 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Sample offsets within pixel (x, y), in [0, 1)².
pub(crate) struct Pattern {
    samples: u32,
    grid: Option<u32>,
    seed: u32,
}

impl Pattern {
    pub(crate) fn new(samples: u32, seed: u32) -> Self {
        let k = (f64::from(samples).sqrt().round()) as u32;
        Pattern {
            samples,
            grid: (k * k == samples && samples > 1).then_some(k),
            seed,
        }
    }

    /// Offsets for every sample of the pixel, written into `out`.
    pub(crate) fn offsets(&self, x: u32, y: u32, out: &mut Vec<(f32, f32)>) {
        out.clear();
        let n = self.samples;
        if n == 1 {
            out.push((0.5, 0.5));
            return;
        }
        let px = hash(x.wrapping_mul(0x9e37_79b9) ^ hash(y ^ hash(self.seed)));
        match self.grid {
            Some(k) => {
                for i in 0..n {
                    let h = hash(px ^ i.wrapping_mul(0x85eb_ca6b));
                    let (cx, cy) = (i % k, i / k);
                    out.push((
                        (cx as f32 + unit(h)) / k as f32,
                        (cy as f32 + unit(hash(h))) / k as f32,
                    ));
                }
            }
            None => {
                // Rows permuted by i → (a i + b) mod n with a coprime to n.
                let mut a = 1 + hash(px) % n;
                while gcd(a, n) != 1 {
                    a = a % n + 1;
                }
                let b = hash(px ^ 0x68e3_1da4) % n;
                for i in 0..n {
                    let h = hash(px ^ i.wrapping_mul(0x85eb_ca6b));
                    let row = (a.wrapping_mul(i) % n + b) % n;
                    out.push((
                        (i as f32 + unit(h)) / n as f32,
                        (row as f32 + unit(hash(h))) / n as f32,
                    ));
                }
            }
        }
    }
}

pub(crate) struct Tracer<'a> {
    pub(crate) scene: &'a RenderScene,
    pub(crate) lights: Vec<PreparedLight>,
    pub(crate) shadows: bool,
    /// Radius (metres) of the sphere each point and spot light without a size of its own
    /// is for its shadows; 0: hard.
    pub(crate) soft_shadow_radius: f32,
    /// Diffuse bounces of indirect light (0: direct light only).
    pub(crate) bounces: u32,
    pub(crate) background: V3,
    pub(crate) ambient: V3,
}

/// Shadow rays per light and shading point for soft shadows (stratified over the light's
/// disk as seen from the point).
pub const SOFT_SHADOW_RAYS: u32 = 16;

/// Soft-shadow rays traced first: when they all agree, the point is taken as wholly lit or
/// wholly shadowed. They are spread over the disk (the stratification's first strata).
const SOFT_SHADOW_PROBE: u32 = 4;

/// Indirect rays from each camera ray's first hit when bounces are on (stratified,
/// cosine-weighted); deeper bounces follow one ray each.
pub const INDIRECT_RAYS: u32 = 16;

/// A deterministic seed from a point (its bits), so that sampling needs no state and the
/// picture is the same on any number of threads.
fn point_seed(p: V3, salt: u32) -> u32 {
    hash(p.x.to_bits() ^ hash(p.y.to_bits() ^ hash(p.z.to_bits() ^ salt)))
}

/// An orthonormal basis (t, b) around the unit vector `n`.
fn basis(n: V3) -> (V3, V3) {
    let a = if n.x.abs() > 0.9 {
        V3::new(0.0, 1.0, 0.0)
    } else {
        V3::new(1.0, 0.0, 0.0)
    };
    let t = n.cross(a).normalized();
    (t, n.cross(t))
}

/// Point `k` of `n` stratified points on the unit disk (a side × side grid of rings of
/// equal area and angular sectors, jittered by `h`). The strata are visited along
/// diagonals, so every run of `side` points covers every ring and every sector.
fn disk_point(k: u32, n: u32, h: u32) -> (f32, f32) {
    let side = (n as f32).sqrt().ceil().max(1.0) as u32;
    let (i, j) = (k % side, (k / side + k % side) % side);
    let u = (i as f32 + unit(h)) / side as f32;
    let v = (j as f32 + unit(hash(h))) / side as f32;
    let r = u.sqrt();
    let phi = 2.0 * std::f32::consts::PI * v;
    (r * phi.cos(), r * phi.sin())
}

impl Tracer<'_> {
    /// Radiance (cd/m²) arriving along `ray`, and the material seen ([`MISS`] for none).
    pub(crate) fn radiance(&self, ray: &Ray) -> (V3, u32) {
        self.radiance_at_depth(ray, 0)
    }

    /// Fraction of the light `light` seen from `origin` (1 lit, 0 shadowed): one ray to a
    /// point light, [`SOFT_SHADOW_RAYS`] to the disk of a sized light (its own size, else
    /// the render's soft-shadow radius), as seen from the point.
    fn visibility(
        &self,
        origin: V3,
        light: &PreparedLight,
        to_light: V3,
        distance: f32,
        eps: f32,
    ) -> f32 {
        let scene = self.scene;
        let r = if light.radius > 0.0 {
            light.radius
        } else {
            self.soft_shadow_radius
        };
        let soft = r > 0.0 && distance.is_finite();
        if !soft {
            let shadow = Ray {
                origin,
                dir: to_light,
                t_min: 0.0,
                t_max: if distance.is_finite() {
                    distance - 2.0 * eps
                } else {
                    f32::INFINITY
                },
            };
            return if shadow.t_max > 0.0 && scene.bvh.occluded(&shadow) {
                0.0
            } else {
                1.0
            };
        }
        let (t, b) = basis(to_light);
        let seed = point_seed(origin, light.position.x.to_bits());
        let mut seen = 0u32;
        for k in 0..SOFT_SHADOW_RAYS {
            // The first rays, one per quarter of the disk, agree away from a penumbra: then
            // they stand for all (most points are wholly lit or wholly shadowed).
            if k == SOFT_SHADOW_PROBE && (seen == 0 || seen == SOFT_SHADOW_PROBE) {
                return seen as f32 / SOFT_SHADOW_PROBE as f32;
            }
            let (dx, dy) = disk_point(
                k,
                SOFT_SHADOW_RAYS,
                hash(seed ^ k.wrapping_mul(0x9e37_79b9)),
            );
            let target = light.position + t * (dx * r) + b * (dy * r);
            let d = target - origin;
            let len = d.length();
            if len <= 2.0 * eps {
                seen += 1;
                continue;
            }
            let shadow = Ray {
                origin,
                dir: d * (1.0 / len),
                t_min: 0.0,
                t_max: len - 2.0 * eps,
            };
            if !scene.bvh.occluded(&shadow) {
                seen += 1;
            }
        }
        seen as f32 / SOFT_SHADOW_RAYS as f32
    }

    /// Direct light (cd/m²) leaving `at` towards the viewer: the ambient term and every
    /// light, each with its shadow rays.
    fn direct(&self, at: &SurfacePoint) -> V3 {
        let surf = &at.surf;
        let mut out = surf.diffuse_colour().mul_elem(self.ambient);
        for light in &self.lights {
            let Some(inc) = light.incident(at.p) else {
                continue;
            };
            if at.ng.dot(inc.to_light) <= 0.0 {
                continue;
            }
            let f = brdf_cos(at.ns, at.v, inc.to_light, surf);
            if f.max_elem() <= 0.0 {
                continue;
            }
            let seen = if self.shadows {
                self.visibility(at.origin, light, inc.to_light, inc.distance, at.eps)
            } else {
                1.0
            };
            if seen <= 0.0 {
                continue;
            }
            out += f.mul_elem(inc.irradiance) * seen;
        }
        out
    }

    /// Direct light from each of `points` (the background where a point is `None`), in
    /// order: what [`render_pixels`] makes with one centre sample and no bounces, without
    /// tracing the camera rays again.
    pub(crate) fn light_points(
        &self,
        points: &[Option<SurfacePoint>],
        width: u32,
    ) -> Vec<[f32; 3]> {
        let mut pixels = vec![[0.0f32; 3]; points.len()];
        pixels
            .par_chunks_mut(width.max(1) as usize)
            .zip(points.par_chunks(width.max(1) as usize))
            .for_each(|(row, at)| {
                for (px, a) in row.iter_mut().zip(at) {
                    *px = match a {
                        Some(a) => self.direct(a).to_array(),
                        None => self.background.to_array(),
                    };
                }
            });
        pixels
    }

    fn radiance_at_depth(&self, ray: &Ray, depth: u32) -> (V3, u32) {
        let Some(at) = surface_point(self.scene, ray) else {
            return (self.background, MISS);
        };
        let mut out = self.direct(&at);
        let (p, ns, ng, origin, surf) = (at.p, at.ns, at.ng, at.origin, &at.surf);
        if depth < self.bounces {
            // Diffuse indirect light: cosine-weighted rays around the shading normal; the
            // Lambert estimator is then the diffuse colour times the mean radiance.
            let diffuse = surf.diffuse_colour();
            if diffuse.max_elem() > 0.0 {
                let n = if depth == 0 { INDIRECT_RAYS } else { 1 };
                let (t, b) = basis(ns);
                let seed = point_seed(p, depth.wrapping_add(0x51ed_270b));
                let mut sum = V3::ZERO;
                for k in 0..n {
                    let (dx, dy) = disk_point(k, n, hash(seed ^ k.wrapping_mul(0x85eb_ca6b)));
                    let dz = (1.0 - dx * dx - dy * dy).max(0.0).sqrt();
                    let dir = (t * dx + b * dy + ns * dz).normalized();
                    if dir.dot(ng) <= 0.0 {
                        continue;
                    }
                    let bounce = Ray {
                        origin,
                        dir,
                        t_min: 0.0,
                        t_max: f32::INFINITY,
                    };
                    sum += self.radiance_at_depth(&bounce, depth + 1).0;
                }
                out += diffuse.mul_elem(sum * (1.0 / n as f32));
            }
        }
        (out, at.material)
    }
}

/// Where a ray first meets the scene, with what shading it needs: the point, the view
/// direction, the geometric and shading normals (on the ray's side), the surface's material
/// values, and the shadow rays' origin and offset.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfacePoint {
    p: V3,
    v: V3,
    ng: V3,
    ns: V3,
    surf: SurfaceSample,
    origin: V3,
    eps: f32,
    material: u32,
}

impl SurfacePoint {
    /// The point (world, metres).
    pub(crate) fn position(&self) -> [f32; 3] {
        self.p.to_array()
    }
}

/// The surface `ray` meets first in `scene`, `None` where it meets nothing.
fn surface_point(scene: &RenderScene, ray: &Ray) -> Option<SurfacePoint> {
    let hit = scene.bvh.intersect(ray)?;
    let shading = &scene.shading;
    let geometric = shading.geometric(hit.prim);
    let p = ray.origin + ray.dir * hit.t;
    let v = -ray.dir;
    let w = 1.0 - hit.u - hit.v;
    let front = geometric.dot(v) >= 0.0;
    let ng = if front { geometric } else { -geometric };
    let idx = scene.bvh.vertices(hit.prim);
    let normals = shading.normals(hit.prim, idx);
    let mut ns = (normals[0] * w + normals[1] * hit.u + normals[2] * hit.v).normalized();
    if !front {
        ns = -ns;
    }
    if ns == V3::ZERO {
        ns = ng;
    }
    let material = shading.material(hit.prim);
    let mat = &scene.materials[material as usize];
    let mut base = V3::from_array(mat.base_colour);
    if let Some(t) = mat.base_colour_texture.and_then(|t| scene.textures.get(t)) {
        let uvs = shading.uvs(idx);
        let uv = |k: usize| uvs[k];
        let su = uv(0)[0] * w + uv(1)[0] * hit.u + uv(2)[0] * hit.v;
        let sv = uv(0)[1] * w + uv(1)[1] * hit.u + uv(2)[1] * hit.v;
        base = base.mul_elem(t.sample(su, sv));
    }
    let surf = SurfaceSample {
        base,
        metallic: mat.metallic,
        roughness: mat.roughness,
        specular: mat.specular,
    };
    let eps = SHADOW_OFFSET * (1.0 + p.max_abs());
    Some(SurfacePoint {
        p,
        v,
        ng,
        ns,
        surf,
        origin: p + ng * eps,
        eps,
        material,
    })
}

/// The surface each pixel centre of `camera`'s view meets first, in row order (`None`
/// where it meets nothing): the camera rays of a one-sample render, kept to be lit again
/// by other lights ([`Tracer::light_points`]).
pub(crate) fn surface_points(
    scene: &RenderScene,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Vec<Option<SurfacePoint>> {
    let gen = RayGen::new(camera, width, height);
    let mut out = vec![None; width as usize * height as usize];
    out.par_chunks_mut(width.max(1) as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, p) in row.iter_mut().enumerate() {
                *p = surface_point(scene, &gen.ray(x as f32 + 0.5, y as f32 + 0.5));
            }
        });
    out
}

/// The material key of a ray that hits nothing.
pub(crate) const MISS: u32 = u32::MAX;

/// Adaptive antialiasing refines a pixel whose centre samples and its two neighbours'
/// along a line have a second difference above this fraction of the largest, in any
/// channel.
pub const ADAPTIVE_CONTRAST: f32 = 0.04;

/// Render every pixel of `camera`'s view into a row-major buffer.
///
/// With `samples = n > 1` and `adaptive` off, every pixel averages n stratified samples.
/// With `adaptive` on (the default), a first pass traces each pixel's centre; a pixel
/// whose 3 × 3 neighbourhood sees another material (or nothing) or has a second
/// difference above [`ADAPTIVE_CONTRAST`] then averages n stratified samples, and the
/// others keep their centre sample (the midpoint rule: exact for a linear gradient).
/// The world point each pixel's centre ray meets first (`None` where it meets nothing), in
/// row order: what a pixel shows, for masks of objects by their bounds.
pub(crate) fn hit_points(
    scene: &RenderScene,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Vec<Option<[f32; 3]>> {
    let gen = RayGen::new(camera, width, height);
    let mut out = vec![None; width as usize * height as usize];
    out.par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, p) in row.iter_mut().enumerate() {
                let ray = gen.ray(x as f32 + 0.5, y as f32 + 0.5);
                *p = scene
                    .bvh
                    .intersect(&ray)
                    .map(|h| (ray.origin + ray.dir * h.t).to_array());
            }
        });
    out
}

pub(crate) fn render_pixels(
    tracer: &Tracer,
    camera: &Camera,
    options: &RenderOptions,
) -> Vec<[f32; 3]> {
    let (w, h) = (options.width, options.height);
    let gen = RayGen::new(camera, w, h);
    let pattern = Pattern::new(options.samples, options.seed);
    let inv = 1.0 / options.samples as f32;
    let full = |x: u32, y: u32, offsets: &mut Vec<(f32, f32)>| {
        pattern.offsets(x, y, offsets);
        let mut sum = V3::ZERO;
        for &(ox, oy) in offsets.iter() {
            sum += tracer.radiance(&gen.ray(x as f32 + ox, y as f32 + oy)).0;
        }
        (sum * inv).to_array()
    };
    if options.samples == 1 || !options.adaptive {
        let mut pixels = vec![[0.0f32; 3]; w as usize * h as usize];
        pixels.par_chunks_mut(w as usize).enumerate().for_each_init(
            Vec::new,
            |offsets, (y, row)| {
                for (x, px) in row.iter_mut().enumerate() {
                    *px = full(x as u32, y as u32, offsets);
                }
            },
        );
        return pixels;
    }
    // Pass 1: pixel centres.
    let mut centre = vec![([0.0f32; 3], MISS); w as usize * h as usize];
    centre
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, c) in row.iter_mut().enumerate() {
                let (l, key) = tracer.radiance(&gen.ray(x as f32 + 0.5, y as f32 + 0.5));
                *c = (l.to_array(), key);
            }
        });
    // Pass 2: refine where the neighbourhood shows a discontinuity: another material (or
    // none), or a second difference |a + b − 2c| across the pixel, along a row, a column or
    // a diagonal, above ADAPTIVE_CONTRAST of the largest of the three (a smooth gradient
    // has none; the centre sample is then the pixel's mean to second order).
    let at = |x: i64, y: i64| {
        let xc = x.clamp(0, i64::from(w) - 1) as usize;
        let yc = y.clamp(0, i64::from(h) - 1) as usize;
        &centre[yc * w as usize + xc]
    };
    let centre_ref = &centre;
    let mut pixels = vec![[0.0f32; 3]; w as usize * h as usize];
    pixels
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each_init(Vec::new, |offsets, (y, row)| {
            let y = y as u32;
            for (x, px) in row.iter_mut().enumerate() {
                let x = x as u32;
                let me = &centre_ref[(y * w + x) as usize];
                let (xi, yi) = (i64::from(x), i64::from(y));
                let mut edge = false;
                for (dx, dy) in [(1, 0), (0, 1), (1, 1), (1, -1)] {
                    let (a, b) = (at(xi - dx, yi - dy), at(xi + dx, yi + dy));
                    if a.1 != me.1 || b.1 != me.1 {
                        edge = true;
                        break;
                    }
                    if (0..3).any(|c| {
                        let (p, q, m) = (a.0[c], b.0[c], me.0[c]);
                        (p + q - 2.0 * m).abs() > ADAPTIVE_CONTRAST * p.max(q).max(m)
                    }) {
                        edge = true;
                        break;
                    }
                }
                *px = if edge { full(x, y, offsets) } else { me.0 };
            }
        });
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_points_cover_every_stratum_and_each_run_every_ring_and_sector() {
        let side = 4u32;
        let mut cells = std::collections::HashSet::new();
        for k in 0..16 {
            let (x, y) = disk_point(k, 16, hash(k));
            let r2 = x * x + y * y;
            assert!(r2 <= 1.0 + 1e-6);
            let ring = ((r2 * side as f32) as u32).min(side - 1);
            let phi = y.atan2(x).rem_euclid(2.0 * std::f32::consts::PI);
            let sector = ((phi / (2.0 * std::f32::consts::PI) * side as f32) as u32).min(side - 1);
            assert!(cells.insert((ring, sector)), "stratum visited twice at {k}");
        }
        assert_eq!(cells.len(), 16);
        // The first four: four rings and four sectors.
        let first: Vec<(f32, f32)> = (0..4).map(|k| disk_point(k, 16, hash(k))).collect();
        let rings: std::collections::HashSet<u32> = first
            .iter()
            .map(|(x, y)| ((x * x + y * y) * 4.0) as u32)
            .collect();
        assert_eq!(rings.len(), 4);
    }

    fn check_strata(n: u32) {
        let p = Pattern::new(n, 7);
        let mut out = Vec::new();
        for (x, y) in [(0, 0), (5, 9), (123, 77)] {
            p.offsets(x, y, &mut out);
            assert_eq!(out.len(), n as usize);
            assert!(out
                .iter()
                .all(|&(a, b)| (0.0..1.0).contains(&a) && (0.0..1.0).contains(&b)));
            let k = (n as f32).sqrt().round() as u32;
            if k * k == n {
                // One sample in each cell of the k × k grid.
                let mut cells: Vec<u32> = out
                    .iter()
                    .map(|&(a, b)| (a * k as f32) as u32 + k * (b * k as f32) as u32)
                    .collect();
                cells.sort_unstable();
                assert_eq!(cells, (0..n).collect::<Vec<_>>());
            } else {
                // One sample in each column stratum and each row stratum.
                for axis in 0..2 {
                    let mut s: Vec<u32> = out
                        .iter()
                        .map(|&(a, b)| ((if axis == 0 { a } else { b }) * n as f32) as u32)
                        .collect();
                    s.sort_unstable();
                    assert_eq!(s, (0..n).collect::<Vec<_>>(), "n = {n} axis {axis}");
                }
            }
        }
    }

    #[test]
    fn samples_are_stratified() {
        for n in [2, 3, 4, 5, 6, 8, 9, 12, 16] {
            check_strata(n);
        }
        let mut out = Vec::new();
        Pattern::new(1, 0).offsets(3, 4, &mut out);
        assert_eq!(out, vec![(0.5, 0.5)]);
    }
}
