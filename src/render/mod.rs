//! The offline renderer: a CPU ray tracer for what the rig writes.
//!
//! Stages, one private module each (their public items are re-exported here):
//! 1. `scene`: a [`RenderScene`] from glTF 2.0 (meshes, the node hierarchy, cameras,
//!    metallic-roughness materials, `KHR_lights_punctual`), from a box scene or a rig
//!    through the rig's glTF writer, or built by hand ([`SceneBuilder`]);
//! 2. `bvh`: the acceleration structure (binned-SAH BVH, our own);
//! 3. `lights`: the punctual lights exactly as their specification says;
//! 4. `shade`: the glTF metallic-roughness BRDF (Lambert + GGX);
//! 5. `camera`: perspective and orthographic cameras;
//! 6. `trace`: stratified antialiasing, one hard-shadow ray per light, rows in parallel;
//! 7. `output`: the linear framebuffer ([`Frame`], cd/m²), PNG with exposure and tone
//!    map, OpenEXR.
//!
//! ```no_run
//! use elumination::render::{self, RenderOptions, RenderScene, ToneMapping};
//! let scene = RenderScene::from_gltf_path(std::path::Path::new("rig.gltf"))?;
//! let frame = render::render(&scene, &RenderOptions::default())?;
//! frame.to_png(std::path::Path::new("render.png"), &ToneMapping::default())?;
//! frame.to_exr(std::path::Path::new("render.exr"))?;
//! # Ok::<(), render::RenderError>(())
//! ```
//!
//! Units and conventions: `docs/render.md`.

mod bvh;
mod camera;
mod lights;
mod math;
mod output;
mod scene;
mod shade;
mod trace;

pub use camera::{Camera, Projection};
pub use lights::{distance_attenuation, lights_for, spot_attenuation, Light, LightKind};
pub use output::{Frame, ToneCurve, ToneMapping, LUMENS_PER_WATT, MIDDLE_GREY};
pub use scene::{Material, RenderScene, SceneBuilder, Texture, Wrap, DEGENERATE_RATIO};
pub use shade::MIN_ROUGHNESS;
pub use trace::{ADAPTIVE_CONTRAST, INDIRECT_RAYS, SHADOW_OFFSET, SOFT_SHADOW_RAYS};

/// The largest picture rendered, in pixels (64 Mpixel), checked before anything is
/// allocated.
pub const MAX_PIXELS: u64 = 64 * 1024 * 1024;

/// The most samples per pixel.
pub const MAX_SAMPLES: u32 = 4096;

/// The most diffuse bounces.
pub const MAX_BOUNCES: u32 = 8;

/// Vertical field of view of the framing camera used when a scene has none (radians; 40°).
pub const FRAMING_YFOV: f32 = 0.698_131_7;

/// Everything that can go wrong loading or rendering. The Display is the cause only; the
/// caller adds the file name.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A file could not be read (the cause).
    #[error("cannot read: {0}")]
    Io(String),
    /// Not glTF at all: bad JSON, a bad GLB container.
    #[error("not a glTF 2.0 file: {0}")]
    NotGltf(String),
    /// An unusable glTF document: `path` is a JSON path (`accessors[3]`), `buffers`, or
    /// a node.
    #[error("{path}: {message}")]
    Gltf {
        /// Where in the document: a JSON path (`accessors[3]`), `buffers`, or a node.
        path: String,
        /// What is wrong there.
        message: String,
    },
    /// A number that must be finite is not (NaN or infinite).
    #[error("{at}: {what} is not finite")]
    NonFinite {
        /// Where: a node, a camera, the render options.
        at: String,
        /// Which value.
        what: String,
    },
    /// The picture asked for has more than [`MAX_PIXELS`] pixels.
    #[error("{width}x{height} is more than the {limit}-pixel limit")]
    TooManyPixels {
        /// Width asked for, pixels.
        width: u32,
        /// Height asked for, pixels.
        height: u32,
        /// The limit, pixels ([`MAX_PIXELS`]).
        limit: u64,
    },
    /// A picture width or height of 0.
    #[error("the picture size must be at least 1x1, not {width}x{height}")]
    EmptySize {
        /// Width asked for, pixels.
        width: u32,
        /// Height asked for, pixels.
        height: u32,
    },
    /// A sample count of 0 or more than [`MAX_SAMPLES`] per pixel.
    #[error("samples per pixel must be 1 to {max}, not {samples}")]
    Samples {
        /// Samples per pixel asked for.
        samples: u32,
        /// The most allowed ([`MAX_SAMPLES`]).
        max: u32,
    },
    /// More diffuse bounces than [`MAX_BOUNCES`].
    #[error("bounces must be 0 to {max}, not {bounces}")]
    Bounces {
        /// Bounces asked for.
        bounces: u32,
        /// The most allowed ([`MAX_BOUNCES`]).
        max: u32,
    },
    /// The camera asked for by name is not in the scene.
    #[error("no camera named \"{name}\" (the scene has: {available})")]
    UnknownCamera {
        /// The name asked for.
        name: String,
        /// The scene's camera names, comma-separated (or "no cameras").
        available: String,
    },
    /// The rig could not be read or applied to the scene.
    #[error(transparent)]
    Rig(#[from] crate::rig::RigError),
    /// The picture could not be written (the cause).
    #[error("cannot write: {0}")]
    Write(String),
    /// The picture could not be encoded (PNG, OpenEXR; the cause).
    #[error("cannot encode the picture: {0}")]
    Encode(String),
}

/// How to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Picture size in pixels (default 960 × 540).
    pub width: u32,
    /// Picture height in pixels (default 540).
    pub height: u32,
    /// Camera rays per pixel (default 4: a jittered 2 × 2 grid).
    pub samples: u32,
    /// Adaptive antialiasing (default on): `samples` rays only where a pixel's 3 × 3
    /// neighbourhood shows an edge, the pixel centre elsewhere (see `docs/render.md`).
    pub adaptive: bool,
    /// Shadows (default on): one hard-shadow ray per light and hit, or soft ones with
    /// `soft_shadow_radius`.
    pub shadows: bool,
    /// Radius in metres of the sphere each point and spot light stands for when casting
    /// shadows (0, the default: hard shadows). [`SOFT_SHADOW_RAYS`] stratified rays
    /// per light and hit; the light's irradiance stays that of its centre. Directional
    /// lights keep hard shadows.
    pub soft_shadow_radius: f32,
    /// Diffuse bounces of indirect light (default 0: direct light only; at most
    /// [`MAX_BOUNCES`]). The first hit sends [`INDIRECT_RAYS`] cosine-weighted
    /// rays, deeper hits one each.
    pub bounces: u32,
    /// The camera to render by name; `None`: the scene's active camera, else a framing
    /// of the scene's bounds ([`Camera::framing`]).
    pub camera: Option<String>,
    /// Radiance of rays that hit nothing (cd/m², linear RGB; default black).
    pub background: [f32; 3],
    /// A uniform, unshadowed ambient radiance lighting every surface's diffuse colour
    /// (cd/m²; default 0: direct light only).
    pub ambient: [f32; 3],
    /// Seed of the sample jitter.
    pub seed: u32,
}

impl Default for RenderOptions {
    /// The preview settings: 960 × 540, 4 samples (adaptive), hard shadows, the active
    /// camera.
    fn default() -> Self {
        RenderOptions {
            width: 960,
            height: 540,
            samples: 4,
            adaptive: true,
            shadows: true,
            soft_shadow_radius: 0.0,
            bounces: 0,
            camera: None,
            background: [0.0; 3],
            ambient: [0.0; 3],
            seed: 0,
        }
    }
}

impl RenderOptions {
    /// Check the size and sample count (before anything is allocated).
    pub fn check(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 {
            return Err(RenderError::EmptySize {
                width: self.width,
                height: self.height,
            });
        }
        if u64::from(self.width) * u64::from(self.height) > MAX_PIXELS {
            return Err(RenderError::TooManyPixels {
                width: self.width,
                height: self.height,
                limit: MAX_PIXELS,
            });
        }
        if !(self.soft_shadow_radius.is_finite() && self.soft_shadow_radius >= 0.0) {
            return Err(RenderError::NonFinite {
                at: "render options".into(),
                what: "the soft shadow radius (a finite radius of 0 or more)".into(),
            });
        }
        if self.bounces > MAX_BOUNCES {
            return Err(RenderError::Bounces {
                bounces: self.bounces,
                max: MAX_BOUNCES,
            });
        }
        if self.samples == 0 || self.samples > MAX_SAMPLES {
            return Err(RenderError::Samples {
                samples: self.samples,
                max: MAX_SAMPLES,
            });
        }
        if self
            .background
            .iter()
            .chain(&self.ambient)
            .any(|v| !v.is_finite())
        {
            return Err(RenderError::NonFinite {
                at: "render options".into(),
                what: "the background or ambient radiance".into(),
            });
        }
        Ok(())
    }
}

/// The camera `options` asks for.
pub fn choose_camera(scene: &RenderScene, options: &RenderOptions) -> Result<Camera, RenderError> {
    if let Some(name) = &options.camera {
        return scene
            .camera(name)
            .cloned()
            .ok_or_else(|| RenderError::UnknownCamera {
                name: name.clone(),
                available: if scene.cameras.is_empty() {
                    "no cameras".into()
                } else {
                    scene
                        .cameras
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            });
    }
    if let Some(c) = scene.active_camera.and_then(|i| scene.cameras.get(i)) {
        return Ok(c.clone());
    }
    let (lo, hi) = scene.bounds().unwrap_or(([-1.0; 3], [1.0; 3]));
    Ok(Camera::framing(
        lo,
        hi,
        FRAMING_YFOV,
        options.width as f32 / options.height.max(1) as f32,
    ))
}

/// Render `scene` as `options` say.
pub fn render(scene: &RenderScene, options: &RenderOptions) -> Result<Frame, RenderError> {
    options.check()?;
    let camera = choose_camera(scene, options)?;
    render_with_camera(scene, &camera, options)
}

/// Render `scene` through `camera` (`options.camera` is ignored).
pub fn render_with_camera(
    scene: &RenderScene,
    camera: &Camera,
    options: &RenderOptions,
) -> Result<Frame, RenderError> {
    render_lit(scene, &scene.lights, camera, options)
}

/// Render `scene`'s geometry lit by `lights` in place of its own, through `camera`: the
/// fit's previews of one light at a time, without a copy of the scene for each.
pub(crate) fn render_lit(
    scene: &RenderScene,
    lights: &[Light],
    camera: &Camera,
    options: &RenderOptions,
) -> Result<Frame, RenderError> {
    options.check()?;
    check_camera(camera)?;
    let tracer = tracer(scene, lights, options);
    let pixels = trace::render_pixels(&tracer, camera, options);
    Ok(Frame {
        warnings: scene.warnings.clone(),
        width: options.width,
        height: options.height,
        pixels,
    })
}

/// The surfaces a one-sample render's camera rays meet first (pixel centres, row order),
/// kept so that the fit's previews light the same view with one light after another without
/// tracing the camera rays again (`render_lit_on`).
#[derive(Debug, Clone)]
pub(crate) struct Surfaces {
    width: u32,
    points: Vec<Option<trace::SurfacePoint>>,
}

impl Surfaces {
    /// The surfaces of `camera`'s view at `options`' size. `options` must ask for one
    /// sample and no bounces, the render these surfaces stand in for.
    pub(crate) fn new(
        scene: &RenderScene,
        camera: &Camera,
        options: &RenderOptions,
    ) -> Result<Surfaces, RenderError> {
        options.check()?;
        check_camera(camera)?;
        debug_assert!(options.samples == 1 && options.bounces == 0);
        Ok(Surfaces {
            width: options.width,
            points: trace::surface_points(scene, camera, options.width, options.height),
        })
    }

    /// The rectangle `[x0, y0, x1, y1)` of these surfaces (clamped to them): what a render
    /// of that part alone lights.
    pub(crate) fn window(&self, [x0, y0, x1, y1]: [u32; 4]) -> Surfaces {
        let w = self.width;
        let h = (self.points.len() / w.max(1) as usize) as u32;
        let (x1, y1) = (x1.min(w), y1.min(h));
        let (x0, y0) = (x0.min(x1), y0.min(y1));
        let mut points = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
        for y in y0..y1 {
            let row = y as usize * w as usize;
            points.extend_from_slice(&self.points[row + x0 as usize..row + x1 as usize]);
        }
        Surfaces {
            width: x1 - x0,
            points,
        }
    }

    /// Width in pixels.
    pub(crate) fn width(&self) -> u32 {
        self.width
    }

    /// The world point (metres) each pixel shows, `None` where it shows nothing.
    pub(crate) fn positions(&self) -> impl Iterator<Item = Option<[f32; 3]>> + '_ {
        self.points.iter().map(|p| p.map(|p| p.position()))
    }
}

/// [`render_lit`] for the view `surfaces` were made of, with one centre sample and no
/// bounces: the same pixels, bit for bit, without the camera rays.
pub(crate) fn render_lit_on(
    scene: &RenderScene,
    surfaces: &Surfaces,
    lights: &[Light],
    options: &RenderOptions,
) -> Result<Frame, RenderError> {
    let tracer = tracer(scene, lights, options);
    let pixels = tracer.light_points(&surfaces.points, surfaces.width);
    Ok(Frame {
        warnings: scene.warnings.clone(),
        width: surfaces.width,
        height: (pixels.len() / surfaces.width.max(1) as usize) as u32,
        pixels,
    })
}

fn tracer<'a>(
    scene: &'a RenderScene,
    lights: &[Light],
    options: &RenderOptions,
) -> trace::Tracer<'a> {
    trace::Tracer {
        scene,
        lights: lights.iter().map(lights::PreparedLight::new).collect(),
        shadows: options.shadows,
        soft_shadow_radius: options.soft_shadow_radius,
        bounces: options.bounces,
        background: math::V3::from_array(options.background),
        ambient: math::V3::from_array(options.ambient),
    }
}

/// A camera whose transform is not finite, as an error.
fn check_camera(camera: &Camera) -> Result<(), RenderError> {
    let finite = |a: &[f32; 3]| a.iter().all(|v| v.is_finite());
    if !finite(&camera.position) || !finite(&camera.forward) {
        return Err(RenderError::NonFinite {
            at: format!("camera '{}'", camera.name),
            what: "the transform".into(),
        });
    }
    Ok(())
}

/// The world point (metres) each pixel's centre ray through `camera` meets first, row by
/// row from the top-left; `None` where it meets nothing. With a box it masks what an
/// object covers in the picture.
pub fn hit_points(
    scene: &RenderScene,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Result<Vec<Option<[f32; 3]>>, RenderError> {
    RenderOptions {
        width,
        height,
        ..RenderOptions::default()
    }
    .check()?;
    Ok(trace::hit_points(scene, camera, width, height))
}

#[cfg(test)]
mod tests;
