//! Light arriving on a character's camera-facing surface (SPICE Section 3.2, Eqs. 1 and 7).
//!
//! Units: light intensities are the paper's (Unity) intensity units; the "surface intensity"
//! computed here is in the same units as FIS 2's needed intensity (0-20). Positions are
//! metres in the internal right-handed, +Y-up frame. See `docs/placement.md`, "Light model".
//!
//! - **Direct light** (Eq. 1): a point or spot light of intensity `I` at distance `d` gives
//!   `I cos(i) / (4 pi d^2)`, where `i` is the angle between the surface normal and the
//!   direction to the light (light from behind the surface gives nothing). A point beyond a
//!   light's range receives nothing (Unity's range cut-off); a spot gives nothing outside its
//!   half-angle. A directional light has no falloff: `I cos(i)`.
//! - **Bounced light** (Eq. 7): every plane and support acts as a Lambertian reflector at
//!   its point nearest the character's surface point. The direct light there (Eq. 1, with the
//!   reflector face's normal) is scaled by the bounce FIS's percentage `p` and spread again
//!   by inverse square: `p E_q A cos(q) (1 + cos(c)) / 2 / (pi d^2)`, with the patch area `A`
//!   capped at `pi d^2` so that an infinite wall gives exactly `p E_q` (its form factor).
//!   The `(1 + cos c)/2` factor is the form factor of a large plane seen from a surface tilted
//!   by `c`, so a floor still lights a vertical face by half. One bounce, no occlusion.

use crate::geometry::Vec3;
use crate::scene::{Body, LightKind, ObjectKind, Scene, SceneLight, Surface};

use super::{Inference, SpiceError};

/// Distances below this (metres) are clamped, so a light sitting on a surface stays finite.
pub const MIN_DISTANCE: f64 = 0.05;

/// The surface of a body that faces a viewer: where the ray from the body's centre towards
/// `viewer` leaves its (oriented) box, with the normal pointing at the viewer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FacingSurface {
    pub point: Vec3,
    pub normal: Vec3,
}

/// The surface of `body` facing `viewer` (the active camera, for SPICE).
pub fn facing_surface(body: &Body, viewer: Vec3) -> FacingSurface {
    let dir = (viewer - body.position).normalized();
    if dir == Vec3::ZERO {
        return FacingSurface {
            point: body.position,
            normal: Vec3::Z,
        };
    }
    let local = body.rotation.conjugate().rotate(dir);
    let half = body.dimension * 0.5;
    let mut t = f64::INFINITY;
    for (d, h) in [(local.x, half.x), (local.y, half.y), (local.z, half.z)] {
        if d.abs() > 1e-12 {
            t = t.min(h.abs() / d.abs());
        }
    }
    if !t.is_finite() {
        t = 0.0;
    }
    FacingSurface {
        point: body.position + dir * t,
        normal: dir,
    }
}

/// Direct light (Eq. 1) from one light at a surface point with unit normal `normal`.
pub fn direct(light: &SceneLight, point: Vec3, normal: Vec3) -> f64 {
    match light.kind {
        LightKind::Directional => {
            let towards_light = -light.rotation.forward();
            light.intensity.max(0.0) * normal.dot(towards_light).max(0.0)
        }
        LightKind::Point | LightKind::Spot => {
            let offset = light.position - point;
            let d = offset.length();
            if let Some(range) = light.range {
                if d > range {
                    return 0.0;
                }
            }
            let to_light = offset.normalized();
            let cos_i = normal.dot(to_light).max(0.0);
            if cos_i == 0.0 {
                return 0.0;
            }
            if light.kind == LightKind::Spot {
                let half = light.spot_angle.unwrap_or(30.0).clamp(0.0, 180.0) * 0.5;
                let axis = light.rotation.forward();
                let off_axis = axis.dot(-to_light).clamp(-1.0, 1.0).acos().to_degrees();
                if off_axis > half {
                    return 0.0;
                }
            }
            let d = d.max(MIN_DISTANCE);
            light.intensity.max(0.0) * cos_i / (4.0 * std::f64::consts::PI * d * d)
        }
    }
}

/// Sum of Eq. 1 over all lights.
pub fn direct_total(lights: &[SceneLight], point: Vec3, normal: Vec3) -> f64 {
    lights.iter().map(|l| direct(l, point, normal)).sum()
}

/// A reflector's patch: the point of `body` nearest `to`, the outward normal of the face it
/// lies on, and that face's area. `None` when `to` is inside the body.
pub fn nearest_patch(body: &Body, to: Vec3) -> Option<(Vec3, Vec3, f64)> {
    let inv = body.rotation.conjugate();
    let local = inv.rotate(to - body.position);
    let h = body.dimension * 0.5;
    let h = Vec3::new(h.x.abs(), h.y.abs(), h.z.abs());
    let clamped = Vec3::new(
        local.x.clamp(-h.x, h.x),
        local.y.clamp(-h.y, h.y),
        local.z.clamp(-h.z, h.z),
    );
    // The face: the axis along which `to` lies farthest outside the box.
    let excess = [
        local.x.abs() - h.x,
        local.y.abs() - h.y,
        local.z.abs() - h.z,
    ];
    let (axis, &e) = excess
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if e <= 0.0 {
        return None;
    }
    let (normal_local, area) = match axis {
        0 => (Vec3::X * local.x.signum(), 4.0 * h.y * h.z),
        1 => (Vec3::Y * local.y.signum(), 4.0 * h.x * h.z),
        _ => (Vec3::Z * local.z.signum(), 4.0 * h.x * h.y),
    };
    let point = body.position + body.rotation.rotate(clamped);
    Some((point, body.rotation.rotate(normal_local), area))
}

/// Bounce percentage (0-100) of a surface from FIS 1.
pub fn bounce_percentage(bounce: &dyn Inference, surface: &Surface) -> Result<f64, SpiceError> {
    let out = bounce.infer(&[surface.colour, surface.gloss, surface.smoothness])?;
    let p = out.first().copied().ok_or_else(|| SpiceError::Fis {
        system: "bounce",
        message: "the system has no output".into(),
    })?;
    if !p.is_finite() {
        return Err(SpiceError::Fis {
            system: "bounce",
            message: format!("output is not finite ({p})"),
        });
    }
    Ok(p.clamp(0.0, 100.0))
}

/// Light on the camera-facing surface of one character: direct, bounced and their sum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceLight {
    pub direct: f64,
    pub bounced: f64,
}

impl SurfaceLight {
    pub fn total(&self) -> f64 {
        self.direct + self.bounced
    }
}

/// Direct (Eq. 1) plus bounced (Eq. 7) light on `target`'s surface facing `viewer`.
pub fn surface_light(
    scene: &Scene,
    target: &Body,
    viewer: Vec3,
    bounce: &dyn Inference,
) -> Result<SurfaceLight, SpiceError> {
    let surface = facing_surface(target, viewer);
    let direct = direct_total(&scene.lights, surface.point, surface.normal);
    let mut bounced = 0.0;
    for body in &scene.bodies {
        if !matches!(body.kind, ObjectKind::Plane | ObjectKind::Support) || body.name == target.name
        {
            continue;
        }
        let Some((q, n_q, face_area)) = nearest_patch(body, surface.point) else {
            continue;
        };
        let e_q = direct_total(&scene.lights, q, n_q);
        if e_q <= 0.0 {
            continue;
        }
        let p = bounce_percentage(
            bounce,
            body.surface.as_ref().unwrap_or(&scene.default_surface),
        )? / 100.0;
        let offset = surface.point - q;
        let d = offset.length().max(MIN_DISTANCE);
        let w = offset.normalized();
        let cos_q = n_q.dot(w).max(0.0);
        let tilt = (1.0 + surface.normal.dot(-w)) * 0.5;
        let area = face_area.min(std::f64::consts::PI * d * d);
        bounced += p * e_q * area * cos_q * tilt / (std::f64::consts::PI * d * d);
    }
    Ok(SurfaceLight { direct, bounced })
}

/// Scale on which the decision FIS reads "current intensity": a surface intensity of
/// [`CURRENT_INTENSITY_FULL_SCALE`] (the top of the needed-intensity scale) maps to 100.
pub const CURRENT_INTENSITY_FULL_SCALE: f64 = 20.0;

/// FIS 2's current intensity (0-100) from a surface intensity: `100 E / 20`, clamped.
pub fn current_intensity(surface_intensity: f64) -> f64 {
    if !surface_intensity.is_finite() {
        return 0.0;
    }
    (100.0 * surface_intensity / CURRENT_INTENSITY_FULL_SCALE).clamp(0.0, 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Quat;
    use std::f64::consts::PI;

    fn point_light(pos: Vec3, intensity: f64) -> SceneLight {
        SceneLight {
            name: "lgt_p".into(),
            kind: LightKind::Point,
            position: pos,
            rotation: Quat::IDENTITY,
            intensity,
            colour: [1.0; 3],
            range: None,
            spot_angle: None,
        }
    }

    fn body(kind: ObjectKind, pos: Vec3, dim: Vec3) -> Body {
        Body {
            name: format!("{kind:?}"),
            kind,
            position: pos,
            rotation: Quat::IDENTITY,
            dimension: dim,
            surface: None,
            emotion: None,
        }
    }

    #[test]
    fn eq1_inverse_square_and_cosine() {
        let l = point_light(Vec3::new(0.0, 0.0, 2.0), 8.0);
        let e = direct(&l, Vec3::ZERO, Vec3::Z);
        assert!((e - 8.0 / (4.0 * PI * 4.0)).abs() < 1e-12);
        // 60 degrees off the normal: half.
        let l2 = point_light(Vec3::new(2.0 * 60f64.to_radians().sin(), 0.0, 1.0), 8.0);
        let e2 = direct(&l2, Vec3::ZERO, Vec3::Z);
        assert!((e2 - 0.5 * 8.0 / (4.0 * PI * 4.0)).abs() < 1e-12, "{e2}");
        // Behind the surface: nothing.
        assert_eq!(direct(&l, Vec3::ZERO, -Vec3::Z), 0.0);
    }

    #[test]
    fn range_and_spot_cone_cut_off() {
        let mut l = point_light(Vec3::new(0.0, 0.0, 2.0), 8.0);
        l.range = Some(1.9);
        assert_eq!(direct(&l, Vec3::ZERO, Vec3::Z), 0.0);
        l.range = Some(2.1);
        assert!(direct(&l, Vec3::ZERO, Vec3::Z) > 0.0);
        // A spot aimed 20 degrees away with a 30-degree cone (15 half) misses; 50 hits.
        l.kind = LightKind::Spot;
        let aim = Vec3::new(20f64.to_radians().sin(), 0.0, -20f64.to_radians().cos());
        l.rotation = Quat::look_rotation(aim, Vec3::Y);
        l.spot_angle = Some(30.0);
        assert_eq!(direct(&l, Vec3::ZERO, Vec3::Z), 0.0);
        l.spot_angle = Some(50.0);
        assert!(direct(&l, Vec3::ZERO, Vec3::Z) > 0.0);
    }

    #[test]
    fn directional_has_no_falloff() {
        let mut l = point_light(Vec3::new(100.0, 100.0, 100.0), 2.0);
        l.kind = LightKind::Directional;
        // Shining straight down -Y onto an upward surface.
        l.rotation = Quat::look_rotation(-Vec3::Y, Vec3::Z);
        assert!((direct(&l, Vec3::ZERO, Vec3::Y) - 2.0).abs() < 1e-9);
        assert!((direct(&l, Vec3::new(50.0, 0.0, -9.0), Vec3::Y) - 2.0).abs() < 1e-9);
        assert_eq!(direct(&l, Vec3::ZERO, -Vec3::Y), 0.0);
    }

    #[test]
    fn facing_surface_of_a_box() {
        let b = body(
            ObjectKind::Character,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.5, 2.0, 0.4),
        );
        let s = facing_surface(&b, Vec3::new(1.0, 1.0, 5.0));
        assert!((s.point - Vec3::new(1.0, 1.0, 0.2)).length() < 1e-12);
        assert!((s.normal - Vec3::Z).length() < 1e-12);
    }

    #[test]
    fn wall_bounce_matches_infinite_plane_form_factor() {
        // A huge wall at x = -1 facing +x, lit by a directional light along +x; the character
        // surface faces the wall (normal -x). Bounce = p * E_wall exactly.
        let wall = body(
            ObjectKind::Plane,
            Vec3::new(-1.05, 0.0, 0.0),
            Vec3::new(0.1, 1000.0, 1000.0),
        );
        let character = body(ObjectKind::Character, Vec3::ZERO, Vec3::new(0.2, 0.2, 0.2));
        let mut sun = point_light(Vec3::ZERO, 3.0);
        sun.kind = LightKind::Directional;
        sun.rotation = Quat::look_rotation(-Vec3::X, Vec3::Y);
        let scene = Scene {
            name: "t".into(),
            bodies: vec![wall, character.clone()],
            cameras: vec![],
            lights: vec![sun],
            storyboard: Default::default(),
            default_surface: Surface {
                colour: 128.0,
                gloss: 50.0,
                smoothness: 50.0,
            },
        };
        let fixed = |_: &[f64]| vec![40.0];
        let s = surface_light(&scene, &character, Vec3::new(-5.0, 0.0, 0.0), &fixed).unwrap();
        assert_eq!(s.direct, 0.0, "the sun is behind the camera-facing surface");
        assert!((s.bounced - 0.4 * 3.0).abs() < 1e-9, "{}", s.bounced);
    }

    #[test]
    fn floor_bounce_on_vertical_face_is_half() {
        let floor = body(
            ObjectKind::Plane,
            Vec3::new(0.0, -1.05, 0.0),
            Vec3::new(1000.0, 0.1, 1000.0),
        );
        let character = body(ObjectKind::Character, Vec3::ZERO, Vec3::new(0.2, 0.2, 0.2));
        let mut sun = point_light(Vec3::ZERO, 2.0);
        sun.kind = LightKind::Directional;
        sun.rotation = Quat::look_rotation(-Vec3::Y, Vec3::Z);
        let scene = Scene {
            name: "t".into(),
            bodies: vec![floor, character.clone()],
            cameras: vec![],
            lights: vec![sun],
            storyboard: Default::default(),
            default_surface: Surface {
                colour: 128.0,
                gloss: 50.0,
                smoothness: 50.0,
            },
        };
        let fixed = |_: &[f64]| vec![50.0];
        let s = surface_light(&scene, &character, Vec3::new(0.0, 0.0, 5.0), &fixed).unwrap();
        assert!((s.bounced - 0.5 * 0.5 * 2.0).abs() < 1e-9, "{}", s.bounced);
    }

    #[test]
    fn current_intensity_mapping() {
        assert_eq!(current_intensity(0.0), 0.0);
        assert!((current_intensity(5.0) - 25.0).abs() < 1e-12);
        assert_eq!(current_intensity(40.0), 100.0);
        assert_eq!(current_intensity(f64::NAN), 0.0);
    }
}
