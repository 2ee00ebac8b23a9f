//! Renders the bundled reference still `fixtures/stills/default-still.jpg`.
//!
//! A small deterministic ray caster: a head-like ellipsoid on shoulders (a bust) standing on a
//! wooden floor before a cloth backdrop; a warm key light from the upper left (with shadows and
//! a light Blinn-Phong highlight), a dim cool fill from the right, a little ambient, procedural
//! texture and film grain. Output: 512x384 baseline JPEG, quality 88, sRGB.
//!
//! `cargo run --features generators --bin make-default-still [-- OUTPUT]`

use std::path::PathBuf;

type V = [f64; 3];

fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(a: V, s: f64) -> V {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn had(a: V, b: V) -> V {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V) -> V {
    let l = dot(a, a).sqrt();
    mul(a, 1.0 / l)
}

/// Deterministic hash noise in [0, 1).
fn hash(x: i64, y: i64, z: i64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1).
fn value_noise(p: V) -> f64 {
    let f = [p[0].floor(), p[1].floor(), p[2].floor()];
    let t = [p[0] - f[0], p[1] - f[1], p[2] - f[2]];
    let s = t.map(|v| v * v * (3.0 - 2.0 * v));
    let mut acc = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { s[0] } else { 1.0 - s[0] })
                    * (if dy == 1 { s[1] } else { 1.0 - s[1] })
                    * (if dz == 1 { s[2] } else { 1.0 - s[2] });
                acc += w * hash(f[0] as i64 + dx, f[1] as i64 + dy, f[2] as i64 + dz);
            }
        }
    }
    acc
}

fn fbm(p: V) -> f64 {
    let mut a = 0.5;
    let mut q = p;
    let mut acc = 0.0;
    for _ in 0..4 {
        acc += a * value_noise(q);
        q = mul(q, 2.03);
        a *= 0.5;
    }
    acc
}

struct Ellipsoid {
    c: V,
    r: V,
    albedo: V,
    spec: f64,
}

impl Ellipsoid {
    fn hit(&self, o: V, d: V) -> Option<(f64, V)> {
        let oc = sub(o, self.c);
        let os = [oc[0] / self.r[0], oc[1] / self.r[1], oc[2] / self.r[2]];
        let ds = [d[0] / self.r[0], d[1] / self.r[1], d[2] / self.r[2]];
        let a = dot(ds, ds);
        let b = dot(os, ds);
        let c = dot(os, os) - 1.0;
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let t = (-b - disc.sqrt()) / a;
        if t <= 1e-6 {
            return None;
        }
        let p = add(o, mul(d, t));
        let q = sub(p, self.c);
        let n = norm([
            q[0] / (self.r[0] * self.r[0]),
            q[1] / (self.r[1] * self.r[1]),
            q[2] / (self.r[2] * self.r[2]),
        ]);
        Some((t, n))
    }
}

struct Hit {
    p: V,
    n: V,
    albedo: V,
    spec: f64,
}

struct Scene {
    bust: Vec<Ellipsoid>,
}

const FLOOR_Y: f64 = 0.0;
const BACKDROP_Z: f64 = -1.6;

impl Scene {
    fn trace(&self, o: V, d: V) -> Option<(f64, Hit)> {
        let mut best: Option<(f64, Hit)> = None;
        for e in &self.bust {
            if let Some((t, n)) = e.hit(o, d) {
                if best.as_ref().is_none_or(|b| t < b.0) {
                    let p = add(o, mul(d, t));
                    let grain = 0.92 + 0.16 * fbm(mul(p, 9.0));
                    best = Some((
                        t,
                        Hit {
                            p,
                            n,
                            albedo: mul(e.albedo, grain),
                            spec: e.spec,
                        },
                    ));
                }
            }
        }
        if d[1] < -1e-9 {
            let t = (FLOOR_Y - o[1]) / d[1];
            if t > 1e-6 && best.as_ref().is_none_or(|b| t < b.0) {
                let p = add(o, mul(d, t));
                // Wood planks along x with grain.
                let plank = (p[2] * 4.0).floor();
                let tone = 0.85 + 0.2 * hash(plank as i64, 7, 3);
                let g = fbm([p[0] * 1.5 + plank * 3.1, p[2] * 30.0, 0.5]);
                let albedo = mul([0.30, 0.20, 0.12], tone * (0.8 + 0.35 * g));
                best = Some((
                    t,
                    Hit {
                        p,
                        n: [0.0, 1.0, 0.0],
                        albedo,
                        spec: 0.05,
                    },
                ));
            }
        }
        if d[2] < -1e-9 {
            let t = (BACKDROP_Z - o[2]) / d[2];
            if t > 1e-6 && best.as_ref().is_none_or(|b| t < b.0) {
                let p = add(o, mul(d, t));
                if p[1] >= FLOOR_Y {
                    let cloth = 0.85 + 0.3 * fbm([p[0] * 2.0, p[1] * 2.0, 1.7]);
                    best = Some((
                        t,
                        Hit {
                            p,
                            n: [0.0, 0.0, 1.0],
                            albedo: mul([0.11, 0.12, 0.14], cloth),
                            spec: 0.0,
                        },
                    ));
                }
            }
        }
        best
    }

    fn occluded(&self, p: V, to: V) -> bool {
        let d = sub(to, p);
        let dist = dot(d, d).sqrt();
        let d = mul(d, 1.0 / dist);
        let o = add(p, mul(d, 1e-4));
        self.bust
            .iter()
            .any(|e| e.hit(o, d).is_some_and(|(t, _)| t < dist))
    }
}

struct Light {
    pos: V,
    colour: V,
    power: f64,
    shadows: bool,
    /// Soft-shadow radius (jittered light position).
    radius: f64,
}

fn shade(scene: &Scene, lights: &[Light], hit: &Hit, view: V, sample: u64) -> V {
    let mut c = mul(had(hit.albedo, [0.06, 0.065, 0.08]), 1.0);
    for (li, l) in lights.iter().enumerate() {
        let mut lit = 0.0;
        let taps = if l.shadows { 4 } else { 1 };
        for s in 0..taps {
            let j = [
                hash(sample as i64, li as i64, s * 3) - 0.5,
                hash(sample as i64, li as i64, s * 3 + 1) - 0.5,
                hash(sample as i64, li as i64, s * 3 + 2) - 0.5,
            ];
            let lp = add(l.pos, mul(j, 2.0 * l.radius));
            if !l.shadows || !scene.occluded(hit.p, lp) {
                lit += 1.0;
            }
        }
        lit /= taps as f64;
        if lit == 0.0 {
            continue;
        }
        let ld = sub(l.pos, hit.p);
        let dist2 = dot(ld, ld);
        let ldn = mul(ld, 1.0 / dist2.sqrt());
        let ndl = dot(hit.n, ldn).max(0.0);
        let e = l.power / dist2 * lit;
        c = add(c, mul(had(hit.albedo, l.colour), ndl * e));
        if hit.spec > 0.0 && ndl > 0.0 {
            let h = norm(add(ldn, view));
            let s = dot(hit.n, h).max(0.0).powf(40.0) * hit.spec;
            c = add(c, mul(l.colour, s * e));
        }
    }
    c
}

fn encode(l: f64) -> f64 {
    let l = l.clamp(0.0, 1.0);
    if l > 0.003_130_8 {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    } else {
        12.92 * l
    }
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("fixtures/stills/default-still.jpg"));
    let (w, h) = (512u32, 384u32);
    let scene = Scene {
        bust: vec![
            // Head, neck, shoulders.
            Ellipsoid {
                c: [0.0, 1.42, 0.0],
                r: [0.36, 0.45, 0.40],
                albedo: [0.78, 0.60, 0.50],
                spec: 0.25,
            },
            Ellipsoid {
                c: [0.0, 0.95, -0.03],
                r: [0.17, 0.3, 0.17],
                albedo: [0.74, 0.57, 0.48],
                spec: 0.15,
            },
            Ellipsoid {
                c: [0.0, 0.42, -0.05],
                r: [0.78, 0.48, 0.38],
                albedo: [0.26, 0.30, 0.46],
                spec: 0.08,
            },
        ],
    };
    let lights = [
        Light {
            pos: [-2.6, 3.3, 2.2],
            colour: [1.0, 0.80, 0.58],
            power: 9.5,
            shadows: true,
            radius: 0.25,
        },
        Light {
            pos: [3.2, 1.4, 2.6],
            colour: [0.55, 0.68, 1.0],
            power: 1.6,
            shadows: false,
            radius: 0.0,
        },
    ];
    let eye = [0.0, 1.35, 3.6];
    let target = [0.0, 1.05, 0.0];
    let fwd = norm(sub(target, eye));
    let right = norm([-fwd[2], 0.0, fwd[0]]);
    let up = [
        right[1] * fwd[2] - right[2] * fwd[1],
        right[2] * fwd[0] - right[0] * fwd[2],
        right[0] * fwd[1] - right[1] * fwd[0],
    ];
    let fov = 40f64.to_radians();
    let half = (fov / 2.0).tan();
    let aspect = w as f64 / h as f64;
    let mut img = image::RgbImage::new(w, h);
    for py in 0..h {
        for px in 0..w {
            let mut c = [0.0; 3];
            for sy in 0..2 {
                for sx in 0..2 {
                    let u = ((px as f64 + 0.25 + 0.5 * sx as f64) / w as f64 * 2.0 - 1.0)
                        * half
                        * aspect;
                    let v = (1.0 - (py as f64 + 0.25 + 0.5 * sy as f64) / h as f64 * 2.0) * half;
                    let d = norm(add(fwd, add(mul(right, u), mul(up, v))));
                    let sample = ((py as u64 * w as u64 + px as u64) << 2) | (sy * 2 + sx) as u64;
                    let col = match scene.trace(eye, d) {
                        Some((_, hit)) => shade(&scene, &lights, &hit, mul(d, -1.0), sample),
                        None => [0.0; 3],
                    };
                    c = add(c, mul(col, 0.25));
                }
            }
            let grain = (hash(px as i64, py as i64, 99) - 0.5) * 3.0 / 255.0;
            let rgb = c.map(|v| ((encode(v) + grain).clamp(0.0, 1.0) * 255.0).round() as u8);
            img.put_pixel(px, py, image::Rgb(rgb));
        }
    }
    if out.extension().is_some_and(|e| e == "png") {
        img.save(&out).expect("write PNG");
        println!("wrote {}", out.display());
        return;
    }
    let file = std::fs::File::create(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    let mut enc =
        image::codecs::jpeg::JpegEncoder::new_with_quality(std::io::BufWriter::new(file), 88);
    enc.encode_image(&img).expect("encode JPEG");
    println!("wrote {}", out.display());
}
