//! The front door: the few calls that take a user from a reference still or clip to a lit
//! scene, re-exported at the crate root. The `elum` binary and the servers call only these.
//!
//! ```text
//! Reference ──analyse──▶ Lighting ──light_scene(LoadedScene)──▶ Lit ──write_rig──▶ bytes
//!                          │ write_lighting / read_lighting (light XML or JSON)
//! ```

use crate::analysis::{self, DecodeLimits, Params};
use crate::error::{Error, Result};
use crate::fuzzy::{self, System};
use crate::protocol::{self, Lighting, Warning};
use crate::render;
use crate::rig::{self, RigContent, RigDocument};
use crate::scene::{self, Scene};
use crate::spice::{self, Systems};
use crate::study;
use crate::video::{self, MediaKind, VideoError, VideoOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------
// References and their analysis
// ---------------------------------------------------------------------------------------

/// A reference whose lighting is to be read.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// A file: a still or a clip, told apart by its content (never by its name).
    File(PathBuf),
    /// The bytes of a still (an upload, standard input), with the name to report it under.
    StillBytes { name: String, bytes: Vec<u8> },
    /// The bundled default still ([`analysis::DEFAULT_STILL`]).
    Default,
}

impl Reference {
    /// The name the reference is reported under: the path as given, the given name, or
    /// [`analysis::DEFAULT_STILL_NAME`].
    pub fn name(&self) -> String {
        match self {
            Reference::File(p) => p.display().to_string(),
            Reference::StillBytes { name, .. } => name.clone(),
            Reference::Default => analysis::DEFAULT_STILL_NAME.to_string(),
        }
    }
}

/// What a reference is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceKind {
    /// One image: one analysis.
    Still,
    /// A video: a timed light track.
    Clip,
}

/// What probing a file found, before any decoding.
enum Probe {
    Still,
    Clip,
    /// Neither the image crate nor FFmpeg recognised it; the still decoder then gives the
    /// precise cause (missing, empty, a directory, ...), or FFmpeg's reason when it only
    /// says "not an image".
    Unknown(VideoError),
}

fn probe(path: &Path) -> Probe {
    if !path.is_file() {
        return Probe::Still;
    }
    match video::probe(path) {
        Ok(MediaKind::Still { .. }) => Probe::Still,
        // FFmpeg's image demuxers (image2, png_pipe, ...) open stills too: those go to the
        // still decoder, which knows more about them.
        Ok(MediaKind::Video(info))
            if info.container == "image2" || info.container.ends_with("_pipe") =>
        {
            Probe::Still
        }
        Ok(MediaKind::Video(_)) => Probe::Clip,
        Err(e) => Probe::Unknown(e),
    }
}

/// Whether `path` holds a still or a clip, by content: the image crate's magic bytes first,
/// then libavformat. A file that is neither gives the still decoder's or FFmpeg's cause.
pub fn reference_kind(path: &Path) -> Result<ReferenceKind> {
    let file = path.display().to_string();
    match probe(path) {
        Probe::Clip => Ok(ReferenceKind::Clip),
        Probe::Still if path.is_file() => Ok(ReferenceKind::Still),
        Probe::Still => match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => Err(Error::Analysis {
                file,
                source: analysis::AnalysisError::IsDirectory,
            }),
            Ok(_) => Ok(ReferenceKind::Still),
            Err(e) => Err(Error::io(file, &e)),
        },
        Probe::Unknown(source) => Err(Error::Video { file, source }),
    }
}

/// A subject mask from an image file (`--subject-mask`): a pixel belongs to the subject when
/// it is opaque and its linear luminance is above one half (white on black, or any mask
/// with transparency). Its size must be the reference's (checked when analysing).
pub fn read_subject_mask(path: &Path) -> Result<analysis::SubjectSpec> {
    let file = path.display().to_string();
    let decoded = analysis::decode_file(path, &DecodeLimits::default()).map_err(|source| {
        Error::Analysis {
            file: file.clone(),
            source,
        }
    })?;
    let luma = |i: usize| -> f32 {
        let rgb = match &decoded.pixels {
            analysis::Pixels::Srgb8(c) => {
                [c[3 * i], c[3 * i + 1], c[3 * i + 2]].map(analysis::srgb8_to_linear)
            }
            analysis::Pixels::Linear(v) => [v[3 * i], v[3 * i + 1], v[3 * i + 2]],
        };
        analysis::luminance::luminance(rgb)
    };
    let n = decoded.width as usize * decoded.height as usize;
    let pixels: Vec<bool> = (0..n)
        .map(|i| decoded.transparent.as_ref().is_none_or(|t| !t[i]) && luma(i) > 0.5)
        .collect();
    let spec = analysis::SubjectSpec::Mask {
        width: decoded.width,
        height: decoded.height,
        pixels: std::sync::Arc::new(pixels),
    };
    spec.check(decoded.width, decoded.height)
        .map_err(|e| Error::Analysis {
            file,
            source: e.into(),
        })?;
    Ok(spec)
}

/// How references are analysed.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyseOptions {
    /// Parameters for stills (working side [`analysis::WORKING_SIDE`] by default).
    pub still: Params,
    /// Parameters for the frames of clips (working side [`analysis::CLIP_WORKING_SIDE`]).
    pub clip: Params,
    /// Limits checked from an image's header before anything is allocated.
    pub limits: DecodeLimits,
    /// How clips are sampled, cut and smoothed.
    pub video: VideoOptions,
    /// Also make the stencil preview of each still ([`Analysed::stencil_preview`]).
    pub stencil_preview: bool,
}

impl Default for AnalyseOptions {
    fn default() -> Self {
        AnalyseOptions {
            still: Params::default(),
            clip: Params::for_clips(),
            limits: DecodeLimits::default(),
            video: VideoOptions::default(),
            stencil_preview: false,
        }
    }
}

impl AnalyseOptions {
    /// Refuse option values the analysis cannot use, naming the option.
    pub fn validate(&self) -> Result<()> {
        for p in [&self.still, &self.clip] {
            p.validate()
                .map_err(|e| Error::InvalidOption(e.to_string()))?;
        }
        if self.limits.max_pixels == 0 {
            return Err(Error::InvalidOption(
                "max-pixels: must be at least 1".into(),
            ));
        }
        self.video
            .validate()
            .map_err(|e| Error::InvalidOption(e.to_string()))
    }
}

/// What the analysis of one reference gave.
#[derive(Debug, Clone)]
pub struct Analysed {
    /// One analysis for a still; the timed track, cuts and warnings for a clip. Warnings of
    /// a still are in `lighting.warnings` too.
    pub lighting: Lighting,
    pub kind: ReferenceKind,
    /// The stencil preview (the stencil blended over the still), when asked for.
    pub stencil_preview: Option<image::RgbImage>,
    /// The still itself as the analyser decoded it (8-bit sRGB, EXIF orientation applied),
    /// when the stencil preview is asked for (the contact sheet shows both).
    pub picture: Option<image::RgbImage>,
}

/// Progress of [`analyse`] and [`analyse_batch`], for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress<'a> {
    /// `done` of the batch's `total` stills are analysed.
    Stills { done: usize, total: usize },
    /// Frames of one clip (named as its reference).
    Clip {
        reference: &'a str,
        progress: video::Progress,
    },
    /// A clip's analysis ended (successfully or not).
    ClipDone { reference: &'a str },
}

/// Read the lighting of one reference: a still gives one analysis, a clip a light track.
///
/// ```
/// use elumination::{analyse, AnalyseOptions, Reference, ReferenceKind};
///
/// let analysed = analyse(&Reference::Default, &AnalyseOptions::default())?;
/// assert_eq!(analysed.kind, ReferenceKind::Still);
/// let a = &analysed.lighting.analyses[0];
/// assert!((0.0..360.0).contains(&a.direction.theta));
/// assert!((0.0..=1.0).contains(&a.entropy));
/// # Ok::<(), elumination::Error>(())
/// ```
pub fn analyse(reference: &Reference, options: &AnalyseOptions) -> Result<Analysed> {
    analyse_with_progress(reference, options, &|_| {})
}

/// [`analyse`], reporting progress (frames of a clip) to `progress`.
pub fn analyse_with_progress(
    reference: &Reference,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    options.validate()?;
    analyse_checked(reference, options, progress)
}

fn analyse_checked(
    reference: &Reference,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    match reference {
        Reference::File(path) => match probe(path) {
            Probe::Clip => analyse_clip(path, options, progress),
            Probe::Still => analyse_still(reference, options),
            Probe::Unknown(video_error) => match analyse_still(reference, options) {
                // Not an image: say that it is no video either, with FFmpeg's reason.
                Err(Error::Analysis {
                    file,
                    source: analysis::AnalysisError::UnrecognisedFormat { .. },
                }) => Err(Error::Video {
                    file,
                    source: video_error,
                }),
                other => other,
            },
        },
        _ => analyse_still(reference, options),
    }
}

/// Analyse several references: stills in parallel, then clips one after another (each
/// already decodes and analyses in parallel). One result per reference, in order; a failed
/// reference does not stop the others.
pub fn analyse_batch(
    references: &[Reference],
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Vec<Result<Analysed>>> {
    options.validate()?;
    let clips: Vec<bool> = references
        .par_iter()
        .map(|r| matches!(r, Reference::File(p) if matches!(probe(p), Probe::Clip)))
        .collect();
    let total = clips.iter().filter(|c| !**c).count();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<Option<Result<Analysed>>> = references
        .par_iter()
        .zip(clips.par_iter())
        .map(|(r, &clip)| {
            if clip {
                return None;
            }
            let result = analyse_checked(r, options, progress);
            let done = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(Progress::Stills { done, total });
            Some(result)
        })
        .collect();
    for ((r, &clip), slot) in references.iter().zip(&clips).zip(results.iter_mut()) {
        if clip {
            *slot = Some(analyse_checked(r, options, progress));
        }
    }
    Ok(results.into_iter().flatten().collect())
}

fn analyse_still(reference: &Reference, options: &AnalyseOptions) -> Result<Analysed> {
    let name = reference.name();
    let failed = |source| Error::Analysis {
        file: name.clone(),
        source,
    };
    let decoded = match reference {
        Reference::Default => analysis::decode_bytes(analysis::DEFAULT_STILL, &options.limits),
        Reference::StillBytes { bytes, .. } => analysis::decode_bytes(bytes, &options.limits),
        Reference::File(p) => analysis::decode_file(p, &options.limits),
    }
    .map_err(failed)?;
    let report = analysis::analyse(&decoded, &name, &options.still).map_err(failed)?;
    let (stencil_preview, picture) = if options.stencil_preview {
        let preview = analysis::stencil_preview(&decoded, &report).map_err(failed)?;
        let samples = decoded.pixels.len();
        let bytes = (0..samples).map(|i| decoded.pixels.srgb8(i)).collect();
        let picture = image::RgbImage::from_raw(decoded.width, decoded.height, bytes);
        (Some(preview), picture)
    } else {
        (None, None)
    };
    let mut lighting = Lighting::new(vec![report.analysis]);
    lighting.warnings = report
        .warnings
        .into_iter()
        .map(|message| Warning {
            source: name.clone(),
            time: None,
            message,
        })
        .collect();
    Ok(Analysed {
        lighting,
        kind: ReferenceKind::Still,
        stencil_preview,
        picture,
    })
}

fn analyse_clip(
    path: &Path,
    options: &AnalyseOptions,
    progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<Analysed> {
    let name = path.display().to_string();
    let result = video::analyse_clip(path, &options.video, &options.clip, &mut |p| {
        progress(Progress::Clip {
            reference: &name,
            progress: p,
        })
    });
    progress(Progress::ClipDone { reference: &name });
    let outcome = result.map_err(|source| Error::Video {
        file: name.clone(),
        source,
    })?;
    Ok(Analysed {
        lighting: outcome.lighting,
        kind: ReferenceKind::Clip,
        stencil_preview: None,
        picture: None,
    })
}

// ---------------------------------------------------------------------------------------
// Light documents
// ---------------------------------------------------------------------------------------

/// The two forms of the light document (docs/protocol.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LightFormat {
    /// The light XML.
    Xml,
    /// The same content as JSON.
    Json,
}

/// A light document as text in the chosen form.
pub fn write_lighting(doc: &Lighting, format: LightFormat) -> String {
    match format {
        LightFormat::Xml => protocol::xml::to_string(doc),
        LightFormat::Json => protocol::json::to_string(doc),
    }
}

/// Read a light document (XML or JSON, told apart by content) from bytes; `name` is the
/// file name errors carry. A still, a clip or other binary data is refused with a message
/// that says what it is.
pub fn read_lighting_bytes(name: &str, bytes: &[u8]) -> Result<Lighting> {
    protocol::from_slice(bytes).map_err(|source| Error::Lighting {
        file: name.to_string(),
        source,
    })
}

/// Read a light document from a file ([`read_lighting_bytes`]).
pub fn read_lighting(path: &Path) -> Result<Lighting> {
    read_lighting_bytes(&path.display().to_string(), &crate::files::read(path)?)
}

// ---------------------------------------------------------------------------------------
// Scenes, fuzzy systems and the placement
// ---------------------------------------------------------------------------------------

/// A scene with the name it is reported under.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The file path as given, or [`scene::DEFAULT_SCENE_NAME`].
    pub name: String,
    pub scene: Scene,
    /// The user's glTF document, when the scene is one: [`write_rig`] writes the rig into
    /// it rather than into a set of boxes.
    pub gltf: Option<scene::gltf::GltfFile>,
}

/// Read and check a scene (native scene XML, glTF or GLB, by content); `None` gives the
/// bundled default set (a room with a bust).
pub fn load_scene(path: Option<&Path>) -> Result<LoadedScene> {
    let Some(path) = path else {
        let (scene, file) = scene::default_scene_file();
        return Ok(LoadedScene {
            name: scene::DEFAULT_SCENE_NAME.to_string(),
            scene,
            gltf: Some(file),
        });
    };
    let name = path.display().to_string();
    let failed = |source| Error::Scene {
        file: name.clone(),
        source,
    };
    let (scene, gltf) = match scene::read(path) {
        Err(scene::SceneError::Io(e)) => return Err(Error::io(name, &e)),
        other => other.map_err(failed)?,
    };
    scene.validate().map_err(failed)?;
    Ok(LoadedScene { name, scene, gltf })
}

/// `scene` without the rig `elum rig` wrote into it (`rig::merge::strip`), for lighting
/// it again: the new rig replaces the old one instead of joining it (and the old lights
/// do not count as the scene's own). A remark says what was done; a scene with no rig
/// comes back as it was, with none.
pub fn without_rig(scene: LoadedScene) -> Result<(LoadedScene, Option<String>)> {
    let Some(file) = &scene.gltf else {
        return Ok((scene, None));
    };
    match rig::merge::strip(file) {
        rig::merge::Stripped::NoRig => Ok((scene, None)),
        rig::merge::Stripped::Tangled(reason) => {
            let remark = format!(
                "{}: {reason}: its elumination rig stays, and counts as the scene's own lights",
                scene.name
            );
            Ok((scene, Some(remark)))
        }
        rig::merge::Stripped::Removed { file, lights } => {
            let failed = |source| Error::Scene {
                file: scene.name.clone(),
                source,
            };
            let fallback = Path::new(&scene.name)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let stripped = scene::gltf::from_file(&file, &fallback).map_err(failed)?;
            stripped.validate().map_err(failed)?;
            let remark = format!(
                "{}: carries a rig elumination wrote ({lights} lights); the new rig replaces it",
                scene.name
            );
            Ok((
                LoadedScene {
                    name: scene.name.clone(),
                    scene: stripped,
                    gltf: Some(file),
                },
                Some(remark),
            ))
        }
    }
}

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
    let bytes = crate::files::read(path)?;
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
    /// `None`: the paper's placement alone (`--no-fit`).
    pub fit: Option<crate::fit::FitOptions>,
}

impl Default for LightOptions {
    fn default() -> Self {
        LightOptions {
            placement: spice::Options::default(),
            bounce: None,
            decision: None,
            fit: Some(crate::fit::FitOptions::default()),
        }
    }
}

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
    let preview =
        crate::fit::Preview::new(&prepared, bounds, options).map_err(|e| fit_error(scene, e))?;
    if preview.is_none() {
        warnings.push(format!(
            "{} is hardly in the camera's view: the rig is placed, not fitted to the reference",
            character.name
        ));
    }
    Ok(preview)
}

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
    pub document: RigDocument,
    /// Remarks (coarsened grid, clamped FIS inputs, ...), each a sentence.
    pub warnings: Vec<String>,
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
    options.placement.validate().map_err(|e| match e {
        spice::SpiceError::InvalidOption { name, message } => {
            Error::InvalidOption(format!("{name}: {message}"))
        }
        e => Error::InvalidOption(e.to_string()),
    })?;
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
    let mut fit_warnings = Vec::new();
    let preview = match &options.fit {
        Some(f) => fit_preview(scene, f, &mut fit_warnings)?,
        None => None,
    };
    let (content, mut warnings) = if timed {
        let mut placed = spice::plan_track(&scene.scene, lighting, systems, options.placement)
            .map_err(at(source))?;
        if let (Some(preview), Some(f)) = (&preview, &options.fit) {
            let place = |l: &Lighting| {
                spice::plan_track(&scene.scene, l, systems, options.placement).map(|p| p.track)
            };
            // One key alone, as a still: the direction search on each shot's middle key.
            let planner = spice::Planner::new(&scene.scene, systems, options.placement)
                .map_err(at(&scene.name))?;
            let place_key = |a: &crate::protocol::Analysis| planner.rigs(a).map(|p| p.rigs);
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
        if let (Some(preview), Some(f)) = (&preview, &options.fit) {
            let place = |a: &crate::protocol::Analysis| planner.rigs(a).map(|p| p.rigs);
            let fitted = crate::fit::fit_still(preview, first, &place, f)
                .map_err(|e| fit_error(scene, e))?;
            placed.rigs = fitted.rigs;
            placed.warnings.extend(fitted.warnings);
        }
        if lighting.analyses.len() > 1 {
            placed.warnings.insert(
                0,
                format!(
                    "{source}: {} untimed analyses; rigging the first ({})",
                    lighting.analyses.len(),
                    first.source
                ),
            );
        }
        (RigContent::Alternatives(placed.rigs), placed.warnings)
    };
    warnings.append(&mut fit_warnings);
    Ok(Lit {
        document: RigDocument {
            scene: scene.name.clone(),
            source: source.to_string(),
            content,
        },
        warnings,
    })
}

// ---------------------------------------------------------------------------------------
// Rig writers
// ---------------------------------------------------------------------------------------

/// The files a rig is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigFormat {
    /// The rig XML (docs/rig.md).
    Xml,
    /// glTF 2.0 JSON with embedded buffers and KHR_lights_punctual.
    Gltf,
    /// Binary glTF.
    Glb,
}

impl RigFormat {
    /// The format a file name asks for: `.xml`, `.gltf` or `.glb` (any case).
    pub fn from_path(path: &Path) -> Result<RigFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("xml") => Ok(RigFormat::Xml),
            Some("gltf") => Ok(RigFormat::Gltf),
            Some("glb") => Ok(RigFormat::Glb),
            _ => Err(Error::Io {
                file: path.display().to_string(),
                cause: "unknown output format: use a .xml, .gltf or .glb file name".into(),
            }),
        }
    }
}

/// A rig document as the bytes of a file in `format`. As glTF, a scene read from a glTF
/// file is written back whole with the rig added (`docs/rig.md`, "Your scene, kept"); the
/// scene XML and the bundled scenes are written as a set of boxes with the rig.
pub fn write_rig(doc: &RigDocument, scene: &LoadedScene, format: RigFormat) -> Result<Vec<u8>> {
    let failed = |source| Error::Rig {
        file: scene.name.clone(),
        source,
    };
    let container = match format {
        RigFormat::Xml => return Ok(rig::xml::write(doc).into_bytes()),
        RigFormat::Gltf => rig::gltf::Container::Gltf,
        RigFormat::Glb => rig::gltf::Container::Glb,
    };
    match &scene.gltf {
        Some(file) => rig::merge::merge(file, doc, container),
        None => rig::gltf::write(
            &scaled_lights(&scene.scene, doc),
            doc,
            rig::gltf::Set::Boxes,
            container,
        ),
    }
    .map_err(failed)
}

/// A set of boxes (scene XML or bundled) with its own lights at the fit's shared factor
/// (the user's glTF keeps its levels in extras instead: `rig::merge`).
fn scaled_lights(scene: &crate::Scene, doc: &RigDocument) -> crate::Scene {
    let mut s = scene.clone();
    if let Some(f) = doc
        .scene_light_factor()
        .filter(|f| f.is_finite() && *f >= 0.0)
    {
        for l in &mut s.lights {
            l.intensity *= f;
        }
    }
    s
}

/// The rig's lights and the scene's cameras alone, as a small glTF (`format` `Gltf` or
/// `Glb`) to merge into another file; rig XML has no set to leave out, so `Xml` writes the
/// rig XML.
pub fn write_rig_lights(
    doc: &RigDocument,
    scene: &LoadedScene,
    format: RigFormat,
) -> Result<Vec<u8>> {
    let container = match format {
        RigFormat::Xml => return Ok(rig::xml::write(doc).into_bytes()),
        RigFormat::Gltf => rig::gltf::Container::Gltf,
        RigFormat::Glb => rig::gltf::Container::Glb,
    };
    rig::gltf::write(&scene.scene, doc, rig::gltf::Set::CamerasOnly, container).map_err(|source| {
        Error::Rig {
            file: scene.name.clone(),
            source,
        }
    })
}

/// Read a rig XML document (written by [`write_rig`] as `.xml`).
pub fn read_rig(path: &Path) -> Result<RigDocument> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(&name, &e))?;
    let text = std::str::from_utf8(&bytes).map_err(|_| Error::Rig {
        file: name.clone(),
        source: rig::RigError::Xml {
            line: 1,
            message: "not a rig XML document (not UTF-8 text)".into(),
        },
    })?;
    rig::xml::read(text).map_err(|source| Error::Rig { file: name, source })
}

/// The picture formats [`write_render`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PictureFormat {
    /// 8-bit sRGB PNG: exposed and tone-mapped (`docs/render.md`).
    Png,
    /// OpenEXR: the linear framebuffer in cd/m², not exposed, not tone-mapped.
    Exr,
}

impl PictureFormat {
    /// The format a path's extension names (`.png`, `.exr`, case-insensitive).
    pub fn from_path(path: &Path) -> Result<PictureFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("png") => Ok(PictureFormat::Png),
            Some("exr") => Ok(PictureFormat::Exr),
            _ => Err(Error::InvalidOption(format!(
                "output: {}: the format follows the extension: .png or .exr (or a movie: .mp4, .mkv, .mov)",
                path.display()
            ))),
        }
    }
}

/// Render `scene` (issue 12's renderer, `docs/render.md`): lit by `rig` when given (in the
/// user's own glTF, beside its own lights, as `elum rig` writes it; the best alternative or
/// a track's first key), else by the scene's own lights.
pub fn render_scene(
    scene: &LoadedScene,
    rig: Option<&RigDocument>,
    options: &render::RenderOptions,
) -> Result<render::Frame> {
    render_scene_from(scene, rig, None, options)
}

/// [`render_scene`] through `camera` when given, in place of the camera `options` name or
/// the scene's own (the studio's snapshot of the page's view). The camera is in the
/// scene's frame (metres, glTF's right-handed Y up), e.g. [`render::Camera::look_at`]
/// with a vertical field of view in radians; the picture's aspect is `options`' width
/// over height, as for every camera.
pub fn render_scene_from(
    scene: &LoadedScene,
    rig: Option<&RigDocument>,
    camera: Option<&render::Camera>,
    options: &render::RenderOptions,
) -> Result<render::Frame> {
    let failed = |source| Error::Render {
        file: scene.name.clone(),
        source,
    };
    options
        .check()
        .map_err(|e| Error::InvalidOption(format!("size: {e}")))?;
    let prepared = prepare_render_scene(scene, rig)?;
    if prepared.triangle_count() == 0 && prepared.degenerate_triangles() > 0 {
        return Err(failed(render::RenderError::Gltf {
            path: "meshes".into(),
            message: format!(
                "all {} triangles are degenerate (zero area): nothing to render",
                prepared.degenerate_triangles()
            ),
        }));
    }
    let rendered = match camera {
        Some(camera) => render::render_with_camera(&prepared, camera, options),
        None => render::render(&prepared, options),
    };
    rendered.map_err(|e| match e {
        e @ render::RenderError::UnknownCamera { .. } => {
            Error::InvalidOption(format!("camera: {e}"))
        }
        e => failed(e),
    })
}

/// The render scene of `scene` lit by `rig` (as [`render_scene`] renders it).
fn prepare_render_scene(
    scene: &LoadedScene,
    rig: Option<&RigDocument>,
) -> Result<render::RenderScene> {
    let failed = |source| Error::Render {
        file: scene.name.clone(),
        source,
    };
    match (&scene.gltf, rig) {
        (Some(file), Some(doc)) => {
            let bytes = rig::merge::merge(file, doc, rig::gltf::Container::Glb).map_err(|e| {
                Error::Rig {
                    file: scene.name.clone(),
                    source: e,
                }
            })?;
            render::RenderScene::from_gltf_slice(&bytes, None)
        }
        (Some(file), None) => {
            let bytes = rig::gltf::glb(&file.json, file.bin.clone()).map_err(|e| Error::Rig {
                file: scene.name.clone(),
                source: e,
            })?;
            render::RenderScene::from_gltf_slice(&bytes, file.base.as_deref())
        }
        (None, Some(doc)) => render::RenderScene::from_rig(&scaled_lights(&scene.scene, doc), doc),
        (None, None) => render::RenderScene::from_scene(&scene.scene),
    }
    .map_err(failed)
}

/// Render a movie of `rig`'s light track on `scene` to `output` (`.mp4`, `.mkv`, ...;
/// `docs/render.md`, "Movies"): one frame per output frame, the lights interpolated within
/// shots and switched at cuts ([`crate::rig::RigTrack::at`]). `reference` is the clip the
/// track was read from: its frame rate and length, and with `options.beside` its frames
/// next to the render. A rig of alternatives gives a still movie of its best rig.
/// `progress(done, total)` after every frame.
pub fn render_movie(
    scene: &LoadedScene,
    rig: &RigDocument,
    reference: Option<&Path>,
    output: &Path,
    options: &crate::movie::MovieOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<crate::movie::MovieReport> {
    use crate::movie::MovieError;
    options
        .render
        .check()
        .map_err(|e| Error::InvalidOption(format!("size: {e}")))?;
    let track = match &rig.content {
        RigContent::Track(t) => t.clone(),
        RigContent::Alternatives(v) => rig::RigTrack {
            keys: v.first().map(|r| (0.0, r.clone())).into_iter().collect(),
            cuts: Vec::new(),
        },
    };
    let prepared = prepare_render_scene(scene, Some(rig))?;
    let video_error = |file: &Path, source: VideoError| match source {
        VideoError::InvalidOption { name, message } => {
            Error::InvalidOption(format!("{name}: {message}"))
        }
        source => Error::Video {
            file: file.display().to_string(),
            source,
        },
    };
    crate::movie::render_movie(&prepared, &track, reference, output, options, progress).map_err(
        |e| match e {
            MovieError::Reference(source) => {
                video_error(reference.unwrap_or(Path::new("reference")), source)
            }
            MovieError::Output(source) => video_error(output, source),
            MovieError::Render(e @ render::RenderError::UnknownCamera { .. }) => {
                Error::InvalidOption(format!("camera: {e}"))
            }
            MovieError::Render(source) => Error::Render {
                file: scene.name.clone(),
                source,
            },
            MovieError::EmptyTrack => Error::Rig {
                file: rig.source.clone(),
                source: rig::RigError::Empty,
            },
            MovieError::Option(message) => Error::InvalidOption(message),
        },
    )
}

/// A rendered frame as the bytes of a picture file; PNG is exposed by `exposure_ev` (0 =
/// Blender's exposure 0 for the same glTF) and tone-mapped with the ACES fit.
pub fn write_render(
    frame: &render::Frame,
    format: PictureFormat,
    exposure_ev: f32,
) -> Result<Vec<u8>> {
    let failed = |source| Error::Render {
        file: "the picture".into(),
        source,
    };
    match format {
        PictureFormat::Png => frame
            .to_png_bytes(&render::ToneMapping {
                exposure_ev,
                ..render::ToneMapping::default()
            })
            .map_err(failed),
        PictureFormat::Exr => frame.to_exr_bytes().map_err(failed),
    }
}

/// `lighting` with `tweaks` applied to every analysis (setup, key/fill ratio, θ, β:
/// [`crate::tweak`]), ready for [`light_scene`]. A tweak out of range is a usage error.
pub fn apply_tweaks(lighting: &Lighting, tweaks: &crate::tweak::Tweaks) -> Result<Lighting> {
    tweaks
        .apply_to_lighting(lighting)
        .map_err(|e| Error::InvalidOption(e.to_string()))
}

/// Recolour `doc`'s lights with `tweaks`' key, fill and back colours (sRGB in, linear RGB
/// written).
pub fn recolour_rig(doc: &mut RigDocument, tweaks: &crate::tweak::Tweaks) {
    tweaks.apply_to_rig(doc);
}

/// One rig of `doc` as a document of its own: alternative `alternative` (0 the best) of a
/// still's rig, or a track's rig at `time` seconds (its first key when `None`), the lights
/// interpolated within a shot and switched at cuts as `elum render` does
/// ([`crate::rig::RigTrack::at`]). An alternative the document lacks is a usage error.
pub fn rig_moment(doc: &RigDocument, alternative: usize, time: Option<f64>) -> Result<RigDocument> {
    let rig = match &doc.content {
        RigContent::Alternatives(rigs) => rigs.get(alternative).cloned().ok_or_else(|| {
            Error::InvalidOption(format!(
                "alternative: {alternative} is not below the rig's {} alternatives",
                rigs.len()
            ))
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

/// The scene alone as GLB, with no rig: a glTF scene as the user wrote it (its own lights
/// kept), a scene XML or a bundled scene as its set of boxes.
pub fn write_scene_alone(scene: &LoadedScene) -> Result<Vec<u8>> {
    let failed = |source| Error::Rig {
        file: scene.name.clone(),
        source,
    };
    match &scene.gltf {
        Some(file) => rig::gltf::glb(&file.json, file.bin.clone()).map_err(failed),
        None => {
            let empty = RigDocument {
                scene: scene.name.clone(),
                source: String::new(),
                content: RigContent::Alternatives(vec![rig::Rig {
                    setup: crate::protocol::Setup::CrossKeys,
                    lights: Vec::new(),
                    score: 0.0,
                    fit: None,
                }]),
            };
            rig::gltf::write(
                &scene.scene,
                &empty,
                rig::gltf::Set::Boxes,
                rig::gltf::Container::Glb,
            )
            .map_err(failed)
        }
    }
}

/// Open a clip to read its frames by time ([`clip_frame`]).
pub fn open_clip(path: &Path) -> Result<crate::ClipFrames> {
    crate::ClipFrames::open(path).map_err(|source| Error::Video {
        file: path.display().to_string(),
        source,
    })
}

/// The frame `clip` shows at `t` seconds (times must not go backwards between calls).
pub fn clip_frame(clip: &mut crate::ClipFrames, path: &Path, t: f64) -> Result<image::RgbImage> {
    clip.at(t).cloned().map_err(|source| Error::Video {
        file: path.display().to_string(),
        source,
    })
}

/// Run the studio (`docs/studio.md`) on `scene` (from [`load_scene`]): the live link on
/// `config.tcp`, the page and its API on `config.http`, until the process ends. `on_start` is told the bound addresses; `log`
/// gets one line per refused document. Fails when a port cannot be bound.
pub fn run_studio(
    config: &crate::studio::Config,
    scene: LoadedScene,
    on_start: impl FnOnce(crate::studio::Listening),
    log: std::sync::Arc<dyn Fn(String) + Send + Sync>,
) -> Result<()> {
    let studio = crate::studio::Studio::new(scene)?;
    crate::studio::run(config, studio, on_start, log).map_err(|(address, e)| Error::io(address, &e))
}

/// Send a light document to a running studio's live link at `address` (`HOST:PORT`) and
/// return its answer line (`ok: ...` or `error: ...`). With `token`, the document goes
/// after a first line `token: TOKEN` (what a studio with a token needs).
pub fn send_to_studio(address: &str, token: Option<&str>, document: &[u8]) -> Result<String> {
    let mut bytes = Vec::with_capacity(document.len() + 80);
    if let Some(t) = token {
        crate::studio::check_token(t).map_err(|e| Error::InvalidOption(format!("token: {e}")))?;
        bytes.extend_from_slice(format!("token: {t}\n").as_bytes());
    }
    bytes.extend_from_slice(document);
    crate::studio::link::send(address, &bytes, std::time::Duration::from_secs(30))
        .map_err(|e| Error::io(address, &e))
}

/// A new random token (128 bits from the operating system, 32 hex digits), as the studio
/// makes for `--public` and the study server for its admin page.
pub fn random_token() -> Result<String> {
    crate::serving::random_token().map_err(|e| Error::Io {
        file: "the token".into(),
        cause: format!("no random numbers from the operating system: {e}"),
    })
}

/// SPICE Table 16-style text report of a rig document (each added light's position, spot
/// angle and intensity).
pub fn rig_report(doc: &RigDocument) -> String {
    rig::report::table16(doc)
}

// ---------------------------------------------------------------------------------------
// Mood studies
// ---------------------------------------------------------------------------------------

/// Read a study's ratings in the long format (`participant,image_set,category,group,rating`,
/// optionally `query`; other columns ignored), the columns found by `columns` (our own
/// names: [`study::ratings::Columns::default`]). Comma, semicolon and tab separators, a
/// UTF-8 byte-order mark and CRLF line ends are accepted
/// ([`study::ratings::read_long_with`]).
pub fn read_ratings(
    path: &Path,
    columns: &study::ratings::Columns,
) -> Result<Vec<study::ratings::Rating>> {
    let file = path.display().to_string();
    let bytes = crate::files::read(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| Error::Io {
        file: file.clone(),
        cause: if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
            "is UTF-16 text; save it as UTF-8 (\"CSV UTF-8\")".into()
        } else {
            "is not UTF-8 text (a CSV file of ratings expected)".into()
        },
    })?;
    study::ratings::read_long_with(text, columns).map_err(|source| Error::Study { file, source })
}

/// Compare the input and result ratings of every image set and category: Mann-Whitney U
/// (Figure 4), the paired Wilcoxon test, effect sizes, Holm and BH adjustments. `file`
/// names the ratings in errors.
pub fn compare_ratings(
    file: &str,
    ratings: &[study::ratings::Rating],
    method: study::stats::Method,
    alpha: f64,
) -> Result<Vec<study::Comparison>> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(Error::InvalidOption(format!(
            "alpha: must be in (0, 1), got {alpha}"
        )));
    }
    study::compare(ratings, method, alpha).map_err(|source| Error::Study {
        file: file.to_string(),
        source,
    })
}

/// How `elum study make --render` makes a set's result: the input analysed, the scene lit
/// from it ([`light_scene`]) and rendered ([`render_scene`]) as PNG at exposure 0.
#[derive(Debug, Clone, Default)]
pub struct StudyRender {
    /// The scene (`None`: the bundled room with a bust).
    pub scene: Option<PathBuf>,
    pub options: render::RenderOptions,
}

/// What [`make_study`] builds.
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// (input, result) per set; a set without a result needs `render`.
    pub sets: Vec<(PathBuf, Option<PathBuf>)>,
    /// Images rated but in no set.
    pub fillers: Vec<PathBuf>,
    /// How many queries (orderings).
    pub queries: usize,
    /// The seed of the orderings (`None`: drawn from the operating system, and recorded).
    pub seed: Option<u64>,
    pub render: Option<StudyRender>,
    /// Replace a study already in the directory (never one that has answers).
    pub replace: bool,
    pub title: String,
}

/// Build a study's directory (`docs/study.md`): the images copied in (results rendered
/// where asked), and `study.json` with the sets, the paper's categories and Likert labels,
/// and the seeded queries. `progress` hears about each render.
pub fn make_study(
    dir: &Path,
    request: &StudyRequest,
    progress: &mut dyn FnMut(&str),
) -> Result<study::make::Summary> {
    use study::make::{self, ImageFile};
    if request.sets.is_empty() {
        return Err(Error::InvalidOption(
            "set: give at least one --set INPUT:RESULT".into(),
        ));
    }
    if request.queries == 0 {
        return Err(Error::InvalidOption("queries: must be at least 1".into()));
    }
    for (input, result) in &request.sets {
        if result.is_none() && request.render.is_none() {
            return Err(Error::InvalidOption(format!(
                "set: {}: no RESULT; give INPUT:RESULT, or --render to render it",
                input.display()
            )));
        }
    }
    make::check_target(dir, request.replace)?;
    let read = |path: &Path| -> Result<ImageFile> {
        let bytes = crate::files::read(path)?;
        let ext = make::browser_format(&bytes).map_err(|source| Error::Study {
            file: path.display().to_string(),
            source,
        })?;
        Ok(ImageFile {
            bytes,
            ext,
            source: path.display().to_string(),
        })
    };
    let scene = match &request.render {
        Some(r) if request.sets.iter().any(|s| s.1.is_none()) => {
            Some(load_scene(r.scene.as_deref())?)
        }
        _ => None,
    };
    let mut sets = Vec::new();
    let mut rendered = Vec::new();
    for (k, (input, result)) in request.sets.iter().enumerate() {
        let input_file = read(input)?;
        let result_file = match (result, &scene, &request.render) {
            (Some(r), ..) => read(r)?,
            (None, Some(scene), Some(how)) => {
                let name = format!("set{}", k + 1);
                progress(&format!(
                    "{name}: rendering the result of {}",
                    input.display()
                ));
                let reference = Reference::File(input.clone());
                let lighting = analyse(&reference, &AnalyseOptions::default())?.lighting;
                let lit = light_scene(
                    scene,
                    &lighting,
                    &reference.name(),
                    &LightOptions::default(),
                )?;
                let frame = render_scene(scene, Some(&lit.document), &how.options)?;
                rendered.push(name);
                ImageFile {
                    bytes: write_render(&frame, PictureFormat::Png, 0.0)?,
                    ext: "png",
                    source: format!(
                        "rendered by elum from {} on {}",
                        input.display(),
                        scene.name
                    ),
                }
            }
            _ => unreachable!("checked above: a set without a result has a render"),
        };
        sets.push((input_file, result_file));
    }
    let fillers = request
        .fillers
        .iter()
        .map(|f| read(f))
        .collect::<Result<Vec<_>>>()?;
    let seed = match request.seed {
        Some(s) => s,
        None => {
            let mut b = [0u8; 8];
            getrandom::fill(&mut b).map_err(|e| Error::Io {
                file: "the seed".into(),
                cause: format!("no random numbers from the operating system: {e}"),
            })?;
            u64::from_le_bytes(b)
        }
    };
    let plan = make::Plan {
        sets,
        fillers,
        queries: request.queries,
        seed,
        title: request.title.clone(),
    };
    make::write(dir, &plan, request.replace, rendered)
}

/// Serve the study in `dir` (`docs/study.md`, "Serving"): its pages on `config.http` until
/// the process ends, the answers in `dir`'s database. `on_start` is told the bound address
/// and the admin token. Fails when the study, its images or its database cannot be read,
/// or the port cannot be bound.
pub fn serve_study(
    dir: &Path,
    config: &study::serve::Config,
    on_start: impl FnOnce(study::serve::Listening),
) -> Result<()> {
    use study::serve::{self, StartError};
    let started = serve::open(dir, config).and_then(|served| serve::run(served, config, on_start));
    started.map_err(|e| match e {
        StartError::Study { file, source } => Error::Study { file, source },
        StartError::Io { file, source } => Error::io(file, &source),
        StartError::Random(cause) => Error::Io {
            file: "the admin token".into(),
            cause,
        },
        StartError::Host(e) => Error::InvalidOption(format!("allowed-host: {e}")),
    })
}

/// The answers of the study in `dir` as CSV (`docs/study.md`, "Exporting"): the long format
/// `elum study stats` reads, or one row per participant; finished participants only unless
/// `include_partial`. Works while the study is being served.
pub fn export_study(
    dir: &Path,
    format: study::export::Format,
    include_partial: bool,
) -> Result<Vec<u8>> {
    let study = study::make::read_study(dir)?;
    let path = dir.join(study::store::FILE_NAME);
    let failed = |source| Error::Study {
        file: path.display().to_string(),
        source,
    };
    let store = study::store::Store::open_existing(&path, &study).map_err(failed)?;
    let records = store.records(include_partial).map_err(failed)?;
    study::export::to_csv(&study, &records, format).map_err(failed)
}

/// The files Figure 4 is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    Svg,
    Png,
}

impl FigureFormat {
    /// `.svg` or `.png` (any case).
    pub fn from_path(path: &Path) -> Result<FigureFormat> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(FigureFormat::Svg),
            Some("png") => Ok(FigureFormat::Png),
            _ => Err(Error::Io {
                file: path.display().to_string(),
                cause: "unknown figure format: use a .svg or .png file name".into(),
            }),
        }
    }
}

/// E-Lumination's Figure 4 of `rows` as the bytes of an SVG or PNG file. The PNG needs
/// DejaVu Sans (Debian's `fonts-dejavu-core`).
pub fn write_figure(
    rows: &[study::Comparison],
    alpha: f64,
    format: FigureFormat,
) -> Result<Vec<u8>> {
    let figure = study::figure::layout(rows, alpha);
    match format {
        FigureFormat::Svg => Ok(study::figure::to_svg(&figure).into_bytes()),
        FigureFormat::Png => {
            let fonts = study::figure::Fonts::system().map_err(|cause| Error::Io {
                file: "font".into(),
                cause,
            })?;
            encode_png(&study::figure::to_image(&figure, &fonts))
        }
    }
}

/// The contact sheet of a render as PNG bytes (`docs/render.md`, "The contact sheet"):
/// the reference, the render and the stencil preview side by side, annotated with the
/// analysis and the rig. Needs DejaVu Sans (Debian's `fonts-dejavu-core`).
pub fn contact_sheet(input: &crate::sheet::SheetInput) -> Result<Vec<u8>> {
    let fonts = study::figure::Fonts::system().map_err(|cause| Error::Io {
        file: "font".into(),
        cause,
    })?;
    let image = crate::sheet::draw(input, &fonts).map_err(|e| Error::Io {
        file: "sheet".into(),
        cause: e.to_string(),
    })?;
    encode_png(&image)
}

/// An image as JPEG bytes at `quality` (1-100).
pub fn encode_jpeg(image: &image::RgbImage, quality: u8) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100))
        .encode_image(image)
        .map_err(|e| Error::Io {
            file: "JPEG".into(),
            cause: e.to_string(),
        })?;
    Ok(bytes)
}

/// An image as PNG bytes (for stencil previews).
pub fn encode_png(image: &image::RgbImage) -> Result<Vec<u8>> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| Error::Io {
            file: "PNG".into(),
            cause: e.to_string(),
        })?;
    Ok(bytes.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rig_formats_follow_the_extension_in_any_case() {
        assert_eq!(
            RigFormat::from_path(Path::new("a/b.XML")).ok(),
            Some(RigFormat::Xml)
        );
        assert_eq!(
            RigFormat::from_path(Path::new("r.gltf")).ok(),
            Some(RigFormat::Gltf)
        );
        assert_eq!(
            RigFormat::from_path(Path::new("r.Glb")).ok(),
            Some(RigFormat::Glb)
        );
        assert!(RigFormat::from_path(Path::new("r.txt")).is_err());
        assert!(RigFormat::from_path(Path::new("rig")).is_err());
    }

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
        options.video.step_ms = Some(-1.0);
        let e = analyse(&Reference::File("does-not-exist.png".into()), &options).unwrap_err();
        assert!(e.is_usage(), "{e}");
        assert!(e.to_string().starts_with("step-ms"), "{e}");
        let scene = load_scene(None).unwrap();
        let lighting = Lighting::new(Vec::new());
        let mut lo = LightOptions::default();
        lo.placement.range = 0.0;
        let e = light_scene(&scene, &lighting, "x", &lo).unwrap_err();
        assert!(e.is_usage(), "{e}");
        assert!(e.to_string().starts_with("range: "), "{e}");
    }

    #[test]
    fn a_missing_reference_names_the_file_and_the_cause() {
        let e = analyse(
            &Reference::File("no/such/still.png".into()),
            &AnalyseOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.file(), Some("no/such/still.png"));
        assert!(!e.is_usage());
        assert!(e.to_string().starts_with("no/such/still.png: "), "{e}");
    }
}
