//! Stage 11: the light's colour as an illuminant, not as an average of albedos.
//!
//! The paper's average colour (stage 7) describes what is in the frame: a blue poster makes
//! daylight blue, green grass makes a stadium's light green. Colour constancy asks instead
//! what light would make the scene's reflectances look as they do. This stage uses
//! **grey-edge** (van de Weijer, Gevers & Gijsenij 2007, "Edge-based colour constancy"):
//! the Minkowski p-norm of the image's colour derivatives is achromatic, so their norm per
//! channel is the illuminant's colour. A large uniform coloured surface (the poster, a
//! painted wall) has derivatives only at its edges and weighs little, where it dominates a
//! grey-world mean. Derivatives are taken on the linear working image blurred with
//! [`EDGE_SIGMA`], with p = [`MINKOWSKI_P`] (the paper's best general setting, e¹,⁶,σ); pixels
//! near clipping are left out, since a clipped channel has no true derivative.
//!
//! The estimate is reported as a linear sRGB colour with its largest channel 1, and as a
//! correlated colour temperature and Duv tint ([`crate::common::kelvin`]). Its confidence falls as
//! grey-edge and shades-of-grey (Finlayson & Trezzi 2004, the same p on the values) disagree:
//! both are right on a grey-world scene, and they part where the scene's colours are
//! unbalanced.

use super::blur;
use crate::common::kelvin;

/// The Minkowski norm's p for the derivatives (and for shades-of-grey).
pub const MINKOWSKI_P: f64 = 6.0;
/// Gaussian sigma, working pixels, before the derivatives.
pub const EDGE_SIGMA: f64 = 1.0;
/// A pixel with a channel at or above this (linear) is left out as clipped.
pub const CLIP_LEVEL: f32 = 0.98;
/// The disagreement between the two estimators, degrees, at which the confidence is 1/e.
pub const DISAGREEMENT_SCALE_DEG: f64 = 6.0;

/// The estimated illuminant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Illuminant {
    /// Linear sRGB, largest channel 1.
    pub rgb: [f64; 3],
    /// Correlated colour temperature.
    pub kelvin: f64,
    /// Duv: + green, − magenta.
    pub tint: f64,
    /// [0, 1].
    pub confidence: f64,
}

impl Illuminant {
    /// The neutral answer (D65 white, no confidence) for an image with nothing to read.
    pub fn neutral() -> Illuminant {
        let (kelvin, tint) = kelvin::rgb_to_cct([1.0; 3]).unwrap_or((6504.0, 0.0032));
        Illuminant {
            rgb: [1.0; 3],
            kelvin,
            tint,
            confidence: 0.0,
        }
    }
}

/// Normalise so that the largest channel is 1; `None` for black or non-finite.
fn unit_max(c: [f64; 3]) -> Option<[f64; 3]> {
    let m = c.iter().cloned().fold(0.0, f64::max);
    (m.is_finite() && m > 1e-12).then(|| c.map(|v| v / m))
}

/// Grey-edge on an interleaved linear RGB image (`w` x `h`, 3 samples a pixel), with
/// `usable` marking the pixels that may contribute (opaque); `None` where no pixel does.
pub fn grey_edge(rgb: &[f32], w: usize, h: usize, usable: Option<&[bool]>) -> Option<[f64; 3]> {
    if w < 3 || h < 3 || rgb.len() < w * h * 3 {
        return None;
    }
    let blurred = blur::gaussian_blur(rgb, w, h, 3, EDGE_SIGMA);
    let ok = |i: usize| {
        usable.is_none_or(|u| u[i])
            && rgb[3 * i] < CLIP_LEVEL
            && rgb[3 * i + 1] < CLIP_LEVEL
            && rgb[3 * i + 2] < CLIP_LEVEL
    };
    let p = MINKOWSKI_P;
    let mut sum = [0.0f64; 3];
    let mut n = 0usize;
    for r in 1..h - 1 {
        for c in 1..w - 1 {
            let i = r * w + c;
            if !(ok(i) && ok(i - 1) && ok(i + 1) && ok(i - w) && ok(i + w)) {
                continue;
            }
            for (ch, s) in sum.iter_mut().enumerate() {
                let dx = (blurred[3 * (i + 1) + ch] - blurred[3 * (i - 1) + ch]) as f64 / 2.0;
                let dy = (blurred[3 * (i + w) + ch] - blurred[3 * (i - w) + ch]) as f64 / 2.0;
                *s += half_power(dx * dx + dy * dy);
            }
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    unit_max(sum.map(|s| (s / n as f64).powf(1.0 / p)))
}

/// `x^p` for p = [`MINKOWSKI_P`], by multiplication (`powf` per pixel and channel was a
/// tenth of a fit's time).
fn power(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2 * x2
}

/// `q^(p/2)` of a squared gradient `q`, for p = [`MINKOWSKI_P`].
fn half_power(q: f64) -> f64 {
    q * q * q
}

// `power` and `half_power` multiply out p = 6.
const _: () = assert!(MINKOWSKI_P == 6.0);

/// Shades-of-grey: the Minkowski p-mean of each channel over the usable, unclipped pixels.
pub fn shades_of_grey(rgb: &[f32], usable: Option<&[bool]>) -> Option<[f64; 3]> {
    let p = MINKOWSKI_P;
    let mut sum = [0.0f64; 3];
    let mut n = 0usize;
    for (i, px) in rgb.chunks_exact(3).enumerate() {
        if usable.is_some_and(|u| !u[i]) || px.iter().any(|&v| v >= CLIP_LEVEL) {
            continue;
        }
        for ch in 0..3 {
            sum[ch] += power(px[ch].max(0.0) as f64);
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    unit_max(sum.map(|s| (s / n as f64).powf(1.0 / p)))
}

/// The illuminant of a linear working image.
pub fn estimate(rgb: &[f32], w: usize, h: usize, usable: Option<&[bool]>) -> Illuminant {
    let Some(edge) = grey_edge(rgb, w, h, usable) else {
        return Illuminant::neutral();
    };
    let sog = shades_of_grey(rgb, usable).unwrap_or(edge);
    let disagreement = kelvin::recovery_angle(edge, sog);
    let (kelvin, tint) = kelvin::rgb_to_cct(edge).unwrap_or((6504.0, 0.0));
    Illuminant {
        rgb: edge,
        kelvin,
        tint,
        confidence: (-disagreement / DISAGREEMENT_SCALE_DEG).exp(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey-and-coloured checker scene of reflectances under light `l`.
    fn scene(l: [f32; 3], poster: bool) -> Vec<f32> {
        let (w, h) = (64, 48);
        let mut v = Vec::with_capacity(w * h * 3);
        for r in 0..h {
            for c in 0..w {
                let refl: [f32; 3] = if poster && c > 20 && c < 60 && r > 5 && r < 40 {
                    [0.05, 0.1, 0.6]
                } else {
                    // Neutral checks with a tint that averages out: the grey world holds.
                    let g = 0.2 + 0.5 * (((r / 6) + (c / 6)) % 2) as f32;
                    let t = 0.04 * (((r / 3) + 2 * (c / 3)) % 3) as f32 - 0.04;
                    [g + t, g, g - t]
                };
                for ch in 0..3 {
                    v.push(refl[ch] * l[ch]);
                }
            }
        }
        v
    }

    #[test]
    fn a_warm_light_reads_warm_and_a_poster_does_not_turn_it_blue() {
        let warm = kelvin::cct_to_rgb(3000.0, 0.0).map(|c| c as f32 * 0.9);
        let plain = estimate(&scene(warm, false), 64, 48, None);
        let truth = warm.map(f64::from);
        assert!(kelvin::recovery_angle(plain.rgb, truth) < 2.0, "{plain:?}");
        assert!((plain.kelvin - 3000.0).abs() < 250.0, "{plain:?}");
        let with_poster = estimate(&scene(warm, true), 64, 48, None);
        let e = kelvin::recovery_angle(with_poster.rgb, truth);
        // The grey-world mean of the same image, for comparison: pulled far to blue.
        let img = scene(warm, true);
        let mut mean = [0.0f64; 3];
        for px in img.chunks_exact(3) {
            for ch in 0..3 {
                mean[ch] += px[ch] as f64;
            }
        }
        let gw = kelvin::recovery_angle(mean, truth);
        assert!(e < 2.5 && gw > 2.0 * e, "grey-edge {e}, grey-world {gw}");
    }

    #[test]
    fn scaling_the_light_changes_nothing_and_black_is_neutral() {
        let l = [0.8f32, 0.7, 0.5];
        let a = estimate(&scene(l, true), 64, 48, None);
        let b = estimate(&scene(l.map(|c| c * 0.25), true), 64, 48, None);
        assert!(kelvin::recovery_angle(a.rgb, b.rgb) < 1e-3);
        let black = estimate(&vec![0.0; 64 * 48 * 3], 64, 48, None);
        assert_eq!(black.confidence, 0.0);
    }
}
