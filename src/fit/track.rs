//! The fit of a clip's track: per key, warm-started from the first key of its shot (so the
//! same reference gives the same levels), then made continuous inside each shot (jumps only at
//! cuts, as the track's own smoothness rules say).
//!
//! 1. The track is placed as SPICE places it; each key's rig is rendered once per light and
//!    its levels and colours fitted (`super::fit_levels`), starting from the first key
//!    in its shot.
//! 2. **Direction search, per shot.** On the middle key of each shot, the direction search
//!    of a still (`super::search`: SPICE placements from control directions, each preview
//!    read as a new reference) finds how far to turn the control from the key's goal angle,
//!    and at what off-axis angle. Every key of the shot is steered by that turn from its own
//!    goal angle, and the whole track is placed again from the controlled analyses, so the
//!    planner's turn limits still hold; the levels are fitted again, warm. The placement
//!    whose renders read closer to their references overall is kept.
//! 3. The levels are smoothed over each shot (a centred mean of 5 keys, in log terms) and
//!    applied.

use std::time::Instant;

use super::{
    angles, apply, controlled, fit_levels, from_angles, report, residuals, search, seen_with, wrap,
    FitError, FitOptions, Goal, Levels, Place, Preview, Reading,
};
use crate::protocol::Lighting;
use crate::rig::RigTrack;

/// A placement function for tracks: the keyed rig for a light document.
pub type PlaceTrack<'a> = dyn Fn(&Lighting) -> Result<RigTrack, crate::spice::SpiceError> + 'a;

/// Level steps of a key warm-started from its shot's first key.
const WARM_STEPS: usize = 4;

/// Seconds of clip time between the keys whose levels are fitted; the keys between take
/// interpolated levels. Half a second follows a light that changes within a shot and costs a
/// twelfth of fitting every key of a 24 fps clip.
pub const FIT_SPACING: f64 = 0.5;

/// Keys on either side in the smoothing window.
const SMOOTH_HALF: usize = 2;

/// The shot of each analysis: a new shot where the segment changes or a cut falls.
fn shots(lighting: &Lighting) -> Vec<usize> {
    let mut cuts: Vec<f64> = lighting.cuts.iter().map(|c| c.time).collect();
    cuts.sort_by(f64::total_cmp);
    let mut out = Vec::with_capacity(lighting.analyses.len());
    let mut shot = 0;
    let mut before: Option<(f64, u32)> = None;
    for a in &lighting.analyses {
        let (t, seg) = a.timing.map_or((0.0, 0), |t| (t.time, t.segment));
        if let Some((bt, bs)) = before {
            if bs != seg || cuts.iter().any(|&c| c > bt && c <= t) {
                shot += 1;
            }
        }
        before = Some((t, seg));
        out.push(shot);
    }
    out
}

/// The keys the levels are fitted on: in each shot its first and last key and the keys at
/// least [`FIT_SPACING`] seconds after the previous one chosen (every key of an untimed
/// track).
fn fitted_keys(lighting: &Lighting, shot: &[usize]) -> Vec<bool> {
    let n = lighting.analyses.len();
    let time = |k: usize| lighting.analyses[k].timing.map(|t| t.time);
    let mut chosen = vec![false; n];
    let mut last: Option<f64> = None;
    for k in 0..n {
        let first = k == 0 || shot[k] != shot[k - 1];
        let end = k + 1 == n || shot[k + 1] != shot[k];
        let due = match (time(k), last) {
            (Some(t), Some(l)) => t - l >= FIT_SPACING - 1e-9,
            _ => true,
        };
        if first || end || due {
            chosen[k] = true;
            last = time(k);
        }
    }
    chosen
}

/// Levels and readings for the keys of `track` that `which` picks (`None` for the others),
/// each warm-started from `warm[k]`, else its shot's first fitted key.
#[allow(clippy::too_many_arguments)]
fn fit_keys(
    preview: &Preview,
    lighting: &Lighting,
    track: &RigTrack,
    shot: &[usize],
    which: &[bool],
    warm: &[Option<Levels>],
    keep_ratio: &[bool],
    options: &FitOptions,
) -> Result<Vec<Option<(Levels, Reading)>>, FitError> {
    let mut out: Vec<Option<(Levels, Reading)>> = Vec::with_capacity(track.keys.len());
    // Each key starts from its shot's first key (fitted from scratch), so that the same
    // reference gives the same levels at every key of a shot.
    let mut shot_start: Option<(usize, Levels)> = None;
    for (k, ((_, rig), analysis)) in track.keys.iter().zip(&lighting.analyses).enumerate() {
        if !which[k] {
            out.push(None);
            continue;
        }
        let mut goal = Goal::of(analysis);
        // Where the search found that the ratio's steps turn the reading away, only the
        // exposure and the colours are fitted (the ratio's residual is still reported).
        if keep_ratio[k] {
            goal.ratio = None;
        }
        let first_of_shot = shot_start.filter(|(s, _)| *s == shot[k]).map(|(_, l)| l);
        let start = warm[k].or(first_of_shot).unwrap_or_default();
        let steps = if warm[k].is_some() || first_of_shot.is_some() {
            WARM_STEPS
        } else {
            super::LEVEL_STEPS
        };
        let basis = preview.basis(rig)?;
        let mut fitted = fit_levels(preview, &basis, &goal, start, options, steps)?;
        // Judged as a user judges it: the render read again as a reference.
        fitted.1.seen = seen_with(preview, &basis, &fitted.0, options)?;
        if first_of_shot.is_none() {
            shot_start = Some((shot[k], fitted.0));
        }
        out.push(Some(fitted));
    }
    Ok(out)
}

/// Every key's levels and reading: a fitted key keeps its own; a key between two fitted
/// keys of its shot takes their levels interpolated in log terms by time (by index without
/// times), and the reading of the nearer one.
fn between(
    fitted: Vec<Option<(Levels, Reading)>>,
    lighting: &Lighting,
    shot: &[usize],
) -> Vec<(Levels, Reading)> {
    let n = fitted.len();
    let at = |k: usize| lighting.analyses[k].timing.map_or(k as f64, |t| t.time);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        if let Some(f) = &fitted[k] {
            out.push(f.clone());
            continue;
        }
        let before = (0..k)
            .rev()
            .find(|&j| fitted[j].is_some() && shot[j] == shot[k]);
        let after = (k + 1..n).find(|&j| fitted[j].is_some() && shot[j] == shot[k]);
        let (a, b) = match (before, after) {
            (Some(a), Some(b)) => (a, b),
            (Some(a), None) => (a, a),
            (None, Some(b)) => (b, b),
            // Every shot's first key is fitted, so this does not happen; stay defined.
            (None, None) => match (0..n).find(|&j| fitted[j].is_some()) {
                Some(j) => (j, j),
                None => continue,
            },
        };
        let (Some((la, ra)), Some((lb, rb))) = (&fitted[a], &fitted[b]) else {
            continue;
        };
        let span = at(b) - at(a);
        let w = if span > 1e-12 {
            ((at(k) - at(a)) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mix = |x: f64, y: f64| (x.max(1e-9).ln() * (1.0 - w) + y.max(1e-9).ln() * w).exp();
        let levels = Levels {
            gain: mix(la.gain, lb.gain),
            fill: mix(la.fill, lb.fill),
            back: mix(la.back, lb.back),
            scene: mix(la.scene, lb.scene),
            colour: super::normalise([0, 1, 2].map(|i| mix(la.colour[i], lb.colour[i]))),
        };
        out.push((levels, if w <= 0.5 { ra.clone() } else { rb.clone() }));
    }
    out
}

/// Centred mean over the shot of `values` (index k uses keys k-2..=k+2 of its shot).
fn smooth(values: &[f64], shot: &[usize]) -> Vec<f64> {
    (0..values.len())
        .map(|k| {
            let lo = k.saturating_sub(SMOOTH_HALF);
            let hi = (k + SMOOTH_HALF).min(values.len() - 1);
            let same: Vec<f64> = (lo..=hi)
                .filter(|&j| shot[j] == shot[k])
                .map(|j| values[j])
                .collect();
            same.iter().sum::<f64>() / same.len() as f64
        })
        .collect()
}

fn smooth_levels(levels: &[Levels], shot: &[usize]) -> Vec<Levels> {
    let log = |f: &dyn Fn(&Levels) -> f64| {
        smooth(
            &levels
                .iter()
                .map(|l| f(l).max(1e-9).ln())
                .collect::<Vec<_>>(),
            shot,
        )
        .into_iter()
        .map(f64::exp)
        .collect::<Vec<_>>()
    };
    let gain = log(&|l| l.gain);
    let fill = log(&|l| l.fill);
    let back = log(&|l| l.back);
    let scene = log(&|l| l.scene);
    let c: Vec<Vec<f64>> = (0..3).map(|i| log(&|l| l.colour[i])).collect();
    (0..levels.len())
        .map(|k| Levels {
            gain: gain[k],
            fill: fill[k],
            back: back[k],
            scene: scene[k],
            colour: super::normalise([c[0][k], c[1][k], c[2][k]]),
        })
        .collect()
}

/// Per shot, what the direction search found on the shot's middle key: the turn (degrees,
/// image plane) from the key's goal angle to its control, the control's off-axis angle, and
/// the levels it was judged at.
#[derive(Debug, Clone, Copy)]
struct Correction {
    turn: f64,
    off_axis: f64,
    levels: Levels,
    /// The fill, back and scene levels the search found are kept (the ratio's steps would
    /// turn the reading away: [`super::finish`]).
    keep_ratio: bool,
}

/// The direction search of a still ([`super::search`]) on the middle key of each shot.
/// `None` for a shot whose middle key has no light reading, or whose SPICE placement
/// already reads right from the reference's own direction.
fn corrections(
    preview: &Preview,
    lighting: &Lighting,
    goals: &[Goal],
    shot: &[usize],
    place_key: &Place<'_>,
    options: &FitOptions,
    steps: &mut u32,
) -> Result<Vec<Option<Correction>>, FitError> {
    let shots = shot.last().map_or(0, |s| s + 1);
    let mut out = Vec::with_capacity(shots);
    for s in 0..shots {
        let keys: Vec<usize> = (0..shot.len()).filter(|&k| shot[k] == s).collect();
        let Some(&k) = keys.get(keys.len() / 2) else {
            out.push(None);
            continue;
        };
        let (goal, analysis) = (&goals[k], &lighting.analyses[k]);
        let Some(goal_theta) = goal.theta else {
            out.push(None);
            continue;
        };
        let place_from = |control: Option<[f64; 3]>| match control {
            Some(c) => place_key(&controlled(analysis, c)),
            None => place_key(analysis),
        };
        let Some(mut best) = super::spice_start(preview, goal, &place_from, options)? else {
            out.push(None);
            continue;
        };
        *steps += 1;
        if best.cost > super::GOOD_ENOUGH {
            search(
                preview,
                goal,
                goal_theta,
                options,
                &place_from,
                &mut best,
                steps,
            )?;
        }
        let Some(control) = best.control else {
            out.push(None);
            continue;
        };
        let (levels, _) = super::finish(preview, goal, &best, options)?;
        let (t, off_axis) = angles(control);
        let same = |a: &Levels, b: &Levels| (a.fill, a.back, a.scene) == (b.fill, b.back, b.scene);
        out.push(Some(Correction {
            turn: wrap(t - goal_theta),
            off_axis,
            levels,
            keep_ratio: same(&levels, &best.levels),
        }));
    }
    Ok(out)
}

/// The sum over the keys of the direction residual, each key's render read as a new
/// reference (a key read as nothing counts 180 degrees).
fn total_direction(fitted: &[Option<(Levels, Reading)>], goals: &[Goal]) -> f64 {
    fitted
        .iter()
        .zip(goals)
        .map(|(f, g)| match (f, g.theta) {
            (Some((_, r)), Some(_)) => residuals(g, r).direction.unwrap_or(180.0),
            _ => 0.0,
        })
        .sum()
}

/// Fit a placed track (see the module docs). `place` places the whole track; `place_key`
/// one analysis alone, as a still (for the direction search on each shot's middle key).
/// Returns the fitted track, each key with its [`crate::rig::RigFit`].
pub fn fit_track(
    preview: &Preview,
    lighting: &Lighting,
    place: &PlaceTrack<'_>,
    place_key: &Place<'_>,
    options: &FitOptions,
) -> Result<RigTrack, FitError> {
    let started = Instant::now();
    let shot = shots(lighting);
    let n = lighting.analyses.len();
    let first = place(lighting)?;
    if first.keys.len() != n {
        return Ok(first);
    }
    let goals: Vec<Goal> = lighting.analyses.iter().map(Goal::of).collect();
    let mut steps = 0u32;
    let which = fitted_keys(lighting, &shot);
    let pass1 = fit_keys(
        preview,
        lighting,
        &first,
        &shot,
        &which,
        &vec![None; n],
        &vec![false; n],
        options,
    )?;
    // The direction search on each shot's middle key; its turn and off-axis angle steer
    // every key of the shot, and the whole track is placed again from those controls, so
    // the planner's turn limits hold.
    let found = corrections(
        preview, lighting, &goals, &shot, place_key, options, &mut steps,
    )?;
    let mut controlled_lighting = lighting.clone();
    let mut any = false;
    for (k, a) in controlled_lighting.analyses.iter_mut().enumerate() {
        if let (Some(c), Some(t)) = (found[shot[k]], goals[k].theta) {
            *a = controlled(a, from_angles(t + c.turn, c.off_axis));
            any = true;
        }
    }
    let second = if any {
        place(&controlled_lighting).ok()
    } else {
        None
    };
    let (track, fitted) = match second {
        Some(second) if second.keys.len() == n => {
            // Warm from the levels the search finished with on the shot's middle key (from
            // the first pass where the shot was not searched).
            let warm: Vec<Option<Levels>> = (0..n)
                .map(|k| {
                    found[shot[k]]
                        .map(|c| c.levels)
                        .or(pass1[k].as_ref().map(|f| f.0))
                })
                .collect();
            let keep: Vec<bool> = (0..n)
                .map(|k| found[shot[k]].is_some_and(|c| c.keep_ratio))
                .collect();
            let pass2 = fit_keys(
                preview, lighting, &second, &shot, &which, &warm, &keep, options,
            )?;
            // Keep the placement whose renders read closer to the references overall.
            if total_direction(&pass2, &goals) <= total_direction(&pass1, &goals) {
                (second, pass2)
            } else {
                (first, pass1)
            }
        }
        _ => (first, pass1),
    };
    steps += 2;
    let fitted = between(fitted, lighting, &shot);
    let levels = smooth_levels(&fitted.iter().map(|(l, _)| *l).collect::<Vec<_>>(), &shot);
    let mut out = track.clone();
    for (k, (_, rig)) in out.keys.iter_mut().enumerate() {
        let mut r = apply(rig, &levels[k], &options.fixed);
        r.fit = Some(report(
            &goals[k],
            &fitted[k].1,
            &levels[k],
            options,
            preview,
            steps,
            started,
        ));
        *rig = r;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::Timing;

    /// A clip's lighting: the default still's analysis at `times` (seconds), a new segment
    /// from each time in `cuts_at`.
    fn clip(times: &[f64], cuts_at: &[f64]) -> Lighting {
        let mut l = crate::analyse(
            &crate::Reference::Default,
            &crate::AnalyseOptions::default(),
        )
        .expect("the default still analyses")
        .lighting;
        let a = l.analyses[0].clone();
        l.analyses = times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut a = a.clone();
                a.timing = Some(Timing {
                    time: t,
                    delta_time: 0.1,
                    frame: i as u64,
                    interpolated: false,
                    segment: cuts_at.iter().filter(|&&c| c <= t).count() as u32,
                });
                a
            })
            .collect();
        l
    }

    #[test]
    fn the_fitted_keys_are_each_shots_ends_and_every_half_second() {
        // 24 fps for 2 s, a cut at 1.25 s.
        let times: Vec<f64> = (0..48).map(|i| i as f64 / 24.0).collect();
        let l = clip(&times, &[1.25]);
        let shot = shots(&l);
        let which = fitted_keys(&l, &shot);
        let chosen: Vec<usize> = (0..48).filter(|&k| which[k]).collect();
        // Shot 0: frames 0..=29 (t < 1.25): 0, 12 (0.5 s), 24 (1.0 s), 29 (its last).
        // Shot 1: 30 (its first), 42 (0.5 s later), 47 (the last).
        assert_eq!(chosen, vec![0, 12, 24, 29, 30, 42, 47]);
    }

    #[test]
    fn keys_between_take_the_levels_interpolated_in_log_terms_within_their_shot() {
        let l = clip(&[0.0, 0.25, 0.5, 1.0, 1.5], &[1.0]);
        let shot = shots(&l);
        assert_eq!(shot, vec![0, 0, 0, 1, 1]);
        let reading = |ev: f64| Reading {
            light: l.analyses[0].light.expect("the default still has a light"),
            frame_ev: ev,
            rig_on_subject: 1.0,
            scene_on_subject: 0.0,
            seen: None,
        };
        let at = |gain: f64, red: f64| Levels {
            gain,
            colour: [red, 1.0, 1.0],
            ..Levels::default()
        };
        let fitted = vec![
            Some((at(1.0, 1.0), reading(-1.0))),
            None,
            Some((at(4.0, 0.25), reading(1.0))),
            // The next shot's first key: nothing leaks across the cut.
            Some((at(100.0, 1.0), reading(5.0))),
            None,
        ];
        let all = between(fitted, &l, &shot);
        // Halfway in time between gains 1 and 4: 2 (the geometric mean), red 0.5.
        assert!((all[1].0.gain - 2.0).abs() < 1e-9, "{}", all[1].0.gain);
        assert!(
            (all[1].0.colour[0] - 0.5).abs() < 1e-9,
            "{:?}",
            all[1].0.colour
        );
        // After the shot's last fitted key: its levels and reading.
        assert!((all[4].0.gain - 100.0).abs() < 1e-9);
        assert_eq!(all[4].1.frame_ev, 5.0);
        // The fitted keys keep their own.
        assert_eq!(all[2].0.gain, 4.0);
        assert_eq!(all[0].1.frame_ev, -1.0);
    }
}
