//! Stage "fit": SAIL's runtime adaptation, with our own renderer. After SPICE
//! places a rig, preview renders of the user's scene from its camera are read by the
//! analyser's own light reading (stages 10-12, [`crate::analysis::light_on_linear`]) on the
//! character, and the rig is moved until the render reads like the reference
//! (`docs/placement.md`, "The fit").
//!
//! What is fitted, and how (each against the reference's reading, the **goal**, which the
//! tweaks have already changed: a tweak is a goal, never a parameter the fit then undoes):
//!
//! * **Direction.** The key's direction is the planner's input: the fit re-plans the rig
//!   from *control* directions (so SPICE's rules hold at every try: lights out of frame,
//!   outside geometry, aimed at the character), reads each preview as a new reference is
//!   read (the whole analyser, subject found automatically), and keeps the control whose
//!   render reads closest to the goal's image-plane angle: a ring of controls round the
//!   view axis, then halving steps round the best ([`fit_still`]). A clip's keys are turned
//!   by their residuals instead ([`track`]).
//! * **Levels and colours** need no new render: light adds linearly, so each rig light is
//!   rendered once alone, in white, and every try is a weighted sum of those frames, tone
//!   mapped as `elum render` maps them (EV 0, ACES) and read again.
//!   * the exposure: one gain on every rig light so that the frame's mean linear
//!     luminance is the reference's (solved by bisection);
//!   * the key/fill ratio: the fill's level, then, when the fill is already out and the
//!     render is still too flat, the back light's and (with [`SceneLights::Fit`]) the
//!     scene's own lights';
//!   * the colours: one correction on the rig's colours (all but those a tweak fixed) so
//!     that the render's light colour (grey-edge, as read on the reference) is the goal's.
//! * **The lights' size**, for the hardness: the rig's lights become disks of one angular
//!   size seen from their targets, searched on renders at the analyser's working width
//!   ([`size`]), where a shadow edge's width can be read.
//!
//! Units: directions in the analyser's camera coordinates (x right, y up, z towards the
//! viewer); angles in degrees; levels as factors on the placed rig's lux; EV as log2.

use std::time::Instant;

use rayon::prelude::*;

use crate::analysis::{self, SubjectSpec};
use crate::protocol::{Analysis, Setup, SubjectLight};
use crate::render::{self, Light, RenderOptions, RenderScene, ToneMapping};
use crate::rig::{Rig, RigFit, Role};

pub mod size;
pub mod track;

/// What the fit does with the scene's own lights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SceneLights {
    /// Scale them by one shared factor with the rig (the exposure), and lower them when
    /// they alone keep the character flatter than the reference.
    #[default]
    Fit,
    /// Leave them as they are.
    Keep,
    /// Turn them off (factor 0).
    Off,
}

impl SceneLights {
    /// `fit`, `keep` or `off`.
    pub fn parse(s: &str) -> Option<SceneLights> {
        match s {
            "fit" => Some(SceneLights::Fit),
            "keep" => Some(SceneLights::Keep),
            "off" => Some(SceneLights::Off),
            _ => None,
        }
    }
}

/// Colours a tweak fixed (linear RGB): the fit keeps them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FixedColours {
    /// The key's (and cross keys') colour, linear RGB in [0, 1]; `None`: the fit sets it.
    pub key: Option<[f64; 3]>,
    /// The fill's colour, linear RGB in [0, 1]; `None`: the fit sets it.
    pub fill: Option<[f64; 3]>,
    /// The back light's colour, linear RGB in [0, 1]; `None`: the fit sets it.
    pub back: Option<[f64; 3]>,
}

impl FixedColours {
    fn of(&self, role: Role) -> Option<[f64; 3]> {
        match role {
            Role::Key | Role::CrossKey => self.key,
            Role::Fill => self.fill,
            Role::Back => self.back,
            Role::Additional => None,
        }
    }
}

/// How the fit runs.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Preview size in pixels (the scene camera's view; default 192 × 108).
    pub width: u32,
    /// Preview height in pixels (default 108).
    pub height: u32,
    /// The direction search's refinement rounds for a still (default 4: steps of 15°,
    /// 7.5°, 3.75° and 1.9° round the best control). A count, not a clock: the same input
    /// gives the same rig on any machine.
    pub iterations: u32,
    /// What the fit does with the scene's own lights (default: fit them with the rig).
    pub scene_lights: SceneLights,
    /// Colours a tweak fixed, which the fit keeps.
    pub fixed: FixedColours,
    /// Fit the lights' size to the reference's hardness ([`size`]; off by default: the
    /// hardness read on this renderer's pictures barely follows the size, see
    /// `docs/placement.md`, "The lights' size").
    pub light_size: bool,
}

impl FitOptions {
    /// The studio's draft while a slider moves: previews of 128 × 72 pixels and two
    /// refinement rounds (steps of 15° and 7.5°), about half the default's cost. The whole
    /// fit follows when the slider rests.
    pub fn draft() -> FitOptions {
        FitOptions {
            width: DRAFT_SIZE.0,
            height: DRAFT_SIZE.1,
            iterations: 2,
            light_size: false,
            ..FitOptions::default()
        }
    }
}

/// The draft fit's preview size, pixels ([`FitOptions::draft`]).
pub const DRAFT_SIZE: (u32, u32) = (128, 72);

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            width: 192,
            height: 108,
            iterations: 4,
            scene_lights: SceneLights::Fit,
            fixed: FixedColours::default(),
            light_size: false,
        }
    }
}

/// What went wrong; the caller names the scene.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A preview render failed.
    #[error("{0}")]
    Render(#[from] render::RenderError),
    /// The placement failed while the rig was moved.
    #[error("{0}")]
    Placement(#[from] crate::spice::SpiceError),
    /// A preview's reading failed.
    #[error("{0}")]
    Analysis(#[from] analysis::AnalysisError),
}

/// The reference's light as the fit aims at it; `None` where the reading is too unsure to
/// aim at (the placement's own rule stays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Unit vector towards the key, camera coordinates.
    pub direction: Option<[f64; 3]>,
    /// The reference's image-plane angle of the light (degrees, as
    /// [`SubjectLight::theta`]), read on the subject or, where its shading said too little,
    /// the paper's θ: what a render of the rig, read again, should show. `None` only
    /// without a light reading.
    pub theta: Option<f64>,
    /// Lit side over shadow side on the subject (three-point only).
    pub ratio: Option<f64>,
    /// The ratio was asked for (a tweak: confidence 1), not only read: the fit keeps it
    /// even where it turns the direction the render reads.
    pub ratio_asked: bool,
    /// log2 of the frame's mean linear luminance over 0.18.
    pub frame_ev: Option<f64>,
    /// The light's colour, linear RGB.
    pub rgb: Option<[f64; 3]>,
    /// How hard the key is, [0, 1] (the key's size is fitted to it).
    pub hardness: Option<f64>,
}

/// Below this colour confidence the reference's light colour is not aimed at.
pub const MIN_COLOUR_CONFIDENCE: f64 = 0.1;

impl Goal {
    /// The goal an analysis (tweaks applied) sets.
    pub fn of(analysis: &Analysis) -> Goal {
        let Some(l) = &analysis.light else {
            return Goal {
                direction: None,
                theta: None,
                ratio: None,
                ratio_asked: false,
                frame_ev: None,
                rgb: None,
                hardness: None,
            };
        };
        let finite3 = |v: [f64; 3]| v.iter().all(|c| c.is_finite());
        let direction = ((!l.fallback || analysis.direction.dominant) && finite3(l.direction))
            .then_some(l.direction);
        let ratio = match analysis.setup {
            Setup::ThreePoint { .. }
                if l.confidence.key_fill_ratio >= crate::spice::shaping::MIN_RATIO_CONFIDENCE
                    && l.key_fill_ratio.is_finite() =>
            {
                Some(l.key_fill_ratio.max(1.0))
            }
            _ => None,
        };
        Goal {
            direction,
            theta: finite3(l.direction).then(|| l.theta()),
            ratio,
            ratio_asked: ratio.is_some() && l.confidence.key_fill_ratio >= 1.0,
            frame_ev: l.frame_level_ev.is_finite().then_some(l.frame_level_ev),
            rgb: (finite3(l.rgb) && l.confidence.colour >= MIN_COLOUR_CONFIDENCE).then_some(l.rgb),
            hardness: (l.hardness.is_finite()
                && l.confidence.hardness >= size::MIN_HARDNESS_CONFIDENCE)
                .then_some(l.hardness.clamp(0.0, 1.0)),
        }
    }
}

/// The levels and colours the fit sets on a placed rig: factors on SPICE's levels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levels {
    /// On every rig light (the exposure).
    pub gain: f64,
    /// On the fill, beside the gain.
    pub fill: f64,
    /// On the back light, beside the gain.
    pub back: f64,
    /// On the scene's own lights (beside the gain with [`SceneLights::Fit`]).
    pub scene: f64,
    /// On the rig's colours (each channel; the largest channel of each light stays 1).
    pub colour: [f64; 3],
}

impl Default for Levels {
    fn default() -> Self {
        Levels {
            gain: 1.0,
            fill: 1.0,
            back: 1.0,
            scene: 1.0,
            colour: [1.0; 3],
        }
    }
}

/// The fitted rig's lights with `levels` applied.
pub fn apply(rig: &Rig, levels: &Levels, fixed: &FixedColours) -> Rig {
    let mut out = rig.clone();
    for l in &mut out.lights {
        let g = levels.gain * role_factor(l.role, levels);
        l.illuminance *= g;
        l.intensity *= g;
        l.colour = match fixed.of(l.role) {
            Some(c) => c,
            None => normalise([
                l.colour[0] * levels.colour[0],
                l.colour[1] * levels.colour[1],
                l.colour[2] * levels.colour[2],
            ]),
        };
    }
    out
}

fn role_factor(role: Role, levels: &Levels) -> f64 {
    match role {
        Role::Fill => levels.fill,
        Role::Back => levels.back,
        _ => 1.0,
    }
}

fn normalise(c: [f64; 3]) -> [f64; 3] {
    crate::spice::shaping::normalise(c)
}

/// The scene, camera and character mask the previews share: made once per scene.
#[derive(Debug, Clone)]
pub struct Preview {
    scene: RenderScene,
    /// What the scene camera's pixel centres see (the preview's one sample each).
    surfaces: render::Surfaces,
    /// Single-light frames rendered already ([`Preview::basis`]), shared by its clones.
    frames: std::sync::Arc<FrameCache>,
    options: RenderOptions,
    /// The character's pixels (the subject the render is read on).
    subject: SubjectSpec,
    /// Index of each subject pixel, for level sums.
    subject_pixels: Vec<usize>,
    /// The scene's own lights alone, in linear cd/m² (`None` without lights).
    scene_frame: Option<Vec<[f32; 3]>>,
    /// The scene's own lights (as the file has them).
    own_lights: Vec<Light>,
    /// The scene camera.
    camera: render::Camera,
    /// The view the key's size is fitted on ([`size`]), made at its first use.
    size_view: std::sync::Arc<std::sync::OnceLock<size::SizeView>>,
    tone: ToneMapping,
}

impl Preview {
    /// Prepare previews of `scene` (its own lights in place, no rig) through its active
    /// camera, read on the pixels whose first hit lies inside `character` (world bounds,
    /// metres). `None` when the character covers fewer than 12 preview pixels.
    pub fn new(
        scene: &RenderScene,
        character: ([f32; 3], [f32; 3]),
        options: &FitOptions,
    ) -> Result<Option<Preview>, FitError> {
        Self::of(std::borrow::Cow::Borrowed(scene), character, options)
    }

    /// As [`Preview::new`], keeping `scene` itself rather than a copy (a big scene's
    /// geometry is then held once, not twice).
    pub fn from_scene(
        scene: RenderScene,
        character: ([f32; 3], [f32; 3]),
        options: &FitOptions,
    ) -> Result<Option<Preview>, FitError> {
        Self::of(std::borrow::Cow::Owned(scene), character, options)
    }

    fn of(
        scene: std::borrow::Cow<RenderScene>,
        character: ([f32; 3], [f32; 3]),
        options: &FitOptions,
    ) -> Result<Option<Preview>, FitError> {
        let render_options = RenderOptions {
            width: options.width,
            height: options.height,
            samples: 1,
            adaptive: false,
            shadows: true,
            soft_shadow_radius: 0.0,
            bounces: 0,
            ..RenderOptions::default()
        };
        let camera = render::choose_camera(&scene, &render_options)?;
        // The camera rays are traced once: every preview lights the same surfaces.
        let surfaces = render::Surfaces::new(&scene, &camera, &render_options)?;
        let (lo, hi) = character;
        let pad: Vec<f32> = (0..3)
            .map(|i| 0.02 * (hi[i] - lo[i]).abs() + 1e-3)
            .collect();
        let mask: Vec<bool> = surfaces
            .positions()
            .map(|h| {
                h.is_some_and(|p| (0..3).all(|i| p[i] >= lo[i] - pad[i] && p[i] <= hi[i] + pad[i]))
            })
            .collect();
        let subject_pixels: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
        if subject_pixels.len() < 12 {
            return Ok(None);
        }
        let mut unlit = scene.into_owned();
        let own = std::mem::take(&mut unlit.lights);
        // Lit by the scene's own lights: the lights are the renderer's argument, so the
        // scene without them serves (no second copy of its geometry).
        let own_lights = own.clone();
        let scene_frame = if own.is_empty() {
            None
        } else {
            Some(
                render::render_lit_on(&unlit, &surfaces, &own, &render_options)?
                    .pixels()
                    .to_vec(),
            )
        };
        Ok(Some(Preview {
            scene: unlit,
            surfaces,
            frames: Default::default(),
            options: render_options,
            subject: SubjectSpec::Mask {
                width: options.width,
                height: options.height,
                pixels: std::sync::Arc::new(mask),
            },
            subject_pixels,
            scene_frame,
            own_lights,
            camera,
            size_view: Default::default(),
            tone: ToneMapping::default(),
        }))
    }

    /// The mean luminance of `frame` (linear, row order) on the character's pixels.
    fn on_subject(&self, frame: &[[f32; 3]]) -> f64 {
        let sum: f64 = self
            .subject_pixels
            .iter()
            .map(|&i| luminance(frame[i]))
            .sum();
        sum / self.subject_pixels.len().max(1) as f64
    }

    /// Whether the scene has lights of its own.
    pub fn has_scene_lights(&self) -> bool {
        self.scene_frame.is_some()
    }

    /// Each light of `rig` rendered alone, in white (linear cd/m²). A light placed exactly
    /// where an earlier try put it (the search moves the key; a fill or back light often
    /// stays) is rendered once: its frame comes from the preview's cache.
    fn basis(&self, rig: &Rig) -> Result<Vec<Basis>, FitError> {
        let lights = render::lights_for(&[], rig);
        let mut out = Vec::with_capacity(lights.len());
        for (light, rl) in lights.into_iter().zip(&rig.lights) {
            let white = Light {
                name: String::new(),
                colour: [1.0; 3],
                ..light
            };
            let key = format!("{:?}", white);
            let cached = self.frames.lock().ok().and_then(|c| c.get(&key).cloned());
            let pixels = match cached {
                Some(p) => p,
                None => {
                    let frame = render::render_lit_on(
                        &self.scene,
                        &self.surfaces,
                        std::slice::from_ref(&white),
                        &self.options,
                    )?;
                    let p = std::sync::Arc::new(frame.pixels().to_vec());
                    if let Ok(mut c) = self.frames.lock() {
                        if c.len() >= FRAME_CACHE {
                            c.clear();
                        }
                        c.insert(key, p.clone());
                    }
                    p
                }
            };
            out.push(Basis {
                role: rl.role,
                colour: rl.colour,
                illuminance: rl.illuminance,
                pixels,
            });
        }
        Ok(out)
    }
}

/// One rig light's frame, in white, and its placed colour.
#[derive(Debug, Clone)]
struct Basis {
    role: Role,
    colour: [f64; 3],
    /// The illuminance SPICE placed it for at the character (lux).
    illuminance: f64,
    pixels: std::sync::Arc<Vec<[f32; 3]>>,
}

/// Most single-light frames a preview keeps (about 250 kB each at the default size).
const FRAME_CACHE: usize = 64;

/// Single-light frames by the light's exact description (its `Debug` text, which prints
/// every field's value in full).
type FrameCache =
    std::sync::Mutex<std::collections::HashMap<String, std::sync::Arc<Vec<[f32; 3]>>>>;

/// The largest factor on the fill: the key keeps its lead, so the fit undoes at most half of
/// SPICE's placed key/fill ratio `R` in stops (the factor is at most `sqrt(R)`, and the key
/// still puts `sqrt(R)` times the fill's light on the character), and at most
/// [`FILL_RANGE`]'s top. Without the bound a flat reference drove the fill to 4 times the
/// key, and the render then read the light from the fill's side.
fn fill_max(basis: &[Basis]) -> f64 {
    let of = |role: Role| basis.iter().find(|b| b.role == role).map(|b| b.illuminance);
    match (of(Role::Key), of(Role::Fill)) {
        (Some(k), Some(f)) if f > 0.0 && k.is_finite() && f.is_finite() => {
            (k / f).max(1.0).sqrt().min(FILL_RANGE.1)
        }
        _ => FILL_RANGE.1,
    }
}

/// The linear frame (cd/m²) of `basis` under `levels`: the rig part and the scene part.
fn compose(
    preview: &Preview,
    basis: &[Basis],
    levels: &Levels,
    fixed: &FixedColours,
    mode: SceneLights,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let n = preview.options.width as usize * preview.options.height as usize;
    let mut rig = vec![[0.0f32; 3]; n];
    for b in basis {
        let g = levels.gain * role_factor(b.role, levels);
        let c = match fixed.of(b.role) {
            Some(c) => c,
            None => normalise([
                b.colour[0] * levels.colour[0],
                b.colour[1] * levels.colour[1],
                b.colour[2] * levels.colour[2],
            ]),
        };
        let w = c.map(|v| (v * g) as f32);
        for (o, p) in rig.iter_mut().zip(b.pixels.iter()) {
            for k in 0..3 {
                o[k] += w[k] * p[k];
            }
        }
    }
    let scene_factor = scene_factor(levels, mode) as f32;
    let scene = match &preview.scene_frame {
        Some(f) if scene_factor > 0.0 => f.iter().map(|p| p.map(|v| v * scene_factor)).collect(),
        _ => vec![[0.0f32; 3]; n],
    };
    (rig, scene)
}

/// The factor on the scene's own lights that `levels` set in `mode`.
pub fn scene_factor(levels: &Levels, mode: SceneLights) -> f64 {
    match mode {
        SceneLights::Fit => levels.gain * levels.scene,
        SceneLights::Keep => 1.0,
        SceneLights::Off => 0.0,
    }
}

/// Rig + scene, exposed and tone mapped as `elum render` writes a PNG, in display-linear
/// values (what the PNG decodes to).
fn picture(preview: &Preview, rig: &[[f32; 3]], scene: &[[f32; 3]]) -> Vec<f32> {
    let s = preview.tone.scale();
    let curve = preview.tone.curve;
    let mut out = Vec::with_capacity(rig.len() * 3);
    for (a, b) in rig.iter().zip(scene) {
        for k in 0..3 {
            out.push(curve.apply((a[k] + b[k]) * s));
        }
    }
    out
}

/// Rec. 709 luminance, as `render::Frame::luminance_of`, summed in f64 (means over many
/// pixels keep their last digits).
fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

fn mean_luminance(picture: &[f32]) -> f64 {
    let n = picture.len() / 3;
    let sum: f64 = picture
        .chunks_exact(3)
        .map(|p| luminance([p[0], p[1], p[2]]))
        .sum();
    sum / n.max(1) as f64
}

/// The frame's EV as the analyser states it: log2(mean linear luminance / 0.18).
fn frame_ev(picture: &[f32]) -> f64 {
    ev_of_mean(mean_luminance(picture))
}

/// log2(mean / 0.18), the mean floored at 1e-9.
fn ev_of_mean(mean: f64) -> f64 {
    (mean.max(1e-9) / 0.18).log2()
}

/// log2 of the gain's range the exposure solve searches.
const GAIN_RANGE: (f64, f64) = (-16.0, 16.0);

/// The root of `f` (non-decreasing) in `range`, or the end nearer one where `f` has none
/// there: false position with the Illinois rule (the stale end's value halved), which
/// keeps the bracket of bisection and converges superlinearly. Stops within 1e-6 of the
/// root (in x) or where |f| < 1e-6 (EV); a dozen evaluations where bisection took 26.
fn solve_log2(f: impl Fn(f64) -> f64, range: (f64, f64)) -> f64 {
    const TOLERANCE: f64 = 1e-6;
    let (mut lo, mut hi) = range;
    let (mut f_lo, mut f_hi) = (f(lo), f(hi));
    if f_hi < 0.0 {
        return hi;
    }
    if f_lo > 0.0 {
        return lo;
    }
    // Which end moved last: -1 low, 1 high, 0 none yet.
    let mut side = 0;
    for _ in 0..60 {
        if hi - lo <= TOLERANCE {
            break;
        }
        let x = if f_hi > f_lo {
            (lo - f_lo * (hi - lo) / (f_hi - f_lo)).clamp(lo, hi)
        } else {
            0.5 * (lo + hi)
        };
        let fx = f(x);
        if fx.abs() < TOLERANCE {
            return x;
        }
        if fx < 0.0 {
            lo = x;
            f_lo = fx;
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        } else {
            hi = x;
            f_hi = fx;
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (lo + hi)
}

/// Solve the gain for the goal's frame EV (on log2 of the gain, [`solve_log2`]; the
/// picture's luminance only grows with it). Without a goal the gain stays.
fn solve_gain(
    preview: &Preview,
    basis: &[Basis],
    levels: &mut Levels,
    fixed: &FixedColours,
    mode: SceneLights,
    goal_ev: Option<f64>,
) {
    let Some(goal) = goal_ev else { return };
    // The frame is linear in the gain before the tone curve: the rig's part always, the
    // scene's part where the fit scales it. Composed once at gain 1, each step of the
    // bisection only tone maps and sums.
    let unit = Levels {
        gain: 1.0,
        ..*levels
    };
    let (rig, scene) = compose(preview, basis, &unit, fixed, mode);
    let scene_follows = mode == SceneLights::Fit;
    let (scale, curve) = (preview.tone.scale(), preview.tone.curve);
    // Each pixel's luminance after the curve, in a loop of its own (no dependence between
    // pixels, so the compiler can run it on several at once), then summed in pixel order:
    // the same values and the same sum as mapping each pixel's channels in turn.
    let lum = std::cell::RefCell::new(vec![0.0f64; rig.len()]);
    let ev_at = |gain: f64| {
        let g = gain as f32;
        let gs = if scene_follows { g } else { 1.0 };
        let mut lum = lum.borrow_mut();
        tone_luminances(&rig, &scene, g, gs, scale, curve, &mut lum);
        let sum: f64 = lum.iter().fold(0.0, |s, &v| s + v);
        ev_of_mean(sum / rig.len().max(1) as f64)
    };
    levels.gain = solve_log2(|x| ev_at(x.exp2()) - goal, GAIN_RANGE).exp2();
    keep_the_lead(preview, basis, levels, fixed, mode);
}

/// `out[i]`: the Rec. 709 luminance ([`luminance`]) of pixel `i` of `rig × g + scene × gs`,
/// exposed by `scale` and tone mapped by `curve`.
fn tone_luminances(
    rig: &[[f32; 3]],
    scene: &[[f32; 3]],
    g: f32,
    gs: f32,
    scale: f32,
    curve: render::ToneCurve,
    out: &mut [f64],
) {
    #[inline(always)]
    fn each(
        f: impl Fn(f32) -> f32,
        rig: &[[f32; 3]],
        scene: &[[f32; 3]],
        (g, gs, scale): (f32, f32, f32),
        out: &mut [f64],
    ) {
        for ((o, a), b) in out.iter_mut().zip(rig).zip(scene) {
            let tone = |k: usize| f((a[k] * g + b[k] * gs) * scale);
            *o = luminance([tone(0), tone(1), tone(2)]);
        }
    }
    // The curve chosen once, outside the loop, so that the loop's body is straight-line.
    let k = (g, gs, scale);
    match curve {
        render::ToneCurve::Aces => each(|x| render::ToneCurve::Aces.apply(x), rig, scene, k, out),
        render::ToneCurve::Clip => each(|x| render::ToneCurve::Clip.apply(x), rig, scene, k, out),
    }
}

/// With the scene's lights kept as they are, the exposure may not dim the rig below
/// SPICE's rule: the rig puts at least `KEY_OVER_EXISTING` times the scene's light on the
/// character (a bright lamp then leaves the frame brighter than the reference, and the EV
/// residual says so). In fit mode the scene's factor gives way instead.
fn keep_the_lead(
    preview: &Preview,
    basis: &[Basis],
    levels: &mut Levels,
    fixed: &FixedColours,
    mode: SceneLights,
) {
    if mode != SceneLights::Keep || !preview.has_scene_lights() {
        return;
    }
    let (r, s) = compose(preview, basis, levels, fixed, mode);
    let (rig, scene) = (preview.on_subject(&r), preview.on_subject(&s));
    let wanted = crate::common::units::KEY_OVER_EXISTING * scene;
    if rig > 0.0 && rig < wanted {
        levels.gain *= wanted / rig;
    }
}

/// What one render reads.
#[derive(Debug, Clone)]
pub struct Reading {
    /// The light read on the character (direction, key/fill ratio, level, colour), as a
    /// reference's is read.
    pub light: SubjectLight,
    /// The frame's EV: log2 of the render's mean linear luminance over 0.18.
    pub frame_ev: f64,
    /// Mean linear luminance on the character from the rig's lights (cd/m², before
    /// exposure).
    pub rig_on_subject: f64,
    /// Mean linear luminance on the character from the scene's own lights (cd/m², before
    /// exposure).
    pub scene_on_subject: f64,
    /// The render read as a new reference is read (subject found automatically, the
    /// paper's θ and β where the shading says too little): the direction the fit is judged
    /// by. `None` where it was not read.
    pub seen: Option<SubjectLight>,
}

fn read(
    preview: &Preview,
    basis: &[Basis],
    levels: &Levels,
    fixed: &FixedColours,
    mode: SceneLights,
) -> Result<Reading, FitError> {
    let (r, s) = compose(preview, basis, levels, fixed, mode);
    let pic = picture(preview, &r, &s);
    let light = analysis::light_on_linear(
        &pic,
        preview.options.width,
        preview.options.height,
        &preview.subject,
    )?;
    Ok(Reading {
        light,
        frame_ev: frame_ev(&pic),
        rig_on_subject: preview.on_subject(&r),
        scene_on_subject: preview.on_subject(&s),
        seen: None,
    })
}

/// The analyser's whole reading of a preview picture (display-linear), as `elum analyze`
/// reads a still: what a user sees when the render is analysed again.
fn seen(preview: &Preview, picture: Vec<f32>) -> Result<Option<SubjectLight>, FitError> {
    let decoded = analysis::Decoded::from_linear(
        preview.options.width,
        preview.options.height,
        picture,
        None,
    )?;
    let report = analysis::analyse(&decoded, "preview", &analysis::Params::default())?;
    // A render whose subject says too little and whose frame has no dominant direction,
    // or that reads a key straight from the lens, has no image-plane direction (its theta
    // of 0 means nothing): never a match.
    Ok(report.analysis.light.filter(|l| {
        (!l.fallback || report.analysis.direction.dominant)
            && l.direction[0].hypot(l.direction[1]) >= MIN_IMAGE_PLANE
    }))
}

/// The smallest image-plane part of a reading's unit direction (sin of 3 degrees off the
/// view axis) for its theta to mean something.
const MIN_IMAGE_PLANE: f64 = 0.05;

/// The preview under `levels`, read as a new reference.
fn seen_with(
    preview: &Preview,
    basis: &[Basis],
    levels: &Levels,
    options: &FitOptions,
) -> Result<Option<SubjectLight>, FitError> {
    let (r, s) = compose(preview, basis, levels, &options.fixed, options.scene_lights);
    seen(preview, picture(preview, &r, &s))
}

/// How far a reading's direction is from the goal's: the image-plane angle, plus half the
/// off-axis difference where both the goal and the reading come from shading.
fn direction_cost(goal: &Goal, seen: Option<&SubjectLight>) -> f64 {
    let (Some(gt), Some(l)) = (goal.theta, seen) else {
        return f64::INFINITY;
    };
    let mut cost = wrap(gt - l.theta()).abs();
    if let (Some(g), false) = (goal.direction, l.fallback) {
        cost += 0.5 * (angles(g).1 - l.off_axis()).abs();
    }
    cost
}

/// Bounds of the level factors.
/// The fill moves at most 8 times either way: beyond that the back light and the scene's
/// lights take over (a ratio read on a flat face says little past it).
const FILL_RANGE: (f64, f64) = (0.125, 8.0);
const BACK_MIN: f64 = 0.05;
/// The smallest factor on a channel of the rig's colours (the largest is 1).
const COLOUR_MIN: f64 = 0.4;
const SCENE_MIN: f64 = 0.02;
/// Level steps per placement.
const LEVEL_STEPS: usize = 12;

/// Fit the levels and colours of one placed rig (no new render after its basis).
fn fit_levels(
    preview: &Preview,
    basis: &[Basis],
    goal: &Goal,
    start: Levels,
    options: &FitOptions,
    steps: usize,
) -> Result<(Levels, Reading), FitError> {
    let fixed = &options.fixed;
    let mode = options.scene_lights;
    let has_fill = basis.iter().any(|b| b.role == Role::Fill);
    let mut levels = start;
    solve_gain(preview, basis, &mut levels, fixed, mode, goal.frame_ev);
    let mut reading = read(preview, basis, &levels, fixed, mode)?;
    let first_ratio = Some(reading.light.key_fill_ratio).filter(|r| r.is_finite());
    // SPICE's rule, measured: the scene's own lights put at most 1 / KEY_OVER_EXISTING of
    // the rig's light on the character, so the key leads its side (fit mode only).
    let most = reading.rig_on_subject / crate::common::units::KEY_OVER_EXISTING;
    if mode == SceneLights::Fit && reading.scene_on_subject > most * 1.05 {
        levels.scene *= (most / reading.scene_on_subject).max(SCENE_MIN);
        solve_gain(preview, basis, &mut levels, fixed, mode, goal.frame_ev);
        reading = read(preview, basis, &levels, fixed, mode)?;
    }
    let base = levels;
    let has_fill = has_fill && goal.ratio.is_some();
    level_steps(
        preview,
        basis,
        goal,
        &mut levels,
        &mut reading,
        options,
        steps,
        has_fill,
    )?;
    // A ratio the character's shading does not follow (flat faces: both quarters on one
    // face) is not chased: when the levels brought the reading less than a quarter of the
    // way to the goal, they go back to where they started (the colours are fitted again)
    // and the residual says so.
    if let (Some(goal_ratio), Some(first)) = (goal.ratio, first_ratio) {
        let got = reading.light.key_fill_ratio;
        let before = (first / goal_ratio).ln().abs();
        let after = (got / goal_ratio).ln().abs();
        let moved = (levels.fill, levels.back, levels.scene) != (base.fill, base.back, base.scene);
        if moved && got.is_finite() && before > 0.05 && after > 0.75 * before {
            levels.fill = base.fill;
            levels.back = base.back;
            levels.scene = base.scene;
            solve_gain(preview, basis, &mut levels, fixed, mode, goal.frame_ev);
            reading = read(preview, basis, &levels, fixed, mode)?;
            level_steps(
                preview,
                basis,
                goal,
                &mut levels,
                &mut reading,
                options,
                steps,
                false,
            )?;
        }
    }
    Ok((levels, reading))
}

/// Colour (and, with `ratio`, key/fill ratio) steps, each followed by the exposure.
#[allow(clippy::too_many_arguments)]
fn level_steps(
    preview: &Preview,
    basis: &[Basis],
    goal: &Goal,
    levels: &mut Levels,
    reading: &mut Reading,
    options: &FitOptions,
    steps: usize,
    ratio: bool,
) -> Result<(), FitError> {
    let (fixed, mode) = (&options.fixed, options.scene_lights);
    for _ in 0..steps {
        let mut changed = false;
        if let Some(goal_rgb) = goal.rgb {
            let got = reading.light.rgb;
            if got.iter().all(|c| *c > 1e-6) {
                let before = levels.colour;
                let mut c = [0.0; 3];
                for k in 0..3 {
                    c[k] = before[k] * (goal_rgb[k] / got[k]).clamp(0.5, 2.0);
                }
                // Bounded: the fit tints the placed colours, it does not replace them (a
                // white scene light kept at its level could otherwise drive the rig's
                // colours to a deep saturated hue to move the mix's reading).
                levels.colour = normalise(c).map(|v| v.max(COLOUR_MIN));
                changed |= crate::common::kelvin::recovery_angle(goal_rgb, got) > 0.5;
            }
        }
        if let (Some(goal_ratio), true) = (goal.ratio, ratio) {
            let got = reading.light.key_fill_ratio;
            if got.is_finite() && got >= 1.0 {
                let q = (got / goal_ratio).clamp(0.25, 4.0);
                if q.ln().abs() > 0.05 {
                    changed = true;
                    step_ratio(
                        levels,
                        q * q,
                        mode,
                        preview.has_scene_lights(),
                        fill_max(basis),
                    );
                }
            }
        }
        if !changed {
            break;
        }
        solve_gain(preview, basis, levels, fixed, mode, goal.frame_ev);
        *reading = read(preview, basis, levels, fixed, mode)?;
    }
    Ok(())
}

/// One ratio step: `q` is read / goal. Too flat (q < 1): less fill, then (the fill nearly
/// out) less back light, then fewer scene lights (fit mode). Too hard: the reverse order, the
/// fill at most `fill_max` (see [`fill_max`]).
fn step_ratio(levels: &mut Levels, q: f64, mode: SceneLights, scene_lights: bool, fill_max: f64) {
    let scene_free = mode == SceneLights::Fit && scene_lights;
    if q < 1.0 {
        if levels.fill > FILL_RANGE.0 * 1.01 {
            levels.fill = (levels.fill * q).max(FILL_RANGE.0);
        } else if levels.back > BACK_MIN * 1.01 {
            levels.back = (levels.back * q).max(BACK_MIN);
        } else if scene_free {
            levels.scene = (levels.scene * q).max(SCENE_MIN);
        }
    } else if scene_free && levels.scene < 1.0 {
        levels.scene = (levels.scene * q).min(1.0);
    } else if levels.back < 1.0 {
        levels.back = (levels.back * q).min(1.0);
    } else {
        levels.fill = (levels.fill * q).min(fill_max);
    }
}

/// The image-plane angle (degrees) and the angle off the view axis of a direction.
fn angles(d: [f64; 3]) -> (f64, f64) {
    let image = (d[0] * d[0] + d[1] * d[1]).sqrt();
    (
        d[1].atan2(d[0]).to_degrees(),
        image.atan2(d[2]).to_degrees(),
    )
}

fn from_angles(theta: f64, off_axis: f64) -> [f64; 3] {
    let (st, ct) = theta.to_radians().sin_cos();
    let (so, co) = off_axis.to_radians().sin_cos();
    [so * ct, so * st, co]
}

/// The signed difference `a − b` of two angles, in (−180, 180].
pub fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r > 180.0 {
        r - 360.0
    } else {
        r
    }
}

/// Smallest and largest control off-axis angles (degrees): the placement keeps the key at
/// least [`crate::spice::shaping::MIN_KEY_YAW`] off the lens axis anyway.
const OFF_AXIS_RANGE: (f64, f64) = (crate::spice::shaping::MIN_KEY_YAW, 170.0);

/// The residuals of a reading against the goal (`None` where the goal has no value).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Residuals {
    direction: Option<f64>,
    off_axis: Option<f64>,
    ratio: Option<f64>,
    ev: Option<f64>,
    colour: Option<f64>,
}

fn residuals(goal: &Goal, reading: &Reading) -> Residuals {
    let (direction, off_axis) = match &reading.seen {
        // Judged as a user judges it: the render read again as a reference.
        Some(l) => (
            goal.theta.map(|gt| wrap(gt - l.theta()).abs()),
            goal.direction
                .filter(|_| !l.fallback)
                .map(|g| (angles(g).1 - l.off_axis()).abs()),
        ),
        None => {
            let (rt, ra) = angles(reading.light.direction);
            let dir = goal.direction.map(|g| {
                let (gt, ga) = angles(g);
                (wrap(gt - rt).abs(), (ga - ra).abs())
            });
            (dir.map(|d| d.0), dir.map(|d| d.1))
        }
    };
    Residuals {
        direction,
        off_axis,
        ratio: goal.ratio.map(|g| reading.light.key_fill_ratio / g),
        ev: goal.frame_ev.map(|g| reading.frame_ev - g),
        colour: goal
            .rgb
            .map(|g| crate::common::kelvin::recovery_angle(g, reading.light.rgb)),
    }
}

/// A placement function: the ranked rigs for an analysis.
pub type Place<'a> = dyn Fn(&Analysis) -> Result<Vec<Rig>, crate::spice::SpiceError> + Sync + 'a;

/// The placements a still's fit asks for. Every try of the direction search reads the best
/// rig alone (`best`, [`crate::spice::Planner::best`]); the designer alternatives
/// (`ranked`, [`crate::spice::Planner::rigs`]) are placed once, from the control the fit
/// keeps. Both place with the same planner, so `ranked`'s first rig is `best`'s.
#[derive(Clone, Copy)]
pub struct Placer<'a> {
    /// The best rig alone (a one-element list, or none where nothing can be placed).
    pub best: &'a Place<'a>,
    /// The ranked rigs, best first.
    pub ranked: &'a Place<'a>,
}

/// The analysis the planner is given for a control direction.
pub fn controlled(analysis: &Analysis, direction: [f64; 3]) -> Analysis {
    let mut a = analysis.clone();
    if let Some(l) = a.light.as_mut() {
        l.direction = direction;
        l.confidence.direction = l.confidence.direction.max(1.0);
        l.fallback = false;
    }
    a
}

/// A fitted still: the ranked rigs (each with its [`RigFit`]) and remarks.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The fitted rigs, ranked best first, each with its [`RigFit`].
    pub rigs: Vec<Rig>,
    /// What the fit remarked on, one line each.
    pub warnings: Vec<String>,
}

/// A placement's ranked rigs and the first one's frames.
type Placed = (Vec<Rig>, Vec<Basis>);

/// A ring try: where it was placed already (an index), or its new placement; its cost and
/// levels.
type Judged = (Option<usize>, Option<Placed>, f64, Levels);

/// A refinement try: its placement, cost and levels.
type Refined = (Placed, f64, Levels);

/// Placement from a control direction (`None`: the goal's analysis as it is).
type PlaceFrom<'a> =
    dyn Fn(Option<[f64; 3]>) -> Result<Vec<Rig>, crate::spice::SpiceError> + Sync + 'a;

/// One placement the direction search tried.
struct Tried {
    cost: f64,
    control: Option<[f64; 3]>,
    rigs: Vec<Rig>,
    basis: Vec<Basis>,
    levels: Levels,
}

/// Off-axis angles (degrees) of the search's control directions beside the reference's
/// own (where its shading gave one): a key well round the character, and one nearly from
/// the side (a near-frontal key shades too little to be read).
const SEARCH_OFF_AXIS: [f64; 2] = [45.0, 80.0];
/// The largest off-axis angle (degrees) the refinement turns a control to, unless the goal's
/// key is further round: a key at most this far round still lights the character's front.
const FRONT_OFF_AXIS: f64 = 85.0;
/// The ring's step in image-plane angle (degrees), and the refinement's first step.
const SEARCH_STEP: f64 = 30.0;
/// How far (degrees, image plane) a control may turn from the goal's angle. The search
/// corrects how the render's reading departs from the key's direction; it never moves the
/// key to another side of the character because a reading there happens to agree.
const SEARCH_SPAN: f64 = 60.0;
/// A ratio the user asked for is met when read within this factor; how many degrees of
/// direction a factor e of the ratio weighs when the search's placement and SPICE's are
/// compared.
const RATIO_TOLERANCE: f64 = 1.4;
const RATIO_WEIGHT: f64 = 30.0;
/// Below this direction cost (degrees) the placement is kept without a search.
const GOOD_ENOUGH: f64 = 5.0;
/// Below this cost (degrees) the ring stops early: the refinement takes it from there.
const RING_GOOD_ENOUGH: f64 = 10.0;
/// The factor on the scene's own lights in the search's second pass (fit mode), and the
/// gain in direction cost (degrees) that dimming them must bring to be kept.
const SEARCH_SCENE_DIM: f64 = 0.125;
const SEARCH_DIM_GAIN: f64 = 10.0;

/// Fit a still's rigs (SAIL's adaptation, on our renderer):
///
/// 1. SPICE places the rig from the reference's reading, and its levels are fitted.
/// 2. **Direction search.** Unless that render already reads within `GOOD_ENOUGH` of the
///    goal's image-plane angle, the rig is placed again from control directions on a ring
///    round the view axis (every `SEARCH_STEP` degrees, at the goal's off-axis angle or
///    at `SEARCH_OFF_AXIS`), each render exposed and read again as a new reference is
///    read; the best is refined by halving steps round its control (`iterations` halvings).
///    Every try is a placement, so SPICE's rules hold for each.
/// 3. The levels and colours of the best placement are fitted.
///
/// The other alternatives are placed from the same control with the same levels, and each
/// is read once for its own residuals. Deterministic: a count of tries, not a clock.
pub fn fit_still(
    preview: &Preview,
    analysis: &Analysis,
    placer: Placer<'_>,
    options: &FitOptions,
) -> Result<Fitted, FitError> {
    let started = Instant::now();
    let goal = Goal::of(analysis);
    let place_with = |place: &Place<'_>, control: Option<[f64; 3]>| match control {
        Some(c) => place(&controlled(analysis, c)),
        None => place(analysis),
    };
    let place_from = |control: Option<[f64; 3]>| place_with(placer.best, control);
    let Some(mut best) = spice_start(preview, &goal, &place_from, options)? else {
        return Ok(Fitted {
            rigs: Vec::new(),
            warnings: Vec::new(),
        });
    };
    let mut steps = 1u32;
    // SPICE's own placement, kept where a ratio was asked for (see the end).
    let spice = goal.ratio_asked.then(|| Tried {
        cost: best.cost,
        control: best.control,
        rigs: best.rigs.clone(),
        basis: best.basis.clone(),
        levels: best.levels,
    });
    if let (Some(goal_theta), true) = (goal.theta, best.cost > GOOD_ENOUGH) {
        search(
            preview,
            &goal,
            goal_theta,
            options,
            &place_from,
            &mut best,
            &mut steps,
        )?;
    }
    let (mut levels, mut reading) = finish(preview, &goal, &best, options)?;
    // A ratio the user asked for the search's placement cannot show: SPICE's own
    // placement, when it shows it clearly better (a factor of the ratio counts as much as
    // `RATIO_WEIGHT` degrees of direction).
    if let Some(spice) = spice.filter(|s| s.control != best.control) {
        let judged = |r: &Reading| {
            let res = residuals(&goal, r);
            res.direction.unwrap_or(0.0) + RATIO_WEIGHT * res.ratio.map_or(0.0, |q| q.ln().abs())
        };
        if residuals(&goal, &reading)
            .ratio
            .is_some_and(|q| q.ln().abs() > RATIO_TOLERANCE.ln())
        {
            let (l, r) = finish(preview, &goal, &spice, options)?;
            if judged(&r) < judged(&reading) {
                levels = l;
                reading = r;
                best = spice;
            }
        }
    }
    let mut warnings = Vec::new();
    let ranked = ranked_from(&best, place_with(placer.ranked, best.control)?);
    // The lights' size, on the first rig as fitted; the alternatives take the same angle.
    let key_size = match (goal.hardness, options.light_size, ranked.first()) {
        (Some(g), true, Some(first)) => size::fit_light_size(
            preview,
            &apply(first, &levels, &options.fixed),
            scene_factor(&levels, options.scene_lights),
            g,
        )?
        .map(|k| (k, g)),
        _ => None,
    };
    // The alternatives after the first read at once (each its own preview).
    let readings: Vec<Result<Reading, FitError>> = ranked
        .par_iter()
        .enumerate()
        .map(|(i, rig)| {
            if i == 0 {
                return Ok(reading.clone());
            }
            let basis = preview.basis(rig)?;
            let mut r = read(
                preview,
                &basis,
                &levels,
                &options.fixed,
                options.scene_lights,
            )?;
            r.seen = seen_with(preview, &basis, &levels, options)?;
            Ok(r)
        })
        .collect();
    let mut rigs = Vec::with_capacity(ranked.len());
    for (rig, reading) in ranked.iter().zip(readings) {
        let reading = reading?;
        let mut fitted = apply(rig, &levels, &options.fixed);
        let mut fit = report(&goal, &reading, &levels, options, preview, steps, started);
        if let Some((k, g)) = key_size {
            fitted = fitted.with_light_angle(k.angle);
            // Read on the first rig only (the alternatives were not rendered at its scale).
            if rigs.is_empty() {
                fit.hardness = Some(k.hardness - g);
            }
        }
        fitted.fit = Some(fit);
        rigs.push(fitted);
    }
    outshine_warning(&reading, options, &mut warnings);
    Ok(Fitted { rigs, warnings })
}

/// The ranked rigs of the fit's chosen placement: the rig the fit read first (`best`'s),
/// then `ranked`'s others (the same count in all). `ranked` was placed from the same control;
/// its first rig is the one read, and should a tie rank another first, the one read still
/// leads.
fn ranked_from(best: &Tried, ranked: Vec<Rig>) -> Vec<Rig> {
    let Some(first) = best.rigs.first() else {
        return ranked;
    };
    let n = ranked.len().max(1);
    let mut out = Vec::with_capacity(n);
    out.push(first.clone());
    out.extend(ranked.into_iter().filter(|r| r != first).take(n - 1));
    out
}

/// Where the direction search starts: SPICE's placement from the goal's own direction, its
/// levels fitted and its preview read as a new reference. `None` when nothing is placed.
fn spice_start(
    preview: &Preview,
    goal: &Goal,
    place_from: &PlaceFrom<'_>,
    options: &FitOptions,
) -> Result<Option<Tried>, FitError> {
    let rigs = place_from(goal.direction)?;
    let Some(first) = rigs.first() else {
        return Ok(None);
    };
    let basis = preview.basis(first)?;
    let (levels, _) = fit_levels(
        preview,
        &basis,
        goal,
        Levels::default(),
        options,
        LEVEL_STEPS,
    )?;
    Ok(Some(Tried {
        cost: direction_cost(goal, seen_with(preview, &basis, &levels, options)?.as_ref()),
        control: goal.direction,
        rigs,
        basis,
        levels,
    }))
}

/// The direction search round the goal's image-plane angle (`goal_theta`, degrees), from
/// `best` (SPICE's placement, read): the ring, the pass with the scene's lights dimmed, the
/// refinement (see [`fit_still`]). `best` becomes the closest try; `steps` counts the tries.
fn search(
    preview: &Preview,
    goal: &Goal,
    goal_theta: f64,
    options: &FitOptions,
    place_from: &PlaceFrom<'_>,
    best: &mut Tried,
    steps: &mut u32,
) -> Result<(), FitError> {
    // The goal's own off-axis angle first, where its shading gave one.
    let mut offs: Vec<f64> = goal
        .direction
        .map(|d| angles(d).1.clamp(OFF_AXIS_RANGE.0, 89.0))
        .into_iter()
        .collect();
    for off in SEARCH_OFF_AXIS {
        if offs.iter().all(|o| (o - off).abs() > SEARCH_STEP / 2.0) {
            offs.push(off);
        }
    }
    // The scene's own lights at their fitted level, then (fit mode only, where they
    // keep the render from reading the reference's direction) dimmed.
    let mut scene_levels = vec![best.levels.scene];
    if options.scene_lights == SceneLights::Fit && preview.has_scene_lights() {
        scene_levels.push((best.levels.scene * SEARCH_SCENE_DIM).max(SCENE_MIN));
    }
    // Every control's placement is rendered once; each scene level only re-weights it.
    let mut placed: Vec<([f64; 3], Vec<Rig>, Vec<Basis>)> = Vec::new();
    let place_control = |control: [f64; 3]| -> Result<Option<Placed>, FitError> {
        let rigs = place_from(Some(control))?;
        let Some(first) = rigs.first() else {
            return Ok(None);
        };
        let basis = preview.basis(first)?;
        Ok(Some((rigs, basis)))
    };
    let judge = |basis: &[Basis], scene: f64, start: &Levels| -> Result<(f64, Levels), FitError> {
        let mut levels = Levels { scene, ..*start };
        solve_gain(
            preview,
            basis,
            &mut levels,
            &options.fixed,
            options.scene_lights,
            goal.frame_ev,
        );
        let cost = direction_cost(goal, seen_with(preview, basis, &levels, options)?.as_ref());
        Ok((cost, levels))
    };
    // Controls nearest the goal first: 0, +step, -step, +2 steps, ... within the span.
    let reach = (SEARCH_SPAN / SEARCH_STEP).floor() as i32;
    let turns: Vec<f64> = (0..=reach)
        .flat_map(|k| if k == 0 { vec![0] } else { vec![k, -k] })
        .map(|k| SEARCH_STEP * f64::from(k))
        .collect();
    let start = best.levels;
    // Tries judged at once (the ring's order and early stop are kept).
    let width = rayon::current_num_threads().max(2);
    // (cost, index into `placed`, levels) of the best try.
    let mut winner: Option<(f64, usize, Levels)> = None;
    for (pass, &scene) in scene_levels.iter().enumerate() {
        // Dimming the user's lights must be worth it: a clear gain over the best so far.
        let margin = if pass == 0 { 0.0 } else { SEARCH_DIM_GAIN };
        let bar = winner.map_or(best.cost, |w| w.0.min(best.cost)) - margin;
        let mut pass_best: Option<(f64, usize, Levels)> = None;
        'ring: for &off in &offs {
            let controls: Vec<[f64; 3]> = turns
                .iter()
                .map(|&turn| from_angles(goal_theta + turn, off))
                .collect();
            for chunk in controls.chunks(width) {
                // The chunk's tries placed (where not placed already) and judged at once,
                // then taken in order exactly as one by one: a try after the ring's early
                // stop is dropped unseen.
                let tried: Vec<Result<Option<Judged>, FitError>> = chunk
                    .par_iter()
                    .map(|&control| {
                        let known = placed.iter().position(|p| p.0 == control);
                        let fresh = match known {
                            Some(_) => None,
                            None => match place_control(control)? {
                                Some(p) => Some(p),
                                None => return Ok(None),
                            },
                        };
                        let basis = match (&fresh, known) {
                            (Some((_, b)), _) => b,
                            (None, Some(i)) => &placed[i].2,
                            (None, None) => return Ok(None),
                        };
                        let (cost, levels) = judge(basis, scene, &start)?;
                        Ok(Some((known, fresh, cost, levels)))
                    })
                    .collect();
                for (&control, t) in chunk.iter().zip(tried) {
                    let Some((known, fresh, cost, levels)) = t? else {
                        continue;
                    };
                    let i = match (
                        known.or_else(|| placed.iter().position(|p| p.0 == control)),
                        fresh,
                    ) {
                        (Some(i), _) => i,
                        (None, Some((rigs, basis))) => {
                            placed.push((control, rigs, basis));
                            placed.len() - 1
                        }
                        (None, None) => continue,
                    };
                    *steps += 1;
                    if pass_best.is_none_or(|b| cost < b.0) {
                        pass_best = Some((cost, i, levels));
                    }
                    if cost <= RING_GOOD_ENOUGH {
                        break 'ring;
                    }
                }
            }
        }
        if let Some(b) = pass_best.filter(|b| b.0 < bar) {
            winner = Some(b);
        }
        if winner.is_some_and(|w| w.0 <= GOOD_ENOUGH) {
            break;
        }
    }
    if let Some((cost, i, levels)) = winner {
        let (control, rigs, basis) = placed.swap_remove(i);
        *best = Tried {
            cost,
            control: Some(control),
            rigs,
            basis,
            levels,
        };
        // Refine round the winner by halving steps, at its scene level.
        let mut step = SEARCH_STEP / 2.0;
        for _ in 0..options.iterations {
            if best.cost <= GOOD_ENOUGH {
                break;
            }
            let Some(c) = best.control else { break };
            let (t, off) = angles(c);
            // In front of the character's plane, unless the goal's own key is behind
            // it: a key the search turns behind the character leaves its front dark.
            let hi = goal
                .direction
                .map_or(FRONT_OFF_AXIS, |d| angles(d).1.max(FRONT_OFF_AXIS))
                .min(OFF_AXIS_RANGE.1);
            let within = |x: f64| wrap(x - goal_theta).abs() <= SEARCH_SPAN;
            let candidates: Vec<[f64; 3]> = [
                (t - step, off),
                (t + step, off),
                (t, (off - step).max(OFF_AXIS_RANGE.0)),
                (t, (off + step).min(hi)),
            ]
            .into_iter()
            .filter(|(t, _)| within(*t))
            .map(|(t, off)| from_angles(t, off))
            .collect();
            // The four placed and judged at once from this step's best levels; taken in
            // order as one by one. A try judged from levels an earlier try of the step
            // replaced is judged again from those (the levels are its start).
            let from = best.levels;
            let tried: Vec<Result<Option<Refined>, FitError>> = candidates
                .par_iter()
                .map(|&control| {
                    let Some((rigs, basis)) = place_control(control)? else {
                        return Ok(None);
                    };
                    let (cost, levels) = judge(&basis, from.scene, &from)?;
                    Ok(Some(((rigs, basis), cost, levels)))
                })
                .collect();
            for (&control, t) in candidates.iter().zip(tried) {
                let Some(((rigs, basis), cost, levels)) = t? else {
                    continue;
                };
                *steps += 1;
                let (cost, levels) = if best.levels == from {
                    (cost, levels)
                } else {
                    judge(&basis, best.levels.scene, &best.levels)?
                };
                if cost < best.cost {
                    *best = Tried {
                        cost,
                        control: Some(control),
                        rigs,
                        basis,
                        levels,
                    };
                }
            }
            step /= 2.0;
        }
    }
    Ok(())
}

/// The levels and colours of a placement the search chose, and its reading (read again
/// as a reference too). Where the ratio's steps turn the reading away from the direction
/// found, the search's levels stay and only the exposure and the colours are fitted (a
/// ratio the user asked for stays).
fn finish(
    preview: &Preview,
    goal: &Goal,
    best: &Tried,
    options: &FitOptions,
) -> Result<(Levels, Reading), FitError> {
    let (mut levels, mut reading) = fit_levels(
        preview,
        &best.basis,
        goal,
        best.levels,
        options,
        LEVEL_STEPS,
    )?;
    reading.seen = seen_with(preview, &best.basis, &levels, options)?;
    let after = direction_cost(goal, reading.seen.as_ref());
    if after > best.cost + SEARCH_DIM_GAIN && !goal.ratio_asked {
        let mut l = best.levels;
        let (fixed, mode) = (&options.fixed, options.scene_lights);
        let mut r = read(preview, &best.basis, &l, fixed, mode)?;
        level_steps(
            preview,
            &best.basis,
            goal,
            &mut l,
            &mut r,
            options,
            LEVEL_STEPS,
            false,
        )?;
        r.seen = seen_with(preview, &best.basis, &l, options)?;
        if direction_cost(goal, r.seen.as_ref()) < after {
            levels = l;
            reading = r;
        }
    }
    Ok((levels, reading))
}

/// The warning when the scene's own lights put more light on the character than the rig.
fn outshine_warning(reading: &Reading, options: &FitOptions, warnings: &mut Vec<String>) {
    if reading.scene_on_subject > reading.rig_on_subject && reading.scene_on_subject > 0.0 {
        let times = reading.scene_on_subject / reading.rig_on_subject.max(1e-9);
        let advice = match options.scene_lights {
            SceneLights::Keep => "; --scene-lights fit lets the fit lower them, off turns them off",
            SceneLights::Fit => " even after the fit; --scene-lights off turns them off",
            SceneLights::Off => "",
        };
        warnings.push(format!(
            "the scene's own lights put {times:.1}x the rig's light on the character{advice}"
        ));
    }
}

fn report(
    goal: &Goal,
    reading: &Reading,
    levels: &Levels,
    options: &FitOptions,
    preview: &Preview,
    steps: u32,
    started: Instant,
) -> RigFit {
    let r = residuals(goal, reading);
    RigFit {
        steps,
        direction: r.direction,
        off_axis: r.off_axis,
        ratio: r.ratio,
        ev: r.ev,
        colour: r.colour,
        hardness: None,
        exposure: levels.gain,
        scene_lights: preview
            .has_scene_lights()
            .then(|| scene_factor(levels, options.scene_lights)),
        millis: started.elapsed().as_secs_f64() * 1e3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The calls `f` takes, and its root.
    fn counted(f: impl Fn(f64) -> f64, range: (f64, f64)) -> (f64, usize) {
        let calls = std::cell::Cell::new(0);
        let x = solve_log2(
            |x| {
                calls.set(calls.get() + 1);
                f(x)
            },
            range,
        );
        (x, calls.get())
    }

    #[test]
    fn the_exposure_solve_finds_the_root_of_curves_like_the_tone_curve_in_few_calls() {
        // Flat ends and a steep middle, off centre (as the tone curve's EV against log2 of
        // the gain): false position alone would crawl; the Illinois rule must not.
        for root in [-11.3, -2.5, 0.0, 3.7, 12.9] {
            let f = |x: f64| ((x - root) * 0.8).tanh() + 0.05 * (x - root);
            let (x, calls) = counted(f, GAIN_RANGE);
            assert!((x - root).abs() < 1e-5, "root {root}: {x}");
            assert!(calls <= 16, "root {root}: {calls} calls");
        }
        // A kink (a curve that clips): still bracketed.
        let f = |x: f64| (x - 1.25).min(0.3);
        let (x, _) = counted(f, GAIN_RANGE);
        assert!((x - 1.25).abs() < 1e-5, "{x}");
    }

    #[test]
    fn the_exposure_solve_stops_at_the_end_nearer_a_root_outside_the_range() {
        assert_eq!(solve_log2(|x| x - 40.0, GAIN_RANGE), GAIN_RANGE.1);
        assert_eq!(solve_log2(|x| x + 40.0, GAIN_RANGE), GAIN_RANGE.0);
    }
}
