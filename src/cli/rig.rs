//! `elum rig`: light a 3-D scene from a light XML or a reference still/clip (SPICE).

use elumination::analysis;
use elumination::fuzzy::{self, System};
use elumination::protocol::{self, Lighting};
use elumination::rig::{self, RigContent, RigDocument};
use elumination::scene::{self, Scene};
use elumination::spice::{self, Options, Systems};
use elumination::video;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Build a light rig for a 3-D scene (SPICE): the setup, colours and direction come from the
/// reference's light analysis, intensities and spot angles from the two fuzzy systems,
/// positions from the candidate-point search.
///
/// With no arguments, rigs the bundled Cornell box from the bundled default still and prints
/// the rig XML. See docs/placement.md.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "With no arguments, rigs the bundled Cornell box from the bundled default \
still (analysed on the fly) and prints the rig XML. Warnings go to stderr as `elum: warning: \
...`; an error is one line `elum: FILE: cause` and exit code 1. Model and units: \
docs/placement.md.\n\nExamples:\n  elum rig\n  elum rig --scene set.gltf --from reference.jpg -o rig.glb --report\n  elum analyze clip.mp4 -o track.xml && elum rig --scene set.xml --lighting track.xml -o rig.gltf"
)]
pub struct RigArgs {
    /// Scene to light: native scene XML (Unity convention) or glTF 2.0 (.gltf or .glb),
    /// detected by content. Default: the bundled Cornell box.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,

    /// Light XML (or JSON) written by `elum analyze`: one still analysis, or a clip's timed
    /// track (which gives an animated rig).
    #[arg(long, value_name = "FILE", conflicts_with = "from")]
    pub lighting: Option<PathBuf>,

    /// Reference still image or video clip to analyse first (instead of --lighting); told
    /// apart by content. A clip gives an animated rig, one key per analysed frame.
    /// Default: the bundled default still.
    #[arg(long, value_name = "IMAGE_OR_VIDEO")]
    pub from: Option<PathBuf>,

    /// Output file; the format follows the extension: .xml (rig XML), .gltf (glTF 2.0 JSON,
    /// buffers embedded) or .glb (binary glTF). Default: rig XML on stdout. Never overwrites
    /// an input.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// Number of ranked, distinct alternative rigs to write (1-100; stills only). Any two
    /// differ by at least one light moved by a grid step or more.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=100))]
    pub alternatives: u32,

    /// Replace the bounce FIS (FIS 1) with this FCL file: inputs colour, gloss, smoothness;
    /// output bounce percentage.
    #[arg(long, value_name = "FCL")]
    pub fis_bounce: Option<PathBuf>,

    /// Replace the decision FIS (FIS 2) with this FCL file: inputs situation, point of view,
    /// current intensity, camera distance, emotion; outputs needed intensity, spot angle.
    #[arg(long, value_name = "FCL")]
    pub fis_decision: Option<PathBuf>,

    /// Print the SPICE Table 16-style report (each added light's position, spot angle and
    /// intensity) on stderr.
    #[arg(long)]
    pub report: bool,

    /// Candidate grid spacing in metres (the paper's 0.5). Coarsened, with a warning, when the
    /// room would exceed the point budget.
    #[arg(long, value_name = "S", default_value_t = spice::candidates::DEFAULT_SPACING,
          allow_negative_numbers = true)]
    pub grid_spacing: f64,

    /// Range of every added light in metres (the paper's 3); intensity = needed x range.
    #[arg(
        long,
        value_name = "R",
        default_value_t = 3.0,
        allow_negative_numbers = true
    )]
    pub range: f64,
}

/// A failure: the file it concerns (if any) and the cause.
struct Failure {
    file: Option<String>,
    cause: String,
}

impl Failure {
    fn at(file: impl Into<String>, cause: impl std::fmt::Display) -> Self {
        Failure {
            file: Some(file.into()),
            cause: cause.to_string(),
        }
    }
    fn plain(cause: impl std::fmt::Display) -> Self {
        Failure {
            file: None,
            cause: cause.to_string(),
        }
    }
}

pub fn run(args: RigArgs) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            match f.file {
                Some(file) => eprintln!("elum: {file}: {}", f.cause),
                None => eprintln!("elum: {}", f.cause),
            }
            ExitCode::FAILURE
        }
    }
}

/// Output formats, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Xml,
    Gltf,
    Glb,
}

fn output_format(path: &Path) -> Result<Format, Failure> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("xml") => Ok(Format::Xml),
        Some("gltf") => Ok(Format::Gltf),
        Some("glb") => Ok(Format::Glb),
        _ => Err(Failure::at(
            path.display().to_string(),
            "unknown output format: use a .xml, .gltf or .glb file name",
        )),
    }
}

/// The same file, whether or not `b` exists yet.
fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    };
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

fn execute(args: &RigArgs) -> Result<(), Failure> {
    // Check the output before doing any work.
    let format = match &args.output {
        Some(out) => {
            let inputs = [
                &args.scene,
                &args.lighting,
                &args.from,
                &args.fis_bounce,
                &args.fis_decision,
            ];
            for input in inputs.into_iter().flatten() {
                if same_file(input, out) {
                    return Err(Failure::at(
                        out.display().to_string(),
                        "is also an input; refusing to overwrite it",
                    ));
                }
            }
            output_format(out)?
        }
        None => Format::Xml,
    };

    let options = Options {
        grid_spacing: args.grid_spacing,
        range: args.range,
        alternatives: args.alternatives as usize,
        ..Options::default()
    };
    options
        .check()
        .map_err(|e| Failure::plain(format!("--{e}")))?;

    let (scene, scene_name) = load_scene(args.scene.as_deref())?;
    let (lighting, source) = load_lighting(args)?;
    let custom_bounce = load_fis(args.fis_bounce.as_deref(), 3, 1, "bounce")?;
    let custom_decision = load_fis(args.fis_decision.as_deref(), 5, 2, "decision")?;
    let bounce: &System = custom_bounce
        .as_ref()
        .unwrap_or_else(|| spice::bounce::system());
    let decision: &System = custom_decision
        .as_ref()
        .unwrap_or_else(|| spice::decision::system());
    let systems = Systems { bounce, decision };

    let timed = lighting.analyses.iter().any(|a| a.timing.is_some());
    let (content, warnings) = if timed {
        let placed = spice::plan_track(&scene, &lighting, systems, options)
            .map_err(|e| Failure::at(source.clone(), e))?;
        (RigContent::Track(placed.track), placed.warnings)
    } else {
        let Some(first) = lighting.analyses.first() else {
            return Err(Failure::at(source, spice::SpiceError::NoAnalysis));
        };
        let mut placed = spice::plan(&scene, first, systems, options)
            .map_err(|e| Failure::at(scene_name.clone(), e))?;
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
    for w in &warnings {
        eprintln!("elum: warning: {w}");
    }
    let doc = RigDocument {
        scene: scene_name,
        source,
        content,
    };
    if args.report {
        eprint!("{}", rig::report::table16(&doc));
    }
    write_output(args.output.as_deref(), format, &scene, &doc)
}

fn load_scene(path: Option<&Path>) -> Result<(Scene, String), Failure> {
    let Some(path) = path else {
        return Ok((
            scene::default_scene(),
            scene::DEFAULT_SCENE_NAME.to_string(),
        ));
    };
    let name = path.display().to_string();
    let scene = scene::load(path).map_err(|e| Failure::at(name.clone(), e))?;
    scene.validate().map_err(|e| Failure::at(name.clone(), e))?;
    Ok((scene, name))
}

fn load_lighting(args: &RigArgs) -> Result<(Lighting, String), Failure> {
    if let Some(path) = &args.lighting {
        let name = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| Failure::at(name.clone(), io_cause(&e)))?;
        let doc = if text.trim_start().starts_with('{') {
            protocol::json::from_str(&text)
        } else {
            protocol::xml::from_str(&text)
        }
        .map_err(|e| Failure::at(name.clone(), e))?;
        if doc.analyses.is_empty() {
            return Err(Failure::at(name, spice::SpiceError::NoAnalysis));
        }
        return Ok((doc, name));
    }
    let params = analysis::Params::default();
    let limits = analysis::DecodeLimits::default();
    match &args.from {
        Some(path) => {
            let name = path.display().to_string();
            // Still or clip by content (magic bytes, then libavformat), never by name.
            match video::probe(path).map_err(|e| Failure::at(name.clone(), e))? {
                video::MediaKind::Video(_) => return analyse_clip(path, &name, &params),
                video::MediaKind::Still { .. } => {}
            }
            let decoded =
                analysis::decode_file(path, &limits).map_err(|e| Failure::at(name.clone(), e))?;
            let report = analysis::analyse(&decoded, &name, &params)
                .map_err(|e| Failure::at(name.clone(), e))?;
            for w in &report.warnings {
                eprintln!("elum: warning: {name}: {w}");
            }
            Ok((Lighting::new(vec![report.analysis]), name))
        }
        None => {
            let name = analysis::DEFAULT_STILL_NAME.to_string();
            let decoded = analysis::decode_bytes(analysis::DEFAULT_STILL, &limits)
                .map_err(|e| Failure::at(name.clone(), e))?;
            let report = analysis::analyse(&decoded, &name, &params)
                .map_err(|e| Failure::at(name.clone(), e))?;
            Ok((Lighting::new(vec![report.analysis]), name))
        }
    }
}

/// A clip's light track, with the video module's default sampling (as `elum analyze`).
fn analyse_clip(
    path: &Path,
    name: &str,
    params: &analysis::Params,
) -> Result<(Lighting, String), Failure> {
    let outcome = video::analyse_clip(path, &video::VideoOptions::default(), params, &mut |_| {})
        .map_err(|e| Failure::at(name, e))?;
    for w in &outcome.lighting.warnings {
        match w.time {
            Some(t) => eprintln!("elum: warning: {name}: at {t:.3} s: {}", w.message),
            None => eprintln!("elum: warning: {name}: {}", w.message),
        }
    }
    Ok((outcome.lighting, name.to_string()))
}

/// A user's FCL file with the right numbers of inputs and outputs (`None`: use the built-in
/// system).
fn load_fis(
    path: Option<&Path>,
    inputs: usize,
    outputs: usize,
    what: &str,
) -> Result<Option<System>, Failure> {
    let Some(path) = path else {
        return Ok(None);
    };
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| Failure::at(name.clone(), io_cause(&e)))?;
    let system = fuzzy::fcl::parse(&text).map_err(|e| Failure::at(name.clone(), e))?;
    let (i, o) = (system.input_names().len(), system.output_names().len());
    if i != inputs || o != outputs {
        return Err(Failure::at(
            name,
            format!(
                "a {what} FIS needs {inputs} inputs and {outputs} outputs; this one has {i} and {o}"
            ),
        ));
    }
    Ok(Some(system))
}

fn write_output(
    path: Option<&Path>,
    format: Format,
    scene: &Scene,
    doc: &RigDocument,
) -> Result<(), Failure> {
    let bytes: Vec<u8> = match format {
        Format::Xml => rig::xml::write(doc).into_bytes(),
        Format::Gltf => rig::gltf::write_gltf(scene, doc)
            .map_err(Failure::plain)?
            .into_bytes(),
        Format::Glb => rig::gltf::write_glb(scene, doc).map_err(Failure::plain)?,
    };
    match path {
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            out.write_all(&bytes)
                .and_then(|_| out.flush())
                .map_err(|e| Failure::at("stdout", io_cause(&e)))
        }
        Some(p) => std::fs::write(p, &bytes)
            .map_err(|e| Failure::at(p.display().to_string(), io_cause(&e))),
    }
}

/// The cause of an I/O error without Rust's "(os error N)" suffix.
fn io_cause(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        std::io::ErrorKind::IsADirectory => "is a directory".to_string(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(output_format(Path::new("a/b.XML")).ok(), Some(Format::Xml));
        assert_eq!(output_format(Path::new("r.gltf")).ok(), Some(Format::Gltf));
        assert_eq!(output_format(Path::new("r.glb")).ok(), Some(Format::Glb));
        assert!(output_format(Path::new("r.txt")).is_err());
        assert!(output_format(Path::new("rig")).is_err());
    }
}
