//! Mamdani inference: variables, terms, rules, evaluation.

use super::centroid::{area_moment_of, with_scratch, Clipped};
use super::{FuzzyError, Membership};

/// A linguistic term: a name and its membership function.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// The term's name, as rules refer to it (`low`, `bright`).
    pub name: String,
    /// Its membership function over the variable's range.
    pub membership: Membership,
}

impl Term {
    /// A term of this name and membership function.
    pub fn new(name: impl Into<String>, membership: Membership) -> Self {
        Self {
            name: name.into(),
            membership,
        }
    }
}

/// An input or output variable. `range` is `(lo, hi)` with `lo < hi`: inputs are clamped
/// to it, outputs are defuzzified over it. `default` (outputs only) is the value returned
/// when no rule fires for the output; `None` means the range midpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The variable's name, as rules and callers refer to it.
    pub name: String,
    /// `(lo, hi)`, `lo < hi`, in the variable's own unit.
    pub range: (f64, f64),
    /// Its linguistic terms, in declared order (rules refer to them by index).
    pub terms: Vec<Term>,
    /// Outputs only: the value when no rule fires (FCL `DEFAULT`); `None` for the range midpoint.
    pub default: Option<f64>,
}

impl Variable {
    /// A variable with these terms and no `default`.
    pub fn new(name: impl Into<String>, range: (f64, f64), terms: Vec<Term>) -> Self {
        Self {
            name: name.into(),
            range,
            terms,
            default: None,
        }
    }

    /// Index of the term called `name`.
    pub fn term_index(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }

    /// The value used when no rule fires: `default`, else the range midpoint.
    pub fn no_rule_value(&self) -> f64 {
        self.default.unwrap_or(0.5 * (self.range.0 + self.range.1))
    }
}

/// One antecedent clause: `input IS [NOT] term`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clause {
    /// Index of the input variable in [`System::inputs`].
    pub input: usize,
    /// Index of the term in that input's `terms`.
    pub term: usize,
    /// True for `IS NOT`: the clause's degree is 1 minus the term's.
    pub negated: bool,
}

/// One consequent: `output IS term`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Consequent {
    /// Index of the output variable in [`System::outputs`].
    pub output: usize,
    /// Index of the term in that output's `terms`.
    pub term: usize,
}

/// A rule: the conjunction (AND = min) of its clauses implies (min) each consequent,
/// scaled by `weight` (in `[0, 1]`, FCL `WITH`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// The rule's label (FCL `RULE n`), 1-based.
    pub number: usize,
    /// The clauses, all of which must hold (AND = min).
    pub antecedent: Vec<Clause>,
    /// The output terms the rule implies.
    pub consequent: Vec<Consequent>,
    /// In [0, 1]: the rule's strength is multiplied by it (FCL `WITH`, 1 when absent).
    pub weight: f64,
}

/// Inputs clamped into their range.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Clamp {
    /// Name of the input variable.
    pub input: String,
    /// The value given.
    pub given: f64,
    /// The value used: the given one clamped into the variable's range.
    pub used: f64,
}

/// The result of one evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Crisp outputs in declared order.
    pub outputs: Vec<f64>,
    /// Inputs that were outside their range and the values used instead.
    pub clamped: Vec<Clamp>,
    /// Number of rules with a strength above zero.
    pub fired_rules: usize,
    /// E.g. "no rule fired for output 'x'; returned its default 5".
    pub warnings: Vec<String>,
}

/// A rule that fired, for explanations.
#[derive(Debug, Clone, PartialEq)]
pub struct FiredRule {
    /// Position in [`System::rules`].
    pub index: usize,
    /// The rule's FCL number.
    pub number: usize,
    /// The rule in FCL syntax.
    pub text: String,
    /// Its firing strength (min of the clause degrees, times the weight).
    pub strength: f64,
}

/// An evaluation together with why it came out so.
#[derive(Debug, Clone, PartialEq)]
pub struct Explanation {
    /// The crisp outputs, clamps and warnings, as [`System::evaluate`] gives them.
    pub evaluation: Evaluation,
    /// Fired rules, strongest first (ties in rule order).
    pub fired: Vec<FiredRule>,
    /// Per output, per term: the activation (clip level) after max aggregation.
    pub activations: Vec<Vec<f64>>,
}

/// Dense index of complete rules over the grid of input-term tuples.
#[derive(Debug, Clone, PartialEq)]
struct Grid {
    strides: Vec<usize>,
    /// Rule index + 1 per cell; 0 = no rule.
    cells: Vec<u32>,
    /// Outputs per cell in `slots`.
    n_out: usize,
    /// Per cell and output: 1 + the index of the consequent term in the flattened
    /// activation vector, 0 when the cell's rule says nothing about that output.
    slots: Vec<u32>,
    /// Per cell: the rule's weight.
    weights: Vec<f64>,
}

/// Largest term-tuple grid the dense index is built for.
const GRID_LIMIT: usize = 1 << 22;

/// A Mamdani fuzzy inference system: AND = min, implication = min, aggregation = max,
/// centre-of-gravity defuzzification computed exactly (see `super::centroid`).
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    name: String,
    ruleblock: String,
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    rules: Vec<Rule>,
    /// Offset of each output's terms in the flattened activation vector.
    term_offsets: Vec<usize>,
    grid: Option<Grid>,
}

fn check_variable(v: &Variable, kind: &str) -> Result<(), FuzzyError> {
    let (lo, hi) = v.range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(FuzzyError::Invalid(format!(
            "{kind} '{}': range {lo} .. {hi} must be finite with lo < hi",
            v.name
        )));
    }
    if v.terms.is_empty() {
        return Err(FuzzyError::Invalid(format!(
            "{kind} '{}' has no terms",
            v.name
        )));
    }
    for (i, t) in v.terms.iter().enumerate() {
        if v.terms[..i].iter().any(|u| u.name == t.name) {
            return Err(FuzzyError::Invalid(format!(
                "{kind} '{}': term '{}' defined twice",
                v.name, t.name
            )));
        }
    }
    if let Some(d) = v.default {
        if !d.is_finite() {
            return Err(FuzzyError::Invalid(format!(
                "{kind} '{}': default {d} is not finite",
                v.name
            )));
        }
    }
    Ok(())
}

impl System {
    /// Builds and validates a system. Rules refer to inputs, outputs and terms by index.
    pub fn new(
        name: impl Into<String>,
        inputs: Vec<Variable>,
        outputs: Vec<Variable>,
        rules: Vec<Rule>,
    ) -> Result<Self, FuzzyError> {
        Self::with_ruleblock(name, "rules", inputs, outputs, rules)
    }

    /// As [`System::new`], naming the rule block (FCL `RULEBLOCK name`).
    pub fn with_ruleblock(
        name: impl Into<String>,
        ruleblock: impl Into<String>,
        inputs: Vec<Variable>,
        outputs: Vec<Variable>,
        rules: Vec<Rule>,
    ) -> Result<Self, FuzzyError> {
        if inputs.is_empty() || outputs.is_empty() {
            return Err(FuzzyError::Invalid(
                "a system needs at least one input and one output".into(),
            ));
        }
        for v in &inputs {
            check_variable(v, "input")?;
        }
        for v in &outputs {
            check_variable(v, "output")?;
        }
        let all: Vec<&str> = inputs
            .iter()
            .chain(&outputs)
            .map(|v| v.name.as_str())
            .collect();
        for (i, n) in all.iter().enumerate() {
            if all[..i].contains(n) {
                return Err(FuzzyError::Invalid(format!(
                    "variable '{n}' declared twice"
                )));
            }
        }
        for r in &rules {
            let bad = |m: String| FuzzyError::Invalid(format!("rule {}: {m}", r.number));
            if r.antecedent.is_empty() {
                return Err(bad("no antecedent".into()));
            }
            if r.consequent.is_empty() {
                return Err(bad("no consequent".into()));
            }
            if !(0.0..=1.0).contains(&r.weight) {
                return Err(bad(format!("weight {} outside [0, 1]", r.weight)));
            }
            for c in &r.antecedent {
                let v = inputs
                    .get(c.input)
                    .ok_or_else(|| bad(format!("input index {} out of range", c.input)))?;
                if c.term >= v.terms.len() {
                    return Err(bad(format!(
                        "term index {} out of range for '{}'",
                        c.term, v.name
                    )));
                }
            }
            for c in &r.consequent {
                let v = outputs
                    .get(c.output)
                    .ok_or_else(|| bad(format!("output index {} out of range", c.output)))?;
                if c.term >= v.terms.len() {
                    return Err(bad(format!(
                        "term index {} out of range for '{}'",
                        c.term, v.name
                    )));
                }
            }
        }
        let mut outputs = outputs;
        for o in &mut outputs {
            o.default = Some(o.no_rule_value());
        }
        let mut term_offsets = Vec::with_capacity(outputs.len());
        let mut off = 0;
        for o in &outputs {
            term_offsets.push(off);
            off += o.terms.len();
        }
        let grid = build_grid(&inputs, &term_offsets, &rules);
        Ok(Self {
            name: name.into(),
            ruleblock: ruleblock.into(),
            inputs,
            outputs,
            rules,
            term_offsets,
            grid,
        })
    }

    /// The system's name (FCL `FUNCTION_BLOCK`).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The rule block's name (FCL `RULEBLOCK`).
    pub fn ruleblock_name(&self) -> &str {
        &self.ruleblock
    }
    /// Names of the input variables, in declared order.
    pub fn input_names(&self) -> Vec<&str> {
        self.inputs.iter().map(|v| v.name.as_str()).collect()
    }
    /// Names of the output variables, in declared order.
    pub fn output_names(&self) -> Vec<&str> {
        self.outputs.iter().map(|v| v.name.as_str()).collect()
    }
    /// Number of rules.
    pub fn rule_count(&self) -> usize {
        self.rules.len()
    }
    /// The input variables, in declared order.
    pub fn inputs(&self) -> &[Variable] {
        &self.inputs
    }
    /// The output variables, in declared order.
    pub fn outputs(&self) -> &[Variable] {
        &self.outputs
    }
    /// The rules, in declared order.
    pub fn rules(&self) -> &[Rule] {
        &self.rules
    }
    /// Whether evaluation uses the dense term-tuple index (every rule names every input
    /// once, without NOT, and no two rules share an antecedent) instead of a rule scan.
    pub fn is_indexed(&self) -> bool {
        self.grid.is_some()
    }

    /// The rule at `index` in FCL syntax (`if a is x and b is y then u is z, v is w`).
    pub fn rule_text(&self, index: usize) -> Option<String> {
        let r = self.rules.get(index)?;
        let mut s = String::from("if ");
        for (i, c) in r.antecedent.iter().enumerate() {
            if i > 0 {
                s.push_str(" and ");
            }
            let v = &self.inputs[c.input];
            s.push_str(&v.name);
            s.push_str(if c.negated { " is not " } else { " is " });
            s.push_str(&v.terms[c.term].name);
        }
        if r.antecedent.is_empty() {
            s.truncate(0);
        }
        s.push_str(if r.antecedent.is_empty() {
            "then "
        } else {
            " then "
        });
        for (i, c) in r.consequent.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            let v = &self.outputs[c.output];
            s.push_str(&v.name);
            s.push_str(" is ");
            s.push_str(&v.terms[c.term].name);
        }
        if r.weight != 1.0 {
            s.push_str(&format!(" with {}", r.weight));
        }
        Some(s)
    }

    /// Checks the inputs and writes them, clamped, into `xs` (same length as the inputs).
    fn prepare(&self, inputs: &[f64], xs: &mut [f64]) -> Result<Vec<Clamp>, FuzzyError> {
        if inputs.len() != self.inputs.len() {
            return Err(FuzzyError::WrongInputCount {
                expected: self.inputs.len(),
                given: inputs.len(),
            });
        }
        let mut clamped = Vec::new();
        for ((v, &x), slot) in self.inputs.iter().zip(inputs).zip(xs.iter_mut()) {
            if !x.is_finite() {
                return Err(FuzzyError::NotFinite {
                    input: v.name.clone(),
                    value: x,
                });
            }
            let used = x.clamp(v.range.0, v.range.1);
            if used != x {
                clamped.push(Clamp {
                    input: v.name.clone(),
                    given: x,
                    used,
                });
            }
            *slot = used;
        }
        Ok(clamped)
    }

    /// Fires the rules through the dense index (or the scan when there is none).
    /// `act` gets the aggregated activation of every output term.
    fn activate(
        &self,
        xs: &[f64],
        act: &mut [f64],
        mut log: Option<&mut Vec<(usize, f64)>>,
    ) -> usize {
        let Some(grid) = &self.grid else {
            return self.activate_scan(xs, act, log);
        };
        let n = self.inputs.len();
        let total_terms: usize = self.inputs.iter().map(|v| v.terms.len()).sum();
        with_scratch(total_terms, |active: &mut [(usize, f64)]| {
            with_scratch(2 * n + 1, |idx: &mut [usize]| {
                let (start, pos) = idx.split_at_mut(n + 1);
                // Active terms of every input, flattened.
                let mut len = 0;
                for (i, (v, &x)) in self.inputs.iter().zip(xs).enumerate() {
                    start[i] = len;
                    for (t, term) in v.terms.iter().enumerate() {
                        let d = term.membership.degree(x);
                        if d > 0.0 {
                            active[len] = (t, d);
                            len += 1;
                        }
                    }
                    if len == start[i] {
                        return 0;
                    }
                }
                start[n] = len;
                pos.copy_from_slice(&start[..n]);
                // Odometer over the cartesian product of active terms.
                let mut fired = 0;
                loop {
                    let mut cell = 0;
                    let mut strength = f64::INFINITY;
                    for i in 0..n {
                        let (t, d) = active[pos[i]];
                        cell += t * grid.strides[i];
                        strength = strength.min(d);
                    }
                    let r = grid.cells[cell];
                    if r != 0 {
                        let s = strength * grid.weights[cell];
                        if s > 0.0 {
                            fired += 1;
                            let base = cell * grid.n_out;
                            for &slot in &grid.slots[base..base + grid.n_out] {
                                if slot != 0 {
                                    let a = &mut act[slot as usize - 1];
                                    *a = a.max(s);
                                }
                            }
                            if let Some(l) = log.as_deref_mut() {
                                l.push(((r - 1) as usize, s));
                            }
                        }
                    }
                    // Advance.
                    let mut i = n;
                    loop {
                        if i == 0 {
                            return fired;
                        }
                        i -= 1;
                        pos[i] += 1;
                        if pos[i] < start[i + 1] {
                            break;
                        }
                        pos[i] = start[i];
                    }
                }
            })
        })
    }

    /// Reference path: every rule evaluated in turn.
    fn activate_scan(
        &self,
        xs: &[f64],
        act: &mut [f64],
        mut log: Option<&mut Vec<(usize, f64)>>,
    ) -> usize {
        let mut fired = 0;
        for (ri, rule) in self.rules.iter().enumerate() {
            let mut s = 1.0f64;
            for c in &rule.antecedent {
                let d = self.inputs[c.input].terms[c.term]
                    .membership
                    .degree(xs[c.input]);
                s = s.min(if c.negated { 1.0 - d } else { d });
            }
            s *= rule.weight;
            if s > 0.0 {
                fired += 1;
                for c in &rule.consequent {
                    let slot = &mut act[self.term_offsets[c.output] + c.term];
                    *slot = slot.max(s);
                }
                if let Some(l) = log.as_deref_mut() {
                    l.push((ri, s));
                }
            }
        }
        fired
    }

    fn defuzzify(&self, act: &[f64], fired: usize, clamped: Vec<Clamp>) -> Evaluation {
        let mut outputs = Vec::with_capacity(self.outputs.len());
        let mut warnings = Vec::new();
        for (o, v) in self.outputs.iter().enumerate() {
            let off = self.term_offsets[o];
            let alphas = &act[off..off + v.terms.len()];
            let (am, n) = with_scratch(v.terms.len(), |idx: &mut [usize]| {
                let mut n = 0;
                for (t, &alpha) in alphas.iter().enumerate() {
                    if alpha > 0.0 {
                        idx[n] = t;
                        n += 1;
                    }
                }
                let am = area_moment_of(v.range.0, v.range.1, n, |k| Clipped {
                    membership: &v.terms[idx[k]].membership,
                    alpha: alphas[idx[k]],
                });
                (am, n)
            });
            match am.centroid() {
                Some(z) => outputs.push(z.clamp(v.range.0, v.range.1)),
                None => {
                    let d = v.no_rule_value();
                    warnings.push(if n == 0 {
                        format!("no rule fired for output '{}'; returned its default {d}", v.name)
                    } else {
                        format!(
                            "the fired rules give output '{}' an empty set inside its range; returned its default {d}",
                            v.name
                        )
                    });
                    outputs.push(d);
                }
            }
        }
        Evaluation {
            outputs,
            clamped,
            fired_rules: fired,
            warnings,
        }
    }

    /// Clamps, fires and defuzzifies; `act` (one slot per output term, zeroed) receives the
    /// aggregated activations.
    fn run(
        &self,
        inputs: &[f64],
        naive: bool,
        act: &mut [f64],
        log: Option<&mut Vec<(usize, f64)>>,
    ) -> Result<Evaluation, FuzzyError> {
        with_scratch(inputs.len(), |xs: &mut [f64]| {
            let clamped = self.prepare(inputs, xs)?;
            let fired = if naive {
                self.activate_scan(xs, act, log)
            } else {
                self.activate(xs, act, log)
            };
            Ok(self.defuzzify(act, fired, clamped))
        })
    }

    fn total_output_terms(&self) -> usize {
        self.outputs.iter().map(|o| o.terms.len()).sum()
    }

    /// Evaluates the system. `inputs` are in declared order; values outside a range are
    /// clamped and reported in [`Evaluation::clamped`]; NaN or infinite inputs are errors.
    pub fn evaluate(&self, inputs: &[f64]) -> Result<Evaluation, FuzzyError> {
        with_scratch(self.total_output_terms(), |act: &mut [f64]| {
            self.run(inputs, false, act, None)
        })
    }

    /// The reference evaluation: scans every rule instead of using the term-tuple index.
    /// Gives the same result as [`System::evaluate`]; kept for tests and benchmarks.
    pub fn evaluate_naive(&self, inputs: &[f64]) -> Result<Evaluation, FuzzyError> {
        with_scratch(self.total_output_terms(), |act: &mut [f64]| {
            self.run(inputs, true, act, None)
        })
    }

    /// Orders named inputs into declared order. Every input must be given exactly once.
    pub fn order_inputs(&self, inputs: &[(&str, f64)]) -> Result<Vec<f64>, FuzzyError> {
        let mut xs: Vec<Option<f64>> = vec![None; self.inputs.len()];
        for &(name, x) in inputs {
            let i = self
                .inputs
                .iter()
                .position(|v| v.name == name)
                .ok_or_else(|| FuzzyError::UnknownInput(name.to_string()))?;
            if xs[i].replace(x).is_some() {
                return Err(FuzzyError::DuplicateInput(name.to_string()));
            }
        }
        xs.iter()
            .zip(&self.inputs)
            .map(|(x, v)| x.ok_or_else(|| FuzzyError::MissingInput(v.name.clone())))
            .collect()
    }

    /// Evaluates with inputs given by name (each exactly once, any order).
    pub fn evaluate_named(&self, inputs: &[(&str, f64)]) -> Result<Evaluation, FuzzyError> {
        self.evaluate(&self.order_inputs(inputs)?)
    }

    /// Evaluates and lists the fired rules with their strengths.
    pub fn explain(&self, inputs: &[f64]) -> Result<Explanation, FuzzyError> {
        let mut log = Vec::new();
        let mut act = vec![0.0; self.total_output_terms()];
        let evaluation = self.run(inputs, false, &mut act, Some(&mut log))?;
        log.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let fired = log
            .into_iter()
            .map(|(index, strength)| FiredRule {
                index,
                number: self.rules[index].number,
                text: self.rule_text(index).unwrap_or_default(),
                strength,
            })
            .collect();
        let activations = self
            .outputs
            .iter()
            .enumerate()
            .map(|(o, v)| act[self.term_offsets[o]..self.term_offsets[o] + v.terms.len()].to_vec())
            .collect();
        Ok(Explanation {
            evaluation,
            fired,
            activations,
        })
    }
}

fn build_grid(inputs: &[Variable], term_offsets: &[usize], rules: &[Rule]) -> Option<Grid> {
    let n = inputs.len();
    let n_out = term_offsets.len();
    let mut strides = vec![0; n];
    let mut size: usize = 1;
    for i in (0..n).rev() {
        strides[i] = size;
        size = size.checked_mul(inputs[i].terms.len())?;
        if size.checked_mul(n_out.max(1))? > GRID_LIMIT {
            return None;
        }
    }
    if rules.len() >= u32::MAX as usize {
        return None;
    }
    let mut cells = vec![0u32; size];
    let mut slots = vec![0u32; size * n_out];
    let mut weights = vec![0.0; size];
    let mut seen = vec![false; n];
    for (ri, r) in rules.iter().enumerate() {
        if r.antecedent.len() != n {
            return None;
        }
        seen.iter_mut().for_each(|s| *s = false);
        let mut cell = 0;
        for c in &r.antecedent {
            if c.negated || seen[c.input] {
                return None;
            }
            seen[c.input] = true;
            cell += c.term * strides[c.input];
        }
        if cells[cell] != 0 {
            return None;
        }
        cells[cell] = ri as u32 + 1;
        weights[cell] = r.weight;
        for c in &r.consequent {
            let slot = &mut slots[cell * n_out + c.output];
            if *slot != 0 {
                // Two consequents for one output: leave such rule bases to the scan.
                return None;
            }
            *slot = u32::try_from(term_offsets[c.output] + c.term + 1).ok()?;
        }
    }
    Some(Grid {
        strides,
        cells,
        n_out,
        slots,
        weights,
    })
}
