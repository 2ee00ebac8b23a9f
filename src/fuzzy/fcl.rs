//! FCL (IEC 61131-7 Fuzzy Control Language) reader and writer.
//!
//! Reader: keywords are case-insensitive; comments are `(* ... *)` and `// ...`. Accepted:
//!
//! ```text
//! FUNCTION_BLOCK name
//! VAR_INPUT  x : REAL; [RANGE := (lo .. hi);] ... END_VAR
//! VAR_OUTPUT y : REAL; ... END_VAR
//! FUZZIFY x   [RANGE := (lo .. hi);] TERM t := (x, mu) (x, mu) ... ; ... END_FUZZIFY
//! DEFUZZIFY y [RANGE := (lo .. hi);] TERM ...; METHOD : COG; [ACCU : MAX;]
//!             [DEFAULT := value;] END_DEFUZZIFY
//! RULEBLOCK name  [AND : MIN;] [OR : MAX;] [ACT : MIN;] [ACCU : MAX;]
//!   RULE n : IF x IS [NOT] t [AND ...] THEN y IS u [, z IS v | AND z IS v] [WITH w];
//! END_RULEBLOCK
//! END_FUNCTION_BLOCK
//! ```
//!
//! Terms may also be written `trian a b c`, `trape a b c d` (jFuzzyLogic). A variable
//! without a RANGE gets the span of its terms' points. This engine implements AND = MIN,
//! ACT = MIN, ACCU = MAX and METHOD = COG; other methods, OR inside rules, singleton terms
//! and `DEFAULT := NC` are reported as errors rather than silently read differently.
//!
//! Writer: emits every method explicitly (AND/OR/ACT/ACCU in the RULEBLOCK; METHOD,
//! DEFAULT and RANGE in DEFUZZIFY; RANGE in FUZZIFY), upper-case block keywords and
//! lower-case rule keywords, one statement per line. Reading what it writes gives an equal
//! [`System`].

use super::{Clause, Consequent, FuzzyError, Membership, Rule, System, Term, Variable};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Num(f64),
    Assign,
    Colon,
    Semi,
    LParen,
    RParen,
    Comma,
    Dots,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("'{s}'"),
            Tok::Num(x) => format!("number {x}"),
            Tok::Assign => "':='".into(),
            Tok::Colon => "':'".into(),
            Tok::Semi => "';'".into(),
            Tok::LParen => "'('".into(),
            Tok::RParen => "')'".into(),
            Tok::Comma => "','".into(),
            Tok::Dots => "'..'".into(),
        }
    }
}

fn err(line: usize, message: impl Into<String>) -> FuzzyError {
    FuzzyError::Fcl {
        line,
        message: message.into(),
    }
}

fn lex(text: &str) -> Result<Vec<(Tok, usize)>, FuzzyError> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut line = 1;
    while i < b.len() {
        let c = b[i];
        match c {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b' ' | b'\t' | b'\r' => i += 1,
            b'(' if b.get(i + 1) == Some(&b'*') => {
                let open = line;
                i += 2;
                loop {
                    match b.get(i) {
                        None => return Err(err(open, "comment '(*' is never closed with '*)'")),
                        Some(b'*') if b.get(i + 1) == Some(&b')') => {
                            i += 2;
                            break;
                        }
                        Some(b'\n') => {
                            line += 1;
                            i += 1;
                        }
                        Some(_) => i += 1,
                    }
                }
            }
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' => {
                out.push((Tok::LParen, line));
                i += 1;
            }
            b')' => {
                out.push((Tok::RParen, line));
                i += 1;
            }
            b',' => {
                out.push((Tok::Comma, line));
                i += 1;
            }
            b';' => {
                out.push((Tok::Semi, line));
                i += 1;
            }
            b':' if b.get(i + 1) == Some(&b'=') => {
                out.push((Tok::Assign, line));
                i += 2;
            }
            b':' => {
                out.push((Tok::Colon, line));
                i += 1;
            }
            b'.' if b.get(i + 1) == Some(&b'.') => {
                out.push((Tok::Dots, line));
                i += 2;
            }
            b'0'..=b'9' | b'-' | b'+' | b'.' => {
                let s = i;
                i += 1;
                while i < b.len() {
                    let d = b[i];
                    let exp_sign = (d == b'-' || d == b'+') && matches!(b[i - 1], b'e' | b'E');
                    let decimal_point = d == b'.' && b.get(i + 1) != Some(&b'.');
                    if d.is_ascii_digit() || d == b'e' || d == b'E' || exp_sign || decimal_point {
                        i += 1;
                    } else {
                        break;
                    }
                }
                let word = &text[s..i];
                let x: f64 = word
                    .parse()
                    .map_err(|_| err(line, format!("'{word}' is not a number")))?;
                if !x.is_finite() {
                    return Err(err(line, format!("'{word}' is not a finite number")));
                }
                out.push((Tok::Num(x), line));
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let s = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                out.push((Tok::Ident(text[s..i].to_string()), line));
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('?');
                return Err(err(line, format!("unexpected character '{ch}'")));
            }
        }
    }
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, usize)>,
    pos: usize,
    last_line: usize,
}

const BLOCK_WORDS: [&str; 12] = [
    "FUNCTION_BLOCK",
    "END_FUNCTION_BLOCK",
    "VAR_INPUT",
    "VAR_OUTPUT",
    "END_VAR",
    "FUZZIFY",
    "END_FUZZIFY",
    "DEFUZZIFY",
    "END_DEFUZZIFY",
    "RULEBLOCK",
    "END_RULEBLOCK",
    "RULE",
];

impl Parser {
    fn line(&self) -> usize {
        self.toks.get(self.pos).map_or(self.last_line, |t| t.1)
    }
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.0)
    }
    fn peek_kw(&self) -> Option<String> {
        match self.peek() {
            Some(Tok::Ident(s)) => Some(s.to_ascii_uppercase()),
            _ => None,
        }
    }
    fn next(&mut self, what: &str) -> Result<(Tok, usize), FuzzyError> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.clone())
            }
            None => Err(err(
                self.last_line,
                format!("unexpected end of file, expected {what}"),
            )),
        }
    }
    fn expect(&mut self, tok: Tok, what: &str) -> Result<usize, FuzzyError> {
        let (t, line) = self.next(what)?;
        if t == tok {
            Ok(line)
        } else {
            Err(err(
                line,
                format!("expected {what}, found {}", t.describe()),
            ))
        }
    }
    fn ident(&mut self, what: &str) -> Result<(String, usize), FuzzyError> {
        match self.next(what)? {
            (Tok::Ident(s), line) => Ok((s, line)),
            (t, line) => Err(err(
                line,
                format!("expected {what}, found {}", t.describe()),
            )),
        }
    }
    fn keyword(&mut self, kw: &str) -> Result<usize, FuzzyError> {
        let (s, line) = self.ident(kw)?;
        if s.eq_ignore_ascii_case(kw) {
            Ok(line)
        } else {
            Err(err(line, format!("expected {kw}, found '{s}'")))
        }
    }
    fn number(&mut self, what: &str) -> Result<f64, FuzzyError> {
        match self.next(what)? {
            (Tok::Num(x), _) => Ok(x),
            (t, line) => Err(err(
                line,
                format!("expected {what}, found {}", t.describe()),
            )),
        }
    }
    /// `:= (lo .. hi) ;` after RANGE.
    fn range(&mut self) -> Result<(f64, f64), FuzzyError> {
        let line = self.expect(Tok::Assign, "':=' after RANGE")?;
        self.expect(Tok::LParen, "'(' in RANGE")?;
        let lo = self.number("the range's lower bound")?;
        self.expect(Tok::Dots, "'..' in RANGE")?;
        let hi = self.number("the range's upper bound")?;
        self.expect(Tok::RParen, "')' in RANGE")?;
        self.expect(Tok::Semi, "';' after RANGE")?;
        if lo >= hi {
            return Err(err(line, format!("RANGE ({lo} .. {hi}) must have lo < hi")));
        }
        Ok((lo, hi))
    }
    /// `: NAME ;` after a method keyword, returning NAME upper-cased.
    fn method(&mut self, kw: &str) -> Result<(String, usize), FuzzyError> {
        self.expect(Tok::Colon, &format!("':' after {kw}"))?;
        let (m, line) = self.ident(&format!("the {kw} method"))?;
        self.expect(Tok::Semi, &format!("';' after {kw}"))?;
        Ok((m.to_ascii_uppercase(), line))
    }
    /// Fails with "missing END_x" if the next token opens or closes another block.
    fn check_not_block(&self, end: &str, open_line: usize, what: &str) -> Result<(), FuzzyError> {
        match self.peek_kw() {
            Some(k) if k != end && BLOCK_WORDS.contains(&k.as_str()) && k != "RULE" => Err(err(
                self.line(),
                format!("missing {end} for {what} opened on line {open_line} (found {k})"),
            )),
            None if self.peek().is_none() => Err(err(
                self.last_line,
                format!("missing {end} for {what} opened on line {open_line} (end of file)"),
            )),
            _ => Ok(()),
        }
    }
}

fn require_method(got: &str, want: &str, kw: &str, line: usize) -> Result<(), FuzzyError> {
    if got == want {
        Ok(())
    } else {
        Err(err(
            line,
            format!("{kw} : {got} is not supported; this engine implements {kw} : {want}"),
        ))
    }
}

struct Decl {
    name: String,
    line: usize,
    range: Option<(f64, f64)>,
}

struct Block {
    line: usize,
    range: Option<(f64, f64)>,
    terms: Vec<Term>,
    default: Option<f64>,
    method: bool,
}

struct RawClause {
    var: String,
    term: String,
    negated: bool,
}

struct RawRule {
    number: usize,
    line: usize,
    antecedent: Vec<RawClause>,
    consequent: Vec<(String, String)>,
    weight: f64,
}

fn parse_term(p: &mut Parser) -> Result<Term, FuzzyError> {
    let (name, line) = p.ident("a term name")?;
    p.expect(Tok::Assign, "':=' after the term name")?;
    let membership = match p.peek() {
        Some(Tok::LParen) => {
            let mut pts = Vec::new();
            while p.peek() == Some(&Tok::LParen) {
                p.next("'('")?;
                let x = p.number("a point's x")?;
                p.expect(Tok::Comma, "',' between x and membership")?;
                let y = p.number("a point's membership")?;
                p.expect(Tok::RParen, "')' after a point")?;
                pts.push((x, y));
            }
            Membership::from_points(pts)
        }
        Some(Tok::Ident(s)) if s.eq_ignore_ascii_case("trian") => {
            p.next("trian")?;
            let a = p.number("trian a")?;
            let b = p.number("trian b")?;
            let c = p.number("trian c")?;
            Membership::triangle(a, b, c)
        }
        Some(Tok::Ident(s)) if s.eq_ignore_ascii_case("trape") => {
            p.next("trape")?;
            let a = p.number("trape a")?;
            let b = p.number("trape b")?;
            let c = p.number("trape c")?;
            let d = p.number("trape d")?;
            Membership::trapezoid(a, b, c, d)
        }
        Some(Tok::Num(_)) => {
            return Err(err(
                line,
                format!("term '{name}': singleton terms are not supported"),
            ))
        }
        _ => {
            let (t, l) = p.next("a membership function")?;
            return Err(err(
                l,
                format!(
                    "term '{name}': expected points '(x, mu)', trian or trape, found {}",
                    t.describe()
                ),
            ));
        }
    }
    .map_err(|e| match e {
        FuzzyError::BadPoints(m) => err(line, format!("term '{name}': bad points: {m}")),
        other => err(line, format!("term '{name}': {other}")),
    })?;
    p.expect(Tok::Semi, "';' after the term")?;
    Ok(Term::new(name, membership))
}

fn parse_var_block(
    p: &mut Parser,
    end: &str,
    open: usize,
    out: &mut Vec<Decl>,
) -> Result<(), FuzzyError> {
    loop {
        p.check_not_block("END_VAR", open, "the variable declarations")?;
        if p.peek_kw().as_deref() == Some("END_VAR") {
            p.next(end)?;
            return Ok(());
        }
        let (name, line) = p.ident("a variable name")?;
        p.expect(Tok::Colon, "':' after the variable name")?;
        let (ty, tl) = p.ident("a type")?;
        if !ty.eq_ignore_ascii_case("REAL") {
            return Err(err(
                tl,
                format!("variable '{name}': type {ty} is not supported, use REAL"),
            ));
        }
        p.expect(Tok::Semi, "';' after the type")?;
        let mut range = None;
        if p.peek_kw().as_deref() == Some("RANGE") {
            p.next("RANGE")?;
            range = Some(p.range()?);
        }
        out.push(Decl { name, line, range });
    }
}

fn parse_clause(p: &mut Parser) -> Result<RawClause, FuzzyError> {
    let mut negated = false;
    if p.peek_kw().as_deref() == Some("NOT") {
        p.next("NOT")?;
        negated = true;
    }
    if p.peek() == Some(&Tok::LParen) {
        return Err(err(p.line(), "parentheses in rules are not supported"));
    }
    let (var, _) = p.ident("a variable name")?;
    p.keyword("IS")?;
    if p.peek_kw().as_deref() == Some("NOT") {
        p.next("NOT")?;
        negated = !negated;
    }
    let (term, _) = p.ident("a term name")?;
    Ok(RawClause { var, term, negated })
}

fn parse_rule(p: &mut Parser, line: usize) -> Result<RawRule, FuzzyError> {
    let number = match p.next("the rule number")? {
        (Tok::Num(x), _) if x >= 0.0 && x.fract() == 0.0 => x as usize,
        (t, l) => {
            return Err(err(
                l,
                format!("expected a rule number, found {}", t.describe()),
            ))
        }
    };
    p.expect(Tok::Colon, "':' after the rule number")?;
    p.keyword("IF")?;
    let mut antecedent = vec![parse_clause(p)?];
    loop {
        match p.peek_kw().as_deref() {
            Some("AND") => {
                p.next("AND")?;
                antecedent.push(parse_clause(p)?);
            }
            Some("OR") => {
                return Err(err(
                    p.line(),
                    "OR in rules is not supported; split the rule into one rule per alternative",
                ))
            }
            Some("THEN") => {
                p.next("THEN")?;
                break;
            }
            _ => {
                let (t, l) = p.next("AND or THEN")?;
                return Err(err(
                    l,
                    format!("expected AND or THEN, found {}", t.describe()),
                ));
            }
        }
    }
    let mut consequent = Vec::new();
    let mut weight = 1.0;
    loop {
        let (var, _) = p.ident("an output variable")?;
        p.keyword("IS")?;
        let (term, _) = p.ident("a term name")?;
        consequent.push((var, term));
        match p.peek() {
            Some(Tok::Comma) => {
                p.next(",")?;
            }
            Some(Tok::Ident(s)) if s.eq_ignore_ascii_case("AND") => {
                p.next("AND")?;
            }
            Some(Tok::Ident(s)) if s.eq_ignore_ascii_case("WITH") => {
                p.next("WITH")?;
                let wl = p.line();
                weight = p.number("the rule weight")?;
                if !(0.0..=1.0).contains(&weight) {
                    return Err(err(wl, format!("rule weight {weight} is outside [0, 1]")));
                }
                p.expect(Tok::Semi, "';' after the rule")?;
                break;
            }
            _ => {
                p.expect(Tok::Semi, "',', WITH or ';' after the consequent")?;
                break;
            }
        }
    }
    Ok(RawRule {
        number,
        line,
        antecedent,
        consequent,
        weight,
    })
}

/// Everything the blocks of a function block declare, before names are resolved. Names
/// are looked up in hash maps, so reading is linear in the text.
#[derive(Default)]
struct Sections {
    name: String,
    in_decls: Vec<Decl>,
    out_decls: Vec<Decl>,
    /// Names declared so far in VAR_INPUT and VAR_OUTPUT.
    in_names: HashSet<String>,
    out_names: HashSet<String>,
    /// FUZZIFY and DEFUZZIFY blocks by variable name.
    fuzzify: HashMap<String, Block>,
    defuzzify: HashMap<String, Block>,
    rules: Vec<RawRule>,
    ruleblock: Option<String>,
}

/// Parses FCL text into a [`System`]. Errors carry the 1-based line number.
pub fn parse(text: &str) -> Result<System, FuzzyError> {
    let toks = lex(text)?;
    let last_line = toks.last().map_or(1, |t| t.1);
    let mut p = Parser {
        toks,
        pos: 0,
        last_line,
    };
    let mut sections = parse_function_block(&mut p)?;
    let inputs = build_variables(
        &sections.in_decls,
        &mut sections.fuzzify,
        VariableKind::Input,
    )?;
    let outputs = build_variables(
        &sections.out_decls,
        &mut sections.defuzzify,
        VariableKind::Output,
    )?;
    let rules = resolve_rules(&sections.rules, &inputs, &outputs)?;
    System::with_ruleblock(
        sections.name,
        sections.ruleblock.unwrap_or_else(|| "rules".into()),
        inputs,
        outputs,
        rules,
    )
    .map_err(|e| err(last_line, e.to_string()))
}

/// `FUNCTION_BLOCK [name] ... END_FUNCTION_BLOCK`, and nothing after it.
fn parse_function_block(p: &mut Parser) -> Result<Sections, FuzzyError> {
    p.keyword("FUNCTION_BLOCK")?;
    let mut s = Sections {
        name: String::from("unnamed"),
        ..Default::default()
    };
    if let Some(Tok::Ident(n)) = p.peek() {
        if !BLOCK_WORDS.contains(&n.to_ascii_uppercase().as_str()) {
            s.name = n.clone();
            p.pos += 1;
        }
    }
    loop {
        let line = p.line();
        let Some(kw) = p.peek_kw() else {
            return match p.peek() {
                None => Err(err(p.last_line, "missing END_FUNCTION_BLOCK (end of file)")),
                Some(t) => Err(err(
                    line,
                    format!("expected a block keyword, found {}", t.describe()),
                )),
            };
        };
        p.next("a block")?;
        match kw.as_str() {
            "END_FUNCTION_BLOCK" => break,
            "VAR_INPUT" => {
                let from = s.in_decls.len();
                parse_var_block(p, "END_VAR", line, &mut s.in_decls)?;
                s.in_names
                    .extend(s.in_decls[from..].iter().map(|d| d.name.clone()));
            }
            "VAR_OUTPUT" => {
                let from = s.out_decls.len();
                parse_var_block(p, "END_VAR", line, &mut s.out_decls)?;
                s.out_names
                    .extend(s.out_decls[from..].iter().map(|d| d.name.clone()));
            }
            "FUZZIFY" => parse_fuzzify(p, line, VariableKind::Input, &mut s)?,
            "DEFUZZIFY" => parse_fuzzify(p, line, VariableKind::Output, &mut s)?,
            "RULEBLOCK" => parse_ruleblock(p, line, &mut s)?,
            other => return Err(err(line, format!("unexpected '{other}' at the top level"))),
        }
    }
    if let Some((t, l)) = p.toks.get(p.pos) {
        return Err(err(
            *l,
            format!("unexpected {} after END_FUNCTION_BLOCK", t.describe()),
        ));
    }
    Ok(s)
}

/// Inputs (FUZZIFY blocks) or outputs (DEFUZZIFY blocks).
#[derive(Clone, Copy, PartialEq, Eq)]
enum VariableKind {
    Input,
    Output,
}

impl VariableKind {
    fn name(self) -> &'static str {
        match self {
            VariableKind::Input => "input",
            VariableKind::Output => "output",
        }
    }
    fn block(self) -> &'static str {
        match self {
            VariableKind::Input => "FUZZIFY",
            VariableKind::Output => "DEFUZZIFY",
        }
    }
}

/// `FUZZIFY var ... END_FUZZIFY` or `DEFUZZIFY var ... END_DEFUZZIFY` (after the keyword,
/// which is on line `line`).
fn parse_fuzzify(
    p: &mut Parser,
    line: usize,
    kind: VariableKind,
    s: &mut Sections,
) -> Result<(), FuzzyError> {
    let is_in = kind == VariableKind::Input;
    let kw = kind.block();
    let end = if is_in {
        "END_FUZZIFY"
    } else {
        "END_DEFUZZIFY"
    };
    let (var, vl) = p.ident("a variable name")?;
    let (declared, other) = if is_in {
        (&s.in_names, &s.out_names)
    } else {
        (&s.out_names, &s.in_names)
    };
    if !declared.contains(&var) {
        let hint = match (other.contains(&var), is_in) {
            (true, true) => " (it is an output: use DEFUZZIFY)",
            (true, false) => " (it is an input: use FUZZIFY)",
            (false, _) => "",
        };
        let section = if is_in { "VAR_INPUT" } else { "VAR_OUTPUT" };
        return Err(err(
            vl,
            format!("undefined variable '{var}': not declared in {section}{hint}"),
        ));
    }
    let blocks = if is_in { &s.fuzzify } else { &s.defuzzify };
    if blocks.contains_key(&var) {
        return Err(err(vl, format!("{kw} {var} appears twice")));
    }
    let mut b = Block {
        line,
        range: None,
        terms: Vec::new(),
        default: None,
        method: false,
    };
    let mut term_names: HashSet<String> = HashSet::new();
    loop {
        p.check_not_block(end, line, &format!("{kw} {var}"))?;
        let il = p.line();
        let (item, _) = p.ident(&format!("TERM, RANGE or {end}"))?;
        let item_uc = item.to_ascii_uppercase();
        match item_uc.as_str() {
            e if e == end => break,
            "TERM" => {
                let t = parse_term(p)?;
                if !term_names.insert(t.name.clone()) {
                    return Err(err(
                        il,
                        format!("term '{}' defined twice for '{var}'", t.name),
                    ));
                }
                b.terms.push(t);
            }
            "RANGE" => b.range = Some(p.range()?),
            "METHOD" if !is_in => {
                let (m, ml) = p.method("METHOD")?;
                require_method(&m, "COG", "METHOD", ml)?;
                b.method = true;
            }
            "ACCU" if !is_in => {
                let (m, ml) = p.method("ACCU")?;
                require_method(&m, "MAX", "ACCU", ml)?;
            }
            "DEFAULT" if !is_in => b.default = Some(parse_default(p)?),
            _ => {
                return Err(err(il, format!("unexpected '{item}' in {kw} {var}")));
            }
        }
    }
    if is_in {
        s.fuzzify.insert(var, b);
    } else {
        s.defuzzify.insert(var, b);
    }
    Ok(())
}

/// `:= value ;` after DEFAULT.
fn parse_default(p: &mut Parser) -> Result<f64, FuzzyError> {
    p.expect(Tok::Assign, "':=' after DEFAULT")?;
    let value = match p.next("the default value")? {
        (Tok::Num(x), _) => x,
        (Tok::Ident(s), l) if s.eq_ignore_ascii_case("NC") => {
            return Err(err(l, "DEFAULT := NC (keep the previous value) is not supported by this stateless engine; give a number"))
        }
        (t, l) => {
            return Err(err(
                l,
                format!("expected a default value, found {}", t.describe()),
            ))
        }
    };
    p.expect(Tok::Semi, "';' after DEFAULT")?;
    Ok(value)
}

/// `RULEBLOCK name [methods] RULE ...; END_RULEBLOCK` (after the keyword, on line `line`).
fn parse_ruleblock(p: &mut Parser, line: usize, s: &mut Sections) -> Result<(), FuzzyError> {
    let (rb, _) = p.ident("a rule block name")?;
    if s.ruleblock.is_some() {
        return Err(err(line, "only one RULEBLOCK is supported"));
    }
    s.ruleblock = Some(rb.clone());
    loop {
        p.check_not_block("END_RULEBLOCK", line, &format!("RULEBLOCK {rb}"))?;
        let il = p.line();
        let (item, _) = p.ident("RULE, AND, OR, ACT, ACCU or END_RULEBLOCK")?;
        let item_uc = item.to_ascii_uppercase();
        let (kw, want) = match item_uc.as_str() {
            "END_RULEBLOCK" => return Ok(()),
            "RULE" => {
                s.rules.push(parse_rule(p, il)?);
                continue;
            }
            "AND" => ("AND", "MIN"),
            "OR" => ("OR", "MAX"),
            "ACT" => ("ACT", "MIN"),
            "ACCU" => ("ACCU", "MAX"),
            _ => return Err(err(il, format!("unexpected '{item}' in RULEBLOCK {rb}"))),
        };
        let (m, ml) = p.method(kw)?;
        require_method(&m, want, kw, ml)?;
    }
}

/// The variables of the declarations, each with its FUZZIFY or DEFUZZIFY block (taken out
/// of `blocks`), in declaration order.
fn build_variables(
    decls: &[Decl],
    blocks: &mut HashMap<String, Block>,
    kind: VariableKind,
) -> Result<Vec<Variable>, FuzzyError> {
    let what = kind.name();
    let mut seen: HashSet<&str> = HashSet::new();
    let mut vars = Vec::with_capacity(decls.len());
    for d in decls {
        if !seen.insert(d.name.as_str()) {
            return Err(err(d.line, format!("variable '{}' declared twice", d.name)));
        }
        let b = blocks.remove(&d.name).ok_or_else(|| {
            err(
                d.line,
                format!("{what} '{}' has no {} block", d.name, kind.block()),
            )
        })?;
        if b.terms.is_empty() {
            return Err(err(b.line, format!("{what} '{}' has no terms", d.name)));
        }
        if kind == VariableKind::Output && !b.method {
            return Err(err(
                b.line,
                format!("output '{}' has no METHOD; write METHOD : COG;", d.name),
            ));
        }
        let range = match b.range.or(d.range) {
            Some(r) => r,
            None => span_of_terms(&b.terms).ok_or_else(|| {
                err(
                    b.line,
                    format!(
                        "{what} '{}' has no RANGE and its terms span no interval",
                        d.name
                    ),
                )
            })?,
        };
        let mut v = Variable::new(d.name.clone(), range, b.terms);
        v.default = b.default;
        vars.push(v);
    }
    Ok(vars)
}

/// The span of the terms' points, when it is an interval.
fn span_of_terms(terms: &[Term]) -> Option<(f64, f64)> {
    let xs = terms
        .iter()
        .flat_map(|t| t.membership.points().iter().map(|p| p.0));
    let lo = xs.clone().fold(f64::INFINITY, f64::min);
    let hi = xs.fold(f64::NEG_INFINITY, f64::max);
    (lo.partial_cmp(&hi) == Some(std::cmp::Ordering::Less)).then_some((lo, hi))
}

/// Variable and term names resolved to indices, once: (variable index, term index by name).
fn name_index(vars: &[Variable]) -> HashMap<&str, (usize, HashMap<&str, usize>)> {
    let mut index = HashMap::with_capacity(vars.len());
    for (i, v) in vars.iter().enumerate() {
        let mut terms = HashMap::with_capacity(v.terms.len());
        for (k, t) in v.terms.iter().enumerate() {
            terms.entry(t.name.as_str()).or_insert(k);
        }
        index.entry(v.name.as_str()).or_insert((i, terms));
    }
    index
}

/// The rules with their variable and term names resolved.
fn resolve_rules(
    raw: &[RawRule],
    inputs: &[Variable],
    outputs: &[Variable],
) -> Result<Vec<Rule>, FuzzyError> {
    let ins = name_index(inputs);
    let outs = name_index(outputs);
    let mut rules = Vec::with_capacity(raw.len());
    for r in raw {
        let mut antecedent = Vec::with_capacity(r.antecedent.len());
        for c in &r.antecedent {
            let Some((i, terms)) = ins.get(c.var.as_str()) else {
                let msg = if outs.contains_key(c.var.as_str()) {
                    format!(
                        "rule {}: '{}' is an output and cannot appear after IF",
                        r.number, c.var
                    )
                } else {
                    format!("rule {}: undefined variable '{}'", r.number, c.var)
                };
                return Err(err(r.line, msg));
            };
            let term = *terms.get(c.term.as_str()).ok_or_else(|| {
                err(
                    r.line,
                    format!(
                        "rule {}: unknown term '{}' for variable '{}'",
                        r.number, c.term, c.var
                    ),
                )
            })?;
            antecedent.push(Clause {
                input: *i,
                term,
                negated: c.negated,
            });
        }
        let mut consequent = Vec::with_capacity(r.consequent.len());
        for (var, term) in &r.consequent {
            let Some((o, terms)) = outs.get(var.as_str()) else {
                let msg = if ins.contains_key(var.as_str()) {
                    format!(
                        "rule {}: '{var}' is an input and cannot appear after THEN",
                        r.number
                    )
                } else {
                    format!("rule {}: undefined variable '{var}'", r.number)
                };
                return Err(err(r.line, msg));
            };
            let t = *terms.get(term.as_str()).ok_or_else(|| {
                err(
                    r.line,
                    format!(
                        "rule {}: unknown term '{term}' for variable '{var}'",
                        r.number
                    ),
                )
            })?;
            consequent.push(Consequent {
                output: *o,
                term: t,
            });
        }
        rules.push(Rule {
            number: r.number,
            antecedent,
            consequent,
            weight: r.weight,
        });
    }
    Ok(rules)
}

fn write_terms(out: &mut String, v: &Variable) {
    let _ = writeln!(out, "    RANGE := ({} .. {});", v.range.0, v.range.1);
    for t in &v.terms {
        let _ = write!(out, "    TERM {} :=", t.name);
        for (x, y) in t.membership.points() {
            let _ = write!(out, " ({x}, {y})");
        }
        out.push_str(";\n");
    }
}

/// Writes the system as FCL, stating every method explicitly.
pub fn write(s: &System) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "FUNCTION_BLOCK {}\n", s.name());
    out.push_str("VAR_INPUT\n");
    for v in s.inputs() {
        let _ = writeln!(out, "    {} : REAL;", v.name);
    }
    out.push_str("END_VAR\n\nVAR_OUTPUT\n");
    for v in s.outputs() {
        let _ = writeln!(out, "    {} : REAL;", v.name);
    }
    out.push_str("END_VAR\n\n");
    for v in s.inputs() {
        let _ = writeln!(out, "FUZZIFY {}", v.name);
        write_terms(&mut out, v);
        out.push_str("END_FUZZIFY\n\n");
    }
    for v in s.outputs() {
        let _ = writeln!(out, "DEFUZZIFY {}", v.name);
        write_terms(&mut out, v);
        out.push_str("    METHOD : COG;\n");
        let _ = writeln!(out, "    DEFAULT := {};", v.no_rule_value());
        out.push_str("END_DEFUZZIFY\n\n");
    }
    let _ = writeln!(out, "RULEBLOCK {}", s.ruleblock_name());
    out.push_str("    AND : MIN;\n    OR : MAX;\n    ACT : MIN;\n    ACCU : MAX;\n");
    for (i, r) in s.rules().iter().enumerate() {
        let _ = writeln!(
            out,
            "    RULE {} : {};",
            r.number,
            s.rule_text(i).unwrap_or_default()
        );
    }
    out.push_str("END_RULEBLOCK\n\nEND_FUNCTION_BLOCK\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A function block of `n` inputs of `t` terms each, one output and one rule per input
    /// and term; each statement on its own line.
    fn large(n: usize, t: usize) -> String {
        let mut s = String::from("FUNCTION_BLOCK large\nVAR_INPUT\n");
        for i in 0..n {
            let _ = writeln!(s, "  x{i} : REAL;");
        }
        s.push_str("END_VAR\nVAR_OUTPUT\n  y : REAL;\nEND_VAR\n");
        for i in 0..n {
            let _ = writeln!(s, "FUZZIFY x{i}\n  RANGE := (0 .. {t});");
            for k in 0..t {
                let _ = writeln!(s, "  TERM t{k} := trian {} {k} {};", k as f64 - 1.0, k + 1);
            }
            s.push_str("END_FUZZIFY\n");
        }
        s.push_str("DEFUZZIFY y\n  TERM lo := (0, 1) (1, 0);\n  TERM hi := (0, 0) (1, 1);\n");
        s.push_str("  METHOD : COG;\nEND_DEFUZZIFY\nRULEBLOCK r\n");
        let mut rule = 1;
        for i in 0..n {
            for k in 0..t {
                let out = if k % 2 == 0 { "lo" } else { "hi" };
                let _ = writeln!(s, "  RULE {rule} : IF x{i} IS t{k} THEN y IS {out};");
                rule += 1;
            }
        }
        s.push_str("END_RULEBLOCK\nEND_FUNCTION_BLOCK\n");
        s
    }

    #[test]
    fn a_large_block_reads_and_round_trips() {
        let text = large(120, 30);
        let sys = parse(&text).unwrap();
        assert_eq!(sys.inputs().len(), 120);
        assert_eq!(sys.rule_count(), 3600);
        assert_eq!(sys.inputs()[119].term_index("t29"), Some(29));
        let last = &sys.rules()[3599];
        assert_eq!(
            (last.antecedent[0].input, last.antecedent[0].term),
            (119, 29)
        );
        assert_eq!(last.consequent[0].term, 1);
        assert_eq!(parse(&write(&sys)).unwrap(), sys);
    }

    #[test]
    fn faults_deep_in_a_large_block_name_their_line() {
        let text = large(120, 30);
        let line_of = |needle: &str| {
            let at = text.find(needle).unwrap();
            text[..at].matches('\n').count() + 1
        };
        // An unknown term in the last rule, an undefined variable in the first.
        let bad = text.replace("IF x119 IS t29 THEN", "IF x119 IS t30 THEN");
        let e = parse(&bad).unwrap_err().to_string();
        let want = line_of("RULE 3600 :");
        assert!(e.contains(&format!("line {want}")), "{e}");
        assert!(e.contains("unknown term 't30' for variable 'x119'"), "{e}");
        let bad = text.replace("IF x0 IS t0 THEN", "IF z IS t0 THEN");
        let e = parse(&bad).unwrap_err().to_string();
        assert!(e.contains(&format!("line {}", line_of("RULE 1 :"))), "{e}");
        assert!(e.contains("undefined variable 'z'"), "{e}");
        // A term defined twice in the last FUZZIFY block (its 30th term, after RANGE).
        let at = text.rfind("  TERM t29").unwrap();
        let bad = format!("{}  TERM t28{}", &text[..at], &text[at + 10..]);
        let e = parse(&bad).unwrap_err().to_string();
        assert!(
            e.contains(&format!("line {}", line_of("FUZZIFY x119") + 31)),
            "{e}"
        );
        assert!(e.contains("term 't28' defined twice for 'x119'"), "{e}");
        // A variable declared twice, and one without its FUZZIFY block.
        let bad = text.replace("  x7 : REAL;\n", "  x7 : REAL;\n  x3 : REAL;\n");
        let e = parse(&bad).unwrap_err().to_string();
        assert!(e.contains("variable 'x3' declared twice"), "{e}");
        assert!(
            e.contains(&format!("line {}", line_of("  x7 : REAL;") + 1)),
            "{e}"
        );
        let bad = text.replace("FUZZIFY x57\n", "FUZZIFY x3\n");
        let e = parse(&bad).unwrap_err().to_string();
        assert!(e.contains("FUZZIFY x3 appears twice"), "{e}");
    }
}
