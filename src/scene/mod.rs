//! The 3-D scene the SPICE core lights: objects named by the paper's prefix convention
//! (Table 3), their attributes (Table 4) and the storyboard parameters (Tables 6 and 11).
//!
//! Everything here is in the internal frame (right-handed, +Y up, metres; see
//! [`crate::common::geometry`]). Readers convert from each file format's own convention.

use crate::common::geometry::{Aabb, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Object kinds of SPICE Table 3, with their name prefixes and tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ObjectKind {
    /// `char_`, tag `Character`.
    Character,
    /// `supp_`, tag `Support`.
    Support,
    /// `cam_`, tag `Camera`.
    Camera,
    /// `lgt_`, tag `Light`.
    Light,
    /// `pln_`, tag `Plane`.
    Plane,
    /// `ui_`, tag `UI` (ignored by lighting).
    Ui,
}

/// Surface parameters of the bounce FIS (SPICE Table 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    /// Grey level of the surface colour, 0 (black) to 255 (white).
    pub colour: f64,
    /// Gloss level, 0-100.
    pub gloss: f64,
    /// Smoothness level, 0-100.
    pub smoothness: f64,
}

/// A character, support or plane: a box with a pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Object name, with its Table 3 prefix when the kind comes from the name (`char_bust`).
    pub name: String,
    /// Which of Table 3's kinds the object is (character, support or plane).
    pub kind: ObjectKind,
    /// Centre of the box.
    pub position: Vec3,
    /// Orientation: turns the box's local axes into the internal frame.
    pub rotation: Quat,
    /// Full extent of the box along its local axes (metres).
    pub dimension: Vec3,
    /// Surface parameters; `None` uses the scene's default surface.
    pub surface: Option<Surface>,
    /// Characters only: emotion 0 (very sad/angry) to 100 (very happy/calm).
    pub emotion: Option<f64>,
}

impl Body {
    /// World-space axis-aligned bounds of the (possibly rotated) box.
    pub fn bounds(&self) -> Aabb {
        let h = self.dimension * 0.5;
        let mut min = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut max = -min;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let c = self.position
                        + self
                            .rotation
                            .rotate(Vec3::new(h.x * sx, h.y * sy, h.z * sz));
                    min = min.min(c);
                    max = max.max(c);
                }
            }
        }
        Aabb { min, max }
    }
}

/// A light already in the scene (`lgt_`), or one the rig adds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneLight {
    /// Object name (`lgt_...` for the scene's own lights).
    pub name: String,
    /// Directional, point or spot.
    pub kind: LightKind,
    /// Where the light sits, metres in the internal frame (ignored for a directional light's
    /// illumination).
    pub position: Vec3,
    /// The light shines down its local -Z.
    pub rotation: Quat,
    /// Unity intensity units (the paper's); see `docs/rig.md` for conversions.
    pub intensity: f64,
    /// Linear RGB, each in [0, 1].
    pub colour: [f64; 3],
    /// Point and spot only (metres).
    pub range: Option<f64>,
    /// Spot only: full cone angle in degrees (Unity's spotAngle).
    pub spot_angle: Option<f64>,
}

/// A camera (`cam_`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Object name (`cam_...`).
    pub name: String,
    /// Where the camera's eye is, metres in the internal frame.
    pub position: Vec3,
    /// The camera looks down its local -Z.
    pub rotation: Quat,
    /// Vertical field of view, degrees.
    pub yfov: f64,
    /// True for the one camera the scene is lit for.
    pub active: bool,
}

/// Storyboard parameters recorded by the paper's Parameter Extractor (SPICE Table 11).
/// `None` means "derive from the geometry" (see `docs/scene.md`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Storyboard {
    /// 0 (very quiet) to 100 (very crowded).
    pub situation: Option<f64>,
    /// 0 (bird view) to 100 (worm view).
    pub point_of_view: Option<f64>,
    /// 0 (extreme long shot) to 100 (extreme close-up).
    pub camera_distance: Option<f64>,
    /// 0 (very dark) to 100 (very bright).
    pub current_intensity: Option<f64>,
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The name the file gives the scene (the XML `<Scene name>`, the glTF scene's name, else
    /// the caller's fallback); may be empty.
    pub name: String,
    /// Characters, supports and planes.
    pub bodies: Vec<Body>,
    /// Every camera; exactly one is active.
    pub cameras: Vec<Camera>,
    /// Lights already in the scene (`lgt_`); the rig's lights are added beside them.
    pub lights: Vec<SceneLight>,
    /// Storyboard parameters as given; `None` ones are derived from the geometry.
    pub storyboard: Storyboard,
    /// Surface used for bodies that do not name one.
    pub default_surface: Surface,
}

impl Scene {
    /// The bodies that are characters (Table 3's `char_`), in scene order.
    pub fn characters(&self) -> impl Iterator<Item = &Body> {
        self.bodies
            .iter()
            .filter(|b| b.kind == ObjectKind::Character)
    }
    /// The camera marked active, if any (a checked scene has exactly one).
    pub fn active_camera(&self) -> Option<&Camera> {
        self.cameras.iter().find(|c| c.active)
    }
}

mod derive;
pub mod gltf;
pub mod unity;
pub mod xml;

pub use crate::common::light_kind::LightKind;
pub use derive::{
    camera_distance_from_geometry, camera_distance_from_ratio, point_of_view_from_pitch,
    shot_size_name, shot_size_value, ShotSize, SHOT_SIZES,
};
pub use xml::{from_xml_str, to_xml_string};

use std::path::Path;

/// The bundled default scene: the room with a bust of `fixtures/scenes/default-set/`
/// (`default-set.glb`, no lights of its own; made by `make_default_set.py` there).
pub const DEFAULT_SCENE_GLB: &[u8] =
    include_bytes!("../../fixtures/scenes/default-set/default-set.glb");
/// The name under which the bundled default scene is reported.
pub const DEFAULT_SCENE_NAME: &str = "builtin:default-set";
/// The bundled Cornell box (`fixtures/scenes/cornell-box.xml`), a fixture of boxes with a
/// box for a character: the scene SPICE's paper places its lights in.
pub const CORNELL_BOX_XML: &str = include_str!("../../fixtures/scenes/cornell-box.xml");

/// Everything that can go wrong reading or checking a scene. The Display is the cause only;
/// the CLI prefixes the file name.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The bytes are neither native scene XML, glTF 2.0 JSON nor GLB.
    #[error("not a scene: expected native scene XML, glTF 2.0 JSON or a GLB file")]
    UnknownFormat,
    /// Malformed or invalid native scene XML, with the 1-based line of the fault.
    #[error("line {line}: {message}")]
    Xml {
        /// 1-based line of the fault.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// Malformed or unusable glTF: `path` is a JSON path (`nodes[3]`) or node name.
    #[error("{path}: {message}")]
    Gltf {
        /// JSON path (`nodes[3]`) or node name of the fault.
        path: String,
        /// What is wrong there.
        message: String,
    },
    /// No camera is active; the text says whether there is no camera at all or none is marked
    /// active.
    #[error("no active camera: {0}")]
    NoActiveCamera(String),
    /// More than one camera is marked active; their names.
    #[error("several active cameras ({}): mark exactly one active", .0.join(", "))]
    SeveralActiveCameras(Vec<String>),
    /// The scene has no character (`char_` name or `Character` tag) to light.
    #[error("no character: name an object char_... or tag it Character")]
    NoCharacter,
    /// A NaN or infinite number. `at` is a line (`line 12`), a glTF path or an object name.
    #[error("{at}: {field} is not a finite number ({value})")]
    NonFinite {
        /// Where: a line (`line 12`), a glTF path or an object name.
        at: String,
        /// The attribute or field that holds the number.
        field: String,
        /// The offending value as text (`NaN`, `inf`, ...).
        value: String,
    },
    /// A number outside its allowed range (a storyboard value outside 0..100, a grey level outside
    /// 0..255, a zero-length quaternion, ...).
    #[error("{at}: {field} = {value} is outside {min}..{max}")]
    OutOfRange {
        /// Where: a line, a glTF path, an object name or `storyboard`.
        at: String,
        /// The attribute or field that holds the number.
        field: String,
        /// The number found.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
}

impl ObjectKind {
    /// Every kind, in Table 3 order.
    pub const ALL: [ObjectKind; 6] = [
        ObjectKind::Character,
        ObjectKind::Support,
        ObjectKind::Camera,
        ObjectKind::Light,
        ObjectKind::Plane,
        ObjectKind::Ui,
    ];

    /// Name prefix of SPICE Table 3.
    pub fn prefix(self) -> &'static str {
        match self {
            ObjectKind::Character => "char_",
            ObjectKind::Support => "supp_",
            ObjectKind::Camera => "cam_",
            ObjectKind::Light => "lgt_",
            ObjectKind::Plane => "pln_",
            ObjectKind::Ui => "ui_",
        }
    }

    /// Tag name of SPICE Table 3.
    pub fn tag(self) -> &'static str {
        match self {
            ObjectKind::Character => "Character",
            ObjectKind::Support => "Support",
            ObjectKind::Camera => "Camera",
            ObjectKind::Light => "Light",
            ObjectKind::Plane => "Plane",
            ObjectKind::Ui => "UI",
        }
    }

    /// The kind a name's prefix gives (case-sensitive, as Unity names are).
    pub fn from_name(name: &str) -> Option<ObjectKind> {
        ObjectKind::ALL
            .into_iter()
            .find(|k| name.starts_with(k.prefix()))
    }

    /// The kind a tag names (case-insensitive).
    pub fn from_tag(tag: &str) -> Option<ObjectKind> {
        ObjectKind::ALL
            .into_iter()
            .find(|k| k.tag().eq_ignore_ascii_case(tag))
    }
}

impl Storyboard {
    /// The scene-level values with the names the file formats use (`situation`,
    /// `pointOfView`, `cameraDistance`, `currentIntensity`).
    pub fn named_values(&self) -> [(&'static str, Option<f64>); 4] {
        [
            ("situation", self.situation),
            ("pointOfView", self.point_of_view),
            ("cameraDistance", self.camera_distance),
            ("currentIntensity", self.current_intensity),
        ]
    }
}

impl Default for Surface {
    /// A mid-grey, fairly dull, neutral surface (used when a scene names none).
    fn default() -> Self {
        Surface {
            colour: 128.0,
            gloss: 30.0,
            smoothness: 50.0,
        }
    }
}

/// Read a scene from a file, choosing the reader by content (not extension): native scene
/// XML (`<`), glTF JSON (`{`) or GLB (magic `glTF`). External glTF buffers are resolved
/// relative to the file. The scene is validated ([`Scene::validate`]).
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    read(path).map(|(scene, _)| scene)
}

/// [`load`], keeping the glTF file itself when the scene is one (for writing a rig back
/// into it).
pub fn read(path: &Path) -> Result<(Scene, Option<gltf::GltfFile>), SceneError> {
    let bytes = std::fs::read(path)?;
    let fallback_name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    read_bytes(&bytes, path.parent(), &fallback_name)
}

/// Read a scene from bytes in any supported format. `base` resolves external glTF buffers;
/// `fallback_name` names the scene when the file does not.
pub fn from_bytes(
    bytes: &[u8],
    base: Option<&Path>,
    fallback_name: &str,
) -> Result<Scene, SceneError> {
    read_bytes(bytes, base, fallback_name).map(|(scene, _)| scene)
}

fn read_bytes(
    bytes: &[u8],
    base: Option<&Path>,
    fallback_name: &str,
) -> Result<(Scene, Option<gltf::GltfFile>), SceneError> {
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let first = body.iter().find(|b| !b.is_ascii_whitespace()).copied();
    if body.starts_with(b"glTF") || first == Some(b'{') {
        let file = gltf::GltfFile::from_slice(bytes, base)?;
        let mut scene = gltf::from_file(&file, fallback_name)?;
        join_character_parts(&mut scene);
        Ok((scene, Some(file)))
    } else if first == Some(b'<') {
        let text = std::str::from_utf8(body).map_err(|e| {
            let line = crate::common::xmldom::line_of(
                &String::from_utf8_lossy(&body[..e.valid_up_to()]),
                e.valid_up_to(),
            );
            SceneError::Xml {
                line,
                message: "the file is not valid UTF-8".into(),
            }
        })?;
        let mut scene = from_xml_str(text)?;
        if scene.name.is_empty() {
            scene.name = fallback_name.to_string();
        }
        join_character_parts(&mut scene);
        Ok((scene, None))
    } else {
        Err(SceneError::UnknownFormat)
    }
}

/// Characters by name (`docs/scene.md`, "Characters"): a character whose name extends
/// another character's name by `_` and more (`char_hero_body` beside `char_hero`) is part
/// of that character, not a second one; its box joins the owner's (the world-axis box
/// around both). The owner is the longest such name, so `char_hero_body_arm` joins
/// `char_hero_body`, which joins `char_hero`. (A glTF node's children are part of it
/// already: a prefixed node takes in its whole subtree.)
pub fn join_character_parts(scene: &mut Scene) {
    loop {
        let chars: Vec<(usize, String)> = scene
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.kind == ObjectKind::Character)
            .map(|(i, b)| (i, b.name.clone()))
            .collect();
        // The longest part name with an owner first, and its longest owner.
        let part = chars
            .iter()
            .filter_map(|(i, name)| {
                chars
                    .iter()
                    .filter(|(j, owner)| {
                        j != i
                            && name.len() > owner.len() + 1
                            && name.starts_with(owner.as_str())
                            && name.as_bytes()[owner.len()] == b'_'
                    })
                    .max_by_key(|(_, owner)| owner.len())
                    .map(|(j, _)| (*i, *j, name.len()))
            })
            .max_by_key(|&(_, _, len)| len);
        let Some((i, j, _)) = part else { return };
        let joined = scene.bodies[j].bounds().union(&scene.bodies[i].bounds());
        let owner = &mut scene.bodies[j];
        owner.position = (joined.min + joined.max) * 0.5;
        owner.dimension = joined.max - joined.min;
        owner.rotation = Quat::IDENTITY;
        scene.bodies.remove(i);
    }
}

/// The bundled default scene ([`DEFAULT_SCENE_GLB`]) and its glTF document, which
/// `elum rig` writes the rig into when no scene is given.
pub fn default_scene_file() -> (Scene, gltf::GltfFile) {
    // The bundled file is tested to parse and validate (tests/suite/scene/fixtures.rs and the
    // unit test below), so failing here is a build defect, not a user error.
    let read = gltf::GltfFile::from_slice(DEFAULT_SCENE_GLB, None)
        .and_then(|f| Ok((gltf::from_file(&f, DEFAULT_SCENE_NAME)?, f)));
    match read {
        Ok(both) => both,
        Err(e) => unreachable!("bundled default scene is invalid: {e}"),
    }
}

/// The bundled default scene ([`DEFAULT_SCENE_GLB`]): a room with a bust, `char_bust`.
pub fn default_scene() -> Scene {
    default_scene_file().0
}

/// The bundled Cornell box, parsed from [`CORNELL_BOX_XML`].
pub fn cornell_box() -> Scene {
    match from_xml_str(CORNELL_BOX_XML) {
        Ok(s) => s,
        Err(e) => unreachable!("bundled Cornell box is invalid: {e}"),
    }
}

fn check_finite(at: &str, field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::NonFinite {
            at: at.to_string(),
            field: field.to_string(),
            value: v.to_string(),
        })
    }
}

/// Largest coordinate or size accepted, in metres: a scene larger than 2000 km is a unit
/// or data error, and the placement grid could not cover it.
pub const MAX_EXTENT: f64 = 1e6;

fn check_vec(at: &str, field: &str, v: Vec3) -> Result<(), SceneError> {
    for (axis, c) in [("x", v.x), ("y", v.y), ("z", v.z)] {
        check_range(at, &format!("{field}.{axis}"), c, -MAX_EXTENT, MAX_EXTENT)?;
    }
    Ok(())
}

fn check_quat(at: &str, field: &str, q: Quat) -> Result<(), SceneError> {
    for (c, v) in [("x", q.x), ("y", q.y), ("z", q.z), ("w", q.w)] {
        check_finite(at, &format!("{field}.{c}"), v)?;
    }
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    check_range(
        at,
        &format!("{field} (quaternion length)"),
        n,
        1e-6,
        f64::MAX,
    )
}

fn check_range(at: &str, field: &str, v: f64, min: f64, max: f64) -> Result<(), SceneError> {
    check_finite(at, field, v)?;
    if v < min || v > max {
        return Err(SceneError::OutOfRange {
            at: at.to_string(),
            field: field.to_string(),
            value: v,
            min,
            max,
        });
    }
    Ok(())
}

fn check_surface(at: &str, s: &Surface) -> Result<(), SceneError> {
    check_range(at, "surface colour", s.colour, 0.0, 255.0)?;
    check_range(at, "surface gloss", s.gloss, 0.0, 100.0)?;
    check_range(at, "surface smoothness", s.smoothness, 0.0, 100.0)
}

impl Scene {
    /// Check that the scene can be lit: exactly one active camera, at least one character,
    /// every number finite and every storyboard, surface and light value in its range.
    pub fn validate(&self) -> Result<(), SceneError> {
        for b in &self.bodies {
            let at = b.name.as_str();
            check_vec(at, "position", b.position)?;
            check_quat(at, "rotation", b.rotation)?;
            for (axis, v) in [
                ("x", b.dimension.x),
                ("y", b.dimension.y),
                ("z", b.dimension.z),
            ] {
                check_range(at, &format!("dimension.{axis}"), v, 0.0, MAX_EXTENT)?;
            }
            if let Some(s) = &b.surface {
                check_surface(at, s)?;
            }
            if let Some(e) = b.emotion {
                check_range(at, "emotion", e, 0.0, 100.0)?;
            }
        }
        for c in &self.cameras {
            let at = c.name.as_str();
            check_vec(at, "position", c.position)?;
            check_quat(at, "rotation", c.rotation)?;
            check_range(at, "field of view", c.yfov, 1e-3, 179.0)?;
        }
        for l in &self.lights {
            let at = l.name.as_str();
            check_vec(at, "position", l.position)?;
            check_quat(at, "rotation", l.rotation)?;
            check_range(at, "intensity", l.intensity, 0.0, f64::MAX)?;
            for (c, v) in ["red", "green", "blue"].iter().zip(l.colour) {
                check_range(at, &format!("colour {c}"), v, 0.0, f64::MAX)?;
            }
            if let Some(r) = l.range {
                check_range(at, "range", r, 1e-9, f64::MAX)?;
            }
            if let Some(a) = l.spot_angle {
                check_range(at, "spot angle", a, 1e-6, 180.0)?;
            }
        }
        check_surface("default surface", &self.default_surface)?;
        for (field, v) in self.storyboard.named_values() {
            if let Some(v) = v {
                check_range("storyboard", field, v, 0.0, 100.0)?;
            }
        }
        let active: Vec<String> = self
            .cameras
            .iter()
            .filter(|c| c.active)
            .map(|c| c.name.clone())
            .collect();
        match active.len() {
            0 if self.cameras.is_empty() => {
                return Err(SceneError::NoActiveCamera(
                    "the scene has no camera (cam_...)".into(),
                ))
            }
            0 => {
                return Err(SceneError::NoActiveCamera(
                    "no camera is marked active=\"true\"".into(),
                ))
            }
            1 => {}
            _ => return Err(SceneError::SeveralActiveCameras(active)),
        }
        if self.characters().next().is_none() {
            return Err(SceneError::NoCharacter);
        }
        Ok(())
    }

    /// The room the lights may go in: the box around the planes (`pln_`) when there are any,
    /// else around every body, camera and light. An empty scene gives a zero box at the
    /// origin.
    pub fn bounds(&self) -> Aabb {
        let planes: Vec<Aabb> = self
            .bodies
            .iter()
            .filter(|b| b.kind == ObjectKind::Plane)
            .map(Body::bounds)
            .collect();
        let boxes: Vec<Aabb> = if planes.is_empty() {
            self.bodies
                .iter()
                .map(Body::bounds)
                .chain(self.cameras.iter().map(|c| Aabb {
                    min: c.position,
                    max: c.position,
                }))
                .chain(self.lights.iter().map(|l| Aabb {
                    min: l.position,
                    max: l.position,
                }))
                .collect()
        } else {
            planes
        };
        boxes
            .iter()
            .copied()
            .reduce(|a, b| a.union(&b))
            .unwrap_or(Aabb {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
            })
    }

    /// The main character: the first `char_` object in file order.
    pub fn main_character(&self) -> Option<&Body> {
        self.characters().next()
    }

    /// The storyboard with `camera_distance` and `point_of_view` derived from the geometry
    /// when the file leaves them out (the active camera and the main character; see
    /// `docs/scene.md`). `situation` and `current_intensity` are left as they are.
    pub fn derived_storyboard(&self) -> Storyboard {
        match self.main_character() {
            Some(ch) => self.derived_storyboard_for(ch),
            None => {
                let mut sb = self.storyboard;
                if let (None, Some(cam)) = (sb.point_of_view, self.active_camera()) {
                    sb.point_of_view = Some(point_of_view_from_pitch(cam));
                }
                sb
            }
        }
    }

    /// As [`Scene::derived_storyboard`], with the camera distance measured to `character`
    /// (SPICE decides the needed light per character).
    pub fn derived_storyboard_for(&self, character: &Body) -> Storyboard {
        let mut sb = self.storyboard;
        if let Some(cam) = self.active_camera() {
            if sb.point_of_view.is_none() {
                sb.point_of_view = Some(point_of_view_from_pitch(cam));
            }
            if sb.camera_distance.is_none() {
                sb.camera_distance = Some(camera_distance_from_geometry(cam, character));
            }
        }
        sb
    }
}

#[cfg(test)]
mod tests {
    fn char_body(name: &str, at: Vec3, size: f64) -> Body {
        Body {
            name: name.into(),
            kind: ObjectKind::Character,
            position: at,
            rotation: Quat::IDENTITY,
            dimension: Vec3::new(size, size, size),
            surface: None,
            emotion: None,
        }
    }

    #[test]
    fn a_name_that_extends_a_characters_is_part_of_it() {
        let mut s = cornell_box();
        s.bodies.retain(|b| b.kind != ObjectKind::Character);
        s.bodies
            .push(char_body("char_hero", Vec3::new(0.0, 1.5, 0.0), 0.2));
        s.bodies
            .push(char_body("char_hero_body", Vec3::new(0.0, 0.5, 0.0), 1.0));
        s.bodies.push(char_body(
            "char_hero_body_arm",
            Vec3::new(0.8, 0.6, 0.0),
            0.2,
        ));
        s.bodies
            .push(char_body("char_heroine", Vec3::new(2.0, 1.0, 0.0), 0.4));
        s.bodies
            .push(char_body("char_hero_", Vec3::new(-2.0, 1.0, 0.0), 0.4));
        join_character_parts(&mut s);
        let names: Vec<&str> = s.characters().map(|b| b.name.as_str()).collect();
        // char_heroine does not extend char_hero; "char_hero_" has nothing after the "_".
        assert_eq!(names, ["char_hero", "char_heroine", "char_hero_"]);
        let hero = s.characters().next().unwrap().bounds();
        // The arm (x up to 0.9), the body (y from 0) and the head (y up to 1.6), joined.
        assert!(
            (hero.min.y - 0.0).abs() < 1e-12 && (hero.max.y - 1.6).abs() < 1e-12,
            "{hero:?}"
        );
        assert!(
            (hero.max.x - 0.9).abs() < 1e-12 && (hero.min.x + 0.5).abs() < 1e-12,
            "{hero:?}"
        );
    }

    use super::*;

    #[test]
    fn default_scene_parses_and_validates() {
        let (s, file) = default_scene_file();
        s.validate().unwrap();
        assert_eq!(
            s.main_character().map(|b| b.name.as_str()),
            Some("char_bust")
        );
        assert!(file.bin.is_some(), "a GLB with its binary chunk");
    }

    #[test]
    fn cornell_box_parses_and_validates() {
        let s = cornell_box();
        s.validate().unwrap();
        assert_eq!(
            s.bodies
                .iter()
                .filter(|b| b.kind == ObjectKind::Plane)
                .count(),
            5
        );
        assert_eq!(s.characters().count(), 1);
        assert_eq!(s.lights.len(), 1);
    }

    #[test]
    fn prefixes_and_tags() {
        assert_eq!(
            ObjectKind::from_name("char_boy"),
            Some(ObjectKind::Character)
        );
        assert_eq!(
            ObjectKind::from_name("supp_mushroom"),
            Some(ObjectKind::Support)
        );
        assert_eq!(ObjectKind::from_name("Char_boy"), None);
        assert_eq!(ObjectKind::from_tag("ui"), Some(ObjectKind::Ui));
        for k in ObjectKind::ALL {
            assert_eq!(ObjectKind::from_tag(k.tag()), Some(k));
            assert_eq!(ObjectKind::from_name(&format!("{}x", k.prefix())), Some(k));
        }
    }
}
