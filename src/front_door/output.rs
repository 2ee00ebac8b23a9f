//! What a rig becomes: rig XML, glTF and GLB files, renders and movies, pictures, the
//! contact sheet.

#[cfg(feature = "render")]
use super::place::{light_scene, LightOptions};
#[cfg(feature = "render")]
use super::scene::prepare_render_scene;
use super::scene::{scaled_lights, LoadedScene};
use crate::error::{Error, Result};
#[cfg(feature = "render")]
use crate::protocol::{Lighting, Warning};
#[cfg(feature = "render")]
use crate::render;
use crate::rig::{self, RigDocument};
#[cfg(all(feature = "render", feature = "video"))]
use crate::video::VideoError;
use std::path::Path;

/// The files a rig is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RigFormat {
    /// The rig XML (docs/rig.md).
    Xml,
    /// glTF 2.0 JSON with embedded buffers and KHR_lights_punctual.
    Gltf,
    /// Binary glTF.
    Glb,
    /// A USD stage (`docs/usd.md`): `.usda`, `.usdc` or `.usdz`. Its textures are written
    /// beside a `.usda` or `.usdc` ([`crate::write_rig_usd`]).
    #[cfg(feature = "usd")]
    Usd(crate::usd::Encoding),
}

impl RigFormat {
    /// The format a file name asks for: `.xml`, `.gltf`, `.glb`, or with the `usd` feature
    /// `.usda`, `.usdc` and `.usdz` (any case).
    pub fn from_path(path: &Path) -> Result<RigFormat> {
        match crate::common::files::extension(path).as_deref() {
            Some("xml") => Ok(RigFormat::Xml),
            Some("gltf") => Ok(RigFormat::Gltf),
            Some("glb") => Ok(RigFormat::Glb),
            #[cfg(feature = "usd")]
            Some(ext) if crate::usd::Encoding::from_extension(ext).is_some() => Ok(
                RigFormat::Usd(crate::usd::Encoding::from_extension(ext).expect("checked")),
            ),
            _ => Err(Error::Io {
                file: path.display().to_string(),
                cause: if cfg!(feature = "usd") {
                    "unknown output format: use a .xml, .gltf, .glb, .usda, .usdc or .usdz file name"
                } else {
                    "unknown output format: use a .xml, .gltf or .glb file name"
                }
                .into(),
            }),
        }
    }

    /// True for the USD encodings (written by [`crate::write_rig_usd`]).
    pub fn is_usd(self) -> bool {
        #[cfg(feature = "usd")]
        if let RigFormat::Usd(_) = self {
            return true;
        }
        false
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
        #[cfg(feature = "usd")]
        RigFormat::Usd(encoding) => return usd_bytes(doc, scene, encoding, false),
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
        #[cfg(feature = "usd")]
        RigFormat::Usd(encoding) => return usd_bytes(doc, scene, encoding, true),
    };
    rig::gltf::write(&scene.scene, doc, rig::gltf::Set::CamerasOnly, container).map_err(|source| {
        Error::Rig {
            file: scene.name.clone(),
            source,
        }
    })
}

/// A USD stage as one file's bytes ([`crate::write_rig_usd`] for a stage with textures,
/// which go beside a `.usda` or `.usdc`: those are refused here; a `.usdz` holds them).
#[cfg(feature = "usd")]
fn usd_bytes(
    doc: &RigDocument,
    scene: &LoadedScene,
    encoding: crate::usd::Encoding,
    lights_only: bool,
) -> Result<Vec<u8>> {
    let ext = match encoding {
        crate::usd::Encoding::Usda => "usda",
        crate::usd::Encoding::Usdc => "usdc",
        crate::usd::Encoding::Usdz => "usdz",
    };
    let files =
        super::usd::write_rig_usd(doc, scene, Path::new(&format!("rig.{ext}")), lights_only)?;
    if !files.assets.is_empty() {
        return Err(Error::Io {
            file: scene.name.clone(),
            cause: format!(
                "the USD stage has {} textures to write beside it: write it with write_rig_usd, or as .usdz",
                files.assets.len()
            ),
        });
    }
    Ok(files.layer)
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

#[cfg(feature = "render")]
/// The picture formats [`write_render`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PictureFormat {
    /// 8-bit sRGB PNG: exposed and tone-mapped (`docs/render.md`).
    Png,
    /// OpenEXR: the linear framebuffer in cd/m², not exposed, not tone-mapped.
    Exr,
}

#[cfg(feature = "render")]
impl PictureFormat {
    /// The format a path's extension names (`.png`, `.exr`, case-insensitive).
    pub fn from_path(path: &Path) -> Result<PictureFormat> {
        match crate::common::files::extension(path).as_deref() {
            Some("png") => Ok(PictureFormat::Png),
            Some("exr") => Ok(PictureFormat::Exr),
            _ => Err(Error::invalid_option(
                "output",
                format!(
                    "{}: the format follows the extension: .png or .exr (or a movie: .mp4, .mkv, .mov)",
                    path.display()
                ),
            )),
        }
    }
}

#[cfg(feature = "render")]
/// Render `scene` (the offline ray tracer of `docs/render.md`): lit by `rig` when given (in the
/// user's own glTF, beside its own lights, as `elum rig` writes it; the best alternative or
/// a track's first key), else by the scene's own lights.
pub fn render_scene(
    scene: &LoadedScene,
    rig: Option<&RigDocument>,
    options: &render::RenderOptions,
) -> Result<render::Frame> {
    render_scene_from(scene, rig, None, options)
}

#[cfg(feature = "render")]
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
        .map_err(|e| Error::invalid_option("size", e))?;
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
        e @ render::RenderError::UnknownCamera { .. } => Error::invalid_option("camera", e),
        e => failed(e),
    })
}

/// Where a render's lights come from ([`RenderRequest::rig`]).
#[cfg(feature = "render")]
#[derive(Debug, Clone, Copy)]
pub enum RigSource<'a> {
    /// A rig document: `elum rig`'s XML, the studio's moment (the best alternative, or a
    /// track's first key).
    Document(&'a RigDocument),
    /// A rig placed now from `lighting` by [`crate::light_scene`] with `options` (SPICE, the
    /// fit, the tweaks); `source` names where the lighting came from.
    Placed {
        /// The light document to place from.
        lighting: &'a Lighting,
        /// Where it came from (written into the rig document).
        source: &'a str,
        /// The placement's options.
        options: &'a LightOptions,
    },
    /// The scene's own lights, no rig.
    SceneLights,
}

/// What the contact sheet of a render shows besides the render and the rig
/// ([`RenderRequest::sheet`]).
#[cfg(feature = "figures")]
#[derive(Debug, Clone, Copy)]
pub struct SheetRequest<'a> {
    /// The reference still as the analyser decoded it, when the lighting came from one.
    pub reference: Option<&'a image::RgbImage>,
    /// Its stencil preview.
    pub stencil: Option<&'a image::RgbImage>,
    /// The analysis the sheet annotates (a placed rig's lighting gives its own when `None`).
    pub analysis: Option<&'a crate::protocol::Analysis>,
    /// A line under the title, e.g. why there is no reference image.
    pub note: Option<&'a str>,
    /// The title line (the reference's name and the scene's).
    pub title: &'a str,
}

/// One render of the user's scene, as `elum render` (a picture), the studio's snapshot and
/// `elum study make --render` ask for it: where the lights come from, the render's
/// options, the camera, the picture's format and exposure, and the contact sheet.
#[cfg(feature = "render")]
#[derive(Debug, Clone)]
pub struct RenderRequest<'a> {
    /// The rig, or the scene's own lights.
    pub rig: RigSource<'a>,
    /// Size, samples, shadows, bounces, the camera's name.
    pub render: render::RenderOptions,
    /// A camera in the scene's frame (metres, glTF's right-handed Y up) in place of the one
    /// `render` names or the scene's own ([`render_scene_from`]).
    pub camera: Option<&'a render::Camera>,
    /// PNG (exposed and tone-mapped) or EXR (linear).
    pub format: PictureFormat,
    /// The PNG's and the sheet's exposure in EV (0 = Blender's exposure 0 for the same glTF).
    pub exposure_ev: f32,
    /// Draw the contact sheet too (feature `figures`).
    #[cfg(feature = "figures")]
    pub sheet: Option<SheetRequest<'a>>,
}

#[cfg(feature = "render")]
impl<'a> RenderRequest<'a> {
    /// A PNG at exposure 0 of `rig` with `render`'s options, the scene's own camera, no sheet.
    pub fn png(rig: RigSource<'a>, render: render::RenderOptions) -> Self {
        RenderRequest {
            rig,
            render,
            camera: None,
            format: PictureFormat::Png,
            exposure_ev: 0.0,
            #[cfg(feature = "figures")]
            sheet: None,
        }
    }
}

/// What [`render_request`] made.
#[cfg(feature = "render")]
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The picture file's bytes, in the request's format.
    pub picture: Vec<u8>,
    /// The rig that lit it: the one given, or the one placed (`None`: the scene's lights).
    pub rig: Option<RigDocument>,
    /// The placement's remarks (for a placed rig), then the renderer's about the scene
    /// (unsupported glTF features, ...).
    pub warnings: Vec<Warning>,
    /// The contact sheet as PNG, when asked for.
    pub sheet: Option<Vec<u8>>,
}

/// Render `scene` as `request` asks: place the rig when it is to be placed, render, write
/// the picture and, when asked, draw the contact sheet. Option values are checked before
/// any work.
#[cfg(feature = "render")]
pub fn render_request(scene: &LoadedScene, request: &RenderRequest<'_>) -> Result<Rendered> {
    request
        .render
        .check()
        .map_err(|e| Error::invalid_option("size", e))?;
    let (rig, mut warnings) = match request.rig {
        RigSource::Document(doc) => (Some(doc.clone()), Vec::new()),
        RigSource::Placed {
            lighting,
            source,
            options,
        } => {
            let lit = light_scene(scene, lighting, source, options)?;
            (Some(lit.document), lit.warnings)
        }
        RigSource::SceneLights => (None, Vec::new()),
    };
    let frame = render_scene_from(scene, rig.as_ref(), request.camera, &request.render)?;
    let picture = write_render(&frame, request.format, request.exposure_ev)?;
    #[cfg(feature = "figures")]
    let sheet = match &request.sheet {
        Some(s) => {
            let render = frame.to_rgb8(&render::ToneMapping {
                exposure_ev: request.exposure_ev,
                ..render::ToneMapping::default()
            });
            let placed_analysis = match request.rig {
                RigSource::Placed { lighting, .. } => lighting.analyses.first(),
                _ => None,
            };
            let input = crate::sheet::SheetInput {
                reference: s.reference,
                render: &render,
                stencil: s.stencil,
                analysis: s.analysis.or(placed_analysis),
                rig: rig.as_ref().and_then(|d| d.best()),
                note: s.note,
                title: s.title,
            };
            Some(contact_sheet(&input)?)
        }
        None => None,
    };
    #[cfg(not(feature = "figures"))]
    let sheet = None;
    warnings.extend(
        frame
            .warnings()
            .iter()
            .map(|m| Warning::new(&scene.name, m.as_str())),
    );
    Ok(Rendered {
        picture,
        rig,
        warnings,
        sheet,
    })
}

#[cfg(all(feature = "render", feature = "video"))]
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
        .map_err(|e| Error::invalid_option("size", e))?;
    let track = match &rig.content {
        rig::RigContent::Track(t) => t.clone(),
        rig::RigContent::Alternatives(v) => rig::RigTrack {
            keys: v.first().map(|r| (0.0, r.clone())).into_iter().collect(),
            cuts: Vec::new(),
        },
    };
    let prepared = prepare_render_scene(scene, Some(rig))?;
    let video_error = |file: &Path, source: VideoError| match source {
        VideoError::InvalidOption { name, message } => Error::invalid_option(name, message),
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
                Error::invalid_option("camera", e)
            }
            MovieError::Render(source) => Error::Render {
                file: scene.name.clone(),
                source,
            },
            MovieError::EmptyTrack => Error::Rig {
                file: rig.source.clone(),
                source: rig::RigError::Empty,
            },
            MovieError::Option { name, message } => Error::invalid_option(name, message),
        },
    )
}

#[cfg(feature = "render")]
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

/// SPICE Table 16-style text report of a rig document (each added light's position, spot
/// angle and intensity).
pub fn rig_report(doc: &RigDocument) -> String {
    rig::report::table16(doc)
}

#[cfg(feature = "figures")]
/// The contact sheet of a render as PNG bytes (`docs/render.md`, "The contact sheet"):
/// the reference, the render and the stencil preview side by side, annotated with the
/// analysis and the rig. Needs DejaVu Sans (Debian's `fonts-dejavu-core`).
pub fn contact_sheet(input: &crate::sheet::SheetInput) -> Result<Vec<u8>> {
    let fonts = crate::common::fonts::Fonts::system().map_err(|cause| Error::Draw {
        what: "font".into(),
        cause,
    })?;
    let image = crate::sheet::draw(input, &fonts).map_err(|e| Error::Draw {
        what: "contact sheet".into(),
        cause: e.to_string(),
    })?;
    encode_png(&image)
}

/// An image as JPEG bytes at `quality` (1-100).
pub fn encode_jpeg(image: &image::RgbImage, quality: u8) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100))
        .encode_image(image)
        .map_err(|e| Error::Encode {
            format: "JPEG".into(),
            cause: e.to_string(),
        })?;
    Ok(bytes)
}

/// An image as PNG bytes (for stencil previews).
pub fn encode_png(image: &image::RgbImage) -> Result<Vec<u8>> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| Error::Encode {
            format: "PNG".into(),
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
        #[cfg(feature = "usd")]
        for (name, encoding) in [
            ("r.usda", crate::usd::Encoding::Usda),
            ("r.USDC", crate::usd::Encoding::Usdc),
            ("r.usdz", crate::usd::Encoding::Usdz),
        ] {
            assert_eq!(
                RigFormat::from_path(Path::new(name)).ok(),
                Some(RigFormat::Usd(encoding))
            );
        }
        assert!(RigFormat::from_path(Path::new("r.txt")).is_err());
        assert!(RigFormat::from_path(Path::new("rig")).is_err());
    }
}
