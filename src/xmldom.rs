//! A minimal element tree over `quick-xml` events, with the line number of every element,
//! shared by the light XML, native scene XML and rig XML readers. Text content is ignored: both
//! formats carry every value in attributes.
//!
//! The tree borrows from the text: element names and attribute names are slices of it, and
//! attribute values too unless they hold an entity or a character that normalisation
//! rewrites. Reading is linear in the text: line numbers come from one counter that only
//! moves forward, and no event is scanned twice.

use crate::geometry::Vec3;
use quick_xml::events::attributes::Attributes;
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};
use std::borrow::Cow;

/// One XML element: its name, attributes (unescaped, in document order), children and the
/// 1-based line its start tag begins on.
#[derive(Debug, Clone)]
pub(crate) struct Element<'a> {
    pub name: &'a str,
    pub attrs: Vec<(&'a str, Cow<'a, str>)>,
    pub children: Vec<Element<'a>>,
    pub line: usize,
}

/// A syntax error: 1-based line and the cause.
#[derive(Debug, Clone)]
pub(crate) struct SyntaxError {
    pub line: usize,
    pub message: String,
}

/// 1-based line number of byte offset `pos` in `text` (counts from the start: for one-off
/// use; [`parse`] counts incrementally).
pub(crate) fn line_of(text: &str, pos: usize) -> usize {
    Lines::new(text).at(pos)
}

/// Line numbers of increasing byte offsets, counted incrementally: the newlines between the
/// previous offset and the next are counted once, so numbering a whole document is linear.
struct Lines<'a> {
    bytes: &'a [u8],
    /// Offset counted up to, and the 1-based line there.
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines {
            bytes: text.as_bytes(),
            pos: 0,
            line: 1,
        }
    }

    /// The 1-based line of byte offset `pos` (clamped to the text). An offset before the
    /// last one asked restarts the count (never happens while reading forward).
    fn at(&mut self, pos: usize) -> usize {
        let pos = pos.min(self.bytes.len());
        if pos < self.pos {
            self.pos = 0;
            self.line = 1;
        }
        self.line += count_newlines(self.bytes.get(self.pos..pos).unwrap_or_default());
        self.pos = pos;
        self.line
    }
}

fn count_newlines(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&c| c == b'\n').count()
}

/// Attribute count from which duplicates are looked up in a hash set rather than by a scan of
/// the attributes before (which is quadratic in the count).
const SCAN_LIMIT: usize = 16;

fn element_from<'a>(
    text: &'a str,
    start: &BytesStart<'_>,
    line: usize,
) -> Result<Element<'a>, SyntaxError> {
    // The reader borrows every event from `text`: find the tag's content (between `<` and
    // `>`) there, so that names and values can borrow from the text rather than the event.
    let content: &str = start;
    let content = (content.as_ptr() as usize)
        .checked_sub(text.as_ptr() as usize)
        .and_then(|off| text.get(off..off + content.len()))
        .ok_or_else(|| SyntaxError {
            line,
            message: "internal: a tag not borrowed from the document".into(),
        })?;
    let name_len = start.name().as_ref().len();
    let name = content.get(..name_len).unwrap_or(content);
    let mut attrs: Vec<(&'a str, Cow<'a, str>)> = Vec::new();
    let mut seen: Option<std::collections::HashSet<&'a str>> = None;
    let mut iter = Attributes::new(content, name_len);
    iter.with_checks(false);
    for attr in iter {
        let attr = attr.map_err(|e| SyntaxError {
            line,
            message: format!("bad attribute in <{name}>: {e}"),
        })?;
        let key = attr.key.0;
        let value = attr
            .normalized_value(XmlVersion::Explicit1_0)
            .map_err(|e| SyntaxError {
                line,
                message: format!("bad value of attribute '{key}' in <{name}>: {e}"),
            })?;
        let duplicate = match &mut seen {
            Some(set) => !set.insert(key),
            None => {
                let dup = attrs.iter().any(|(k, _)| *k == key);
                if attrs.len() >= SCAN_LIMIT {
                    seen = Some(attrs.iter().map(|(k, _)| *k).chain([key]).collect());
                }
                dup
            }
        };
        if duplicate {
            return Err(SyntaxError {
                line,
                message: format!("duplicate attribute '{key}' in <{name}>"),
            });
        }
        attrs.push((key, value));
    }
    Ok(Element {
        name,
        attrs,
        children: Vec::new(),
        line,
    })
}

/// Parse `text` into its root element. Errors carry the line of the fault.
pub(crate) fn parse(text: &str) -> Result<Element<'_>, SyntaxError> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut lines = Lines::new(text);
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    let after_root = |line| SyntaxError {
        line,
        message: "content after the root element".into(),
    };
    loop {
        let before = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let event = match reader.read_event() {
            Ok(event) => event,
            Err(e) => {
                let at = usize::try_from(reader.error_position()).unwrap_or(before);
                return Err(SyntaxError {
                    line: lines.at(at),
                    message: e.to_string(),
                });
            }
        };
        // The '<' of a tag: skip whitespace before it that no text event carried (bounded
        // by that whitespace, so still linear).
        let tag_at = || {
            before
                + text
                    .get(before..)
                    .map_or(0, |t| t.len() - t.trim_start().len())
        };
        match event {
            Event::Start(s) => {
                let line = lines.at(tag_at());
                if root.is_some() {
                    return Err(after_root(line));
                }
                stack.push(element_from(text, &s, line)?);
            }
            Event::Empty(s) => {
                let line = lines.at(tag_at());
                if root.is_some() {
                    return Err(after_root(line));
                }
                let el = element_from(text, &s, line)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            }
            Event::End(_) => {
                let Some(el) = stack.pop() else {
                    return Err(SyntaxError {
                        line: lines.at(tag_at()),
                        message: "end tag without a start tag".into(),
                    });
                };
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            }
            Event::Text(t) => {
                // Text inside elements is not part of either format: ignored.
                if stack.is_empty() && !t.chars().all(char::is_whitespace) {
                    return Err(SyntaxError {
                        line: lines.at(before),
                        message: "text outside the root element".into(),
                    });
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(SyntaxError {
            line: lines.at(text.len()),
            message: format!(
                "unexpected end of document: <{}> (line {}) is not closed",
                open.name, open.line
            ),
        });
    }
    root.ok_or(SyntaxError {
        line: lines.at(text.len()),
        message: "no root element".into(),
    })
}

/// An attribute problem: a structural fault, or a NaN / infinite number (which the scene
/// reader reports with its own error variant).
#[derive(Debug, Clone)]
pub(crate) enum AttrError {
    Syntax(SyntaxError),
    NonFinite {
        line: usize,
        field: String,
        value: String,
    },
}

impl From<SyntaxError> for AttrError {
    fn from(e: SyntaxError) -> Self {
        AttrError::Syntax(e)
    }
}

impl Element<'_> {
    /// An error at this element's line.
    pub fn error(&self, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            line: self.line,
            message: message.into(),
        }
    }

    /// Fail on any attribute not in `allowed` (they are usually typos).
    pub fn check_attrs(&self, allowed: &[&str]) -> Result<(), SyntaxError> {
        match self
            .attrs
            .iter()
            .find(|(k, _)| !allowed.contains(k))
        {
            Some((k, _)) => Err(self.error(format!(
                "unknown attribute '{k}' on <{}> (allowed: {})",
                self.name,
                allowed.join(", ")
            ))),
            None => Ok(()),
        }
    }

    /// A finite decimal number, if the attribute is present.
    pub fn number(&self, key: &str) -> Result<Option<f64>, AttrError> {
        let Some(raw) = self.attr(key) else {
            return Ok(None);
        };
        let v: f64 = raw
            .trim()
            .parse()
            .map_err(|_| self.error(format!("<{}> {key}=\"{raw}\" is not a number", self.name)))?;
        if !v.is_finite() {
            return Err(AttrError::NonFinite {
                line: self.line,
                field: format!("<{}> {key}", self.name),
                value: raw.to_string(),
            });
        }
        Ok(Some(v))
    }

    /// A finite number that must be present.
    pub fn required(&self, key: &str) -> Result<f64, AttrError> {
        self.number(key)?.ok_or_else(|| {
            AttrError::Syntax(self.error(format!("<{}> is missing attribute '{key}'", self.name)))
        })
    }

    /// An element with exactly the attributes x, y and z.
    pub fn xyz(&self) -> Result<Vec3, AttrError> {
        self.check_attrs(&["x", "y", "z"])?;
        Ok(Vec3::new(
            self.required("x")?,
            self.required("y")?,
            self.required("z")?,
        ))
    }

    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v.as_ref())
    }
}

/// Escape a string for use inside a double-quoted XML attribute.
pub(crate) fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_and_lines() {
        let t = "<?xml version=\"1.0\"?>\n<A x=\"1 &amp; 2\">\n  <B/>\n  <C>\n    <D y=\"z\"/>\n  </C>\n</A>\n";
        let root = parse(t).unwrap();
        assert_eq!(root.name, "A");
        assert_eq!(root.line, 2);
        assert_eq!(root.attr("x"), Some("1 & 2"));
        assert_eq!(root.children.len(), 2);
        assert_eq!(root.children[0].line, 3);
        let c = &root.children[1];
        assert_eq!(c.name, "C");
        assert_eq!(c.line, 4);
        assert_eq!(c.children[0].line, 5);
        assert_eq!(c.children[0].attr("y"), Some("z"));
    }

    #[test]
    fn errors_carry_lines() {
        let e = parse("<A>\n<B>\n</C>\n</A>").unwrap_err();
        assert_eq!(e.line, 3, "{e:?}");
        let e = parse("<A>\n<B x=\"1\" x=\"2\"/>\n</A>").unwrap_err();
        assert_eq!(e.line, 2, "{e:?}");
        assert!(e.message.contains("duplicate"));
        let e = parse("<A>\n<B>\n").unwrap_err();
        assert!(e.message.contains("not closed"), "{e:?}");
        assert!(parse("").is_err());
    }

    #[test]
    fn escaping_round_trips() {
        let s = "a<b>&\"c'\n";
        let doc = format!("<A v=\"{}\"/>", escape_attr(s));
        assert_eq!(parse(&doc).unwrap().attr("v"), Some(s));
    }
}
