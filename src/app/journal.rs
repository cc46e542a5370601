//! The crash-safe state journal: an append-only file of JSON lines in the
//! `state_dir` directory (`journal.jsonl`), one [`Record`] a line.
//!
//! # Why a journal, not an embedded database
//!
//! The node's durable state is small and changes by appending facts: a request
//! arrived, a task was answered (with its coalition), an event released
//! members, a repair revised a coalition. An append-only journal stores
//! exactly these facts in the order they happened, replays them through the
//! same code that made them (see [`super::App::restore`]),
//! costs no new dependency (`serde_json` is already used), and can be read
//! with `less` or `jq` when something went wrong in the field. A torn last line
//! (a crash in the middle of a write) is detected and dropped; nothing else can
//! be half-written, because records are only ever appended. An embedded
//! database (redb, sled) would bring transactions we do not need and a file
//! format nobody can audit by eye.
//!
//! # Durability
//!
//! Records are appended by a writer thread ([`spawn_writer`]): it takes every
//! batch waiting, writes them with one `write`, calls `File::sync_data`
//! (fsync), and then reports the highest sequence number that is durable. The
//! event loop holds back every output produced with a record until that
//! report, so an assignment, and the transitions that go with it, are never
//! published before their record is on disk (group commit: a burst of
//! requests costs one fsync per batch, not one per request).
//!
//! # Format
//!
//! ```text
//! {"type":"request","seq":1,"request":{"task_id":"t1","target":[0.0,5.0,"NaN"],...}}
//! {"type":"answer","seq":2,"stored":true,"members":["r3","r7"],"task":{...},"answer":{"task_id":"t1","status":"ASSIGNED",...}}
//! {"type":"event","seq":3,"event":{"task_id":"t1","kind":"FAILED","robot_ids":["r3"]}}
//! {"type":"revision","seq":4,"removed":["r3"],"added":["r9"],"members":["r7","r9"],"answer":{...}}
//! {"type":"published","seq":5,"upto":4}
//! ```
//!
//! Requests, events and answers are the application layer's own types in
//! JSON, exact for every value they can carry (NaN and the infinities, which
//! JSON lacks, as strings). `task` is the domain task the solve used (its
//! defaults already filled in from the parameters), so a repair after a
//! restart uses the same rules. `published` records say up to which sequence
//! number every answer has been handed to the middleware: after a crash,
//! answers after that mark are published again (they may or may not have gone
//! out; a duplicate is the same answer).
use std::fs::{File, OpenOptions};
use std::io::{Seek, SeekFrom, Write as _};
use std::path::{Path, PathBuf};

use log::{error, warn};
use serde::{Deserialize, Serialize};

use crate::core::model::Task;

use super::interface::{Answer, Event, Request};

/// The journal's file name inside `state_dir`.
pub const FILE_NAME: &str = "journal.jsonl";

/// What can go wrong with the journal.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// A file operation failed: `what` says which, on `path`.
    #[error("cannot {what} {}: {source}", path.display())]
    Io {
        /// The operation ("read the journal", "create the state directory", ...).
        what: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// A record could not be written as JSON.
    #[error("cannot encode a journal record: {0}")]
    Encode(#[from] serde_json::Error),
    /// The writer thread could not be started.
    #[error("cannot start the journal thread: {0}")]
    Thread(std::io::Error),
}

fn io(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> JournalError {
    let path = path.to_path_buf();
    move |source| JournalError::Io { what, path, source }
}

/// One fact of the node's durable state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Record {
    /// A request arrived (journaled on receipt, before it is queued).
    Request {
        /// Sequence number (increasing over the whole journal).
        seq: u64,
        /// The request.
        request: Request,
    },
    /// The oldest queued request with the answer's task id was answered.
    Answer {
        /// Sequence number.
        seq: u64,
        /// True when the answer is stored for the task id (idempotence).
        stored: bool,
        /// The members made `BUSY` in the task.
        members: Vec<String>,
        /// The task the solve used, when there was one.
        task: Option<Task>,
        /// The answer as published.
        answer: Answer,
    },
    /// A task event with a known kind arrived.
    Event {
        /// Sequence number.
        seq: u64,
        /// The event.
        event: Event,
    },
    /// A repair revised the coalition of an answered task.
    Revision {
        /// Sequence number.
        seq: u64,
        /// Members that left the task (lost or failed).
        removed: Vec<String>,
        /// Members added by the repair (made `BUSY`).
        added: Vec<String>,
        /// Every member after the repair.
        members: Vec<String>,
        /// The revised answer as published.
        answer: Answer,
    },
    /// Members of a committed task were taken by a request of higher priority
    /// (preemption): they leave `task_id` (the task's revision follows the
    /// answer of `by`).
    Preempted {
        /// Sequence number.
        seq: u64,
        /// The task that lost them.
        task_id: String,
        /// The members taken.
        robot_ids: Vec<String>,
        /// The task that took them.
        by: String,
    },
    /// This instance became active in `term` (at start, or by taking over
    /// from another): the journal's records after it are this term's.
    Term {
        /// Sequence number.
        seq: u64,
        /// The term.
        term: u32,
        /// The node name of the instance.
        node: String,
    },
    /// Every answer and revision up to `upto` has been handed to the middleware.
    Published {
        /// Sequence number.
        seq: u64,
        /// The highest sequence number published.
        upto: u64,
    },
}

impl Record {
    /// The record's sequence number.
    pub fn seq(&self) -> u64 {
        match self {
            Record::Request { seq, .. }
            | Record::Answer { seq, .. }
            | Record::Event { seq, .. }
            | Record::Revision { seq, .. }
            | Record::Preempted { seq, .. }
            | Record::Term { seq, .. }
            | Record::Published { seq, .. } => *seq,
        }
    }

    /// The record as one line of JSON (without the newline).
    pub fn to_line(&self) -> Result<String, JournalError> {
        Ok(serde_json::to_string(self)?)
    }
}

/// The last term a journal's records name (0: none).
pub fn last_term(records: &[Record]) -> u32 {
    records
        .iter()
        .filter_map(|r| match r {
            Record::Term { term, .. } => Some(*term),
            _ => None,
        })
        .max()
        .unwrap_or(0)
}

/// What a journal file holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Loaded {
    /// The valid records, in file order.
    pub records: Vec<Record>,
    /// What was skipped and why (a torn last line, a damaged line).
    pub warnings: Vec<String>,
    /// Length in bytes of the prefix that ends with the last complete line
    /// (the file is cut back to it before appending).
    pub valid_len: usize,
}

/// Parses a journal's bytes: every complete line that decodes is a record; a
/// last line without its newline (a crash mid-write) is ignored, and so is a
/// complete line that does not decode (each with a warning).
pub fn parse(bytes: &[u8]) -> Loaded {
    let mut out = Loaded::default();
    let mut start = 0;
    let mut line_no = 0;
    while start < bytes.len() {
        line_no += 1;
        let Some(len) = bytes[start..].iter().position(|&b| b == b'\n') else {
            out.warnings.push(format!(
                "line {line_no}: torn last record ignored ({} bytes without a newline: the node stopped in the middle of a write)",
                bytes.len() - start
            ));
            break;
        };
        let line = &bytes[start..start + len];
        start += len + 1;
        out.valid_len = start;
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match serde_json::from_slice::<Record>(line) {
            Ok(r) => out.records.push(r),
            Err(e) => out
                .warnings
                .push(format!("line {line_no}: damaged record skipped: {e}")),
        }
    }
    out
}

/// The journal file, open for appending.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
}

impl Journal {
    /// Opens (creating the directory and the file if needed) the journal in
    /// `dir`, returns it with what it held, and cuts a torn last line off so
    /// that the next record starts on a line of its own.
    pub fn open(dir: &Path) -> Result<(Journal, Loaded), JournalError> {
        std::fs::create_dir_all(dir).map_err(io("create the state directory", dir))?;
        let path = dir.join(FILE_NAME);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io("read the journal", &path)(e)),
        };
        let loaded = parse(&bytes);
        let mut file = OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(&path)
            .map_err(io("open the journal", &path))?;
        if loaded.valid_len < bytes.len() {
            file.set_len(loaded.valid_len as u64)
                .and_then(|_| file.sync_data())
                .map_err(io("cut the torn end of", &path))?;
        }
        file.seek(SeekFrom::End(0)).map_err(io("seek in", &path))?;
        // Make the file's directory entry durable too (new file).
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok((Journal { file, path }, loaded))
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Moves the file so far to `journal.jsonl.<suffix>` and starts an empty
    /// one in its place.
    pub fn restart(&mut self, suffix: &str) -> Result<(), JournalError> {
        let kept = self.path.with_extension(format!("jsonl.{suffix}"));
        std::fs::rename(&self.path, &kept).map_err(io("keep the journal as", &kept))?;
        self.file = OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(&self.path)
            .map_err(io("start a new journal", &self.path))?;
        if let Some(d) = self.path.parent().and_then(|d| File::open(d).ok()) {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// Appends `records` with one write, then fsyncs the data.
    pub fn append(&mut self, records: &[Record]) -> Result<(), JournalError> {
        if records.is_empty() {
            return Ok(());
        }
        let mut buf = String::new();
        for r in records {
            buf.push_str(&r.to_line()?);
            buf.push('\n');
        }
        self.file
            .write_all(buf.as_bytes())
            .and_then(|_| self.file.sync_data())
            .map_err(io("write the journal", &self.path))
    }
}

/// What the writer thread is asked to do.
#[derive(Debug)]
pub enum Write {
    /// Append these records.
    Append(Vec<Record>),
    /// Start a new journal: the file so far is kept beside it with this
    /// suffix (`journal.jsonl.<suffix>`), for the record. A standby that
    /// follows a new active instance rebuilds its journal from that one's.
    Restart(String),
}

/// The writer thread's ends: send record batches on `records`; `durable`
/// brings the highest sequence number on disk after each write; join `thread`
/// after dropping `records` to flush what is left.
pub struct Writer {
    /// Batches of records to append, and restarts.
    pub records: smol::channel::Sender<Write>,
    /// Highest durable sequence number after each write.
    pub durable: smol::channel::Receiver<u64>,
    /// The thread (ends when `records` is dropped and drained).
    pub thread: Option<std::thread::JoinHandle<()>>,
}

/// Starts the writer thread of `journal` (group commit: every batch waiting is
/// written with one write and one fsync). A failed write is logged and
/// reported as done anyway: the node keeps serving (its outputs are not held
/// forever), but says loudly that its state is no longer safe.
pub fn spawn_writer(mut journal: Journal) -> Result<Writer, JournalError> {
    let (tx, rx) = smol::channel::unbounded::<Write>();
    let (done_tx, done_rx) = smol::channel::unbounded::<u64>();
    let thread = std::thread::Builder::new()
        .name("journal".into())
        .spawn(move || {
            let mut failures = 0u64;
            let mut next = rx.recv_blocking().ok();
            while let Some(w) = next.take() {
                let mut batch = match w {
                    Write::Append(b) => b,
                    Write::Restart(suffix) => {
                        if let Err(e) = journal.restart(&suffix) {
                            error!("{e}: the node's state is NOT safe against a crash");
                        }
                        next = rx.recv_blocking().ok();
                        continue;
                    }
                };
                // Group commit: every batch waiting, up to a restart.
                while let Ok(more) = rx.try_recv() {
                    match more {
                        Write::Append(b) => batch.extend(b),
                        restart => {
                            next = Some(restart);
                            break;
                        }
                    }
                }
                if let Some(hi) = batch.iter().map(Record::seq).max() {
                    if let Err(e) = journal.append(&batch) {
                        if super::count_and_log_now(&mut failures, 100) {
                            error!("{e} ({failures} failed write(s)): the node's state is NOT safe against a crash");
                        }
                    }
                    // The event loop is gone only at shutdown.
                    let _ = done_tx.send_blocking(hi);
                }
                if next.is_none() {
                    next = rx.recv_blocking().ok();
                }
            }
        })
        .map_err(JournalError::Thread)?;
    Ok(Writer {
        records: tx,
        durable: done_rx,
        thread: Some(thread),
    })
}

/// Logs what [`parse`] skipped.
pub fn log_warnings(path: &Path, loaded: &Loaded) {
    for w in &loaded.warnings {
        warn!("journal {}: {w}", path.display());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::interface::Need;

    fn request(id: &str) -> Request {
        Request {
            task_id: id.into(),
            target: [f64::NAN, f64::INFINITY, -0.0],
            subtasks: vec![Need {
                name: "s".into(),
                sensing: vec![1.0, f64::NEG_INFINITY],
                actuating: vec![],
            }],
            min_battery: f32::NEG_INFINITY,
            ..Request::default()
        }
    }

    fn records() -> Vec<Record> {
        vec![
            Record::Request {
                seq: 1,
                request: request("t1"),
            },
            Record::Answer {
                seq: 2,
                stored: true,
                members: vec!["r1".into()],
                task: None,
                answer: Answer {
                    task_id: "t1".into(),
                    robot_ids: vec!["r1".into()],
                    ..Answer::default()
                },
            },
            Record::Published { seq: 3, upto: 2 },
        ]
    }

    #[test]
    fn records_round_trip_exactly_even_non_finite_numbers() {
        for r in records() {
            let line = r.to_line().unwrap();
            assert!(!line.contains('\n'));
            let back: Record = serde_json::from_str(&line).unwrap();
            // NaN != NaN: compare the re-encoded lines.
            assert_eq!(back.to_line().unwrap(), line);
            assert_eq!(back.seq(), r.seq());
        }
        let Record::Request { request, .. } =
            serde_json::from_str::<Record>(&records()[0].to_line().unwrap()).unwrap()
        else {
            panic!("not a request");
        };
        assert!(request.target[0].is_nan());
        assert_eq!(request.target[1], f64::INFINITY);
        assert!(request.target[2] == 0.0 && request.target[2].is_sign_negative());
        assert_eq!(request.subtasks[0].sensing[1], f64::NEG_INFINITY);
        assert_eq!(request.min_battery, f32::NEG_INFINITY);
    }

    #[test]
    fn a_torn_last_line_is_ignored_and_damage_is_skipped() {
        let lines: Vec<String> = records().iter().map(|r| r.to_line().unwrap()).collect();
        let mut text = format!("{}\n{{\"type\":\"bogus\"}}\n\n{}\n", lines[0], lines[1]);
        let whole = text.len();
        text.push_str(&lines[2][..lines[2].len() / 2]);
        let loaded = parse(text.as_bytes());
        assert_eq!(loaded.records.len(), 2);
        assert_eq!(loaded.records[1].seq(), 2);
        assert_eq!(loaded.valid_len, whole);
        assert_eq!(loaded.warnings.len(), 2, "{:?}", loaded.warnings);
        assert!(loaded.warnings[0].contains("line 2: damaged"));
        assert!(loaded.warnings[1].contains("torn"));
        // a number that is none is damage too
        let bad = lines[0].replace("\"NaN\"", "\"zz\"");
        assert_ne!(bad, lines[0]);
        assert!(parse(format!("{bad}\n").as_bytes()).records.is_empty());
        assert_eq!(parse(b"").records.len(), 0);
    }

    #[test]
    fn open_append_reopen_and_cut_a_torn_end() {
        let dir = std::env::temp_dir().join(format!("coalition-journal-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (mut j, loaded) = Journal::open(&dir.join("nested")).unwrap();
        assert!(loaded.records.is_empty());
        j.append(&records()[..2]).unwrap();
        drop(j);
        // a crash in the middle of the next write
        let path = dir.join("nested").join(FILE_NAME);
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"{\"type\":\"published\",\"se").unwrap();
        drop(f);
        let (mut j, loaded) = Journal::open(&dir.join("nested")).unwrap();
        assert_eq!(loaded.records.len(), 2);
        assert_eq!(loaded.warnings.len(), 1);
        j.append(&records()[2..]).unwrap();
        drop(j);
        let (_, loaded) = Journal::open(&dir.join("nested")).unwrap();
        assert_eq!(loaded.records.len(), 3, "{:?}", loaded.warnings);
        assert!(loaded.warnings.is_empty());
        assert_eq!(loaded.records[2], records()[2]);
        // the writer thread appends and reports what is durable
        let (j, _) = Journal::open(&dir.join("w")).unwrap();
        let mut w = spawn_writer(j).unwrap();
        w.records.send_blocking(Write::Append(records())).unwrap();
        assert_eq!(w.durable.recv_blocking().unwrap(), 3);
        // a restart keeps the file so far beside the new one
        w.records
            .send_blocking(Write::Restart("term-1".into()))
            .unwrap();
        w.records
            .send_blocking(Write::Append(records()[2..].to_vec()))
            .unwrap();
        assert_eq!(w.durable.recv_blocking().unwrap(), 3);
        let kept = std::fs::read(dir.join("w").join("journal.jsonl.term-1")).unwrap();
        assert_eq!(parse(&kept).records.len(), 3);
        let (_, loaded) = Journal::open(&dir.join("w")).unwrap();
        assert_eq!(loaded.records, records()[2..].to_vec());
        drop(w.records);
        w.thread.take().unwrap().join().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
