//! Physical light levels: SPICE's intensity scale in lux and candela, and the exposure each
//! viewer needs (`docs/rig.md`, "Physical levels").
//!
//! * **One calibration.** SPICE measures light at a character on one scale: Eq. 1's surface
//!   intensity, the decision FIS's "needed intensity" (0-20) and its "current intensity"
//!   input. One unit of that scale is [`LUX_PER_UNIT`] lux of illuminance at the character,
//!   chosen so that the middle of FIS 2's needed-intensity scale, [`NEEDED_AT_KEY_TARGET`],
//!   is the key target of lighting practice, [`KEY_TARGET_LUX`] (100 foot-candles).
//! * **Scene lights** on SPICE's (Unity-like) intensity scale and in glTF's units convert
//!   so that Eq. 1 (`I cos i / (4 pi d^2)` on the SPICE scale) equals the physical
//!   illuminance (`cd cos i / d^2` lux) divided by [`LUX_PER_UNIT`]: candela =
//!   `I × LUX_PER_UNIT / 4π` for point and spot lights, lux = `I × LUX_PER_UNIT` for
//!   directional ones.
//! * **Rig lights** keep the paper's intensity (needed intensity × range) in the rig XML; in
//!   glTF each delivers its illuminance at its target: candela = lux × distance², on the
//!   light's axis (the target is on the axis, where the cone passes all of it).
//! * **Viewers.** Blender's importer turns candela into watts at 683 lm/W, so at Blender's
//!   default exposure (0) these levels render well exposed. Viewers that map luminance to
//!   pixels without that factor (three.js, the Khronos sample viewer) need an exposure of
//!   [`VIEWER_EXPOSURE`] = 1/683 for the same picture.

use crate::common::light_kind::LightKind;
use std::f64::consts::PI;

/// Illuminance of the key light at the character: 100 foot-candles (1076.39 lux), the
/// classic film key level. By the incident-light exposure equation of ISO 2720
/// (`N² / t = E S / C`, C = 250 for a flat receptor) it exposes ISO 100 film at 1/48 s (24
/// frames per second, 180° shutter) at f/3.0: the key level of the American
/// Cinematographer Manual's "100 foot-candles at f/2.8" rule.
pub const KEY_TARGET_LUX: f64 = 100.0 * LUX_PER_FOOT_CANDLE;

/// Lux per foot-candle (lumens per square foot): 1 / 0.3048².
pub const LUX_PER_FOOT_CANDLE: f64 = 10.763_910_416_709_722;

/// The needed intensity (decision FIS, scale 0-20) that the key target stands for: the
/// middle of the scale.
pub const NEEDED_AT_KEY_TARGET: f64 = 10.0;

/// Lux at the character per unit of SPICE's intensity scale (Eq. 1's surface intensity,
/// FIS 2's needed intensity).
pub const LUX_PER_UNIT: f64 = KEY_TARGET_LUX / NEEDED_AT_KEY_TARGET;

/// The key's level at least this many times the light the scene already puts on the
/// character's camera-facing surface (direct + bounced), so that the key dominates its side
/// even next to a bright practical lamp; the fill and back lights scale with it.
pub const KEY_OVER_EXISTING: f64 = 2.0;

/// Luminous efficacy at which Blender's glTF importer and exporter convert candela and lux
/// to its watts (and the glTF specification's physical reading).
pub const LUMENS_PER_WATT: f64 = 683.0;

/// Exposure (a linear factor on scene luminance) that three.js
/// (`renderer.toneMappingExposure`) and the Khronos sample viewer need to show a rig as
/// Blender shows it at exposure 0: 1/683.
pub const VIEWER_EXPOSURE: f64 = 1.0 / LUMENS_PER_WATT;

/// A scene light's intensity on SPICE's scale to glTF's unit for its kind: candela (point,
/// spot) or lux (directional).
pub fn unity_to_physical(kind: LightKind, unity: f64) -> f64 {
    match kind {
        LightKind::Directional => unity * LUX_PER_UNIT,
        LightKind::Point | LightKind::Spot => unity * LUX_PER_UNIT / (4.0 * PI),
    }
}

/// The inverse of [`unity_to_physical`].
pub fn physical_to_unity(kind: LightKind, physical: f64) -> f64 {
    match kind {
        LightKind::Directional => physical / LUX_PER_UNIT,
        LightKind::Point | LightKind::Spot => physical * 4.0 * PI / LUX_PER_UNIT,
    }
}

/// Illuminance in lux of a level on SPICE's scale.
pub fn lux(level: f64) -> f64 {
    level * LUX_PER_UNIT
}

/// The intensity in candela that gives `lux` on the axis at `distance` metres.
pub fn candela_for(lux: f64, distance: f64) -> f64 {
    lux * distance * distance
}

/// The watts (point, spot) or W/m² (sun) Blender's glTF importer gives a glTF light in its
/// default (physical) lighting mode.
pub fn blender_power(kind: LightKind, physical: f64) -> f64 {
    match kind {
        LightKind::Directional => physical / LUMENS_PER_WATT,
        LightKind::Point | LightKind::Spot => physical * 4.0 * PI / LUMENS_PER_WATT,
    }
}

/// The largest emitter diameter (metres) a rig light may have (rig XML `size`, glTF
/// `extras.areaSize`): larger values are refused or ignored as no size.
pub const MAX_EMITTER_SIZE: f64 = 100.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_target_is_100_foot_candles_and_exposes_iso_100_at_f3() {
        assert!((KEY_TARGET_LUX - 1076.391).abs() < 1e-3);
        // ISO 2720: N^2 / t = E S / C with C = 250, S = 100, t = 1/48 s.
        let n = (KEY_TARGET_LUX * 100.0 / 250.0 / 48.0).sqrt();
        assert!((n - 2.995).abs() < 0.01, "f/{n}");
    }

    #[test]
    fn eq1_on_the_spice_scale_equals_physical_illuminance() {
        // A point light of SPICE intensity 30 at 2.5 m, 40 degrees off the normal.
        let (i, d, cos) = (30.0, 2.5, 40f64.to_radians().cos());
        let spice = i * cos / (4.0 * PI * d * d);
        let cd = unity_to_physical(LightKind::Point, i);
        let lux_physical = cd * cos / (d * d);
        assert!((lux(spice) - lux_physical).abs() < 1e-9 * lux_physical);
        // Directional: no falloff on either side.
        let lx = unity_to_physical(LightKind::Directional, 3.0);
        assert!((lux(3.0) - lx).abs() < 1e-12);
    }

    #[test]
    fn conversions_invert_and_differ_by_kind() {
        for kind in [LightKind::Point, LightKind::Spot, LightKind::Directional] {
            for v in [0.0, 0.37, 8.0, 21_740.0] {
                let back = physical_to_unity(kind, unity_to_physical(kind, v));
                assert!((back - v).abs() <= 1e-12 * v.max(1.0), "{kind:?} {v}");
            }
        }
        // Point and directional differ by exactly 4 pi.
        let ratio = unity_to_physical(LightKind::Directional, 1.0)
            / unity_to_physical(LightKind::Point, 1.0);
        assert!((ratio - 4.0 * PI).abs() < 1e-12);
    }

    #[test]
    fn blender_reads_a_400_w_lamp_as_its_exporter_wrote_it() {
        // Blender's exporter writes a 400 W point lamp as 21,740.57 cd.
        let cd = 400.0 * LUMENS_PER_WATT / (4.0 * PI);
        assert!((cd - 21_740.565).abs() < 0.01);
        assert!((blender_power(LightKind::Point, cd) - 400.0).abs() < 1e-9);
        assert!((blender_power(LightKind::Directional, 683.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn candela_is_lux_times_distance_squared() {
        assert_eq!(candela_for(1000.0, 3.0), 9000.0);
        assert_eq!(candela_for(250.0, 0.5), 62.5);
    }
}
