//! `elum study serve` over loopback, the real binary: the participant's way through, the
//! export read back by `elum study stats`, bad and forged requests, idempotent
//! resubmission, returns, and a `kill -9` that loses nothing committed.

use crate::support::study::{self as s, exported, Client, Server};

const CATEGORIES: usize = 6;

/// Answer every page of a fresh participant number `who`, checking each page on the way;
/// returns the client and its answers by page.
fn take_part(server: &Server, who: usize, pages: usize) -> (Client, Vec<Vec<u8>>) {
    let mut c = Client::new(server.addr);
    let consent = c.get("/").unwrap();
    assert_eq!(consent.status, 200);
    assert!(
        consent.text().contains("agree to take part"),
        "{}",
        consent.text()
    );
    assert_eq!(c.start().unwrap(), "/page/1");
    let mut answers = Vec::new();
    for n in 1..=pages {
        let page = c.get(&format!("/page/{n}")).unwrap();
        assert_eq!(page.status, 200, "{}", page.text());
        let html = page.text();
        assert!(html.contains(&format!("Image {n} of {pages}")), "{html}");
        assert_eq!(html.matches("<fieldset").count(), CATEGORIES);
        assert!(
            html.contains("<legend>Sad, Tragic, Melancholic, Depressing, Gloomy, Dark</legend>")
        );
        assert_eq!(html.matches("type=\"radio\"").count(), 5 * CATEGORIES);
        assert!(html.contains("Neither agree nor disagree"));
        let image = c.get(&format!("/page/{n}/image")).unwrap();
        assert_eq!(image.status, 200);
        assert_eq!(image.header("content-type"), Some("image/png"));
        assert!(image.body.starts_with(b"\x89PNG"));
        let ratings = s::ratings_of(who, n, CATEGORIES);
        let r = c.rate(n, &ratings).unwrap();
        assert_eq!(r.status, 303, "{}", r.text());
        let next = if n == pages {
            "/thanks".to_string()
        } else {
            format!("/page/{}", n + 1)
        };
        assert_eq!(r.header("location"), Some(next.as_str()));
        answers.push(ratings);
    }
    let thanks = c.get("/thanks").unwrap();
    assert_eq!(thanks.status, 200);
    assert!(thanks.text().contains("Your answers are saved"));
    (c, answers)
}

#[test]
fn participants_go_through_and_the_export_reads_back_in_stats() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 2, 1, 2, 11);
    let study = s::study_json(&dir);
    let server = Server::start(&dir, "127.0.0.1:0");
    let mut people = Vec::new();
    for who in 0..3 {
        let (c, answers) = take_part(&server, who, 5);
        people.push((c.cookie.clone().unwrap(), answers));
    }
    let status = server.status();
    assert_eq!(status["completed"], 3);
    let per_query = s::completed_per_query(&status);
    assert!(per_query == [1, 2] || per_query == [2, 1], "{per_query:?}");

    let rows = s::export_long(&dir, false);
    assert_eq!(
        rows.len(),
        3 * 2 * CATEGORIES * 2,
        "the filler has no long rows"
    );
    for (id, answers) in &people {
        let (query, got) = exported(&rows, id);
        let query = query.expect("a finished participant is exported");
        assert_eq!(got, s::expected_rows(&study, query, answers), "{id}");
    }

    // The export is what `elum study stats` reads.
    let csv = tmp.path().join("ratings.csv");
    s::succeed(
        crate::support::elum()
            .args(["study", "export"])
            .arg(&dir)
            .arg("-o")
            .arg(&csv),
    );
    let out = s::succeed(crate::support::elum().args(["study", "stats"]).arg(&csv));
    let stats: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let stats = stats.as_array().unwrap();
    assert_eq!(stats.len(), 2 * CATEGORIES);
    assert!(stats.iter().all(|r| r["n1"] == 3 && r["n2"] == 3));
    assert_eq!(stats[0]["image_set"], "set1");
    assert_eq!(stats[0]["category"], "Sad");
    assert!(stats
        .iter()
        .all(|r| r["wilcoxon"].is_null() || r["wilcoxon"]["pairs"] == 3));
    // The table prints p as plain decimals (scientific only below 0.0001), the same values
    // as the JSON, and explains `*` in a legend.
    let table = s::succeed(
        crate::support::elum()
            .args(["study", "stats", "--format", "table"])
            .arg(&csv),
    );
    let table = String::from_utf8(table).unwrap();
    let first = table.lines().nth(1).expect("a row");
    let p_text = first.split_whitespace().nth(6).expect("the p column");
    let p = stats[0]["p"].as_f64().unwrap();
    assert_eq!(p_text, elumination::study::p_plain(p), "{table}");
    if p >= 1e-4 {
        assert!(!p_text.contains('e'), "{p_text} in {table}");
    }
    assert!(
        table.contains("*  p <= 0.0500 (Mann-Whitney U, uncorrected"),
        "{table}"
    );

    // The wide export: one row per participant, the filler's ratings too.
    let wide = s::succeed(
        crate::support::elum()
            .args(["study", "export", "--format", "csv-wide"])
            .arg(&dir),
    );
    let mut reader = csv::Reader::from_reader(wide.as_slice());
    let header = reader.headers().unwrap().clone();
    assert_eq!(header.len(), 3 + 5 * CATEGORIES);
    let filler = header
        .iter()
        .position(|h| h == "filler/filler1.png/Calm")
        .unwrap();
    let records: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(records.len(), 3);
    assert!(records
        .iter()
        .all(|r| (1..=5).contains(&r[filler].parse::<u8>().unwrap())));
}

#[test]
fn bad_and_forged_requests_are_refused_and_the_server_keeps_serving() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 1, 1, 1, 5);
    let server = Server::start(&dir, "127.0.0.1:0");
    let addr = server.addr;
    let mut c = Client::new(addr);
    // Consent not given: the page again, with a message.
    let r = c.post("/start", "consent=no").unwrap();
    assert_eq!(r.status, 422);
    assert!(r.text().contains("Please tick the box"), "{}", r.text());
    assert!(c.cookie.is_none());
    c.start().unwrap();

    // A missing rating and an out-of-range one: the page again, nothing stored.
    let r = c.post("/page/1", "c0=1&c1=2&c2=3&c3=4&c4=5").unwrap();
    assert_eq!(r.status, 422);
    let html = r.text();
    assert!(html.contains("1 is still without an answer"), "{html}");
    assert!(html.contains("fieldset class=\"category missing\""));
    assert!(
        html.contains("value=\"4\" checked"),
        "valid choices are kept: {html}"
    );
    assert!(html.contains("autofocus"));
    let r = c.post("/page/1", "c0=1&c1=2&c2=3&c3=4&c4=5&c5=7").unwrap();
    assert_eq!(r.status, 422);
    let r = c
        .post("/page/1", "c0=1&c1=2&c2=3&c3=4&c4=5&c5=abc")
        .unwrap();
    assert_eq!(r.status, 422);
    assert_eq!(
        c.get("/").unwrap().header("location"),
        Some("/page/1"),
        "a refused page is not stored"
    );

    // Forged: a category twice, a bad escape, another content type, an oversized body.
    assert_eq!(
        c.post("/page/1", "c0=1&c0=2&c1=1&c2=1&c3=1&c4=1&c5=1")
            .unwrap()
            .status,
        400
    );
    assert_eq!(c.post("/page/1", "c0=%zz").unwrap().status, 400);
    let cookie = format!("elum_participant={}", c.cookie.clone().unwrap());
    let json = s::request(
        addr,
        "POST",
        "/page/1",
        &[("Cookie", &cookie), ("Content-Type", "application/json")],
        b"{\"c0\": 1}",
    )
    .unwrap();
    assert_eq!(json.status, 415);
    let big = format!("c0=1&pad={}", "x".repeat(64 * 1024));
    assert_eq!(c.post("/page/1", &big).unwrap().status, 413);
    // A page past the next one, a page that does not exist, a bad page number.
    assert_eq!(c.rate(2, &[3; 6]).unwrap().status, 409);
    assert_eq!(
        c.get("/page/2").unwrap().header("location"),
        Some("/page/1")
    );
    for path in [
        "/page/0",
        "/page/4",
        "/page/-1",
        "/page/1x",
        "/page/99999999999",
        "/nope",
    ] {
        assert_eq!(c.get(path).unwrap().status, 404, "{path}");
    }
    assert_eq!(c.get("/page/3/image").unwrap().status, 404, "a later image");
    // Someone else's or a made-up participant.
    let mut stranger = Client::new(addr);
    stranger.cookie = Some("0123456789abcdef0123456789abcdef".into());
    assert_eq!(stranger.rate(1, &[1; 6]).unwrap().status, 403);
    assert_eq!(
        stranger.get("/page/1").unwrap().header("location"),
        Some("/")
    );
    assert_eq!(stranger.get("/page/1/image").unwrap().status, 403);
    let mut nobody = Client::new(addr);
    assert_eq!(nobody.rate(1, &[1; 6]).unwrap().status, 403);
    nobody.cookie = Some("../../answers.sqlite".into());
    assert_eq!(
        nobody.get("/").unwrap().status,
        200,
        "a malformed cookie is no one"
    );
    // The admin pages need the token.
    for path in ["/admin", "/admin/status.json", "/admin/export.csv"] {
        assert_eq!(s::request(addr, "GET", path, &[], b"").unwrap().status, 401);
        let wrong = format!("{path}?token=0000");
        assert_eq!(
            s::request(addr, "GET", &wrong, &[], b"").unwrap().status,
            401
        );
    }
    let bearer = format!("Bearer {}", server.token);
    let r = s::request(addr, "GET", "/admin", &[("Authorization", &bearer)], b"").unwrap();
    assert_eq!(r.status, 200);
    assert!(r.text().contains("Responses per query"));
    // Not HTTP at all, a wrong method, a huge header.
    let garbage = crate::support::http::raw(addr, b"\x16\x03\x01\x02\x00 not http\r\n\r\n");
    assert!(garbage.map_or(true, |r| r.status == 400));
    assert_eq!(
        s::request(addr, "DELETE", "/page/1", &[], b"")
            .unwrap()
            .status,
        405
    );
    let huge = "a".repeat(512 * 1024);
    let r = s::request(addr, "GET", "/", &[("X-Big", &huge)], b"");
    assert!(r.map_or(true, |r| r.status == 431 || r.status == 400));

    // Still serving, and only the valid answers are stored.
    for n in 1..=3 {
        let r = c.rate(n, &s::ratings_of(0, n, CATEGORIES)).unwrap();
        assert_eq!(r.status, 303);
    }
    let rows = s::export_long(&dir, true);
    assert_eq!(rows.len(), 2 * CATEGORIES);
    let study = s::study_json(&dir);
    let (query, got) = exported(&rows, c.cookie.as_ref().unwrap());
    let answers: Vec<Vec<u8>> = (1..=3).map(|n| s::ratings_of(0, n, CATEGORIES)).collect();
    assert_eq!(got, s::expected_rows(&study, query.unwrap(), &answers));
}

#[test]
fn resubmitting_is_idempotent_and_a_return_continues() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 2, 0, 2, 3);
    let server = Server::start(&dir, "127.0.0.1:0");
    let mut c = Client::new(server.addr);
    c.start().unwrap();
    let first = s::ratings_of(1, 1, CATEGORIES);
    for _ in 0..3 {
        let r = c.rate(1, &first).unwrap();
        assert_eq!(r.header("location"), Some("/page/2"));
    }
    // Consent again (a second tab, a resubmitted form): the same participant, carrying on.
    let r = c.post("/start", "consent=yes").unwrap();
    assert_eq!(r.header("location"), Some("/page/2"));
    assert!(r.header("set-cookie").is_none());
    assert_eq!(
        server.status()["queries"][0]["in_progress"]
            .as_u64()
            .unwrap()
            + server.status()["queries"][1]["in_progress"]
                .as_u64()
                .unwrap(),
        1
    );
    // A return later (a new connection, the same cookie) lands on the first unanswered page.
    let mut back = c.clone();
    assert_eq!(back.get("/").unwrap().header("location"), Some("/page/2"));
    assert_eq!(
        back.get("/thanks").unwrap().header("location"),
        Some("/page/2")
    );
    // Going back to page 1 shows the saved answers; changing one before the end replaces it.
    let page1 = back.get("/page/1").unwrap().text();
    assert!(
        page1.contains(&format!("name=\"c0\" value=\"{}\" checked", first[0])),
        "{page1}"
    );
    let mut changed = first.clone();
    changed[0] = if first[0] == 5 { 1 } else { first[0] + 1 };
    assert_eq!(
        back.rate(1, &changed).unwrap().header("location"),
        Some("/page/2")
    );
    let mut answers = vec![changed.clone()];
    for n in 2..=4 {
        let r = back.rate(n, &s::ratings_of(1, n, CATEGORIES)).unwrap();
        assert_eq!(r.status, 303);
        answers.push(s::ratings_of(1, n, CATEGORIES));
    }
    let before = s::export_long(&dir, false);
    // Finished: resubmitting any page changes nothing.
    for n in 1..=4 {
        let r = back.rate(n, &[1; 6]).unwrap();
        assert_eq!(r.header("location"), Some("/thanks"));
    }
    assert_eq!(
        back.get("/page/2").unwrap().header("location"),
        Some("/thanks")
    );
    let after = s::export_long(&dir, false);
    assert_eq!(before, after);
    let study = s::study_json(&dir);
    let (query, got) = exported(&after, c.cookie.as_ref().unwrap());
    assert_eq!(got, s::expected_rows(&study, query.unwrap(), &answers));
    assert_eq!(got.len(), 2 * CATEGORIES * 2);
}

#[test]
fn kill_9_loses_nothing_committed_and_participants_continue() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 2, 1, 3, 8);
    let study = s::study_json(&dir);
    let server = Server::start(&dir, "127.0.0.1:0");
    // Six participants, each stopped at a different page (0 to 5 answered of 5).
    let mut people: Vec<(Client, Vec<Vec<u8>>)> = Vec::new();
    for who in 0..6 {
        let mut c = Client::new(server.addr);
        c.start().unwrap();
        let mut answers = Vec::new();
        for n in 1..=who.min(5) {
            let ratings = s::ratings_of(who, n, CATEGORIES);
            assert_eq!(c.rate(n, &ratings).unwrap().status, 303);
            answers.push(ratings);
        }
        people.push((c, answers));
    }
    let addr = server.kill();
    // Every acknowledged page is there after the kill.
    let rows = s::export_long(&dir, true);
    let queries = s::queries_of(&dir);
    assert_eq!(queries.len(), 6);
    for (c, answers) in &people {
        let id = c.cookie.as_ref().unwrap();
        let (_, got) = exported(&rows, id);
        assert_eq!(got, s::expected_rows(&study, queries[id], answers), "{id}");
    }
    assert_eq!(
        s::export_long(&dir, false).len(),
        2 * 2 * CATEGORIES,
        "one had finished"
    );
    // Restarted on the same port: everyone continues where they were, and finishes.
    let server = Server::start(&dir, &addr.to_string());
    for (who, (c, answers)) in people.iter_mut().enumerate() {
        let done = answers.len();
        let expected = if done == 5 {
            "/thanks".to_string()
        } else {
            format!("/page/{}", done + 1)
        };
        assert_eq!(
            c.get("/").unwrap().header("location"),
            Some(expected.as_str())
        );
        for n in done + 1..=5 {
            let ratings = s::ratings_of(who, n, CATEGORIES);
            assert_eq!(c.rate(n, &ratings).unwrap().status, 303);
            answers.push(ratings);
        }
    }
    let rows = s::export_long(&dir, false);
    assert_eq!(rows.len(), 6 * 2 * 2 * CATEGORIES);
    for (c, answers) in &people {
        let (query, got) = exported(&rows, c.cookie.as_ref().unwrap());
        assert_eq!(got, s::expected_rows(&study, query.unwrap(), answers));
    }
    assert_eq!(server.status()["completed"], 6);
}
