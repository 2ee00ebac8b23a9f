//! FCL reader errors carry the right line number and say what is wrong; the writer states
//! every method; foreign spellings (jFuzzyLogic, fuzzylite) are read.

use elumination::fuzzy::{fcl, fis, FuzzyError};
use elumination::spice::{bounce, decision};

const GOOD: &str = "FUNCTION_BLOCK tip
VAR_INPUT
    food : REAL;
END_VAR
VAR_OUTPUT
    tip : REAL;
END_VAR
FUZZIFY food
    RANGE := (0 .. 10);
    TERM bad := (0, 1) (5, 0);
    TERM good := (5, 0) (10, 1);
END_FUZZIFY
DEFUZZIFY tip
    RANGE := (0 .. 30);
    TERM low := (0, 0) (5, 1) (10, 0);
    TERM high := (20, 0) (25, 1) (30, 0);
    METHOD : COG;
    DEFAULT := 0;
END_DEFUZZIFY
RULEBLOCK rules
    AND : MIN;
    ACT : MIN;
    ACCU : MAX;
    RULE 1 : IF food IS bad THEN tip IS low;
    RULE 2 : IF food IS good THEN tip IS high;
END_RULEBLOCK
END_FUNCTION_BLOCK
";

/// GOOD with 1-based line `n` replaced by `text`.
fn with_line(n: usize, text: &str) -> String {
    GOOD.lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == n { text } else { l })
        .collect::<Vec<_>>()
        .join("\n")
}

fn fails_at(text: &str, line: usize, needle: &str) {
    match fcl::parse(text) {
        Err(FuzzyError::Fcl { line: got, message }) => {
            assert_eq!(got, line, "wrong line for: {message}");
            assert!(message.contains(needle), "'{message}' lacks '{needle}'");
        }
        other => panic!("expected an FCL error at line {line}, got {other:?}"),
    }
}

#[test]
fn the_good_file_parses() {
    let s = fcl::parse(GOOD).unwrap();
    assert_eq!(s.name(), "tip");
    assert_eq!(s.rule_count(), 2);
    assert_eq!(s.outputs()[0].range, (0.0, 30.0));
}

#[test]
fn unknown_term() {
    fails_at(
        &with_line(25, "    RULE 2 : IF food IS great THEN tip IS high;"),
        25,
        "unknown term 'great'",
    );
    fails_at(
        &with_line(25, "    RULE 2 : IF food IS good THEN tip IS huge;"),
        25,
        "unknown term 'huge'",
    );
}

#[test]
fn undefined_variable() {
    fails_at(
        &with_line(24, "    RULE 1 : IF service IS bad THEN tip IS low;"),
        24,
        "undefined variable 'service'",
    );
    fails_at(
        &with_line(24, "    RULE 1 : IF food IS bad THEN cost IS low;"),
        24,
        "undefined variable 'cost'",
    );
    fails_at(
        &with_line(8, "FUZZIFY drink"),
        8,
        "undefined variable 'drink'",
    );
    fails_at(
        &with_line(24, "    RULE 1 : IF tip IS low THEN tip IS low;"),
        24,
        "is an output",
    );
}

#[test]
fn bad_points() {
    fails_at(
        &with_line(10, "    TERM bad := (0, 1) (5, 0) (4, 0);"),
        10,
        "increase strictly",
    );
    fails_at(
        &with_line(10, "    TERM bad := (0, 1) (5, 0) (5, 1);"),
        10,
        "increase strictly",
    );
    fails_at(
        &with_line(15, "    TERM low := (0, 0) (5, 1.5) (10, 0);"),
        15,
        "outside [0, 1]",
    );
    fails_at(
        &with_line(15, "    TERM low := (0, 0) (5, -0.5) (10, 0);"),
        15,
        "outside [0, 1]",
    );
    fails_at(&with_line(9, "    RANGE := (10 .. 0);"), 9, "lo < hi");
}

#[test]
fn missing_end() {
    fails_at(&with_line(12, ""), 13, "missing END_FUZZIFY");
    fails_at(&with_line(19, ""), 20, "missing END_DEFUZZIFY");
    fails_at(&with_line(7, ""), 8, "missing END_VAR");
    let no_end_rb: String = GOOD.replace("END_RULEBLOCK\n", "");
    fails_at(&no_end_rb, 26, "missing END_RULEBLOCK");
    let truncated: String = GOOD.lines().take(24).collect::<Vec<_>>().join("\n");
    fails_at(&truncated, 24, "missing END_RULEBLOCK");
    let no_end_fb = GOOD.replace("END_FUNCTION_BLOCK", "");
    fails_at(&no_end_fb, 26, "missing END_FUNCTION_BLOCK");
}

#[test]
fn syntax_errors() {
    fails_at(
        &with_line(24, "    RULE 1 : IF food bad THEN tip IS low;"),
        24,
        "expected IS",
    );
    fails_at(
        &with_line(24, "    RULE 1 : IF food IS bad tip IS low;"),
        24,
        "expected AND or THEN",
    );
    fails_at(
        &with_line(10, "    TERM bad := (0 1) (5, 0);"),
        10,
        "expected ','",
    );
    fails_at(&with_line(3, "    food REAL;"), 3, "expected ':'");
    fails_at(&with_line(17, "    METHOD COG;"), 17, "expected ':'");
    fails_at(
        &with_line(24, "    RULE 1 : IF food IS bad THEN tip IS low"),
        25,
        "expected ',', WITH or ';'",
    );
    fails_at(
        &with_line(10, "    TERM bad := (0, 1) # (5, 0);"),
        10,
        "unexpected character '#'",
    );
    fails_at(&with_line(1, "FUNCTION tip"), 1, "expected FUNCTION_BLOCK");
    fails_at(
        &with_line(20, "RULEBLOCK rules (* never closed"),
        20,
        "never closed",
    );
}

#[test]
fn unsupported_methods_are_errors_not_silent_changes() {
    fails_at(
        &with_line(21, "    AND : PROD;"),
        21,
        "AND : PROD is not supported",
    );
    fails_at(
        &with_line(23, "    ACCU : SUM;"),
        23,
        "ACCU : SUM is not supported",
    );
    fails_at(
        &with_line(17, "    METHOD : COA;"),
        17,
        "METHOD : COA is not supported",
    );
    fails_at(&with_line(18, "    DEFAULT := NC;"), 18, "NC");
    fails_at(
        &with_line(
            24,
            "    RULE 1 : IF food IS bad OR food IS good THEN tip IS low;",
        ),
        24,
        "OR",
    );
    fails_at(&with_line(17, ""), 13, "no METHOD");
}

#[test]
fn comments_case_and_foreign_spellings_are_read() {
    let text = "(* a comment\n spanning lines *)
function_block tip // trailing comment
var_input food : real; end_var
var_output tip : real; end_var
fuzzify food term bad := trian -5 0 5; term good := trape 4 6 10 11; end_fuzzify
defuzzify tip term low := (0, 0) (5, 1) (10, 0); term high := (20,0)(25,1)(30,0);
  accu : max; method : cog; default := 1.5e1; range := (0 .. 30); end_defuzzify
ruleblock r and : min; or : max; act : min;
  rule 1 : if food is bad then tip is low;
  rule 2 : if food is not bad and food is good then tip is high with 0.75;
end_ruleblock
end_function_block";
    let s = fcl::parse(text).unwrap();
    assert_eq!(s.outputs()[0].default, Some(15.0));
    // No RANGE for food: the span of its terms' points.
    assert_eq!(s.inputs()[0].range, (-5.0, 11.0));
    assert!(s.rules()[1].antecedent[0].negated);
    assert_eq!(s.rules()[1].weight, 0.75);
    assert!(!s.is_indexed());
    assert_eq!(fcl::parse(&fcl::write(&s)).unwrap(), s);
}

#[test]
fn writer_states_every_method() {
    for s in [bounce::system(), decision::system()] {
        let text = fcl::write(s);
        let rb = &text[text.find("RULEBLOCK").unwrap()..];
        for m in ["AND : MIN;", "OR : MAX;", "ACT : MIN;", "ACCU : MAX;"] {
            assert!(rb.contains(m), "RULEBLOCK lacks {m}");
        }
        let defuzz_blocks = text.matches("DEFUZZIFY ").count();
        assert_eq!(defuzz_blocks, s.outputs().len());
        assert_eq!(text.matches("METHOD : COG;").count(), s.outputs().len());
        assert_eq!(text.matches("DEFAULT := ").count(), s.outputs().len());
        assert_eq!(
            text.matches("RANGE := (").count(),
            s.inputs().len() + s.outputs().len()
        );
        // Rules use lower-case keywords and one statement per line.
        assert!(text.contains("RULE 1 : if "));
        assert!(!text.contains(" IS ") && !text.contains(" THEN "));
    }
}

#[test]
fn fis_export_describes_the_system() {
    let s = decision::system();
    let text = fis::write(s);
    for key in [
        "Type='mamdani'",
        "AndMethod='min'",
        "ImpMethod='min'",
        "AggMethod='max'",
        "DefuzzMethod='centroid'",
        "NumInputs=5",
        "NumOutputs=2",
        "NumRules=4375",
        "[Input4]",
        "NumMFs=7",
        "[Output2]",
        "Range=[0 180]",
        "MF1='very_quiet':'trapmf',[0 0 0 25]",
        "MF3='neutral':'trimf',[25 50 75]",
        "MF5='very_crowded':'trapmf',[75 100 100 100]",
    ] {
        assert!(text.contains(key), "missing {key}");
    }
    let rules: Vec<&str> = text.split("[Rules]\n").nth(1).unwrap().lines().collect();
    assert_eq!(rules.len(), 4375);
    // Rule 1: all first terms; its consequent comes from the generator.
    assert!(rules[0].starts_with("1 1 1 1 1, "), "{}", rules[0]);
    assert!(rules[0].ends_with("(1) : 1"));
    assert!(rules[4374].starts_with("5 5 5 7 5, "));
    let (_, inexact) = fis::write_checked(bounce::system());
    assert!(inexact.is_empty());
}

#[test]
fn fis_round_trip_of_the_shipped_systems_is_exact() {
    for s in [bounce::system(), decision::system()] {
        let back = fis::parse(&fis::write(s)).unwrap();
        // .fis has no DEFAULT: MATLAB uses the range midpoint, which is what ships.
        assert_eq!(&back, s);
    }
}

#[test]
fn fis_reader_errors_carry_line_numbers() {
    let text = fis::write(bounce::system());
    let fails = |t: String, line: usize, needle: &str| match fis::parse(&t) {
        Err(FuzzyError::Fis { line: got, message }) => {
            assert_eq!(got, line, "{message}");
            assert!(message.contains(needle), "'{message}' lacks '{needle}'");
        }
        other => panic!("{other:?}"),
    };
    let line_of = |needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    fails(
        text.replace("AggMethod='max'", "AggMethod='sum'"),
        line_of("AggMethod"),
        "AggMethod='sum' is not supported",
    );
    fails(
        text.replace(
            "MF2='dark':'trimf',[0 63.75 127.5]",
            "MF2='dark':'gaussmf',[10 63.75]",
        ),
        line_of("MF2='dark'"),
        "'gaussmf' is not supported",
    );
    fails(
        text.replace(
            "MF2='dark':'trimf',[0 63.75 127.5]",
            "MF2='dark':'trimf',[0 127.5 63.75]",
        ),
        line_of("MF2='dark'"),
        "must not decrease",
    );
    let first_rule = line_of("[Rules]") + 1;
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[first_rule - 1] = "1 1 9, 1 (1) : 1".into();
    fails(lines.join("\n"), first_rule, "has no term 9");
    lines[first_rule - 1] = "1 1, 1 (1) : 1".into();
    fails(
        lines.join("\n"),
        first_rule,
        "expected 3 input and 1 output",
    );
}

#[test]
fn truncated_or_mangled_files_give_errors_not_panics() {
    let texts = [GOOD.to_string(), fis::write(bounce::system())];
    let replacements = [
        "", "(", ")", ";", ":=", "..", "é", "(*", "-", "1e999", "RULE", "END_VAR",
    ];
    for text in &texts {
        let chars: Vec<(usize, char)> = text.char_indices().collect();
        for (k, &(at, _)) in chars.iter().enumerate().step_by(7) {
            let cut = &text[..at];
            let lines = cut.lines().count().max(1);
            if text == GOOD && at < GOOD.find("END_FUNCTION_BLOCK").unwrap() {
                // Every strict prefix of an FCL file is incomplete: an error on a real line.
                match fcl::parse(cut) {
                    Err(FuzzyError::Fcl { line, .. }) => assert!(line >= 1 && line <= lines),
                    other => panic!("prefix of {at} bytes: {other:?}"),
                }
            }
            let _ = fis::parse(cut);
            let rep = replacements[k % replacements.len()];
            let end = chars.get(k + 1).map_or(text.len(), |c| c.0);
            let mangled = format!("{}{}{}", &text[..at], rep, &text[end..]);
            let _ = fcl::parse(&mangled);
            let _ = fis::parse(&mangled);
        }
    }
}
