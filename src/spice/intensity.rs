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
//! - **Bounced light** (Eq. 7): the face of every plane and support that faces the
//!   character's surface point is a Lambertian reflector. It is cut into sub-patches; each
//!   receives direct light `E_q` (Eq. 1, with the face's normal), reflects the bounce FIS's
//!   percentage `p` of it, and that spreads again by inverse square to the character:
//!   `p E_q dA cos(q) cos(c) / (pi d^2)` (the differential form factor), summed. An infinite
//!   wall facing the surface therefore gives exactly `p E_q`, a floor under a vertical face
//!   half of that. One bounce, no occlusion, other characters do not reflect.

use crate::common::geometry::Vec3;
use crate::scene::{Body, LightKind, ObjectKind, Scene, SceneLight, Surface};

use super::{Inference, SpiceError};

/// Distances below this (metres) are clamped, so a light sitting on a surface stays finite.
pub(crate) const MIN_DISTANCE: f64 = 0.05;

/// The surface of a body that faces a viewer: where the ray from the body's centre towards
/// `viewer` leaves its (oriented) box, with the normal pointing at the viewer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FacingSurface {
    pub point: Vec3,
    pub normal: Vec3,
}

/// The surface of `body` facing `viewer` (the active camera, for SPICE).
pub(crate) fn facing_surface(body: &Body, viewer: Vec3) -> FacingSurface {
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
pub(crate) fn direct(light: &SceneLight, point: Vec3, normal: Vec3) -> f64 {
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
pub(crate) fn direct_total(lights: &[SceneLight], point: Vec3, normal: Vec3) -> f64 {
    lights.iter().map(|l| direct(l, point, normal)).sum()
}

/// The face of `body` that faces `to`: (face centre, outward normal, the two edge vectors
/// spanning the face from corner to corner). `None` when `to` is inside the body.
pub(crate) fn facing_face(body: &Body, to: Vec3) -> Option<(Vec3, Vec3, Vec3, Vec3)> {
    let local = body.rotation.conjugate().rotate(to - body.position);
    let h = body.dimension * 0.5;
    let h = Vec3::new(h.x.abs(), h.y.abs(), h.z.abs());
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
    // (unit outward normal, its half-extent, the two spanning edges); planes may be flat.
    let (n, depth, u, v) = match axis {
        0 => (
            Vec3::X * local.x.signum(),
            h.x,
            Vec3::Y * h.y,
            Vec3::Z * h.z,
        ),
        1 => (
            Vec3::Y * local.y.signum(),
            h.y,
            Vec3::X * h.x,
            Vec3::Z * h.z,
        ),
        _ => (
            Vec3::Z * local.z.signum(),
            h.z,
            Vec3::X * h.x,
            Vec3::Y * h.y,
        ),
    };
    let r = body.rotation;
    Some((
        body.position + r.rotate(n * depth),
        r.rotate(n),
        r.rotate(u * 2.0),
        r.rotate(v * 2.0),
    ))
}

/// Most sub-patches along one edge of a reflector face.
pub(crate) const MAX_SUBDIVISION: usize = 64;

/// Bounce percentage (0-100) of a surface from FIS 1.
pub(crate) fn bounce_percentage(
    bounce: &dyn Inference,
    surface: &Surface,
) -> Result<f64, SpiceError> {
    let out = bounce.infer(&[surface.colour, surface.gloss, surface.smoothness])?;
    let p = out.first().copied().ok_or_else(|| SpiceError::Fis {
        system: "bounce".into(),
        message: "the system has no output".into(),
    })?;
    if !p.is_finite() {
        return Err(SpiceError::Fis {
            system: "bounce".into(),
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
pub(crate) fn surface_light(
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
        let Some(face) = facing_face(body, surface.point) else {
            continue;
        };
        let p = bounce_percentage(
            bounce,
            body.surface.as_ref().unwrap_or(&scene.default_surface),
        )? / 100.0;
        bounced += p * reflected(&scene.lights, face, surface);
    }
    Ok(SurfaceLight { direct, bounced })
}

/// Light reflected by one face (reflectance 1) onto `surface`: the face is cut into
/// sub-patches no larger than half their distance to the surface (at most
/// [`MAX_SUBDIVISION`] per edge); each reflects the direct light it receives as a Lambertian
/// patch, `E_q dA cos(q) cos(c) / (pi d^2)` (the differential form factor).
fn reflected(lights: &[SceneLight], face: (Vec3, Vec3, Vec3, Vec3), surface: FacingSurface) -> f64 {
    let (centre, normal, eu, ev) = face;
    let (lu, lv) = (eu.length(), ev.length());
    let corner = centre - eu * 0.5 - ev * 0.5;
    // Nearest distance from the surface to the face's plane bounds the sub-patch size.
    let near = (surface.point - centre).dot(normal).abs().max(MIN_DISTANCE);
    let cell = (0.5 * near).max(1e-3);
    let split = |len: f64| ((len / cell).ceil() as usize).clamp(1, MAX_SUBDIVISION);
    let (nu, nv) = (split(lu), split(lv));
    let area = lu * lv / (nu * nv) as f64;
    let mut sum = 0.0;
    for i in 0..nu {
        for j in 0..nv {
            let q =
                corner + eu * ((i as f64 + 0.5) / nu as f64) + ev * ((j as f64 + 0.5) / nv as f64);
            let offset = surface.point - q;
            let d = offset.length().max(MIN_DISTANCE);
            let w = offset / d;
            let cos_q = normal.dot(w);
            let cos_c = -surface.normal.dot(w);
            if cos_q <= 0.0 || cos_c <= 0.0 {
                continue;
            }
            let e_q = direct_total(lights, q, normal);
            sum += e_q * area * cos_q * cos_c / (std::f64::consts::PI * d * d);
        }
    }
    sum
}

/// Scale on which the decision FIS reads "current intensity": a surface intensity of
/// [`CURRENT_INTENSITY_FULL_SCALE`] (the top of the needed-intensity scale) maps to 100.
pub(crate) const CURRENT_INTENSITY_FULL_SCALE: f64 = 20.0;

/// FIS 2's current intensity (0-100) from a surface intensity: `100 E / 20`, clamped.
pub(crate) fn current_intensity(surface_intensity: f64) -> f64 {
    if !surface_intensity.is_finite() {
        return 0.0;
    }
    (100.0 * surface_intensity / CURRENT_INTENSITY_FULL_SCALE).clamp(0.0, 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::Quat;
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

    fn sun_scene(plane: Body, character: &Body, towards: Vec3, intensity: f64) -> Scene {
        let mut sun = point_light(Vec3::ZERO, intensity);
        sun.kind = LightKind::Directional;
        sun.rotation = Quat::look_rotation(-towards, Vec3::Y + Vec3::X * 0.1);
        Scene {
            name: "t".into(),
            bodies: vec![plane, character.clone()],
            cameras: vec![],
            lights: vec![sun],
            storyboard: Default::default(),
            default_surface: Surface {
                colour: 128.0,
                gloss: 50.0,
                smoothness: 50.0,
            },
        }
    }

    /// Form factor from a differential area to a parallel rectangle of half-sizes (a, b) at
    /// distance h, centred on its normal (four corner rectangles of the classic formula).
    fn parallel_form_factor(a: f64, b: f64, h: f64) -> f64 {
        let (x, y) = (a / h, b / h);
        let corner = (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
            + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan())
            / (2.0 * PI);
        4.0 * corner
    }

    #[test]
    fn wall_bounce_matches_the_parallel_form_factor() {
        // An 8 x 6 m wall whose face is 1 m from the character's surface, lit uniformly by a
        // directional light along +x; the character faces the wall (the camera is behind it).
        let wall = body(
            ObjectKind::Plane,
            Vec3::new(-1.15, 0.0, 0.0),
            Vec3::new(0.1, 6.0, 8.0),
        );
        let character = body(ObjectKind::Character, Vec3::ZERO, Vec3::new(0.2, 0.2, 0.2));
        let scene = sun_scene(wall, &character, Vec3::X, 3.0);
        let fixed = |_: &[f64]| vec![40.0];
        let s = surface_light(&scene, &character, Vec3::new(-5.0, 0.0, 0.0), &fixed).unwrap();
        assert_eq!(s.direct, 0.0, "the sun is behind the camera-facing surface");
        let e_wall = 3.0 * (-scene.lights[0].rotation.forward()).dot(Vec3::X);
        let want = 0.4 * e_wall * parallel_form_factor(3.0, 4.0, 1.0);
        assert!(
            (s.bounced - want).abs() < 0.01 * want,
            "{} vs {want}",
            s.bounced
        );
    }

    #[test]
    fn flat_planes_reflect_like_thick_ones() {
        let character = body(ObjectKind::Character, Vec3::ZERO, Vec3::new(0.2, 0.2, 0.2));
        let fixed = |_: &[f64]| vec![40.0];
        let thick = body(
            ObjectKind::Plane,
            Vec3::new(-1.15, 0.0, 0.0),
            Vec3::new(0.1, 6.0, 8.0),
        );
        let flat = body(
            ObjectKind::Plane,
            Vec3::new(-1.1, 0.0, 0.0),
            Vec3::new(0.0, 6.0, 8.0),
        );
        let camera = Vec3::new(-5.0, 0.0, 0.0);
        let a = surface_light(
            &sun_scene(thick, &character, Vec3::X, 3.0),
            &character,
            camera,
            &fixed,
        );
        let b = surface_light(
            &sun_scene(flat, &character, Vec3::X, 3.0),
            &character,
            camera,
            &fixed,
        );
        let (a, b) = (a.unwrap().bounced, b.unwrap().bounced);
        assert!(a > 0.0 && (a - b).abs() < 1e-3 * a, "{a} {b}");
    }

    #[test]
    fn floor_bounce_on_vertical_face_matches_its_form_factor() {
        // A 16 x 16 m floor 1 m below a vertical face 0.1 m in front of its middle. Its form
        // factor is 0.4289 (a 1500 x 1500 midpoint integration done outside this code); the
        // infinite-floor limit is 1/2.
        let floor = body(
            ObjectKind::Plane,
            Vec3::new(0.0, -1.05, 0.0),
            Vec3::new(16.0, 0.1, 16.0),
        );
        let character = body(ObjectKind::Character, Vec3::ZERO, Vec3::new(0.2, 0.2, 0.2));
        let scene = sun_scene(floor, &character, Vec3::Y, 2.0);
        let fixed = |_: &[f64]| vec![50.0];
        let s = surface_light(&scene, &character, Vec3::new(0.0, 0.0, 5.0), &fixed).unwrap();
        let e_floor = 2.0 * (-scene.lights[0].rotation.forward()).dot(Vec3::Y);
        let form_factor = s.bounced / (0.5 * e_floor);
        assert!((form_factor - 0.4289).abs() < 0.005, "{form_factor}");
        // Facing away from the floor (camera straight above): nothing.
        let up = surface_light(&scene, &character, Vec3::new(0.0, 5.0, 0.0), &fixed).unwrap();
        assert_eq!(up.bounced, 0.0);
    }

    #[test]
    fn current_intensity_mapping() {
        assert_eq!(current_intensity(0.0), 0.0);
        assert!((current_intensity(5.0) - 25.0).abs() < 1e-12);
        assert_eq!(current_intensity(40.0), 100.0);
        assert_eq!(current_intensity(f64::NAN), 0.0);
    }
}
