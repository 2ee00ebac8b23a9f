//! Shading: the glTF 2.0 metallic-roughness BRDF (the core specification's Appendix B),
//! a Lambert diffuse lobe plus a GGX microfacet specular lobe.
//!
//! With base colour `c`, metallic `m`, roughness `r`, `α = r²`, unit normal `N`, view `V`,
//! light `L` and half vector `H`:
//!
//! * `D = α² / (π ((N·H)² (α² − 1) + 1)²)` (Trowbridge–Reitz / GGX);
//! * `Vis = 1 / ((N·L + √(α² + (1 − α²)(N·L)²)) (N·V + √(α² + (1 − α²)(N·V)²)))`
//!   (Smith's separable masking-shadowing divided by `4 N·L N·V`);
//! * `F(f₀) = f₀ + (1 − f₀)(1 − V·H)⁵` (Schlick);
//! * dielectric: `(1 − s F(0.04)) c/π + s F(0.04) D Vis`, with `s` the specular weight
//!   (1 for glTF materials; as in `KHR_materials_specular`'s `specularFactor`; 0 gives a
//!   pure Lambert surface);
//! * metal: `F(c) D Vis`;
//! * `f = (1 − m) dielectric + m metal`.
//!
//! Roughness is clamped to [`MIN_ROUGHNESS`] so a point light's highlight on a smooth
//! surface stays finite.

use super::math::V3;

/// The smallest roughness shaded (a perfect mirror would reflect a point light into a
/// single point of infinite radiance).
pub const MIN_ROUGHNESS: f32 = 0.03;

/// Material values at a surface point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfaceSample {
    /// Linear base colour.
    pub(crate) base: V3,
    pub(crate) metallic: f32,
    pub(crate) roughness: f32,
    /// Dielectric specular weight (1: glTF's default; 0: Lambert only).
    pub(crate) specular: f32,
}

impl SurfaceSample {
    /// The diffuse colour (`c (1 − m)`), for the ambient term.
    pub(crate) fn diffuse_colour(&self) -> V3 {
        self.base * (1.0 - self.metallic)
    }
}

/// `f(L, V) · (N·L)`: outgoing radiance per unit irradiance at normal incidence.
/// `n`, `v`, `l` are unit vectors with `n` on the side of `v`; zero when the light is
/// behind the surface.
#[inline]
pub(crate) fn brdf_cos(n: V3, v: V3, l: V3, s: &SurfaceSample) -> V3 {
    let nl = n.dot(l);
    if nl <= 0.0 {
        return V3::ZERO;
    }
    let nv = n.dot(v).max(1e-4);
    let h = (v + l).normalized();
    let nh = n.dot(h).max(0.0);
    let vh = v.dot(h).clamp(0.0, 1.0);
    let r = s.roughness.clamp(MIN_ROUGHNESS, 1.0);
    let a2 = (r * r) * (r * r);
    let denom = nh * nh * (a2 - 1.0) + 1.0;
    let d = a2 / (std::f32::consts::PI * denom * denom);
    let vis = 1.0
        / ((nl + (a2 + (1.0 - a2) * nl * nl).sqrt()) * (nv + (a2 + (1.0 - a2) * nv * nv).sqrt()));
    let spec = d * vis;
    let fw = (1.0 - vh).powi(5);
    let f_dielectric = s.specular * (0.04 + 0.96 * fw);
    let diffuse = s.base * ((1.0 - f_dielectric) * std::f32::consts::FRAC_1_PI);
    let dielectric = diffuse + V3::splat(f_dielectric * spec);
    let f_metal = s.base + (V3::ONE - s.base) * fw;
    let metal = f_metal * spec;
    (dielectric * (1.0 - s.metallic) + metal * s.metallic) * nl
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    fn surf(base: f32, metallic: f32, roughness: f32, specular: f32) -> SurfaceSample {
        SurfaceSample {
            base: V3::splat(base),
            metallic,
            roughness,
            specular,
        }
    }

    #[test]
    fn lambert_is_albedo_over_pi_times_cosine() {
        let n = V3::new(0.0, 1.0, 0.0);
        let v = V3::new(0.3, 0.8, 0.1).normalized();
        let s = surf(0.8, 0.0, 1.0, 0.0);
        let theta = 1.0f32;
        let l = V3::new(theta.sin(), theta.cos(), 0.0);
        let f = brdf_cos(n, v, l, &s);
        assert!((f.x - 0.8 / PI * theta.cos()).abs() < 1e-6);
        // Behind the surface: nothing.
        assert_eq!(brdf_cos(n, v, V3::new(0.0, -1.0, 0.0), &s), V3::ZERO);
    }

    #[test]
    fn rough_dielectric_at_normal_incidence_by_hand() {
        // N = V = L: V·H = 1 so F = 0.04; α = 1: D = 1/π, Vis = 1/((1+1)(1+1)) = 1/4.
        let n = V3::new(0.0, 0.0, 1.0);
        let s = surf(0.5, 0.0, 1.0, 1.0);
        let f = brdf_cos(n, n, n, &s);
        let expect = 0.96 * 0.5 / PI + 0.04 / PI * 0.25;
        assert!((f.x - expect).abs() < 1e-6, "{} vs {expect}", f.x);
        // A rough metal there: F = c, so c · D · Vis.
        let m = surf(0.9, 1.0, 1.0, 1.0);
        let f = brdf_cos(n, n, n, &m);
        assert!((f.x - 0.9 / PI * 0.25).abs() < 1e-6);
    }

    #[test]
    fn smoother_surfaces_have_a_sharper_highlight() {
        let n = V3::new(0.0, 1.0, 0.0);
        let v = V3::new(0.5, 1.0, 0.0).normalized();
        let mirror = V3::new(-0.5, 1.0, 0.0).normalized();
        let off = V3::new(0.2, 1.0, 0.6).normalized();
        let rough = surf(0.2, 0.0, 0.8, 1.0);
        let smooth = surf(0.2, 0.0, 0.2, 1.0);
        let peak_s = brdf_cos(n, v, mirror, &smooth).x;
        let peak_r = brdf_cos(n, v, mirror, &rough).x;
        assert!(peak_s > 5.0 * peak_r);
        assert!(brdf_cos(n, v, off, &smooth).x < peak_s * 0.1);
        // Reciprocity: f(L, V) N·L / N·L = f(V, L).
        let a = brdf_cos(n, v, off, &smooth).x / n.dot(off);
        let b = brdf_cos(n, off, v, &smooth).x / n.dot(v);
        assert!((a - b).abs() < 1e-5 * a.max(1.0));
    }
}
