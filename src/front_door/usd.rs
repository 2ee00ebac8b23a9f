//! USD output of a rig (`docs/usd.md`): a stage of the user's glTF scene with the rig, or a
//! light layer over the user's own USD file.

use super::output::{write_rig, RigFormat};
use super::scene::LoadedScene;
use crate::error::{Error, Result};
use crate::rig::RigDocument;
use crate::usd::{self, Encoding, UsdFiles};
use std::path::{Path, PathBuf};

/// The USD files of `doc` on `scene`, to be written at `output` (its extension gives the
/// encoding; its stem names the texture folder beside a `.usda` or `.usdc`):
///
/// * a glTF, scene XML or bundled scene: a stage holding the scene (the user's meshes,
///   materials and textures, cameras and lights) and the rig under `/elumination_rig`;
///   with `lights_only`, the rig alone;
/// * a USD scene: a light layer whose one sublayer is the user's file (referred to by a
///   path relative to `output`'s folder, not copied), with the rig beside the user's prims,
///   `lights_only` or not; not as a `.usdz` (a package holds all it refers to).
pub fn write_rig_usd(
    doc: &RigDocument,
    scene: &LoadedScene,
    output: &Path,
    lights_only: bool,
) -> Result<UsdFiles> {
    let encoding = encoding_of(output)?;
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "rig".into());
    let failed = |source| Error::Usd {
        file: scene.name.clone(),
        source,
    };
    if let Some(user) = &scene.usd {
        if encoding == Encoding::Usdz {
            return Err(Error::invalid_option(
                "output",
                format!(
                    "{}: a light layer refers to the user's file outside it, which a .usdz package may not: write it as .usda or .usdc",
                    output.display()
                ),
            ));
        }
        let refer = relative_to(user, output);
        return usd::light_layer(
            &refer,
            scene.usd_default_prim.as_deref(),
            doc,
            &stem,
            encoding,
        )
        .map_err(failed);
    }
    let glb = if lights_only {
        Vec::new()
    } else {
        write_rig(doc, scene, RigFormat::Glb)?
    };
    usd::stage(&glb, doc, &stem, encoding, lights_only).map_err(failed)
}

/// Write `files` at `path`: the textures beside it first (their folders made), then the
/// layer, each atomically.
pub fn write_usd_files(path: &Path, files: &UsdFiles) -> Result<()> {
    let folder = path.parent().unwrap_or(Path::new(""));
    for (name, bytes) in &files.assets {
        let at = folder.join(name);
        if let Some(dir) = at.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display().to_string(), &e))?;
        }
        crate::common::files::write_atomically(&at, bytes)?;
    }
    Ok(crate::common::files::write_atomically(path, &files.layer)?)
}

/// The encoding a USD output's extension names.
pub(super) fn encoding_of(path: &Path) -> Result<Encoding> {
    crate::common::files::extension(path)
        .as_deref()
        .and_then(Encoding::from_extension)
        .ok_or_else(|| Error::Io {
            file: path.display().to_string(),
            cause: "not a USD file name: use .usda, .usdc or .usdz".into(),
        })
}

/// `user` as an asset path seen from `output`'s folder: `./NAME` when both are in one
/// folder, else the user's file's absolute path.
fn relative_to(user: &Path, output: &Path) -> String {
    let canon = |p: &Path| -> Option<PathBuf> {
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::canonicalize(dir).ok()
    };
    let name = user
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match (canon(user), canon(output)) {
        (Some(a), Some(b)) if a == b => format!("./{name}"),
        (Some(a), _) => a.join(&name).to_string_lossy().into_owned(),
        _ => user.to_string_lossy().into_owned(),
    }
}
