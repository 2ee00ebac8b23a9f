//! Writing and reading the light XML (`docs/protocol.md` is the specification).
//!
//! The writer produces an XML declaration, two-space indentation and numbers with at most six
//! decimals. The reader accepts any document of a version it knows, ignores elements and
//! attributes it does not know (so a newer minor addition does not break an older reader),
//! and reports problems with the line they are on.

use super::{
    Analysis, Colour, Cut, Direction, Hue, Lighting, ProtocolError, RawValues, Setup, StencilInfo,
    ThresholdMethod, Timing, Warning, VERSION,
};
use quick_xml::events::{BytesDecl, BytesStart, Event};
use quick_xml::{Reader, Writer};
use std::collections::HashMap;
use std::fmt::Write as _;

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

/// `#rrggbb` for an 8-bit sRGB colour.
pub fn hex_colour(c: [u8; 3]) -> String {
    let mut s = String::with_capacity(7);
    s.push('#');
    for b in c {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// Parse `#rrggbb` (or `rrggbb`).
pub fn parse_hex_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#').unwrap_or(s);
    if h.len() != 6 || !h.is_ascii() {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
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

    // Cuts are written in time order among the analyses of their clip.
    let mut cut_written = vec![false; doc.cuts.len()];
    for a in &doc.analyses {
        if let Some(t) = &a.timing {
            for (i, c) in doc.cuts.iter().enumerate() {
                if !cut_written[i] && c.source == a.source && c.time <= t.time + 1e-9 {
                    write_cut(w, c)?;
                    cut_written[i] = true;
                }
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
        .map(hex_colour)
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

/// Read a light document from XML text.
pub fn from_str(text: &str) -> Result<Lighting, ProtocolError> {
    Parser::new(text).parse()
}

/// Line number (1-based) of a byte offset in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

struct Parser<'a> {
    text: &'a str,
    reader: Reader<&'a [u8]>,
}

/// The attributes of one element, with the line it starts on.
struct Element {
    name: String,
    line: usize,
    attrs: HashMap<String, String>,
}

impl Element {
    fn invalid(&self, message: impl Into<String>) -> ProtocolError {
        ProtocolError::Invalid {
            line: self.line,
            message: message.into(),
        }
    }
    fn opt(&self, key: &str) -> Option<&str> {
        self.attrs.get(key).map(|s| s.as_str())
    }
    fn req(&self, key: &str) -> Result<&str, ProtocolError> {
        self.opt(key)
            .ok_or_else(|| self.invalid(format!("<{}> lacks the attribute '{}'", self.name, key)))
    }
    fn f64(&self, key: &str) -> Result<f64, ProtocolError> {
        let s = self.req(key)?;
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.invalid(format!(
                "<{}> attribute '{}' is not a finite number: '{}'",
                self.name, key, s
            ))),
        }
    }
    fn opt_f64(&self, key: &str) -> Result<Option<f64>, ProtocolError> {
        match self.opt(key) {
            None => Ok(None),
            Some(_) => self.f64(key).map(Some),
        }
    }
    fn int<T: std::str::FromStr>(&self, key: &str) -> Result<T, ProtocolError> {
        let s = self.req(key)?;
        s.trim().parse::<T>().map_err(|_| {
            self.invalid(format!(
                "<{}> attribute '{}' is not a valid integer: '{}'",
                self.name, key, s
            ))
        })
    }
    fn bool(&self, key: &str, default: bool) -> Result<bool, ProtocolError> {
        match self.opt(key) {
            None => Ok(default),
            Some("true") | Some("1") => Ok(true),
            Some("false") | Some("0") => Ok(false),
            Some(s) => Err(self.invalid(format!(
                "<{}> attribute '{}' must be true or false, not '{}'",
                self.name, key, s
            ))),
        }
    }
    /// A value that must lie in `[lo, hi]`.
    fn ranged(&self, key: &str, lo: f64, hi: f64) -> Result<f64, ProtocolError> {
        let v = self.f64(key)?;
        if v < lo || v > hi {
            return Err(self.invalid(format!(
                "<{}> attribute '{}' = {} is outside [{}, {}]",
                self.name, key, v, lo, hi
            )));
        }
        Ok(v)
    }
}

/// What an `<Analysis>` collects from its children.
#[derive(Default)]
struct Partial {
    direction: Option<Direction>,
    entropy: Option<f64>,
    stencil: Option<StencilInfo>,
    colour: Option<Colour>,
    setup: Option<Setup>,
    raw: Option<RawValues>,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        let mut reader = Reader::from_str(text);
        reader.config_mut().trim_text(true);
        Parser { text, reader }
    }

    fn xml_error(&self, e: impl std::fmt::Display) -> ProtocolError {
        ProtocolError::Xml {
            line: line_of(self.text, self.reader.error_position() as usize),
            message: e.to_string(),
        }
    }

    fn element(&self, e: &BytesStart, start: usize) -> Result<Element, ProtocolError> {
        let name = e.name().as_ref().to_string();
        let line = line_of(self.text, start);
        let mut attrs = HashMap::new();
        for a in e.attributes() {
            let a = a.map_err(|err| ProtocolError::Xml {
                line,
                message: err.to_string(),
            })?;
            let key = a.key.as_ref().to_string();
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| ProtocolError::Xml {
                    line,
                    message: err.to_string(),
                })?
                .into_owned();
            attrs.insert(key, value);
        }
        Ok(Element { name, line, attrs })
    }

    /// Next start/empty/end event, skipping declarations, comments and whitespace.
    /// Returns (element, is_empty) for starts, None for an end tag, and an error at EOF.
    fn next(&mut self) -> Result<Option<Next>, ProtocolError> {
        loop {
            // The event starts after any whitespace the reader trims.
            let mut start = self.reader.buffer_position() as usize;
            let bytes = self.text.as_bytes();
            while start < bytes.len() && bytes[start].is_ascii_whitespace() {
                start += 1;
            }
            let ev = self.reader.read_event().map_err(|e| self.xml_error(e))?;
            match ev {
                Event::Start(e) => {
                    let el = self.element(&e, start)?;
                    return Ok(Some(Next::Open(el)));
                }
                Event::Empty(e) => {
                    let el = self.element(&e, start)?;
                    return Ok(Some(Next::Leaf(el)));
                }
                Event::End(_) => return Ok(Some(Next::Close)),
                Event::Eof => return Ok(None),
                Event::Text(t) if !t.xml10_content().trim().is_empty() => {
                    return Err(ProtocolError::Invalid {
                        line: line_of(self.text, start),
                        message: "unexpected text content".into(),
                    });
                }
                _ => {}
            }
        }
    }

    /// Skip the rest of an element whose start tag was just read.
    fn skip(&mut self) -> Result<(), ProtocolError> {
        let mut depth = 1usize;
        while depth > 0 {
            match self.next()? {
                Some(Next::Open(_)) => depth += 1,
                Some(Next::Close) => depth -= 1,
                Some(Next::Leaf(_)) => {}
                None => return Err(self.eof()),
            }
        }
        Ok(())
    }

    fn eof(&self) -> ProtocolError {
        ProtocolError::Xml {
            line: line_of(self.text, self.text.len()),
            message: "unexpected end of document (an element is not closed)".into(),
        }
    }

    fn parse(mut self) -> Result<Lighting, ProtocolError> {
        let root = match self.next()? {
            Some(Next::Open(el)) | Some(Next::Leaf(el)) if el.name == "Lighting" => el,
            Some(Next::Open(el)) | Some(Next::Leaf(el)) => {
                return Err(el.invalid(format!(
                    "the root element is <{}>, expected <Lighting>",
                    el.name
                )))
            }
            _ => {
                return Err(ProtocolError::Invalid {
                    line: 1,
                    message: "no <Lighting> root element".into(),
                })
            }
        };
        let version_text = root.req("version")?.to_string();
        let version: u32 = match version_text.trim().parse() {
            Ok(v) => v,
            Err(_) => {
                return Err(ProtocolError::UnsupportedVersion {
                    found: version_text,
                })
            }
        };
        if version == 0 || version > VERSION {
            return Err(ProtocolError::UnsupportedVersion {
                found: version_text,
            });
        }
        let mut doc = Lighting {
            version,
            generator: root.opt("generator").unwrap_or_default().to_string(),
            ..Default::default()
        };
        loop {
            match self.next()? {
                Some(Next::Open(el)) if el.name == "Analysis" => {
                    let a = self.analysis(el)?;
                    doc.analyses.push(a);
                }
                Some(Next::Leaf(el)) if el.name == "Analysis" => {
                    return Err(el.invalid("<Analysis> is empty"));
                }
                Some(Next::Leaf(el)) if el.name == "Cut" => doc.cuts.push(Cut {
                    source: el.opt("source").unwrap_or_default().to_string(),
                    time: el.f64("time")?,
                    frame: el.int("frame")?,
                }),
                Some(Next::Leaf(el)) if el.name == "Warning" => doc.warnings.push(Warning {
                    source: el.opt("source").unwrap_or_default().to_string(),
                    time: el.opt_f64("time")?,
                    message: el.opt("message").unwrap_or_default().to_string(),
                }),
                Some(Next::Open(_)) => self.skip()?,
                Some(Next::Leaf(_)) => {}
                Some(Next::Close) => break,
                None => return Err(self.eof()),
            }
        }
        // Nothing but whitespace or comments may follow the root.
        if let Some(Next::Open(el)) | Some(Next::Leaf(el)) = self.next()? {
            return Err(el.invalid("content after the </Lighting> root"));
        }
        Ok(doc)
    }

    fn analysis(&mut self, el: Element) -> Result<Analysis, ProtocolError> {
        let timing = match el.opt("time") {
            None => None,
            Some(_) => Some(Timing {
                time: el.f64("time")?,
                delta_time: el.opt_f64("DeltaTime")?.unwrap_or(0.0),
                frame: if el.opt("frame").is_some() {
                    el.int("frame")?
                } else {
                    0
                },
                interpolated: el.bool("interpolated", false)?,
                segment: if el.opt("segment").is_some() {
                    el.int("segment")?
                } else {
                    0
                },
            }),
        };
        if let Some(t) = &timing {
            if t.delta_time < 0.0 {
                return Err(el.invalid("DeltaTime must not be negative"));
            }
        }
        let mut p = Partial::default();
        loop {
            match self.next()? {
                Some(Next::Leaf(c)) => self.analysis_child(c, &mut p, None)?,
                Some(Next::Open(c)) if c.name == "Colour" => {
                    let mut hues = Vec::new();
                    loop {
                        match self.next()? {
                            Some(Next::Leaf(h)) if h.name == "Hue" => hues.push(Hue {
                                degrees: h.ranged("degrees", 0.0, 360.0)? % 360.0,
                                weight: h.ranged("weight", 0.0, 1.0)?,
                            }),
                            Some(Next::Leaf(_)) => {}
                            Some(Next::Open(_)) => self.skip()?,
                            Some(Next::Close) => break,
                            None => return Err(self.eof()),
                        }
                    }
                    self.analysis_child(c, &mut p, Some(hues))?;
                }
                Some(Next::Open(_)) => self.skip()?,
                Some(Next::Close) => break,
                None => return Err(self.eof()),
            }
        }
        let missing = |what: &str| el.invalid(format!("<Analysis> lacks its <{what}> element"));
        Ok(Analysis {
            source: el.opt("source").unwrap_or_default().to_string(),
            width: el.int("width")?,
            height: el.int("height")?,
            timing,
            direction: p.direction.ok_or_else(|| missing("Direction"))?,
            entropy: p.entropy.ok_or_else(|| missing("Entropy"))?,
            stencil: p.stencil.ok_or_else(|| missing("Stencil"))?,
            colour: p.colour.ok_or_else(|| missing("Colour"))?,
            setup: p.setup.ok_or_else(|| missing("Setup"))?,
            raw: p.raw,
        })
    }

    fn analysis_child(
        &mut self,
        c: Element,
        p: &mut Partial,
        hues: Option<Vec<Hue>>,
    ) -> Result<(), ProtocolError> {
        match c.name.as_str() {
            "Direction" => {
                p.direction = Some(Direction {
                    theta: c.ranged("theta", 0.0, 360.0)? % 360.0,
                    beta: c.ranged("beta", -1.0, 1.0)?,
                    confidence: c.ranged("confidence", 0.0, 1.0)?,
                    dominant: c.bool("dominant", true)?,
                })
            }
            "Entropy" => p.entropy = Some(c.ranged("value", 0.0, 1.0)?),
            "Stencil" => {
                p.stencil = Some(StencilInfo {
                    threshold: c.int("threshold")?,
                    foreground: c.ranged("foreground", 0.0, 1.0)?,
                    method: match c.opt("method") {
                        None | Some("otsu") => ThresholdMethod::Otsu,
                        Some("fixed") => ThresholdMethod::Fixed,
                        Some(m) => {
                            return Err(
                                c.invalid(format!("unknown stencil method '{m}' (otsu or fixed)"))
                            )
                        }
                    },
                })
            }
            "Colour" => {
                let avg = c.req("average")?;
                let average = if avg == "none" {
                    None
                } else {
                    Some(parse_hex_colour(avg).ok_or_else(|| {
                        c.invalid(format!("average colour '{avg}' is not #rrggbb or none"))
                    })?)
                };
                p.colour = Some(Colour {
                    average,
                    chromatic: match c.opt("chromatic") {
                        Some(_) => c.ranged("chromatic", 0.0, 1.0)?,
                        None => 0.0,
                    },
                    hues: hues.unwrap_or_default(),
                })
            }
            "Setup" => {
                p.setup = Some(match c.req("type")? {
                    "ThreePoint" => {
                        let r = c.f64("keyFillRatio")?;
                        if r <= 0.0 {
                            return Err(c.invalid("keyFillRatio must be positive"));
                        }
                        Setup::ThreePoint { key_fill_ratio: r }
                    }
                    "CrossKeys" => Setup::CrossKeys,
                    t => {
                        return Err(c.invalid(format!(
                            "unknown setup type '{t}' (ThreePoint or CrossKeys)"
                        )))
                    }
                })
            }
            "Raw" => {
                p.raw = Some(RawValues {
                    theta: c.f64("theta")?,
                    beta: c.f64("beta")?,
                    entropy: c.f64("entropy")?,
                })
            }
            _ => {}
        }
        Ok(())
    }
}

enum Next {
    Open(Element),
    Leaf(Element),
    Close,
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
        assert_eq!(hex_colour([255, 0, 16]), "#ff0010");
        assert_eq!(parse_hex_colour("#FF0010"), Some([255, 0, 16]));
        assert_eq!(parse_hex_colour("#FF001"), None);
    }
}
