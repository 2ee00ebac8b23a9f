//! `KHR_lights_punctual` lights, evaluated as the extension's specification says.
//!
//! * **Point** (intensity in candela): irradiance at normal incidence
//!   `E = colour · intensity · window(d)`, with `window(d) = 1/d²` when the light has no
//!   `range`, and the specification's recommended smooth window
//!   `max(min(1 − (d/range)⁴, 1), 0) / d²` when it has one.
//! * **Spot** (candela): the point light times the specification's angular attenuation,
//!   linear in the cosine between `cos(outer)` and `cos(inner)`, clamped to [0, 1], then
//!   squared:
//!   `scale = 1 / max(0.001, cos(inner) − cos(outer))`, `offset = −cos(outer) · scale`,
//!   `a = clamp(cos θ · scale + offset, 0, 1)²`, θ the angle between the spot's axis and
//!   the direction from the light to the point.
//! * **Directional** (lux): `E = colour · intensity`, from the constant direction the
//!   light travels.
//!
//! A light shines down its node's local −Z; node scale does not change it.

use super::math::V3;
use crate::rig::{gltf, Rig};
use crate::scene::LightKind as SceneLightKind;

/// The type of a punctual light and, for spots, its cone angles (radians from the axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Parallel light from a constant direction; intensity in lux.
    Directional,
    /// Light from a point in all directions; intensity in candela.
    Point,
    /// Light from a point within a cone about its axis; intensity in candela.
    Spot {
        /// Where the falloff begins, radians from the axis (full intensity inside it).
        inner_cone_angle: f32,
        /// Where the light ends, radians from the axis (greater than the inner angle, at
        /// most π/2).
        outer_cone_angle: f32,
    },
}

/// A light of the render scene, in world space.
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    /// The light's name (the rig light's, as the rig XML and glTF name it).
    pub name: String,
    /// Directional, point, or spot with its cone angles.
    pub kind: LightKind,
    /// Linear RGB (glTF `color`).
    pub colour: [f32; 3],
    /// Candela for point and spot lights, lux for directional ones.
    pub intensity: f32,
    /// Metres; `None` = no range window (plain inverse square).
    pub range: Option<f32>,
    /// World position, metres (unused by directional lights).
    pub position: [f32; 3],
    /// Unit world direction the light shines along (its node's −Z).
    pub direction: [f32; 3],
    /// The emitter's diameter, metres (its node's `extras.areaSize`): shadows are traced
    /// to a disk this wide. 0: a point, whose shadows are hard unless the render asks for
    /// soft ones ([`crate::render::RenderOptions::soft_shadow_radius`]).
    pub size: f32,
}

/// The specification's range window: `max(min(1 − (d/range)⁴, 1), 0) / d²`, or `1/d²`
/// without a range.
pub fn distance_attenuation(distance: f32, range: Option<f32>) -> f32 {
    let inv_sq = 1.0 / (distance * distance);
    match range {
        None => inv_sq,
        Some(r) => {
            let q = (distance / r).powi(4);
            (1.0 - q).clamp(0.0, 1.0) * inv_sq
        }
    }
}

/// The specification's spot attenuation for `cos_theta`, the cosine of the angle between
/// the spot's axis and the direction from the light to the point.
pub fn spot_attenuation(cos_theta: f32, inner_cone_angle: f32, outer_cone_angle: f32) -> f32 {
    let (scale, offset) = spot_scale_offset(inner_cone_angle, outer_cone_angle);
    let a = (cos_theta * scale + offset).clamp(0.0, 1.0);
    a * a
}

fn spot_scale_offset(inner: f32, outer: f32) -> (f32, f32) {
    let scale = 1.0 / (inner.cos() - outer.cos()).max(0.001);
    (scale, -outer.cos() * scale)
}

/// A light prepared for shading: world vectors and the spot constants.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PreparedLight {
    /// Colour × intensity.
    pub(crate) power: V3,
    pub(crate) position: V3,
    pub(crate) direction: V3,
    pub(crate) range: Option<f32>,
    /// (scale, offset, cos outer) for spots.
    pub(crate) spot: Option<(f32, f32, f32)>,
    pub(crate) directional: bool,
    /// Radius of the emitter's disk, metres (half its [`Light::size`]; 0 a point).
    pub(crate) radius: f32,
}

/// Light arriving at a point from one light.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Incident {
    /// Unit vector from the point towards the light.
    pub(crate) to_light: V3,
    /// Distance to the light (∞ for directional lights).
    pub(crate) distance: f32,
    /// Irradiance on a surface facing the light (lux per channel, before N·L).
    pub(crate) irradiance: V3,
}

impl PreparedLight {
    pub(crate) fn new(l: &Light) -> Self {
        let c = V3::from_array(l.colour);
        let spot = match l.kind {
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let (s, o) = spot_scale_offset(inner_cone_angle, outer_cone_angle);
                Some((s, o, outer_cone_angle.cos()))
            }
            _ => None,
        };
        PreparedLight {
            power: c * l.intensity,
            position: V3::from_array(l.position),
            direction: V3::from_array(l.direction).normalized(),
            range: l.range,
            spot,
            directional: l.kind == LightKind::Directional,
            radius: if l.size.is_finite() {
                0.5 * l.size.max(0.0)
            } else {
                0.0
            },
        }
    }

    /// What reaches `p` from this light, ignoring occlusion; `None` when nothing does
    /// (outside the cone or the range, or at the light itself).
    #[inline]
    pub(crate) fn incident(&self, p: V3) -> Option<Incident> {
        if self.directional {
            return Some(Incident {
                to_light: -self.direction,
                distance: f32::INFINITY,
                irradiance: self.power,
            });
        }
        let d = self.position - p;
        let dist = d.length();
        if dist <= 0.0 || !dist.is_finite() {
            return None;
        }
        if self.range.is_some_and(|r| dist >= r) {
            return None;
        }
        let to_light = d * (1.0 / dist);
        let mut att = distance_attenuation(dist, self.range);
        if let Some((scale, offset, cos_outer)) = self.spot {
            let cos_theta = self.direction.dot(-to_light);
            if cos_theta <= cos_outer {
                return None;
            }
            let a = (cos_theta * scale + offset).clamp(0.0, 1.0);
            att *= a * a;
        }
        if att <= 0.0 {
            return None;
        }
        Some(Incident {
            to_light,
            distance: dist,
            irradiance: self.power * att,
        })
    }
}

/// The scene's lights with the rig's lights (matched by name) set to `rig`'s state: the
/// light glTF of the rig writer would give (position, aim at the target, candela, colour,
/// cones; no range). Lights of the scene that are not in the rig are kept; rig lights the
/// scene lacks are added.
pub fn lights_for(base: &[Light], rig: &Rig) -> Vec<Light> {
    let mut lights = base.to_vec();
    for l in &rig.lights {
        let position = l.position;
        let d = l.target - position;
        let direction = if d.length() > 1e-9 {
            d.normalized()
        } else {
            l.rotation.forward()
        };
        let kind = match l.kind {
            SceneLightKind::Directional => LightKind::Directional,
            SceneLightKind::Point => LightKind::Point,
            SceneLightKind::Spot => {
                let (inner, outer) = gltf::cone(l.spot_angle);
                LightKind::Spot {
                    inner_cone_angle: inner as f32,
                    outer_cone_angle: outer as f32,
                }
            }
        };
        let light = Light {
            name: l.name.clone(),
            kind,
            colour: l.colour.map(|c| c as f32),
            intensity: gltf::rig_light_intensity(l) as f32,
            range: None,
            position: position.to_array().map(|c| c as f32),
            direction: direction.to_array().map(|c| c as f32),
            size: l.size as f32,
        };
        match lights.iter_mut().find(|x| x.name == l.name) {
            Some(slot) => *slot = light,
            None => lights.push(light),
        }
    }
    lights
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_window_follows_the_specification() {
        // No range: plain inverse square.
        assert_eq!(distance_attenuation(2.0, None), 0.25);
        // With a range: (1 − (d/r)⁴) / d², clamped; zero at and beyond the range.
        let d: f32 = 1.5;
        let r: f32 = 3.0;
        let expect = (1.0 - (d / r).powi(4)) / (d * d);
        assert!((distance_attenuation(d, Some(r)) - expect).abs() < 1e-7);
        assert!((distance_attenuation(1.5, Some(3.0)) - 0.9375 / 2.25).abs() < 1e-7);
        assert_eq!(distance_attenuation(3.0, Some(3.0)), 0.0);
        assert_eq!(distance_attenuation(4.0, Some(3.0)), 0.0);
        // Far inside the range it approaches 1/d².
        let near = distance_attenuation(0.1, Some(100.0));
        assert!((near * 0.01 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn spot_falloff_between_the_cones_is_the_specifications() {
        let inner = 0.3f32;
        let outer = 0.5f32;
        for k in 0..=10 {
            let theta = inner + (outer - inner) * k as f32 / 10.0;
            let cd = theta.cos();
            // The specification's sample code, written out.
            let scale = 1.0 / (inner.cos() - outer.cos()).max(0.001);
            let offset = -outer.cos() * scale;
            let a = (cd * scale + offset).clamp(0.0, 1.0);
            let expect = a * a;
            let got = spot_attenuation(cd, inner, outer);
            assert!(
                (got - expect).abs() < 1e-6,
                "θ = {theta}: {got} vs {expect}"
            );
            // And in closed form: ((cos θ − cos outer) / (cos inner − cos outer))².
            let closed = ((cd - outer.cos()) / (inner.cos() - outer.cos())).powi(2);
            assert!(
                (got - closed).abs() < 2e-4,
                "θ = {theta}: {got} vs {closed}"
            );
        }
        assert_eq!(spot_attenuation(1.0, inner, outer), 1.0);
        assert_eq!(spot_attenuation(0.6f32.cos(), inner, outer), 0.0);
        // Halfway in cos: a quarter.
        let mid = 0.5 * (inner.cos() + outer.cos());
        assert!((spot_attenuation(mid, inner, outer) - 0.25).abs() < 1e-4);
    }

    fn spot(inner: f32, outer: f32) -> PreparedLight {
        PreparedLight::new(&Light {
            name: "s".into(),
            kind: LightKind::Spot {
                inner_cone_angle: inner,
                outer_cone_angle: outer,
            },
            colour: [1.0, 0.5, 0.25],
            intensity: 100.0,
            range: None,
            position: [0.0, 2.0, 0.0],
            direction: [0.0, -1.0, 0.0],
            size: 0.0,
        })
    }

    #[test]
    fn incident_light_of_a_spot_at_an_angle() {
        let l = spot(0.2, 0.6);
        // On the axis, 2 m below: 100 cd / 4 m² = 25 lux, times the colour.
        let i = l.incident(V3::new(0.0, 0.0, 0.0)).expect("lit");
        assert!((i.irradiance.x - 25.0).abs() < 1e-4);
        assert!((i.irradiance.y - 12.5).abs() < 1e-4);
        assert!((i.to_light.y - 1.0).abs() < 1e-6);
        // At 0.4 rad off the axis, on the floor: distance 2 / cos(0.4).
        let theta = 0.4f32;
        let p = V3::new(2.0 * theta.tan(), 0.0, 0.0);
        let d = 2.0 / theta.cos();
        let i = l.incident(p).expect("lit");
        let expect = 100.0 / (d * d) * spot_attenuation(theta.cos(), 0.2, 0.6);
        assert!((i.irradiance.x - expect).abs() < 1e-3 * expect);
        // Outside the outer cone: nothing.
        assert!(l.incident(V3::new(2.0 * 0.7f32.tan(), 0.0, 0.0)).is_none());
        // A point light with a range: nothing at or beyond it.
        let mut pl = l;
        pl.spot = None;
        pl.range = Some(1.5);
        assert!(pl.incident(V3::ZERO).is_none());
    }

    #[test]
    fn directional_light_is_constant() {
        let l = PreparedLight::new(&Light {
            name: "sun".into(),
            kind: LightKind::Directional,
            colour: [1.0, 1.0, 1.0],
            intensity: 500.0,
            range: Some(1.0), // ignored
            position: [0.0; 3],
            direction: [0.0, 0.0, -1.0],
            size: 0.0,
        });
        let i = l.incident(V3::new(100.0, -3.0, 7.0)).expect("lit");
        assert_eq!(i.irradiance, V3::splat(500.0));
        assert_eq!(i.to_light, V3::new(0.0, 0.0, 1.0));
        assert!(i.distance.is_infinite());
    }
}
