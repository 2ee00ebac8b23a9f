//! The rig XML (documented in `docs/rig.md`): the rig(s) SPICE built, in **Unity's
//! convention** like the scene XML (left-handed, +Y up, metres, Euler degrees applied Z, X,
//! Y), so a Unity script can apply it directly. The root says so in its attributes.
//!
//! ```xml
//! <Rig version="1" convention="unity" handedness="left" up="+Y" units="metres"
//!      rotation="euler-zxy-degrees" scene="..." source="...">
//!   <Alternative rank="1" setup="ThreePoint" keyFillRatio="2" score="0.1">
//!     <Light name="key" role="key" type="spot" intensity="15.36" range="3" spotAngle="63.2" illuminance="551.1" size="0.8">
//!       <Position x= y= z=/> <Rotation x= y= z=/> <Target x= y= z=/> <Colour r= g= b=/>
//!     </Light>
//!   </Alternative>
//! </Rig>
//! ```
//! A track replaces the alternatives with `<Track>` holding `<Cut time=/>` and
//! `<Key time= setup= ...>` elements, each key holding its `<Light>`s.

use super::{Rig, RigContent, RigDocument, RigError, RigLight, RigTrack, Role};
use crate::common::geometry::{Quat, Vec3};
use crate::common::xmldom::{self, AttrError, Element};
use crate::protocol::Setup;
use crate::scene::{unity, LightKind};
use std::fmt::Write as _;

use crate::common::units::MAX_EMITTER_SIZE as MAX_SIZE;

/// The rig XML version this build writes and reads.
pub const RIG_XML_VERSION: &str = "1";

fn err(line: usize, message: impl Into<String>) -> RigError {
    RigError::Xml {
        line,
        message: message.into(),
    }
}

/// A number as written: rounded to 1e-9 (of its unit), so files stay readable
/// (`15`, not `15.000000000000004`) while reading back stays within 1e-9.
fn readable(v: f64) -> f64 {
    let r = (v * 1e9).round() / 1e9;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn setup_attrs(setup: &Setup) -> String {
    match setup {
        Setup::ThreePoint { key_fill_ratio } => {
            format!(
                "setup=\"ThreePoint\" keyFillRatio=\"{}\"",
                readable(*key_fill_ratio)
            )
        }
        Setup::CrossKeys => "setup=\"CrossKeys\"".to_string(),
    }
}

fn write_xyz(out: &mut String, tag: &str, v: Vec3) {
    let _ = writeln!(
        out,
        "      <{tag} x=\"{}\" y=\"{}\" z=\"{}\"/>",
        readable(v.x),
        readable(v.y),
        readable(v.z)
    );
}

fn write_lights(out: &mut String, lights: &[RigLight]) {
    for l in lights {
        // The emitter's diameter, for a sized light only (a point has none).
        let size = if l.size > 0.0 {
            format!(" size=\"{}\"", readable(l.size))
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "    <Light name=\"{}\" role=\"{}\" type=\"{}\" intensity=\"{}\" range=\"{}\" spotAngle=\"{}\" illuminance=\"{}\"{size}>",
            xmldom::escape_attr(&l.name),
            l.role.as_str(),
            l.kind.as_str(),
            readable(l.intensity),
            readable(l.range),
            readable(l.spot_angle),
            readable(l.illuminance)
        );
        write_xyz(out, "Position", unity::position_to_unity(l.position));
        write_xyz(out, "Rotation", unity::rotation_to_unity_euler(l.rotation));
        write_xyz(out, "Target", unity::position_to_unity(l.target));
        let _ = writeln!(
            out,
            "      <Colour r=\"{}\" g=\"{}\" b=\"{}\"/>",
            readable(l.colour[0]),
            readable(l.colour[1]),
            readable(l.colour[2])
        );
        out.push_str("    </Light>\n");
    }
}

/// `<Fit>`: what the fit to the reference left (residuals; `docs/rig.md`). Attributes
/// without a value are left out.
fn write_fit(out: &mut String, fit: Option<&super::RigFit>) {
    let Some(f) = fit else { return };
    let mut attrs = format!("steps=\"{}\"", f.steps);
    for (name, v) in [
        ("direction", f.direction),
        ("offAxis", f.off_axis),
        ("ratio", f.ratio),
        ("ev", f.ev),
        ("colour", f.colour),
        ("hardness", f.hardness),
        ("exposure", Some(f.exposure)),
        ("sceneLights", f.scene_lights),
    ] {
        if let Some(v) = v.filter(|v| v.is_finite()) {
            let _ = write!(attrs, " {name}=\"{}\"", readable(v));
        }
    }
    let _ = writeln!(out, "    <Fit {attrs}/>");
}

fn read_fit(el: &Element) -> Result<Option<super::RigFit>, RigError> {
    let Some(f) = el.children().find(|c| c.name() == "Fit") else {
        return Ok(None);
    };
    check_attrs(
        &f,
        &[
            "steps",
            "direction",
            "offAxis",
            "ratio",
            "ev",
            "colour",
            "hardness",
            "exposure",
            "sceneLights",
        ],
    )?;
    let steps = number(&f, "steps")?;
    if !(0.0..=1e6).contains(&steps) || steps.fract() != 0.0 {
        return Err(err(
            f.line(),
            format!("<Fit> steps=\"{steps}\" is not a count"),
        ));
    }
    Ok(Some(super::RigFit {
        steps: steps as u32,
        direction: f.number("direction")?,
        off_axis: f.number("offAxis")?,
        ratio: f.number("ratio")?,
        ev: f.number("ev")?,
        colour: f.number("colour")?,
        hardness: f.number("hardness")?,
        exposure: number(&f, "exposure")?,
        scene_lights: f.number("sceneLights")?,
        millis: 0.0,
    }))
}

/// Write a rig document as rig XML (with XML declaration).
pub fn write(doc: &RigDocument) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<!-- elumination rig XML: Unity convention (left-handed, +Y up, metres; rotations are Euler degrees applied Z, X, Y; lights shine down local +Z); intensities on Unity's scale (the paper's), illuminance in lux at the target (the physical level); colours linear RGB -->\n");
    let _ = writeln!(
        out,
        "<Rig version=\"{RIG_XML_VERSION}\" convention=\"unity\" handedness=\"left\" up=\"+Y\" units=\"metres\" rotation=\"euler-zxy-degrees\" scene=\"{}\" source=\"{}\">",
        xmldom::escape_attr(&doc.scene),
        xmldom::escape_attr(&doc.source)
    );
    match &doc.content {
        RigContent::Alternatives(rigs) => {
            for (i, rig) in rigs.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "  <Alternative rank=\"{}\" {} score=\"{}\">",
                    i + 1,
                    setup_attrs(&rig.setup),
                    readable(rig.score)
                );
                write_lights(&mut out, &rig.lights);
                write_fit(&mut out, rig.fit.as_ref());
                out.push_str("  </Alternative>\n");
            }
        }
        RigContent::Track(track) => {
            out.push_str("  <Track>\n");
            for c in &track.cuts {
                let _ = writeln!(out, "    <Cut time=\"{c}\"/>");
            }
            for (t, rig) in &track.keys {
                let _ = writeln!(
                    out,
                    "  <Key time=\"{t}\" {} score=\"{}\">",
                    setup_attrs(&rig.setup),
                    readable(rig.score)
                );
                write_lights(&mut out, &rig.lights);
                write_fit(&mut out, rig.fit.as_ref());
                out.push_str("  </Key>\n");
            }
            out.push_str("  </Track>\n");
        }
    }
    out.push_str("</Rig>\n");
    out
}

impl From<xmldom::SyntaxError> for RigError {
    fn from(e: xmldom::SyntaxError) -> Self {
        err(e.line, e.message)
    }
}

impl From<AttrError> for RigError {
    fn from(e: AttrError) -> Self {
        match e {
            AttrError::Syntax(e) => e.into(),
            AttrError::NonFinite { line, field, value } => {
                err(line, format!("{field}=\"{value}\" is not a finite number"))
            }
        }
    }
}

fn check_attrs(el: &Element, allowed: &[&str]) -> Result<(), RigError> {
    Ok(el.check_attrs(allowed)?)
}

fn number(el: &Element, key: &str) -> Result<f64, RigError> {
    Ok(el.required(key)?)
}

fn xyz(el: &Element) -> Result<Vec3, RigError> {
    Ok(el.xyz()?)
}

fn setup(el: &Element) -> Result<Setup, RigError> {
    match el.attr("setup").map(str::trim) {
        Some("ThreePoint") => Ok(Setup::ThreePoint {
            key_fill_ratio: number(el, "keyFillRatio")?,
        }),
        Some("CrossKeys") => Ok(Setup::CrossKeys),
        Some(other) => Err(err(
            el.line(),
            format!("setup \"{other}\" is not ThreePoint or CrossKeys"),
        )),
        None => Err(err(el.line(), format!("<{}> has no setup", el.name()))),
    }
}

fn light(el: &Element) -> Result<RigLight, RigError> {
    check_attrs(
        el,
        &[
            "name",
            "role",
            "type",
            "intensity",
            "range",
            "spotAngle",
            "illuminance",
            "size",
        ],
    )?;
    let name = el
        .attr("name")
        .ok_or_else(|| err(el.line(), "<Light> has no name"))?
        .to_string();
    let role_raw = el.attr("role").unwrap_or_default();
    let role = Role::parse(role_raw).ok_or_else(|| {
        err(
            el.line(),
            format!("light '{name}': role \"{role_raw}\" is not key, fill, back, cross_key or additional"),
        )
    })?;
    let type_raw = el.attr("type").unwrap_or_default();
    let kind = LightKind::parse(type_raw).ok_or_else(|| {
        err(
            el.line(),
            format!("light '{name}': type \"{type_raw}\" is not directional, point or spot"),
        )
    })?;
    let mut position = None;
    let mut rotation = None;
    let mut target = None;
    let mut colour = None;
    for c in el.children() {
        let c = &c;
        let slot = match c.name() {
            "Position" => &mut position,
            "Rotation" => &mut rotation,
            "Target" => &mut target,
            "Colour" => {
                check_attrs(c, &["r", "g", "b"])?;
                if colour
                    .replace([number(c, "r")?, number(c, "g")?, number(c, "b")?])
                    .is_some()
                {
                    return Err(err(c.line(), "second <Colour> in one light"));
                }
                continue;
            }
            other => return Err(err(c.line(), format!("unexpected <{other}> in <Light>"))),
        };
        if slot.replace(xyz(c)?).is_some() {
            return Err(err(c.line(), format!("second <{}> in one light", c.name())));
        }
    }
    let need = |v: Option<Vec3>, what: &str| {
        v.ok_or_else(|| err(el.line(), format!("light '{name}' has no <{what}>")))
    };
    let position = unity::position_from_unity(need(position, "Position")?);
    let rotation: Quat = unity::rotation_from_unity_euler(need(rotation, "Rotation")?);
    let target = unity::position_from_unity(need(target, "Target")?);
    let colour = colour.ok_or_else(|| err(el.line(), format!("light '{name}' has no <Colour>")))?;
    let intensity = number(el, "intensity")?;
    let range = number(el, "range")?;
    // Written since the physical levels; older files get the plain calibration.
    let illuminance = match el.number("illuminance")? {
        Some(lux) => lux,
        None => crate::common::units::lux(intensity / range.max(f64::MIN_POSITIVE)),
    };
    // Written since the fitted key sizes; older files and point lights have none.
    let size = match el.number("size")? {
        None => 0.0,
        Some(d) if d.is_finite() && (0.0..=MAX_SIZE).contains(&d) => d,
        Some(d) => {
            return Err(err(
                el.line(),
                format!("light '{name}': size {d} is not a diameter from 0 to {MAX_SIZE} metres"),
            ))
        }
    };
    Ok(RigLight {
        size,
        intensity,
        range,
        illuminance,
        spot_angle: number(el, "spotAngle")?,
        name,
        role,
        kind,
        colour,
        position,
        rotation,
        target,
    })
}

fn rig(el: &Element, extra: &[&str]) -> Result<Rig, RigError> {
    let mut allowed = vec!["setup", "keyFillRatio", "score"];
    allowed.extend_from_slice(extra);
    check_attrs(el, &allowed)?;
    let lights = el
        .children()
        .map(|c| {
            if c.name() == "Light" {
                light(&c).map(Some)
            } else if c.name() == "Fit" {
                Ok(None)
            } else {
                Err(err(
                    c.line(),
                    format!("unexpected <{}> in <{}>", c.name(), el.name()),
                ))
            }
        })
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    Ok(Rig {
        setup: setup(el)?,
        lights,
        score: number(el, "score")?,
        fit: read_fit(el)?,
    })
}

/// Read rig XML. Errors carry the line of the fault; a newer version is refused.
pub fn read(text: &str) -> Result<RigDocument, RigError> {
    let doc = xmldom::parse(text)?;
    let root = doc.root();
    if root.name() != "Rig" {
        return Err(err(
            root.line(),
            format!("root element is <{}>, expected <Rig>", root.name()),
        ));
    }
    check_attrs(
        &root,
        &[
            "version",
            "convention",
            "handedness",
            "up",
            "units",
            "rotation",
            "scene",
            "source",
        ],
    )?;
    let version = root.attr("version").unwrap_or_default().trim();
    if version != RIG_XML_VERSION {
        return Err(RigError::Version {
            found: version.to_string(),
            supported: RIG_XML_VERSION.to_string(),
        });
    }
    for (attr, expected) in [
        ("convention", "unity"),
        ("handedness", "left"),
        ("up", "+Y"),
        ("units", "metres"),
        ("rotation", "euler-zxy-degrees"),
    ] {
        if let Some(v) = root.attr(attr) {
            if v.trim() != expected {
                return Err(err(
                    root.line(),
                    format!("{attr}=\"{v}\" is not supported (rig XML is {attr}=\"{expected}\")"),
                ));
            }
        }
    }
    let mut alternatives: Vec<(usize, usize, Rig)> = Vec::new();
    let mut track: Option<RigTrack> = None;
    for el in root.children() {
        let el = &el;
        match el.name() {
            "Alternative" => {
                let rank = number(el, "rank")?;
                if rank < 1.0 || rank.fract() != 0.0 {
                    return Err(err(el.line(), format!("rank {rank} is not 1, 2, 3, ...")));
                }
                // Ranks are small positive integers: the conversion is exact.
                alternatives.push((rank as usize, el.line(), rig(el, &["rank"])?));
            }
            "Track" => {
                if track.is_some() {
                    return Err(err(el.line(), "second <Track>"));
                }
                check_attrs(el, &[])?;
                let mut t = RigTrack {
                    keys: Vec::new(),
                    cuts: Vec::new(),
                };
                for c in el.children() {
                    let c = &c;
                    match c.name() {
                        "Cut" => {
                            check_attrs(c, &["time"])?;
                            t.cuts.push(number(c, "time")?);
                        }
                        "Key" => {
                            let time = number(c, "time")?;
                            if let Some((last, _)) = t.keys.last() {
                                if time <= *last {
                                    return Err(err(
                                        c.line(),
                                        format!("key time {time} is not after {last}"),
                                    ));
                                }
                            }
                            let r = rig(c, &["time"])?;
                            if let Some((_, first)) = t.keys.first() {
                                let names = |r: &Rig| {
                                    r.lights.iter().map(|l| l.name.clone()).collect::<Vec<_>>()
                                };
                                let same = first.lights.len() == r.lights.len()
                                    && first
                                        .lights
                                        .iter()
                                        .zip(&r.lights)
                                        .all(|(a, b)| a.name == b.name);
                                if !same {
                                    return Err(err(
                                        c.line(),
                                        format!(
                                            "key at {time} has lights {:?}, the first key has {:?}",
                                            names(&r),
                                            names(first)
                                        ),
                                    ));
                                }
                            }
                            t.keys.push((time, r));
                        }
                        other => {
                            return Err(err(c.line(), format!("unexpected <{other}> in <Track>")))
                        }
                    }
                }
                t.cuts.sort_by(f64::total_cmp);
                track = Some(t);
            }
            other => {
                return Err(err(
                    el.line(),
                    format!("unexpected <{other}> in <Rig> (Alternative or Track)"),
                ))
            }
        }
    }
    let content = match (track, alternatives.is_empty()) {
        (Some(_), false) => {
            return Err(err(
                root.line(),
                "a rig holds either alternatives or a track, not both",
            ))
        }
        (Some(t), true) => {
            if t.keys.is_empty() {
                return Err(RigError::Empty);
            }
            RigContent::Track(t)
        }
        (None, true) => return Err(RigError::Empty),
        (None, false) => {
            alternatives.sort_by_key(|(rank, _, _)| *rank);
            for (i, (rank, line, _)) in alternatives.iter().enumerate() {
                if *rank != i + 1 {
                    return Err(err(
                        *line,
                        format!(
                            "ranks must be 1..{} without gaps or repeats",
                            alternatives.len()
                        ),
                    ));
                }
            }
            RigContent::Alternatives(alternatives.into_iter().map(|(_, _, r)| r).collect())
        }
    };
    Ok(RigDocument {
        scene: root.attr("scene").unwrap_or_default().to_string(),
        source: root.attr("source").unwrap_or_default().to_string(),
        content,
    })
}
