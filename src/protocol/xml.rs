//! Writing and reading the light XML (`docs/protocol.md` is the specification).
//!
//! The writer produces an XML declaration, two-space indentation and numbers with at most six
//! decimals. The reader (on the element tree of `crate::common::xmldom`, shared with the scene and
//! rig readers) accepts any document of a version it knows, ignores elements and
//! attributes it does not know (so a newer minor addition does not break an older reader),
//! and reports problems with the line they are on.

use super::{
    Analysis, Colour, Cut, Direction, Hue, LightConfidence, Lighting, ProtocolError, RawValues,
    Setup, StencilInfo, SubjectBox, SubjectBoxSource, SubjectLight, ThresholdMethod, Timing,
    Warning, VERSION,
};
use crate::common::xmldom::{self, Element};
use quick_xml::events::{BytesDecl, BytesStart, Event};
use quick_xml::Writer;
use std::collections::HashMap;

/// Format a number for the document: at most six decimals, trailing zeros removed, never
/// `-0`.
pub fn num(v: f64) -> String {
    let mut s = format!("{v:.6}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".into();
    }
    s
}

/// Write a light document as XML.
pub fn to_string(doc: &Lighting) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    // Writing into a Vec<u8> cannot fail.
    let _ = write_document(&mut w, doc);
    let mut out = String::from_utf8(w.into_inner()).unwrap_or_default();
    out.push('\n');
    out
}

type W = Writer<Vec<u8>>;

fn write_document(w: &mut W, doc: &Lighting) -> std::io::Result<()> {
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let mut root = BytesStart::new("Lighting");
    root.push_attribute(("version", doc.version.to_string().as_str()));
    if !doc.generator.is_empty() {
        root.push_attribute(("generator", doc.generator.as_str()));
    }
    w.write_event(Event::Start(root))?;

    // Cuts are written in time order among the analyses of their clip: before the first
    // analysis of the clip at or after them (in document order among those due together).
    // Per clip, the cuts sorted by time are written as a growing prefix, so this is linear.
    let mut cut_written = vec![false; doc.cuts.len()];
    let mut by_source: HashMap<&str, (Vec<usize>, usize)> = HashMap::new();
    for (i, c) in doc.cuts.iter().enumerate() {
        if !c.time.is_nan() {
            by_source.entry(c.source.as_str()).or_default().0.push(i);
        }
    }
    for (cuts, _) in by_source.values_mut() {
        cuts.sort_by(|&a, &b| doc.cuts[a].time.total_cmp(&doc.cuts[b].time));
    }
    let mut due = Vec::new();
    for a in &doc.analyses {
        if let (Some(t), Some((cuts, written))) = (&a.timing, by_source.get_mut(a.source.as_str()))
        {
            let upto = cuts.partition_point(|&i| doc.cuts[i].time <= t.time + 1e-9);
            if upto > *written {
                due.clear();
                due.extend_from_slice(&cuts[*written..upto]);
                due.sort_unstable();
                for &i in &due {
                    write_cut(w, &doc.cuts[i])?;
                    cut_written[i] = true;
                }
                *written = upto;
            }
        }
        write_analysis(w, a)?;
    }
    for (i, c) in doc.cuts.iter().enumerate() {
        if !cut_written[i] {
            write_cut(w, c)?;
        }
    }
    for warning in &doc.warnings {
        let mut e = BytesStart::new("Warning");
        e.push_attribute(("source", warning.source.as_str()));
        if let Some(t) = warning.time {
            e.push_attribute(("time", num(t).as_str()));
        }
        e.push_attribute(("message", warning.message.as_str()));
        w.write_event(Event::Empty(e))?;
    }
    w.write_event(Event::End(quick_xml::events::BytesEnd::new("Lighting")))
}

fn write_cut(w: &mut W, c: &Cut) -> std::io::Result<()> {
    let mut e = BytesStart::new("Cut");
    e.push_attribute(("source", c.source.as_str()));
    e.push_attribute(("time", num(c.time).as_str()));
    e.push_attribute(("frame", c.frame.to_string().as_str()));
    w.write_event(Event::Empty(e))
}

fn empty(w: &mut W, name: &str, attrs: &[(&str, String)]) -> std::io::Result<()> {
    let mut e = BytesStart::new(name);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Empty(e))
}

fn write_analysis(w: &mut W, a: &Analysis) -> std::io::Result<()> {
    let mut e = BytesStart::new("Analysis");
    e.push_attribute(("source", a.source.as_str()));
    e.push_attribute(("width", a.width.to_string().as_str()));
    e.push_attribute(("height", a.height.to_string().as_str()));
    if let Some(t) = &a.timing {
        e.push_attribute(("time", num(t.time).as_str()));
        e.push_attribute(("DeltaTime", num(t.delta_time).as_str()));
        e.push_attribute(("frame", t.frame.to_string().as_str()));
        e.push_attribute(("segment", t.segment.to_string().as_str()));
        e.push_attribute((
            "interpolated",
            if t.interpolated { "true" } else { "false" },
        ));
    }
    w.write_event(Event::Start(e))?;
    let d = &a.direction;
    empty(
        w,
        "Direction",
        &[
            ("theta", num(d.theta)),
            ("beta", num(d.beta)),
            ("confidence", num(d.confidence)),
            ("dominant", d.dominant.to_string()),
        ],
    )?;
    empty(w, "Entropy", &[("value", num(a.entropy))])?;
    empty(
        w,
        "Stencil",
        &[
            ("threshold", a.stencil.threshold.to_string()),
            ("foreground", num(a.stencil.foreground)),
            (
                "method",
                match a.stencil.method {
                    ThresholdMethod::Otsu => "otsu".to_string(),
                    ThresholdMethod::Fixed => "fixed".to_string(),
                },
            ),
        ],
    )?;
    let mut c = BytesStart::new("Colour");
    let avg = a
        .colour
        .average
        .map(crate::common::colour::format_hex)
        .unwrap_or_else(|| "none".into());
    c.push_attribute(("average", avg.as_str()));
    c.push_attribute(("chromatic", num(a.colour.chromatic).as_str()));
    if a.colour.hues.is_empty() {
        w.write_event(Event::Empty(c))?;
    } else {
        w.write_event(Event::Start(c))?;
        for h in &a.colour.hues {
            empty(
                w,
                "Hue",
                &[("degrees", num(h.degrees)), ("weight", num(h.weight))],
            )?;
        }
        w.write_event(Event::End(quick_xml::events::BytesEnd::new("Colour")))?;
    }
    match a.setup {
        Setup::ThreePoint { key_fill_ratio } => empty(
            w,
            "Setup",
            &[
                ("type", "ThreePoint".into()),
                ("keyFillRatio", num(key_fill_ratio)),
            ],
        )?,
        Setup::CrossKeys => empty(w, "Setup", &[("type", "CrossKeys".into())])?,
    }
    if let Some(l) = &a.light {
        write_light(w, l)?;
    }
    if let Some(r) = &a.raw {
        empty(
            w,
            "Raw",
            &[
                ("theta", num(r.theta)),
                ("beta", num(r.beta)),
                ("entropy", num(r.entropy)),
            ],
        )?;
    }
    w.write_event(Event::End(quick_xml::events::BytesEnd::new("Analysis")))
}

/// Three numbers separated by spaces.
fn triple(v: [f64; 3]) -> String {
    format!("{} {} {}", num(v[0]), num(v[1]), num(v[2]))
}

fn write_light(w: &mut W, l: &SubjectLight) -> std::io::Result<()> {
    let mut e = BytesStart::new("Light");
    for (k, v) in [
        ("direction", triple(l.direction)),
        ("keyFillRatio", num(l.key_fill_ratio)),
        ("keyLevelEv", num(l.key_level_ev)),
        ("frameLevelEv", num(l.frame_level_ev)),
        ("hardness", num(l.hardness)),
        ("rgb", triple(l.rgb)),
        ("kelvin", num(l.kelvin)),
        ("tint", num(l.tint)),
        ("fallback", l.fallback.to_string()),
    ] {
        e.push_attribute((k, v.as_str()));
    }
    w.write_event(Event::Start(e))?;
    let c = &l.confidence;
    empty(
        w,
        "Confidence",
        &[
            ("direction", num(c.direction)),
            ("keyFillRatio", num(c.key_fill_ratio)),
            ("keyLevel", num(c.key_level)),
            ("hardness", num(c.hardness)),
            ("colour", num(c.colour)),
            ("subject", num(c.subject)),
        ],
    )?;
    let b = &l.subject;
    empty(
        w,
        "Subject",
        &[
            ("x", num(b.x)),
            ("y", num(b.y)),
            ("w", num(b.w)),
            ("h", num(b.h)),
            ("source", b.source.as_str().into()),
        ],
    )?;
    w.write_event(Event::End(quick_xml::events::BytesEnd::new("Light")))
}

/// Read a light document from XML text.
///
/// Linear in the text: one pass of quick-xml's tokeniser builds a flat element tree that
/// borrows from the text, then one pass over the tree builds the document.
pub fn from_str(text: &str) -> Result<Lighting, ProtocolError> {
    let doc = xmldom::parse(text).map_err(|e| ProtocolError::Xml {
        line: e.line,
        message: e.message,
    })?;
    let root = doc.root();
    if root.name() != "Lighting" {
        return Err(invalid(
            &root,
            format!("the root element is <{}>, expected <Lighting>", root.name()),
        ));
    }
    let version_text = req(&root, "version")?.to_string();
    let version = match version_text.trim().parse::<u32>() {
        Ok(v) if v >= 1 && v <= VERSION => v,
        _ => {
            return Err(ProtocolError::UnsupportedVersion {
                found: version_text,
            })
        }
    };
    let mut lighting = Lighting {
        version,
        generator: root.attr("generator").unwrap_or_default().to_string(),
        analyses: Vec::with_capacity(root.children().count()),
        ..Default::default()
    };
    // Unknown elements are skipped, so later additions within a version do not break us.
    for el in root.children() {
        let el = &el;
        match el.name() {
            "Analysis" => lighting.analyses.push(analysis(el)?),
            "Cut" => lighting.cuts.push(Cut {
                source: el.attr("source").unwrap_or_default().to_string(),
                time: f64_attr(el, "time")?,
                frame: int(el, "frame")?,
            }),
            "Warning" => lighting.warnings.push(Warning {
                source: el.attr("source").unwrap_or_default().to_string(),
                time: opt_f64(el, "time")?,
                message: el.attr("message").unwrap_or_default().to_string(),
            }),
            _ => {}
        }
    }
    Ok(lighting)
}

fn invalid(el: &Element, message: impl Into<String>) -> ProtocolError {
    ProtocolError::Invalid {
        line: el.line(),
        message: message.into(),
    }
}

fn req<'d>(el: &Element<'d>, key: &str) -> Result<&'d str, ProtocolError> {
    el.attr(key)
        .ok_or_else(|| invalid(el, format!("<{}> lacks the attribute '{}'", el.name(), key)))
}

/// `s` without surrounding whitespace (checked on the end bytes first: values seldom have
/// any).
fn trimmed(s: &str) -> &str {
    let b = s.as_bytes();
    if b.first().is_some_and(u8::is_ascii_graphic) && b.last().is_some_and(u8::is_ascii_graphic) {
        s
    } else {
        s.trim()
    }
}

/// The value `s` of attribute `key` as a finite number.
fn finite(el: &Element, key: &str, s: &str) -> Result<f64, ProtocolError> {
    match xmldom::parse_f64(trimmed(s)) {
        Some(v) if v.is_finite() => Ok(v),
        _ => Err(invalid(
            el,
            format!(
                "<{}> attribute '{}' is not a finite number: '{}'",
                el.name(),
                key,
                s
            ),
        )),
    }
}

fn f64_attr(el: &Element, key: &str) -> Result<f64, ProtocolError> {
    finite(el, key, req(el, key)?)
}

fn opt_f64(el: &Element, key: &str) -> Result<Option<f64>, ProtocolError> {
    el.attr(key).map(|s| finite(el, key, s)).transpose()
}

/// The value `s` of attribute `key` as an integer.
fn integer<T: std::str::FromStr>(el: &Element, key: &str, s: &str) -> Result<T, ProtocolError> {
    trimmed(s).parse::<T>().map_err(|_| {
        invalid(
            el,
            format!(
                "<{}> attribute '{}' is not a valid integer: '{}'",
                el.name(),
                key,
                s
            ),
        )
    })
}

fn int<T: std::str::FromStr>(el: &Element, key: &str) -> Result<T, ProtocolError> {
    integer(el, key, req(el, key)?)
}

/// An integer attribute with a default when absent.
fn int_or<T: std::str::FromStr>(el: &Element, key: &str, default: T) -> Result<T, ProtocolError> {
    match el.attr(key) {
        None => Ok(default),
        Some(s) => integer(el, key, s),
    }
}

fn bool_attr(el: &Element, key: &str, default: bool) -> Result<bool, ProtocolError> {
    match el.attr(key) {
        None => Ok(default),
        Some("true") | Some("1") => Ok(true),
        Some("false") | Some("0") => Ok(false),
        Some(s) => Err(invalid(
            el,
            format!(
                "<{}> attribute '{}' must be true or false, not '{}'",
                el.name(),
                key,
                s
            ),
        )),
    }
}

/// A value that must lie in `[lo, hi]`.
fn ranged(el: &Element, key: &str, lo: f64, hi: f64) -> Result<f64, ProtocolError> {
    let v = f64_attr(el, key)?;
    if v < lo || v > hi {
        return Err(invalid(
            el,
            format!(
                "<{}> attribute '{}' = {} is outside [{}, {}]",
                el.name(),
                key,
                v,
                lo,
                hi
            ),
        ));
    }
    Ok(v)
}

/// The first child of each name an `<Analysis>` reads.
#[derive(Default)]
struct Parts<'d> {
    direction: Option<Element<'d>>,
    entropy: Option<Element<'d>>,
    stencil: Option<Element<'d>>,
    colour: Option<Element<'d>>,
    setup: Option<Element<'d>>,
    raw: Option<Element<'d>>,
    light: Option<Element<'d>>,
}

impl<'d> Parts<'d> {
    /// One pass over the children; others are ignored.
    fn of(el: &Element<'d>) -> Self {
        let mut parts = Parts::default();
        for c in el.children() {
            let slot = match c.name() {
                "Direction" => &mut parts.direction,
                "Entropy" => &mut parts.entropy,
                "Stencil" => &mut parts.stencil,
                "Colour" => &mut parts.colour,
                "Setup" => &mut parts.setup,
                "Raw" => &mut parts.raw,
                "Light" => &mut parts.light,
                _ => continue,
            };
            slot.get_or_insert(c);
        }
        parts
    }
}

fn timing(el: &Element) -> Result<Option<Timing>, ProtocolError> {
    let Some(time) = el.attr("time") else {
        return Ok(None);
    };
    let t = Timing {
        time: finite(el, "time", time)?,
        delta_time: opt_f64(el, "DeltaTime")?.unwrap_or(0.0),
        frame: int_or(el, "frame", 0)?,
        interpolated: bool_attr(el, "interpolated", false)?,
        segment: int_or(el, "segment", 0)?,
    };
    if t.delta_time < 0.0 {
        return Err(invalid(el, "DeltaTime must not be negative"));
    }
    Ok(Some(t))
}

fn direction(d: &Element) -> Result<Direction, ProtocolError> {
    Ok(Direction {
        theta: ranged(d, "theta", 0.0, 360.0)? % 360.0,
        beta: ranged(d, "beta", -1.0, 1.0)?,
        confidence: ranged(d, "confidence", 0.0, 1.0)?,
        dominant: bool_attr(d, "dominant", true)?,
    })
}

fn stencil(st: &Element) -> Result<StencilInfo, ProtocolError> {
    Ok(StencilInfo {
        threshold: int(st, "threshold")?,
        foreground: ranged(st, "foreground", 0.0, 1.0)?,
        method: match st.attr("method") {
            None | Some("otsu") => ThresholdMethod::Otsu,
            Some("fixed") => ThresholdMethod::Fixed,
            Some(m) => {
                return Err(invalid(
                    st,
                    format!("unknown stencil method '{m}' (otsu or fixed)"),
                ))
            }
        },
    })
}

fn analysis<'d>(el: &Element<'d>) -> Result<Analysis, ProtocolError> {
    if el.children().next().is_none() {
        return Err(invalid(el, "<Analysis> is empty"));
    }
    let timing = timing(el)?;
    let parts = Parts::of(el);
    let need = |part: Option<Element<'d>>, what: &str| {
        part.ok_or_else(|| invalid(el, format!("<Analysis> lacks its <{what}> element")))
    };
    let direction = direction(&need(parts.direction, "Direction")?)?;
    let entropy = ranged(&need(parts.entropy, "Entropy")?, "value", 0.0, 1.0)?;
    let stencil = stencil(&need(parts.stencil, "Stencil")?)?;
    let colour = colour(&need(parts.colour, "Colour")?)?;
    let setup = setup(&need(parts.setup, "Setup")?)?;
    let raw = match parts.raw {
        None => None,
        Some(ref r) => Some(RawValues {
            theta: f64_attr(r, "theta")?,
            beta: f64_attr(r, "beta")?,
            entropy: f64_attr(r, "entropy")?,
        }),
    };
    let light = parts.light.as_ref().map(light).transpose()?;
    Ok(Analysis {
        source: el.attr("source").unwrap_or_default().to_string(),
        width: int(el, "width")?,
        height: int(el, "height")?,
        timing,
        direction,
        entropy,
        stencil,
        colour,
        setup,
        raw,
        light,
    })
}

/// An attribute of three finite numbers separated by whitespace.
fn triple_attr(el: &Element, key: &str) -> Result<[f64; 3], ProtocolError> {
    let s = req(el, key)?;
    let mut out = [0.0; 3];
    let mut parts = s.split_whitespace();
    for v in &mut out {
        *v = finite(el, key, parts.next().unwrap_or(""))?;
    }
    if parts.next().is_some() {
        return Err(invalid(
            el,
            format!(
                "<{}> attribute '{key}' must be three numbers: '{s}'",
                el.name()
            ),
        ));
    }
    Ok(out)
}

fn light(l: &Element) -> Result<SubjectLight, ProtocolError> {
    let child = |name: &str| {
        l.children()
            .find(|c| c.name() == name)
            .ok_or_else(|| invalid(l, format!("<Light> lacks its <{name}> element")))
    };
    let c = child("Confidence")?;
    let s = child("Subject")?;
    let direction = triple_attr(l, "direction")?;
    let len = (direction.iter().map(|v| v * v).sum::<f64>()).sqrt();
    if (len - 1.0).abs() > 1e-3 {
        return Err(invalid(
            l,
            format!("<Light> direction is not a unit vector (length {len})"),
        ));
    }
    let rgb = triple_attr(l, "rgb")?;
    if rgb.iter().any(|&v| v < 0.0) {
        return Err(invalid(l, "<Light> rgb must not be negative"));
    }
    let unit = |el: &Element, key: &str| ranged(el, key, 0.0, 1.0);
    Ok(SubjectLight {
        direction,
        key_fill_ratio: ranged(l, "keyFillRatio", 1.0, f64::MAX)?,
        key_level_ev: f64_attr(l, "keyLevelEv")?,
        frame_level_ev: f64_attr(l, "frameLevelEv")?,
        hardness: unit(l, "hardness")?,
        rgb,
        kelvin: ranged(l, "kelvin", 1.0, f64::MAX)?,
        tint: f64_attr(l, "tint")?,
        fallback: bool_attr(l, "fallback", false)?,
        confidence: LightConfidence {
            direction: unit(&c, "direction")?,
            key_fill_ratio: unit(&c, "keyFillRatio")?,
            key_level: unit(&c, "keyLevel")?,
            hardness: unit(&c, "hardness")?,
            colour: unit(&c, "colour")?,
            subject: unit(&c, "subject")?,
        },
        subject: SubjectBox {
            x: f64_attr(&s, "x")?,
            y: f64_attr(&s, "y")?,
            w: f64_attr(&s, "w")?,
            h: f64_attr(&s, "h")?,
            source: match s.attr("source") {
                None | Some("auto") => SubjectBoxSource::Auto,
                Some("box") => SubjectBoxSource::Box,
                Some("mask") => SubjectBoxSource::Mask,
                Some(o) => {
                    return Err(invalid(
                        &s,
                        format!("unknown subject source '{o}' (auto, box or mask)"),
                    ))
                }
            },
        },
    })
}

fn colour(c: &Element) -> Result<Colour, ProtocolError> {
    let avg = req(c, "average")?;
    let average =
        if avg == "none" {
            None
        } else {
            Some(crate::common::colour::parse_hex(avg).ok_or_else(|| {
                invalid(c, format!("average colour '{avg}' is not #rrggbb or none"))
            })?)
        };
    let mut hues = Vec::new();
    for h in c.children().filter(|h| h.name() == "Hue") {
        hues.push(Hue {
            degrees: ranged(&h, "degrees", 0.0, 360.0)? % 360.0,
            weight: ranged(&h, "weight", 0.0, 1.0)?,
        });
    }
    Ok(Colour {
        average,
        chromatic: match c.attr("chromatic") {
            Some(_) => ranged(c, "chromatic", 0.0, 1.0)?,
            None => 0.0,
        },
        hues,
    })
}

fn setup(c: &Element) -> Result<Setup, ProtocolError> {
    match req(c, "type")? {
        "ThreePoint" => {
            let r = f64_attr(c, "keyFillRatio")?;
            if r <= 0.0 {
                return Err(invalid(c, "keyFillRatio must be positive"));
            }
            Ok(Setup::ThreePoint { key_fill_ratio: r })
        }
        "CrossKeys" => Ok(Setup::CrossKeys),
        t => Err(invalid(
            c,
            format!("unknown setup type '{t}' (ThreePoint or CrossKeys)"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn sample() -> Lighting {
        let base = Analysis {
            source: "a & b <1>.png".into(),
            width: 640,
            height: 480,
            timing: None,
            direction: Direction {
                theta: 123.456789,
                beta: -0.25,
                confidence: 0.8,
                dominant: true,
            },
            entropy: 0.5,
            stencil: StencilInfo {
                threshold: 87,
                foreground: 0.43,
                method: ThresholdMethod::Otsu,
            },
            colour: Colour {
                average: Some([200, 154, 7]),
                chromatic: 0.6,
                hues: vec![
                    Hue {
                        degrees: 28.5,
                        weight: 0.4,
                    },
                    Hue {
                        degrees: 359.0,
                        weight: 0.1,
                    },
                ],
            },
            setup: Setup::ThreePoint {
                key_fill_ratio: 2.75,
            },
            raw: None,
            light: None,
        };
        let mut frame = base.clone();
        frame.source = "clip.mp4".into();
        frame.timing = Some(Timing {
            time: 1.5,
            delta_time: 0.04,
            frame: 36,
            interpolated: true,
            segment: 1,
        });
        frame.setup = Setup::CrossKeys;
        frame.colour.average = None;
        frame.colour.hues.clear();
        frame.raw = Some(RawValues {
            theta: 10.0,
            beta: 0.1,
            entropy: 0.7,
        });
        let mut doc = Lighting::new(vec![base, frame]);
        doc.cuts.push(Cut {
            source: "clip.mp4".into(),
            time: 1.2,
            frame: 30,
        });
        doc.warnings.push(Warning {
            source: "clip.mp4".into(),
            time: Some(0.5),
            message: "corrupt packet \"x\"".into(),
        });
        doc
    }

    #[test]
    fn round_trip_keeps_every_field() {
        let doc = sample();
        let text = to_string(&doc);
        assert!(text.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        let back = from_str(&text).unwrap();
        // theta is written with six decimals
        assert!((back.analyses[0].direction.theta - 123.456789).abs() < 1e-9);
        assert_eq!(back, doc);
        assert_eq!(to_string(&back), text);
    }

    /// The cuts' places as the first writer found them: every analysis scans every cut.
    fn cut_order_by_scanning(doc: &Lighting) -> Vec<String> {
        let mut out = Vec::new();
        let mut written = vec![false; doc.cuts.len()];
        for (k, a) in doc.analyses.iter().enumerate() {
            if let Some(t) = &a.timing {
                for (i, c) in doc.cuts.iter().enumerate() {
                    if !written[i] && c.source == a.source && c.time <= t.time + 1e-9 {
                        out.push(format!("cut {i}"));
                        written[i] = true;
                    }
                }
            }
            out.push(format!("analysis {k}"));
        }
        for (i, w) in written.iter().enumerate() {
            if !w {
                out.push(format!("cut {i}"));
            }
        }
        out
    }

    #[test]
    fn cuts_go_where_a_scan_of_every_cut_puts_them() {
        let base = sample().analyses[1].clone();
        let mut analyses = Vec::new();
        // Two clips interleaved, times going back once, and a still without timing.
        for (k, (source, time)) in [
            ("a.mp4", 0.0),
            ("b.mp4", 0.0),
            ("a.mp4", 1.0),
            ("a.mp4", 0.5),
            ("still.png", -1.0),
            ("b.mp4", 2.0),
            ("a.mp4", 3.0),
        ]
        .into_iter()
        .enumerate()
        {
            let mut a = base.clone();
            a.source = source.into();
            a.timing = (time >= 0.0).then_some(Timing {
                time,
                delta_time: 0.5,
                frame: k as u64,
                interpolated: false,
                segment: 0,
            });
            analyses.push(a);
        }
        let mut doc = Lighting::new(analyses);
        // Frames number the cuts so the output shows their order.
        for (frame, (source, time)) in [
            ("a.mp4", 2.5),
            ("a.mp4", 0.2),
            ("b.mp4", 1.0),
            ("a.mp4", 0.4),
            ("a.mp4", 0.2),
            ("c.mp4", 0.1),
            ("a.mp4", f64::NAN),
            ("a.mp4", 9.0),
            ("b.mp4", 2.0 - 5e-10),
        ]
        .into_iter()
        .enumerate()
        {
            doc.cuts.push(Cut {
                source: source.into(),
                time,
                frame: frame as u64,
            });
        }
        let text = to_string(&doc);
        let order: Vec<String> = text
            .lines()
            .filter_map(|l| {
                let l = l.trim_start();
                let frame = l.split("frame=\"").nth(1)?.split('"').next()?;
                if l.starts_with("<Cut") {
                    Some(format!("cut {frame}"))
                } else if l.starts_with("<Analysis") {
                    Some(format!("analysis {frame}"))
                } else {
                    None
                }
            })
            .collect();
        // The still has no frame attribute: put it back where it is.
        let mut want = cut_order_by_scanning(&doc);
        want.retain(|e| e != "analysis 4");
        assert_eq!(order, want);
        assert!(
            order.iter().position(|e| e == "cut 3") < order.iter().position(|e| e == "analysis 2")
        );
    }

    #[test]
    fn cut_is_written_before_the_first_analysis_after_it() {
        let text = to_string(&sample());
        let cut = text.find("<Cut").unwrap();
        let second = text.rfind("<Analysis").unwrap();
        assert!(cut < second, "{text}");
    }

    #[test]
    fn newer_version_is_refused() {
        let text =
            to_string(&sample()).replace("version=\"1\" generator", "version=\"2\" generator");
        match from_str(&text) {
            Err(ProtocolError::UnsupportedVersion { found }) => assert_eq!(found, "2"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn errors_name_the_line() {
        let text = to_string(&sample()).replace("theta=\"123.456789\"", "theta=\"abc\"");
        match from_str(&text) {
            Err(ProtocolError::Invalid { line, message }) => {
                assert_eq!(line, 4, "{message}");
                assert!(message.contains("theta"));
            }
            other => panic!("{other:?}"),
        }
        let truncated = &to_string(&sample())[..300];
        assert!(matches!(
            from_str(truncated),
            Err(ProtocolError::Xml { .. })
        ));
        assert!(matches!(
            from_str("<Other version=\"1\"/>"),
            Err(ProtocolError::Invalid { line: 1, .. })
        ));
    }

    #[test]
    fn errors_deep_in_a_long_track_name_their_line() {
        let frame = sample().analyses[1].clone();
        let analyses: Vec<Analysis> = (0..12_000)
            .map(|k| {
                let mut a = frame.clone();
                a.timing = a.timing.map(|t| Timing {
                    time: k as f64 * 0.001,
                    frame: k,
                    ..t
                });
                a
            })
            .collect();
        let text = to_string(&Lighting::new(analyses));
        assert_eq!(from_str(&text).unwrap().analyses.len(), 12_000);
        // Break the Direction of analysis 10,000 (frame="9999"); find its line by hand.
        let at = text.find("frame=\"9999\"").unwrap();
        let dir = at + text[at..].find("theta=\"").unwrap();
        let end = dir + 7 + text[dir + 7..].find('"').unwrap() + 1;
        let line = text[..dir].bytes().filter(|&b| b == b'\n').count() + 1;
        assert!(line > 79_000, "{line}");
        let bad = format!("{}theta=\"-5\"{}", &text[..dir], &text[end..]);
        match from_str(&bad) {
            Err(ProtocolError::Invalid { line: l, message }) => {
                assert_eq!(l, line, "{message}");
                assert!(message.contains("outside [0, 360]"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // A syntax fault there: the same line.
        let bad = format!("{}theta=-5 {}", &text[..dir], &text[end..]);
        match from_str(&bad) {
            Err(ProtocolError::Xml { line: l, message }) => assert_eq!(l, line, "{message}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn out_of_range_values_are_refused() {
        let text = to_string(&sample()).replace("value=\"0.5\"", "value=\"1.5\"");
        assert!(matches!(
            from_str(&text),
            Err(ProtocolError::Invalid { .. })
        ));
    }

    #[test]
    fn numbers_are_compact() {
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-0.0000001), "0");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(crate::common::colour::format_hex([255, 0, 16]), "#ff0010");
        assert_eq!(
            crate::common::colour::parse_hex("#FF0010"),
            Some([255, 0, 16])
        );
        assert_eq!(crate::common::colour::parse_hex("#FF001"), None);
    }
}
