//! Lights in UsdLux and its units (`docs/usd.md`, "Lights").
//!
//! UsdLux gives a light's emission as a luminance in nits (cd/m²):
//! `L = inputs:intensity × 2^inputs:exposure`, times `inputs:color` and, when
//! `inputs:enableColorTemperature` is on, the blackbody colour of `inputs:colorTemperature`
//! (normalised to luminance 1, so it changes the hue and not the level).
//!
//! * A point or spot light of `I` candela is a `SphereLight` of radius [`SPHERE_RADIUS`],
//!   `treatAsPoint = true`, not normalised: a sphere of uniform luminance `L` seen from
//!   afar has the intensity `L × π r²` in every direction, so `L = I / (π r²)`.
//! * A light with a size (the rig's `size`, an emitter diameter `d` in metres, from
//!   `--light-size` or the fit) is a `DiskLight` of radius `r = d / 2` facing its target
//!   (UsdLux's disk emits along its −Z, as the rig's lights shine), not normalised: a
//!   Lambertian disk of luminance `L` has the intensity `L × π r²` on its axis, so again
//!   `L = I / (π r²)`, and the light on the target is the point light's.
//! * A spot adds `ShapingAPI`: `inputs:shaping:cone:angle` is the cone's half-angle in
//!   degrees (glTF's outer cone, spotAngle / 2), `inputs:shaping:cone:softness` is
//!   1 − [`SPOT_INNER_FRACTION`] (the glTF inner cone is that fraction of the outer). The
//!   cone is a mask: the level on the axis is the point light's.
//! * A directional light of `E` lux is a `DistantLight` with `inputs:normalize = true`, for
//!   which UsdLux makes `inputs:intensity` the illuminance on a surface facing the light,
//!   so `intensity = E`; `inputs:angle` is the sun's 0.53°.
//! * Exposure is 0: the level is all in `inputs:intensity`.
//! * Colour: the rig's linear RGB `c` gives `inputs:colorTemperature = K`, its correlated
//!   colour temperature (clamped to UsdLux's 1,000–10,000 K), and `inputs:color = c / B(K)`,
//!   with `B(K)` the Planckian colour at `K` in linear Rec.709 at luminance 1, so that
//!   `color × B(K) = c` and what is left in `inputs:color` is the tint off the locus.

use super::stage::{f, f32t, quat, strings, v3, v3f, Prim};
use crate::common::kelvin;
use crate::rig::gltf::{rig_light_intensity, SPOT_INNER_FRACTION};
use crate::rig::RigLight;
use crate::scene::LightKind;

/// Radius of the `SphereLight` a point or spot light becomes, metres (a small bulb).
pub const SPHERE_RADIUS: f64 = 0.05;

/// Angular diameter of a `DistantLight`, degrees (the sun's).
pub const DISTANT_ANGLE: f64 = 0.53;

/// UsdLux's colour temperature range, kelvin.
pub const KELVIN_RANGE: (f64, f64) = (1000.0, 10000.0);

/// What a light is in UsdLux units: the prim type, `inputs:intensity` (nits, or lux for a
/// normalised `DistantLight`), the radius of a sphere or disk and, for a spot, the cone's
/// half-angle and softness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LuxLevel {
    /// `SphereLight`, `DiskLight` or `DistantLight`.
    pub prim_type: &'static str,
    /// `inputs:radius`, metres ([`SPHERE_RADIUS`] for a point; 0 for a `DistantLight`).
    pub radius: f64,
    /// `inputs:intensity` at exposure 0.
    pub intensity: f64,
    /// `inputs:shaping:cone:angle` and `inputs:shaping:cone:softness` (spots).
    pub cone: Option<(f64, f64)>,
}

/// The UsdLux level of a light of `kind` whose glTF level is `physical` (candela for point
/// and spot lights, lux for directional ones), with its full cone angle in degrees and its
/// emitter diameter in metres (0: a point).
pub fn lux_level(kind: LightKind, physical: f64, spot_angle: f64, size: f64) -> LuxLevel {
    let disk = size.is_finite() && size > 0.0;
    let radius = if disk { 0.5 * size } else { SPHERE_RADIUS };
    match kind {
        LightKind::Directional => LuxLevel {
            prim_type: "DistantLight",
            radius: 0.0,
            intensity: physical,
            cone: None,
        },
        LightKind::Point | LightKind::Spot => LuxLevel {
            prim_type: if disk { "DiskLight" } else { "SphereLight" },
            radius,
            intensity: physical / (std::f64::consts::PI * radius * radius),
            cone: (kind == LightKind::Spot).then(|| {
                (
                    (spot_angle / 2.0).clamp(0.0, 90.0),
                    1.0 - SPOT_INNER_FRACTION,
                )
            }),
        },
    }
}

/// The blackbody colour at `kelvin` in linear Rec.709, at luminance 1.
pub fn blackbody(kelvin: f64) -> [f64; 3] {
    let rgb = kelvin::cct_to_rgb(kelvin, 0.0);
    let y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    rgb.map(|c| c / y.max(1e-12))
}

/// `inputs:colorTemperature` and `inputs:color` for a linear RGB colour: its correlated
/// colour temperature and the colour over that temperature's blackbody (`None` for black).
pub fn temperature_and_tint(colour: [f64; 3]) -> Option<(f64, [f64; 3])> {
    let (k, _) = kelvin::rgb_to_cct(colour)?;
    let k = k.clamp(KELVIN_RANGE.0, KELVIN_RANGE.1);
    // The rounded temperature is what the file says, and the tint is over its blackbody.
    let k = k.round();
    let b = blackbody(k);
    Some((
        k,
        [0, 1, 2].map(|i| if b[i] > 1e-6 { colour[i] / b[i] } else { 0.0 }),
    ))
}

/// The values of a light that change over a track, as USDA literals.
pub(crate) struct LightState {
    pub(crate) translate: String,
    pub(crate) orient: String,
    pub(crate) intensity: String,
    pub(crate) color: String,
    pub(crate) temperature: Option<String>,
    pub(crate) cone: Option<String>,
    /// `inputs:radius` of a `DiskLight` (a light with a size).
    pub(crate) radius: Option<String>,
}

/// The state of a rig light: where it stands, its aim, level and colour.
pub(crate) fn rig_light_state(l: &RigLight, disk_in_track: bool) -> LightState {
    let mut level = lux_level(l.kind, rig_light_intensity(l), l.spot_angle, l.size);
    if level.prim_type == "SphereLight" && disk_in_track {
        // A key without a size in a track whose light is a disk: a small disk.
        level = lux_level(
            l.kind,
            rig_light_intensity(l),
            l.spot_angle,
            2.0 * SPHERE_RADIUS,
        );
    }
    let q = crate::rig::gltf::aim(l.position, l.target, l.rotation).normalized();
    let (temperature, color) = match temperature_and_tint(l.colour) {
        Some((k, tint)) => (Some(f32t(k)), v3f(tint)),
        None => (None, v3f(l.colour)),
    };
    LightState {
        translate: v3(l.position.to_array()),
        orient: quat(q.w, q.x, q.y, q.z),
        intensity: f32t(level.intensity),
        color,
        temperature,
        cone: level.cone.map(|(a, _)| f32t(a)),
        radius: (level.prim_type == "DiskLight").then(|| f32t(level.radius)),
    }
}

/// A UsdLux light prim named `name` of `kind`, its level in UsdLux units.
pub(crate) fn light_prim(name: &str, level: LuxLevel) -> Prim {
    let mut p = Prim::def(level.prim_type, name);
    if level.cone.is_some() {
        p.meta
            .push(format!("prepend apiSchemas = {}", strings(&["ShapingAPI"])));
    }
    p.set("float", "inputs:intensity", f32t(level.intensity));
    p.set("float", "inputs:exposure", "0");
    match level.prim_type {
        "DistantLight" => {
            p.set("bool", "inputs:normalize", "1");
            p.set("float", "inputs:angle", f32t(DISTANT_ANGLE));
        }
        "DiskLight" => {
            p.set("bool", "inputs:normalize", "0");
            p.set("float", "inputs:radius", f32t(level.radius));
        }
        _ => {
            p.set("bool", "inputs:normalize", "0");
            p.set("float", "inputs:radius", f32t(level.radius));
            p.set("bool", "treatAsPoint", "1");
        }
    }
    if let Some((angle, softness)) = level.cone {
        p.set("float", "inputs:shaping:cone:angle", f32t(angle));
        p.set("float", "inputs:shaping:cone:softness", f32t(softness));
    }
    p
}

/// The prim of a rig light in world space (its parent has no transform): translate and
/// orient, the level, colour temperature and tint, and the rig's own values as
/// `elumination:` custom attributes (role, illuminance at the target in lux, the glTF
/// level).
pub(crate) fn rig_light_prim(l: &RigLight) -> Prim {
    let level = lux_level(l.kind, rig_light_intensity(l), l.spot_angle, l.size);
    let mut p = light_prim(&super::stage::identifier(&l.name, "light"), level);
    let s = rig_light_state(l, false);
    p.set("color3f", "inputs:color", s.color);
    match &s.temperature {
        Some(k) => {
            p.set("bool", "inputs:enableColorTemperature", "1");
            p.set("float", "inputs:colorTemperature", k.clone());
        }
        None => {
            p.set("bool", "inputs:enableColorTemperature", "0");
        }
    }
    p.set("double3", "xformOp:translate", s.translate);
    p.set("quatf", "xformOp:orient", s.orient);
    p.set(
        "uniform token[]",
        "xformOpOrder",
        strings(&["xformOp:translate", "xformOp:orient"]),
    );
    p.set(
        "custom string",
        "elumination:role",
        super::stage::quote(l.role.as_str()),
    );
    p.set(
        "custom string",
        "elumination:name",
        super::stage::quote(&l.name),
    );
    p.set("custom double", "elumination:illuminance", f(l.illuminance));
    p.set(
        "custom double",
        "elumination:physicalIntensity",
        f(rig_light_intensity(l)),
    );
    p.set(
        "custom double3",
        "elumination:target",
        v3(l.target.to_array()),
    );
    p
}

/// The prim of one of the scene's own glTF lights, under its node (local -Z, no
/// transform of its own): its glTF colour as `inputs:color`, no colour temperature.
pub(crate) fn scene_light_prim(
    name: &str,
    kind: LightKind,
    physical: f64,
    colour: [f64; 3],
    outer_cone: Option<f64>,
    inner_cone: Option<f64>,
) -> Prim {
    let mut level = lux_level(kind, physical, 0.0, 0.0);
    if let (LightKind::Spot, Some(outer)) = (kind, outer_cone) {
        let outer_deg = outer.to_degrees().clamp(0.0, 90.0);
        let softness = match inner_cone {
            Some(inner) if outer > 0.0 => (1.0 - inner / outer).clamp(0.0, 1.0),
            _ => 1.0,
        };
        level.cone = Some((outer_deg, softness));
    }
    let mut p = light_prim(name, level);
    p.set("color3f", "inputs:color", v3f(colour));
    p.set("bool", "inputs:enableColorTemperature", "0");
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::{Quat, Vec3};

    fn forward(q: Quat) -> Vec3 {
        q.rotate(Vec3::new(0.0, 0.0, -1.0))
    }

    #[test]
    fn usd_sphere_light_luminance_gives_the_candela_back() {
        // 137 cd from a sphere of radius r: L π r² = 137.
        let l = lux_level(LightKind::Point, 137.0, 0.0, 0.0);
        let area = std::f64::consts::PI * SPHERE_RADIUS * SPHERE_RADIUS;
        assert!((l.intensity * area - 137.0).abs() < 1e-9);
        assert_eq!(l.prim_type, "SphereLight");
        assert!(l.cone.is_none());
        let s = lux_level(LightKind::Spot, 42.0, 70.0, 0.0);
        assert_eq!(s.cone, Some((35.0, 0.25)));
        let d = lux_level(LightKind::Directional, 3.7, 0.0, 0.6);
        assert_eq!((d.prim_type, d.intensity), ("DistantLight", 3.7));
        // A sized spot: a disk of radius 0.3 m whose axial intensity is the candela, with its
        // cone kept.
        let disk = lux_level(LightKind::Spot, 42.0, 70.0, 0.6);
        assert_eq!((disk.prim_type, disk.radius), ("DiskLight", 0.3));
        let area = std::f64::consts::PI * 0.3 * 0.3;
        assert!((disk.intensity * area - 42.0).abs() < 1e-9);
        assert_eq!(disk.cone, Some((35.0, 0.25)));
    }

    #[test]
    fn usd_colour_temperature_times_tint_is_the_colour() {
        for colour in [[1.0, 0.8, 0.6], [0.7, 0.8, 1.0], [1.0, 0.9, 0.95]] {
            let (k, tint) = temperature_and_tint(colour).unwrap();
            assert!((KELVIN_RANGE.0..=KELVIN_RANGE.1).contains(&k));
            let b = blackbody(k);
            for i in 0..3 {
                assert!((tint[i] * b[i] - colour[i]).abs() < 1e-9, "{colour:?} {k}");
            }
        }
        let warm = temperature_and_tint([1.0, 0.75, 0.5]).unwrap().0;
        let cool = temperature_and_tint([0.8, 0.9, 1.0]).unwrap().0;
        assert!(warm < 5000.0 && cool > 7000.0, "{warm} {cool}");
    }

    #[test]
    fn usd_aim_points_minus_z_at_the_target() {
        let q = crate::rig::gltf::aim(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, Quat::IDENTITY);
        let d = forward(q);
        let want = Vec3::new(-1.0, -2.0, -3.0).normalized();
        assert!((d - want).length() < 1e-9);
    }
}
