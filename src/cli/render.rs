//! `elum render`: render a scene lit by a rig (issue 12's renderer, docs/render.md).

use super::{output, rig::lighting_of, warn, Stop};
use elumination::render::{RenderOptions, MAX_SAMPLES};
use elumination::{LightOptions, PictureFormat, RigDocument};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Render a 3-D scene lit by a rig: a rig XML (--rig), a rig made on the fly from a light
/// document (--lighting) or a reference still or clip (--from), or the scene's own lights.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "What lights the scene: --rig, else a rig made from --lighting or --from, \
else the lights of a glTF --scene that has some (such as the output of `elum rig`), else a \
rig made from the bundled default still. A clip's track renders its first key. With no \
scene, the bundled Cornell box.\n\nPNG: the render exposed by --exposure (EV 0 = Blender's \
exposure 0 for the same glTF) and tone-mapped (ACES fit), sRGB. EXR: the linear \
framebuffer in cd/m² (32-bit float RGB), neither exposed nor tone-mapped. Errors are one \
line, `elum: FILE: cause`; status 1 (2 for a bad flag value). docs/render.md.\n\nExamples:\n  \
elum render -o render.png\n  elum render --scene set.glb --from photo.jpg -o render.png\n  \
elum rig --scene set.glb -o lit.glb && elum render --scene lit.glb -o lit.exr\n  \
elum render --rig rig.xml --size 1920x1080 --samples 16 -o final.png"
)]
pub struct RenderArgs {
    /// Scene to render: scene XML (as boxes) or glTF 2.0 (.gltf or .glb, its own meshes,
    /// materials and lights). Default: the bundled Cornell box, or the scene a --rig names.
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
    /// where a pixel's neighbourhood shows an edge).
    #[arg(long, value_name = "N", default_value_t = RenderOptions::default().samples)]
    pub samples: u32,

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
    /// light SPICE's bounce FIS estimates. Slower: 32 indirect rays per camera ray's hit.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub bounces: u32,

    /// Output picture: .png (sRGB, exposed, tone-mapped) or .exr (linear cd/m²). Never
    /// overwrites an input.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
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
    let format = PictureFormat::from_path(&args.output).map_err(|e| Stop::Usage(e.to_string()))?;
    if args.samples > MAX_SAMPLES {
        return Err(Stop::Usage(format!(
            "--samples: {} is more than {MAX_SAMPLES}",
            args.samples
        )));
    }
    let options = RenderOptions {
        width: args.size.0,
        height: args.size.1,
        samples: args.samples,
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
    let rig_doc = match rig_doc {
        Some(doc) => Some(doc),
        None if args.lighting.is_none() && args.from.is_none() && own_lights => None,
        None => {
            let (lighting, source) = lighting_of(args.lighting.as_deref(), args.from.as_deref())?;
            let lit =
                elumination::light_scene(&scene, &lighting, &source, &LightOptions::default())?;
            for w in &lit.warnings {
                warn(None, None, w);
            }
            Some(lit.document)
        }
    };
    let frame = elumination::render_scene(&scene, rig_doc.as_ref(), &options)?;
    let bytes = elumination::write_render(&frame, format, args.exposure)?;
    output::write(Some(&args.output), &bytes)?;
    Ok(ExitCode::SUCCESS)
}
