//! A load client for `elum study serve`, as a process of its own (issue 23, part 3).
//!
//! It makes a small study (2 sets, 4 images, 4 queries) with `elum study make`, starts
//! `elum study serve` on it, and runs PARTICIPANTS threads for SECONDS: each a browser with
//! one keep-alive connection that never pauses, going through the whole study again and
//! again as new participants (consent, start, then per page the rating page, the style
//! sheet, the image and the answers, then the thank-you page). Every request is timed; it
//! prints p50, p99 and the maximum per kind, and the answers' p99 against the style
//! sheet's (the static file's floor under the same load). Then it kills the server with
//! SIGKILL and checks, from `elum study export --include-partial`, that every answer page
//! the server acknowledged (its `303`) is stored.
//!
//! ```sh
//! cargo build --release --bin elum --example study_load
//! target/release/examples/study_load --elum target/release/elum [--participants 200] [--seconds 10]
//! ```

use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Barrier};
use std::time::{Duration, Instant};

const CATEGORIES: usize = 6;
const PAGES: usize = 4;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let elum = PathBuf::from(arg("--elum").unwrap_or_else(|| "target/release/elum".into()));
    let participants: usize = arg("--participants").map_or(200, |v| v.parse().expect("a count"));
    let seconds: f64 = arg("--seconds").map_or(10.0, |v| v.parse().expect("seconds"));

    let tmp = std::env::temp_dir().join(format!("elum-study-load-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("a temporary directory");
    let dir = make_study(&elum, &tmp);

    let mut server = Command::new(&elum)
        .args(["study", "serve"])
        .arg(&dir)
        .args(["--http", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("elum study serve starts");
    let mut lines = BufReader::new(server.stdout.take().expect("stdout")).lines();
    let first = lines
        .next()
        .and_then(|l| l.ok())
        .expect("elum study serve prints its address");
    // The rest of its output (the admin's address) is read, so that it never writes to a
    // closed pipe.
    std::thread::spawn(move || lines.for_each(drop));
    let addr: SocketAddr = first
        .strip_prefix("elum study: participants: http://")
        .and_then(|s| s.strip_suffix('/'))
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("unexpected first line: {first}"));

    let go = Arc::new(Barrier::new(participants));
    let deadline = Duration::from_secs_f64(seconds);
    let threads: Vec<_> = (0..participants)
        .map(|who| {
            let go = go.clone();
            std::thread::spawn(move || browser(addr, who, &go, deadline))
        })
        .collect();
    let results: Vec<Run> = threads
        .into_iter()
        .map(|t| t.join().expect("a browser failed"))
        .collect();

    // SIGKILL: what was acknowledged must be on the disk.
    let _ = server.kill();
    let _ = server.wait();

    let mut by_kind: BTreeMap<&str, Vec<Duration>> = BTreeMap::new();
    for r in &results {
        for (kind, d) in &r.times {
            by_kind.entry(kind).or_default().push(*d);
        }
    }
    let pages: usize = results.iter().map(|r| r.acknowledged.len()).sum();
    println!("study load: {participants} browsers, {seconds} s, {pages} answer pages acknowledged");
    let mut p99s = HashMap::new();
    for (kind, mut ds) in by_kind {
        ds.sort_unstable();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let p99 = percentile(&ds, 0.99);
        p99s.insert(kind, p99);
        println!(
            "study load: {kind:<14} n={:<6} p50 {:>7.1} ms  p99 {:>7.1} ms  max {:>7.1} ms",
            ds.len(),
            ms(percentile(&ds, 0.50)),
            ms(p99),
            ms(*ds.last().expect("timed"))
        );
    }
    if let (Some(a), Some(s)) = (p99s.get("answers"), p99s.get("style sheet")) {
        println!(
            "study load: answers p99 / style sheet p99 = {:.2}",
            a.as_secs_f64() / s.as_secs_f64()
        );
    }

    let stored = export(&elum, &dir);
    let mut lost = 0;
    for r in &results {
        for (id, n, ratings) in &r.acknowledged {
            for (c, v) in ratings.iter().enumerate() {
                if stored.get(&(id.clone(), *n, c)) != Some(v) {
                    lost += 1;
                }
            }
        }
    }
    println!(
        "study load: {} ratings acknowledged, {lost} lost after kill -9",
        pages * CATEGORIES
    );
    let _ = std::fs::remove_dir_all(&tmp);
    if lost > 0 {
        std::process::exit(1);
    }
}

/// What one browser did: its timings, and every answer page acknowledged (participant,
/// page, ratings).
struct Run {
    times: Vec<(&'static str, Duration)>,
    acknowledged: Vec<(String, usize, Vec<u8>)>,
}

fn browser(addr: SocketAddr, who: usize, go: &Barrier, deadline: Duration) -> Run {
    let mut conn = Conn::new(addr);
    let mut run = Run {
        times: Vec::new(),
        acknowledged: Vec::new(),
    };
    go.wait();
    let started = Instant::now();
    let mut round = 0;
    while started.elapsed() < deadline {
        let mut cookie: Option<String> = None;
        let mut timed = |kind: &'static str, method: &str, path: &str, body: &str| {
            let t = Instant::now();
            let r = conn.request(method, path, cookie.as_deref(), body);
            run.times.push((kind, t.elapsed()));
            r
        };
        let r = timed("consent page", "GET", "/", "");
        assert_eq!(r.status, 200);
        let r = timed("start", "POST", "/start", "consent=yes");
        assert_eq!(r.status, 303);
        let id = r.cookie.expect("a participant cookie");
        cookie = Some(format!("elum_participant={id}"));
        let mut timed = |kind: &'static str, method: &str, path: &str, body: &str| {
            let t = Instant::now();
            let r = conn.request(method, path, cookie.as_deref(), body);
            run.times.push((kind, t.elapsed()));
            r
        };
        let mut answered = Vec::new();
        for n in 1..=PAGES {
            let r = timed("rating page", "GET", &format!("/page/{n}"), "");
            assert_eq!(r.status, 200);
            let r = timed("style sheet", "GET", "/style.css", "");
            assert_eq!(r.status, 200);
            let r = timed("image", "GET", &format!("/page/{n}/image"), "");
            assert_eq!(r.status, 200);
            let ratings: Vec<u8> = (0..CATEGORIES)
                .map(|c| ((who * 7 + round * 11 + n * 3 + c * 5) % 5 + 1) as u8)
                .collect();
            let form: Vec<String> = ratings
                .iter()
                .enumerate()
                .map(|(c, v)| format!("c{c}={v}"))
                .collect();
            let r = timed("answers", "POST", &format!("/page/{n}"), &form.join("&"));
            assert_eq!(r.status, 303);
            answered.push((id.clone(), n, ratings));
        }
        let r = timed("thank-you page", "GET", "/thanks", "");
        assert_eq!(r.status, 200);
        run.acknowledged.extend(answered);
        round += 1;
    }
    run
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let i = ((sorted.len() as f64 * p).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

struct Reply {
    status: u16,
    cookie: Option<String>,
}

/// One keep-alive HTTP/1.1 connection (reopened when the server closes it).
struct Conn {
    addr: SocketAddr,
    stream: Option<BufReader<TcpStream>>,
}

impl Conn {
    fn new(addr: SocketAddr) -> Conn {
        Conn { addr, stream: None }
    }

    fn request(&mut self, method: &str, path: &str, cookie: Option<&str>, body: &str) -> Reply {
        for _ in 0..3 {
            if let Ok(r) = self.try_request(method, path, cookie, body) {
                return r;
            }
            self.stream = None;
        }
        panic!("{method} {path} failed three times");
    }

    fn try_request(
        &mut self,
        method: &str,
        path: &str,
        cookie: Option<&str>,
        body: &str,
    ) -> std::io::Result<Reply> {
        if self.stream.is_none() {
            let s = TcpStream::connect(self.addr)?;
            s.set_nodelay(true)?;
            s.set_read_timeout(Some(Duration::from_secs(60)))?;
            self.stream = Some(BufReader::new(s));
        }
        let stream = self.stream.as_mut().expect("connected");
        let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {}\r\n", self.addr);
        if let Some(c) = cookie {
            head.push_str(&format!("Cookie: {c}\r\n"));
        }
        if method == "POST" {
            head.push_str(&format!(
                "Content-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n",
                body.len()
            ));
        }
        head.push_str("\r\n");
        head.push_str(body);
        stream.get_mut().write_all(head.as_bytes())?;
        let bad = |m: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, m.to_string());
        let mut line = String::new();
        stream.read_line(&mut line)?;
        let status: u16 = line
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| bad("no status line"))?;
        let mut length = 0usize;
        let mut cookie = None;
        let mut close = false;
        loop {
            line.clear();
            if stream.read_line(&mut line)? == 0 {
                return Err(bad("closed in the headers"));
            }
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            let Some((k, v)) = l.split_once(':') else {
                continue;
            };
            let (k, v) = (k.trim().to_ascii_lowercase(), v.trim());
            match k.as_str() {
                "content-length" => length = v.parse().map_err(|_| bad("a length"))?,
                "set-cookie" => {
                    cookie = v
                        .split(';')
                        .next()
                        .and_then(|kv| kv.strip_prefix("elum_participant="))
                        .map(str::to_string)
                }
                "connection" => close = v.eq_ignore_ascii_case("close"),
                "transfer-encoding" => return Err(bad("chunked replies are not read")),
                _ => {}
            }
        }
        let mut sink = vec![0; length];
        stream.read_exact(&mut sink)?;
        if close {
            self.stream = None;
        }
        Ok(Reply { status, cookie })
    }
}

/// `elum study make` on four fresh 320×240 PNGs: 2 sets, 4 queries.
fn make_study(elum: &Path, tmp: &Path) -> PathBuf {
    let pics: Vec<PathBuf> = (0..4u32)
        .map(|k| {
            let img = image::RgbImage::from_fn(320, 240, |x, y| {
                image::Rgb([
                    ((x + k * 37) % 256) as u8,
                    ((y + k * 74) % 256) as u8,
                    ((k * 61 + (x / 8 + y / 8) % 2 * 60) % 256) as u8,
                ])
            });
            let p = tmp.join(format!("picture{k}.png"));
            img.save(&p).expect("writes an image");
            p
        })
        .collect();
    let dir = tmp.join("study");
    let out = Command::new(elum)
        .args(["study", "make", "--queries", "4", "--seed", "21", "-o"])
        .arg(&dir)
        .arg("--set")
        .arg(format!("{}:{}", pics[0].display(), pics[1].display()))
        .arg("--set")
        .arg(format!("{}:{}", pics[2].display(), pics[3].display()))
        .output()
        .expect("elum study make runs");
    assert!(
        out.status.success(),
        "elum study make: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// The stored ratings: (participant, page, category index) → rating, from the long export
/// with partial participants (pages found from each participant's query order).
fn export(elum: &Path, dir: &Path) -> HashMap<(String, usize, usize), u8> {
    let study: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("study.json")).expect("study.json"))
            .expect("study.json is JSON");
    let out = Command::new(elum)
        .args(["study", "export", "--include-partial"])
        .arg(dir)
        .output()
        .expect("elum study export runs");
    assert!(out.status.success(), "elum study export failed");
    let categories: Vec<String> = study["categories"]
        .as_array()
        .expect("categories")
        .iter()
        .map(|c| c["name"].as_str().expect("a name").to_string())
        .collect();
    let sets = study["sets"].as_array().expect("sets");
    let queries = study["queries"].as_array().expect("queries");
    let mut stored = HashMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let [id, query, set, category, group, rating] = f[..] else {
            continue;
        };
        let query: usize = query.parse::<usize>().expect("a query") - 1;
        let set = sets
            .iter()
            .find(|s| s["name"] == set)
            .expect("a set of the study");
        let image = set[group].as_str().expect("an image");
        let order = queries[query].as_array().expect("an order");
        let n = 1 + order.iter().position(|i| i == image).expect("a page");
        let c = categories
            .iter()
            .position(|c| c == category)
            .expect("a category");
        stored.insert((id.to_string(), n, c), rating.parse().expect("a rating"));
    }
    stored
}
