//! A reference image to a rig glTF, through the library's front door alone.
//!
//! ```sh
//! cargo run --example reference_to_gltf -- photo.jpg set.gltf rig.gltf
//! cargo run --example reference_to_gltf            # bundled still and Cornell box
//! ```
//!
//! Arguments (all optional): the reference (a still or a clip), the scene (scene XML, glTF
//! or GLB), the output (`.gltf`, `.glb` or `.xml`; default `target/example-rig.gltf`).

use elumination::{AnalyseOptions, LightOptions, Reference, RigFormat};
use std::path::PathBuf;
use std::process::ExitCode;

fn run() -> Result<PathBuf, elumination::Error> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let reference = args.next().map_or(Reference::Default, Reference::File);
    let scene_path = args.next();
    let output = args
        .next()
        .unwrap_or_else(|| PathBuf::from("target/example-rig.gltf"));

    // 1. Read the reference's light: theta, beta, entropy, colours, the setup.
    let analysed = elumination::analyse(&reference, &AnalyseOptions::default())?;
    let first = &analysed.lighting.analyses[0];
    println!(
        "{}: theta {:.1} deg, beta {:.2}, entropy {:.2}, {:?}",
        reference.name(),
        first.direction.theta,
        first.direction.beta,
        first.entropy,
        first.setup
    );

    // 2. Light the scene from it (SPICE's two fuzzy systems and the candidate search).
    let scene = elumination::load_scene(scene_path.as_deref())?;
    let lit = elumination::light_scene(
        &scene,
        &analysed.lighting,
        &reference.name(),
        &LightOptions::default(),
    )?;
    for warning in &lit.warnings {
        eprintln!("warning: {warning}");
    }

    // 3. Write the rig in the format the file name asks for, atomically.
    let format = RigFormat::from_path(&output)?;
    let bytes = elumination::write_rig(&lit.document, &scene, format)?;
    elumination::files::write_atomically(&output, &bytes)?;
    Ok(output)
}

fn main() -> ExitCode {
    match run() {
        Ok(path) => {
            println!("wrote {}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("reference_to_gltf: {e}");
            ExitCode::FAILURE
        }
    }
}
