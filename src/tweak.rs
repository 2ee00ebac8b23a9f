//! A user's adjustments to a reading of the light, as the studio's controls make them
//! (`docs/studio.md`, "Tweaks"): the setup, the key/fill ratio, θ, β before the placement,
//! and the lights' colours after it.
//!
//! Tweaks to the analysis are applied before SPICE places the lights, so the placement
//! honours them exactly as it honours an analysed value: the rig is re-planned, never
//! nudged. For a timed track the direction tweaks are *shifts* (θ turned by `theta`
//! degrees, β moved by `beta`, then clamped to [-1, 1]) applied to every analysis, so the
//! track keeps its motion; for a still they are the values themselves.
//!
//! Colours are sRGB (`#rrggbb`, as a colour picker gives them) and are written into the
//! rig in linear RGB, glTF's `color` ([`rgb8_to_linear`]).

use crate::common::colour::rgb8_to_linear;
use crate::protocol::{Lighting, Setup};
use crate::rig::{RigContent, RigDocument, RigLight, Role};
use serde::{Deserialize, Serialize};

/// The setup a tweak asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SetupChoice {
    /// Three-point: key, fill and back, with the key/fill ratio.
    ThreePoint,
    /// Cross keys: two keys on opposite front diagonals.
    CrossKeys,
}

/// Adjustments to a light document and its rig; `None` keeps the analysed value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tweaks {
    /// Three-point or cross keys.
    #[serde(default)]
    pub setup: Option<SetupChoice>,
    /// Key/fill ratio of a three-point setup, [0.5, 16] (the analyser's mapping gives
    /// [0.5, 5]). Setting it alone also asks for three-point.
    #[serde(default)]
    pub key_fill_ratio: Option<f64>,
    /// Still: θ in degrees, counter-clockwise from the image's right. Track: a shift in
    /// degrees added to every analysis's θ.
    #[serde(default)]
    pub theta: Option<f64>,
    /// Still: β in [-1, 1] (0 frontal, 1 from the side θ names). Track: a shift added to
    /// every analysis's β, in [-2, 2], the result clamped to [-1, 1].
    #[serde(default)]
    pub beta: Option<f64>,
    /// The key light's colour (both keys of a cross-key setup), sRGB.
    #[serde(default, with = "hex_colour")]
    pub key_colour: Option<[u8; 3]>,
    /// The fill light's colour, sRGB.
    #[serde(default, with = "hex_colour")]
    pub fill_colour: Option<[u8; 3]>,
    /// The back light's colour, sRGB.
    #[serde(default, with = "hex_colour")]
    pub back_colour: Option<[u8; 3]>,
    /// The rig's lights as disks this many degrees wide seen from their targets, [0, 41]
    /// (0: points, hard shadows; 20: a 0.7 m softbox 2 m away). Every light but a
    /// directional one; after the fit, which it does not change.
    #[serde(default)]
    pub light_size: Option<f64>,
}

/// A tweak out of its range: the field and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct TweakError {
    /// The tweak's field name, as the JSON spells it (`key_fill_ratio`, `beta`, ...).
    pub field: &'static str,
    /// Why its value is refused (out of its range, or at odds with another tweak).
    pub message: String,
}

/// The key/fill ratios a tweak may ask for: the analyser's own mapping spans [0.5, 5];
/// 16 leaves room for a harder look without a fill of nothing.
pub const KEY_FILL_RATIO_RANGE: (f64, f64) = (0.5, 16.0);

impl Tweaks {
    /// Whether any of the values is out of range.
    pub fn check(&self, timed: bool) -> Result<(), TweakError> {
        let bad = |field, message: String| Err(TweakError { field, message });
        if let Some(r) = self.key_fill_ratio {
            let (lo, hi) = KEY_FILL_RATIO_RANGE;
            if !(r.is_finite() && (lo..=hi).contains(&r)) {
                return bad("key_fill_ratio", format!("{r} is not from {lo} to {hi}"));
            }
            if self.setup == Some(SetupChoice::CrossKeys) {
                return bad(
                    "key_fill_ratio",
                    "cross keys have no key/fill ratio: ask for three-point".into(),
                );
            }
        }
        if let Some(t) = self.theta {
            if !(t.is_finite() && t.abs() <= 720.0) {
                return bad("theta", format!("{t} is not a finite angle within ±720°"));
            }
        }
        if let Some(b) = self.beta {
            let limit = if timed { 2.0 } else { 1.0 };
            if !(b.is_finite() && b.abs() <= limit) {
                return bad("beta", format!("{b} is not from -{limit} to {limit}"));
            }
        }
        if let Some(a) = self.light_size {
            let hi = crate::rig::MAX_LIGHT_ANGLE;
            if !(a.is_finite() && (0.0..=hi).contains(&a)) {
                return bad("light_size", format!("{a} is not from 0 to {hi} degrees"));
            }
        }
        Ok(())
    }

    /// Whether the tweaks change the placement's input (not only colours).
    pub fn changes_analysis(&self) -> bool {
        self.setup.is_some()
            || self.key_fill_ratio.is_some()
            || self.theta.is_some()
            || self.beta.is_some()
    }

    /// `lighting` with the setup, ratio, θ and β tweaks applied to every analysis.
    pub fn apply_to_lighting(&self, lighting: &Lighting) -> Result<Lighting, TweakError> {
        let timed = lighting.analyses.iter().any(|a| a.timing.is_some());
        self.check(timed)?;
        let mut out = lighting.clone();
        for a in &mut out.analyses {
            let setup = match (self.setup, self.key_fill_ratio) {
                (Some(SetupChoice::CrossKeys), _) => Some(Setup::CrossKeys),
                (_, Some(r)) => Some(Setup::ThreePoint { key_fill_ratio: r }),
                (Some(SetupChoice::ThreePoint), None) => match a.setup {
                    Setup::ThreePoint { .. } => None,
                    // The analysis chose cross keys: the three-point it would have used
                    // is its entropy's ratio (the analyser's mapping).
                    Setup::CrossKeys => Some(Setup::ThreePoint {
                        key_fill_ratio: crate::analysis::setup::key_fill_ratio(a.entropy),
                    }),
                },
                (None, None) => None,
            };
            if let Some(setup) = setup {
                a.setup = setup;
            }
            if let Some(t) = self.theta {
                let base = if timed { a.direction.theta + t } else { t };
                a.direction.theta = base.rem_euclid(360.0);
                // A θ someone chose is a direction, whatever the picture said.
                a.direction.dominant = true;
            }
            if let Some(b) = self.beta {
                let base = if timed { a.direction.beta + b } else { b };
                a.direction.beta = base.clamp(-1.0, 1.0);
            }
            if let Some(l) = a.light.as_mut() {
                self.apply_to_light(l, timed);
                if self.theta.is_some() || self.beta.is_some() {
                    // The tweak is the user's direction: no longer the paper's fallback.
                    l.fallback = false;
                }
            }
        }
        Ok(out)
    }

    /// The direction and ratio tweaks on the light read on the subject, so that the rig (and
    /// the fit) aim at what the user asked: θ sets the direction's image-plane angle (turns
    /// it, for a track), keeping how far round the subject it is; β sets that angle off the
    /// camera axis to `asin(β)` (0 frontal, 1 from the side) and, negative, puts the key
    /// behind the subject's plane at `180° − asin(−β)` (−1 from the side, towards 0 a rim
    /// light from straight behind); for a track β shifts the light's own β-equivalent. The
    /// ratio tweak sets the light's key/fill ratio with full confidence.
    fn apply_to_light(&self, l: &mut crate::protocol::SubjectLight, timed: bool) {
        let [x, y, z] = l.direction;
        let mut tilt = y.atan2(x).to_degrees();
        let mut off_axis = (x * x + y * y).sqrt().atan2(z).to_degrees();
        if let Some(t) = self.theta {
            tilt = if timed { tilt + t } else { t };
        }
        if let Some(b) = self.beta {
            let own = beta_of_off_axis(off_axis);
            let b = if timed { own + b } else { b }.clamp(-1.0, 1.0);
            off_axis = off_axis_of_beta(b);
        }
        let (st, ct) = tilt.to_radians().sin_cos();
        let (so, co) = off_axis.to_radians().sin_cos();
        l.direction = [so * ct, so * st, co];
        if let Some(r) = self.key_fill_ratio {
            l.key_fill_ratio = r;
            l.confidence.key_fill_ratio = 1.0;
        }
    }

    /// Recolour the rig's lights and give them the asked size (every alternative, every key
    /// of a track).
    pub fn apply_to_rig(&self, doc: &mut RigDocument) {
        let resize = |rig: &mut crate::rig::Rig| {
            if let Some(a) = self.light_size {
                *rig = rig.with_light_angle(a);
            }
        };
        let recolour = |lights: &mut [RigLight]| {
            for l in lights {
                let wanted = match l.role {
                    Role::Key | Role::CrossKey => self.key_colour,
                    Role::Fill => self.fill_colour,
                    Role::Back => self.back_colour,
                    Role::Additional => None,
                };
                if let Some(c) = wanted {
                    l.colour = rgb8_to_linear(c);
                }
            }
        };
        match &mut doc.content {
            RigContent::Alternatives(rigs) => {
                for r in rigs {
                    recolour(&mut r.lights);
                    resize(r);
                }
            }
            RigContent::Track(track) => {
                for (_, r) in &mut track.keys {
                    recolour(&mut r.lights);
                    resize(r);
                }
            }
        }
    }
}

/// An 8-bit sRGB colour in linear RGB (the IEC 61966-2-1 transfer function).
/// The angle of a key off the camera axis (degrees, 0 frontal, 90 from the side, 180 from
/// behind) for a β: `asin(β)` for β ≥ 0, `180° − asin(−β)` for β < 0 (behind the subject's
/// plane). β = 0 is frontal; just below 0 is a rim light from behind.
pub fn off_axis_of_beta(beta: f64) -> f64 {
    let b = beta.clamp(-1.0, 1.0);
    if b >= 0.0 {
        b.asin().to_degrees()
    } else {
        180.0 - (-b).asin().to_degrees()
    }
}

/// The inverse of [`off_axis_of_beta`].
pub fn beta_of_off_axis(off_axis: f64) -> f64 {
    let a = off_axis.clamp(0.0, 180.0);
    if a <= 90.0 {
        a.to_radians().sin()
    } else {
        -(a.to_radians().sin())
    }
}

/// A colour written `#rrggbb` (hex digits in either case), as 8-bit sRGB.
pub fn parse_colour(text: &str) -> Option<[u8; 3]> {
    hex_colour::parse(text)
}

/// `"#rrggbb"` ⇄ `Option<[u8; 3]>`.
mod hex_colour {
    use serde::{Deserialize, Deserializer, Serializer};

    pub(super) fn serialize<S: Serializer>(c: &Option<[u8; 3]>, s: S) -> Result<S::Ok, S::Error> {
        match c {
            Some(c) => s.serialize_str(&crate::common::colour::format_hex(*c)),
            None => s.serialize_none(),
        }
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<[u8; 3]>, D::Error> {
        let Some(text) = Option::<String>::deserialize(d)? else {
            return Ok(None);
        };
        parse(&text).map(Some).ok_or_else(|| {
            serde::de::Error::custom(format!("'{text}' is not a colour of the form #rrggbb"))
        })
    }

    /// `#rrggbb`; unlike the light documents, the `#` is required.
    pub(super) fn parse(text: &str) -> Option<[u8; 3]> {
        text.strip_prefix('#')
            .and_then(crate::common::colour::parse_hex_digits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::colour::linear_to_rgb8;
    use crate::protocol::{Analysis, Timing};

    fn still() -> Lighting {
        crate::analyse(
            &crate::Reference::Default,
            &crate::AnalyseOptions::default(),
        )
        .unwrap()
        .lighting
    }

    fn timed(thetas: &[f64]) -> Lighting {
        let mut l = still();
        let a: Analysis = l.analyses[0].clone();
        l.analyses = thetas
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut a = a.clone();
                a.direction.theta = t;
                a.direction.beta = 0.8;
                a.timing = Some(Timing {
                    time: i as f64 * 0.5,
                    delta_time: 0.5,
                    frame: i as u64,
                    interpolated: false,
                    segment: 0,
                });
                a
            })
            .collect();
        l
    }

    #[test]
    fn a_still_takes_the_values_and_a_track_takes_shifts() {
        let t = Tweaks {
            theta: Some(30.0),
            beta: Some(-0.5),
            ..Tweaks::default()
        };
        let s = t.apply_to_lighting(&still()).unwrap();
        assert_eq!(s.analyses[0].direction.theta, 30.0);
        assert_eq!(s.analyses[0].direction.beta, -0.5);
        let k = t.apply_to_lighting(&timed(&[350.0, 10.0, 100.0])).unwrap();
        let thetas: Vec<f64> = k.analyses.iter().map(|a| a.direction.theta).collect();
        // 350 + 30 wraps to 20; the shifts keep the track's motion.
        assert_eq!(thetas, vec![20.0, 40.0, 130.0]);
        assert!(k
            .analyses
            .iter()
            .all(|a| (a.direction.beta - 0.3).abs() < 1e-12));
        // β shifts clamp.
        let up = Tweaks {
            beta: Some(1.5),
            ..Tweaks::default()
        };
        let k = up.apply_to_lighting(&timed(&[0.0])).unwrap();
        assert_eq!(k.analyses[0].direction.beta, 1.0);
    }

    #[test]
    fn setup_and_ratio() {
        let cross = Tweaks {
            setup: Some(SetupChoice::CrossKeys),
            ..Tweaks::default()
        };
        let c = cross.apply_to_lighting(&still()).unwrap();
        assert_eq!(c.analyses[0].setup, Setup::CrossKeys);
        // Back to three-point without a ratio: the entropy's own ratio.
        let back = Tweaks {
            setup: Some(SetupChoice::ThreePoint),
            ..Tweaks::default()
        };
        let b = back.apply_to_lighting(&c).unwrap();
        let want = crate::analysis::setup::key_fill_ratio(c.analyses[0].entropy);
        assert_eq!(
            b.analyses[0].setup,
            Setup::ThreePoint {
                key_fill_ratio: want
            }
        );
        let ratio = Tweaks {
            key_fill_ratio: Some(6.0),
            ..Tweaks::default()
        };
        let r = ratio.apply_to_lighting(&c).unwrap();
        assert_eq!(
            r.analyses[0].setup,
            Setup::ThreePoint {
                key_fill_ratio: 6.0
            }
        );
    }

    #[test]
    fn out_of_range_tweaks_are_refused_by_name() {
        let cases = [
            (
                Tweaks {
                    key_fill_ratio: Some(0.25),
                    ..Tweaks::default()
                },
                "key_fill_ratio",
            ),
            (
                Tweaks {
                    key_fill_ratio: Some(3.0),
                    setup: Some(SetupChoice::CrossKeys),
                    ..Tweaks::default()
                },
                "key_fill_ratio",
            ),
            (
                Tweaks {
                    theta: Some(f64::NAN),
                    ..Tweaks::default()
                },
                "theta",
            ),
            (
                Tweaks {
                    beta: Some(1.5),
                    ..Tweaks::default()
                },
                "beta",
            ),
            (
                Tweaks {
                    light_size: Some(45.0),
                    ..Tweaks::default()
                },
                "light_size",
            ),
            (
                Tweaks {
                    light_size: Some(-1.0),
                    ..Tweaks::default()
                },
                "light_size",
            ),
        ];
        for (t, field) in cases {
            assert_eq!(t.apply_to_lighting(&still()).unwrap_err().field, field);
        }
    }

    #[test]
    fn srgb_round_trips_and_is_asymmetric() {
        // Known points of the transfer function: 0.5 linear is 188 sRGB; 128 sRGB is 0.2158.
        assert_eq!(linear_to_rgb8([0.5, 0.0, 1.0]), [188, 0, 255]);
        let l = rgb8_to_linear([128, 10, 255]);
        assert!((l[0] - 0.215_861).abs() < 1e-5, "{l:?}");
        assert!((l[1] - 10.0 / 255.0 / 12.92).abs() < 1e-12);
        assert_eq!(l[2], 1.0);
        for v in 0..=255u8 {
            let c = [v, 255 - v, v / 3];
            assert_eq!(linear_to_rgb8(rgb8_to_linear(c)), c);
        }
    }

    #[test]
    fn colours_parse_from_json_and_go_on_the_right_roles() {
        let t: Tweaks =
            serde_json::from_str(r##"{"key_colour":"#ff8000","fill_colour":"#0000FF"}"##).unwrap();
        assert_eq!(t.key_colour, Some([255, 128, 0]));
        assert!(serde_json::from_str::<Tweaks>(r##"{"key_colour":"#ff80"}"##).is_err());
        assert!(serde_json::from_str::<Tweaks>(r##"{"nonsense":1}"##).is_err());
        let scene = crate::load_scene(None).unwrap();
        let lit =
            crate::light_scene(&scene, &still(), "still", &crate::LightOptions::default()).unwrap();
        let mut doc = lit.document;
        t.apply_to_rig(&mut doc);
        let rig = doc.best().unwrap();
        let key = rig.lights.iter().find(|l| l.role == Role::Key).unwrap();
        let fill = rig.lights.iter().find(|l| l.role == Role::Fill).unwrap();
        let back = rig.lights.iter().find(|l| l.role == Role::Back).unwrap();
        assert_eq!(key.colour, rgb8_to_linear([255, 128, 0]));
        assert_eq!(fill.colour, [0.0, 0.0, 1.0]);
        assert_ne!(back.colour, key.colour);
    }

    #[test]
    fn a_light_size_makes_every_light_a_disk_of_that_angle_from_its_target() {
        let t: Tweaks = serde_json::from_str(r#"{"light_size":20}"#).unwrap();
        assert_eq!(t.light_size, Some(20.0));
        let scene = crate::load_scene(None).unwrap();
        let lit =
            crate::light_scene(&scene, &still(), "still", &crate::LightOptions::default()).unwrap();
        let mut doc = lit.document;
        assert!(doc.best().unwrap().lights.iter().all(|l| l.size == 0.0));
        t.apply_to_rig(&mut doc);
        let rig = doc.best().unwrap();
        let mut distances = Vec::new();
        for l in &rig.lights {
            let d = (l.position - l.target).length();
            // 20 degrees across at d metres: 2 d tan 10 degrees (0.3527 d).
            assert!(
                (l.size - 0.352_654 * d).abs() < 1e-5,
                "{}: {} at {d}",
                l.name,
                l.size
            );
            distances.push(d);
        }
        // Half the angle is not half the size: tan 10 / tan 5 = 2.0154.
        let mut half = doc.clone();
        Tweaks {
            light_size: Some(10.0),
            ..Tweaks::default()
        }
        .apply_to_rig(&mut half);
        for (a, b) in rig.lights.iter().zip(&half.best().unwrap().lights) {
            assert!(
                (a.size / b.size - 2.015_43).abs() < 1e-4,
                "{} {}",
                a.size,
                b.size
            );
        }
        assert_eq!(distances.len(), rig.lights.len());
        // 0 makes them points again.
        let mut back = doc.clone();
        Tweaks {
            light_size: Some(0.0),
            ..Tweaks::default()
        }
        .apply_to_rig(&mut back);
        assert!(back.best().unwrap().lights.iter().all(|l| l.size == 0.0));
    }
}
