//! `elum rig`: light a 3-D scene from a light XML or a reference still/clip (SPICE).

use super::{output, warn, warning, Stop};
use elumination::spice;
use elumination::{AnalyseOptions, FisRole, LightOptions, Lighting, Reference, RigFormat};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Build a light rig for a 3-D scene (SPICE): the setup, colours and direction come from the
/// reference's light analysis, intensities and spot angles from the two fuzzy systems,
/// positions from the candidate-point search.
///
/// With no arguments, rigs the bundled room with a bust from the bundled default still and prints
/// the rig XML. See docs/placement.md.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "With no arguments, rigs the bundled room with a bust from the bundled default \
still (analysed on the fly) and prints the rig XML. Warnings go to stderr as `elum: warning: \
...`; an error is one line `elum: FILE: cause` and exit status 1 (2 for a bad flag value). \
Model and units: docs/placement.md.\n\nExamples:\n  elum rig\n  elum rig --scene set.glb --from reference.jpg -o lit.glb --report\n  elum rig --scene set.glb --from reference.jpg -o rig-lights.gltf --lights-only\n  elum rig --scene set.glb --from reference.jpg -o lit.usdz\n  elum rig --scene shot.usda --from reference.jpg -o lights.usda\n  elum analyze clip.mp4 -o track.xml && elum rig --scene set.xml --lighting track.xml -o rig.gltf"
)]
pub struct RigArgs {
    /// Scene to light: native scene XML (Unity convention) or glTF 2.0 (.gltf or .glb),
    /// detected by content, or a USD stage (.usda, .usdc, .usdz, by extension: its meshes
    /// for the bounds, cameras, lights and characters by the same naming rules). Default:
    /// the bundled room with a bust (a glTF set; the rig is written into it).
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

    /// Output file; the format follows the extension: .xml (rig XML), .gltf (glTF 2.0 JSON)
    /// or .glb (binary glTF). With a glTF --scene, the glTF output is the user's own file,
    /// kept whole, with the rig's lights added under the group node `elumination_rig`
    /// (self-contained: external buffers and images are embedded). With a scene XML or the
    /// bundled scene it is the set as boxes with the rig. Light intensities are physical
    /// (candela, lux); `asset.extras.elumination.exposure` says which exposure each viewer
    /// needs. USD: .usda (text), .usdc (crate) or .usdz (a package with the textures): from
    /// a glTF or XML scene, a stage with the scene (meshes, UsdPreviewSurface materials,
    /// cameras, its lights) and the rig in UsdLux under /elumination_rig, Y up, metres; the
    /// textures of a .usda or .usdc go to the folder NAME_textures beside it. From a USD
    /// scene, a light layer that sublayers the user's file (not copied) and adds the rig.
    /// Units: docs/usd.md. Default: rig XML on stdout. Never overwrites an input.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,

    /// With a .gltf or .glb output: write only the rig's lights and the scene's cameras, a
    /// small file to merge into another (the scene's meshes, materials and own lights are
    /// left out). With a USD output: only the rig's layer (/elumination_rig), for any
    /// scene.
    #[arg(long)]
    pub lights_only: bool,

    /// Number of ranked, distinct alternative rigs to write (1-100; stills only). Any two
    /// differ by at least one light moved by a grid step or more.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub alternatives: usize,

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

    /// Show no progress of a --from clip's analysis: no bar on a terminal, no `elum:
    /// progress:` lines otherwise (by default a line at every tenth of the frames, and at
    /// least every 10 s).
    #[arg(long)]
    pub no_progress: bool,

    /// Candidate grid spacing in metres (the paper's 0.5; at least 0.01). Coarsened, with a
    /// warning, when the room would exceed the point budget.
    #[arg(long, value_name = "S", default_value_t = spice::Options::default().grid_spacing,
          allow_negative_numbers = true)]
    pub grid_spacing: f64,

    /// Range of every added light in metres (the paper's 3; at least 0.01); intensity =
    /// needed x range.
    #[arg(
        long,
        value_name = "R",
        default_value_t = spice::Options::default().range,
        allow_negative_numbers = true
    )]
    pub range: f64,

    #[command(flatten)]
    pub tweaks: TweakArgs,

    #[command(flatten)]
    pub fit: FitArgs,
}

/// The fit to the reference (docs/placement.md, "The fit"), shared by `elum render`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct FitArgs {
    /// The paper's placement alone: no fit of the rig to the reference. By default the rig
    /// is refined until a preview render of the scene, read by the analyser, reads like the
    /// reference (direction, key/fill ratio, frame brightness, light colour); the residuals
    /// are in the rig XML's <Fit> and in --report.
    #[arg(long)]
    pub no_fit: bool,

    /// What the fit does with the scene's own lights: fit (default) scales them by one
    /// shared factor with the rig and lowers them when they outshine it on the character;
    /// keep leaves them; off turns them off. The factor is reported (<Fit sceneLights>),
    /// and the user's levels are kept in the glTF's extras.
    #[arg(long, value_enum, value_name = "MODE", default_value = "fit")]
    pub scene_lights: SceneLightsArg,

    /// Fit the lights' size to the reference's hardness (experimental, off by default: the
    /// hardness read on this renderer's pictures barely follows the size; see
    /// docs/placement.md, "The lights' size")
    #[arg(long)]
    pub fit_light_size: bool,
}

/// `--scene-lights`' values.
#[derive(clap::ValueEnum, Debug, Clone, Copy, Default)]
pub enum SceneLightsArg {
    #[default]
    Fit,
    Keep,
    Off,
}

impl FitArgs {
    /// The light options with the fit as these flags say.
    pub fn apply(&self, mut options: LightOptions) -> LightOptions {
        use elumination::fit::SceneLights;
        options.fit = (!self.no_fit).then(|| elumination::fit::FitOptions {
            scene_lights: match self.scene_lights {
                SceneLightsArg::Fit => SceneLights::Fit,
                SceneLightsArg::Keep => SceneLights::Keep,
                SceneLightsArg::Off => SceneLights::Off,
            },
            light_size: self.fit_light_size,
            ..elumination::fit::FitOptions::default()
        });
        options
    }
}

/// The studio's tweaks on the command line (docs/studio.md, "Tweaks"), carried by the
/// light options: the library applies them to the lighting before the placement, and to
/// the rig's colours after it.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct TweakArgs {
    /// Override the analysed setup.
    #[arg(long, value_enum, value_name = "SETUP")]
    pub setup: Option<SetupArg>,

    /// Key/fill ratio of a three-point setup (0.5-16; asks for three-point); the fill's
    /// illuminance is the key's divided by it.
    #[arg(long, value_name = "R")]
    pub key_fill_ratio: Option<f64>,

    /// Light direction θ in degrees, counter-clockwise from the image's right (a still's
    /// analysis); for a clip's track, a shift added to every analysis's θ.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub theta: Option<f64>,

    /// β in [-1, 1] (0 frontal, 1 from the side θ names); for a track, a shift in [-2, 2]
    /// added to every analysis's β (then clamped).
    #[arg(long, value_name = "B", allow_negative_numbers = true)]
    pub beta: Option<f64>,

    /// The key light's colour, sRGB `#rrggbb` (both keys of a cross-key setup).
    #[arg(long, value_name = "#RRGGBB", value_parser = colour)]
    pub key_colour: Option<[u8; 3]>,

    /// The fill light's colour, sRGB `#rrggbb`.
    #[arg(long, value_name = "#RRGGBB", value_parser = colour)]
    pub fill_colour: Option<[u8; 3]>,

    /// The back light's colour, sRGB `#rrggbb`.
    #[arg(long, value_name = "#RRGGBB", value_parser = colour)]
    pub back_colour: Option<[u8; 3]>,

    /// The rig's lights as disks DEG degrees wide seen from their targets, 0-41 (0: points,
    /// hard shadows, as placed; 20: a 0.7 m softbox 2 m away). Written as each light's
    /// `size` in metres (rig XML) and `extras.areaSize` (glTF: Blender's add-on makes disk
    /// area lights of it); `elum render` traces soft shadows to it
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub light_size: Option<f64>,
}

/// `--setup`'s values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum SetupArg {
    ThreePoint,
    CrossKeys,
}

fn colour(text: &str) -> Result<[u8; 3], String> {
    elumination::tweak::parse_colour(text)
        .ok_or_else(|| format!("'{text}' is not a colour of the form #rrggbb"))
}

impl TweakArgs {
    pub fn tweaks(&self) -> elumination::Tweaks {
        use elumination::tweak::SetupChoice;
        elumination::Tweaks {
            setup: self.setup.map(|s| match s {
                SetupArg::ThreePoint => SetupChoice::ThreePoint,
                SetupArg::CrossKeys => SetupChoice::CrossKeys,
            }),
            key_fill_ratio: self.key_fill_ratio,
            theta: self.theta,
            beta: self.beta,
            key_colour: self.key_colour,
            fill_colour: self.fill_colour,
            back_colour: self.back_colour,
            light_size: self.light_size,
        }
    }
}

pub fn run(args: RigArgs) -> ExitCode {
    super::finish(execute(&args))
}

fn execute(args: &RigArgs) -> Result<ExitCode, Stop> {
    // Check the output before doing any work.
    let inputs: Vec<&Path> = [
        &args.scene,
        &args.lighting,
        &args.from,
        &args.fis_bounce,
        &args.fis_decision,
    ]
    .into_iter()
    .flatten()
    .map(PathBuf::as_path)
    .collect();
    output::refuse_inputs(args.output.as_deref(), &inputs)?;
    let format = match &args.output {
        Some(out) => RigFormat::from_path(out).map_err(|e| Stop::Usage(e.to_string()))?,
        None => RigFormat::Xml,
    };
    if args.lights_only && format == RigFormat::Xml {
        return Err(Stop::Usage(
            "--lights-only: needs a .gltf, .glb, .usda, .usdc or .usdz output (-o)".into(),
        ));
    }
    let mut options = LightOptions::default();
    options.placement.grid_spacing = args.grid_spacing;
    options.placement.range = args.range;
    options.placement.alternatives = args.alternatives;

    // A rig `elum rig` wrote into the file before is replaced, not joined.
    let (scene, remark) =
        elumination::without_rig(elumination::load_scene(args.scene.as_deref())?)?;
    if let Some(r) = remark {
        warn(None, None, &r);
    }
    let (lighting, source) = lighting_of(
        args.lighting.as_deref(),
        args.from.as_deref(),
        !args.no_progress,
    )?;
    if let Some(path) = &args.fis_bounce {
        options.bounce = Some(elumination::load_fis(path, FisRole::Bounce)?);
    }
    if let Some(path) = &args.fis_decision {
        options.decision = Some(elumination::load_fis(path, FisRole::Decision)?);
    }
    options.tweaks = args.tweaks.tweaks();
    let options = args.fit.apply(options);
    let lit = elumination::light_scene(&scene, &lighting, &source, &options)?;
    if let (true, Some(out)) = (format.is_usd(), args.output.as_deref()) {
        let files = elumination::write_rig_usd(&lit.document, &scene, out, args.lights_only)?;
        for w in &lit.warnings {
            warning(w);
        }
        if args.report {
            eprint!("{}", elumination::rig_report(&lit.document));
        }
        elumination::write_usd_files(out, &files)?;
        return Ok(ExitCode::SUCCESS);
    }
    let bytes = if args.lights_only {
        elumination::write_rig_lights(&lit.document, &scene, format)?
    } else {
        elumination::write_rig(&lit.document, &scene, format)?
    };
    // The placement's remarks once the rig could be written: a file that cannot be
    // written is one error line, not remarks about a rig that never was.
    for w in &lit.warnings {
        warning(w);
    }
    if args.report {
        eprint!("{}", elumination::rig_report(&lit.document));
    }
    output::write(args.output.as_deref(), &bytes)?;
    Ok(ExitCode::SUCCESS)
}

/// The lighting to rig from, and the name of where it came from: a light document, or a
/// reference analysed on the fly (the bundled still by default). Shared by `elum render`.
/// The lighting of `--lighting`, else of `--from` (or the bundled still) analysed, a clip's
/// progress `shown` on stderr.
pub(super) fn lighting_of(
    lighting: Option<&Path>,
    from: Option<&Path>,
    shown: bool,
) -> Result<(Lighting, String), Stop> {
    if let Some(path) = lighting {
        return Ok((
            elumination::read_lighting(path)?,
            path.display().to_string(),
        ));
    }
    let reference = match from {
        Some(path) => Reference::File(path.to_path_buf()),
        None => Reference::Default,
    };
    let progress = super::progress::Analysis::new(shown);
    let analysed =
        elumination::analyse_with_progress(&reference, &AnalyseOptions::default(), &|p| {
            progress.show(p)
        });
    progress.finish();
    let analysed = analysed?;
    for w in &analysed.lighting.warnings {
        warning(w);
    }
    Ok((analysed.lighting, reference.name()))
}
