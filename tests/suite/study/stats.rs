//! `elum study stats` and `elum study figure` on ratings from other survey tools (issue 21,
//! item 1): our own export rewritten as another tool would write it (semicolons, a
//! byte-order mark, CRLF, its own column names in its own order, no query column) gives
//! exactly the results of the export, and those agree with scipy; the errors of such
//! files are one line naming the file and the cause.

use crate::support::elum;
use crate::support::study::{self as s, Client, Server};
use std::collections::BTreeMap;
use std::path::Path;

const CATEGORIES: usize = 6;
const MAPPING: &str = "participant=resp_id,image_set=Stimulus,category=mood,group=condition,\
                       rating=score";

/// A finished study's long export: `people` participants through every page of a study of
/// 2 sets and a filler (5 pages).
fn exported_study(dir: &Path, people: usize) -> std::path::PathBuf {
    let (study, _) = s::make(dir, 2, 1, 2, 5);
    let server = Server::start(&study, "127.0.0.1:0");
    for who in 0..people {
        let mut c = Client::new(server.addr);
        assert_eq!(c.get("/").unwrap().status, 200);
        assert_eq!(c.start().unwrap(), "/page/1");
        for n in 1..=5 {
            let r = c.rate(n, &s::ratings_of(who, n, CATEGORIES)).unwrap();
            assert_eq!(r.status, 303, "{}", r.text());
        }
    }
    let csv = dir.join("ratings.csv");
    s::succeed(
        elum()
            .args(["study", "export"])
            .arg(&study)
            .arg("-o")
            .arg(&csv),
    );
    csv
}

/// The export as another tool writes it: a UTF-8 byte-order mark, semicolons, CRLF, the
/// columns renamed (as [`MAPPING`] maps them) and reordered, no query, one extra column.
fn as_another_tool(ours: &Path, theirs: &Path) {
    let mut reader = csv::Reader::from_path(ours).unwrap();
    let header = reader.headers().unwrap().clone();
    assert_eq!(
        header.iter().collect::<Vec<_>>(),
        [
            "participant",
            "query",
            "image_set",
            "category",
            "group",
            "rating"
        ]
    );
    let mut text = String::from("\u{feff}Stimulus;resp_id;duration_s;MOOD;score;condition\r\n");
    for (k, row) in reader.records().enumerate() {
        let row = row.unwrap();
        let f = |i: usize| row.get(i).unwrap();
        assert!(
            !f(2).contains(';'),
            "a set name the rewrite would need to quote"
        );
        text.push_str(&format!(
            "{};{};{};{};{};{}\r\n",
            f(2),
            f(0),
            10 + k % 7,
            f(3),
            f(5),
            f(4)
        ));
    }
    std::fs::write(theirs, text).unwrap();
}

fn run(args: &[&str], file: &Path) -> std::process::Output {
    elum().args(args).arg(file).output().expect("elum runs")
}

#[test]
fn another_tools_file_gives_exactly_the_results_of_our_export_and_agrees_with_scipy() {
    let tmp = tempfile::tempdir().unwrap();
    let ours = exported_study(tmp.path(), 7);
    let theirs = tmp.path().join("survey.csv");
    as_another_tool(&ours, &theirs);

    for format in ["json", "table"] {
        let want = s::succeed(
            elum()
                .args(["study", "stats", "--format", format])
                .arg(&ours),
        );
        let got = s::succeed(
            elum()
                .args(["study", "stats", "--format", format, "--columns", MAPPING])
                .arg(&theirs),
        );
        assert_eq!(
            String::from_utf8(got).unwrap(),
            String::from_utf8(want).unwrap(),
            "--format {format}"
        );
    }
    let figure = |file: &Path, out: &str, columns: &[&str]| {
        let out = tmp.path().join(out);
        s::succeed(
            elum()
                .args(["study", "figure"])
                .args(columns)
                .arg(file)
                .arg("-o")
                .arg(&out),
        );
        std::fs::read(out).unwrap()
    };
    assert_eq!(
        figure(&theirs, "theirs.svg", &["--columns", MAPPING]),
        figure(&ours, "ours.svg", &[]),
        "the figure"
    );

    // The results of their file against scipy, from their file's rows.
    let stats: serde_json::Value = serde_json::from_slice(&s::succeed(
        elum()
            .args(["study", "stats", "--columns", MAPPING])
            .arg(&theirs),
    ))
    .unwrap();
    let stats = stats.as_array().unwrap();
    assert_eq!(stats.len(), 2 * CATEGORIES);
    let text = std::fs::read_to_string(&theirs).unwrap();
    // (set, category) → participant → [input, result].
    let mut cells: BTreeMap<(String, String), BTreeMap<String, [f64; 2]>> = BTreeMap::new();
    for line in text.trim_start_matches('\u{feff}').lines().skip(1) {
        let f: Vec<&str> = line.trim_end_matches('\r').split(';').collect();
        let side = usize::from(f[5] == "result");
        cells
            .entry((f[0].to_string(), f[3].to_string()))
            .or_default()
            .entry(f[1].to_string())
            .or_insert([0.0; 2])[side] = f[4].parse().unwrap();
    }
    let cases: Vec<serde_json::Value> = stats
        .iter()
        .map(|r| {
            let key = (
                r["image_set"].as_str().unwrap().to_string(),
                r["category"].as_str().unwrap().to_string(),
            );
            let by_participant = &cells[&key];
            let x: Vec<f64> = by_participant.values().map(|v| v[0]).collect();
            let y: Vec<f64> = by_participant.values().map(|v| v[1]).collect();
            serde_json::json!({"x": x, "y": y, "method": "auto"})
        })
        .collect();
    let scipy = crate::support::scipy::scipy(&cases);
    assert_eq!(scipy.len(), stats.len());
    let mut paired = 0;
    for (ours, theirs) in stats.iter().zip(&scipy) {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-300);
        assert_eq!(ours["u1"].as_f64(), theirs["u1"].as_f64(), "{ours}");
        assert!(
            close(ours["p"].as_f64().unwrap(), theirs["p"].as_f64().unwrap()),
            "{ours} vs scipy {theirs}"
        );
        if let Some(wp) = theirs.get("w_p") {
            let w = &ours["wilcoxon"];
            paired += 1;
            assert_eq!(w["pairs"], 7, "{ours}");
            assert!(
                close(w["p"].as_f64().unwrap(), wp.as_f64().unwrap()),
                "{ours} vs scipy {theirs}"
            );
        }
    }
    assert!(paired > 0, "no cell had a paired test to check");
}

/// One line on stderr, naming the file, with each of `needles`; the exit status `code`.
fn refused(out: &std::process::Output, code: i32, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(out.stdout.is_empty());
    for needle in needles {
        assert!(err.contains(needle), "'{needle}' not in: {err}");
    }
}

#[test]
fn other_separators_and_a_missing_query_read_and_bad_files_say_why_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let ours = "participant,query,image_set,category,group,rating\n\
                a,1,s1,Sad,input,4\na,1,s1,Sad,result,2\nb,2,s1,Sad,input,5\n\
                b,2,s1,Sad,result,1\nc,1,s1,Sad,input,3\nc,1,s1,Sad,result,3\n";
    let path = |name: &str, text: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let ours_file = path("ours.csv", ours);
    let want = s::succeed(elum().args(["study", "stats"]).arg(&ours_file));
    // Our names with semicolons or tabs, and without the query column: the same results.
    let no_query: String = ours
        .lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(1);
            f.join(",") + "\n"
        })
        .collect();
    for (name, text) in [
        ("semicolons.csv", ours.replace(',', ";")),
        ("tabs.tsv", ours.replace(',', "\t").replace('\n', "\r\n")),
        ("no-query.csv", no_query),
    ] {
        let file = path(name, &text);
        assert_eq!(
            s::succeed(elum().args(["study", "stats"]).arg(&file)),
            want,
            "{name}"
        );
    }

    // Another tool's names without --columns: the cause, the separator and the header.
    let theirs = path(
        "theirs.csv",
        &ours.replacen("participant", "resp_id", 1).replace(',', ";"),
    );
    let out = run(&["study", "stats"], &theirs);
    refused(
        &out,
        1,
        &[
            &format!(
                "elum: {}: line 1: no 'participant' column",
                theirs.display()
            ),
            "--columns maps other names",
            "read as semicolon-separated, the header has: resp_id, query, image_set",
        ],
    );
    assert_eq!(String::from_utf8_lossy(&out.stderr).lines().count(), 1);
    // A mapped column that is not there: both names.
    let out = run(
        &["study", "stats", "--columns", "participant=respondent"],
        &theirs,
    );
    refused(
        &out,
        1,
        &[
            &format!("elum: {}: line 1: no 'respondent' column", theirs.display()),
            "(--columns reads participant from it)",
        ],
    );
    assert_eq!(String::from_utf8_lossy(&out.stderr).lines().count(), 1);
    // The right mapping reads it.
    assert_eq!(
        s::succeed(
            elum()
                .args(["study", "stats", "--columns", "participant=resp_id"])
                .arg(&theirs)
        ),
        want
    );
    // A key that is not ours: a usage error naming it and the valid ones.
    for command in ["stats", "figure"] {
        let mut cmd = elum();
        cmd.args(["study", command, "--columns", "respondent=resp_id"])
            .arg(&theirs);
        if command == "figure" {
            cmd.args(["-o", "never.svg"]);
        }
        let out = cmd.output().unwrap();
        refused(
            &out,
            2,
            &[
                "'respondent' is not a column of the long format (those are participant, query, \
               image_set, category, group, rating)",
            ],
        );
    }
    // A UTF-16 file (a spreadsheet's "Unicode text") says what to do.
    let utf16: Vec<u8> = [0xff, 0xfe]
        .into_iter()
        .chain(ours.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let wide = tmp.path().join("unicode.txt");
    std::fs::write(&wide, utf16).unwrap();
    refused(
        &run(&["study", "stats"], &wide),
        1,
        &["is UTF-16 text; save it as UTF-8"],
    );
}
