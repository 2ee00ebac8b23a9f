//! A rig track as time samples (`docs/usd.md`, "Tracks"): one sample per key at the
//! track's rate, and at a cut the outgoing key held until [`CUT_HOLD`] before it and the
//! incoming one from the cut on, so USD's linear interpolation never blends across a cut
//! (the glTF animation's rule, `crate::rig::gltf`).

use super::lux::rig_light_state;
use super::stage::{Attr, Prim};
use crate::rig::gltf::CUT_HOLD;
use crate::rig::RigTrack;

/// Frame rates a track's key times are tried against, lowest first.
const RATES: [f64; 9] = [
    24.0,
    25.0,
    30.0,
    48.0,
    50.0,
    60.0,
    24000.0 / 1001.0,
    30000.0 / 1001.0,
    60000.0 / 1001.0,
];

/// The track's rate, time codes per second: the lowest common frame rate at which every
/// key falls on a whole frame (a clip's keys are at its frames' times), else 24 (keys then
/// fall between time codes, which USD allows).
pub(crate) fn rate(t: &RigTrack) -> f64 {
    RATES
        .into_iter()
        .find(|r| {
            t.keys.iter().all(|(time, _)| {
                let frames = time * r;
                (frames - frames.round()).abs() < 1e-3
            })
        })
        .unwrap_or(24.0)
}

/// The first and last time codes of the track.
pub(crate) fn range(t: &RigTrack, rate: f64) -> (f64, f64) {
    let first = t.keys.first().map_or(0.0, |k| k.0);
    let last = t.keys.last().map_or(0.0, |k| k.0);
    (first * rate, last * rate)
}

/// The (time, key index) pairs the samples are written at: every key, and before a cut
/// the outgoing key again at the cut less [`CUT_HOLD`], the incoming one at the cut.
pub(crate) fn sample_times(t: &RigTrack) -> Vec<(f64, usize)> {
    let mut out: Vec<(f64, usize)> = Vec::new();
    for (k, (time, _)) in t.keys.iter().enumerate() {
        if k > 0 {
            let a = t.keys[k - 1].0;
            if let Some(&c) = t.cuts.iter().find(|&&c| c > a && c <= *time) {
                let hold = (c - CUT_HOLD).max(a);
                if hold > a {
                    out.push((hold, k - 1));
                }
                if c < *time {
                    out.push((c, k));
                }
            }
        }
        out.push((*time, k));
    }
    out
}

/// Write the time samples of the light `name` into its prim `p`.
pub(crate) fn sample(p: &mut Prim, t: &RigTrack, name: &str) {
    let r = rate(t);
    let disk = p.ty == "DiskLight";
    for (time, k) in sample_times(t) {
        let Some(l) = t.keys[k].1.lights.iter().find(|l| l.name == name) else {
            continue;
        };
        let s = rig_light_state(l, disk);
        let tc = time * r;
        let mut values = vec![
            ("xformOp:translate", s.translate),
            ("xformOp:orient", s.orient),
            ("inputs:intensity", s.intensity),
            ("inputs:color", s.color),
        ];
        if let Some(k) = s.temperature {
            values.push(("inputs:colorTemperature", k));
        }
        if let Some(c) = s.cone {
            values.push(("inputs:shaping:cone:angle", c));
        }
        if let Some(radius) = s.radius {
            values.push(("inputs:radius", radius));
        }
        for (attr, v) in values {
            if let Some(a) = p.attr_mut(attr) {
                push(a, tc, v);
            }
        }
    }
}

fn push(a: &mut Attr, tc: f64, v: String) {
    // The default stays too: what a reader that ignores time sees.
    a.samples.push((tc, v));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    fn track(times: &[f64], cuts: &[f64]) -> RigTrack {
        let rig = Rig {
            setup: crate::protocol::Setup::CrossKeys,
            lights: Vec::new(),
            score: 0.0,
            fit: None,
        };
        RigTrack {
            keys: times.iter().map(|t| (*t, rig.clone())).collect(),
            cuts: cuts.to_vec(),
        }
    }

    #[test]
    fn usd_track_rate_is_the_clips() {
        assert_eq!(rate(&track(&[0.0, 0.04, 0.08], &[])), 25.0);
        assert_eq!(rate(&track(&[0.0, 1.0 / 24.0, 0.5], &[])), 24.0);
        assert_eq!(rate(&track(&[0.0, 0.1, 0.2], &[])), 30.0);
    }

    #[test]
    fn usd_track_holds_at_a_cut() {
        let t = track(&[0.0, 1.0, 2.0, 3.0], &[1.5]);
        let s = sample_times(&t);
        // Key 1 held until 1.5 - hold, key 2 from 1.5.
        assert_eq!(
            s,
            vec![
                (0.0, 0),
                (1.0, 1),
                (1.5 - CUT_HOLD, 1),
                (1.5, 2),
                (2.0, 2),
                (3.0, 3)
            ]
        );
        // A cut on a key: the outgoing key held until just before it.
        let s = sample_times(&track(&[0.0, 1.0], &[1.0]));
        assert_eq!(s, vec![(0.0, 0), (1.0 - CUT_HOLD, 0), (1.0, 1)]);
    }
}
