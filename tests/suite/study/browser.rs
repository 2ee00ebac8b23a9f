//! The study in a real browser (issue 14, part 6): `tests/browser/study.mjs` takes thirty
//! participants through the real pages of `elum study serve` in headless chromium, some at
//! once, one abandoning halfway, one reloading and returning, one using the keyboard;
//! this side SIGKILLs the server mid-study when the script asks (a participant then submits
//! a page into the void) and restarts it on the same port when it asks again. Then the
//! export must hold exactly the finished participants' answers, 72 set ratings each (6 sets
//! × 6 categories × input and result), and the completed responses per query differ by at
//! most one. A failed load is a fault except during the planned outage. On the way, the
//! script checks that the image stays in view while each group is clicked, on a phone
//! (390×844) and a desktop (1280×860), that nothing scrolls sideways, and that keyboard
//! focus never hides under the image (issue 21); screenshots of both sizes go to
//! target/study-screenshots/, emptied first, so they are this run's.

use crate::support::external::browser_child;
use crate::support::study::{self as s, Server};
use std::io::{BufRead, BufReader, Write};
use std::time::Instant;

#[test]
fn thirty_participants_in_chromium_survive_a_kill_and_are_exported_exactly() {
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make_sized(tmp.path(), (6, 0, 5, 14), (160, 90));
    let study = s::study_json(&dir);
    let mut server = Some(Server::start(&dir, "127.0.0.1:0"));
    let url = format!("http://{}", server.as_ref().unwrap().addr);
    // Emptied first, so every screenshot checked below is this run's.
    let shots = crate::support::fresh_target_dir("study-screenshots");
    let mut child = browser_child("study.mjs", &[&url, shots.to_str().unwrap(), "30"]);
    let mut to_script = child.stdin.take().unwrap();
    let mut result = None;
    let mut kills = 0;
    let mut addr = None;
    for line in BufReader::new(child.stdout.take().unwrap()).lines() {
        let line = line.unwrap();
        let answer = match line.as_str() {
            "kill" => {
                addr = Some(server.take().unwrap().kill());
                kills += 1;
                Some("killed")
            }
            "restart" => {
                server = Some(Server::start(&dir, &addr.unwrap().to_string()));
                Some("restarted")
            }
            _ => None,
        };
        if let Some(answer) = answer {
            writeln!(to_script, "{answer}").unwrap();
            to_script.flush().unwrap();
        } else if let Some(json) = line.strip_prefix("result ") {
            result = Some(serde_json::from_str::<serde_json::Value>(json).unwrap());
        } else {
            eprintln!("study.mjs: {line}");
        }
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "the browser script failed");
    let result = result.expect("the script printed its result");
    assert_eq!(kills, 1, "the server was killed mid-study");
    assert!(
        result["recoveries"].as_u64().unwrap() >= 1,
        "a page failed in the outage"
    );
    let people = result["participants"].as_array().unwrap();
    assert_eq!(people.len(), 30);

    let answers_of = |p: &serde_json::Value| -> Vec<Vec<u8>> {
        let by_page = p["answers"].as_object().unwrap();
        (1..=by_page.len())
            .map(|n| {
                by_page[&n.to_string()]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|r| r.as_u64().unwrap() as u8)
                    .collect()
            })
            .collect()
    };
    let rows = s::export_long(&dir, false);
    let finished: Vec<&serde_json::Value> =
        people.iter().filter(|p| p["finished"] == true).collect();
    assert_eq!(finished.len(), 29, "all but the one who abandoned");
    let mut exported_ids = std::collections::BTreeSet::new();
    for r in &rows {
        exported_ids.insert(r[0].clone());
    }
    let finished_ids: std::collections::BTreeSet<String> = finished
        .iter()
        .map(|p| p["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        exported_ids, finished_ids,
        "exactly the finished participants"
    );
    for p in &finished {
        let id = p["id"].as_str().unwrap();
        let (query, got) = s::exported(&rows, id);
        assert_eq!(got.len(), 72, "participant {}", p["who"]);
        let answers = answers_of(p);
        assert_eq!(answers.len(), 12);
        assert_eq!(
            got,
            s::expected_rows(&study, query.unwrap(), &answers),
            "{id}"
        );
    }
    // The one who abandoned: not in the export, but every page they answered is kept.
    let gone = people.iter().find(|p| p["finished"] == false).unwrap();
    let id = gone["id"].as_str().unwrap();
    let partial = s::export_long(&dir, true);
    let queries = s::queries_of(&dir);
    let (_, kept) = s::exported(&partial, id);
    assert_eq!(
        kept,
        s::expected_rows(&study, queries[id], &answers_of(gone))
    );
    assert!(!kept.is_empty());

    let per_query = s::completed_per_query(&server.as_ref().unwrap().status());
    let (lo, hi) = (
        per_query.iter().min().unwrap(),
        per_query.iter().max().unwrap(),
    );
    assert!(hi - lo <= 1, "completed per query: {per_query:?}");
    assert_eq!(per_query.iter().sum::<u64>(), 29);
    // The image stayed in view as every group was clicked (the last included) on the
    // phone and the desktop, nothing scrolled sideways, and focused answers were clear of
    // the sticky image (issue 21): the script throws otherwise; here, that it checked.
    let checks = |size: &str| result["inView"][size].as_u64().unwrap_or(0);
    assert_eq!(
        (checks("phone"), checks("desktop")),
        (18, 18),
        "6 groups on each of 3 pages"
    );
    assert_eq!(
        result["focusChecks"], 15,
        "5 groups backed up through on 3 pages"
    );
    for shot in [
        "study-consent.png",
        "study-rating.png",
        "study-rating-narrow.png",
        "study-rating-last-group.png",
        "study-rating-narrow-last-group.png",
    ] {
        let picture = image::open(shots.join(shot)).unwrap_or_else(|e| panic!("{shot}: {e}"));
        assert!(picture.width() >= 390 && picture.height() > 0, "{shot}");
    }
    let view = |shot: &str| image::image_dimensions(shots.join(shot)).unwrap();
    assert_eq!(view("study-rating-narrow-last-group.png"), (390, 844));
    assert_eq!(view("study-rating-last-group.png"), (1280, 860));
    eprintln!(
        "study browser: 30 participants ({} finished), 1 kill after {} finished, {} pages \
         lost to the outage and recovered ({} retries; {} failed loads excused, all in the outage), \
         completed per query {per_query:?}; script {:.1} s, test {:.1} s",
        finished.len(),
        result["killedAfter"],
        result["recoveries"],
        result["outageRetries"],
        result["excusedErrors"],
        result["ms"].as_f64().unwrap() / 1e3,
        started.elapsed().as_secs_f64()
    );
}
