//! Video light tracks → keyed rigs.
//!
//! One key per analysis, at the analysis's presentation time (so consecutive keys are
//! DeltaTime apart, as the analyser wrote them). The scene is prepared once (grid, FIS), and
//! every analysis is shaped; its lights are placed in continuous space ([`super::follow`]):
//! the first key of a shot at the best place for each light, every later key of the shot
//! from the key before, each light turning by at most theta's step plus
//! [`super::follow::TURN_MARGIN`] degrees, so the lights move continuously inside a shot and
//! jump only at its cuts. A shot ends where the analyses' segment changes or a cut falls.
//! Cuts pass through unchanged: the rig writers step there instead of blending. When the setup changes along the track
//! (three-point ↔ cross keys), every key still carries every light name of the track: a
//! light a key does not use is present with intensity 0 at its position from the nearest key
//! (in time, same segment first) that uses it, so players never interpolate a light into
//! existence from nowhere.

use super::{Options, Planner, SpiceError, Systems, TrackPlacement};
use crate::protocol::{Analysis, Lighting};
use crate::rig::{Rig, RigLight, RigTrack};
use crate::scene::Scene;
use std::collections::HashMap;

/// Rig every analysis of `lighting` (a clip's track, or a single still at time 0).
pub fn plan_track(
    scene: &Scene,
    lighting: &Lighting,
    systems: Systems<'_>,
    options: Options,
) -> Result<TrackPlacement, SpiceError> {
    if lighting.analyses.is_empty() {
        return Err(SpiceError::NoAnalysis);
    }
    let mut warnings = Vec::new();
    let mut options = options;
    if options.alternatives > 1 {
        warnings.push("alternatives are not made for a track; keying the best rig".to_string());
        options.alternatives = 1;
    }
    let planner = Planner::new(scene, systems, options)?;
    warnings.extend(planner.warnings().iter().cloned());
    let single = lighting.analyses.len() == 1;
    let mut keys: Vec<(f64, u32, Rig)> = Vec::with_capacity(lighting.analyses.len());
    let mut last_time = f64::NEG_INFINITY;
    let mut cut_times: Vec<f64> = lighting
        .cuts
        .iter()
        .map(|c| c.time)
        .filter(|t| t.is_finite())
        .collect();
    cut_times.sort_by(f64::total_cmp);
    // Each light's trail at the key before, in the current shot.
    let mut previous: HashMap<String, super::follow::Trail> = HashMap::new();
    let mut before: Option<(&Analysis, u32)> = None;
    for (index, a) in lighting.analyses.iter().enumerate() {
        let (time, segment) = match a.timing {
            Some(t) => (t.time, t.segment),
            None if single => (0.0, 0),
            None => {
                return Err(SpiceError::InvalidTrack {
                    index,
                    message: "has no timing; a track needs a time for every analysis".into(),
                })
            }
        };
        if !time.is_finite() || time < last_time {
            return Err(SpiceError::InvalidTrack {
                index,
                message: format!("time {time} is not after the previous time {last_time}"),
            });
        }
        // Same shot: same segment and no cut after the key before, up to this one.
        let limit = before.and_then(|(b, s)| {
            let cut = cut_times.iter().any(|&c| c > last_time && c <= time);
            (s == segment && !cut).then(|| turn_limit(b, a))
        });
        if limit.is_none() {
            previous.clear();
        }
        last_time = time;
        let (rig, directions) = planner.follow(a, &previous, limit, &mut warnings)?;
        previous.clear();
        previous.extend(directions);
        before = Some((a, segment));
        keys.push((time, segment, rig));
    }
    complete_light_names(&mut keys);
    Ok(TrackPlacement {
        track: RigTrack {
            keys: keys.into_iter().map(|(t, _, r)| (t, r)).collect(),
            cuts: cut_times,
        },
        warnings,
    })
}

/// The turn (radians) a light may make from analysis `a` to the next, `b`, in one shot:
/// theta's step (the short way round; 0 when either has no dominant direction) plus
/// [`super::follow::TURN_MARGIN`] degrees.
fn turn_limit(a: &Analysis, b: &Analysis) -> f64 {
    let step = if a.direction.dominant && b.direction.dominant {
        crate::common::geometry::angular_distance_deg(b.direction.theta, a.direction.theta)
    } else {
        0.0
    };
    let step = if step.is_finite() { step } else { 0.0 };
    (step + super::follow::TURN_MARGIN).to_radians()
}

/// Give every key every light name of the track (absent ones dark; see the module docs).
///
/// Names are ordered by first appearance. A key without a name gets the light of the donor
/// nearest in time among the keys that have it, a donor of the same segment first, the
/// earliest key on a tie. Keys are in time order, so the donors of a name (per segment, and
/// all) are sorted lists and the nearest is found by bisection: O(keys x names x log keys).
fn complete_light_names(keys: &mut [(f64, u32, Rig)]) {
    let mut names: Vec<&str> = Vec::new();
    let mut index: HashMap<&str, usize> = HashMap::new();
    // Per name: the keys holding it, all of them and by segment (in key order).
    let mut donors: Vec<Donors> = Vec::new();
    for (k, (_, segment, rig)) in keys.iter().enumerate() {
        for l in &rig.lights {
            let j = *index.entry(l.name.as_str()).or_insert_with(|| {
                names.push(l.name.as_str());
                donors.push((Vec::new(), HashMap::new()));
                names.len() - 1
            });
            let (all, by_segment) = &mut donors[j];
            // A rig naming a light twice donates once.
            if all.last() != Some(&k) {
                all.push(k);
                by_segment.entry(*segment).or_default().push(k);
            }
        }
    }
    let times: Vec<f64> = keys.iter().map(|(t, _, _)| *t).collect();
    let mut dark: Vec<(usize, RigLight)> = Vec::new();
    for (k, (time, segment, rig)) in keys.iter().enumerate() {
        let mut has = vec![false; names.len()];
        for l in &rig.lights {
            if let Some(&j) = index.get(l.name.as_str()) {
                has[j] = true;
            }
        }
        for (j, name) in names.iter().enumerate() {
            if has[j] {
                continue;
            }
            let (all, by_segment) = &donors[j];
            let pool = by_segment
                .get(segment)
                .map_or(all.as_slice(), Vec::as_slice);
            let Some(d) = nearest_in_time(&times, pool, *time) else {
                continue;
            };
            if let Some(light) = keys[d].2.lights.iter().find(|l| l.name == *name) {
                let mut light = light.clone();
                light.intensity = 0.0;
                light.illuminance = 0.0;
                dark.push((k, light));
            }
        }
    }
    let order: HashMap<String, usize> = names
        .iter()
        .enumerate()
        .map(|(j, n)| (n.to_string(), j))
        .collect();
    for (k, light) in dark {
        keys[k].2.lights.push(light);
    }
    for (_, _, rig) in keys.iter_mut() {
        rig.lights
            .sort_by_key(|l| order.get(&l.name).copied().unwrap_or(usize::MAX));
    }
}

/// The keys holding one light name: all of them, and by segment (indices in key order).
type Donors = (Vec<usize>, HashMap<u32, Vec<usize>>);

/// Of the keys `pool` (indices in key order, so their `times` do not decrease), the one
/// nearest `time` as `|t - time|` computes it, the earliest on a tie; `None` when empty.
fn nearest_in_time(times: &[f64], pool: &[usize], time: f64) -> Option<usize> {
    let dist = |k: usize| (times[k] - time).abs();
    // Keys before `time` get nearer towards the split, keys from it on farther: the
    // candidates are the earliest key at the smallest distance on each side (rounding can
    // make neighbouring distances equal, so the earliest is found by bisection too).
    let split = pool.partition_point(|&k| times[k] < time);
    let (before, after) = pool.split_at(split);
    let below = before.last().map(|&k| {
        let d = dist(k);
        (d, before[before.partition_point(|&i| dist(i) > d)])
    });
    let above = after.first().map(|&k| (dist(k), k));
    match (below, above) {
        (Some(b), Some(a)) => Some(if a.0 < b.0 { a.1 } else { b.1 }),
        (Some(b), None) => Some(b.1),
        (None, Some(a)) => Some(a.1),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::{Quat, Vec3};
    use crate::protocol::Setup;
    use crate::rig::Role;
    use crate::scene::LightKind;

    /// The first implementation: a scan of every key for every missing light of every key.
    fn reference(keys: &mut [(f64, u32, Rig)]) {
        let mut names: Vec<String> = Vec::new();
        for (_, _, rig) in keys.iter() {
            for l in &rig.lights {
                if !names.contains(&l.name) {
                    names.push(l.name.clone());
                }
            }
        }
        let snapshot: Vec<(f64, u32, Rig)> = keys.to_vec();
        for (time, segment, rig) in keys.iter_mut() {
            for name in &names {
                if rig.lights.iter().any(|l| &l.name == name) {
                    continue;
                }
                let donor = snapshot
                    .iter()
                    .filter_map(|(t, s, r)| {
                        r.lights
                            .iter()
                            .find(|l| &l.name == name)
                            .map(|l| (*s != *segment, (t - *time).abs(), l))
                    })
                    .min_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
                if let Some((_, _, light)) = donor {
                    let mut dark = light.clone();
                    dark.intensity = 0.0;
                    dark.illuminance = 0.0;
                    rig.lights.push(dark);
                }
            }
            rig.lights.sort_by_key(|l| {
                names
                    .iter()
                    .position(|n| n == &l.name)
                    .unwrap_or(usize::MAX)
            });
        }
    }

    fn light(name: &str, x: f64) -> RigLight {
        RigLight {
            name: name.into(),
            role: Role::Key,
            kind: LightKind::Spot,
            intensity: 1.0 + x,
            range: 3.0,
            spot_angle: 40.0,
            illuminance: 300.0 + x,
            colour: [1.0, 1.0, 1.0],
            position: Vec3::new(x, 1.0, 2.0),
            rotation: Quat::IDENTITY,
            target: Vec3::ZERO,
            size: 0.0,
        }
    }

    /// Keys in time order with repeated times, times whose distances round equal, segments
    /// that come back, and light sets that change.
    fn keys(n: usize, seed: u64) -> Vec<(f64, u32, Rig)> {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 33
        };
        let sets: [&[&str]; 4] = [
            &["key", "fill", "back"],
            &["cross_key_1", "cross_key_2"],
            &["key", "additional_1"],
            &["back"],
        ];
        let mut time = 0.1;
        (0..n)
            .map(|i| {
                match next() % 4 {
                    0 => {}                           // same time as the previous key
                    1 => time += 0.1,                 // distances that round alike
                    _ => time += (next() % 7) as f64, // a jump
                }
                let segment = (next() % 3) as u32;
                let set = sets[(next() % 4) as usize];
                let lights = set.iter().map(|n| light(n, i as f64)).collect();
                (
                    time,
                    segment,
                    Rig {
                        setup: Setup::CrossKeys,
                        lights,
                        score: 0.0,
                        fit: None,
                    },
                )
            })
            .collect()
    }

    #[test]
    fn light_names_are_completed_as_the_scan_did() {
        for seed in 0..40 {
            let mut fast = keys(1 + seed as usize * 3, seed);
            let mut slow = fast.clone();
            complete_light_names(&mut fast);
            reference(&mut slow);
            assert_eq!(fast, slow, "seed {seed}");
        }
    }

    #[test]
    fn a_missing_light_comes_dark_from_the_nearest_key_of_its_segment() {
        let rig = |names: &[&str], x: f64| Rig {
            setup: Setup::CrossKeys,
            lights: names.iter().map(|n| light(n, x)).collect(),
            score: 0.0,
            fit: None,
        };
        let mut k = vec![
            (0.0, 0, rig(&["key"], 0.0)),
            (1.0, 0, rig(&["fill"], 1.0)),
            (2.0, 1, rig(&["key"], 2.0)),
            (3.0, 0, rig(&["key"], 3.0)),
        ];
        complete_light_names(&mut k);
        // Key 1 lacks "key": keys 0 and 3 are in its segment, key 0 (1 s away) is nearer
        // than key 3 (2 s), and key 2 (1 s, another segment) loses to both.
        let dark = &k[1].2.lights[0];
        assert_eq!(dark.name, "key");
        assert_eq!(dark.intensity, 0.0);
        assert_eq!(dark.position.x, 0.0);
        // Key 2 lacks "fill": only key 1 has it, in another segment.
        assert_eq!(k[2].2.lights[1].name, "fill");
        assert_eq!(k[2].2.lights[1].position.x, 1.0);
        for (_, _, r) in &k {
            let names: Vec<&str> = r.lights.iter().map(|l| l.name.as_str()).collect();
            assert_eq!(names, ["key", "fill"]);
        }
    }
}
