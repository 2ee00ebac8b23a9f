//! Images with known answers: the sphere renderer (the one of the suite; the still, CLI and
//! clip tests shade it their own way), a textured "realistic" scene, hand-built PNG and JPEG
//! bytes.

use image::RgbImage;

use super::Rng;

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

/// The sphere renderer: a unit sphere seen orthographically, centred, its radius `fill / 2`
/// of the shorter side, lit by a distant light from `light` (camera frame: x right, y up,
/// z towards the viewer). Each pixel is the mean of `samples x samples` regular subsamples of
/// `shade`, which gets the clamped cosine `max(n . l, 0)` on the sphere and `None` off it.
/// Returns the pixels row by row, top first.
pub fn render_sphere<F>(
    w: u32,
    h: u32,
    light: [f64; 3],
    fill: f64,
    samples: u32,
    shade: F,
) -> Vec<[f64; 3]>
where
    F: Fn(Option<f64>) -> [f64; 3],
{
    let r = fill * w.min(h) as f64 / 2.0;
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let (n, count) = (samples as f64, (samples * samples) as f64);
    let mut out = Vec::with_capacity(w as usize * h as usize);
    for py in 0..h {
        for px in 0..w {
            let mut acc = [0.0f64; 3];
            for sy in 0..samples {
                for sx in 0..samples {
                    let x = (px as f64 + (sx as f64 + 0.5) / n - cx) / r;
                    let y = -(py as f64 + (sy as f64 + 0.5) / n - cy) / r;
                    let rr = x * x + y * y;
                    let cosine = (rr <= 1.0).then(|| {
                        let z = (1.0 - rr).sqrt();
                        (x * light[0] + y * light[1] + z * light[2]).max(0.0)
                    });
                    let v = shade(cosine);
                    for k in 0..3 {
                        acc[k] += v[k] / count;
                    }
                }
            }
            out.push(acc);
        }
    }
    out
}

/// [`render_sphere`] with `shade` giving display values (0-255), one subsample per pixel:
/// the pixels rounded and clamped to bytes, RGB interleaved.
pub fn sphere_display<F>(w: u32, h: u32, light: [f64; 3], fill: f64, shade: F) -> Vec<u8>
where
    F: Fn(Option<f64>) -> [f64; 3],
{
    render_sphere(w, h, light, fill, 1, shade)
        .into_iter()
        .flatten()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// A Lambertian sphere filling `fill` of the shorter side, lit by a distant light `l`, with
/// a little ambient, on a black background; linear light, sRGB-encoded, supersampled 3x3.
pub fn sphere(w: u32, h: u32, l: [f64; 3], albedo: [f64; 3], ambient: f64, fill: f64) -> RgbImage {
    let lin = render_sphere(w, h, l, fill, 3, |cosine| match cosine {
        Some(ndl) => albedo.map(|a| a * (ndl + ambient)),
        None => [0.0; 3],
    });
    let bytes = lin.into_iter().flatten().map(encode8).collect();
    RgbImage::from_raw(w, h, bytes).expect("buffer size")
}

fn hash3(x: i64, y: i64, z: i64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth 2-D value noise in [0, 1), resolution independent (coordinates in scene units).
pub fn value_noise(x: f64, y: f64, seed: i64) -> f64 {
    let (fx, fy) = (x.floor(), y.floor());
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let (ix, iy) = (fx as i64, fy as i64);
    let a = hash3(ix, iy, seed);
    let b = hash3(ix + 1, iy, seed);
    let c = hash3(ix, iy + 1, seed);
    let d = hash3(ix + 1, iy + 1, seed);
    (a * (1.0 - sx) + b * sx) * (1.0 - sy) + (c * (1.0 - sx) + d * sx) * sy
}

fn fbm(x: f64, y: f64, seed: i64) -> f64 {
    let (mut a, mut f, mut acc) = (0.5, 1.0, 0.0);
    for o in 0..4 {
        acc += a * value_noise(x * f, y * f, seed + o);
        a *= 0.5;
        f *= 2.0;
    }
    acc
}

/// A real-looking reference: a textured, slightly glossy sphere before a textured backdrop
/// with a floor, a warm key from image azimuth `theta` at `phi` off the view axis, a dim cool
/// fill from the opposite side, and per-pixel sensor grain. The content is defined in scene
/// units (the image height is 1), so every resolution shows the same picture.
pub fn realistic(w: u32, h: u32, theta: f64, phi: f64, seed: u64) -> RgbImage {
    use rayon::prelude::*;
    let key = light_dir(theta, phi);
    let fill = light_dir(theta + 180.0, 40.0);
    let hf = h as f64;
    let aspect = w as f64 / hf;
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    buf.par_chunks_mut(w as usize * 3)
        .enumerate()
        .for_each(|(py, row)| {
            let mut rng = Rng(seed ^ (py as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            for px in 0..w as usize {
                // Scene coordinates: x in [-aspect/2, aspect/2], y in [-1/2, 1/2], y up.
                let x = (px as f64 + 0.5) / hf - aspect / 2.0;
                let y = 0.5 - (py as f64 + 0.5) / hf;
                let (cx, cy, r) = (0.05, 0.02, 0.33);
                let (dx, dy) = ((x - cx) / r, (y - cy) / r);
                let rr = dx * dx + dy * dy;
                let lin = if rr < 1.0 {
                    let nz = (1.0 - rr).sqrt();
                    let n = [dx, dy, nz];
                    let tex = 0.85 + 0.3 * fbm(x * 12.0, y * 12.0, 1);
                    let albedo = [0.72 * tex, 0.52 * tex, 0.40 * tex];
                    let kd = (n[0] * key[0] + n[1] * key[1] + n[2] * key[2]).max(0.0);
                    let fd = (n[0] * fill[0] + n[1] * fill[1] + n[2] * fill[2]).max(0.0);
                    let hv = [key[0], key[1], key[2] + 1.0];
                    let hl = (hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2]).sqrt();
                    let nh = ((n[0] * hv[0] + n[1] * hv[1] + n[2] * hv[2]) / hl).max(0.0);
                    let spec = if kd > 0.0 { 0.25 * nh.powf(30.0) } else { 0.0 };
                    [
                        albedo[0] * (0.9 * kd * 1.0 + 0.15 * fd * 0.6 + 0.02) + spec,
                        albedo[1] * (0.9 * kd * 0.85 + 0.15 * fd * 0.75 + 0.02) + spec * 0.9,
                        albedo[2] * (0.9 * kd * 0.7 + 0.15 * fd * 1.0 + 0.02) + spec * 0.8,
                    ]
                } else if y < -0.3 {
                    let tex = 0.8 + 0.4 * fbm(x * 3.0, y * 40.0, 2);
                    let g = 0.06 + 0.04 * (x * key[0]).max(-0.5);
                    [
                        0.30 * tex * g * 3.0,
                        0.20 * tex * g * 3.0,
                        0.12 * tex * g * 3.0,
                    ]
                } else {
                    let tex = 0.85 + 0.3 * fbm(x * 4.0, y * 4.0, 3);
                    let g = 0.03 + 0.02 * (x * key[0] + y * key[1] + 0.5).clamp(0.0, 1.5);
                    [0.9 * tex * g, 0.95 * tex * g, 1.1 * tex * g]
                };
                for k in 0..3 {
                    let grain = (rng.unit() - 0.5) * 4.0 / 255.0;
                    let e = encode8(lin[k]) as f64 / 255.0 + grain;
                    row[px * 3 + k] = (e.clamp(0.0, 1.0) * 255.0).round() as u8;
                }
            }
        });
    RgbImage::from_raw(w, h, buf).expect("buffer size")
}

/// CRC-32 (IEEE), for hand-built PNG chunks.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG claiming `w x h` RGB8 pixels: signature, IHDR, a tiny IDAT (far too short for the
/// claimed size), IEND.
pub fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    let mut chunk = |kind: &[u8], body: &[u8]| {
        out.extend_from_slice(&(body.len() as u32).to_be_bytes());
        let mut c = kind.to_vec();
        c.extend_from_slice(body);
        out.extend_from_slice(&c);
        out.extend_from_slice(&crc32(&c).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9C, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    out
}

/// Inserts an EXIF APP1 segment with the given orientation (1-8) after a JPEG's SOI marker.
pub fn jpeg_with_orientation(jpeg: &[u8], orientation: u16) -> Vec<u8> {
    let mut tiff = b"MM\0\x2a\0\0\0\x08".to_vec();
    tiff.extend_from_slice(&1u16.to_be_bytes()); // one IFD entry
    tiff.extend_from_slice(&0x0112u16.to_be_bytes()); // Orientation
    tiff.extend_from_slice(&3u16.to_be_bytes()); // SHORT
    tiff.extend_from_slice(&1u32.to_be_bytes());
    tiff.extend_from_slice(&orientation.to_be_bytes());
    tiff.extend_from_slice(&[0, 0]);
    tiff.extend_from_slice(&0u32.to_be_bytes()); // no next IFD
    let mut payload = b"Exif\0\0".to_vec();
    payload.extend_from_slice(&tiff);
    let mut out = jpeg[..2].to_vec();
    out.extend_from_slice(&[0xFF, 0xE1]);
    out.extend_from_slice(&((payload.len() + 2) as u16).to_be_bytes());
    out.extend_from_slice(&payload);
    out.extend_from_slice(&jpeg[2..]);
    out
}

/// Encodes an image as JPEG of the given quality.
pub fn jpeg_bytes(img: &RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .encode_image(img)
        .expect("JPEG encoding");
    out
}
