//! The user's scene as the door holds it: loaded (scene XML, glTF, GLB or the bundled set),
//! without a rig an earlier run wrote into it, and as the renderer's scene with a rig.

use crate::error::{Error, Result};
#[cfg(feature = "render")]
use crate::render;
use crate::rig::{self, RigContent, RigDocument};
use crate::scene::{self, Scene};
use std::path::Path;

/// A scene with the name it is reported under.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The file path as given, or [`scene::DEFAULT_SCENE_NAME`].
    pub name: String,
    /// The scene, checked and in the internal frame.
    pub scene: Scene,
    /// The user's glTF document, when the scene is one: [`write_rig`](crate::write_rig)
    /// writes the rig into it rather than into a set of boxes.
    pub gltf: Option<scene::gltf::GltfFile>,
    /// The user's USD file, when the scene is a USD stage: the rig is written as a light
    /// layer over it (`docs/usd.md`).
    pub usd: Option<std::path::PathBuf>,
    /// That stage's default prim, when it names one.
    pub usd_default_prim: Option<String>,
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
            usd: None,
            usd_default_prim: None,
        });
    };
    let name = path.display().to_string();
    let failed = |source| Error::Scene {
        file: name.clone(),
        source,
    };
    #[cfg(feature = "usd")]
    if crate::usd::read::is_usd(path) {
        let read = crate::usd::read::scene(path).map_err(|source| Error::Usd {
            file: name.clone(),
            source,
        })?;
        read.scene.validate().map_err(failed)?;
        return Ok(LoadedScene {
            name,
            scene: read.scene,
            gltf: None,
            usd: Some(path.to_path_buf()),
            usd_default_prim: read.default_prim,
        });
    }
    let (scene, gltf) = match scene::read(path) {
        Err(scene::SceneError::Io(e)) => return Err(Error::io(name, &e)),
        other => other.map_err(failed)?,
    };
    scene.validate().map_err(failed)?;
    Ok(LoadedScene {
        name,
        scene,
        gltf,
        usd: None,
        usd_default_prim: None,
    })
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
                    usd: None,
                    usd_default_prim: None,
                },
                Some(remark),
            ))
        }
    }
}

/// A set of boxes (scene XML or bundled) with its own lights at the fit's shared factor
/// (the user's glTF keeps its levels in extras instead: `rig::merge`).
pub(super) fn scaled_lights(scene: &Scene, doc: &RigDocument) -> Scene {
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

#[cfg(feature = "render")]
/// The render scene of `scene` lit by `rig` (as [`render_scene`] renders it).
pub(super) fn prepare_render_scene(
    scene: &LoadedScene,
    rig: Option<&RigDocument>,
) -> Result<render::RenderScene> {
    let failed = |source| Error::Render {
        file: scene.name.clone(),
        source,
    };
    match (&scene.gltf, rig) {
        (Some(file), Some(doc)) => {
            // The merged document, its binary chunk the user's own where the rig did not
            // grow it: read in parts, without writing the `.glb`.
            let (json, bin) = rig::merge::merge_parts(file, doc, rig::gltf::Container::Glb)
                .map_err(|e| Error::Rig {
                    file: scene.name.clone(),
                    source: e,
                })?;
            render::RenderScene::from_gltf_parts(&json, bin, None)
        }
        // The user's file where it is: no copy of its binary chunk.
        (Some(file), None) => render::RenderScene::from_gltf_parts(
            &file.json,
            file.bin.as_deref().map(std::borrow::Cow::Borrowed),
            file.base.as_deref(),
        ),
        (None, Some(doc)) => render::RenderScene::from_rig(&scaled_lights(&scene.scene, doc), doc),
        (None, None) => render::RenderScene::from_scene(&scene.scene),
    }
    .map_err(failed)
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
