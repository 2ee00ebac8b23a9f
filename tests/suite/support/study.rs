//! What the study tests share: small distinct images, a study made with `elum study make`,
//! the real `elum study serve` as a child process (killable with SIGKILL), and a small
//! HTTP/1.1 client with one cookie, as a participant's browser keeps it.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// Run `cmd` (an `elum` command), failing the test with its stderr unless it succeeds;
/// returns its standard output.
pub fn succeed(cmd: &mut assert_cmd::Command) -> Vec<u8> {
    let out = cmd.output().expect("elum runs");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// A participant's exported ratings: (image_set, category, group) → rating.
pub type Rows = std::collections::BTreeMap<(String, String, String), u8>;

/// The long export's rows of participant `id`, and its query (0-based; `None` when it has
/// no rows).
pub fn exported(rows: &[[String; 6]], id: &str) -> (Option<usize>, Rows) {
    let mut query = None;
    let mut out = Rows::new();
    for r in rows.iter().filter(|r| r[0] == id) {
        query = Some(r[1].parse::<usize>().expect("a query") - 1);
        let previous = out.insert(
            (r[2].clone(), r[3].clone(), r[4].clone()),
            r[5].parse().expect("a rating"),
        );
        assert!(previous.is_none(), "a rating exported twice: {r:?}");
    }
    (query, out)
}

/// Completed responses per query, from the admin's status JSON.
pub fn completed_per_query(status: &serde_json::Value) -> Vec<u64> {
    status["queries"]
        .as_array()
        .expect("queries")
        .iter()
        .map(|q| q["completed"].as_u64().expect("a count"))
        .collect()
}

/// `count` small PNGs (`w`×`h`), each a different colour and pattern, in `dir`.
pub fn images(dir: &Path, count: usize, w: u32, h: u32) -> Vec<PathBuf> {
    (0..count)
        .map(|k| {
            let img = image::RgbImage::from_fn(w, h, |x, y| {
                let t = k as u32 * 37;
                image::Rgb([
                    ((x * 255 / w.max(1) + t) % 256) as u8,
                    ((y * 255 / h.max(1) + 2 * t) % 256) as u8,
                    ((k as u32 * 61 + (x / 8 + y / 8) % 2 * 60) % 256) as u8,
                ])
            });
            let p = dir.join(format!("picture{k}.png"));
            img.save(&p).expect("writes a test image");
            p
        })
        .collect()
}

/// `elum study make` with `sets` sets (and `fillers` fillers) of fresh images into
/// `parent/study`; returns the directory and the JSON summary.
pub fn make(
    parent: &Path,
    sets: usize,
    fillers: usize,
    queries: usize,
    seed: u64,
) -> (PathBuf, serde_json::Value) {
    make_sized(parent, (sets, fillers, queries, seed), (48, 32))
}

/// [`make`] with images of `size` pixels; `shape` is (sets, fillers, queries, seed).
pub fn make_sized(
    parent: &Path,
    shape: (usize, usize, usize, u64),
    size: (u32, u32),
) -> (PathBuf, serde_json::Value) {
    let (sets, fillers, queries, seed) = shape;
    let pics = images(parent, 2 * sets + fillers, size.0, size.1);
    let dir = parent.join("study");
    let mut cmd = super::elum();
    cmd.args(["study", "make", "--queries", &queries.to_string()])
        .args(["--seed", &seed.to_string(), "-o"])
        .arg(&dir);
    for k in 0..sets {
        cmd.arg("--set").arg(format!(
            "{}:{}",
            pics[2 * k].display(),
            pics[2 * k + 1].display()
        ));
    }
    for f in &pics[2 * sets..] {
        cmd.arg("--filler").arg(f);
    }
    let summary = serde_json::from_slice(&succeed(&mut cmd)).expect("a JSON summary");
    (dir, summary)
}

/// The study's `study.json`.
pub fn study_json(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("study.json")).expect("study.json"))
        .expect("study.json is JSON")
}

/// A running `elum study serve`.
pub struct Server {
    child: Child,
    pub addr: SocketAddr,
    pub token: String,
}

impl Server {
    /// Start the real binary on `dir`, on `addr` (port 0: a free one); returns once it
    /// listens.
    pub fn start(dir: &Path, addr: &str) -> Server {
        let bin = assert_cmd::cargo::cargo_bin("elum");
        let mut child = Command::new(bin)
            .args(["study", "serve"])
            .arg(dir)
            .args(["--http", addr])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("elum study serve starts");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let mut next = || {
            lines
                .next()
                .and_then(|l| l.ok())
                .expect("elum study serve prints its addresses")
        };
        let participants = next();
        let admin = next();
        let addr = participants
            .strip_prefix("elum study: participants: http://")
            .and_then(|s| s.strip_suffix('/'))
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("unexpected first line: {participants}"));
        let token = admin
            .split_once("?token=")
            .map(|(_, t)| t.to_string())
            .unwrap_or_else(|| panic!("unexpected second line: {admin}"));
        Server { child, addr, token }
    }

    /// SIGKILL, and wait for the process to be gone.
    pub fn kill(mut self) -> SocketAddr {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.addr
    }

    /// The admin's status JSON.
    pub fn status(&self) -> serde_json::Value {
        let r = request(
            self.addr,
            "GET",
            &format!("/admin/status.json?token={}", self.token),
            &[],
            b"",
        )
        .expect("status");
        assert_eq!(r.status, 200, "{}", r.text());
        serde_json::from_slice(&r.body).expect("status JSON")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub use super::http::{request, Reply};

/// A participant's browser: one cookie, forms posted as a browser posts them.
#[derive(Debug, Clone)]
pub struct Client {
    pub addr: SocketAddr,
    pub cookie: Option<String>,
}

impl Client {
    pub fn new(addr: SocketAddr) -> Client {
        Client { addr, cookie: None }
    }

    fn send(&mut self, method: &str, path: &str, body: &[u8]) -> std::io::Result<Reply> {
        let cookie = self
            .cookie
            .as_ref()
            .map(|c| format!("elum_participant={c}"));
        let mut headers: Vec<(&str, &str)> = Vec::new();
        if let Some(c) = &cookie {
            headers.push(("Cookie", c));
        }
        if method == "POST" {
            headers.push(("Content-Type", "application/x-www-form-urlencoded"));
        }
        let r = request(self.addr, method, path, &headers, body)?;
        if let Some(v) = r.header("set-cookie") {
            if let Some(id) = v
                .split(';')
                .next()
                .and_then(|kv| kv.strip_prefix("elum_participant="))
            {
                self.cookie = Some(id.to_string());
            }
        }
        Ok(r)
    }

    pub fn get(&mut self, path: &str) -> std::io::Result<Reply> {
        self.send("GET", path, b"")
    }

    pub fn post(&mut self, path: &str, body: &str) -> std::io::Result<Reply> {
        self.send("POST", path, body.as_bytes())
    }

    /// Consent; the page it is sent to.
    pub fn start(&mut self) -> std::io::Result<String> {
        let r = self.post("/start", "consent=yes")?;
        assert_eq!(r.status, 303, "{}", r.text());
        Ok(r.header("location").unwrap_or_default().to_string())
    }

    /// Answer page `n` with `ratings` (one per category); the reply.
    pub fn rate(&mut self, n: usize, ratings: &[u8]) -> std::io::Result<Reply> {
        self.post(&format!("/page/{n}"), &form(ratings))
    }
}

/// `c0=…&c1=…` for `ratings`.
pub fn form(ratings: &[u8]) -> String {
    ratings
        .iter()
        .enumerate()
        .map(|(c, r)| format!("c{c}={r}"))
        .collect::<Vec<_>>()
        .join("&")
}

/// The ratings a test participant gives on page `n`: a fixed function of both, so that
/// what is exported can be checked against it.
pub fn ratings_of(participant: usize, n: usize, categories: usize) -> Vec<u8> {
    (0..categories)
        .map(|c| ((participant * 7 + n * 3 + c * 5) % 5 + 1) as u8)
        .collect()
}

/// The long export of `dir` (`elum study export`, with `--include-partial` when asked) as
/// rows of (participant, query, image_set, category, group, rating).
pub fn export_long(dir: &Path, partial: bool) -> Vec<[String; 6]> {
    let mut cmd = super::elum();
    cmd.args(["study", "export"]).arg(dir);
    if partial {
        cmd.arg("--include-partial");
    }
    let out = succeed(&mut cmd);
    let mut reader = csv::Reader::from_reader(out.as_slice());
    let header: Vec<String> = reader
        .headers()
        .expect("a header")
        .iter()
        .map(str::to_string)
        .collect();
    assert_eq!(
        header,
        [
            "participant",
            "query",
            "image_set",
            "category",
            "group",
            "rating"
        ]
    );
    reader
        .records()
        .map(|r| {
            let r = r.expect("a CSV row");
            std::array::from_fn(|i| r[i].to_string())
        })
        .collect()
}

/// What the export should hold for one participant's answers: (image_set, category,
/// group) → rating, from `study.json` and the answers by page (`answers[n - 1]`).
pub fn expected_rows(study: &serde_json::Value, query: usize, answers: &[Vec<u8>]) -> Rows {
    let order = study["queries"][query].as_array().expect("a query");
    let categories: Vec<&str> = study["categories"]
        .as_array()
        .expect("categories")
        .iter()
        .map(|c| c["name"].as_str().expect("a name"))
        .collect();
    let mut out = Rows::new();
    for (page, ratings) in answers.iter().enumerate() {
        let image = order[page].as_str().expect("an image name");
        for set in study["sets"].as_array().expect("sets") {
            let group = if set["input"] == image {
                "input"
            } else if set["result"] == image {
                "result"
            } else {
                continue;
            };
            for (c, r) in categories.iter().zip(ratings) {
                out.insert(
                    (
                        set["name"].as_str().expect("name").to_string(),
                        c.to_string(),
                        group.to_string(),
                    ),
                    *r,
                );
            }
        }
    }
    out
}

/// Every participant's query (0-based), from the wide export with partial answers (which
/// lists participants who answered nothing yet, too).
pub fn queries_of(dir: &Path) -> std::collections::HashMap<String, usize> {
    let out = super::elum()
        .args([
            "study",
            "export",
            "--format",
            "csv-wide",
            "--include-partial",
        ])
        .arg(dir)
        .output()
        .expect("elum runs");
    assert!(out.status.success());
    csv::Reader::from_reader(out.stdout.as_slice())
        .records()
        .map(|r| {
            let r = r.expect("a CSV row");
            (
                r[0].to_string(),
                r[1].parse::<usize>().expect("a query") - 1,
            )
        })
        .collect()
}
