//! MATLAB Fuzzy Logic Toolbox `.fis` writer (also read by Octave's fuzzy-logic-toolkit and
//! fuzzylite).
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
