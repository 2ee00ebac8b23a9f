//! A minimal element tree over `quick-xml` events, with the line number of every element,
//! shared by the light XML, native scene XML and rig XML readers. Text content is ignored: both
//! formats carry every value in attributes.
//!
//! The tree is flat and borrows from the text: one vector of elements in document order
//! (each linked to its first child and next sibling) and one of attributes, so a document
//! costs a few allocations however many elements it has. Element and attribute names are
//! slices of the text, and attribute values too unless they hold an entity or a character
//! that normalisation rewrites. Reading is linear in the text: an element keeps the offset
//! of its tag, and its line is looked up only when asked (for an error message) in an index
//! of the newlines built once, on the first such question.

use crate::common::geometry::Vec3;
use quick_xml::events::attributes::Attribute;
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::QName;
use quick_xml::{Reader, XmlVersion};
use std::borrow::Cow;

/// A parsed document: its elements in document order (the root first) and their
/// attributes.
#[derive(Debug, Clone)]
pub(crate) struct Document<'a> {
    text: &'a str,
    nodes: Vec<Node>,
    attrs: Vec<Attr>,
    /// Attribute values that normalisation changed.
    owned: Vec<String>,
    /// Byte offsets of the text's newlines, built on the first line asked.
    newlines: std::cell::OnceCell<Vec<usize>>,
}

/// A slice of the text: byte offset and length (documents are under 4 GiB).
#[derive(Debug, Clone, Copy)]
struct Span {
    start: u32,
    len: u32,
}

/// `Span::len` of a value that normalisation changed: `start` is then its index in
/// `Document::owned`.
const OWNED: u32 = u32::MAX;

/// An attribute: its name and value, as slices of the text (or the value as a normalised
/// copy).
#[derive(Debug, Clone, Copy)]
struct Attr {
    key: Span,
    value: Span,
}

/// Index meaning "none" in the links between nodes.
const NONE: u32 = u32::MAX;

/// An element, 28 bytes: documents of a million elements stay small.
#[derive(Debug, Clone)]
struct Node {
    name: Span,
    /// Byte offset of the tag's `<`.
    pos: u32,
    /// `attrs[first_attr..end_attr]` of the document.
    first_attr: u32,
    end_attr: u32,
    first_child: u32,
    next_sibling: u32,
}

/// One XML element of a [`Document`]: its name, attributes (unescaped, in document order),
/// children and the 1-based line its start tag begins on.
#[derive(Clone, Copy)]
pub(crate) struct Element<'d> {
    doc: &'d Document<'d>,
    index: u32,
}

impl std::fmt::Debug for Element<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Element")
            .field("name", &self.name())
            .field("line", &self.line())
            .field("attrs", &self.attrs().collect::<Vec<_>>())
            .finish()
    }
}

impl<'a> Document<'a> {
    /// The root element.
    pub(crate) fn root(&self) -> Element<'_> {
        Element {
            doc: self,
            index: 0,
        }
    }

    fn slice(&self, span: Span) -> &'a str {
        let start = span.start as usize;
        self.text
            .get(start..start + span.len as usize)
            .unwrap_or_default()
    }

    fn value(&self, span: Span) -> &str {
        if span.len == OWNED {
            self.owned
                .get(span.start as usize)
                .map_or("", String::as_str)
        } else {
            self.slice(span)
        }
    }

    fn attrs_of(&self, node: &Node) -> &[Attr] {
        self.attrs
            .get(node.first_attr as usize..node.end_attr as usize)
            .unwrap_or_default()
    }

    /// The 1-based line of byte offset `pos`.
    fn line_at(&self, pos: usize) -> usize {
        let newlines = self.newlines.get_or_init(|| {
            self.text
                .bytes()
                .enumerate()
                .filter_map(|(i, b)| (b == b'\n').then_some(i))
                .collect()
        });
        newlines.partition_point(|&n| n < pos) + 1
    }
}

/// A syntax error: 1-based line and the cause.
#[derive(Debug, Clone)]
pub(crate) struct SyntaxError {
    pub line: usize,
    pub message: String,
}

/// 1-based line number of byte offset `pos` in `text`.
pub(crate) fn line_of(text: &str, pos: usize) -> usize {
    let end = pos.min(text.len());
    count_newlines(text.as_bytes().get(..end).unwrap_or_default()) + 1
}

/// Newlines in `bytes`, counted in blocks of 128 with byte-wide sums (which vectorise).
fn count_newlines(bytes: &[u8]) -> usize {
    let mut blocks = bytes.chunks_exact(128);
    let mut n = 0;
    for block in &mut blocks {
        n += usize::from(block.iter().fold(0u8, |acc, &b| acc + u8::from(b == b'\n')));
    }
    n + blocks.remainder().iter().filter(|&&b| b == b'\n').count()
}

/// `s.parse::<f64>()`, with a fast path for the plain decimals the writers produce
/// (`[-]digits[.digits]`, at most 15 significant digits and 22 decimals): the digits as an
/// integer, exact in an `f64`, divided by an exact power of ten, which IEEE division rounds
/// correctly, so the result is the one `parse` gives (Clinger's fast path, which `parse`
/// itself takes for these after checking the general syntax).
pub(crate) fn parse_f64(s: &str) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let b = s.as_bytes();
    let (negative, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        _ => (false, b),
    };
    let mut mantissa: u64 = 0;
    let mut significant = 0usize;
    let mut decimals = 0usize;
    let mut seen_point = false;
    let mut seen_digit = false;
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                seen_digit = true;
                if mantissa > 0 || c != b'0' {
                    significant += 1;
                }
                mantissa = mantissa * 10 + u64::from(c - b'0');
                if seen_point {
                    decimals += 1;
                }
                if significant > 15 || decimals > 22 {
                    return s.parse().ok();
                }
            }
            b'.' if !seen_point => seen_point = true,
            _ => return s.parse().ok(),
        }
    }
    if !seen_digit {
        return s.parse().ok();
    }
    // At most 15 significant digits: below 2^53, so exact.
    let v = mantissa as f64 / POW10[decimals];
    Some(if negative { -v } else { v })
}

/// Name equality, inline: names are short, and a call to `memcmp` per comparison costs
/// more than the comparison.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).all(|(x, y)| x == y)
}

/// Attribute count from which duplicates are looked up in a hash set rather than by a scan of
/// the attributes before (which is quadratic in the count).
const SCAN_LIMIT: usize = 16;

/// Builds the flat tree from the events.
struct Builder<'a> {
    text: &'a str,
    doc: Document<'a>,
    /// Open elements: index and last child so far.
    open: Vec<(u32, u32)>,
    /// Last child of the document (the root, once there is one).
    top: u32,
}

impl<'a> Builder<'a> {
    /// Add the element of a start (or empty) tag under the innermost open element.
    fn add(&mut self, start: &BytesStart<'_>, pos: u32) -> Result<u32, SyntaxError> {
        let text = self.text;
        let pos_ = pos as usize;
        let err = |message: String| SyntaxError {
            line: line_of(text, pos_),
            message,
        };
        if self.top != NONE && self.open.is_empty() {
            return Err(err("content after the root element".into()));
        }
        let index = u32::try_from(self.doc.nodes.len())
            .ok()
            .filter(|&i| i != NONE)
            .ok_or_else(|| err("too many elements".into()))?;
        // The reader borrows every event from the text: find the tag's content (between `<`
        // and `>`) there, so that names and values borrow from the text, not the event.
        let content: &str = start;
        let base = (content.as_ptr() as usize).checked_sub(self.text.as_ptr() as usize);
        let content = base
            .and_then(|off| self.text.get(off..off + content.len()))
            .ok_or_else(|| err("internal: a tag not borrowed from the document".into()))?;
        let base = base.unwrap_or_default();
        let name_len = start.name().as_ref().len();
        let name = content.get(..name_len).unwrap_or(content);
        let first_attr = self.doc.attrs.len();
        self.attributes(content, base, name_len)
            .map_err(|cause| err(format!("bad attribute in <{name}>: {cause}")))?;
        // Offsets fit: the text is under 4 GiB (checked by `parse`).
        let offset = |n: usize| n as u32;
        self.doc.nodes.push(Node {
            name: Span {
                start: offset(base),
                len: offset(name_len),
            },
            pos,
            first_attr: offset(first_attr),
            end_attr: offset(self.doc.attrs.len()),
            first_child: NONE,
            next_sibling: NONE,
        });
        let previous = match self.open.last_mut() {
            Some((parent, last)) => {
                if *last == NONE {
                    self.doc.nodes[*parent as usize].first_child = index;
                }
                std::mem::replace(last, index)
            }
            None => std::mem::replace(&mut self.top, index),
        };
        if previous != NONE {
            self.doc.nodes[previous as usize].next_sibling = index;
        }
        Ok(index)
    }

    /// Scan the attributes of a tag's `content` (between `<` and `>`, the name first) as
    /// `name="value"` or `name='value'` separated by whitespace, and add them. Values are
    /// normalised as XML 1.0 says (entities resolved; tab, CR and LF to spaces) when they
    /// hold anything to normalise, else borrowed.
    fn attributes(&mut self, content: &'a str, base: usize, from: usize) -> Result<(), String> {
        let bytes = content.as_bytes();
        let first = self.doc.attrs.len();
        let text = self.text;
        let span = |start: usize, len: usize| Span {
            start: (base + start) as u32,
            len: len as u32,
        };
        let key_of = |a: &Attr| {
            let start = a.key.start as usize;
            text.get(start..start + a.key.len as usize)
                .unwrap_or_default()
        };
        let mut seen: Option<std::collections::HashSet<&'a str>> = None;
        // One bit per (length, first byte) seen: a key whose bit is clear is new.
        let mut sketch = 0u64;
        let mut i = from;
        let skip_space = |mut i: usize| {
            while bytes.get(i).is_some_and(|b| b.is_ascii_whitespace()) {
                i += 1;
            }
            i
        };
        loop {
            i = skip_space(i);
            if i >= bytes.len() {
                return Ok(());
            }
            let start = i;
            while bytes
                .get(i)
                .is_some_and(|&b| b != b'=' && !b.is_ascii_whitespace())
            {
                i += 1;
            }
            // `start` and `i` sit next to ASCII bytes (or the ends): char boundaries.
            let key = content.get(start..i).unwrap_or_default();
            let i_key_end = i;
            i = skip_space(i);
            if bytes.get(i) != Some(&b'=') {
                return Err(format!("'{key}' is not followed by '='"));
            }
            i = skip_space(i + 1);
            let quote = match bytes.get(i) {
                Some(&q @ (b'"' | b'\'')) => q,
                _ => return Err(format!("the value of '{key}' is not in quotes")),
            };
            // One pass to the closing quote, noting what normalisation would change.
            let begin = i + 1;
            let mut end = begin;
            let mut normalise = false;
            loop {
                match bytes.get(end) {
                    None => return Err(format!("the value of '{key}' is not closed")),
                    Some(&b) if b == quote => break,
                    Some(b'&' | b'\t' | b'\n' | b'\r') => normalise = true,
                    Some(_) => {}
                }
                end += 1;
            }
            i = end + 1;
            let raw = content.get(begin..end).unwrap_or_default();
            let value = if normalise {
                let attr = Attribute {
                    key: QName(key),
                    value: Cow::Borrowed(raw),
                };
                let v = attr
                    .normalized_value(XmlVersion::Explicit1_0)
                    .map_err(|e| format!("the value of '{key}': {e}"))?;
                self.doc.owned.push(v.into_owned());
                Span {
                    start: (self.doc.owned.len() - 1) as u32,
                    len: OWNED,
                }
            } else {
                span(begin, end - begin)
            };
            let before = &self.doc.attrs[first..];
            let first_byte = usize::from(bytes.get(start).copied().unwrap_or(0));
            let bit = 1u64 << ((key.len() * 7 + first_byte) % 64);
            let maybe_seen = sketch & bit != 0;
            sketch |= bit;
            let duplicate = match &mut seen {
                Some(set) => !set.insert(key),
                None if !maybe_seen && before.len() < SCAN_LIMIT => false,
                None => {
                    let dup = before.iter().any(|a| same(key_of(a), key));
                    if before.len() >= SCAN_LIMIT {
                        seen = Some(before.iter().map(key_of).chain([key]).collect());
                    }
                    dup
                }
            };
            if duplicate {
                return Err(format!("duplicate attribute '{key}'"));
            }
            self.doc.attrs.push(Attr {
                key: span(start, i_key_end - start),
                value,
            });
        }
    }
}

/// Parse `text` into a document. Errors carry the line of the fault.
pub(crate) fn parse(text: &str) -> Result<Document<'_>, SyntaxError> {
    if u32::try_from(text.len()).is_err() {
        return Err(SyntaxError {
            line: 1,
            message: "the document is larger than 4 GiB".into(),
        });
    }
    let mut reader = Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let err = |pos: usize, message: String| SyntaxError {
        line: line_of(text, pos),
        message,
    };
    // Room for the elements and attributes of the three formats as written (about 60 bytes
    // per element and 17-22 per attribute), so the vectors do not grow; room not used is
    // never touched, so costs no memory.
    let mut b = Builder {
        text,
        doc: Document {
            text,
            nodes: Vec::with_capacity(text.len() / 48),
            attrs: Vec::with_capacity(text.len() / 16),
            owned: Vec::new(),
            newlines: std::cell::OnceCell::new(),
        },
        open: Vec::new(),
        top: NONE,
    };
    loop {
        let before = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let event = match reader.read_event() {
            Ok(event) => event,
            Err(e) => {
                let at = usize::try_from(reader.error_position()).unwrap_or(before);
                return Err(err(at, e.to_string()));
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
                let index = b.add(&s, tag_at() as u32)?;
                b.open.push((index, NONE));
            }
            Event::Empty(s) => {
                b.add(&s, tag_at() as u32)?;
            }
            Event::End(_) => {
                b.open
                    .pop()
                    .ok_or_else(|| err(tag_at(), "end tag without a start tag".into()))?;
            }
            // Text inside elements is not part of either format: ignored.
            Event::Text(t) if b.open.is_empty() && !t.chars().all(char::is_whitespace) => {
                return Err(err(before, "text outside the root element".into()));
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if let Some(&(open, _)) = b.open.last() {
        let open = &b.doc.nodes[open as usize];
        return Err(err(
            text.len(),
            format!(
                "unexpected end of document: <{}> (line {}) is not closed",
                b.doc.slice(open.name),
                line_of(text, open.pos as usize)
            ),
        ));
    }
    if b.doc.nodes.is_empty() {
        return Err(err(text.len(), "no root element".into()));
    }
    Ok(b.doc)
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

impl<'d> Element<'d> {
    fn node(&self) -> &'d Node {
        &self.doc.nodes[self.index as usize]
    }

    pub(crate) fn name(&self) -> &'d str {
        self.doc.slice(self.node().name)
    }

    /// The 1-based line of the start tag.
    pub(crate) fn line(&self) -> usize {
        self.doc.line_at(self.node().pos as usize)
    }

    /// Attributes in document order: (name, unescaped value).
    pub(crate) fn attrs(&self) -> impl Iterator<Item = (&'d str, &'d str)> + 'd {
        let doc = self.doc;
        doc.attrs_of(self.node())
            .iter()
            .map(move |a| (doc.slice(a.key), doc.value(a.value)))
    }

    pub(crate) fn attr(&self, key: &str) -> Option<&'d str> {
        let doc = self.doc;
        let text = doc.text.as_bytes();
        // Lengths first: most keys differ in length, and need no slicing.
        doc.attrs_of(self.node())
            .iter()
            .find(|a| {
                a.key.len as usize == key.len() && {
                    let start = a.key.start as usize;
                    text.get(start..start + key.len())
                        .is_some_and(|k| k.iter().zip(key.as_bytes()).all(|(x, y)| x == y))
                }
            })
            .map(|a| doc.value(a.value))
    }

    /// The child elements in document order.
    pub(crate) fn children(&self) -> Children<'d> {
        Children {
            doc: self.doc,
            next: self.node().first_child,
        }
    }

    /// An error at this element's line.
    pub(crate) fn error(&self, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            line: self.line(),
            message: message.into(),
        }
    }

    /// Fail on any attribute not in `allowed` (they are usually typos).
    pub(crate) fn check_attrs(&self, allowed: &[&str]) -> Result<(), SyntaxError> {
        match self
            .attrs()
            .find(|(k, _)| !allowed.iter().any(|a| same(a, k)))
        {
            Some((k, _)) => Err(self.error(format!(
                "unknown attribute '{k}' on <{}> (allowed: {})",
                self.name(),
                allowed.join(", ")
            ))),
            None => Ok(()),
        }
    }

    /// A finite decimal number, if the attribute is present.
    pub(crate) fn number(&self, key: &str) -> Result<Option<f64>, AttrError> {
        let Some(raw) = self.attr(key) else {
            return Ok(None);
        };
        let v: f64 = parse_f64(raw.trim()).ok_or_else(|| {
            self.error(format!("<{}> {key}=\"{raw}\" is not a number", self.name()))
        })?;
        if !v.is_finite() {
            return Err(AttrError::NonFinite {
                line: self.line(),
                field: format!("<{}> {key}", self.name()),
                value: raw.to_string(),
            });
        }
        Ok(Some(v))
    }

    /// A finite number that must be present.
    pub(crate) fn required(&self, key: &str) -> Result<f64, AttrError> {
        self.number(key)?.ok_or_else(|| {
            AttrError::Syntax(self.error(format!("<{}> is missing attribute '{key}'", self.name())))
        })
    }

    /// An element with exactly the attributes x, y and z.
    pub(crate) fn xyz(&self) -> Result<Vec3, AttrError> {
        self.check_attrs(&["x", "y", "z"])?;
        Ok(Vec3::new(
            self.required("x")?,
            self.required("y")?,
            self.required("z")?,
        ))
    }
}

/// Iterator over the children of an [`Element`].
pub(crate) struct Children<'d> {
    doc: &'d Document<'d>,
    next: u32,
}

impl<'d> Iterator for Children<'d> {
    type Item = Element<'d>;

    fn next(&mut self) -> Option<Element<'d>> {
        let index = self.next;
        let node = self.doc.nodes.get(index as usize)?;
        self.next = node.next_sibling;
        Some(Element {
            doc: self.doc,
            index,
        })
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
        let doc = parse(t).unwrap();
        let root = doc.root();
        assert_eq!(root.name(), "A");
        assert_eq!(root.line(), 2);
        assert_eq!(root.attr("x"), Some("1 & 2"));
        let children: Vec<Element> = root.children().collect();
        assert_eq!(children.len(), 2);
        assert_eq!(children[0].line(), 3);
        let c = children[1];
        assert_eq!(c.name(), "C");
        assert_eq!(c.line(), 4);
        let d: Vec<Element> = c.children().collect();
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].line(), 5);
        assert_eq!(d[0].attr("y"), Some("z"));
        assert_eq!(children[0].children().count(), 0);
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
        assert_eq!(parse(&doc).unwrap().root().attr("v"), Some(s));
    }

    #[test]
    fn lines_stay_right_deep_into_a_long_document() {
        // 40,000 lines of elements, then a fault on line 40,002 (the root is on line 1).
        let mut t = String::from("<Root>\n");
        for i in 0..40_000 {
            t.push_str(&format!("  <E i=\"{i}\"/>\n"));
        }
        let good = format!("{t}</Root>\n");
        let doc = parse(&good).unwrap();
        let last = doc.root().children().last().unwrap();
        assert_eq!(last.attr("i"), Some("39999"));
        assert_eq!(last.line(), 40_001);
        assert_eq!(doc.root().children().nth(20_000).unwrap().line(), 20_002);
        // Faults found by quick-xml, by the tree and by the attribute scanner.
        for (tail, what) in [
            ("  <E i=\"1\"></F>\n</Root>\n", "expected `</E>`"),
            ("  <E i=\"1\" i=\"2\"/>\n</Root>\n", "duplicate"),
            ("  <E i=1/>\n</Root>\n", "quotes"),
        ] {
            let e = parse(&format!("{t}{tail}")).unwrap_err();
            assert_eq!(e.line, 40_002, "{what}: {e:?}");
            assert!(e.message.contains(what), "{e:?}");
        }
        let e = parse(&format!("{t}</Root>\n<After/>\n")).unwrap_err();
        assert_eq!(
            (e.line, e.message.as_str()),
            (40_003, "content after the root element")
        );
        let e = parse(&t).unwrap_err();
        assert!(e.message.contains("<Root> (line 1) is not closed"), "{e:?}");
        assert_eq!(e.line, 40_002);
    }

    #[test]
    fn attributes_are_scanned_as_xml_says() {
        let doc = parse(
            "<A one='1' two = \"a 'b'\" tab=\"x\ty&#x41;\" lt=\"&lt;&amp;\" e=\"\"\n   last=\"z\"/>",
        )
        .unwrap();
        let a = doc.root();
        let attrs: Vec<(&str, &str)> = a.attrs().collect();
        assert_eq!(
            attrs,
            [
                ("one", "1"),
                ("two", "a 'b'"),
                ("tab", "x yA"),
                ("lt", "<&"),
                ("e", ""),
                ("last", "z")
            ]
        );
        assert_eq!(a.attr("missing"), None);
        for (bad, cause) in [
            ("<A x/>", "'x' is not followed by '='"),
            ("<A x=1/>", "the value of 'x' is not in quotes"),
            ("<A x=\"&bogus;\"/>", "the value of 'x'"),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(
                e.message.starts_with("bad attribute in <A>: "),
                "{bad}: {e:?}"
            );
            assert!(e.message.contains(cause), "{bad}: {e:?}");
        }
    }

    #[test]
    fn duplicates_are_found_among_few_and_many_attributes() {
        // Keys of one length and first letter share a sketch bit and must still differ.
        let ok = parse("<A ab=\"1\" ac=\"2\" ad=\"3\"/>").unwrap();
        assert_eq!(ok.root().attr("ad"), Some("3"));
        let e = parse("<A ab=\"1\" ac=\"2\" ab=\"3\"/>").unwrap_err();
        assert!(e.message.contains("duplicate attribute 'ab'"), "{e:?}");
        // Past the scan limit the keys go into a set: a repeat of an early and of a late one.
        let many: String = (0..40).map(|i| format!(" k{i}=\"{i}\"")).collect();
        let doc = format!("<A{many}/>");
        assert_eq!(parse(&doc).unwrap().root().attrs().count(), 40);
        for repeat in ["k3", "k39"] {
            let e = parse(&format!("<A{many} {repeat}=\"x\"/>")).unwrap_err();
            assert!(
                e.message
                    .contains(&format!("duplicate attribute '{repeat}'")),
                "{e:?}"
            );
        }
    }

    #[test]
    fn children_link_in_document_order() {
        let doc = parse("<R><A><A1/><A2><X/></A2></A><B/><C><C1/></C></R>").unwrap();
        fn names<'d>(e: Element<'d>) -> Vec<&'d str> {
            e.children().map(|c| c.name()).collect()
        }
        let r = doc.root();
        assert_eq!(names(r), ["A", "B", "C"]);
        let kids: Vec<Element> = r.children().collect();
        assert_eq!(names(kids[0]), ["A1", "A2"]);
        assert!(names(kids[1]).is_empty());
        assert_eq!(names(kids[2]), ["C1"]);
        assert_eq!(names(kids[0].children().nth(1).unwrap()), ["X"]);
    }

    #[test]
    fn line_of_counts_from_the_start() {
        let t = "a\nb\n\nc";
        assert_eq!(line_of(t, 0), 1);
        assert_eq!(line_of(t, 2), 2);
        assert_eq!(line_of(t, 5), 4);
        assert_eq!(line_of(t, 99), 4);
        let long = "x\n".repeat(1000);
        assert_eq!(line_of(&long, long.len()), 1001);
        assert_eq!(count_newlines(long.as_bytes()), 1000);
    }

    #[test]
    fn the_fast_number_path_gives_what_parse_gives() {
        let mut state = 11u64;
        let mut next = move |n: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % n
        };
        let mut cases: Vec<String> = [
            "0",
            "-0",
            "5.",
            ".5",
            "-.5",
            "007.250",
            "123.456789",
            "0.1",
            "0.3",
            "999999999999999",
            "9999999999999999",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1e3",
            "+1",
            "-",
            ".",
            "",
            "1.2.3",
            "1,5",
            "inf",
            "NaN",
            "12a",
            "-1.797693134862315",
            "4503599627370497",
            "0.000123456789012345",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for _ in 0..20_000 {
            let int: String = (0..next(12))
                .map(|_| char::from(b'0' + next(10) as u8))
                .collect();
            let frac: String = (0..next(25))
                .map(|_| char::from(b'0' + next(10) as u8))
                .collect();
            let sign = if next(3) == 0 { "-" } else { "" };
            let point = if frac.is_empty() && next(2) == 0 {
                ""
            } else {
                "."
            };
            cases.push(format!("{sign}{int}{point}{frac}"));
        }
        for c in &cases {
            let want = c.parse::<f64>().ok();
            let got = parse_f64(c);
            assert_eq!(
                got.map(f64::to_bits),
                want.map(f64::to_bits),
                "{c:?}: {got:?} vs {want:?}"
            );
        }
    }
}
