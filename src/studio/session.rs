//! What the page asks of the studio (`docs/studio.md`, "The page's API"): rigs planned
//! through the front door with the user's tweaks, the scene, exports, dropped stills
//! analysed at a threshold, and the frames of a track's source clip.
//!
//! Every rig comes from [`crate::light_scene`] with the analysis tweaks in its options
//! ([`crate::LightOptions::tweaks`]), then [`crate::rig_moment`] picks the alternative or the
//! track's moment (the lights interpolated as `elum render` interpolates them, never across
//! a cut) and [`crate::write_rig_lights`] writes it as the small glTF the page loads with
//! three.js's GLTFLoader. Planned rigs are cached by document and analysis tweaks, so
//! colour changes ([`crate::recolour_rig`]) and a track's playback do not re-plan.

use super::{Accepted, Origin, Studio, KEPT_DOCUMENTS, KEPT_STILLS, MAX_STILL_BYTES};
use crate::tweak::Tweaks;
use crate::RigDocument;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

/// The page's request for a rig: which document, which alternative or moment, and the
/// tweaks.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigRequest {
    /// A document's sequence number (0: the bundled still's analysis).
    pub document: u64,
    /// The alternative of a still's rig, 0 the best.
    #[serde(default)]
    pub alternative: usize,
    /// The moment of a track, seconds (its first key when absent).
    #[serde(default)]
    pub time: Option<f64>,
    /// The user's tweaks: the analysis tweaks re-plan the rig, the colour tweaks recolour
    /// it.
    #[serde(default)]
    pub tweaks: Tweaks,
    /// The page's view, for a snapshot of it (`POST /api/export/view.png`; the other
    /// requests ignore it). Read by [`View::from_request`], so that a malformed view is a
    /// [`ViewError`] (a 400) with its own message.
    #[serde(default)]
    pub view: Option<Value>,
    /// A draft while a slider moves: the rig is fitted with the lighter
    /// [`crate::fit::FitOptions::draft`], and the page asks again without it when the slider
    /// rests. Exports never use a draft.
    #[serde(default)]
    pub draft: bool,
}

/// The page's view, for a snapshot of it: the browser's orbit camera in the scene's frame
/// (metres, glTF's right-handed, Y up: the frame of `GET /api/scene.glb`, which the page
/// shows as it is), the view's aspect and the picture's long side. A `null` number (what
/// `JSON.stringify` makes of NaN and ∞) reads as NaN and is refused as not finite.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct View {
    /// The camera's position, metres.
    #[serde(deserialize_with = "nullable_point")]
    pub eye: [f64; 3],
    /// The point it looks at (the orbit's centre), metres.
    #[serde(deserialize_with = "nullable_point")]
    pub target: [f64; 3],
    /// The picture's up direction (any length but zero; three.js's `camera.up`, +Y by
    /// default).
    #[serde(default = "y_up", deserialize_with = "nullable_point")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees (three.js's `PerspectiveCamera.fov`).
    #[serde(deserialize_with = "nullable_number")]
    pub fov: f64,
    /// The view's width over its height (three.js's `camera.aspect`).
    #[serde(deserialize_with = "nullable_number")]
    pub aspect: f64,
    /// The picture's long side, pixels ([`VIEW_SIZES`] on the page).
    #[serde(default = "default_view_size")]
    pub size: u32,
}

/// The long sides the page offers for a snapshot of the view, pixels.
pub const VIEW_SIZES: [u32; 3] = [960, 1920, 3840];
/// The long side a snapshot of the view may have, pixels.
pub const VIEW_SIZE_RANGE: std::ops::RangeInclusive<u32> = 16..=4096;
/// The vertical field of view a view may have, degrees.
pub const VIEW_FOV_RANGE: std::ops::RangeInclusive<f64> = 1.0..=170.0;
/// The aspect (width over height) a view may have.
pub const VIEW_ASPECT_RANGE: std::ops::RangeInclusive<f64> = 0.1..=10.0;
/// The closest the eye may be to the target, metres.
pub const VIEW_MIN_DISTANCE: f64 = 1e-6;

/// Why a view cannot be rendered (each a 400: the request is malformed).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ViewError {
    /// The snapshot asked has no `view` in its request.
    #[error("a snapshot of the view needs the view: {{\"view\": {{\"eye\": [x, y, z], \"target\": [x, y, z], \"up\": [x, y, z], \"fov\": degrees, \"aspect\": width/height, \"size\": pixels}}}}")]
    Missing,
    /// Not the view's shape: a missing field, a wrong type, an unknown field.
    #[error("view: {0}")]
    Malformed(String),
    /// A number of the view (its name given) is NaN or infinite (`null` in the JSON).
    #[error("view: {0} is not a finite number")]
    NotFinite(&'static str),
    /// A point of the view (its name given) lies farther from the origin than the scene may
    /// reach.
    #[error("view: {what} is beyond {} m of the origin", crate::scene::MAX_EXTENT)]
    TooFar {
        /// Which point: `eye` or `target`.
        what: &'static str,
    },
    /// The file concerned (`study.json`, an image, the answers database).
    #[error("view: the eye and the target are the same point (they must be at least {VIEW_MIN_DISTANCE} m apart)")]
    EyeAtTarget,
    /// The up direction has zero length.
    #[error("view: the up direction is zero")]
    NoUp,
    /// A vertical field of view outside [`VIEW_FOV_RANGE`], degrees.
    #[error("view: fov {0} degrees is outside {lo}-{hi} (vertical, degrees)", lo = VIEW_FOV_RANGE.start(), hi = VIEW_FOV_RANGE.end())]
    Fov(f64),
    /// An aspect (width over height) outside [`VIEW_ASPECT_RANGE`].
    #[error("view: aspect {0} is outside {lo}-{hi} (width over height)", lo = VIEW_ASPECT_RANGE.start(), hi = VIEW_ASPECT_RANGE.end())]
    Aspect(f64),
    /// A long side outside [`VIEW_SIZE_RANGE`], pixels.
    #[error("view: size {0} px is outside {lo}-{hi} px (the picture's long side)", lo = VIEW_SIZE_RANGE.start(), hi = VIEW_SIZE_RANGE.end())]
    Size(u32),
}

fn y_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

fn default_view_size() -> u32 {
    VIEW_SIZES[0]
}

fn nullable_number<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nullable_point<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|v| v.unwrap_or(f64::NAN)))
}

impl View {
    /// The view a request carries, checked.
    pub fn from_request(request: &RigRequest) -> Result<View, ViewError> {
        let value = request.view.as_ref().ok_or(ViewError::Missing)?;
        let view = View::deserialize(value).map_err(|e| ViewError::Malformed(e.to_string()))?;
        view.check()?;
        Ok(view)
    }

    /// Finite numbers, the eye off the target, an up direction, the field of view, aspect
    /// and size in their ranges.
    pub fn check(&self) -> Result<(), ViewError> {
        for (what, p) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(ViewError::NotFinite(what));
            }
            if what != "up" && p.iter().any(|v| v.abs() > crate::scene::MAX_EXTENT) {
                return Err(ViewError::TooFar { what });
            }
        }
        for (what, v) in [("fov", self.fov), ("aspect", self.aspect)] {
            if !v.is_finite() {
                return Err(ViewError::NotFinite(what));
            }
        }
        let length = |p: [f64; 3]| p.iter().map(|v| v * v).sum::<f64>().sqrt();
        let apart = [0, 1, 2].map(|i| self.target[i] - self.eye[i]);
        if length(apart) < VIEW_MIN_DISTANCE {
            return Err(ViewError::EyeAtTarget);
        }
        if length(self.up) == 0.0 {
            return Err(ViewError::NoUp);
        }
        if !VIEW_FOV_RANGE.contains(&self.fov) {
            return Err(ViewError::Fov(self.fov));
        }
        if !VIEW_ASPECT_RANGE.contains(&self.aspect) {
            return Err(ViewError::Aspect(self.aspect));
        }
        if !VIEW_SIZE_RANGE.contains(&self.size) {
            return Err(ViewError::Size(self.size));
        }
        Ok(())
    }

    /// The picture's width and height: `size` on the long side, the other by the aspect.
    pub fn picture_size(&self) -> (u32, u32) {
        let long = f64::from(self.size);
        if self.aspect >= 1.0 {
            (self.size, ((long / self.aspect).round() as u32).max(1))
        } else {
            (((long * self.aspect).round() as u32).max(1), self.size)
        }
    }

    /// The renderer's camera for this view (its vertical field of view in radians).
    pub fn camera(&self) -> crate::render::Camera {
        let f = |p: [f64; 3]| p.map(|v| v as f32);
        crate::render::Camera::look_at(
            "the page's view",
            f(self.eye),
            f(self.target),
            f(self.up),
            self.fov.to_radians() as f32,
        )
    }
}

/// Why a request of the page failed.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// No kept document has this sequence number (the oldest are dropped).
    #[error("document {0} is not kept (the studio keeps the last {KEPT_DOCUMENTS}): send it again (elum analyze FILE --send ADDRESS) or drop its image on the page")]
    UnknownDocument(u64),
    /// No kept still has this id (only the last [`KEPT_STILLS`] are kept).
    #[error("still {0} is not kept (the studio keeps the last {KEPT_STILLS} stills): drop the image on the page again to analyse it")]
    UnknownStill(u64),
    /// An alternative past the still rig's last one.
    #[error("alternative {asked}: the rig has {count}")]
    UnknownAlternative {
        /// The alternative asked for, 0 the best.
        asked: usize,
        /// How many alternatives the rig has.
        count: usize,
    },
    /// A track moment that is not a finite number of seconds.
    #[error("time: {0} is not a finite number of seconds")]
    Time(f64),
    /// A dropped still larger than [`MAX_STILL_BYTES`].
    #[error("the still is larger than {} MiB", MAX_STILL_BYTES / (1024 * 1024))]
    StillTooLarge,
    /// The document is not a track read from a clip, so it has no frames to show.
    #[error("document {0} is not a track read from a clip")]
    NoClip(u64),
    /// The clip a document names is outside the media directory (or not a plain path).
    #[error("document {document}: {cause}; the studio reads clips only under its media directory (--media)")]
    Refused {
        /// The document whose clip was refused.
        document: u64,
        /// Why the path was refused: outside the media directory, a Windows path, a URL, or
        /// no such file.
        cause: crate::common::files::Confined,
    },
    /// A snapshot of the view asked with a view that cannot be rendered.
    #[error(transparent)]
    View(#[from] ViewError),
    /// The front door's error: a file, a placement, a render.
    #[error("{0}")]
    Library(#[from] crate::Error),
}

impl SessionError {
    /// Whether the request was at fault (a 4xx), rather than the studio (a 5xx).
    pub fn is_client_error(&self) -> bool {
        match self {
            SessionError::Library(e) => {
                e.is_usage()
                    || matches!(
                        e,
                        crate::Error::Analysis { .. }
                            | crate::Error::Lighting { .. }
                            | crate::Error::Video { .. }
                    )
            }
            _ => true,
        }
    }

    /// Whether the request is malformed (a 400): a view that cannot be rendered.
    pub fn is_bad_request(&self) -> bool {
        matches!(self, SessionError::View(_))
    }

    /// Whether the request names a file it may not read (a 403).
    pub fn is_forbidden(&self) -> bool {
        matches!(self, SessionError::Refused { .. })
    }

    /// Whether the thing asked for does not exist (a 404).
    pub fn is_not_found(&self) -> bool {
        matches!(
            self,
            SessionError::UnknownDocument(_)
                | SessionError::UnknownStill(_)
                | SessionError::NoClip(_)
        )
    }
}

/// A rig planned for a document and its analysis tweaks.
#[derive(Debug)]
pub struct Planned {
    /// The rig document as the front door planned it (every alternative or the whole
    /// track).
    pub document: RigDocument,
    /// What the placement warned about.
    pub warnings: Vec<crate::protocol::Warning>,
}

/// The last few planned rigs, newest last.
#[derive(Debug, Default)]
pub struct RigCache {
    entries: VecDeque<(String, Arc<Planned>)>,
}

const CACHED_RIGS: usize = 8;

/// A dropped still, kept for re-analysis at other thresholds.
#[derive(Debug, Clone)]
pub struct Still {
    /// The still's number, counting from 1 in the order it was dropped.
    pub id: u64,
    /// The file name the page gave with it.
    pub name: String,
    /// The image file as dropped (encoded: JPEG, PNG, …).
    pub bytes: Arc<Vec<u8>>,
}

/// The clip whose frames the page shows beside a track, kept open (frames are read
/// forward; a step back reopens it).
pub struct OpenClip {
    document: u64,
    path: std::path::PathBuf,
    frames: crate::ClipFrames,
    last_time: f64,
}

/// What the page may export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Export {
    /// The scene with the rig, as `elum rig --scene … -o rig.gltf` writes it.
    Gltf,
    /// The scene with the rig as binary glTF (GLB), as `elum rig --scene … -o rig.glb`
    /// writes it.
    Glb,
    /// The rig XML.
    Xml,
    /// A still rendered by `elum render`'s renderer through the scene's camera (PNG,
    /// [`SNAPSHOT_SIZE`]).
    Snapshot,
    /// A still rendered by the same renderer through the page's view ([`View`]): its
    /// camera, its aspect, the long side asked (PNG).
    ViewSnapshot,
}

impl Export {
    /// The export a file name asks for: `rig.gltf`, `rig.glb`, `rig.xml`, `snapshot.png`,
    /// `view.png`.
    pub fn from_name(name: &str) -> Option<Export> {
        Some(match name {
            "rig.gltf" => Export::Gltf,
            "rig.glb" => Export::Glb,
            "rig.xml" => Export::Xml,
            "snapshot.png" => Export::Snapshot,
            "view.png" => Export::ViewSnapshot,
            _ => return None,
        })
    }

    /// The MIME type the export is served with.
    pub fn content_type(self) -> &'static str {
        match self {
            Export::Gltf => "model/gltf+json",
            Export::Glb => "model/gltf-binary",
            Export::Xml => "application/xml",
            Export::Snapshot | Export::ViewSnapshot => "image/png",
        }
    }
}

/// The snapshot's size and samples: quick enough to wait for, large enough to look at.
pub const SNAPSHOT_SIZE: (u32, u32) = (960, 540);
/// Samples per pixel of a snapshot no larger than [`SNAPSHOT_SIZE`] (adaptive: taken only
/// where a pixel shows an edge).
pub const SNAPSHOT_SAMPLES: u32 = 8;
/// The samples of a snapshot of the view larger than [`SNAPSHOT_SIZE`]'s long side: the
/// edges of a larger picture need fewer (adaptive antialiasing samples only at edges).
pub const LARGE_SNAPSHOT_SAMPLES: u32 = 4;

impl Studio {
    fn find(&self, sequence: u64) -> Result<Arc<Accepted>, SessionError> {
        self.document(sequence)
            .ok_or(SessionError::UnknownDocument(sequence))
    }

    /// The rig of `request`'s document with its analysis tweaks, planned or from the cache.
    pub fn plan(&self, request: &RigRequest) -> Result<Arc<Planned>, SessionError> {
        let doc = self.find(request.document)?;
        let analysis_tweaks = Tweaks {
            key_colour: None,
            fill_colour: None,
            back_colour: None,
            light_size: None,
            ..request.tweaks.clone()
        };
        let key = format!(
            "{}:{}:{}",
            doc.sequence,
            request.draft,
            serde_json::to_string(&analysis_tweaks).unwrap_or_default()
        );
        if let Ok(cache) = self.rigs.lock() {
            if let Some((_, p)) = cache.entries.iter().find(|(k, _)| *k == key) {
                return Ok(p.clone());
            }
        }
        let options = crate::LightOptions {
            placement: crate::spice::Options {
                alternatives: 4,
                ..crate::spice::Options::default()
            },
            tweaks: analysis_tweaks,
            fit: Some(if request.draft {
                crate::fit::FitOptions::draft()
            } else {
                crate::fit::FitOptions::default()
            }),
            ..crate::LightOptions::default()
        };
        let lit = crate::light_scene_with(
            &self.scene,
            &doc.lighting,
            &source_name(&doc),
            &options,
            &self.previews,
        )?;
        let planned = Arc::new(Planned {
            document: lit.document,
            warnings: lit.warnings,
        });
        if let Ok(mut cache) = self.rigs.lock() {
            cache.entries.push_back((key, planned.clone()));
            while cache.entries.len() > CACHED_RIGS {
                cache.entries.pop_front();
            }
        }
        Ok(planned)
    }

    /// The rig the page shows: one alternative or one moment, recoloured.
    fn moment(&self, request: &RigRequest) -> Result<(Arc<Planned>, RigDocument), SessionError> {
        if let Some(t) = request.time.filter(|t| !t.is_finite()) {
            return Err(SessionError::Time(t));
        }
        let planned = self.plan(request)?;
        let mut one = crate::rig_moment(&planned.document, request.alternative, request.time)
            .map_err(|e| match e {
                crate::Error::InvalidOption { .. } => SessionError::UnknownAlternative {
                    asked: request.alternative,
                    count: alternatives(&planned.document),
                },
                e => SessionError::Library(e),
            })?;
        crate::recolour_rig(&mut one, &request.tweaks);
        Ok((planned, one))
    }

    /// `POST /api/rig`: the rig's lights as glTF (for GLTFLoader) with what the page shows
    /// of them.
    pub fn rig(&self, request: &RigRequest) -> Result<Value, SessionError> {
        let started = Instant::now();
        let (planned, one) = self.moment(request)?;
        // The analysis at the moment shown (a track's, at or before its time; a still's
        // one), for the page's summary as it plays.
        let analysis = self
            .find(request.document)?
            .lighting
            .analysis_at(request.time.unwrap_or(f64::NEG_INFINITY))
            .map(describe_analysis);
        let bytes = crate::write_rig_lights(&one, &self.scene, crate::RigFormat::Gltf)?;
        let gltf: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
        let rig = one.best();
        let timed = matches!(planned.document.content, crate::rig::RigContent::Track(_));
        let options: Vec<Value> = match &planned.document.content {
            crate::rig::RigContent::Alternatives(rigs) => rigs
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    json!({
                        "rank": i + 1,
                        "score": r.score,
                        "setup": setup_text(&r.setup),
                        "key": key_direction(r),
                    })
                })
                .collect(),
            crate::rig::RigContent::Track(_) => Vec::new(),
        };
        let lights: Vec<Value> = rig
            .map(|r| {
                r.lights
                    .iter()
                    .map(|l| {
                        let [red, green, blue] = crate::common::colour::linear_to_rgb8(l.colour);
                        json!({
                            "name": l.name,
                            "role": l.role,
                            "colour": crate::common::colour::format_hex([red, green, blue]),
                            "illuminance": l.illuminance,
                            "position": [l.position.x, l.position.y, l.position.z],
                            "target": [l.target.x, l.target.y, l.target.z],
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        Ok(json!({
            "document": request.document,
            "timed": timed,
            "time": request.time,
            "alternative": request.alternative,
            // A slider's draft (the lighter fit); the page asks for the whole fit after.
            "draft": request.draft,
            "alternatives": options,
            "setup": rig.map(|r| setup_text(&r.setup)),
            // The shown rig's key/fill ratio (null for cross keys), for the ratio control.
            "keyFillRatio": rig.and_then(|r| match r.setup {
                crate::protocol::Setup::ThreePoint { key_fill_ratio } => Some(key_fill_ratio),
                crate::protocol::Setup::CrossKeys => None,
            }),
            "analysis": analysis,
            // The fit's residuals (docs/placement.md, "The fit"); null when not fitted.
            "fit": rig.and_then(|r| r.fit),
            "fitText": rig.and_then(|r| r.fit.as_ref().map(crate::rig::report::fit_line)),
            // Each light's `illuminance` is the lux it delivers at the character; this is the
            // level the key aims at for a mid-scale need (docs/rig.md, "The key target").
            "keyTargetLux": crate::common::units::KEY_TARGET_LUX,
            "lights": lights,
            "gltf": gltf,
            "warnings": planned.warnings.iter().map(|w| w.message.as_str()).collect::<Vec<_>>(),
            "ms": started.elapsed().as_secs_f64() * 1000.0,
        }))
    }

    /// `POST /api/export/NAME`: the bytes of an export of what the page shows (a still's
    /// chosen alternative; a track whole), and a file name.
    pub fn export(
        &self,
        request: &RigRequest,
        what: Export,
    ) -> Result<(Vec<u8>, String), SessionError> {
        // The view is checked before anything is planned or rendered.
        let view = match what {
            Export::ViewSnapshot => Some(View::from_request(request)?),
            _ => None,
        };
        // What is exported is the whole fit, never a slider's draft.
        let whole_fit = RigRequest {
            draft: false,
            ..request.clone()
        };
        let (planned, one) = self.moment(&whole_fit)?;
        let whole = match &planned.document.content {
            crate::rig::RigContent::Track(_) => {
                let mut doc = planned.document.clone();
                crate::recolour_rig(&mut doc, &request.tweaks);
                doc
            }
            crate::rig::RigContent::Alternatives(_) => one.clone(),
        };
        let stem = stem(&self.scene.name);
        Ok(match what {
            Export::Gltf => (
                crate::write_rig(&whole, &self.scene, crate::RigFormat::Gltf)?,
                format!("{stem}-rig.gltf"),
            ),
            Export::Glb => (
                crate::write_rig(&whole, &self.scene, crate::RigFormat::Glb)?,
                format!("{stem}-rig.glb"),
            ),
            Export::Xml => (
                crate::write_rig(&whole, &self.scene, crate::RigFormat::Xml)?,
                format!("{stem}-rig.xml"),
            ),
            Export::Snapshot => (
                self.snapshot(&one, None, SNAPSHOT_SIZE)?,
                format!("{stem}-snapshot.png"),
            ),
            Export::ViewSnapshot => {
                let view = view.ok_or(ViewError::Missing)?;
                let (width, height) = view.picture_size();
                (
                    self.snapshot(&one, Some(&view.camera()), (width, height))?,
                    format!("{stem}-view-{width}x{height}.png"),
                )
            }
        })
    }

    /// A PNG of `rig` rendered by `elum render`'s renderer at EV 0, through `camera` or the
    /// scene's.
    fn snapshot(
        &self,
        rig: &RigDocument,
        camera: Option<&crate::render::Camera>,
        (width, height): (u32, u32),
    ) -> Result<Vec<u8>, SessionError> {
        let options = crate::render::RenderOptions {
            width,
            height,
            samples: if width.max(height) > SNAPSHOT_SIZE.0 {
                LARGE_SNAPSHOT_SAMPLES
            } else {
                SNAPSHOT_SAMPLES
            },
            ..crate::render::RenderOptions::default()
        };
        let request = crate::RenderRequest {
            camera,
            ..crate::RenderRequest::png(crate::RigSource::Document(rig), options)
        };
        Ok(crate::render_request(&self.scene, &request)?.picture)
    }

    /// `GET /api/scene.glb`: the scene alone (its own lights, no rig), for GLTFLoader.
    pub fn scene_glb(&self) -> Result<Vec<u8>, SessionError> {
        Ok(crate::write_scene_alone(&self.scene)?)
    }

    /// `POST /api/stills`: keep a dropped still (its bytes are checked when analysed).
    pub fn add_still(&self, name: &str, bytes: Vec<u8>) -> Result<u64, SessionError> {
        if bytes.len() > MAX_STILL_BYTES {
            return Err(SessionError::StillTooLarge);
        }
        let mut stills = self
            .stills
            .lock()
            .map_err(|_| SessionError::UnknownStill(0))?;
        let id = stills.back().map_or(1, |s| s.id + 1);
        stills.push_back(Still {
            id,
            name: clean_name(name),
            bytes: Arc::new(bytes),
        });
        while stills.len() > KEPT_STILLS {
            stills.pop_front();
        }
        Ok(id)
    }

    /// `GET /api/stills/ID?threshold=T`: analyse a dropped still at a threshold (`auto`
    /// or 0–255); the analysis becomes a document the page can apply, and the answer
    /// carries its stencil as a PNG data URL.
    pub fn analyse_still(
        &self,
        id: u64,
        threshold: crate::analysis::Threshold,
    ) -> Result<Value, SessionError> {
        let started = Instant::now();
        let still = self
            .stills
            .lock()
            .ok()
            .and_then(|s| s.iter().find(|s| s.id == id).cloned())
            .ok_or(SessionError::UnknownStill(id))?;
        let mut options = crate::AnalyseOptions {
            stencil_preview: true,
            ..crate::AnalyseOptions::default()
        };
        options.still.threshold = threshold;
        let reference = crate::Reference::StillBytes {
            name: still.name.clone(),
            bytes: still.bytes.as_ref().clone(),
        };
        let analysed = crate::analyse(&reference, &options)?;
        let stencil = analysed
            .stencil_preview
            .as_ref()
            .map(crate::encode_png)
            .transpose()?
            .map(|png| format!("data:image/png;base64,{}", crate::rig::gltf::base64(&png)));
        let doc = self.register(analysed.lighting, Origin::Still { still: id });
        let mut described = self.describe(&doc);
        described["stencil"] = json!(stencil);
        described["ms"] = json!(started.elapsed().as_secs_f64() * 1000.0);
        Ok(described)
    }

    /// `GET /api/documents/N/frame?t=T`: the source clip's frame at `t` as JPEG.
    pub fn clip_frame(&self, sequence: u64, t: f64) -> Result<Vec<u8>, SessionError> {
        if !t.is_finite() {
            return Err(SessionError::Time(t));
        }
        let doc = self.find(sequence)?;
        let path = match self.clip_path(&doc) {
            Some(Ok(path)) if path.is_file() => path,
            Some(Err(cause)) if cause.is_refusal() => {
                let refused = SessionError::Refused {
                    document: sequence,
                    cause,
                };
                let root = self.media().map(|m| m.display().to_string());
                self.log(format!(
                    "{refused} (media directory: {})",
                    root.as_deref().unwrap_or("none")
                ));
                return Err(refused);
            }
            _ => return Err(SessionError::NoClip(sequence)),
        };
        let mut guard = self
            .clips
            .lock()
            .map_err(|_| SessionError::NoClip(sequence))?;
        let reuse = guard
            .as_ref()
            .is_some_and(|c| c.document == sequence && c.path == path && t >= c.last_time);
        if !reuse {
            *guard = None;
            let frames = crate::open_clip(&path)?;
            *guard = Some(OpenClip {
                document: sequence,
                path: path.clone(),
                frames,
                last_time: f64::NEG_INFINITY,
            });
        }
        let Some(clip) = guard.as_mut() else {
            return Err(SessionError::NoClip(sequence));
        };
        clip.last_time = t;
        let image = crate::clip_frame(&mut clip.frames, &path, t)?;
        Ok(crate::encode_jpeg(&image, 80)?)
    }
}

impl Studio {
    /// What the page shows of a document: its summary, θ, β, setup, hues, and for a track
    /// its length, cuts and whether its clip can be shown (a readable file under the
    /// media directory).
    pub fn describe(&self, doc: &Accepted) -> Value {
        let clip = matches!(self.clip_path(doc), Some(Ok(p)) if p.is_file());
        describe(doc, clip)
    }

    /// The clip a track names, confined to the media directory (`None` for a still or a
    /// document without analyses).
    fn clip_path(
        &self,
        doc: &Accepted,
    ) -> Option<Result<std::path::PathBuf, crate::common::files::Confined>> {
        let first = doc.lighting.analyses.first()?;
        first.timing?;
        Some(match self.media() {
            Some(root) => crate::common::files::confine(root, &first.source),
            None => Err(crate::common::files::Confined::Outside(
                first.source.clone(),
            )),
        })
    }
}

fn describe(doc: &Accepted, clip: bool) -> Value {
    let l = &doc.lighting;
    let first = l.analyses.first();
    let timed = l.analyses.iter().any(|a| a.timing.is_some());
    let times: Vec<f64> = l
        .analyses
        .iter()
        .filter_map(|a| a.timing.map(|t| t.time))
        .collect();
    json!({
        "sequence": doc.sequence,
        "origin": match doc.origin {
            Origin::Bundled => "bundled".to_string(),
            Origin::Link => "link".to_string(),
            Origin::Still { still } => format!("still {still}"),
        },
        "summary": super::summary(l),
        "source": first.map(|a| a.source.clone()),
        "analyses": l.analyses.len(),
        "timed": timed,
        "start": times.first(),
        "end": times.last(),
        "cuts": l.cuts.iter().map(|c| c.time).collect::<Vec<_>>(),
        "clip": timed && clip,
        "first": first.map(describe_analysis),
    })
}

/// What the page shows of one analysis (a description's `first`, a rig answer's
/// `analysis`): θ with its confidence and the analyser's bars, β, the setup, the stencil,
/// the colour, the light read on the subject, and a track's time.
fn describe_analysis(a: &crate::protocol::Analysis) -> Value {
    json!({
        "time": a.timing.map(|t| t.time),
        "theta": a.direction.theta,
        "beta": a.direction.beta,
        "dominant": a.direction.dominant,
        "confidence": a.direction.confidence,
        // The analyser's cut-off for a dominant direction, the one the contact sheet
        // marks by (below it θ is not meaningful).
        "minConfidence": crate::analysis::MIN_CONFIDENCE,
        // Below this (above the cut-off) θ is a weak direction, marked uncertain too.
        "weakConfidence": crate::analysis::WEAK_CONFIDENCE,
        "entropy": a.entropy,
        "setup": a.setup,
        "setupText": setup_text(&a.setup),
        "threshold": a.stencil.threshold,
        "foreground": a.stencil.foreground,
        "average": a.colour.average.map(crate::common::colour::format_hex),
        "hues": a.colour.hues.iter().map(|h| json!({
            "degrees": h.degrees, "weight": h.weight
        })).collect::<Vec<_>>(),
        "width": a.width,
        "height": a.height,
        // The light read on the subject (docs/analysis.md): its box in input pixels.
        "light": a.light.as_ref().map(|l| json!({
            "theta": l.theta(),
            "offAxis": l.off_axis(),
            "keyFillRatio": l.key_fill_ratio,
            "kelvin": l.kelvin,
            "subject": {"x": l.subject.x, "y": l.subject.y, "w": l.subject.w, "h": l.subject.h},
        })),
    })
}

fn source_name(doc: &Accepted) -> String {
    match doc.origin {
        Origin::Bundled => crate::analysis::DEFAULT_STILL_NAME.to_string(),
        _ => doc.lighting.analyses.first().map_or_else(
            || format!("document {}", doc.sequence),
            |a| a.source.clone(),
        ),
    }
}

fn alternatives(doc: &RigDocument) -> usize {
    match &doc.content {
        crate::rig::RigContent::Alternatives(r) => r.len(),
        crate::rig::RigContent::Track(_) => 1,
    }
}

fn setup_text(setup: &crate::protocol::Setup) -> String {
    match setup {
        crate::protocol::Setup::ThreePoint { key_fill_ratio } => {
            format!("three-point {key_fill_ratio:.2}:1")
        }
        crate::protocol::Setup::CrossKeys => "cross keys".into(),
    }
}

/// The key's direction seen from the character, in the scene's frame: azimuth (degrees,
/// from +X towards -Z, i.e. counter-clockwise seen from above) and elevation.
fn key_direction(rig: &crate::rig::Rig) -> Value {
    let key = rig
        .lights
        .iter()
        .find(|l| matches!(l.role, crate::rig::Role::Key | crate::rig::Role::CrossKey));
    match key {
        Some(l) => {
            let d = l.position - l.target;
            let flat = (d.x * d.x + d.z * d.z).sqrt();
            json!({
                "azimuth": (-d.z).atan2(d.x).to_degrees().rem_euclid(360.0),
                "elevation": d.y.atan2(flat).to_degrees(),
            })
        }
        None => Value::Null,
    }
}

fn stem(name: &str) -> String {
    let base = std::path::Path::new(name)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    let base = base.rsplit(':').next().unwrap_or(base);
    clean_name(base)
}

/// A file name safe to report and to offer as a download: printable, no path, ≤ 100 chars.
fn clean_name(name: &str) -> String {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    let cleaned: String = base
        .chars()
        .filter(|c| !c.is_control() && *c != '"')
        .take(100)
        .collect();
    if cleaned.is_empty() {
        "still".into()
    } else {
        cleaned
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::geometry::Vec3;

    fn view(eye: [f64; 3], target: [f64; 3]) -> View {
        View {
            eye,
            target,
            up: y_up(),
            fov: 40.0,
            aspect: 4.0 / 3.0,
            size: 64,
        }
    }

    #[test]
    fn a_views_camera_puts_its_target_in_the_middle_and_mirrors_with_its_eye() {
        let v = view([2.0, 1.5, 4.0], [0.0, 1.0, 0.0]);
        let (w, h) = v.picture_size();
        assert_eq!((w, h), (64, 48));
        let cam = v.camera();
        let near = |(x, y): (f32, f32), (ex, ey): (f32, f32)| {
            assert!(
                (x - ex).abs() < 1e-3 && (y - ey).abs() < 1e-3,
                "({x}, {y}), expected ({ex}, {ey})"
            );
        };
        near(cam.project([0.0, 1.0, 0.0], w, h).unwrap(), (32.0, 24.0));
        // Upright: the picture's right is level, its up towards +Y.
        assert!(cam.right[1].abs() < 1e-6 && cam.up[1] > 0.0, "{cam:?}");
        // The field of view is vertical, in degrees: half of it above the target reaches
        // the top edge; the aspect's width of it reaches the right edge.
        let d = (4.0f32 + 0.25 + 16.0).sqrt() * (20.0f32).to_radians().tan();
        let at = |dir: [f32; 3], k: f32| [0.0 + dir[0] * k, 1.0 + dir[1] * k, dir[2] * k];
        near(cam.project(at(cam.up, d), w, h).unwrap(), (32.0, 0.0));
        near(
            cam.project(at(cam.right, d * 4.0 / 3.0), w, h).unwrap(),
            (64.0, 24.0),
        );
        // The eye mirrored in x = 0 mirrors the picture: a point and its mirror image land
        // on mirrored pixels.
        let mirrored = view([-2.0, 1.5, 4.0], [0.0, 1.0, 0.0]).camera();
        for p in [[0.3f32, 1.2, -0.5], [-0.7, 0.4, 0.9], [0.1, 2.0, 0.2]] {
            let (x, y) = cam.project(p, w, h).unwrap();
            let (mx, my) = mirrored.project([-p[0], p[1], p[2]], w, h).unwrap();
            near((mx, my), (w as f32 - x, y));
        }
    }

    #[test]
    fn the_view_camera_renders_where_it_is_placed() {
        let scene = crate::load_scene(None).unwrap();
        let cam = scene.scene.active_camera().unwrap();
        let forward = cam.rotation.rotate(Vec3::new(0.0, 0.0, -1.0));
        let up = cam.rotation.rotate(Vec3::new(0.0, 1.0, 0.0));
        let target = cam.position + forward * 3.0;
        let arr = |v: Vec3| [v.x, v.y, v.z];
        let at_scene_camera = View {
            eye: arr(cam.position),
            target: arr(target),
            up: arr(up),
            fov: cam.yfov,
            aspect: 16.0 / 9.0,
            size: 96,
        };
        at_scene_camera.check().unwrap();
        let options = crate::render::RenderOptions {
            width: 96,
            height: 54,
            samples: 1,
            adaptive: false,
            ambient: [1.0; 3],
            ..crate::render::RenderOptions::default()
        };
        let render = |camera: Option<&crate::render::Camera>| {
            crate::render_scene_from(&scene, None, camera, &options)
                .unwrap()
                .pixels
        };
        let scene_camera = render(None);
        // The mean difference relative to the mean level.
        let difference = |a: &[[f32; 3]], b: &[[f32; 3]]| {
            let level: f32 = a.iter().flatten().sum();
            let diff: f32 = a
                .iter()
                .flatten()
                .zip(b.iter().flatten())
                .map(|(x, y)| (x - y).abs())
                .sum();
            diff / level.max(1e-9)
        };
        assert!(
            scene_camera.iter().flatten().sum::<f32>() > 0.0,
            "the scene is lit"
        );
        // Placed at the scene camera, the view sees what the scene camera sees...
        let same = difference(&scene_camera, &render(Some(&at_scene_camera.camera())));
        assert!(
            same < 0.01,
            "the view at the scene camera differs by {same}"
        );
        // ... and from the other side of the target, something else.
        let behind = View {
            eye: arr(target * 2.0 - cam.position),
            ..at_scene_camera.clone()
        };
        let other = difference(&scene_camera, &render(Some(&behind.camera())));
        assert!(
            other > 0.2,
            "the view from the other side differs by only {other}"
        );
    }

    #[test]
    fn a_forged_view_is_refused_with_its_cause() {
        let ok = view([0.0, 1.0, 3.0], [0.0, 1.0, 0.0]);
        ok.check().unwrap();
        let cases = [
            (
                View {
                    eye: [f64::NAN, 1.0, 3.0],
                    ..ok.clone()
                },
                ViewError::NotFinite("eye"),
            ),
            (
                View {
                    target: ok.eye,
                    ..ok.clone()
                },
                ViewError::EyeAtTarget,
            ),
            (
                View {
                    up: [0.0; 3],
                    ..ok.clone()
                },
                ViewError::NoUp,
            ),
            (
                View {
                    fov: 0.0,
                    ..ok.clone()
                },
                ViewError::Fov(0.0),
            ),
            (
                View {
                    fov: f64::INFINITY,
                    ..ok.clone()
                },
                ViewError::NotFinite("fov"),
            ),
            (
                View {
                    aspect: 100.0,
                    ..ok.clone()
                },
                ViewError::Aspect(100.0),
            ),
            (
                View {
                    size: 100_000,
                    ..ok.clone()
                },
                ViewError::Size(100_000),
            ),
            (
                View {
                    eye: [1e9, 0.0, 0.0],
                    ..ok.clone()
                },
                ViewError::TooFar { what: "eye" },
            ),
        ];
        for (v, cause) in cases {
            assert_eq!(v.check(), Err(cause));
        }
        // A null (JSON's NaN) is read as not finite, a missing view and a wrong shape each
        // say so.
        let request = |view: Value| RigRequest {
            view: Some(view),
            ..RigRequest::default()
        };
        let null = json!({"eye": [0, null, 3], "target": [0, 1, 0], "fov": 40, "aspect": 1.5});
        assert_eq!(
            View::from_request(&request(null)),
            Err(ViewError::NotFinite("eye"))
        );
        assert_eq!(
            View::from_request(&RigRequest::default()),
            Err(ViewError::Missing)
        );
        let shape = json!({"eye": [0, 1], "target": [0, 1, 0], "fov": 40, "aspect": 1.5});
        assert!(matches!(
            View::from_request(&request(shape)),
            Err(ViewError::Malformed(_))
        ));
        let portrait = View {
            aspect: 0.5,
            size: 1920,
            ..ok
        };
        assert_eq!(portrait.picture_size(), (960, 1920));
    }
}
