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

struct VarSection {
    line: usize,
    name: Option<String>,
    range: Option<(f64, f64)>,
    mfs: Vec<(usize, usize, super::Term)>,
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
    use super::{Clause, Consequent, Rule, Variable};
    let mut section = String::new();
    let mut system: Vec<(String, String, usize)> = Vec::new();
    let mut inputs: Vec<VarSection> = Vec::new();
    let mut outputs: Vec<VarSection> = Vec::new();
    let mut rule_lines: Vec<(usize, String)> = Vec::new();
    let mut last = 1;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last = line;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('%') || l.starts_with('#') {
            continue;
        }
        if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            section = name.to_string();
            let new = || VarSection {
                line,
                name: None,
                range: None,
                mfs: Vec::new(),
            };
            if let Some(k) = section.strip_prefix("Input") {
                if k.parse::<usize>().ok() != Some(inputs.len() + 1) {
                    return Err(fis_err(
                        line,
                        format!("expected [Input{}]", inputs.len() + 1),
                    ));
                }
                inputs.push(new());
            } else if let Some(k) = section.strip_prefix("Output") {
                if k.parse::<usize>().ok() != Some(outputs.len() + 1) {
                    return Err(fis_err(
                        line,
                        format!("expected [Output{}]", outputs.len() + 1),
                    ));
                }
                outputs.push(new());
            } else if section != "System" && section != "Rules" {
                return Err(fis_err(line, format!("unknown section [{section}]")));
            }
            continue;
        }
        if section == "Rules" {
            rule_lines.push((line, l.to_string()));
            continue;
        }
        let (key, value) = l
            .split_once('=')
            .ok_or_else(|| fis_err(line, format!("expected Key=Value, found '{l}'")))?;
        let (key, value) = (key.trim(), value.trim());
        let var = match section.as_str() {
            "System" => {
                system.push((key.to_string(), unquote(value).to_string(), line));
                continue;
            }
            s if s.starts_with("Input") => inputs.last_mut(),
            s if s.starts_with("Output") => outputs.last_mut(),
            _ => return Err(fis_err(line, "a key outside any section")),
        }
        .ok_or_else(|| fis_err(line, "a key outside any section"))?;
        match key {
            "Name" => var.name = Some(unquote(value).to_string()),
            "Range" => match numbers(value, line)?.as_slice() {
                [lo, hi] if lo < hi => var.range = Some((*lo, *hi)),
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
                var.mfs.push((idx, line, super::Term::new(name, m)));
            }
            _ => {}
        }
    }
    let get = |k: &str| system.iter().find(|(key, _, _)| key == k);
    for (key, want) in [
        ("Type", "mamdani"),
        ("AndMethod", "min"),
        ("OrMethod", "max"),
        ("ImpMethod", "min"),
        ("AggMethod", "max"),
        ("DefuzzMethod", "centroid"),
    ] {
        if let Some((_, v, line)) = get(key) {
            if !v.eq_ignore_ascii_case(want) {
                return Err(fis_err(
                    *line,
                    format!("{key}='{v}' is not supported; this engine implements {key}='{want}'"),
                ));
            }
        }
    }
    let name = get("Name").map_or("unnamed".to_string(), |(_, v, _)| v.clone());
    let build = |secs: Vec<VarSection>, kind: &str| -> Result<Vec<Variable>, super::FuzzyError> {
        secs.into_iter()
            .map(|mut s| {
                let n = s
                    .name
                    .clone()
                    .ok_or_else(|| fis_err(s.line, format!("{kind} without Name")))?;
                let range = s
                    .range
                    .ok_or_else(|| fis_err(s.line, format!("{kind} '{n}' without Range")))?;
                s.mfs.sort_by_key(|m| m.0);
                for (k, m) in s.mfs.iter().enumerate() {
                    if m.0 != k + 1 {
                        return Err(fis_err(m.1, format!("{kind} '{n}': expected MF{}", k + 1)));
                    }
                }
                Ok(Variable::new(
                    n,
                    range,
                    s.mfs.into_iter().map(|m| m.2).collect(),
                ))
            })
            .collect()
    };
    let inputs = build(inputs, "input")?;
    let outputs = build(outputs, "output")?;
    let (n_in, n_out) = (inputs.len(), outputs.len());
    let mut rules = Vec::with_capacity(rule_lines.len());
    for (k, (line, l)) in rule_lines.iter().enumerate() {
        let line = *line;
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
        let clauses: Vec<Clause> = all[..n_in]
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
                Ok(Clause {
                    input: i,
                    term,
                    negated: *t < 0.0,
                })
            })
            .collect::<Result<_, _>>()?;
        if conn.trim() == "2" && clauses.len() > 1 {
            return Err(fis_err(line, "OR rules (connection 2) are not supported"));
        }
        let consequent: Vec<Consequent> = all[n_in..]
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
                Ok(Consequent {
                    output: o,
                    term: *t as usize - 1,
                })
            })
            .collect::<Result<_, _>>()?;
        rules.push(Rule {
            number: k + 1,
            antecedent: clauses,
            consequent,
            weight: *weight,
        });
    }
    System::new(name, inputs, outputs, rules).map_err(|e| fis_err(last, e.to_string()))
}
