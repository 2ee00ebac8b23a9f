//! A rig track sampled at any time ([`RigTrack::at`]): what the track's glTF animation
//! (`light_track`, [`super::gltf`]) shows at that time, for the movie renderer.
//!
//! * Before the first key: the first key; after the last key: the last key.
//! * Within a shot (no cut between two keys): linear between the two keys, per light
//!   (matched by name): position, target, colour, spot angle, Unity intensity and range;
//!   the **glTF intensity** (candela for point and spot lights, lux for directional ones)
//!   is linear too, as the animation's LINEAR intensity sampler makes it, so the
//!   illuminance at the target is that candela over the interpolated distance². The
//!   rotation is re-aimed from the interpolated position at the interpolated target (the
//!   glTF animation slerps the keys' aim quaternions instead; the two agree at the keys and
//!   differ by well under a degree between keys a frame or two apart).
//! * At a cut between keys k and k+1 (a cut time c with t_k < c ≤ t_k+1): key k is held
//!   until c, key k+1 from c on. Nothing blends across a cut (the glTF animation holds key
//!   k until c − [`super::gltf::CUT_HOLD`] and steps within that millisecond).
//! * The setup is the earlier key's; a three-point key/fill ratio is interpolated when both
//!   keys are three-point.

use super::{Rig, RigLight, RigTrack};
use crate::common::geometry::{Quat, Vec3};
use crate::protocol::Setup;
use crate::scene::LightKind;

/// Where a time falls in a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// Exactly key `k`'s state (before the first key, after the last, or held at a cut).
    Key(usize),
    /// Between keys `k` and `k + 1` of one shot, at fraction `s` in (0, 1).
    Between(usize, f64),
}

impl RigTrack {
    /// Where time `t` (seconds) falls: see the module documentation. `None` for a track
    /// without keys or a non-finite time.
    pub fn place(&self, t: f64) -> Option<Place> {
        let n = self.keys.len();
        if n == 0 || !t.is_finite() {
            return None;
        }
        if t <= self.keys[0].0 {
            return Some(Place::Key(0));
        }
        if t >= self.keys[n - 1].0 {
            return Some(Place::Key(n - 1));
        }
        // The last key at or before t (keys are in time order).
        let k = self.keys.partition_point(|(time, _)| *time <= t) - 1;
        let (a, b) = (self.keys[k].0, self.keys[k + 1].0);
        if let Some(&c) = self.cuts.iter().find(|&&c| c > a && c <= b) {
            return Some(Place::Key(if t < c { k } else { k + 1 }));
        }
        if t <= a {
            return Some(Place::Key(k));
        }
        let s = (t - a) / (b - a);
        Some(Place::Between(k, s))
    }

    /// The rig the track shows at time `t` (seconds): see the module documentation.
    /// `None` for a track without keys or a non-finite time.
    pub fn at(&self, t: f64) -> Option<Rig> {
        match self.place(t)? {
            Place::Key(k) => Some(self.keys[k].1.clone()),
            Place::Between(k, s) => Some(lerp_rig(&self.keys[k].1, &self.keys[k + 1].1, s)),
        }
    }
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

/// The glTF intensity of a rig light (candela, or lux for a directional light).
fn gltf_intensity(l: &RigLight) -> f64 {
    super::gltf::rig_light_intensity(l)
}

fn lerp_light(a: &RigLight, b: &RigLight, s: f64) -> RigLight {
    let position = a.position.lerp(b.position, s);
    let target = a.target.lerp(b.target, s);
    let intensity_gltf = lerp(gltf_intensity(a), gltf_intensity(b), s);
    let distance = (position - target).length();
    let illuminance = match a.kind {
        LightKind::Directional => intensity_gltf,
        LightKind::Point | LightKind::Spot if distance > 1e-9 => {
            intensity_gltf / (distance * distance)
        }
        LightKind::Point | LightKind::Spot => lerp(a.illuminance, b.illuminance, s),
    };
    let forward = target - position;
    let rotation = if forward.length() > 1e-9 {
        Quat::look_rotation(forward, Vec3::Y)
    } else {
        a.rotation
    };
    let mut colour = a.colour;
    for (c, (x, y)) in colour.iter_mut().zip(a.colour.iter().zip(&b.colour)) {
        *c = lerp(*x, *y, s);
    }
    RigLight {
        name: a.name.clone(),
        role: a.role,
        kind: a.kind,
        intensity: lerp(a.intensity, b.intensity, s),
        range: lerp(a.range, b.range, s),
        spot_angle: lerp(a.spot_angle, b.spot_angle, s),
        illuminance,
        colour,
        position,
        rotation,
        target,
        size: lerp(a.size, b.size, s),
    }
}

fn lerp_rig(a: &Rig, b: &Rig, s: f64) -> Rig {
    let setup = match (a.setup, b.setup) {
        (Setup::ThreePoint { key_fill_ratio: x }, Setup::ThreePoint { key_fill_ratio: y }) => {
            Setup::ThreePoint {
                key_fill_ratio: lerp(x, y, s),
            }
        }
        (setup, _) => setup,
    };
    let lights = a
        .lights
        .iter()
        .map(|la| match b.lights.iter().find(|lb| lb.name == la.name) {
            Some(lb) if lb.kind == la.kind => lerp_light(la, lb, s),
            // A light the next key does not have (the rig writer refuses such tracks):
            // held.
            _ => la.clone(),
        })
        .collect();
    Rig {
        setup,
        lights,
        score: lerp(a.score, b.score, s),
        fit: if s < 0.5 { a.fit } else { b.fit },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Role;

    fn light(x: f64, lux: f64, colour: [f64; 3]) -> RigLight {
        let position = Vec3::new(x, 2.0, 0.0);
        let target = Vec3::new(x, 0.0, 0.0);
        RigLight {
            name: "key".into(),
            role: Role::Key,
            kind: LightKind::Spot,
            intensity: 1.0,
            range: 10.0,
            spot_angle: 40.0,
            illuminance: lux,
            colour,
            position,
            rotation: Quat::look_rotation(target - position, Vec3::Y),
            target,
            size: 0.0,
        }
    }

    fn rig(x: f64, lux: f64, colour: [f64; 3], ratio: f64) -> Rig {
        Rig {
            setup: Setup::ThreePoint {
                key_fill_ratio: ratio,
            },
            lights: vec![light(x, lux, colour)],
            score: 0.0,
            fit: None,
        }
    }

    fn track(cuts: Vec<f64>) -> RigTrack {
        RigTrack {
            keys: vec![
                (1.0, rig(0.0, 100.0, [1.0, 0.0, 0.0], 2.0)),
                (2.0, rig(4.0, 300.0, [0.0, 0.0, 1.0], 4.0)),
                (3.0, rig(8.0, 500.0, [0.0, 1.0, 0.0], 6.0)),
            ],
            cuts,
        }
    }

    #[test]
    fn the_midpoint_of_two_keys_is_their_mean() {
        let r = track(vec![]).at(1.5).unwrap();
        let l = &r.lights[0];
        assert!((l.position.x - 2.0).abs() < 1e-12, "{:?}", l.position);
        assert!((l.target.x - 2.0).abs() < 1e-12);
        assert_eq!(l.colour, [0.5, 0.0, 0.5]);
        // The same distance (2 m) at both keys: candela and lux are both halfway.
        assert!((l.illuminance - 200.0).abs() < 1e-9, "{}", l.illuminance);
        assert!(
            (l.rotation.forward().y + 1.0).abs() < 1e-9,
            "aims straight down"
        );
        assert_eq!(
            r.setup,
            Setup::ThreePoint {
                key_fill_ratio: 3.0
            }
        );
        // A quarter of the way.
        let q = track(vec![]).at(2.25).unwrap();
        assert!((q.lights[0].position.x - 5.0).abs() < 1e-12);
    }

    #[test]
    fn the_gltf_intensity_is_linear_when_the_distance_changes() {
        let mut t = track(vec![]);
        // Key 2's light twice as far from its target: 4 m.
        t.keys[1].1.lights[0].position.y = 4.0;
        let cd = |l: &RigLight| crate::rig::gltf::rig_light_intensity(l);
        let (a, b) = (cd(&t.keys[0].1.lights[0]), cd(&t.keys[1].1.lights[0]));
        let mid = t.at(1.5).unwrap();
        assert!((cd(&mid.lights[0]) - (a + b) / 2.0).abs() < 1e-6 * b);
        assert!((mid.lights[0].position.y - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_cut_switches_without_blending() {
        let t = track(vec![1.5]);
        let before = t.at(1.4999).unwrap();
        assert_eq!(before, t.keys[0].1);
        let at = t.at(1.5).unwrap();
        assert_eq!(at, t.keys[1].1);
        let after = t.at(1.75).unwrap();
        assert_eq!(after, t.keys[1].1, "held from the cut to the next key");
        // The next shot still interpolates between its keys.
        let later = t.at(2.5).unwrap();
        assert!((later.lights[0].position.x - 6.0).abs() < 1e-12);
        assert_eq!(t.place(1.2), Some(Place::Key(0)));
        // A cut exactly at a key.
        let t = track(vec![2.0]);
        assert_eq!(t.at(1.99).unwrap(), t.keys[0].1);
        assert_eq!(t.at(2.0).unwrap(), t.keys[1].1);
    }

    #[test]
    fn before_the_first_and_after_the_last_key_the_end_keys_hold() {
        let t = track(vec![]);
        assert_eq!(t.at(0.0).unwrap(), t.keys[0].1);
        assert_eq!(t.at(-5.0).unwrap(), t.keys[0].1);
        assert_eq!(t.at(3.0).unwrap(), t.keys[2].1);
        assert_eq!(t.at(99.0).unwrap(), t.keys[2].1);
        assert_eq!(t.at(2.0).unwrap(), t.keys[1].1, "exactly at a key");
        assert!(t.at(f64::NAN).is_none());
        let empty = RigTrack {
            keys: vec![],
            cuts: vec![],
        };
        assert!(empty.at(0.0).is_none());
    }
}
