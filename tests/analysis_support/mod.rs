//! Image generators shared by the analyser's integration tests.
#![allow(dead_code)]

use image::{Rgb, RgbImage};

/// sRGB encoding of linear light (clamped), 8-bit.
pub fn encode8(l: f64) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let e = if l > 0.003_130_8 {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    } else {
        12.92 * l
    };
    (e * 255.0).round() as u8
}

/// Light direction in the camera frame (x right, y up, z towards the viewer) for an image-plane
/// azimuth `theta` (degrees, counter-clockwise from the right) and an angle `phi` (degrees)
/// between the light and the view axis.
pub fn light_dir(theta: f64, phi: f64) -> [f64; 3] {
    let (t, p) = (theta.to_radians(), phi.to_radians());
    [p.sin() * t.cos(), p.sin() * t.sin(), p.cos()]
}

/// A Lambertian sphere (orthographic view) filling `fill` of the shorter side, lit by a
/// distant light `l`, with a little ambient, on a black background. Supersampled 3x3.
pub fn sphere(w: u32, h: u32, l: [f64; 3], albedo: [f64; 3], ambient: f64, fill: f64) -> RgbImage {
    let r = fill * w.min(h) as f64 / 2.0;
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    RgbImage::from_fn(w, h, |px, py| {
        let mut acc = [0.0f64; 3];
        for sy in 0..3 {
            for sx in 0..3 {
                let x = (px as f64 + (sx as f64 + 0.5) / 3.0 - cx) / r;
                let y = -(py as f64 + (sy as f64 + 0.5) / 3.0 - cy) / r;
                let rr = x * x + y * y;
                if rr < 1.0 {
                    let z = (1.0 - rr).sqrt();
                    let ndl = (x * l[0] + y * l[1] + z * l[2]).max(0.0);
                    for k in 0..3 {
                        acc[k] += albedo[k] * (ndl + ambient) / 9.0;
                    }
                }
            }
        }
        Rgb([encode8(acc[0]), encode8(acc[1]), encode8(acc[2])])
    })
}

/// Small deterministic PRNG (xorshift64*), for reproducible noise.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Signed angular difference a - b in degrees, in (-180, 180].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}
