//! MATLAB Fuzzy Logic Toolbox `.fis` writer and reader (the format is also read by Octave's
//! fuzzy-logic-toolkit and fuzzylite).
//!
//! Shapes map to `trimf` and `trapmf`; a left shoulder `(a,1) (b,0)` becomes
//! `trapmf [lo lo a b]` and a right shoulder `(a,0) (b,1)` becomes `trapmf [a b hi hi]`,
//! with `lo`/`hi` the variable's range (the same inside the range, which is all an
//! evaluation sees since inputs are clamped). A point list of any other shape has no
//! `.fis` equivalent: it is written as the `trapmf` through its first and last points of
//! full membership and its support, and [`write_checked`] reports it.

use super::{Shape, System, Variable};
use std::fmt::Write as _;

fn mf(v: &Variable, shape: Shape, points: &[(f64, f64)]) -> (String, [f64; 4], bool) {
    let (lo, hi) = v.range;
    match shape {
        Shape::Triangle { a, b, c } => ("trimf".into(), [a, b, c, f64::NAN], true),
        Shape::Trapezoid { a, b, c, d } => ("trapmf".into(), [a, b, c, d], true),
        Shape::LeftShoulder { a, b } => ("trapmf".into(), [lo.min(a), lo.min(a), a, b], true),
        Shape::RightShoulder { a, b } => ("trapmf".into(), [a, b, hi.max(b), hi.max(b)], true),
        Shape::Other => {
            let first = points.first().map_or(lo, |p| p.0);
            let last = points.last().map_or(hi, |p| p.0);
            let top: Vec<f64> = points.iter().filter(|p| p.1 >= 1.0).map(|p| p.0).collect();
            let b = top.first().copied().unwrap_or(first);
            let c = top.last().copied().unwrap_or(last);
            ("trapmf".into(), [first, b, c, last], false)
        }
    }
}

fn write_var(out: &mut String, section: &str, v: &Variable, exact: &mut Vec<String>) {
    let _ = writeln!(out, "[{section}]");
    let _ = writeln!(out, "Name='{}'", v.name);
    let _ = writeln!(out, "Range=[{} {}]", v.range.0, v.range.1);
    let _ = writeln!(out, "NumMFs={}", v.terms.len());
    for (i, t) in v.terms.iter().enumerate() {
        let (kind, p, ok) = mf(v, t.membership.shape(), t.membership.points());
        if !ok {
            exact.push(format!("{}.{}", v.name, t.name));
        }
        let params = if kind == "trimf" {
            format!("{} {} {}", p[0], p[1], p[2])
        } else {
            format!("{} {} {} {}", p[0], p[1], p[2], p[3])
        };
        let _ = writeln!(out, "MF{}='{}':'{kind}',[{params}]", i + 1, t.name);
    }
    out.push('\n');
}

/// Writes the `.fis` text and lists the terms that could not be written exactly
/// (`variable.term`); empty when the file is exact.
pub fn write_checked(s: &System) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut inexact = Vec::new();
    out.push_str("[System]\n");
    let _ = writeln!(out, "Name='{}'", s.name());
    out.push_str("Type='mamdani'\nVersion=2.0\n");
    let _ = writeln!(out, "NumInputs={}", s.inputs().len());
    let _ = writeln!(out, "NumOutputs={}", s.outputs().len());
    let _ = writeln!(out, "NumRules={}", s.rule_count());
    out.push_str(
        "AndMethod='min'\nOrMethod='max'\nImpMethod='min'\nAggMethod='max'\nDefuzzMethod='centroid'\n\n",
    );
    for (i, v) in s.inputs().iter().enumerate() {
        write_var(&mut out, &format!("Input{}", i + 1), v, &mut inexact);
    }
    for (i, v) in s.outputs().iter().enumerate() {
        write_var(&mut out, &format!("Output{}", i + 1), v, &mut inexact);
    }
    out.push_str("[Rules]\n");
    let n_in = s.inputs().len();
    let n_out = s.outputs().len();
    for r in s.rules() {
        let mut ins = vec![0i64; n_in];
        for c in &r.antecedent {
            let t = c.term as i64 + 1;
            ins[c.input] = if c.negated { -t } else { t };
        }
        let mut outs = vec![0i64; n_out];
        for c in &r.consequent {
            outs[c.output] = c.term as i64 + 1;
        }
        let join = |v: &[i64]| {
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(out, "{}, {} ({}) : 1", join(&ins), join(&outs), r.weight);
    }
    (out, inexact)
}

/// Writes the system as a MATLAB `.fis` file (see the module docs for shape mapping).
pub fn write(s: &System) -> String {
    write_checked(s).0
}

fn fis_err(line: usize, message: impl Into<String>) -> super::FuzzyError {
    super::FuzzyError::Fis {
        line,
        message: message.into(),
    }
}

/// `'text'` → `text`.
fn unquote(v: &str) -> &str {
    let v = v.trim();
    v.strip_prefix('\'')
        .and_then(|v| v.strip_suffix('\''))
        .unwrap_or(v)
}

fn numbers(v: &str, line: usize) -> Result<Vec<f64>, super::FuzzyError> {
    let inner = v.trim().trim_start_matches('[').trim_end_matches(']');
    inner
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| fis_err(line, format!("'{t}' is not a finite number")))
        })
        .collect()
}

/// One `[InputN]` or `[OutputN]` section as read: its keys, before they are checked.
struct VarSection {
    line: usize,
    name: Option<String>,
    range: Option<(f64, f64)>,
    mfs: Vec<(usize, usize, super::Term)>,
}

impl VarSection {
    fn new(line: usize) -> VarSection {
        VarSection {
            line,
            name: None,
            range: None,
            mfs: Vec::new(),
        }
    }

    /// One `Key=Value` line of the section (`Name`, `Range`, `MFn`; others are ignored).
    fn read_key(&mut self, key: &str, value: &str, line: usize) -> Result<(), super::FuzzyError> {
        match key {
            "Name" => self.name = Some(unquote(value).to_string()),
            "Range" => match numbers(value, line)?.as_slice() {
                [lo, hi] if lo < hi => self.range = Some((*lo, *hi)),
                _ => {
                    return Err(fis_err(
                        line,
                        format!("Range {value} must be [lo hi] with lo < hi"),
                    ))
                }
            },
            "NumMFs" => {}
            k if k.starts_with("MF") => {
                let idx: usize = k[2..]
                    .parse()
                    .map_err(|_| fis_err(line, format!("bad key '{k}'")))?;
                // 'name':'kind',[params]
                let (name, rest) = value
                    .split_once(':')
                    .ok_or_else(|| fis_err(line, "expected 'name':'type',[params]"))?;
                let (kind, params) = rest
                    .split_once(',')
                    .ok_or_else(|| fis_err(line, "expected 'name':'type',[params]"))?;
                let name = unquote(name).to_string();
                let m = mf_from(unquote(kind), &numbers(params, line)?, line, &name)?;
                self.mfs.push((idx, line, super::Term::new(name, m)));
            }
            _ => {}
        }
        Ok(())
    }

    /// The variable the section describes, once it has a name, a range and terms `MF1`,
    /// `MF2`, ... without gaps; `kind` is `input` or `output`, for the messages.
    fn into_variable(mut self, kind: &str) -> Result<super::Variable, super::FuzzyError> {
        let n = self
            .name
            .clone()
            .ok_or_else(|| fis_err(self.line, format!("{kind} without Name")))?;
        let range = self
            .range
            .ok_or_else(|| fis_err(self.line, format!("{kind} '{n}' without Range")))?;
        self.mfs.sort_by_key(|m| m.0);
        for (k, m) in self.mfs.iter().enumerate() {
            if m.0 != k + 1 {
                return Err(fis_err(m.1, format!("{kind} '{n}': expected MF{}", k + 1)));
            }
        }
        Ok(super::Variable::new(
            n,
            range,
            self.mfs.into_iter().map(|m| m.2).collect(),
        ))
    }
}

/// The file's lines sorted into their sections, before anything is checked across them.
struct Sections {
    /// `[System]`'s keys: key, unquoted value, line.
    system: Vec<(String, String, usize)>,
    inputs: Vec<VarSection>,
    outputs: Vec<VarSection>,
    /// `[Rules]`' lines with their numbers.
    rule_lines: Vec<(usize, String)>,
    /// The number of the file's last line, for errors about the whole system.
    last: usize,
}

impl Sections {
    /// Sort the lines of `text` (comments and blank lines skipped) into their sections.
    fn read(text: &str) -> Result<Sections, super::FuzzyError> {
        let mut sections = Sections {
            system: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            rule_lines: Vec::new(),
            last: 1,
        };
        let mut section = String::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            sections.last = line;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('%') || l.starts_with('#') {
                continue;
            }
            if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
                section = name.to_string();
                sections.open(&section, line)?;
                continue;
            }
            if section == "Rules" {
                sections.rule_lines.push((line, l.to_string()));
                continue;
            }
            let (key, value) = l
                .split_once('=')
                .ok_or_else(|| fis_err(line, format!("expected Key=Value, found '{l}'")))?;
            let (key, value) = (key.trim(), value.trim());
            let var = match section.as_str() {
                "System" => {
                    sections
                        .system
                        .push((key.to_string(), unquote(value).to_string(), line));
                    continue;
                }
                s if s.starts_with("Input") => sections.inputs.last_mut(),
                s if s.starts_with("Output") => sections.outputs.last_mut(),
                _ => return Err(fis_err(line, "a key outside any section")),
            }
            .ok_or_else(|| fis_err(line, "a key outside any section"))?;
            var.read_key(key, value, line)?;
        }
        Ok(sections)
    }

    /// A `[section]` header at `line`: inputs and outputs must come numbered 1, 2, ...
    fn open(&mut self, section: &str, line: usize) -> Result<(), super::FuzzyError> {
        if let Some(k) = section.strip_prefix("Input") {
            if k.parse::<usize>().ok() != Some(self.inputs.len() + 1) {
                return Err(fis_err(
                    line,
                    format!("expected [Input{}]", self.inputs.len() + 1),
                ));
            }
            self.inputs.push(VarSection::new(line));
        } else if let Some(k) = section.strip_prefix("Output") {
            if k.parse::<usize>().ok() != Some(self.outputs.len() + 1) {
                return Err(fis_err(
                    line,
                    format!("expected [Output{}]", self.outputs.len() + 1),
                ));
            }
            self.outputs.push(VarSection::new(line));
        } else if section != "System" && section != "Rules" {
            return Err(fis_err(line, format!("unknown section [{section}]")));
        }
        Ok(())
    }

    /// The `[System]` entry of `key`.
    fn system_key(&self, key: &str) -> Option<&(String, String, usize)> {
        self.system.iter().find(|(k, _, _)| k == key)
    }

    /// Refuse `[System]` methods other than the ones this engine implements.
    fn check_methods(&self) -> Result<(), super::FuzzyError> {
        for (key, want) in [
            ("Type", "mamdani"),
            ("AndMethod", "min"),
            ("OrMethod", "max"),
            ("ImpMethod", "min"),
            ("AggMethod", "max"),
            ("DefuzzMethod", "centroid"),
        ] {
            if let Some((_, v, line)) = self.system_key(key) {
                if !v.eq_ignore_ascii_case(want) {
                    return Err(fis_err(
                        *line,
                        format!(
                            "{key}='{v}' is not supported; this engine implements {key}='{want}'"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn mf_from(
    kind: &str,
    p: &[f64],
    line: usize,
    name: &str,
) -> Result<super::Membership, super::FuzzyError> {
    use super::Membership;
    let bad = |m: String| fis_err(line, format!("term '{name}': {m}"));
    let (a, b, c, d) = match (kind, p) {
        ("trimf", [a, b, c]) => (*a, *b, *b, *c),
        ("trapmf", [a, b, c, d]) => (*a, *b, *c, *d),
        ("trimf" | "trapmf", _) => {
            return Err(bad(format!(
                "{kind} takes {} parameters, got {}",
                if kind == "trimf" { 3 } else { 4 },
                p.len()
            )))
        }
        _ => {
            return Err(bad(format!(
                "membership type '{kind}' is not supported (trimf and trapmf are)"
            )))
        }
    };
    if !(a <= b && b <= c && c <= d) {
        return Err(bad(format!("parameters must not decrease: {p:?}")));
    }
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(4);
    if a < b {
        pts.push((a, 0.0));
    }
    pts.push((b, 1.0));
    if c > b {
        pts.push((c, 1.0));
    }
    if d > c {
        pts.push((d, 0.0));
    }
    if pts.len() == 1 {
        return Err(bad("a term of zero width has no .fis meaning here".into()));
    }
    Membership::from_points(pts).map_err(|e| bad(e.to_string()))
}

/// Reads a MATLAB `.fis` file (Mamdani, min/max/min/max/centroid, `trimf` and `trapmf`
/// terms, AND rules). Errors carry the 1-based line. A `trapmf` with equal feet and
/// shoulder (`[lo lo a b]`) reads as a shoulder, so the SPICE systems round-trip exactly.
pub fn parse(text: &str) -> Result<System, super::FuzzyError> {
    let sections = Sections::read(text)?;
    sections.check_methods()?;
    let name = sections
        .system_key("Name")
        .map_or("unnamed".to_string(), |(_, v, _)| v.clone());
    let Sections {
        inputs,
        outputs,
        rule_lines,
        last,
        ..
    } = sections;
    let inputs = inputs
        .into_iter()
        .map(|s| s.into_variable("input"))
        .collect::<Result<Vec<_>, _>>()?;
    let outputs = outputs
        .into_iter()
        .map(|s| s.into_variable("output"))
        .collect::<Result<Vec<_>, _>>()?;
    let rules = rule_lines
        .iter()
        .enumerate()
        .map(|(k, (line, l))| parse_rule(k + 1, *line, l, &inputs, &outputs))
        .collect::<Result<Vec<_>, _>>()?;
    System::new(name, inputs, outputs, rules).map_err(|e| fis_err(last, e.to_string()))
}

/// Rule `number`, the `[Rules]` line `l` at `line`:
/// `input term indices, output term indices (weight) : connection`.
fn parse_rule(
    number: usize,
    line: usize,
    l: &str,
    inputs: &[super::Variable],
    outputs: &[super::Variable],
) -> Result<super::Rule, super::FuzzyError> {
    let (n_in, n_out) = (inputs.len(), outputs.len());
    let (body, conn) = l.split_once(':').ok_or_else(|| {
        fis_err(
            line,
            "expected 'antecedent, consequent (weight) : connection'",
        )
    })?;
    let (terms, weight) = body
        .split_once('(')
        .ok_or_else(|| fis_err(line, "missing '(weight)'"))?;
    let weight = numbers(weight.trim_end().trim_end_matches(')'), line)?;
    let [weight] = weight.as_slice() else {
        return Err(fis_err(line, "expected one weight"));
    };
    let all = numbers(&terms.replace(',', " "), line)?;
    if all.len() != n_in + n_out || all.iter().any(|x| x.fract() != 0.0) {
        return Err(fis_err(
            line,
            format!("expected {n_in} input and {n_out} output term indices"),
        ));
    }
    let clauses = rule_antecedent(&all[..n_in], inputs, line)?;
    if conn.trim() == "2" && clauses.len() > 1 {
        return Err(fis_err(line, "OR rules (connection 2) are not supported"));
    }
    let consequent = rule_consequent(&all[n_in..], outputs, line)?;
    Ok(super::Rule {
        number,
        antecedent: clauses,
        consequent,
        weight: *weight,
    })
}

/// A rule's input term indices (0: the input is not used; negative: NOT) as clauses.
fn rule_antecedent(
    indices: &[f64],
    inputs: &[super::Variable],
    line: usize,
) -> Result<Vec<super::Clause>, super::FuzzyError> {
    indices
        .iter()
        .enumerate()
        .filter(|(_, t)| **t != 0.0)
        .map(|(i, t)| {
            let term = t.abs() as usize - 1;
            if term >= inputs[i].terms.len() {
                return Err(fis_err(
                    line,
                    format!("input {} has no term {}", inputs[i].name, term + 1),
                ));
            }
            Ok(super::Clause {
                input: i,
                term,
                negated: *t < 0.0,
            })
        })
        .collect()
}

/// A rule's output term indices (0: the output is not set) as its consequent.
fn rule_consequent(
    indices: &[f64],
    outputs: &[super::Variable],
    line: usize,
) -> Result<Vec<super::Consequent>, super::FuzzyError> {
    indices
        .iter()
        .enumerate()
        .filter(|(_, t)| **t != 0.0)
        .map(|(o, t)| {
            if *t < 0.0 || *t as usize > outputs[o].terms.len() {
                return Err(fis_err(
                    line,
                    format!("output {} has no term {t}", outputs[o].name),
                ));
            }
            Ok(super::Consequent {
                output: o,
                term: *t as usize - 1,
            })
        })
        .collect()
}
