//! The lights' size: how soft the shadows are, fitted so that the render's hardness reads
//! like the reference's (`docs/placement.md`, "The lights' size").
//!
//! The hardness is read on shadow edges a few of the analyser's working pixels wide
//! ([`crate::analysis::shading`]), so the previews of the other stages, a few hundred pixels
//! wide with one sample each, read every light as hard. This stage renders the fitted rig at
//! the analyser's working width ([`analysis::WORKING_SIDE`]): once with the scene's own
//! lights (as fitted), then the rig's lights at each size tried, inside the subject's box
//! only, and reads the hardness there as a reference's is read.
//!
//! The size is searched as one **angular diameter seen from the target** (degrees) for every
//! rig light but a directional one, each at its own distance, from a point to
//! [`MAX_LIGHT_ANGLE`]. One angle for the rig, not one for the key alone: a hard fill's
//! shadow edges read as hard as a hard key's, and in practice a soft key goes with a soft
//! fill. The hardness falls as the angle grows, so false position on the angle finds it in
//! a few renders. The levels do not change: a light's level is its illuminance at the
//! target, and a disk's on its axis is a point's of the same intensity.
//!
//! What a render can read is bounded by the scene: the creases and silhouettes inside a
//! character are sharp whatever the light, so on the bundled bust the largest light reads
//! about 0.8. A reference softer than that gets the largest light, and the residual says
//! by how much it falls short.

use crate::analysis::{self, SubjectSpec};
use crate::render::{self, Light, RenderOptions};
use crate::rig::{sized, Rig};

use super::{FitError, Preview};

pub use crate::rig::MAX_LIGHT_ANGLE;

/// Below this hardness confidence the reference's hardness is not aimed at: the lights stay
/// points, as SPICE places them.
pub const MIN_HARDNESS_CONFIDENCE: f64 = 0.5;

/// A hardness read within this of the goal is met.
const TOLERANCE: f64 = 0.03;

/// Renders of the lights beyond the first (the points) the search may take.
const MAX_TRIES: u32 = 4;

/// Pixels round the subject's box the sized lights are rendered on (its edges' gradients at the
/// analyser's coarse scale reach this far).
const MARGIN: u32 = 12;

/// The view the size is fitted on: the scene camera's at the analyser's working width.
#[derive(Debug)]
pub(crate) struct SizeView {
    surfaces: render::Surfaces,
    options: RenderOptions,
}

/// The light size the search chose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSize {
    /// Angular diameter of each sized light seen from its target, degrees (0: a point).
    pub angle: f64,
    /// The hardness the render reads with it.
    pub hardness: f64,
    /// Renders of the rig's lights made.
    pub renders: u32,
}

impl Preview {
    fn size_view(&self) -> Result<&SizeView, FitError> {
        if let Some(v) = self.size_view.get() {
            return Ok(v);
        }
        let (w, h) = (self.options.width.max(1), self.options.height.max(1));
        let width = analysis::WORKING_SIDE.max(w);
        let height = ((f64::from(h) * f64::from(width) / f64::from(w)).round() as u32).max(3);
        let options = RenderOptions {
            width,
            height,
            ..self.options.clone()
        };
        let surfaces = render::Surfaces::new(&self.scene, &self.camera, &options)?;
        Ok(self
            .size_view
            .get_or_init(|| SizeView { surfaces, options }))
    }
}

/// Fit the size of `rig`'s lights (its levels already applied; `scene_factor` on the scene's
/// own lights) so that the render reads `goal`'s hardness. `None` where the render shows no
/// subject to read the hardness on.
pub(crate) fn fit_light_size(
    preview: &Preview,
    rig: &Rig,
    scene_factor: f64,
    goal: f64,
) -> Result<Option<LightSize>, FitError> {
    let view = preview.size_view()?;
    let (w, h) = (view.options.width, view.options.height);
    let lit = |lights: &[Light], surfaces: &render::Surfaces| {
        render::render_lit_on(&preview.scene, surfaces, lights, &view.options)
            .map(|f| f.pixels().to_vec())
    };
    let (sized_lights, rest): (Vec<_>, Vec<_>) = rig.lights.iter().cloned().partition(sized);
    if sized_lights.is_empty() {
        return Ok(None);
    }
    let mut rest_lights = render::lights_for(
        &[],
        &Rig {
            lights: rest,
            ..rig.clone()
        },
    );
    rest_lights.extend(preview.own_lights.iter().map(|l| Light {
        intensity: l.intensity * scene_factor as f32,
        ..l.clone()
    }));
    let rest = if rest_lights.is_empty() {
        vec![[0.0f32; 3]; (w * h) as usize]
    } else {
        lit(&rest_lights, &view.surfaces)?
    };
    let sized_rig = Rig {
        lights: sized_lights,
        ..rig.clone()
    };
    // Exposed and tone mapped as the previews are.
    let tone = |sized: &[[f32; 3]]| super::picture(preview, sized, &rest);
    // The points over the whole view: where the subject is.
    let mut frame = lit(&render::lights_for(&[], &sized_rig), &view.surfaces)?;
    let first = analysis::light_on_linear(&tone(&frame), w, h, &SubjectSpec::Auto)?;
    if first.confidence.subject <= 0.0 || first.subject.w < 1.0 || first.subject.h < 1.0 {
        return Ok(None);
    }
    let b = first.subject;
    let window = [
        (b.x as u32).saturating_sub(MARGIN),
        (b.y as u32).saturating_sub(MARGIN),
        ((b.x + b.w).ceil() as u32 + MARGIN).min(w),
        ((b.y + b.h).ceil() as u32 + MARGIN).min(h),
    ];
    let spec = SubjectSpec::Box {
        x: (b.x as u32).min(w - 1),
        y: (b.y as u32).min(h - 1),
        w: (b.w.round() as u32).clamp(1, w - (b.x as u32).min(w - 1)),
        h: (b.h.round() as u32).clamp(1, h - (b.y as u32).min(h - 1)),
    };
    let part = view.surfaces.window(window);
    let mut renders = 1;
    let mut hardness_at = |angle: f64| -> Result<f64, FitError> {
        let lights = render::lights_for(&[], &sized_rig.with_light_angle(angle));
        if angle > 0.0 {
            let pixels = lit(&lights, &part)?;
            let pw = part.width() as usize;
            for (r, row) in pixels.chunks_exact(pw.max(1)).enumerate() {
                let at = (window[1] as usize + r) * w as usize + window[0] as usize;
                frame[at..at + pw].copy_from_slice(row);
            }
            renders += 1;
        }
        Ok(analysis::light_on_linear(&tone(&frame), w, h, &spec)?.hardness)
    };
    let h0 = hardness_at(0.0)?;
    if h0 - goal <= TOLERANCE {
        return Ok(Some(LightSize {
            angle: 0.0,
            hardness: h0,
            renders,
        }));
    }
    let h_max = hardness_at(MAX_LIGHT_ANGLE)?;
    if goal - h_max <= TOLERANCE {
        return Ok(Some(LightSize {
            angle: MAX_LIGHT_ANGLE,
            hardness: h_max,
            renders,
        }));
    }
    // False position on the angle between the point and the largest key, Illinois-style.
    let (mut lo, mut hi) = ((0.0, h0), (MAX_LIGHT_ANGLE, h_max));
    let mut best = if (h0 - goal).abs() < (h_max - goal).abs() {
        lo
    } else {
        hi
    };
    let mut side = 0;
    // The largest light took one of the tries.
    for _ in 1..MAX_TRIES {
        let x = if lo.1 > hi.1 {
            (lo.0 + (lo.1 - goal) * (hi.0 - lo.0) / (lo.1 - hi.1)).clamp(lo.0, hi.0)
        } else {
            0.5 * (lo.0 + hi.0)
        };
        let hx = hardness_at(x)?;
        if (hx - goal).abs() < (best.1 - goal).abs() {
            best = (x, hx);
        }
        if (hx - goal).abs() <= TOLERANCE {
            break;
        }
        if hx > goal {
            lo = (x, hx);
            if side == -1 {
                hi.1 = 0.5 * (hi.1 + goal);
            }
            side = -1;
        } else {
            hi = (x, hx);
            if side == 1 {
                lo.1 = 0.5 * (lo.1 + goal);
            }
            side = 1;
        }
    }
    Ok(Some(LightSize {
        angle: best.0,
        hardness: best.1,
        renders,
    }))
}
