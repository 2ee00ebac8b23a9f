//! Video light tracks → keyed rigs.
//!
//! One key per analysis, at the analysis's presentation time (so consecutive keys are
//! DeltaTime apart, as the analyser wrote them). The scene is prepared once (grid, FIS), and
//! every analysis is shaped and placed with the best rig. Cuts pass through unchanged: the
//! rig writers step there instead of blending. When the setup changes along the track
//! (three-point ↔ cross keys), every key still carries every light name of the track: a
//! light a key does not use is present with intensity 0 at its position from the nearest key
//! (in time, same segment first) that uses it, so players never interpolate a light into
//! existence from nowhere.

use super::{Options, Planner, SpiceError, Systems, TrackPlacement};
use crate::protocol::Lighting;
use crate::rig::{Rig, RigTrack};
use crate::scene::Scene;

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
        last_time = time;
        let mut placed = planner.rigs(a)?;
        for w in placed.warnings.drain(..) {
            if !warnings.contains(&w) {
                warnings.push(w);
            }
        }
        let Some(rig) = placed.rigs.into_iter().next() else {
            return Err(SpiceError::InvalidTrack {
                index,
                message: "no rig could be placed".into(),
            });
        };
        keys.push((time, segment, rig));
    }
    complete_light_names(&mut keys);
    let mut cuts: Vec<f64> = lighting
        .cuts
        .iter()
        .map(|c| c.time)
        .filter(|t| t.is_finite())
        .collect();
    cuts.sort_by(f64::total_cmp);
    Ok(TrackPlacement {
        track: RigTrack {
            keys: keys.into_iter().map(|(t, _, r)| (t, r)).collect(),
            cuts,
        },
        warnings,
    })
}

/// Give every key every light name of the track (absent ones dark; see the module docs).
fn complete_light_names(keys: &mut [(f64, u32, Rig)]) {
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
