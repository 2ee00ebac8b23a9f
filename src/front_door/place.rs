//! Scenes, the fuzzy systems, and the placement: SPICE's rig with its fit to the reference,
//! the designer's tweaks, one moment of a rig.

#[cfg(feature = "render")]
use super::scene::prepare_render_scene;
use super::scene::LoadedScene;
use crate::error::{Error, Result};
use crate::fuzzy::{self, System};
use crate::protocol::Lighting;
use crate::protocol::Warning;
use crate::rig::{self, RigContent, RigDocument};
use crate::spice::{self, Systems};
use crate::tweak::Tweaks;
use std::path::Path;

/// The part a fuzzy system plays in SPICE.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FisRole {
    /// FIS 1: colour, gloss, smoothness → bounce percentage.
    Bounce,
    /// FIS 2: situation, point of view, current intensity, camera distance, emotion →
    /// needed intensity, spot angle.
    Decision,
}

impl FisRole {
    /// (inputs, outputs) a system in this role must have.
    pub fn shape(self) -> (usize, usize) {
        match self {
            FisRole::Bounce => (3, 1),
            FisRole::Decision => (5, 2),
        }
    }

    fn name(self) -> &'static str {
        match self {
            FisRole::Bounce => "bounce",
            FisRole::Decision => "decision",
        }
    }

    /// The shipped system (`rules/bounce.fcl`, `rules/decision.fcl`).
    pub fn builtin(self) -> &'static System {
        match self {
            FisRole::Bounce => spice::bounce::system(),
            FisRole::Decision => spice::decision::system(),
        }
    }
}

/// The text forms of a fuzzy system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FisFormat {
    /// FCL (IEC 61131-7).
    Fcl,
    /// MATLAB Fuzzy Logic Toolbox `.fis`.
    Fis,
}

impl FisFormat {
    /// The form of `text`: `.fis` when its first meaningful line is an INI section
    /// (`[System]`), FCL otherwise.
    pub fn detect(text: &str) -> FisFormat {
        let first = text
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty() && !l.starts_with('%') && !l.starts_with("//"));
        match first {
            Some(l) if l.starts_with('[') => FisFormat::Fis,
            _ => FisFormat::Fcl,
        }
    }
}

/// Read a fuzzy system from a file in the given form (`None`: detected from the content).
pub fn read_fis(path: &Path, format: Option<FisFormat>) -> Result<System> {
    let file = path.display().to_string();
    let bytes = crate::common::files::read(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| Error::Io {
        file: file.clone(),
        cause: "is not a text file (FCL or .fis expected)".into(),
    })?;
    let parsed = match format.unwrap_or_else(|| FisFormat::detect(text)) {
        FisFormat::Fcl => fuzzy::fcl::parse(text),
        FisFormat::Fis => fuzzy::fis::parse(text),
    };
    parsed.map_err(|source| Error::Fuzzy { file, source })
}

/// Read a user's fuzzy system for `role`, checking its numbers of inputs and outputs.
pub fn load_fis(path: &Path, role: FisRole) -> Result<System> {
    let system = read_fis(path, None)?;
    let (inputs, outputs) = role.shape();
    let (i, o) = (system.input_names().len(), system.output_names().len());
    if (i, o) != (inputs, outputs) {
        return Err(Error::WrongSystem {
            file: path.display().to_string(),
            message: format!(
                "a {} FIS needs {inputs} inputs and {outputs} outputs; this one has {i} and {o}",
                role.name()
            ),
        });
    }
    Ok(system)
}

/// A fuzzy system as text; the second value lists remarks about terms the form cannot
/// express exactly (`.fis` has no exact shape for some FCL terms).
pub fn write_fis(system: &System, format: FisFormat) -> (String, Vec<String>) {
    match format {
        FisFormat::Fcl => (fuzzy::fcl::write(system), Vec::new()),
        FisFormat::Fis => {
            let (text, inexact) = fuzzy::fis::write_checked(system);
            let remarks = inexact
                .into_iter()
                .map(|t| {
                    format!(
                        "term {t} has no exact .fis shape; written as the trapezoid through its support and core"
                    )
                })
                .collect();
            (text, remarks)
        }
    }
}

/// Evaluate `system` at the named inputs (every input once; values outside a variable's
/// range are clamped and reported). The report is the JSON `elum fis eval` prints: the
/// inputs used, the outputs, the fired-rule count, clamps and warnings, and with `explain`
/// the fired rules (strongest first) and each output term's activation. `file` names the
/// system in errors.
pub fn evaluate_fis(
    file: &str,
    system: &System,
    inputs: &[(String, f64)],
    explain: bool,
) -> Result<serde_json::Value> {
    use serde_json::{json, Map, Value};
    let failed = |source| Error::Fuzzy {
        file: file.to_string(),
        source,
    };
    let named: Vec<(&str, f64)> = inputs.iter().map(|(n, x)| (n.as_str(), *x)).collect();
    let xs = system.order_inputs(&named).map_err(|e| match e {
        fuzzy::FuzzyError::UnknownInput(_) | fuzzy::FuzzyError::MissingInput(_) => {
            Error::WrongSystem {
                file: file.to_string(),
                message: format!(
                    "{e} (system '{}' has inputs: {})",
                    system.name(),
                    system.input_names().join(", ")
                ),
            }
        }
        e => failed(e),
    })?;
    let (evaluation, explanation) = if explain {
        let e = system.explain(&xs).map_err(failed)?;
        (e.evaluation.clone(), Some(e))
    } else {
        (system.evaluate(&xs).map_err(failed)?, None)
    };
    let mut used = Map::new();
    for (v, x) in system.inputs().iter().zip(&xs) {
        let value = evaluation
            .clamped
            .iter()
            .find(|c| c.input == v.name)
            .map_or(*x, |c| c.used);
        used.insert(v.name.clone(), json!(value));
    }
    let mut outputs = Map::new();
    for (v, z) in system.outputs().iter().zip(&evaluation.outputs) {
        outputs.insert(v.name.clone(), json!(z));
    }
    let mut doc = json!({
        "system": system.name(),
        "inputs": used,
        "outputs": outputs,
        "fired_rules": evaluation.fired_rules,
        "clamped": evaluation.clamped,
        "warnings": evaluation.warnings,
    });
    if let (Some(e), Some(obj)) = (explanation, doc.as_object_mut()) {
        let rules: Vec<Value> = e
            .fired
            .iter()
            .map(|r| json!({"number": r.number, "rule": r.text, "strength": r.strength}))
            .collect();
        let mut activations = Map::new();
        for (v, levels) in system.outputs().iter().zip(&e.activations) {
            let mut m = Map::new();
            for (t, a) in v.terms.iter().zip(levels) {
                m.insert(t.name.clone(), json!(a));
            }
            activations.insert(v.name.clone(), Value::Object(m));
        }
        obj.insert("rules".into(), Value::Array(rules));
        obj.insert("activations".into(), Value::Object(activations));
    }
    Ok(doc)
}

/// How [`light_scene`] places lights.
#[derive(Debug, Clone)]
pub struct LightOptions {
    /// Candidate grid, light range, alternatives (SPICE's settings).
    pub placement: spice::Options,
    /// A replacement bounce FIS ([`load_fis`] with [`FisRole::Bounce`]).
    pub bounce: Option<System>,
    /// A replacement decision FIS.
    pub decision: Option<System>,
    /// The fit to the reference after the placement ([`crate::fit`]; on by default);
    /// `None`: the paper's placement alone (`--no-fit`). The colours [`Self::tweaks`] sets
    /// are added to its fixed colours. (With the `render` feature.)
    #[cfg(feature = "render")]
    pub fit: Option<crate::fit::FitOptions>,
    /// The designer's tweaks ([`crate::tweak`]): the setup, the key/fill ratio, θ and β
    /// change what the placement and the fit aim at; the colours recolour the rig's lights.
    /// Out of range, a usage error naming the flag (`key-fill-ratio`).
    pub tweaks: Tweaks,
}

// Derivable only without the `render` feature, whose fit is on by default.
#[allow(clippy::derivable_impls)]
impl Default for LightOptions {
    fn default() -> Self {
        LightOptions {
            placement: spice::Options::default(),
            bounce: None,
            decision: None,
            #[cfg(feature = "render")]
            fit: Some(crate::fit::FitOptions::default()),
            tweaks: Tweaks::default(),
        }
    }
}

/// The fit's options with the colours the tweaks fix: the fit keeps them and fits the
/// levels. `None` when the fit is off.
#[cfg(feature = "render")]
fn fit_options(options: &LightOptions) -> Option<crate::fit::FitOptions> {
    options.fit.clone().map(|mut f| {
        let tweak = &options.tweaks;
        let linear = |c: Option<[u8; 3]>| c.map(crate::common::colour::rgb8_to_linear);
        f.fixed.key = linear(tweak.key_colour).or(f.fixed.key);
        f.fixed.fill = linear(tweak.fill_colour).or(f.fixed.fill);
        f.fixed.back = linear(tweak.back_colour).or(f.fixed.back);
        f
    })
}

#[cfg(feature = "render")]
/// The fit's previews of `scene` (its own lights, no rig), read on its main character;
/// `None` (with a remark) when the character is not in the camera's view.
fn fit_preview(
    scene: &LoadedScene,
    options: &crate::fit::FitOptions,
    warnings: &mut Vec<String>,
) -> Result<Option<crate::fit::Preview>> {
    let Some(character) = scene.scene.main_character() else {
        return Ok(None);
    };
    let b = character.bounds();
    let bounds = (
        [b.min.x as f32, b.min.y as f32, b.min.z as f32],
        [b.max.x as f32, b.max.y as f32, b.max.z as f32],
    );
    // A scene the renderer cannot draw (an extension it lacks, nothing but degenerate
    // triangles) is placed, not fitted: the placement never needed the renderer.
    let prepared = match prepare_render_scene(scene, None) {
        Ok(p) if p.triangle_count() > 0 => p,
        Ok(_) => return Ok(None),
        Err(e) => {
            warnings.push(format!(
                "the scene cannot be previewed ({e}): the rig is placed, not fitted to the reference"
            ));
            return Ok(None);
        }
    };
    let preview = crate::fit::Preview::from_scene(prepared, bounds, options)
        .map_err(|e| fit_error(scene, e))?;
    if preview.is_none() {
        warnings.push(format!(
            "{} is hardly in the camera's view: the rig is placed, not fitted to the reference",
            character.name
        ));
    }
    Ok(preview)
}

#[cfg(feature = "render")]
fn fit_error(scene: &LoadedScene, e: crate::fit::FitError) -> Error {
    match e {
        crate::fit::FitError::Render(source) => Error::Render {
            file: scene.name.clone(),
            source,
        },
        crate::fit::FitError::Placement(source) => Error::Placement {
            file: scene.name.clone(),
            source,
        },
        crate::fit::FitError::Analysis(source) => Error::Analysis {
            file: scene.name.clone(),
            source,
        },
    }
}

/// A lit scene: the rig document and the placement's remarks.
#[derive(Debug, Clone)]
pub struct Lit {
    /// The rig (ranked alternatives, or a track), with the scene and the light source it was
    /// made from.
    pub document: RigDocument,
    /// Remarks (coarsened grid, clamped FIS inputs, the fit's, ...), about the scene or the
    /// light document.
    pub warnings: Vec<Warning>,
}

/// Light `scene` from `lighting` (SPICE): a timed track gives an animated rig, one key per
/// analysis; a still's analysis gives ranked alternatives. `source` names where the
/// lighting came from (written into the rig document).
///
/// ```
/// use elumination::{analyse, light_scene, load_scene, AnalyseOptions, LightOptions, Reference};
///
/// let lighting = analyse(&Reference::Default, &AnalyseOptions::default())?.lighting;
/// let scene = load_scene(None)?; // the bundled room with a bust
/// let lit = light_scene(&scene, &lighting, "builtin:default-still", &LightOptions::default())?;
/// let rig = lit.document.best().expect("one rig");
/// assert!(rig.lights.iter().any(|l| l.name == "key"));
/// # Ok::<(), elumination::Error>(())
/// ```
pub fn light_scene(
    scene: &LoadedScene,
    lighting: &Lighting,
    source: &str,
    options: &LightOptions,
) -> Result<Lit> {
    light_scene_with(scene, lighting, source, options, &FitPreviews::default())
}

/// The fit's previews of one scene, kept between calls of [`light_scene_with`]: the render
/// scene, the camera's first surfaces and the single-light frames are made once per preview
/// size, so a second fit of the same scene (a tweak in the studio) starts from them. One per
/// scene: it does not notice another scene, or a changed one. Clones share the previews.
#[derive(Debug, Clone, Default)]
pub struct FitPreviews {
    #[cfg(feature = "render")]
    kept: std::sync::Arc<std::sync::Mutex<Vec<KeptPreview>>>,
}

/// A preview size (pixels), its preview (`None` where the scene cannot be fitted) and the
/// remarks that making it gave.
#[cfg(feature = "render")]
type KeptPreview = (
    (u32, u32),
    Option<std::sync::Arc<crate::fit::Preview>>,
    Vec<String>,
);

#[cfg(feature = "render")]
impl FitPreviews {
    /// The preview of `scene` at `options`' size, made on the first call; its remarks are
    /// added to `warnings` on every call.
    fn get(
        &self,
        scene: &LoadedScene,
        options: &crate::fit::FitOptions,
        warnings: &mut Vec<String>,
    ) -> Result<Option<std::sync::Arc<crate::fit::Preview>>> {
        let size = (options.width, options.height);
        if let Ok(kept) = self.kept.lock() {
            if let Some((_, preview, remarks)) = kept.iter().find(|k| k.0 == size) {
                warnings.extend(remarks.iter().cloned());
                return Ok(preview.clone());
            }
        }
        let mut remarks = Vec::new();
        let preview = fit_preview(scene, options, &mut remarks)?.map(std::sync::Arc::new);
        warnings.extend(remarks.iter().cloned());
        if let Ok(mut kept) = self.kept.lock() {
            kept.push((size, preview.clone(), remarks));
        }
        Ok(preview)
    }
}

/// [`light_scene`] with the fit's previews of `scene` kept in `previews` (see
/// [`FitPreviews`]): what the studio calls for every tweak of one scene.
pub fn light_scene_with(
    scene: &LoadedScene,
    lighting: &Lighting,
    source: &str,
    options: &LightOptions,
    previews: &FitPreviews,
) -> Result<Lit> {
    #[cfg(not(feature = "render"))]
    let _ = previews;
    options.placement.validate().map_err(|e| match e {
        spice::SpiceError::InvalidOption { name, message } => Error::invalid_option(name, message),
        e => Error::invalid_option("placement", e),
    })?;
    let tweaked = options
        .tweaks
        .apply_to_lighting(lighting)
        .map_err(|e| Error::invalid_option(e.field.replace('_', "-"), e.message))?;
    let lighting = &tweaked;
    let bounce = options
        .bounce
        .as_ref()
        .unwrap_or_else(|| FisRole::Bounce.builtin());
    let decision = options
        .decision
        .as_ref()
        .unwrap_or_else(|| FisRole::Decision.builtin());
    let systems = Systems { bounce, decision };
    let at = |file: &str| {
        let file = file.to_string();
        move |source| Error::Placement { file, source }
    };
    let Some(first) = lighting.analyses.first() else {
        return Err(at(source)(spice::SpiceError::NoAnalysis));
    };
    let timed = lighting.analyses.iter().any(|a| a.timing.is_some());
    #[cfg_attr(not(feature = "render"), allow(unused_mut))]
    let mut fit_warnings = Vec::new();
    #[cfg(feature = "render")]
    let fitting = match fit_options(options) {
        Some(f) => previews.get(scene, &f, &mut fit_warnings)?.map(|p| (p, f)),
        None => None,
    };
    let mut untimed = None;
    let (content, mut remarks) = if timed {
        #[cfg_attr(not(feature = "render"), allow(unused_mut))]
        let mut placed = spice::plan_track(&scene.scene, lighting, systems, options.placement)
            .map_err(at(source))?;
        #[cfg(feature = "render")]
        if let Some((preview, f)) = &fitting {
            let place = |l: &Lighting| {
                spice::plan_track(&scene.scene, l, systems, options.placement).map(|p| p.track)
            };
            // One key alone, as a still: the direction search on each shot's middle key.
            let planner = spice::Planner::new(&scene.scene, systems, options.placement)
                .map_err(at(&scene.name))?;
            let place_key = |a: &crate::protocol::Analysis| planner.best(a).map(|p| p.rigs);
            placed.track = crate::fit::track::fit_track(preview, lighting, &place, &place_key, f)
                .map_err(|e| fit_error(scene, e))?;
        }
        (RigContent::Track(placed.track), placed.warnings)
    } else {
        // One planner (grid, FIS) for the placement and every placement the fit tries
        // (what `spice::plan` does, kept for the fit).
        let planner = spice::Planner::new(&scene.scene, systems, options.placement)
            .map_err(at(&scene.name))?;
        let mut placed = planner.rigs(first).map_err(at(&scene.name))?;
        let mut remarks = planner.warnings().to_vec();
        remarks.append(&mut placed.warnings);
        placed.warnings = remarks;
        #[cfg(feature = "render")]
        if let Some((preview, f)) = &fitting {
            let best = |a: &crate::protocol::Analysis| planner.best(a).map(|p| p.rigs);
            let ranked = |a: &crate::protocol::Analysis| planner.rigs(a).map(|p| p.rigs);
            let placer = crate::fit::Placer {
                best: &best,
                ranked: &ranked,
            };
            let fitted = crate::fit::fit_still(preview, first, placer, f)
                .map_err(|e| fit_error(scene, e))?;
            placed.rigs = fitted.rigs;
            placed.warnings.extend(fitted.warnings);
        }
        if lighting.analyses.len() > 1 {
            untimed = Some(Warning::new(
                source,
                format!(
                    "{} untimed analyses; rigging the first ({})",
                    lighting.analyses.len(),
                    first.source
                ),
            ));
        }
        (RigContent::Alternatives(placed.rigs), placed.warnings)
    };
    remarks.append(&mut fit_warnings);
    // The placement's and the fit's remarks concern the scene.
    let warnings = untimed
        .into_iter()
        .chain(remarks.into_iter().map(|m| Warning::new(&scene.name, m)))
        .collect();
    let mut document = RigDocument {
        scene: scene.name.clone(),
        source: source.to_string(),
        content,
    };
    options.tweaks.apply_to_rig(&mut document);
    Ok(Lit { document, warnings })
}

/// Recolour `doc`'s lights with `tweaks`' key, fill and back colours (sRGB in, linear RGB
/// written), as [`light_scene`] does with [`LightOptions::tweaks`]: for a caller that keeps
/// one placement and changes only the colours (the studio).
pub fn recolour_rig(doc: &mut RigDocument, tweaks: &Tweaks) {
    tweaks.apply_to_rig(doc);
}

/// One rig of `doc` as a document of its own: alternative `alternative` (0 the best) of a
/// still's rig, or a track's rig at `time` seconds (its first key when `None`), the lights
/// interpolated within a shot and switched at cuts as `elum render` does
/// ([`crate::rig::RigTrack::at`]). An alternative the document lacks is a usage error.
pub fn rig_moment(doc: &RigDocument, alternative: usize, time: Option<f64>) -> Result<RigDocument> {
    let rig = match &doc.content {
        RigContent::Alternatives(rigs) => rigs.get(alternative).cloned().ok_or_else(|| {
            Error::invalid_option(
                "alternative",
                format!(
                    "{alternative} is not below the rig's {} alternatives",
                    rigs.len()
                ),
            )
        })?,
        RigContent::Track(track) => {
            let t = time.unwrap_or_else(|| track.keys.first().map_or(0.0, |(t, _)| *t));
            track.at(t).ok_or_else(|| Error::Rig {
                file: doc.source.clone(),
                source: rig::RigError::Empty,
            })?
        }
    };
    Ok(RigDocument {
        scene: doc.scene.clone(),
        source: doc.source.clone(),
        content: RigContent::Alternatives(vec![rig]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{analyse, load_scene, AnalyseOptions, Reference};

    #[test]
    fn fis_format_is_detected_from_the_first_meaningful_line() {
        assert_eq!(
            FisFormat::detect("% comment\n\n[System]\nName='x'"),
            FisFormat::Fis
        );
        assert_eq!(
            FisFormat::detect("// c\nFUNCTION_BLOCK x\nEND_FUNCTION_BLOCK"),
            FisFormat::Fcl
        );
        assert_eq!(FisFormat::detect(""), FisFormat::Fcl);
    }

    #[test]
    fn builtin_systems_have_their_roles_shape() {
        for role in [FisRole::Bounce, FisRole::Decision] {
            let s = role.builtin();
            assert_eq!(
                (s.input_names().len(), s.output_names().len()),
                role.shape()
            );
        }
    }

    #[test]
    fn a_bad_option_is_a_usage_error_before_any_work() {
        let mut options = AnalyseOptions::default();
        #[cfg(feature = "video")]
        {
            options.video.step_ms = Some(-1.0);
            let e = analyse(&Reference::File("does-not-exist.png".into()), &options).unwrap_err();
            assert!(e.is_usage(), "{e}");
            assert!(e.to_string().starts_with("step-ms"), "{e}");
        }
        options.limits.max_pixels = 0;
        let e = analyse(&Reference::File("does-not-exist.png".into()), &options).unwrap_err();
        assert!(e.is_usage(), "{e}");
        assert_eq!(e.option(), Some("max-pixels"), "{e}");
        let scene = load_scene(None).unwrap();
        let lighting = Lighting::new(Vec::new());
        let mut lo = LightOptions::default();
        lo.placement.range = 0.0;
        let e = light_scene(&scene, &lighting, "x", &lo).unwrap_err();
        assert!(e.is_usage(), "{e}");
        assert!(e.to_string().starts_with("range: "), "{e}");
    }
}
