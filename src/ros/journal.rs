//! The crash-safe state journal: an append-only file of JSON lines in the
//! `state_dir` directory (`journal.jsonl`), one [`Record`] a line.
//!
//! # Why a journal, not an embedded database
//!
//! The node's durable state is small and changes by appending facts: a request
//! arrived, a task was answered (with its coalition), an event released
//! members, a repair revised a coalition. An append-only journal stores
//! exactly these facts in the order they happened, replays them through the
//! same code that made them (see [`super::coordinator::Coordinator::restore`]),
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
//! {"type":"request","seq":1,"task_id":"t1","msg":"0001000000000000..."}
//! {"type":"answer","seq":2,"task_id":"t1","status":"ASSIGNED","revision":0,"stored":true,"members":["r3","r7"],"task":{...},"msg":"..."}
//! {"type":"event","seq":3,"task_id":"t1","event":1,"robot_ids":["r3"],"msg":"..."}
//! {"type":"revision","seq":4,"task_id":"t1","status":"ASSIGNED","revision":1,"removed":["r3"],"added":["r9"],"members":["r7","r9"],"msg":"..."}
//! {"type":"published","seq":5,"upto":4}
//! ```
//!
//! `msg` is the ROS message itself, CDR (little endian, with its 4-byte
//! encapsulation header) in hex: exact for every value a message can carry
//! (NaN and infinities included, which JSON cannot hold), while the plain
//! fields beside it say what the record is about. `task` is the domain task
//! the solve used (its defaults already filled in from the parameters), so a
//! repair after a restart uses the same rules. `published` records say up to
//! which sequence number every answer has been handed to DDS: after a crash,
//! answers after that mark are published again (they may or may not have gone
//! out; a duplicate is the same message, header included).
use std::fs::{File, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use log::{error, warn};
use rustdds::serialization::{deserialize_from_cdr_with_rep_id, to_writer_with_rep_id};
use rustdds::RepresentationIdentifier as Rep;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::core::model::Task;

use super::msgs::{CoalitionAssignment, TaskEvent, TaskRequest};

/// The journal's file name inside `state_dir`.
pub const FILE_NAME: &str = "journal.jsonl";

/// One fact of the node's durable state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Record {
    /// A `TaskRequest` arrived (journaled on receipt, before it is queued).
    Request {
        /// Sequence number (increasing over the whole journal).
        seq: u64,
        /// Its task id (for reading; the message is authoritative).
        task_id: String,
        /// The request.
        #[serde(with = "cdr_hex")]
        msg: TaskRequest,
    },
    /// The oldest queued request with `task_id` was answered.
    Answer {
        /// Sequence number.
        seq: u64,
        /// Task id.
        task_id: String,
        /// `ASSIGNED`, `INFEASIBLE` or `REJECTED` (for reading).
        status: String,
        /// The answer's revision (0).
        revision: u32,
        /// True when the answer is stored for the task id (idempotence).
        stored: bool,
        /// The members made `BUSY` in the task.
        members: Vec<String>,
        /// The task the solve used, when there was one.
        task: Option<Task>,
        /// The answer as published.
        #[serde(with = "cdr_hex")]
        msg: CoalitionAssignment,
    },
    /// A `TaskEvent` with a known event code arrived.
    Event {
        /// Sequence number.
        seq: u64,
        /// Its task id.
        task_id: String,
        /// Its event code.
        event: u8,
        /// The robots it names.
        robot_ids: Vec<String>,
        /// The event.
        #[serde(with = "cdr_hex")]
        msg: TaskEvent,
    },
    /// A repair revised the coalition of an answered task.
    Revision {
        /// Sequence number.
        seq: u64,
        /// Task id.
        task_id: String,
        /// `ASSIGNED` or `INFEASIBLE` (for reading).
        status: String,
        /// The new revision number.
        revision: u32,
        /// Members that left the task (lost or failed).
        removed: Vec<String>,
        /// Members added by the repair (made `BUSY`).
        added: Vec<String>,
        /// Every member after the repair.
        members: Vec<String>,
        /// The revised assignment as published.
        #[serde(with = "cdr_hex")]
        msg: CoalitionAssignment,
    },
    /// Every answer and revision up to `upto` has been handed to DDS.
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
            | Record::Published { seq, .. } => *seq,
        }
    }

    /// The record as one line of JSON (without the newline).
    pub fn to_line(&self) -> Result<String, String> {
        serde_json::to_string(self).map_err(|e| format!("cannot encode a journal record: {e}"))
    }
}

/// Messages as CDR in hex (exact for NaN and infinities).
mod cdr_hex {
    use super::*;

    pub fn serialize<T: Serialize, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        let mut bytes = Vec::new();
        to_writer_with_rep_id(&mut bytes, v, Rep::CDR_LE).map_err(serde::ser::Error::custom)?;
        let mut hex = String::with_capacity(bytes.len() * 2);
        for b in bytes {
            hex.push(char::from(HEX[usize::from(b >> 4)]));
            hex.push(char::from(HEX[usize::from(b & 15)]));
        }
        s.serialize_str(&hex)
    }

    pub fn deserialize<'de, T: DeserializeOwned, D: Deserializer<'de>>(
        d: D,
    ) -> Result<T, D::Error> {
        let hex = String::deserialize(d)?;
        let bytes = from_hex(&hex).map_err(serde::de::Error::custom)?;
        deserialize_from_cdr_with_rep_id::<T>(&bytes, Rep::CDR_LE)
            .map(|(v, _)| v)
            .map_err(|e| serde::de::Error::custom(format!("bad CDR message: {e}")))
    }

    const HEX: &[u8; 16] = b"0123456789abcdef";

    fn from_hex(s: &str) -> Result<Vec<u8>, String> {
        let b = s.as_bytes();
        if !b.len().is_multiple_of(2) {
            return Err("odd number of hex digits".into());
        }
        let digit = |c: u8| match c {
            b'0'..=b'9' => Ok(c - b'0'),
            b'a'..=b'f' => Ok(c - b'a' + 10),
            b'A'..=b'F' => Ok(c - b'A' + 10),
            _ => Err(format!("bad hex digit {:?}", char::from(c))),
        };
        b.chunks(2)
            .map(|p| Ok(digit(p[0])? << 4 | digit(p[1])?))
            .collect()
    }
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
    pub fn open(dir: &Path) -> Result<(Journal, Loaded), String> {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create the state directory {}: {e}", dir.display()))?;
        let path = dir.join(FILE_NAME);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(format!("cannot read the journal {}: {e}", path.display())),
        };
        let loaded = parse(&bytes);
        let mut file = OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| format!("cannot open the journal {}: {e}", path.display()))?;
        if loaded.valid_len < bytes.len() {
            file.set_len(loaded.valid_len as u64)
                .and_then(|_| file.sync_data())
                .map_err(|e| format!("cannot cut the torn end of {}: {e}", path.display()))?;
        }
        file.seek(SeekFrom::End(0))
            .map_err(|e| format!("cannot seek in {}: {e}", path.display()))?;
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

    /// Appends `records` with one write, then fsyncs the data.
    pub fn append(&mut self, records: &[Record]) -> Result<(), String> {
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
            .map_err(|e| format!("cannot write the journal {}: {e}", self.path.display()))
    }
}

/// The writer thread's ends: send record batches on `records`; `durable`
/// brings the highest sequence number on disk after each write; join `thread`
/// after dropping `records` to flush what is left.
pub struct Writer {
    /// Batches of records to append.
    pub records: smol::channel::Sender<Vec<Record>>,
    /// Highest durable sequence number after each write.
    pub durable: smol::channel::Receiver<u64>,
    /// The thread (ends when `records` is dropped and drained).
    pub thread: Option<std::thread::JoinHandle<()>>,
}

/// Starts the writer thread of `journal` (group commit: every batch waiting is
/// written with one write and one fsync). A failed write is logged and
/// reported as done anyway: the node keeps serving (its outputs are not held
/// forever), but says loudly that its state is no longer safe.
pub fn spawn_writer(mut journal: Journal) -> Result<Writer, String> {
    let (tx, rx) = smol::channel::unbounded::<Vec<Record>>();
    let (done_tx, done_rx) = smol::channel::unbounded::<u64>();
    let thread = std::thread::Builder::new()
        .name("journal".into())
        .spawn(move || {
            let mut failures = 0u64;
            while let Ok(mut batch) = rx.recv_blocking() {
                while let Ok(more) = rx.try_recv() {
                    batch.extend(more);
                }
                let Some(hi) = batch.iter().map(Record::seq).max() else {
                    continue;
                };
                if let Err(e) = journal.append(&batch) {
                    failures += 1;
                    if failures == 1 || failures.is_multiple_of(100) {
                        error!("{e} ({failures} failed write(s)): the node's state is NOT safe against a crash");
                    }
                }
                // The event loop is gone only at shutdown.
                let _ = done_tx.send_blocking(hi);
            }
        })
        .map_err(|e| format!("cannot start the journal thread: {e}"))?;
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
    use crate::ros::msgs::{Point, SubTask};

    fn request(id: &str) -> TaskRequest {
        TaskRequest {
            task_id: id.into(),
            target: Point {
                x: f64::NAN,
                y: f64::INFINITY,
                z: -0.0,
            },
            subtasks: vec![SubTask {
                name: "s".into(),
                sensing: vec![1.0],
                actuating: vec![],
            }],
            min_battery: f32::NEG_INFINITY,
            ..TaskRequest::default()
        }
    }

    fn records() -> Vec<Record> {
        vec![
            Record::Request {
                seq: 1,
                task_id: "t1".into(),
                msg: request("t1"),
            },
            Record::Answer {
                seq: 2,
                task_id: "t1".into(),
                status: "ASSIGNED".into(),
                revision: 0,
                stored: true,
                members: vec!["r1".into()],
                task: None,
                msg: CoalitionAssignment {
                    task_id: "t1".into(),
                    robot_ids: vec!["r1".into()],
                    ..CoalitionAssignment::default()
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
        let Record::Request { msg, .. } =
            serde_json::from_str::<Record>(&records()[0].to_line().unwrap()).unwrap()
        else {
            panic!("not a request");
        };
        assert!(msg.target.x.is_nan());
        assert_eq!(msg.target.y, f64::INFINITY);
        assert_eq!(msg.min_battery, f32::NEG_INFINITY);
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
        // a bad hex message is damage too
        let bad = lines[0].replace("\"msg\":\"", "\"msg\":\"zz");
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
        w.records.send_blocking(records()).unwrap();
        assert_eq!(w.durable.recv_blocking().unwrap(), 3);
        drop(w.records);
        w.thread.take().unwrap().join().unwrap();
        let (_, loaded) = Journal::open(&dir.join("w")).unwrap();
        assert_eq!(loaded.records.len(), 3);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
