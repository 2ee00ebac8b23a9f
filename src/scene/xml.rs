//! The native scene XML (format documented in `docs/scene.md`).
//!
//! The file is in **Unity's convention** (left-handed, +Y up, metres, Euler angles in
//! degrees applied Z, X, Y), as the SPICE paper's numbers are. The reader converts to the
//! internal right-handed frame ([`super::unity`]); the writer converts back.
//!
//! ```xml
//! <Scene name="..." version="1" convention="unity">
//!   <Storyboard situation="50" pointOfView="40" cameraDistance="45" currentIntensity="30"/>
//!   <DefaultSurface colour="128" gloss="30" smoothness="50"/>
//!   <Object name="char_boy" emotion="55"> <Position x= y= z=/> <Rotation .../>
//!     <Dimension .../> <Surface colour= gloss= smoothness=/> </Object>
//!   <Object name="cam_main" active="true" fieldOfView="60"> ... </Object>
//!   <Object name="lgt_top" type="point" intensity="8" range="10" spotAngle="30">
//!     <Position .../> <Rotation .../> <Colour r= g= b=/> </Object>
//! </Scene>
//! ```

use super::unity;
use super::{
    Body, Camera, LightKind, ObjectKind, Scene, SceneError, SceneLight, Storyboard, Surface,
};
use crate::common::geometry::{Quat, Vec3};
use crate::common::xmldom::{self, AttrError, Element};
use std::fmt::Write as _;

/// The format version this reader and writer speak.
pub const SCENE_XML_VERSION: &str = "1";

/// Unity's default range in metres for a point or spot light that does not state one.
pub const DEFAULT_RANGE: f64 = 10.0;
/// Unity's default spot cone, full angle in degrees, for a spot light that does not state one.
pub const DEFAULT_SPOT_ANGLE: f64 = 30.0;
/// Default vertical field of view in degrees (Unity's) for a camera that does not state one.
pub const DEFAULT_YFOV: f64 = 60.0;

fn err(line: usize, message: impl Into<String>) -> SceneError {
    SceneError::Xml {
        line,
        message: message.into(),
    }
}

impl From<xmldom::SyntaxError> for SceneError {
    fn from(e: xmldom::SyntaxError) -> Self {
        err(e.line, e.message)
    }
}

impl From<AttrError> for SceneError {
    fn from(e: AttrError) -> Self {
        match e {
            AttrError::Syntax(e) => e.into(),
            AttrError::NonFinite { line, field, value } => SceneError::NonFinite {
                at: format!("line {line}"),
                field,
                value,
            },
        }
    }
}

fn check_attrs(el: &Element, allowed: &[&str]) -> Result<(), SceneError> {
    Ok(el.check_attrs(allowed)?)
}

fn number(el: &Element, key: &str) -> Result<Option<f64>, SceneError> {
    Ok(el.number(key)?)
}

fn required(el: &Element, key: &str) -> Result<f64, SceneError> {
    Ok(el.required(key)?)
}

fn boolean(el: &Element, key: &str) -> Result<Option<bool>, SceneError> {
    match el.attr(key).map(str::trim) {
        None => Ok(None),
        Some("true" | "1") => Ok(Some(true)),
        Some("false" | "0") => Ok(Some(false)),
        Some(other) => Err(err(
            el.line(),
            format!("<{}> {key}=\"{other}\" is not true or false", el.name()),
        )),
    }
}

fn xyz(el: &Element) -> Result<Vec3, SceneError> {
    Ok(el.xyz()?)
}

fn surface(el: &Element) -> Result<Surface, SceneError> {
    check_attrs(el, &["colour", "gloss", "smoothness"])?;
    Ok(Surface {
        colour: required(el, "colour")?,
        gloss: required(el, "gloss")?,
        smoothness: required(el, "smoothness")?,
    })
}

fn colour(el: &Element) -> Result<[f64; 3], SceneError> {
    check_attrs(el, &["r", "g", "b", "hex"])?;
    if let Some(hex) = el.attr("hex") {
        if el.attr("r").is_some() || el.attr("g").is_some() || el.attr("b").is_some() {
            return Err(err(el.line(), "<Colour> has both hex and r/g/b"));
        }
        let digits = hex.trim().trim_start_matches('#');
        return crate::common::colour::parse_hex_digits(digits)
            .map(crate::common::colour::rgb8_to_linear)
            .ok_or_else(|| err(el.line(), format!("<Colour hex=\"{hex}\"> is not #RRGGBB")));
    }
    Ok([required(el, "r")?, required(el, "g")?, required(el, "b")?])
}

struct Pose {
    position: Vec3,
    rotation: Quat,
    dimension: Option<Vec3>,
    surface: Option<Surface>,
    colour: Option<[f64; 3]>,
}

fn pose(obj: &Element, allowed_children: &[&str]) -> Result<Pose, SceneError> {
    let mut position = None;
    let mut rotation = None;
    let mut dimension = None;
    let mut surf = None;
    let mut col = None;
    for c in obj.children() {
        let c = &c;
        if !allowed_children.contains(&c.name()) {
            return Err(err(
                c.line(),
                format!(
                    "unexpected <{}> in object (allowed: {})",
                    c.name(),
                    allowed_children.join(", ")
                ),
            ));
        }
        let dup = match c.name() {
            "Position" => position.replace(xyz(c)?).is_some(),
            "Rotation" => rotation.replace(xyz(c)?).is_some(),
            "Dimension" => dimension.replace(xyz(c)?).is_some(),
            "Surface" => surf.replace(surface(c)?).is_some(),
            "Colour" => col.replace(colour(c)?).is_some(),
            _ => false,
        };
        if dup {
            return Err(err(
                c.line(),
                format!("second <{}> in one object", c.name()),
            ));
        }
    }
    let position = position.ok_or_else(|| err(obj.line(), "object has no <Position>"))?;
    Ok(Pose {
        position: unity::position_from_unity(position),
        rotation: rotation
            .map(unity::rotation_from_unity_euler)
            .unwrap_or(Quat::IDENTITY),
        dimension,
        surface: surf,
        colour: col,
    })
}

fn light_kind(el: &Element) -> Result<LightKind, SceneError> {
    match el.attr("type") {
        Some(t) => LightKind::parse(t).ok_or_else(|| {
            err(
                el.line(),
                format!("light type \"{t}\" is not directional, point or spot"),
            )
        }),
        None => Err(err(
            el.line(),
            "light has no type (directional, point or spot)",
        )),
    }
}

/// Parse native scene XML into a validated scene (internal frame).
///
/// Errors: syntax and structure errors carry the line ([`SceneError::Xml`]); NaN or
/// infinite numbers give [`SceneError::NonFinite`] with the line; then
/// [`Scene::validate`] runs. A single camera with no `active` attribute counts as active.
pub fn from_xml_str(text: &str) -> Result<Scene, SceneError> {
    let doc = xmldom::parse(text)?;
    let root = doc.root();
    check_root(&root)?;
    let mut reading = Reading {
        scene: Scene {
            name: root.attr("name").unwrap_or_default().to_string(),
            bodies: Vec::new(),
            cameras: Vec::new(),
            lights: Vec::new(),
            storyboard: Storyboard::default(),
            default_surface: Surface::default(),
        },
        seen_storyboard: false,
        seen_surface: false,
        camera_pov: Vec::new(),
        any_active_attr: false,
    };
    for el in root.children() {
        reading.element(&el)?;
    }
    let scene = reading.finish();
    scene.validate()?;
    Ok(scene)
}

/// `<Scene name= version="1" convention="unity">`: the root, its version and convention.
fn check_root(root: &Element) -> Result<(), SceneError> {
    if root.name() != "Scene" {
        return Err(err(
            root.line(),
            format!("root element is <{}>, expected <Scene>", root.name()),
        ));
    }
    check_attrs(root, &["name", "version", "convention"])?;
    if let Some(v) = root.attr("version") {
        if v.trim() != SCENE_XML_VERSION {
            return Err(err(
                root.line(),
                format!("scene XML version {v} is not supported (this build reads version {SCENE_XML_VERSION})"),
            ));
        }
    }
    if let Some(c) = root.attr("convention") {
        if !c.trim().eq_ignore_ascii_case("unity") {
            return Err(err(
                root.line(),
                format!("convention \"{c}\" is not supported: scene XML is in Unity's convention (convention=\"unity\")"),
            ));
        }
    }
    Ok(())
}

/// The scene as its children are read, and what the end needs to settle.
struct Reading {
    scene: Scene,
    seen_storyboard: bool,
    seen_surface: bool,
    /// (active, pointOfView) of the cameras that give one.
    camera_pov: Vec<(bool, f64)>,
    /// Whether any camera states `active`.
    any_active_attr: bool,
}

impl Reading {
    /// One child of `<Scene>`.
    fn element(&mut self, el: &Element) -> Result<(), SceneError> {
        match el.name() {
            "Storyboard" => {
                if std::mem::replace(&mut self.seen_storyboard, true) {
                    return Err(err(el.line(), "second <Storyboard>"));
                }
                self.scene.storyboard = storyboard(el)?;
            }
            "DefaultSurface" => {
                if std::mem::replace(&mut self.seen_surface, true) {
                    return Err(err(el.line(), "second <DefaultSurface>"));
                }
                self.scene.default_surface = surface(el)?;
            }
            "Object" => self.object(el)?,
            other => {
                return Err(err(
                    el.line(),
                    format!(
                        "unexpected <{other}> in <Scene> (Storyboard, DefaultSurface or Object)"
                    ),
                ))
            }
        }
        Ok(())
    }

    /// `<Object>`: a body, a camera or a light by its tag or Table 3 name prefix (UI objects
    /// are skipped). Structure errors name the object.
    fn object(&mut self, el: &Element) -> Result<(), SceneError> {
        let name = el
            .attr("name")
            .ok_or_else(|| err(el.line(), "<Object> has no name"))?
            .to_string();
        let kind = object_kind(el, &name)?;
        let at = |e: SceneError| match e {
            SceneError::Xml { line, message } => SceneError::Xml {
                line,
                message: format!("'{name}': {message}"),
            },
            other => other,
        };
        match kind {
            // Interface objects take no part in lighting (Table 3): skipped.
            ObjectKind::Ui => {}
            ObjectKind::Character | ObjectKind::Support | ObjectKind::Plane => {
                let b = body(el, name.clone(), kind, at)?;
                self.scene.bodies.push(b);
            }
            ObjectKind::Camera => {
                check_attrs(el, &["name", "tag", "active", "fieldOfView", "pointOfView"])
                    .map_err(at)?;
                let p = pose(el, &["Position", "Rotation"]).map_err(at)?;
                let active = boolean(el, "active")?;
                self.any_active_attr |= active.is_some();
                let yfov = number(el, "fieldOfView")?.unwrap_or(DEFAULT_YFOV);
                let active = active.unwrap_or(false);
                if let Some(pov) = number(el, "pointOfView")? {
                    self.camera_pov.push((active, pov));
                }
                self.scene.cameras.push(Camera {
                    name,
                    position: p.position,
                    rotation: p.rotation,
                    yfov,
                    active,
                });
            }
            ObjectKind::Light => {
                let l = light(el, name.clone(), at)?;
                self.scene.lights.push(l);
            }
        }
        Ok(())
    }

    /// The scene with the camera defaults settled: a lone camera with no `active` attribute
    /// is the active one, and the active camera's pointOfView (Table 4) fills a storyboard
    /// that has none.
    fn finish(self) -> Scene {
        let mut scene = self.scene;
        if scene.cameras.len() == 1 && !self.any_active_attr {
            if let Some(c) = scene.cameras.first_mut() {
                c.active = true;
            }
        }
        if scene.storyboard.point_of_view.is_none() {
            let only_one = scene.cameras.len() == 1;
            if let Some((_, pov)) = self.camera_pov.iter().find(|(a, _)| *a || only_one) {
                scene.storyboard.point_of_view = Some(*pov);
            }
        }
        scene
    }
}

/// `<Storyboard situation= pointOfView= cameraDistance=|shotSize= currentIntensity=>`.
fn storyboard(el: &Element) -> Result<Storyboard, SceneError> {
    check_attrs(
        el,
        &[
            "situation",
            "pointOfView",
            "cameraDistance",
            "shotSize",
            "currentIntensity",
        ],
    )?;
    let mut distance = number(el, "cameraDistance")?;
    if let Some(shot) = el.attr("shotSize") {
        if distance.is_some() {
            return Err(err(
                el.line(),
                "<Storyboard> has both cameraDistance and shotSize",
            ));
        }
        distance = Some(super::shot_size_value(shot).ok_or_else(|| {
            err(
                el.line(),
                format!(
                    "unknown shotSize \"{shot}\" (one of: {})",
                    super::SHOT_SIZES.map(|s| s.name).join(", ")
                ),
            )
        })?);
    }
    Ok(Storyboard {
        situation: number(el, "situation")?,
        point_of_view: number(el, "pointOfView")?,
        camera_distance: distance,
        current_intensity: number(el, "currentIntensity")?,
    })
}

/// An object's kind: its `tag`, else its name's Table 3 prefix.
fn object_kind(el: &Element, name: &str) -> Result<ObjectKind, SceneError> {
    match el.attr("tag") {
        Some(tag) => ObjectKind::from_tag(tag).ok_or_else(|| {
            err(
                el.line(),
                format!("'{name}': unknown tag \"{tag}\" (Character, Support, Camera, Light, Plane or UI)"),
            )
        }),
        None => ObjectKind::from_name(name).ok_or_else(|| {
            err(
                el.line(),
                format!("'{name}' has no Table 3 prefix (char_, supp_, cam_, lgt_, pln_, ui_) and no tag"),
            )
        }),
    }
}

/// A character, support or plane object; `at` names the object in structure errors.
fn body(
    el: &Element,
    name: String,
    kind: ObjectKind,
    at: impl Fn(SceneError) -> SceneError,
) -> Result<Body, SceneError> {
    let mut allowed = vec!["name", "tag"];
    if kind == ObjectKind::Character {
        allowed.push("emotion");
    }
    check_attrs(el, &allowed).map_err(&at)?;
    let p = pose(el, &["Position", "Rotation", "Dimension", "Surface"]).map_err(&at)?;
    let dimension = p
        .dimension
        .ok_or_else(|| err(el.line(), format!("'{name}' has no <Dimension>")))?;
    Ok(Body {
        name,
        kind,
        position: p.position,
        rotation: p.rotation,
        dimension,
        surface: p.surface,
        emotion: number(el, "emotion")?,
    })
}

/// A light object, with Unity's defaults for what it does not state; `at` names the object
/// in structure errors.
fn light(
    el: &Element,
    name: String,
    at: impl Fn(SceneError) -> SceneError,
) -> Result<SceneLight, SceneError> {
    check_attrs(
        el,
        &["name", "tag", "type", "intensity", "range", "spotAngle"],
    )
    .map_err(&at)?;
    let p = pose(el, &["Position", "Rotation", "Colour"]).map_err(&at)?;
    let kind = light_kind(el).map_err(&at)?;
    let (range, spot_angle) = match kind {
        LightKind::Directional => (None, None),
        LightKind::Point => (Some(number(el, "range")?.unwrap_or(DEFAULT_RANGE)), None),
        LightKind::Spot => (
            Some(number(el, "range")?.unwrap_or(DEFAULT_RANGE)),
            Some(number(el, "spotAngle")?.unwrap_or(DEFAULT_SPOT_ANGLE)),
        ),
    };
    Ok(SceneLight {
        name,
        kind,
        position: p.position,
        rotation: p.rotation,
        intensity: number(el, "intensity")?.unwrap_or(1.0),
        colour: p.colour.unwrap_or([1.0, 1.0, 1.0]),
        range,
        spot_angle,
    })
}

fn write_xyz(out: &mut String, indent: &str, tag: &str, v: Vec3) {
    let _ = writeln!(
        out,
        "{indent}<{tag} x=\"{}\" y=\"{}\" z=\"{}\"/>",
        v.x, v.y, v.z
    );
}

fn write_pose(out: &mut String, position: Vec3, rotation: Quat) {
    write_xyz(out, "    ", "Position", unity::position_to_unity(position));
    write_xyz(
        out,
        "    ",
        "Rotation",
        unity::rotation_to_unity_euler(rotation),
    );
}

fn write_surface(out: &mut String, indent: &str, tag: &str, s: &Surface) {
    let _ = writeln!(
        out,
        "{indent}<{tag} colour=\"{}\" gloss=\"{}\" smoothness=\"{}\"/>",
        s.colour, s.gloss, s.smoothness
    );
}

/// Write a scene as native scene XML (Unity convention). Reading the output back gives the
/// same scene up to float rounding of the Euler angles (about 1e-9 degrees). Every object
/// carries an explicit `tag`, so names without a prefix survive the round trip.
pub fn to_xml_string(scene: &Scene) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<!-- elumination scene XML: Unity convention (left-handed, +Y up, metres; rotations are Euler degrees applied Z, X, Y) -->\n");
    let _ = writeln!(
        out,
        "<Scene name=\"{}\" version=\"{SCENE_XML_VERSION}\" convention=\"unity\">",
        xmldom::escape_attr(&scene.name)
    );
    let mut attrs = String::new();
    for (k, v) in scene.storyboard.named_values() {
        if let Some(v) = v {
            let _ = write!(attrs, " {k}=\"{v}\"");
        }
    }
    let _ = writeln!(out, "  <Storyboard{attrs}/>");
    write_surface(&mut out, "  ", "DefaultSurface", &scene.default_surface);
    for b in &scene.bodies {
        let mut extra = String::new();
        if let Some(e) = b.emotion {
            let _ = write!(extra, " emotion=\"{e}\"");
        }
        let _ = writeln!(
            out,
            "  <Object name=\"{}\" tag=\"{}\"{extra}>",
            xmldom::escape_attr(&b.name),
            b.kind.tag()
        );
        write_pose(&mut out, b.position, b.rotation);
        write_xyz(&mut out, "    ", "Dimension", b.dimension);
        if let Some(s) = &b.surface {
            write_surface(&mut out, "    ", "Surface", s);
        }
        out.push_str("  </Object>\n");
    }
    for c in &scene.cameras {
        let _ = writeln!(
            out,
            "  <Object name=\"{}\" tag=\"Camera\" active=\"{}\" fieldOfView=\"{}\">",
            xmldom::escape_attr(&c.name),
            c.active,
            c.yfov
        );
        write_pose(&mut out, c.position, c.rotation);
        out.push_str("  </Object>\n");
    }
    for l in &scene.lights {
        let kind = l.kind.as_str();
        let mut extra = String::new();
        if let Some(r) = l.range {
            let _ = write!(extra, " range=\"{r}\"");
        }
        if let Some(a) = l.spot_angle {
            let _ = write!(extra, " spotAngle=\"{a}\"");
        }
        let _ = writeln!(
            out,
            "  <Object name=\"{}\" tag=\"Light\" type=\"{kind}\" intensity=\"{}\"{extra}>",
            xmldom::escape_attr(&l.name),
            l.intensity
        );
        write_pose(&mut out, l.position, l.rotation);
        let _ = writeln!(
            out,
            "    <Colour r=\"{}\" g=\"{}\" b=\"{}\"/>",
            l.colour[0], l.colour[1], l.colour[2]
        );
        out.push_str("  </Object>\n");
    }
    out.push_str("</Scene>\n");
    out
}
