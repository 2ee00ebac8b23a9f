//! The study server's one writer: group commit of the participants' writes.
//!
//! Every write (a new participant, a page's answers) is a [`Job`] sent over a channel to
//! one thread that owns the database's write connection. It takes every job waiting, runs
//! them in one transaction ([`Store::batch`], each job in a savepoint of its own), commits
//! (one fsync under `synchronous = FULL`), and only then applies them to the participants
//! kept in memory ([`Live`]) and answers each request. So an answer is acknowledged only
//! once it is on the disk (the `kill -9` test in `tests/suite/study/serve.rs`), while the
//! pages that arrive during one commit's sync share the next one: 200 participants cost a
//! handful of syncs a round instead of 200 in a queue.
//!
//! Reads (the pages, the images, the admin's counts) never touch the database: they read
//! [`Live`], which holds what has been committed and nothing else, behind a lock held for
//! microseconds (never across a sync).

use super::assign;
use crate::study::design::Study;
use crate::study::store::{Participant, Store};
use std::collections::HashMap;
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::oneshot;

/// The most jobs one transaction takes (the rest wait for the next).
const MAX_BATCH: usize = 512;

/// What has been committed, as the handlers read it.
pub(super) struct Live {
    /// Every participant with its answers, by id.
    pub(super) participants: HashMap<String, Participant>,
    /// Completed participants per query.
    pub(super) completed: Vec<u64>,
    /// Participants in progress: their query and when they were last seen (in memory only;
    /// never stored).
    pub(super) open: HashMap<String, (usize, Instant)>,
}

impl Live {
    /// The participants loaded at start; those in progress count as just seen.
    pub(super) fn new(participants: HashMap<String, Participant>, queries: usize) -> Live {
        let now = Instant::now();
        let mut completed = vec![0u64; queries];
        let mut open = HashMap::new();
        for (id, p) in &participants {
            if p.completed {
                if let Some(c) = completed.get_mut(p.query) {
                    *c += 1;
                }
            } else if p.query < queries {
                open.insert(id.clone(), (p.query, now));
            }
        }
        Live {
            participants,
            completed,
            open,
        }
    }

    /// Participant `id` (a copy), marked as seen now when in progress.
    pub(super) fn seen(&mut self, id: &str) -> Option<Participant> {
        let p = self.participants.get(id)?.clone();
        if let Some(seen) = self.open.get_mut(id) {
            seen.1 = Instant::now();
        } else if !p.completed {
            self.open.insert(id.to_string(), (p.query, Instant::now()));
        }
        Some(p)
    }
}

/// The live state, shared by the handlers and the writer.
pub(super) type Shared = Arc<Mutex<Live>>;

/// Lock `live`, whatever a panicking holder left (its updates are whole or not made).
pub(super) fn lock(live: &Mutex<Live>) -> std::sync::MutexGuard<'_, Live> {
    live.lock().unwrap_or_else(|e| e.into_inner())
}

/// Where a participant's answers to a page lead, or why they are not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outcome {
    /// Stored; the next page to answer (1-based).
    Next(usize),
    /// Stored, and the participant finished; or finished before (nothing changed).
    Thanks,
    /// No such participant.
    NoParticipant,
    /// A page beyond the first unanswered one.
    NotYet,
}

/// A write for the writer; `None` as the reply when the database failed (nothing of the
/// job is stored).
pub(super) enum Job {
    /// A new participant (the query is assigned in the writer, against every participant
    /// committed or in this batch).
    Start {
        id: String,
        reply: oneshot::Sender<Option<()>>,
    },
    /// Page `n` (1-based) of participant `id`: (category name, rating) for every category.
    Save {
        id: String,
        n: usize,
        ratings: Vec<(String, u8)>,
        reply: oneshot::Sender<Option<Outcome>>,
    },
}

/// The 0-based position of the participant's first unanswered page (the number of pages
/// when all are answered).
pub(super) fn next_page(study: &Study, p: &Participant) -> usize {
    let order = &study.queries[p.query.min(study.queries.len() - 1)];
    order
        .iter()
        .position(|image| !answered(study, p, image))
        .unwrap_or(order.len())
}

fn answered(study: &Study, p: &Participant, image: &str) -> bool {
    p.answers
        .get(image)
        .is_some_and(|a| study.categories.iter().all(|c| a.contains_key(&c.name)))
}

/// What storing page `n` (1-based) of `p` does: the image, whether it completes the
/// participant, and where it leads; or why it is refused.
pub(super) fn decide<'s>(
    study: &'s Study,
    p: Option<&Participant>,
    n: usize,
) -> Result<(&'s str, bool, Outcome), Outcome> {
    let p = p.ok_or(Outcome::NoParticipant)?;
    if p.completed {
        return Err(Outcome::Thanks);
    }
    if n > next_page(study, p) + 1 {
        return Err(Outcome::NotYet);
    }
    let order = &study.queries[p.query];
    let image = order[n - 1].as_str();
    // The first other page still unanswered; none left completes the participant.
    match order
        .iter()
        .position(|i| i != image && !answered(study, p, i))
    {
        Some(next) => Ok((image, false, Outcome::Next(next + 1))),
        None => Ok((image, true, Outcome::Thanks)),
    }
}

/// How often the checkpointer copies the log into the database.
const CHECKPOINT_EVERY: Duration = Duration::from_millis(100);
/// The log's size (pages of 4 KiB) at which the writer checkpoints itself (when the
/// checkpointer falls behind).
const CHECKPOINT_BACKSTOP: u32 = 16_384;

/// Start the writer thread on `store`, and the checkpointer on `checkpointer` (another
/// connection to the same database) that keeps the write-ahead log's checkpoints off the
/// writer's commits; both end when every sender is dropped.
pub(super) fn spawn(
    store: Store,
    checkpointer: Store,
    study: Study,
    live: Shared,
    abandon_after: Duration,
) -> std::io::Result<mpsc::Sender<Job>> {
    let (tx, rx) = mpsc::channel();
    let (alive, gone) = mpsc::channel::<()>();
    // A checkpoint that fails is tried again; the writer's own checkpoints (at the
    // backstop, or every 1,000 pages if even setting that failed) still bound the log.
    let _ = store.checkpoint_at(CHECKPOINT_BACKSTOP);
    std::thread::Builder::new()
        .name("elum-study-checkpoint".into())
        .spawn(move || {
            while let Err(mpsc::RecvTimeoutError::Timeout) = gone.recv_timeout(CHECKPOINT_EVERY) {
                let _ = checkpointer.checkpoint();
            }
        })?;
    std::thread::Builder::new()
        .name("elum-study-writer".into())
        .spawn(move || {
            let _alive = alive;
            let mut w = Writer {
                store,
                study,
                live,
                abandon_after,
            };
            while let Ok(first) = rx.recv() {
                let mut jobs = vec![first];
                while jobs.len() < MAX_BATCH {
                    match rx.try_recv() {
                        Ok(job) => jobs.push(job),
                        Err(_) => break,
                    }
                }
                w.commit(jobs);
            }
        })?;
    Ok(tx)
}

struct Writer {
    store: Store,
    study: Study,
    live: Shared,
    abandon_after: Duration,
}

/// A job's answer, sent once its batch is committed.
enum Reply {
    Start(oneshot::Sender<Option<()>>, Option<()>),
    Save(oneshot::Sender<Option<Outcome>>, Option<Outcome>),
}

impl Reply {
    fn send(self, committed: bool) {
        // A request that gave up (its connection closed) has no receiver: nothing to tell.
        match self {
            Reply::Start(tx, r) => {
                let _ = tx.send(r.filter(|_| committed));
            }
            Reply::Save(tx, r) => {
                let _ = tx.send(r.filter(|_| committed));
            }
        }
    }
}

impl Writer {
    /// Run `jobs` in one transaction, commit, then apply them to the live state and answer
    /// them (all `None` when the transaction fails).
    fn commit(&mut self, jobs: Vec<Job>) {
        let study = &self.study;
        let now = Instant::now();
        // Participants this batch changed, as they will be once it is committed.
        let mut touched: HashMap<String, Participant> = HashMap::new();
        let mut started: Vec<(String, usize)> = Vec::new();
        let mut finished: Vec<usize> = Vec::new();
        let mut replies = Vec::with_capacity(jobs.len());
        let mut batch = match self.store.batch() {
            Ok(b) => b,
            Err(_) => {
                for job in jobs {
                    match job {
                        Job::Start { reply, .. } => Reply::Start(reply, None),
                        Job::Save { reply, .. } => Reply::Save(reply, None),
                    }
                    .send(false);
                }
                return;
            }
        };
        for job in jobs {
            match job {
                Job::Start { id, reply } => {
                    let q = {
                        let live = lock(&self.live);
                        let mut completed = live.completed.clone();
                        for &q in &finished {
                            if let Some(c) = completed.get_mut(q) {
                                *c += 1;
                            }
                        }
                        let in_progress = live
                            .open
                            .iter()
                            .filter(|(id, _)| !touched.get(*id).is_some_and(|p| p.completed))
                            .map(|(_, seen)| *seen)
                            .chain(started.iter().map(|(_, q)| (*q, now)));
                        assign(&completed, in_progress, now, self.abandon_after)
                    };
                    let stored = batch.add_participant(&id, q).ok();
                    if stored.is_some() {
                        touched.insert(
                            id.clone(),
                            Participant {
                                query: q,
                                completed: false,
                                answers: HashMap::new(),
                            },
                        );
                        started.push((id, q));
                    }
                    replies.push(Reply::Start(reply, stored));
                }
                Job::Save {
                    id,
                    n,
                    ratings,
                    reply,
                } => {
                    let p = match touched.get(&id) {
                        Some(p) => Some(p.clone()),
                        None => lock(&self.live).participants.get(&id).cloned(),
                    };
                    let (image, complete, outcome) = match decide(study, p.as_ref(), n) {
                        Ok(d) => d,
                        Err(refused) => {
                            replies.push(Reply::Save(reply, Some(refused)));
                            continue;
                        }
                    };
                    let rows: Vec<(&str, u8)> =
                        ratings.iter().map(|(c, r)| (c.as_str(), *r)).collect();
                    let stored = batch.save_page(&id, image, &rows, complete).ok();
                    if stored.is_some() {
                        if let Some(mut p) = p {
                            p.answers
                                .insert(image.to_string(), ratings.into_iter().collect());
                            p.completed = complete;
                            if complete {
                                finished.push(p.query);
                            }
                            touched.insert(id, p);
                        }
                    }
                    replies.push(Reply::Save(reply, stored.map(|_| outcome)));
                }
            }
        }
        let committed = batch.commit().is_ok();
        if committed {
            let mut live = lock(&self.live);
            for q in finished {
                if let Some(c) = live.completed.get_mut(q) {
                    *c += 1;
                }
            }
            for (id, q) in started {
                live.open.insert(id, (q, now));
            }
            for (id, p) in touched {
                if p.completed {
                    live.open.remove(&id);
                } else if let Some(seen) = live.open.get_mut(&id) {
                    seen.1 = now;
                }
                live.participants.insert(id, p);
            }
        }
        for r in replies {
            r.send(committed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study() -> Study {
        crate::study::store::tests::study_with(&[["a.png", "b.png"], ["b.png", "a.png"]])
    }

    fn ratings(study: &Study, r: u8) -> Vec<(String, u8)> {
        study
            .categories
            .iter()
            .map(|c| (c.name.clone(), r))
            .collect()
    }

    #[tokio::test(flavor = "current_thread")]
    async fn grouped_jobs_are_committed_before_they_are_answered() {
        let dir = tempfile_dir("writer");
        let path = dir.join(crate::study::store::FILE_NAME);
        let study = study();
        let store = Store::open(&path, &study).unwrap();
        let live: Shared = Arc::new(Mutex::new(Live::new(HashMap::new(), 2)));
        let checkpointer = Store::checkpointer(&path).unwrap();
        let tx = spawn(
            store,
            checkpointer,
            study.clone(),
            live.clone(),
            Duration::from_secs(60),
        )
        .unwrap();
        // Two participants in one go: the second lands on the other query.
        let mut starts = Vec::new();
        for id in ["p1", "p2"] {
            let (reply, rx) = oneshot::channel();
            tx.send(Job::Start {
                id: id.into(),
                reply,
            })
            .unwrap();
            starts.push(rx);
        }
        for rx in starts {
            assert_eq!(rx.await.unwrap(), Some(()));
        }
        let q1 = lock(&live).participants["p1"].query;
        assert_ne!(q1, lock(&live).participants["p2"].query);
        // Both pages of p1 queued together, then one too far for p2 and an unknown id.
        let mut saves = Vec::new();
        for (id, n) in [("p1", 1), ("p1", 2), ("p2", 2), ("nobody", 1)] {
            let (reply, rx) = oneshot::channel();
            tx.send(Job::Save {
                id: id.into(),
                n,
                ratings: ratings(&study, 3),
                reply,
            })
            .unwrap();
            saves.push(rx);
        }
        let mut got = Vec::new();
        for rx in saves {
            got.push(rx.await.unwrap());
        }
        assert_eq!(
            got,
            vec![
                Some(Outcome::Next(2)),
                Some(Outcome::Thanks),
                Some(Outcome::NotYet),
                Some(Outcome::NoParticipant)
            ]
        );
        {
            let live = lock(&live);
            assert!(live.participants["p1"].completed);
            assert_eq!(live.completed[q1], 1);
            assert!(!live.open.contains_key("p1"));
            assert!(live.open.contains_key("p2"));
        }
        // What was answered is what the database holds.
        let stored = Store::reader(&path).unwrap().participants().unwrap();
        assert_eq!(stored, lock(&live).participants);
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn tempfile_dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("elum-writer-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
