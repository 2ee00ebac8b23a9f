//! `elum render`: render a scene lit by a rig with the CPU renderer (docs/render.md): a picture
//! through the front door's `render_request`, or a movie of a track.

use super::progress::Progress;
use super::{output, rig::lighting_of, warn, warning, Stop};
use elumination::movie::MovieOptions;
use elumination::render::{RenderOptions, MAX_SAMPLES};
use elumination::{
    AnalyseOptions, LightOptions, Lighting, PictureFormat, Reference, ReferenceKind, RenderRequest,
    RigDocument, RigSource, SheetRequest,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Render a 3-D scene lit by a rig: a rig XML (--rig), a rig made on the fly from a light
/// document (--lighting) or a reference still or clip (--from), or the scene's own lights.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "What lights the scene: --rig, else a rig made from --lighting or --from, \
else the lights of a glTF --scene that has some (such as the output of `elum rig`), else a \
rig made from the bundled default still. A clip's track renders its first key. With no \
scene, the bundled room with a bust.\n\nPNG: the render exposed by --exposure (EV 0 = Blender's \
exposure 0 for the same glTF) and tone-mapped (ACES fit), sRGB. EXR: the linear \
framebuffer in cd/m² (32-bit float RGB), neither exposed nor tone-mapped. Errors are one \
line, `elum: FILE: cause`; status 1 (2 for a bad flag value). docs/render.md.\n\nMovies \
show their progress on stderr: a bar on a terminal; otherwise a line such as `elum: \
progress: rendering: 27/270 frames (10 %), 7.7 s so far, about 69 s left` at every tenth \
of the frames and at least every 10 s (--no-progress: none).\n\nExamples:\n  \
elum render -o render.png\n  elum render --scene set.glb --from photo.jpg -o render.png\n  \
elum rig --scene set.glb -o lit.glb && elum render --scene lit.glb -o lit.exr\n  \
elum render --rig rig.xml --size 1920x1080 --samples 16 -o final.png"
)]
pub struct RenderArgs {
    /// Scene to render: scene XML (as boxes) or glTF 2.0 (.gltf or .glb, its own meshes,
    /// materials and lights). Default: the bundled room with a bust, or the scene a --rig names.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,

    /// A rig XML written by `elum rig -o rig.xml`: its best alternative, or a track's first
    /// key, lights the scene.
    #[arg(long, value_name = "RIG_XML", conflicts_with_all = ["lighting", "from"])]
    pub rig: Option<PathBuf>,

    /// Light XML (or JSON) to rig the scene from first (as `elum rig --lighting`).
    #[arg(long, value_name = "FILE", conflicts_with = "from")]
    pub lighting: Option<PathBuf>,

    /// Reference still or clip to analyse and rig the scene from first (as `elum rig
    /// --from`).
    #[arg(long, value_name = "IMAGE_OR_VIDEO")]
    pub from: Option<PathBuf>,

    /// Camera to render, by name. Default: the scene's active camera, else a framing of the
    /// scene.
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,

    /// Picture size in pixels, WIDTHxHEIGHT (at most 64 Mpixel, checked before anything
    /// is allocated).
    #[arg(long, value_name = "WxH", default_value = "960x540", value_parser = parse_size)]
    pub size: (u32, u32),

    /// Camera rays per pixel, 1-4096 (a jittered grid; with adaptive antialiasing only
    /// where a pixel's neighbourhood shows an edge). Default: 4 for pictures, 1 for movies.
    #[arg(long, value_name = "N")]
    pub samples: Option<u32>,

    /// Exposure of the PNG in EV stops (0 = Blender's exposure 0 for the same glTF; +1
    /// doubles the brightness). Ignored for EXR.
    #[arg(
        long,
        value_name = "EV",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub exposure: f32,

    /// Turn the shadows off.
    #[arg(long, conflicts_with = "soft_shadows")]
    pub no_shadows: bool,

    /// Soft shadows: each point and spot light casts shadows as a sphere of radius R
    /// metres (16 shadow rays per light and hit). Default: hard shadows.
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub soft_shadows: Option<f32>,

    /// Diffuse bounces of indirect light (0-8; default 0, direct light only): the bounce
    /// light SPICE's bounce FIS estimates. Slower: 16 indirect rays per camera ray's hit.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub bounces: u32,

    /// Also draw a contact sheet (PNG): the reference, the render and the stencil preview
    /// side by side, annotated with θ, β, the entropy, the setup, the hues and the key/fill
    /// ratio. Pictures only.
    #[arg(long, value_name = "SHEET_PNG")]
    pub sheet: Option<PathBuf>,

    /// Movies: frames per second (default: the reference clip's rate, else the track's key
    /// rate).
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,

    /// Movies: put the reference clip (left) next to the render (right), frame-synchronised;
    /// the movie is twice as wide as --size.
    #[arg(long)]
    pub beside: bool,

    /// Show no progress (of a movie's frames, of a --from clip's analysis): no bar on a
    /// terminal, no `elum: progress:` lines otherwise (by default a line at every tenth of
    /// the frames, and at least every 10 s).
    #[arg(long)]
    pub no_progress: bool,

    /// Output picture: .png (sRGB, exposed, tone-mapped) or .exr (linear cd/m²), or a movie
    /// of a light track: .mp4, .mkv or .mov (H.264, else MPEG-4 Part 2; yuv420p, so an even
    /// --size). Never overwrites an input.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,

    /// Tweaks of the rig placed from --from or --lighting (as `elum rig` takes them).
    #[command(flatten)]
    pub tweaks: super::rig::TweakArgs,

    /// The fit of the placed rig to the reference (as `elum rig` takes it).
    #[command(flatten)]
    pub fit: super::rig::FitArgs,
}

/// Whether the output names a movie (by its extension).
fn is_movie(path: &Path) -> bool {
    elumination::files::extension(path).is_some_and(|e| matches!(e.as_str(), "mp4" | "mkv" | "mov"))
}

pub(super) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("\"{text}\" is not WIDTHxHEIGHT (for example 960x540)"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("\"{text}\" is not WIDTHxHEIGHT in whole pixels"))
    };
    Ok((parse(w)?, parse(h)?))
}

pub fn run(args: RenderArgs) -> ExitCode {
    super::finish(execute(&args))
}

fn execute(args: &RenderArgs) -> Result<ExitCode, Stop> {
    let inputs: Vec<&Path> = [&args.scene, &args.rig, &args.lighting, &args.from]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    output::refuse_inputs(Some(&args.output), &inputs)?;
    if let Some(sheet) = &args.sheet {
        output::refuse_inputs(Some(sheet), &inputs)?;
    }
    let movie = is_movie(&args.output);
    let format = if movie {
        None
    } else {
        Some(PictureFormat::from_path(&args.output).map_err(|e| Stop::Usage(e.to_string()))?)
    };
    if movie && args.sheet.is_some() {
        return Err(Stop::Usage(
            "--sheet: the contact sheet is drawn for pictures (.png, .exr), not movies".into(),
        ));
    }
    if !movie && (args.beside || args.fps.is_some()) {
        return Err(Stop::Usage(
            "--beside and --fps are for movies (-o OUT.mp4, .mkv or .mov)".into(),
        ));
    }
    if movie && (args.size.0 % 2 == 1 || args.size.1 % 2 == 1) {
        return Err(Stop::Usage(format!(
            "--size: a movie (yuv420p) needs an even width and height, not {}x{}",
            args.size.0, args.size.1
        )));
    }
    let samples = args.samples.unwrap_or(if movie {
        MovieOptions::default().render.samples
    } else {
        RenderOptions::default().samples
    });
    if samples > MAX_SAMPLES {
        return Err(Stop::Usage(format!(
            "--samples: {samples} is more than {MAX_SAMPLES}"
        )));
    }
    let options = RenderOptions {
        width: args.size.0,
        height: args.size.1,
        samples,
        shadows: !args.no_shadows,
        soft_shadow_radius: args.soft_shadows.unwrap_or(0.0),
        bounces: args.bounces,
        camera: args.camera.clone(),
        ..RenderOptions::default()
    };
    // Refuse an absurd size (or radius, or bounce count) before reading anything.
    if let Err(e) = options.check() {
        let flag = match e {
            elumination::render::RenderError::Bounces { .. } => "--bounces",
            elumination::render::RenderError::NonFinite { .. } => "--soft-shadows",
            _ => "--size",
        };
        return Err(Stop::Usage(format!("{flag}: {e}")));
    }

    let rig_doc: Option<RigDocument> = match &args.rig {
        Some(path) => Some(elumination::read_rig(path)?),
        None => None,
    };
    let scene_path = args.scene.clone().or_else(|| {
        rig_doc
            .as_ref()
            .map(|d| PathBuf::from(&d.scene))
            .filter(|p| !p.as_os_str().to_string_lossy().starts_with("builtin:"))
    });
    let scene = elumination::load_scene(scene_path.as_deref())?;
    // A glTF that holds lights (the output of `elum rig`, a lit set) renders with them.
    let own_lights = scene.gltf.is_some() && !scene.scene.lights.is_empty();
    // What the sheet shows of the reference (a still's picture and stencil preview).
    let mut reference = SheetReference::default();
    let renders_own_lights =
        rig_doc.is_none() && args.lighting.is_none() && args.from.is_none() && own_lights;
    if args.tweaks.tweaks() != elumination::Tweaks::default()
        && (rig_doc.is_some() || renders_own_lights)
    {
        return Err(Stop::Usage(
            "--setup, --key-fill-ratio, --theta, --beta, the colours and --light-size tweak a rig placed \
             from --from or --lighting; this render places none (it uses the rig or the \
             scene's own lights)"
                .into(),
        ));
    }
    // A new rig replaces one `elum rig` wrote into the file (rather than joining it).
    let scene = if renders_own_lights {
        scene
    } else {
        let (scene, remark) = elumination::without_rig(scene)?;
        if let Some(r) = remark {
            warn(None, None, &r);
        }
        scene
    };
    // The lighting a rig is placed from, when the render places one.
    let placed = match rig_doc {
        Some(_) => None,
        None if renders_own_lights => None,
        None if args.sheet.is_some() && args.lighting.is_none() => {
            Some(reference_for_sheet(args.from.as_deref(), &mut reference)?)
        }
        None => Some(lighting_of(
            args.lighting.as_deref(),
            args.from.as_deref(),
            !args.no_progress,
        )?),
    };
    let light_options = LightOptions {
        tweaks: args.tweaks.tweaks(),
        ..args.fit.apply(LightOptions::default())
    };
    let rig = match (&rig_doc, &placed) {
        (Some(doc), _) => RigSource::Document(doc),
        (None, Some((lighting, source))) => RigSource::Placed {
            lighting,
            source,
            options: &light_options,
        },
        (None, None) => RigSource::SceneLights,
    };
    let Some(format) = format else {
        let rig_doc = match rig {
            RigSource::Document(doc) => Some(doc.clone()),
            RigSource::Placed {
                lighting,
                source,
                options,
            } => {
                let lit = elumination::light_scene(&scene, lighting, source, options)?;
                for w in &lit.warnings {
                    warning(w);
                }
                Some(lit.document)
            }
            RigSource::SceneLights => None,
        };
        let lighting = placed.as_ref().map(|(l, _)| l);
        return render_movie(args, &scene, rig_doc, lighting, options);
    };
    let note = match (&reference.picture, &args.rig, &args.lighting, &args.from) {
        (Some(_), ..) => None,
        (None, Some(rig), ..) => Some(format!(
            "no reference image: rendered from the rig {} (the sheet shows the render and \
             the rig)",
            rig.display()
        )),
        (None, None, Some(light), _) => Some(format!(
            "no reference image: rigged from the light document {}",
            light.display()
        )),
        (None, None, None, Some(from)) => Some(format!(
            "no reference image: {} is a clip; the render shows its track's first key",
            from.display()
        )),
        (None, None, None, None) => {
            Some("no reference image: rendered with the scene's own lights".to_string())
        }
    };
    let source = reference.name.clone().unwrap_or_else(|| "-".into());
    let title = format!("{source}  →  {}", scene.name);
    let request = RenderRequest {
        rig,
        render: options,
        camera: None,
        format,
        exposure_ev: args.exposure,
        sheet: args.sheet.as_ref().map(|_| SheetRequest {
            reference: reference.picture.as_ref(),
            stencil: reference.stencil.as_ref(),
            analysis: None,
            note: note.as_deref(),
            title: &title,
        }),
    };
    let rendered = elumination::render_request(&scene, &request)?;
    for w in &rendered.warnings {
        warning(w);
    }
    output::write(Some(&args.output), &rendered.picture)?;
    if let (Some(path), Some(bytes)) = (&args.sheet, &rendered.sheet) {
        output::write(Some(path), bytes)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The reference as the contact sheet shows it.
#[derive(Default)]
struct SheetReference {
    name: Option<String>,
    picture: Option<image::RgbImage>,
    stencil: Option<image::RgbImage>,
}

/// The lighting of `--from` (or the bundled still), analysed with the stencil preview that
/// the sheet shows; a clip has none.
fn reference_for_sheet(
    from: Option<&Path>,
    sheet: &mut SheetReference,
) -> Result<(Lighting, String), Stop> {
    let reference = match from {
        Some(path) => Reference::File(path.to_path_buf()),
        None => Reference::Default,
    };
    let options = AnalyseOptions {
        stencil_preview: true,
        ..AnalyseOptions::default()
    };
    let analysed = elumination::analyse(&reference, &options)?;
    for w in &analysed.lighting.warnings {
        warning(w);
    }
    sheet.name = Some(reference.name());
    sheet.picture = analysed.picture;
    sheet.stencil = analysed.stencil_preview;
    Ok((analysed.lighting, reference.name()))
}

/// The clip a movie's track was read from: `--from`, else the rig's source, else the light
/// document's first analysis's source, when that file is there and is a clip.
fn reference_clip(
    args: &RenderArgs,
    rig: &RigDocument,
    lighting: Option<&Lighting>,
) -> Option<PathBuf> {
    let analysed = lighting
        .and_then(|l| l.analyses.first())
        .map(|a| PathBuf::from(&a.source));
    [
        args.from.clone(),
        Some(PathBuf::from(&rig.source)),
        analysed,
    ]
    .into_iter()
    .flatten()
    .find(|p| matches!(elumination::reference_kind(p), Ok(ReferenceKind::Clip)))
}

fn render_movie(
    args: &RenderArgs,
    scene: &elumination::LoadedScene,
    rig: Option<RigDocument>,
    lighting: Option<&Lighting>,
    options: RenderOptions,
) -> Result<ExitCode, Stop> {
    let Some(rig) = rig else {
        return Err(Stop::Usage(
            "a movie renders a light track: give --from CLIP, --lighting TRACK.xml or --rig \
             TRACK.xml"
                .into(),
        ));
    };
    let reference = reference_clip(args, &rig, lighting);
    let movie = MovieOptions {
        render: options,
        exposure_ev: args.exposure,
        fps: args.fps,
        beside: args.beside,
    };
    // Made at the first frame, when the number of frames is known.
    let mut shown: Option<Progress> = None;
    let mut on_frame = |done: u64, total: u64| {
        shown
            .get_or_insert_with(|| Progress::new(total, "rendering", "frames", !args.no_progress))
            .set(done);
    };
    let result = elumination::render_movie(
        scene,
        &rig,
        reference.as_deref(),
        &args.output,
        &movie,
        &mut on_frame,
    );
    if let Some(p) = &shown {
        p.finish();
    }
    result?;
    Ok(ExitCode::SUCCESS)
}
