//! The fit of a clip's track: per key, warm-started from the first key of its shot (so the
//! same reference gives the same levels), then made continuous inside each shot (jumps only at
//! cuts, as the track's own smoothness rules say).
//!
//! 1. The track is placed as SPICE places it; each key's rig is rendered once per light and
//!    its levels and colours fitted ([`super::fit_levels`]), starting from the first key
//!    in its shot.
//! 2. Each key's control direction is turned by its residual (the residuals smoothed over
//!    the shot first), and the whole track is placed again from the controlled analyses,
//!    so the planner's turn limits still hold; the levels are fitted again, warm.
//! 3. The levels are smoothed over each shot (a centred mean of 5 keys, in log terms) and
//!    applied.

use std::time::Instant;

use super::{
    apply, controlled, fit_levels, report, residuals, steer, FitError, FitOptions, Goal, Levels,
    Preview, Reading,
};
use crate::protocol::Lighting;
use crate::rig::RigTrack;

/// A placement function for tracks: the keyed rig for a light document.
pub type PlaceTrack<'a> = dyn Fn(&Lighting) -> Result<RigTrack, crate::spice::SpiceError> + 'a;

/// Level steps of a key warm-started from its shot's first key.
const WARM_STEPS: usize = 4;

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

/// Levels and readings for every key of `track`, each warm-started from `start(k)`.
fn fit_keys(
    preview: &Preview,
    lighting: &Lighting,
    track: &RigTrack,
    shot: &[usize],
    warm: &[Option<Levels>],
    options: &FitOptions,
) -> Result<Vec<(Levels, Reading)>, FitError> {
    let mut out: Vec<(Levels, Reading)> = Vec::with_capacity(track.keys.len());
    // Each key starts from its shot's first key (fitted from scratch), so that the same
    // reference gives the same levels at every key of a shot.
    let mut shot_start: Option<(usize, Levels)> = None;
    for (k, ((_, rig), analysis)) in track.keys.iter().zip(&lighting.analyses).enumerate() {
        let goal = Goal::of(analysis);
        let first_of_shot = shot_start.filter(|(s, _)| *s == shot[k]).map(|(_, l)| l);
        let start = warm[k].or(first_of_shot).unwrap_or_default();
        let steps = if warm[k].is_some() || first_of_shot.is_some() {
            WARM_STEPS
        } else {
            super::LEVEL_STEPS
        };
        let basis = preview.basis(rig)?;
        let fitted = fit_levels(preview, &basis, &goal, start, options, steps)?;
        if first_of_shot.is_none() {
            shot_start = Some((shot[k], fitted.0));
        }
        out.push(fitted);
    }
    Ok(out)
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

/// Fit a placed track (see the module docs). Returns the fitted track, each key with its
/// [`crate::rig::RigFit`].
pub fn fit_track(
    preview: &Preview,
    lighting: &Lighting,
    place: &PlaceTrack<'_>,
    options: &FitOptions,
) -> Result<RigTrack, FitError> {
    let started = Instant::now();
    let shot = shots(lighting);
    let n = lighting.analyses.len();
    let first = place(lighting)?;
    if first.keys.len() != n {
        return Ok(first);
    }
    let pass1 = fit_keys(preview, lighting, &first, &shot, &vec![None; n], options)?;
    // Turn each key's control by its residual, smoothed over the shot.
    let goals: Vec<Goal> = lighting.analyses.iter().map(Goal::of).collect();
    let steered: Vec<Option<[f64; 3]>> = goals
        .iter()
        .zip(&pass1)
        .map(|(g, (_, r))| {
            // A reading too unsure to steer by leaves the key where the goal puts it.
            g.direction
                .filter(|_| r.light.confidence.direction >= super::MIN_READ_CONFIDENCE)
                .map(|d| steer(d, d, r.light.direction, r.light.confidence.direction))
        })
        .collect();
    let mut comps: Vec<Vec<f64>> = (0..3).map(|_| Vec::with_capacity(n)).collect();
    for (k, s) in steered.iter().enumerate() {
        let v = s.or(goals[k].direction).unwrap_or([0.0, 0.0, 1.0]);
        for i in 0..3 {
            comps[i].push(v[i]);
        }
    }
    let smoothed: Vec<Vec<f64>> = comps.iter().map(|c| smooth(c, &shot)).collect();
    let mut controlled_lighting = lighting.clone();
    for (k, a) in controlled_lighting.analyses.iter_mut().enumerate() {
        if goals[k].direction.is_some() {
            let v = [smoothed[0][k], smoothed[1][k], smoothed[2][k]];
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if len > 1e-9 {
                *a = controlled(a, v.map(|c| c / len));
            }
        }
    }
    let (track, fitted) = match place(&controlled_lighting) {
        Ok(second) if second.keys.len() == n => {
            let warm: Vec<Option<Levels>> = pass1.iter().map(|(l, _)| Some(*l)).collect();
            let pass2 = fit_keys(preview, lighting, &second, &shot, &warm, options)?;
            // Keep the placement whose direction residuals are smaller overall.
            let total = |p: &[(Levels, Reading)]| -> f64 {
                p.iter()
                    .zip(&goals)
                    .map(|((_, r), g)| residuals(g, r).direction.unwrap_or(0.0))
                    .sum()
            };
            if total(&pass2) <= total(&pass1) {
                (second, pass2)
            } else {
                (first, pass1)
            }
        }
        _ => (first, pass1),
    };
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
            2,
            started,
        ));
        *rig = r;
    }
    Ok(out)
}
