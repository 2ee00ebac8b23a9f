//! The answers of a study: SQLite (through rusqlite) in `DIR/answers.sqlite`.
//!
//! # What is stored
//!
//! - `participants(id, query, completed)`: the random participant id, the query it
//!   answers (0-based), and whether it finished. The tables are `WITHOUT ROWID` and keyed
//!   by the random id, so not even SQLite's row numbers keep the order of arrival.
//! - `answers(participant, image, category, rating)`: one row per rating, keyed by
//!   (participant, image, category); rating 1 to 5 (checked by the table too).
//! - `meta(key, value)`: the schema version and the study's [`Study::fingerprint`], so
//!   that answers are never read against a changed design.
//!
//! No IP address, user agent, referrer or time of any kind is stored.
//!
//! # Durability
//!
//! The database is in WAL mode with `synchronous = FULL`: every transaction's commit
//! appends to the write-ahead log and fsyncs it before returning, so a page's answers are
//! on the disk before the next page is sent. `synchronous = NORMAL`, the usual choice in
//! WAL mode, would also survive a `kill -9` of the server (a committed transaction is in
//! the operating system's page cache, which outlives the process) but not a power cut or
//! an operating-system crash, which could lose the last commits; participants' answers are
//! worth an fsync before a page is acknowledged. Every write is one `BEGIN IMMEDIATE`
//! transaction, so a page's ratings are stored all or not at all.
//!
//! The study server commits in groups ([`Store::batch`]): the pages that arrived while the
//! previous commit was being synced go into one transaction, each page in a savepoint of
//! its own (stored all or not at all, a failed one leaving the others), and one fsync
//! stores them all; none is acknowledged before that commit has returned, so the promise
//! of `synchronous = FULL` is kept at a fraction of the syncs.

use super::design::Study;
use super::StudyError;
use rusqlite::{
    params, Connection, OpenFlags, OptionalExtension, Transaction, TransactionBehavior,
};
use std::collections::HashMap;
use std::path::Path;
use std::time::Duration;

/// The database's file name in a study's directory.
pub const FILE_NAME: &str = "answers.sqlite";

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY,
    query INTEGER NOT NULL CHECK (query >= 0),
    completed INTEGER NOT NULL DEFAULT 0 CHECK (completed IN (0, 1))
) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS answers (
    participant TEXT NOT NULL REFERENCES participants(id),
    image TEXT NOT NULL,
    category TEXT NOT NULL,
    rating INTEGER NOT NULL CHECK (rating BETWEEN 1 AND 5),
    PRIMARY KEY (participant, image, category)
) WITHOUT ROWID;
";

fn db(e: rusqlite::Error) -> StudyError {
    StudyError::Database(e.to_string())
}

/// One participant as the server needs it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Participant {
    /// The query the participant answers (an index into
    /// [`Study::queries`](super::design::Study::queries)).
    pub query: usize,
    /// Whether every page of the query has been answered.
    pub completed: bool,
    /// image → category → rating.
    pub answers: HashMap<String, HashMap<String, u8>>,
}

/// One participant as the export needs it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// The participant's random id (the cookie's value).
    pub id: String,
    /// The query answered (an index into
    /// [`Study::queries`](super::design::Study::queries)).
    pub query: usize,
    /// Whether every page of the query has been answered.
    pub completed: bool,
    /// (image, category, rating).
    pub answers: Vec<(String, String, u8)>,
}

/// Completed participants per query, and the (id, query) of those in progress.
pub type Counts = (Vec<u64>, Vec<(String, usize)>);

/// What [`Store::save_page`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Saved {
    /// Stored (or stored again, unchanged: a resubmission).
    Stored,
    /// The participant had already finished: nothing was changed.
    AlreadyCompleted,
    /// No such participant.
    Unknown,
}

/// Writes grouped into one transaction ([`Store::batch`]). Each write is in a savepoint of
/// its own: one that fails is undone alone and the others stay. Unlike
/// [`Store::save_page`] the batch does not check the participant's state: its caller (the
/// server's single writer, which knows every participant) has.
pub struct Batch<'a> {
    tx: Transaction<'a>,
}

impl Batch<'_> {
    /// Record a new participant answering `query`.
    pub fn add_participant(&mut self, id: &str, query: usize) -> Result<(), StudyError> {
        // One statement: SQLite undoes a statement that fails, alone.
        self.tx
            .prepare_cached("INSERT INTO participants (id, query) VALUES (?1, ?2)")
            .and_then(|mut insert| insert.execute(params![id, query as i64]))
            .map_err(db)?;
        Ok(())
    }

    /// Store one page's ratings of `image` (replacing earlier ones of the same page), and
    /// with `complete` mark the participant finished: all of it or, on an error, none.
    pub fn save_page(
        &mut self,
        id: &str,
        image: &str,
        ratings: &[(&str, u8)],
        complete: bool,
    ) -> Result<(), StudyError> {
        if !complete {
            // One statement: SQLite undoes a statement that fails, alone.
            return insert_ratings(&self.tx, id, image, ratings);
        }
        let sp = self.tx.savepoint().map_err(db)?;
        write_page(&sp, id, image, ratings, complete)?;
        sp.commit().map_err(db)
    }

    /// Commit every write of the batch: on the disk (fsynced) when this returns.
    pub fn commit(self) -> Result<(), StudyError> {
        self.tx.commit().map_err(db)
    }
}

/// The ratings of one page in one statement (replacing earlier ones of the same page).
fn insert_ratings(
    conn: &Connection,
    id: &str,
    image: &str,
    ratings: &[(&str, u8)],
) -> Result<(), StudyError> {
    if ratings.is_empty() {
        return Ok(());
    }
    let mut sql =
        String::from("INSERT INTO answers (participant, image, category, rating) VALUES ");
    for k in 0..ratings.len() {
        if k > 0 {
            sql.push(',');
        }
        sql.push_str("(?1, ?2, ?, ?)");
    }
    sql.push_str(
        " ON CONFLICT (participant, image, category) DO UPDATE SET rating = excluded.rating",
    );
    let mut values: Vec<&dyn rusqlite::ToSql> = vec![&id, &image];
    for (category, rating) in ratings {
        values.push(category);
        values.push(rating);
    }
    // Cached by its text (one per number of categories): the server's writer runs it for
    // every page, so it is parsed once, not once a page.
    conn.prepare_cached(&sql)
        .and_then(|mut insert| insert.execute(values.as_slice()))
        .map_err(db)?;
    Ok(())
}

/// The rows of one page (and the completion), in the transaction or savepoint `conn`.
fn write_page(
    conn: &Connection,
    id: &str,
    image: &str,
    ratings: &[(&str, u8)],
    complete: bool,
) -> Result<(), StudyError> {
    insert_ratings(conn, id, image, ratings)?;
    if complete {
        conn.prepare_cached("UPDATE participants SET completed = 1 WHERE id = ?1")
            .and_then(|mut update| update.execute(params![id]))
            .map_err(db)?;
    }
    Ok(())
}

/// The open answers database.
pub struct Store {
    conn: Connection,
}

impl Store {
    /// Open (creating if needed) the database at `path` for `study`. Refuses a study whose
    /// fingerprint differs from the one the stored answers were given under.
    pub fn open(path: &Path, study: &Study) -> Result<Store, StudyError> {
        let conn = Connection::open(path).map_err(db)?;
        Store::setup(conn, study)
    }

    /// Open an existing database (the export): a missing one is an error, not created.
    pub fn open_existing(path: &Path, study: &Study) -> Result<Store, StudyError> {
        if !path.is_file() {
            return Err(StudyError::NoAnswers);
        }
        let conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(db)?;
        Store::setup(conn, study)
    }

    /// How many participants the database at `path` holds (0 when there is none).
    pub fn participants_in(path: &Path) -> Result<u64, StudyError> {
        if !path.exists() {
            return Ok(0);
        }
        let conn =
            Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_WRITE).map_err(db)?;
        conn.busy_timeout(Duration::from_secs(5)).map_err(db)?;
        let exists: Option<String> = conn
            .query_row(
                "SELECT name FROM sqlite_master WHERE type = 'table' AND name = 'participants'",
                [],
                |r| r.get(0),
            )
            .optional()
            .map_err(db)?;
        if exists.is_none() {
            return Ok(0);
        }
        conn.query_row("SELECT COUNT(*) FROM participants", [], |r| {
            r.get::<_, i64>(0)
        })
        .map(|n| n as u64)
        .map_err(db)
    }

    /// A second connection to the database at `path` for reading only ([`Store::records`]
    /// while a server writes: in WAL mode a reader never waits for the writer). The
    /// database must exist and be set up already ([`Store::open`]).
    pub fn reader(path: &Path) -> Result<Store, StudyError> {
        Store::connect(path, true)
    }

    /// Another connection to the database at `path` for the checkpoints
    /// ([`Store::checkpoint`]); like [`Store::reader`], but a checkpoint writes to the
    /// database file (and fsyncs it).
    pub fn checkpointer(path: &Path) -> Result<Store, StudyError> {
        Store::connect(path, false)
    }

    fn connect(path: &Path, query_only: bool) -> Result<Store, StudyError> {
        let conn =
            Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_WRITE).map_err(db)?;
        conn.busy_timeout(Duration::from_secs(10)).map_err(db)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(db)?;
        if query_only {
            conn.pragma_update(None, "query_only", "ON").map_err(db)?;
        }
        Ok(Store { conn })
    }

    /// Hand the write-ahead log's checkpoints to another connection ([`Store::checkpoint`]
    /// on it): this one checkpoints on its own only when the log has grown to `pages`
    /// pages (a backstop), so its commits seldom wait for one.
    pub fn checkpoint_at(&self, pages: u32) -> Result<(), StudyError> {
        self.conn
            .pragma_update(None, "wal_autocheckpoint", pages)
            .map_err(db)
    }

    /// Copy what the write-ahead log holds into the database (a passive checkpoint: it
    /// never blocks the writer, and leaves what it cannot copy yet for the next one). The
    /// log starts again from its beginning once it has all been copied.
    pub fn checkpoint(&self) -> Result<(), StudyError> {
        self.conn
            .query_row("PRAGMA wal_checkpoint(PASSIVE)", [], |_| Ok(()))
            .map_err(db)
    }

    /// Every participant with its answers, by id (what the server keeps in memory).
    pub fn participants(&self) -> Result<HashMap<String, Participant>, StudyError> {
        let mut out = HashMap::new();
        for r in self.records(true)? {
            let mut answers: HashMap<String, HashMap<String, u8>> = HashMap::new();
            for (image, category, rating) in r.answers {
                answers.entry(image).or_default().insert(category, rating);
            }
            out.insert(
                r.id,
                Participant {
                    query: r.query,
                    completed: r.completed,
                    answers,
                },
            );
        }
        Ok(out)
    }

    /// Begin a group of writes: one transaction, committed (and fsynced) by
    /// [`Batch::commit`]; dropped without it, nothing of it is stored.
    pub fn batch(&mut self) -> Result<Batch<'_>, StudyError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(db)?;
        Ok(Batch { tx })
    }

    fn setup(conn: Connection, study: &Study) -> Result<Store, StudyError> {
        conn.busy_timeout(Duration::from_secs(10)).map_err(db)?;
        let mode: String = conn
            .query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))
            .map_err(db)?;
        if !mode.eq_ignore_ascii_case("wal") {
            return Err(StudyError::Database(format!(
                "cannot switch to WAL mode (the file system gave '{mode}')"
            )));
        }
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(db)?;
        conn.pragma_update(None, "foreign_keys", "ON").map_err(db)?;
        // Up to 64 MiB of pages in memory (used only as the database grows), so that a
        // commit seldom reads pages back from the file.
        conn.pragma_update(None, "cache_size", -65_536)
            .map_err(db)?;
        conn.execute_batch(SCHEMA).map_err(db)?;
        let mut store = Store { conn };
        store.check_design(study)?;
        Ok(store)
    }

    fn check_design(&mut self, study: &Study) -> Result<(), StudyError> {
        let fingerprint = study.fingerprint();
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(db)?;
        let stored: Option<String> = tx
            .query_row("SELECT value FROM meta WHERE key = 'design'", [], |r| {
                r.get(0)
            })
            .optional()
            .map_err(db)?;
        if stored.as_deref() != Some(fingerprint.as_str()) {
            let n = tx
                .query_row("SELECT COUNT(*) FROM participants", [], |r| {
                    r.get::<_, i64>(0)
                })
                .map_err(db)? as u64;
            if stored.is_some() && n > 0 {
                return Err(StudyError::Changed { participants: n });
            }
            tx.execute(
                "INSERT INTO meta (key, value) VALUES ('design', ?1), ('schema', '1')
                 ON CONFLICT (key) DO UPDATE SET value = excluded.value",
                params![fingerprint],
            )
            .map_err(db)?;
        }
        tx.commit().map_err(db)
    }

    /// Record a new participant answering `query`.
    pub fn add_participant(&mut self, id: &str, query: usize) -> Result<(), StudyError> {
        self.conn
            .execute(
                "INSERT INTO participants (id, query) VALUES (?1, ?2)",
                params![id, query as i64],
            )
            .map_err(db)?;
        Ok(())
    }

    /// A participant and its answers so far.
    pub fn participant(&self, id: &str) -> Result<Option<Participant>, StudyError> {
        let row: Option<(i64, bool)> = self
            .conn
            .query_row(
                "SELECT query, completed FROM participants WHERE id = ?1",
                params![id],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(db)?;
        let Some((query, completed)) = row else {
            return Ok(None);
        };
        let mut answers: HashMap<String, HashMap<String, u8>> = HashMap::new();
        let mut stmt = self
            .conn
            .prepare("SELECT image, category, rating FROM answers WHERE participant = ?1")
            .map_err(db)?;
        let rows = stmt
            .query_map(params![id], |r| {
                Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get(2)?))
            })
            .map_err(db)?;
        for row in rows {
            let (image, category, rating) = row.map_err(db)?;
            answers.entry(image).or_default().insert(category, rating);
        }
        Ok(Some(Participant {
            query: query as usize,
            completed,
            answers,
        }))
    }

    /// Store one page's ratings of `image` (replacing earlier ones of the same page), and
    /// with `complete` mark the participant finished, in one transaction: committed (and
    /// fsynced) when this returns.
    pub fn save_page(
        &mut self,
        id: &str,
        image: &str,
        ratings: &[(&str, u8)],
        complete: bool,
    ) -> Result<Saved, StudyError> {
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(db)?;
        let completed: Option<bool> = tx
            .query_row(
                "SELECT completed FROM participants WHERE id = ?1",
                params![id],
                |r| r.get(0),
            )
            .optional()
            .map_err(db)?;
        match completed {
            None => return Ok(Saved::Unknown),
            Some(true) => return Ok(Saved::AlreadyCompleted),
            Some(false) => {}
        }
        write_page(&tx, id, image, ratings, complete)?;
        tx.commit().map_err(db)?;
        Ok(Saved::Stored)
    }

    /// Completed participants per query (`queries` entries), and the (id, query) of every
    /// participant not finished yet.
    pub fn counts(&self, queries: usize) -> Result<Counts, StudyError> {
        let mut completed = vec![0u64; queries];
        let mut open = Vec::new();
        let mut stmt = self
            .conn
            .prepare("SELECT id, query, completed FROM participants")
            .map_err(db)?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, i64>(1)?,
                    r.get::<_, bool>(2)?,
                ))
            })
            .map_err(db)?;
        for row in rows {
            let (id, q, done) = row.map_err(db)?;
            let q = q as usize;
            match (done, completed.get_mut(q)) {
                (true, Some(c)) => *c += 1,
                (false, _) if q < queries => open.push((id, q)),
                _ => {}
            }
        }
        Ok((completed, open))
    }

    /// Every participant (only the finished ones unless `include_partial`) with its
    /// answers, ordered by id (random, so the order says nothing about arrival).
    pub fn records(&self, include_partial: bool) -> Result<Vec<Record>, StudyError> {
        let mut stmt = self
            .conn
            .prepare(
                "SELECT p.id, p.query, p.completed, a.image, a.category, a.rating
                 FROM participants p LEFT JOIN answers a ON a.participant = p.id
                 WHERE p.completed = 1 OR ?1
                 ORDER BY p.id",
            )
            .map_err(db)?;
        let rows = stmt
            .query_map(params![include_partial], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, i64>(1)?,
                    r.get::<_, bool>(2)?,
                    r.get::<_, Option<String>>(3)?,
                    r.get::<_, Option<String>>(4)?,
                    r.get::<_, Option<u8>>(5)?,
                ))
            })
            .map_err(db)?;
        let mut out: Vec<Record> = Vec::new();
        for row in rows {
            let (id, query, completed, image, category, rating) = row.map_err(db)?;
            if out.last().is_none_or(|r| r.id != id) {
                out.push(Record {
                    id,
                    query: query as usize,
                    completed,
                    answers: Vec::new(),
                });
            }
            if let (Some(i), Some(c), Some(v), Some(rec)) =
                (image, category, rating, out.last_mut())
            {
                rec.answers.push((i, c, v));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::study::design::{self, ImageSet, FORMAT};

    /// A one-set study with the paper's categories and scale, and these queries (image
    /// orders); the writer's tests share it.
    pub(crate) fn study_with(queries: &[[&str; 2]]) -> Study {
        Study {
            format: FORMAT.into(),
            title: String::new(),
            seed: 1,
            consent: design::default_consent(),
            question: design::DEFAULT_QUESTION.into(),
            sets: vec![ImageSet {
                name: "s".into(),
                input: "a.png".into(),
                result: "b.png".into(),
            }],
            fillers: vec![],
            categories: design::paper_categories(),
            likert: design::PAPER_LIKERT.iter().map(|s| s.to_string()).collect(),
            queries: queries
                .iter()
                .map(|q| q.iter().map(|s| s.to_string()).collect())
                .collect(),
            sources: Default::default(),
        }
    }

    fn study() -> Study {
        study_with(&[["a.png", "b.png"]])
    }

    fn temp(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("elum-store-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d.join(FILE_NAME)
    }

    #[test]
    fn pages_are_stored_replaced_and_frozen_once_completed() {
        let path = temp("pages");
        let mut s = Store::open(&path, &study()).unwrap();
        s.add_participant("p1", 0).unwrap();
        assert_eq!(
            s.save_page("p1", "a.png", &[("Sad", 2), ("Calm", 4)], false)
                .unwrap(),
            Saved::Stored
        );
        // A resubmission with a change replaces, it does not add.
        s.save_page("p1", "a.png", &[("Sad", 3), ("Calm", 4)], false)
            .unwrap();
        s.save_page("p1", "b.png", &[("Sad", 5)], true).unwrap();
        let p = s.participant("p1").unwrap().unwrap();
        assert!(p.completed);
        assert_eq!(p.answers["a.png"]["Sad"], 3);
        assert_eq!(
            s.save_page("p1", "a.png", &[("Sad", 1)], false).unwrap(),
            Saved::AlreadyCompleted
        );
        assert_eq!(
            s.participant("p1").unwrap().unwrap().answers["a.png"]["Sad"],
            3
        );
        assert_eq!(
            s.save_page("nobody", "a.png", &[("Sad", 1)], false)
                .unwrap(),
            Saved::Unknown
        );
        // The table itself refuses an out-of-range rating.
        s.add_participant("p2", 0).unwrap();
        assert!(s.save_page("p2", "a.png", &[("Sad", 9)], false).is_err());
        let (completed, open) = s.counts(1).unwrap();
        assert_eq!(completed, vec![1]);
        assert_eq!(open, vec![("p2".to_string(), 0)]);
        let r = s.records(false).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].answers.len(), 3);
        assert_eq!(s.records(true).unwrap().len(), 2);
        assert_eq!(Store::participants_in(&path).unwrap(), 2);
    }

    #[test]
    fn a_batch_commits_together_and_a_failed_write_leaves_the_others() {
        let path = temp("batch");
        let mut s = Store::open(&path, &study()).unwrap();
        let mut b = s.batch().unwrap();
        b.add_participant("p1", 0).unwrap();
        b.add_participant("p2", 0).unwrap();
        b.save_page("p1", "a.png", &[("Sad", 2), ("Calm", 4)], false)
            .unwrap();
        // Out of range: refused by the table, and only this page is undone.
        assert!(b
            .save_page("p2", "a.png", &[("Sad", 1), ("Calm", 9)], false)
            .is_err());
        // The same id twice: refused alone too.
        assert!(b.add_participant("p1", 0).is_err());
        b.save_page("p2", "b.png", &[("Sad", 5)], true).unwrap();
        b.commit().unwrap();
        let p1 = s.participant("p1").unwrap().unwrap();
        assert_eq!(p1.answers["a.png"]["Calm"], 4);
        let p2 = s.participant("p2").unwrap().unwrap();
        assert!(p2.completed);
        assert!(!p2.answers.contains_key("a.png"));
        assert_eq!(p2.answers["b.png"]["Sad"], 5);
        // What the server loads at start is what was committed.
        let all = s.participants().unwrap();
        assert_eq!(all.len(), 2);
        assert_eq!(all["p1"], p1);
        // A batch dropped without its commit stores nothing.
        let mut b = s.batch().unwrap();
        b.add_participant("p3", 0).unwrap();
        drop(b);
        assert!(s.participant("p3").unwrap().is_none());
        // A reader sees the committed rows while the writer's connection is open.
        let r = Store::reader(&path).unwrap();
        assert_eq!(r.records(true).unwrap().len(), 2);
    }

    #[test]
    fn a_changed_design_is_refused_once_answers_exist() {
        let path = temp("design");
        let mut s = Store::open(&path, &study()).unwrap();
        let mut changed = study();
        changed.queries[0].reverse();
        drop(s);
        // No participants yet: the new design is taken.
        s = Store::open(&path, &changed).unwrap();
        s.add_participant("p", 0).unwrap();
        drop(s);
        match Store::open(&path, &study()) {
            Err(StudyError::Changed { participants: 1 }) => {}
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("a changed design was accepted"),
        }
        let mut reworded = changed.clone();
        reworded.question = "Another wording".into();
        assert!(Store::open(&path, &reworded).is_ok());
    }
}
