//! The load test of issue 14: 200 participants at once over loopback against the real
//! `elum study serve` (a small study: 2 sets, 4 images, 4 queries), every page of every
//! participant timed. Prints p50, p99 and the maximum latency per page (`cargo test --test
//! suite study::load -- --nocapture`) and the answers acknowledged against those exported;
//! asserts that none is lost, that the queries stay balanced, and a generous latency bound.

use crate::support::study::{self as s, Client, Server};
use std::collections::BTreeMap;
use std::sync::{Arc, Barrier};
use std::time::{Duration, Instant};

const PARTICIPANTS: usize = 200;
const CATEGORIES: usize = 6;
const PAGES: usize = 4;

type Timings = Vec<(&'static str, Duration)>;

fn participant(
    addr: std::net::SocketAddr,
    who: usize,
    go: &Barrier,
) -> (String, Vec<Vec<u8>>, Timings) {
    let mut c = Client::new(addr);
    let mut times = Vec::new();
    let mut timed = |kind: &'static str, f: &mut dyn FnMut(&mut Client) -> s::Reply| {
        let t = Instant::now();
        let r = f(&mut c);
        times.push((kind, t.elapsed()));
        r
    };
    go.wait();
    let r = timed("consent page", &mut |c| c.get("/").expect("GET /"));
    assert_eq!(r.status, 200);
    let r = timed("start", &mut |c| {
        c.post("/start", "consent=yes").expect("POST /start")
    });
    assert_eq!(r.status, 303);
    let mut answers = Vec::new();
    for n in 1..=PAGES {
        let r = timed("rating page", &mut |c| {
            c.get(&format!("/page/{n}")).expect("GET page")
        });
        assert_eq!(r.status, 200);
        let r = timed("image", &mut |c| {
            c.get(&format!("/page/{n}/image")).expect("GET image")
        });
        assert_eq!(r.status, 200);
        let ratings = s::ratings_of(who, n, CATEGORIES);
        let r = timed("answers (commit)", &mut |c| {
            c.rate(n, &ratings).expect("POST page")
        });
        assert_eq!(r.status, 303, "{}", r.text());
        answers.push(ratings);
    }
    let r = timed("thank-you page", &mut |c| {
        c.get("/thanks").expect("GET /thanks")
    });
    assert_eq!(r.status, 200);
    (c.cookie.expect("a participant cookie"), answers, times)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let i = ((sorted.len() as f64 * p).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

#[test]
fn two_hundred_concurrent_participants_lose_no_answer() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = s::make(tmp.path(), 2, 0, 4, 21);
    let study = s::study_json(&dir);
    let server = Server::start(&dir, "127.0.0.1:0");
    let addr = server.addr;
    let go = Arc::new(Barrier::new(PARTICIPANTS));
    let started = Instant::now();
    let threads: Vec<_> = (0..PARTICIPANTS)
        .map(|who| {
            let go = go.clone();
            std::thread::spawn(move || participant(addr, who, &go))
        })
        .collect();
    let results: Vec<_> = threads
        .into_iter()
        .map(|t| t.join().expect("a participant failed"))
        .collect();
    let wall = started.elapsed();

    // Latency per page.
    let mut by_kind: BTreeMap<&str, Vec<Duration>> = BTreeMap::new();
    for (_, _, times) in &results {
        for (kind, d) in times {
            by_kind.entry(kind).or_default().push(*d);
        }
    }
    eprintln!(
        "study load: {PARTICIPANTS} concurrent participants, {PAGES} images each, {:.2} s wall",
        wall.as_secs_f64()
    );
    let mut worst_p99 = Duration::ZERO;
    for (kind, mut ds) in by_kind {
        ds.sort_unstable();
        let p99 = percentile(&ds, 0.99);
        worst_p99 = worst_p99.max(p99);
        eprintln!(
            "study load: {kind:<17} n={:<4} p50 {:>7.1} ms  p99 {:>7.1} ms  max {:>7.1} ms",
            ds.len(),
            percentile(&ds, 0.50).as_secs_f64() * 1e3,
            p99.as_secs_f64() * 1e3,
            ds.last().unwrap().as_secs_f64() * 1e3
        );
    }

    // Every acknowledged answer is exported, exactly.
    let rows = s::export_long(&dir, false);
    let acknowledged = PARTICIPANTS * PAGES * CATEGORIES;
    let mut lost = 0;
    let mut exported_participants = 0;
    for (id, answers, _) in &results {
        match s::exported(&rows, id) {
            (Some(query), got) => {
                exported_participants += 1;
                let want = s::expected_rows(&study, query, answers);
                lost += want.iter().filter(|(k, v)| got.get(*k) != Some(v)).count();
            }
            (None, _) => lost += PAGES * CATEGORIES,
        }
    }
    eprintln!(
        "study load: {acknowledged} ratings acknowledged, {} exported, {lost} lost",
        rows.len()
    );
    assert_eq!(lost, 0);
    assert_eq!(rows.len(), acknowledged);
    assert_eq!(exported_participants, PARTICIPANTS);

    // Balanced: completed responses per query differ by at most one.
    let status = server.status();
    let per_query = s::completed_per_query(&status);
    eprintln!("study load: completed per query {per_query:?}");
    let (lo, hi) = (
        per_query.iter().min().unwrap(),
        per_query.iter().max().unwrap(),
    );
    assert!(hi - lo <= 1, "{per_query:?}");
    // Generous: two shared cores (the figures are measured by examples/study_load.rs).
    assert!(worst_p99 < Duration::from_secs(10), "p99 {worst_p99:?}");
}
