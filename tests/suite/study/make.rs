//! `elum study make`: the orderings' properties over many seeds and shapes, study.json,
//! rendering missing results, and never losing what a user wrote.

use crate::support::study as s;
use elumination::study::design::{self, Construction};
use std::collections::HashSet;

/// (sets, fillers, queries): the paper's 6 + 3 and 5, denser and tinier ones, more queries
/// than images.
const SHAPES: [(usize, usize, usize); 9] = [
    (6, 3, 5),
    (6, 3, 15),
    (6, 0, 12),
    (2, 0, 4),
    (2, 0, 2),
    (1, 2, 4),
    (3, 1, 7),
    (4, 0, 20),
    (10, 5, 5),
];

#[test]
fn orderings_are_latin_and_keep_inputs_away_from_their_results_over_many_seeds() {
    let mut constructions = HashSet::new();
    for &(sets, fillers, count) in &SHAPES {
        let n = 2 * sets + fillers;
        let partner = design::partners(sets, fillers);
        let mut distinct = HashSet::new();
        for seed in 0..150u64 {
            let seed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let o = design::orderings(n, &partner, count, seed);
            assert_eq!(o.queries.len(), count);
            for q in &o.queries {
                let mut sorted = q.clone();
                sorted.sort_unstable();
                assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "not a permutation");
            }
            // The same position in two queries: never when count <= n, else the least.
            let mut at: std::collections::HashMap<(usize, usize), usize> = Default::default();
            for q in &o.queries {
                for (p, &i) in q.iter().enumerate() {
                    *at.entry((p, i)).or_default() += 1;
                }
            }
            let most = at.values().max().copied().unwrap_or(0);
            assert!(
                most <= count.div_ceil(n),
                "shape {sets}+{fillers}, {count} queries, seed {seed}: an image {most} times at one position"
            );
            let neighbours = o
                .queries
                .iter()
                .flat_map(|q| q.windows(2))
                .filter(|w| partner[w[0]] == Some(w[1]))
                .count();
            assert_eq!(
                neighbours, 0,
                "shape {sets}+{fillers}, seed {seed}: {:?}",
                o.queries
            );
            assert_eq!(o, design::orderings(n, &partner, count, seed), "seeded");
            distinct.insert(o.queries);
            constructions.extend(o.construction);
        }
        // Tiny shapes have few designs at all (2 rows of 4 images: a few dozen).
        let enough = if n <= 4 { 8 } else { 100 };
        assert!(
            distinct.len() >= enough,
            "seeds give different designs: {}",
            distinct.len()
        );
    }
    assert!(!constructions.contains(&Construction::Unavoidable));
    // The paper's shape never needs the fallback; queries differ in what follows what.
    let partner = design::partners(6, 3);
    let o = design::orderings(15, &partner, 5, 2);
    assert_eq!(o.construction, [Construction::Random]);
    let successors: HashSet<(usize, usize)> = o
        .queries
        .iter()
        .flat_map(|q| q.windows(2).map(|w| (w[0], w[1])))
        .collect();
    assert!(
        successors.len() > 50,
        "cyclic shifts would repeat one sequence: {}",
        successors.len()
    );
}

#[test]
fn make_writes_the_study_and_a_json_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, summary) = s::make(tmp.path(), 6, 3, 5, 42);
    assert_eq!(summary["images"], 15);
    assert_eq!(summary["queries"], 5);
    assert_eq!(summary["seed"], 42);
    assert_eq!(summary["max_same_position"], 1);
    assert_eq!(summary["adjacent_partners"], 0);
    let study = s::study_json(&dir);
    assert_eq!(study["format"], "elum-study/1");
    let cats: Vec<&str> = study["categories"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        cats,
        ["Sad", "Dreamy", "Calm", "Happy", "Exciting", "Scary"]
    );
    assert_eq!(study["categories"][5]["adjectives"][4], "Shocking");
    assert_eq!(study["likert"][2], "Neither agree nor disagree");
    assert_eq!(study["sets"][0]["input"], "set1-input.png");
    let images: Vec<String> = std::fs::read_dir(dir.join("images"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(images.len(), 15);
    // The copies are the given files, byte for byte.
    let source = study["sources"]["set2-result.png"].as_str().unwrap();
    assert_eq!(
        std::fs::read(source).unwrap(),
        std::fs::read(dir.join("images/set2-result.png")).unwrap()
    );
    // The same seed gives the same queries.
    let again = tempfile::tempdir().unwrap();
    let (dir2, _) = s::make(again.path(), 6, 3, 5, 42);
    assert_eq!(s::study_json(&dir2)["queries"], study["queries"]);
}

#[test]
fn make_refuses_to_replace_answers_or_other_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 1, 0, 1, 1);
    let pic = tmp.path().join("picture0.png");
    let set = format!(
        "{}:{}",
        pic.display(),
        tmp.path().join("picture1.png").display()
    );
    let make = |extra: &[&str], out: &std::path::Path| {
        crate::support::elum()
            .args(["study", "make", "--set", &set])
            .args(extra)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap()
    };
    // Another study without answers: only with --replace.
    let out = make(&[], &dir);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pass --replace"));
    assert!(make(&["--replace", "--seed", "9"], &dir).status.success());
    assert_eq!(s::study_json(&dir)["seed"], 9);
    // Once someone has answered, never.
    let server = s::Server::start(&dir, "127.0.0.1:0");
    let mut c = s::Client::new(server.addr);
    c.start().unwrap();
    assert_eq!(c.rate(1, &[2; 6]).unwrap().status, 303);
    drop(server);
    let before = std::fs::read(dir.join("study.json")).unwrap();
    let out = make(&["--replace"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("holds the answers of 1 participants"), "{err}");
    assert_eq!(std::fs::read(dir.join("study.json")).unwrap(), before);
    assert_eq!(s::export_long(&dir, true).len(), 6);
    // A directory with other things in it.
    let other = tmp.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let out = make(&["--replace"], &other);
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not an elum study"));
    assert_eq!(std::fs::read(other.join("notes.txt")).unwrap(), b"mine");
    // Not an image, or one browsers cannot show; no result without --render: refused.
    let text = tmp.path().join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let bad = crate::support::elum()
        .args(["study", "make", "--set"])
        .arg(format!("{}:{}", text.display(), pic.display()))
        .arg("-o")
        .arg(tmp.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.starts_with(&format!("elum: {}: ", text.display())),
        "{err}"
    );
    let tiff = tmp.path().join("p.tiff");
    image::open(&pic).unwrap().save(&tiff).unwrap();
    let bad = make(&["--filler", tiff.to_str().unwrap()], &tmp.path().join("y"));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("browsers do not show"));
    let usage = crate::support::elum()
        .args(["study", "make", "--set"])
        .arg(&pic)
        .arg("-o")
        .arg(tmp.path().join("z"))
        .output()
        .unwrap();
    assert_eq!(usage.status.code(), Some(2));
    assert!(!tmp.path().join("x").exists() && !tmp.path().join("z").exists());
}

#[test]
fn render_makes_the_missing_results() {
    let tmp = tempfile::tempdir().unwrap();
    let pics = s::images(tmp.path(), 3, 96, 64);
    let mut out = crate::support::elum();
    out.args([
        "study", "make", "--render", "--size", "64x36", "--seed", "4",
    ])
    .arg("--set")
    .arg(&pics[0])
    .arg("--set")
    .arg(format!("{}:{}", pics[1].display(), pics[2].display()))
    .arg("-o")
    .arg(tmp.path().join("study"));
    let summary: serde_json::Value = serde_json::from_slice(&s::succeed(&mut out)).unwrap();
    assert_eq!(summary["rendered"], serde_json::json!(["set1"]));
    let dir = tmp.path().join("study");
    let render = image::open(dir.join("images/set1-result.png")).unwrap();
    assert_eq!((render.width(), render.height()), (64, 36));
    assert!(
        render.to_rgb8().pixels().any(|p| p.0 != [0, 0, 0]),
        "a lit render"
    );
    let study = s::study_json(&dir);
    assert!(study["sources"]["set1-result.png"]
        .as_str()
        .unwrap()
        .starts_with("rendered by elum from"));
    assert_eq!(
        std::fs::read(&pics[2]).unwrap(),
        std::fs::read(dir.join("images/set2-result.png")).unwrap(),
        "a given result is copied, not rendered"
    );
}
