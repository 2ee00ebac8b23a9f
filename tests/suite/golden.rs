//! Golden files: what `elum` writes for the bundled inputs, compared with reviewed copies in
//! `fixtures/expected/` (described in `fixtures/README.md`):
//!
//! - `<still>.light.xml`: `elum analyze fixtures/stills/<still>` for every file in
//!   `fixtures/stills/`, and `builtin-default-still.light.xml`: `elum analyze` (the embedded
//!   default still);
//! - `<scene>.rig.xml`: `elum rig --scene fixtures/scenes/<scene>` for every file in
//!   `fixtures/scenes/` (lit from the default still), and `builtin-default-set.rig.xml`:
//!   `elum rig` (the bundled scene).
//!
//! Both documents are parsed with roxmltree and compared node by node. The structure is
//! exact: the same elements in the same order, the same attributes in the same order, the
//! same comments. A value that parses as a number on both sides may differ by
//! `max(1e-6 x the larger magnitude, 2e-6)` (the absolute floor covers a flip of the last of
//! six printed decimals); angles (`theta`, hue `degrees`, the `x`, `y`, `z` of `Rotation`)
//! are compared on the circle. Other values are compared exactly, except the version in
//! `generator="elum VERSION"`.
//!
//! `ELUM_REGENERATE=1 cargo test --test suite golden` rewrites the golden files from the
//! current output (review the diff before committing it).

use std::path::Path;

use crate::support::{elum, fixture, root};

/// Relative tolerance of numbers, of the larger magnitude.
const RELATIVE: f64 = 1e-6;
/// Absolute tolerance of numbers: two units of the sixth decimal.
const ABSOLUTE: f64 = 2e-6;

/// One golden file: the command's arguments (run from the repository root, with paths
/// relative to it, so the documents hold no absolute path) and the golden file's name.
struct Case {
    args: Vec<String>,
    golden: String,
}

/// The file names in `fixtures/<dir>`, sorted.
fn bundled(dir: &str) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(fixture(dir))
        .unwrap_or_else(|e| panic!("fixtures/{dir}: {e}"))
        .map(|e| e.unwrap())
        // Folders (fixtures/scenes/blender: the Blender-exported rooms) have their own tests.
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    assert!(!names.is_empty(), "no files in fixtures/{dir}");
    names
}

fn still_cases() -> Vec<Case> {
    let mut cases: Vec<Case> = bundled("stills")
        .into_iter()
        .map(|name| Case {
            args: vec!["analyze".into(), format!("fixtures/stills/{name}")],
            golden: format!("{name}.light.xml"),
        })
        .collect();
    cases.push(Case {
        args: vec!["analyze".into()],
        golden: "builtin-default-still.light.xml".into(),
    });
    cases
}

fn scene_cases() -> Vec<Case> {
    let mut cases: Vec<Case> = bundled("scenes")
        .into_iter()
        .map(|name| Case {
            args: vec![
                "rig".into(),
                "--scene".into(),
                format!("fixtures/scenes/{name}"),
            ],
            golden: format!("{name}.rig.xml"),
        })
        .collect();
    cases.push(Case {
        args: vec!["rig".into()],
        golden: "builtin-default-set.rig.xml".into(),
    });
    cases
}

fn regenerating() -> bool {
    std::env::var_os("ELUM_REGENERATE").is_some()
}

/// Runs every case and compares (or, when regenerating, rewrites) its golden file; fails
/// with every difference of every case.
fn check(cases: &[Case]) {
    let mut failures = Vec::new();
    for case in cases {
        let out = elum()
            .current_dir(root())
            .args(&case.args)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let actual = String::from_utf8(out).expect("UTF-8 output");
        let path = fixture("expected").join(&case.golden);
        let command = format!("elum {}", case.args.join(" "));
        if regenerating() {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, &actual).unwrap();
            eprintln!("golden: wrote {} ({command})", path.display());
            continue;
        }
        let Ok(expected) = std::fs::read_to_string(&path) else {
            failures.push(format!(
                "{}: missing (the output of `{command}`)",
                display(&path)
            ));
            continue;
        };
        let diffs = compare(&expected, &actual);
        if !diffs.is_empty() {
            failures.push(format!(
                "{} differs from `{command}`:\n    {}",
                display(&path),
                diffs.join("\n    ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{}\nIf the change is intended, review the new output and run \
         `ELUM_REGENERATE=1 cargo test --test suite golden`.",
        failures.join("\n")
    );
}

fn display(path: &Path) -> String {
    path.strip_prefix(root())
        .unwrap_or(path)
        .display()
        .to_string()
}

#[test]
fn light_xml_of_the_bundled_stills() {
    check(&still_cases());
}

#[test]
fn rig_xml_of_the_bundled_scenes() {
    check(&scene_cases());
}

#[test]
fn every_golden_file_belongs_to_a_bundled_input() {
    if regenerating() {
        return; // the other golden tests are writing the directory
    }
    let wanted: Vec<String> = still_cases()
        .into_iter()
        .chain(scene_cases())
        .map(|c| c.golden)
        .collect();
    for name in bundled("expected") {
        assert!(
            wanted.contains(&name),
            "fixtures/expected/{name} belongs to no bundled still or scene: remove it"
        );
    }
}

/// Every difference between two documents (empty when they agree within the tolerances).
fn compare(expected: &str, actual: &str) -> Vec<String> {
    let (e, a) = match (
        roxmltree::Document::parse(expected),
        roxmltree::Document::parse(actual),
    ) {
        (Ok(e), Ok(a)) => (e, a),
        (Err(err), _) => return vec![format!("golden file is not XML: {err}")],
        (_, Err(err)) => return vec![format!("output is not XML: {err}")],
    };
    let mut diffs = Vec::new();
    compare_children(e.root(), a.root(), "", &mut diffs);
    diffs
}

/// The nodes that count: elements, comments and non-blank text.
fn significant<'a, 'i>(n: roxmltree::Node<'a, 'i>) -> Vec<roxmltree::Node<'a, 'i>> {
    n.children()
        .filter(|c| {
            c.is_element()
                || c.is_comment()
                || (c.is_text() && !c.text().unwrap().trim().is_empty())
        })
        .collect()
}

/// A readable name of an element in a path: its tag, and its `name` (lights) or `rank`
/// (alternatives) or `time` (track keys) when it has one.
fn label(n: roxmltree::Node) -> String {
    let tag = n.tag_name().name();
    match ["name", "rank", "time", "source"]
        .iter()
        .find_map(|k| n.attribute(*k))
    {
        Some(v) => format!("{tag}[{v}]"),
        None => tag.to_string(),
    }
}

fn compare_children(e: roxmltree::Node, a: roxmltree::Node, path: &str, diffs: &mut Vec<String>) {
    let (ec, ac) = (significant(e), significant(a));
    if ec.len() != ac.len() {
        diffs.push(format!(
            "{path}: {} child nodes expected, {} found",
            ec.len(),
            ac.len()
        ));
    }
    for (en, an) in ec.iter().zip(&ac) {
        if en.node_type() != an.node_type() {
            diffs.push(format!(
                "{path}: {:?} expected, {:?} found",
                en.node_type(),
                an.node_type()
            ));
            continue;
        }
        if en.is_comment() || en.is_text() {
            let (et, at) = (en.text().unwrap().trim(), an.text().unwrap().trim());
            if et != at {
                diffs.push(format!("{path}: text {et:?} expected, {at:?} found"));
            }
            continue;
        }
        let here = format!("{path}/{}", label(*en));
        if en.tag_name() != an.tag_name() {
            diffs.push(format!(
                "{here}: element <{}> found instead",
                an.tag_name().name()
            ));
            continue;
        }
        let names = |n: &roxmltree::Node| -> Vec<String> {
            n.attributes().map(|x| x.name().to_string()).collect()
        };
        if names(en) != names(an) {
            diffs.push(format!(
                "{here}: attributes {:?} expected, {:?} found",
                names(en),
                names(an)
            ));
            continue;
        }
        for (ea, aa) in en.attributes().zip(an.attributes()) {
            let circular =
                matches!(ea.name(), "theta" | "degrees") || en.tag_name().name() == "Rotation";
            if let Some(why) = value_differs(ea.name(), ea.value(), aa.value(), circular) {
                diffs.push(format!(
                    "{here}@{}: {} expected, {} found ({why})",
                    ea.name(),
                    ea.value(),
                    aa.value()
                ));
            }
        }
        compare_children(*en, *an, &here, diffs);
    }
}

/// Why two attribute values differ, or `None` when they agree within the tolerances.
fn value_differs(name: &str, expected: &str, actual: &str, circular: bool) -> Option<String> {
    if name == "generator" {
        let tool = |v: &str| v.split_whitespace().next().map(str::to_string);
        return (tool(expected) != tool(actual)).then(|| "another generator".into());
    }
    match (expected.parse::<f64>(), actual.parse::<f64>()) {
        (Ok(x), Ok(y)) if x.is_finite() && y.is_finite() => {
            let mut d = (x - y).abs();
            if circular {
                d = d.rem_euclid(360.0);
                d = d.min(360.0 - d);
            }
            let tolerance = (RELATIVE * x.abs().max(y.abs())).max(ABSOLUTE);
            (d > tolerance).then(|| format!("off by {d:e}, tolerance {tolerance:e}"))
        }
        _ => (expected != actual).then(|| "text differs".into()),
    }
}

/// The comparison itself can fail: it is what every golden test rests on.
#[test]
fn the_comparison_catches_what_it_should_and_only_that() {
    let base = r#"<?xml version="1.0"?>
<!-- c -->
<Rig generator="elum 0.1.0" scene="s.xml"><Light name="key" intensity="15" spotAngle="100">
  <Position x="1.5" y="0" z="-2"/><Rotation x="359.9999995" y="10" z="0"/>
</Light></Rig>"#;
    assert!(compare(base, base).is_empty());
    let same = [
        ("15\"", "15.000014\""),                  // relative 1e-6
        ("y=\"0\"", "y=\"0.0000019\""),           // absolute floor
        ("x=\"359.9999995\"", "x=\"0.0000005\""), // on the circle
        ("elum 0.1.0", "elum 9.9.9"),             // another version
        ("<!-- c -->", "<!--  c  -->"),           // comment whitespace
        ("</Light></Rig>", "</Light>\n\n</Rig>"), // blank text
    ];
    for (from, to) in same {
        let changed = base.replacen(from, to, 1);
        assert_ne!(changed, base, "{from}");
        assert!(
            compare(base, &changed).is_empty(),
            "{from} -> {to}: {:?}",
            compare(base, &changed)
        );
    }
    let different = [
        ("15\"", "15.00002\""),
        ("y=\"0\"", "y=\"0.0000021\""),
        ("y=\"10\"", "y=\"10.001\""),
        ("spotAngle=\"100\"", "spotAngle=\"460\""), // not an angle on the circle
        ("scene=\"s.xml\"", "scene=\"t.xml\""),
        ("name=\"key\"", "name=\"fill\""),
        ("<!-- c -->", "<!-- d -->"),
        ("elum 0.1.0", "other 0.1.0"),
        (" intensity=\"15\"", ""),                   // an attribute gone
        ("<Position", "<Target"),                    // another element
        ("z=\"0\"/>", "z=\"0\"/><Colour r=\"1\"/>"), // one more element
        ("x=\"1.5\"", "x=\"NaN\""),
    ];
    for (from, to) in different {
        let changed = base.replacen(from, to, 1);
        assert_ne!(changed, base, "{from}");
        assert!(
            !compare(base, &changed).is_empty(),
            "{from} -> {to} not caught"
        );
    }
}
