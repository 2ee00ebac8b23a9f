//! The stage as typed prims, and its USDA text (`#usda 1.0`).
//!
//! Values are kept as USDA literals, formatted once by the helpers here ([`f`], [`v3`],
//! [`points`], ...), so the text writer only lays them out. Every float is written as the
//! shortest text that reads back as the same `f32` or `f64`.

use std::fmt::Write as _;

/// One attribute: its declared type (`float`, `point3f[]`, `uniform token[]`, ...), a
/// default value and/or time samples, a connection, and metadata (`interpolation`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Attr {
    pub(crate) ty: String,
    pub(crate) name: String,
    pub(crate) value: Option<String>,
    pub(crate) samples: Vec<(f64, String)>,
    pub(crate) connect: Option<String>,
    pub(crate) meta: Vec<(String, String)>,
}

/// One prim: `def TYPE "name" (metadata) { attributes, relationships, children }`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Prim {
    /// `def` or `over`.
    pub(crate) specifier: &'static str,
    pub(crate) ty: String,
    pub(crate) name: String,
    /// Metadata lines, e.g. `prepend apiSchemas = ["ShapingAPI"]`, `kind = "component"`.
    pub(crate) meta: Vec<String>,
    pub(crate) attrs: Vec<Attr>,
    /// `rel NAME = </target>`.
    pub(crate) rels: Vec<(String, String)>,
    pub(crate) children: Vec<Prim>,
}

impl Prim {
    pub(crate) fn def(ty: &str, name: &str) -> Prim {
        Prim {
            specifier: "def",
            ty: ty.to_string(),
            name: name.to_string(),
            meta: Vec::new(),
            attrs: Vec::new(),
            rels: Vec::new(),
            children: Vec::new(),
        }
    }

    /// Add `ty name = value`.
    pub(crate) fn set(&mut self, ty: &str, name: &str, value: impl Into<String>) -> &mut Attr {
        self.attrs.push(Attr {
            ty: ty.to_string(),
            name: name.to_string(),
            value: Some(value.into()),
            samples: Vec::new(),
            connect: None,
            meta: Vec::new(),
        });
        self.attrs.last_mut().expect("just pushed")
    }

    /// Add `ty name.connect = </path>`.
    pub(crate) fn connect(&mut self, ty: &str, name: &str, target: &str) {
        self.attrs.push(Attr {
            ty: ty.to_string(),
            name: name.to_string(),
            value: None,
            samples: Vec::new(),
            connect: Some(target.to_string()),
            meta: Vec::new(),
        });
    }

    /// Add an attribute with no value (a shader's output).
    pub(crate) fn declare(&mut self, ty: &str, name: &str) {
        self.attrs.push(Attr {
            ty: ty.to_string(),
            name: name.to_string(),
            value: None,
            samples: Vec::new(),
            connect: None,
            meta: Vec::new(),
        });
    }

    /// The attribute `name`, when there is one.
    pub(crate) fn attr_mut(&mut self, name: &str) -> Option<&mut Attr> {
        self.attrs.iter_mut().find(|a| a.name == name)
    }

    /// A child name not yet taken among `taken`: `base`, else `base_1`, `base_2`, ...
    pub(crate) fn unique(taken: &[Prim], base: &str) -> String {
        if !taken.iter().any(|p| p.name == base) {
            return base.to_string();
        }
        (1..)
            .map(|k| format!("{base}_{k}"))
            .find(|n| !taken.iter().any(|p| &p.name == n))
            .unwrap_or_else(|| base.to_string())
    }
}

impl Attr {
    /// `interpolation = "vertex"` and the like.
    pub(crate) fn with_meta(&mut self, key: &str, value: &str) -> &mut Attr {
        self.meta.push((key.to_string(), value.to_string()));
        self
    }
}

/// A layer: its metadata lines and root prims.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Layer {
    /// Layer metadata lines (`upAxis = "Y"`, `subLayers = [@shot.usda@]`, ...).
    pub(crate) meta: Vec<String>,
    pub(crate) prims: Vec<Prim>,
}

impl Layer {
    /// The layer as USDA text.
    pub(crate) fn to_usda(&self) -> String {
        let mut out = String::from("#usda 1.0\n(\n");
        for m in &self.meta {
            let _ = writeln!(out, "    {m}");
        }
        out.push_str(")\n");
        for p in &self.prims {
            out.push('\n');
            write_prim(&mut out, p, 0);
        }
        out
    }
}

fn write_prim(out: &mut String, p: &Prim, depth: usize) {
    let pad = "    ".repeat(depth);
    let ty = if p.ty.is_empty() {
        String::new()
    } else {
        format!("{} ", p.ty)
    };
    let _ = write!(out, "{pad}{} {ty}{}", p.specifier, quote(&p.name));
    if !p.meta.is_empty() {
        let _ = writeln!(out, " (");
        for m in &p.meta {
            let _ = writeln!(out, "{pad}    {m}");
        }
        let _ = write!(out, "{pad})");
    }
    let _ = writeln!(out, "\n{pad}{{");
    for a in &p.attrs {
        write_attr(out, a, &pad);
    }
    for (name, target) in &p.rels {
        let _ = writeln!(out, "{pad}    rel {name} = <{target}>");
    }
    for (i, c) in p.children.iter().enumerate() {
        if i > 0 || !p.attrs.is_empty() || !p.rels.is_empty() {
            out.push('\n');
        }
        write_prim(out, c, depth + 1);
    }
    let _ = writeln!(out, "{pad}}}");
}

fn write_attr(out: &mut String, a: &Attr, pad: &str) {
    let meta = if a.meta.is_empty() {
        String::new()
    } else {
        let inner: Vec<String> = a.meta.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        format!(" ({})", inner.join("; "))
    };
    if let Some(target) = &a.connect {
        let _ = writeln!(out, "{pad}    {} {}.connect = <{target}>", a.ty, a.name);
    }
    match &a.value {
        Some(v) => {
            let _ = writeln!(out, "{pad}    {} {} = {v}{meta}", a.ty, a.name);
        }
        None if a.connect.is_none() && a.samples.is_empty() => {
            let _ = writeln!(out, "{pad}    {} {}{meta}", a.ty, a.name);
        }
        None => {}
    }
    if !a.samples.is_empty() {
        let _ = writeln!(out, "{pad}    {} {}.timeSamples = {{", a.ty, a.name);
        for (t, v) in &a.samples {
            let _ = writeln!(out, "{pad}        {}: {v},", f(*t));
        }
        let _ = writeln!(out, "{pad}    }}");
    }
}

/// A string literal with quotes and backslashes escaped.
pub(crate) fn quote(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for c in s.chars() {
        match c {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            '\n' => q.push_str("\\n"),
            c if c.is_control() => {}
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// An asset path literal `@path@` (an `@` in the path is dropped: USDA has no escape for it
/// outside `@@@` strings).
pub(crate) fn asset(path: &str) -> String {
    format!("@{}@", path.replace('@', ""))
}

/// A number (non-finite values are written as 0: the writers check them first).
pub(crate) fn f(x: f64) -> String {
    if !x.is_finite() {
        return "0".into();
    }
    let s = format!("{x}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

/// A number of an `f32` attribute, at `f32` precision.
pub(crate) fn f32t(x: f64) -> String {
    let x = x as f32;
    if !x.is_finite() {
        return "0".into();
    }
    let s = format!("{x}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

/// A tuple `(a, b, c)` of `f64`s.
pub(crate) fn v3(v: [f64; 3]) -> String {
    format!("({}, {}, {})", f(v[0]), f(v[1]), f(v[2]))
}

/// A tuple `(a, b, c)` at `f32` precision.
pub(crate) fn v3f(v: [f64; 3]) -> String {
    format!("({}, {}, {})", f32t(v[0]), f32t(v[1]), f32t(v[2]))
}

/// A quaternion `(w, x, y, z)` (USDA's order: the real part first).
pub(crate) fn quat(w: f64, x: f64, y: f64, z: f64) -> String {
    format!("({}, {}, {}, {})", f32t(w), f32t(x), f32t(y), f32t(z))
}

/// An array of `N`-tuples of `f32`s.
pub(crate) fn tuples<const N: usize>(items: &[[f32; N]]) -> String {
    let mut s = String::with_capacity(items.len() * N * 10 + 2);
    s.push('[');
    for (i, t) in items.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push('(');
        for (k, x) in t.iter().enumerate() {
            if k > 0 {
                s.push_str(", ");
            }
            s.push_str(&f32t(f64::from(*x)));
        }
        s.push(')');
    }
    s.push(']');
    s
}

/// An `int[]` literal.
pub(crate) fn ints(items: &[u32]) -> String {
    let body: Vec<String> = items.iter().map(u32::to_string).collect();
    format!("[{}]", body.join(", "))
}

/// A `token[]` or `string[]` literal.
pub(crate) fn strings(items: &[&str]) -> String {
    let body: Vec<String> = items.iter().map(|s| quote(s)).collect();
    format!("[{}]", body.join(", "))
}

/// A 4x4 matrix literal from glTF's column-major 16 numbers: USD's matrices act on row
/// vectors, so glTF's columns are USD's rows (the translation in the fourth row).
pub(crate) fn matrix(m: &[f32; 16]) -> String {
    let rows: Vec<String> = m
        .chunks(4)
        .map(|c| {
            format!(
                "({}, {}, {}, {})",
                f32t(f64::from(c[0])),
                f32t(f64::from(c[1])),
                f32t(f64::from(c[2])),
                f32t(f64::from(c[3]))
            )
        })
        .collect();
    format!("( {} )", rows.join(", "))
}

/// A valid USD prim name from any text: letters, digits and `_`, not starting with a
/// digit (empty text gives `fallback`).
pub(crate) fn identifier(name: &str, fallback: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() {
        s = fallback.to_string();
    }
    if s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usd_names_are_identifiers() {
        assert_eq!(identifier("Cube.001", "x"), "Cube_001");
        assert_eq!(identifier("3d", "x"), "_3d");
        assert_eq!(identifier("", "mesh"), "mesh");
        assert_eq!(identifier("chr_bust", "x"), "chr_bust");
    }

    #[test]
    fn usd_numbers_read_back_exactly() {
        assert_eq!(f(1.0), "1");
        assert_eq!(f(0.1), "0.1");
        assert_eq!(f32t(0.1), "0.1");
        assert_eq!(f(f64::NAN), "0");
        assert_eq!(quote("a\"b"), "\"a\\\"b\"");
    }

    #[test]
    fn usd_layer_text_lays_out_prims_attributes_and_samples() {
        let mut p = Prim::def("Xform", "root");
        p.set("double3", "xformOp:translate", v3([1.0, 2.0, 3.5]));
        let mut c = Prim::def("SphereLight", "key");
        c.attrs.push(Attr {
            ty: "float".into(),
            name: "inputs:intensity".into(),
            value: None,
            samples: vec![(0.0, "1".into()), (12.0, "2".into())],
            connect: None,
            meta: Vec::new(),
        });
        p.children.push(c);
        let layer = Layer {
            meta: vec!["upAxis = \"Y\"".into()],
            prims: vec![p],
        };
        let text = layer.to_usda();
        assert!(text.starts_with("#usda 1.0\n(\n    upAxis = \"Y\"\n)\n"));
        assert!(text.contains("double3 xformOp:translate = (1, 2, 3.5)"));
        assert!(text.contains(
            "float inputs:intensity.timeSamples = {\n            0: 1,\n            12: 2,\n"
        ));
    }
}
