//! A standby's copy of the active's state ([`super::roles`]): the active's
//! journal records applied in order through the rules that made them
//! ([`App::follow`], the same replay as a restart's), and the requests and
//! events heard on the topics that no record has matched yet, which are
//! taken at a takeover ([`App::take_over`]) so that a request the old
//! active never journaled is answered once, and one it journaled is not
//! taken twice.
//!
//! The fleet's telemetry (capabilities, battery, pose) is not replicated: a
//! standby hears the robots itself, so its fleet is live when it takes over.
use std::collections::BTreeMap;

use log::warn;

use super::{Answer, App, Event, Record, Request};

/// Seconds a heard request or event waits for its record (and a record for
/// its heard message) before it is forgotten: far longer than the active
/// takes to journal what it receives, far shorter than a session.
pub const MATCH_S: f64 = 30.0;

/// The records received, put in journal order.
#[derive(Debug, Default)]
pub struct Follower {
    /// The last record applied (0: none).
    applied: u64,
    /// Batches that arrived ahead, by the record they follow.
    early: BTreeMap<u64, Vec<Record>>,
    /// When `early` last became non-empty.
    early_since: Option<f64>,
    heard: Heard,
}

impl Follower {
    /// A follower at the start of a journal.
    pub fn new() -> Follower {
        Follower::default()
    }

    /// Starts again at a journal's start (following a new active), keeping
    /// the heard requests and events: its records will match them.
    pub fn restart(&mut self) {
        self.applied = 0;
        self.early.clear();
        self.early_since = None;
    }

    /// The last record applied.
    pub fn applied(&self) -> u64 {
        self.applied
    }

    /// Since when records wait for a missing one (a gap: the caller asks
    /// for the records again once this is older than a lease).
    pub fn waiting_since(&self) -> Option<f64> {
        self.early_since
    }

    /// A batch of journal lines that directly follows record `after`;
    /// returns the records now ready, in order (a line that does not decode
    /// is skipped with a warning, as a damaged journal line is).
    pub fn offer(&mut self, after: u64, lines: &[String], now: f64) -> Vec<Record> {
        let records: Vec<Record> = lines
            .iter()
            .filter_map(|l| match serde_json::from_str::<Record>(l) {
                Ok(r) => Some(r),
                Err(e) => {
                    warn!("replicated journal record after #{after} skipped: {e}");
                    None
                }
            })
            .collect();
        self.early.entry(after).or_insert(records);
        let mut ready = Vec::new();
        while let Some(entry) = self
            .early
            .first_entry()
            .filter(|e| *e.key() <= self.applied)
        {
            for r in entry.remove() {
                if r.seq() > self.applied {
                    self.applied = r.seq();
                    ready.push(r);
                }
            }
        }
        self.early_since = match self.early.is_empty() {
            true => None,
            false => self.early_since.or(Some(now)),
        };
        ready
    }

    /// A request heard on the topic.
    pub fn heard_request(&mut self, r: Request, now: f64) {
        self.heard.requests.hear(key(&r), r, now);
    }

    /// An event heard on the topic.
    pub fn heard_event(&mut self, e: Event, now: f64) {
        self.heard.events.hear(key(&e), e, now);
    }

    /// Notes what an applied record matches among the heard messages.
    fn matched(&mut self, r: &Record, now: f64) {
        match r {
            Record::Request { request, .. } => self.heard.requests.journaled(key(request), now),
            Record::Event { event, .. } => self.heard.events.journaled(key(event), now),
            _ => {}
        }
    }
}

/// The key a heard message and its record share: its JSON (exact, and
/// equal for equal messages even with NaN fields).
fn key<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

/// Heard requests and events not matched by a record yet, and records not
/// matched by a heard message yet (the record can come first).
#[derive(Debug, Default)]
struct Heard {
    requests: Matching<Request>,
    events: Matching<Event>,
}

#[derive(Debug)]
struct Matching<T> {
    heard: Vec<(f64, String, T)>,
    journaled: Vec<(f64, String)>,
}

impl<T> Default for Matching<T> {
    fn default() -> Self {
        Matching {
            heard: Vec::new(),
            journaled: Vec::new(),
        }
    }
}

impl<T> Matching<T> {
    fn hear(&mut self, k: String, v: T, now: f64) {
        self.forget(now);
        match self.journaled.iter().position(|(_, j)| *j == k) {
            Some(i) => {
                self.journaled.remove(i);
            }
            None => self.heard.push((now, k, v)),
        }
    }

    fn journaled(&mut self, k: String, now: f64) {
        self.forget(now);
        match self.heard.iter().position(|(_, h, _)| *h == k) {
            Some(i) => {
                self.heard.remove(i);
            }
            None => self.journaled.push((now, k)),
        }
    }

    fn forget(&mut self, now: f64) {
        self.heard.retain(|(t, _, _)| now - t < MATCH_S);
        self.journaled.retain(|(t, _)| now - t < MATCH_S);
    }

    fn take(&mut self, now: f64) -> Vec<T> {
        self.forget(now);
        self.journaled.clear();
        std::mem::take(&mut self.heard)
            .into_iter()
            .map(|(_, _, v)| v)
            .collect()
    }
}

impl App {
    /// Puts the app in follow mode (a standby): from now on it journals,
    /// solves and repairs nothing, and what it says to publish is for no
    /// one; records come through [`App::follow`] and the robots' messages
    /// and ticks as usual, so the fleet stays live.
    pub fn start_following(&mut self) {
        self.replaying = true;
    }

    /// Applies records of the active's journal in order (see
    /// [`Follower::offer`]) through the rules that made them.
    pub fn follow(&mut self, records: Vec<Record>, f: &mut Follower, now: f64) {
        let mut replay = std::mem::take(&mut self.followed);
        for r in records {
            f.matched(&r, now);
            self.replay(r, now, &mut replay);
        }
        self.followed = replay;
    }

    /// Takes over from the followed state at `now`: journaling and serving
    /// resume, and the returned answers are to be published again (those
    /// after the old active's last publication mark, then the latest of
    /// every active task). The requests and events heard that no record
    /// matched are then taken ([`App::take_heard`]).
    pub fn take_over(
        &mut self,
        f: &mut Follower,
        now: f64,
        out: &mut Vec<super::Output>,
    ) -> Vec<Answer> {
        self.replaying = false;
        let replay = std::mem::take(&mut self.followed);
        self.next_seq = self.next_seq.max(replay.max_seq + 1);
        self.published_mark = replay.watermark;
        let (republish, _, _) = self.to_republish(replay);
        self.take_heard(f, now, out);
        republish
    }

    /// Takes the requests and events heard that no record matched, as if
    /// they had just arrived (after a takeover, or at start when this
    /// instance becomes active on its own journal).
    pub fn take_heard(&mut self, f: &mut Follower, now: f64, out: &mut Vec<super::Output>) {
        for r in f.heard.requests.take(now) {
            out.extend(self.request(r));
        }
        for e in f.heard.events.take(now) {
            self.event(e, out);
        }
    }

    /// Takes the robots `heard` knows (what they said of themselves) into
    /// this app, whose memberships stay: at start, the robots heard while
    /// listening join the state restored from the journal.
    pub fn adopt_robots(&mut self, heard: &App, now: f64) {
        let mut fleet = heard.fleet.clone();
        fleet.set_stale_after(self.params.stale_after_s);
        for (task, ids) in self.fleet.memberships() {
            for id in ids {
                fleet.restore_member(&task, &id, now);
            }
        }
        let mut ids = heard.ids.clone();
        let known: std::collections::HashSet<&String> = heard.ids.iter().collect();
        ids.extend(self.ids.iter().filter(|i| !known.contains(i)).cloned());
        self.fleet = fleet;
        self.ids = ids;
    }

    /// Journals that this instance `node` became active in `term`.
    pub fn record_term(&mut self, term: u32, node: &str) {
        self.record(|seq| Record::Term {
            seq,
            term,
            node: node.to_string(),
        });
    }

    /// A new app under the same parameters that keeps only what the robots
    /// said (capabilities, battery, pose: memberships dropped), to follow
    /// another journal from its start. Its tickets go on from this one's,
    /// so that a solve still running here is never taken for one of its own.
    pub fn without_tasks(&self) -> App {
        let mut a = App::new(&self.params);
        a.fleet = self.fleet.clone();
        for (task, _) in a.fleet.memberships() {
            a.fleet
                .release(&task, None, "following a new active instance");
        }
        a.ids = self.ids.clone();
        a.next_ticket = self.next_ticket;
        a.journal = self.journal.as_ref().map(|_| Vec::new());
        a.start_following();
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(seq: u64) -> String {
        Record::Published { seq, upto: 0 }.to_line().unwrap()
    }

    fn seqs(v: &[Record]) -> Vec<u64> {
        v.iter().map(Record::seq).collect()
    }

    #[test]
    fn records_are_applied_in_journal_order_whatever_the_arrival_order() {
        let mut f = Follower::new();
        assert!(
            f.offer(2, &[line(3), line(5)], 0.0).is_empty(),
            "3 follows 2, not yet applied"
        );
        assert_eq!(f.waiting_since(), Some(0.0));
        assert_eq!(
            seqs(&f.offer(0, &[line(1), line(2)], 0.1)),
            vec![1, 2, 3, 5]
        );
        assert_eq!(f.applied(), 5);
        assert_eq!(f.waiting_since(), None);
        // a batch sent again (a catch-up racing a live batch) applies nothing twice
        assert_eq!(
            seqs(&f.offer(2, &[line(3), line(5), line(6)], 0.2)),
            vec![6]
        );
        assert!(f.offer(0, &["not json".into()], 0.3).is_empty());
    }

    #[test]
    fn a_heard_request_and_its_record_cancel_in_either_order() {
        let r = |id: &str| Request {
            task_id: id.into(),
            target: [f64::NAN, 0.0, 0.0],
            ..Request::default()
        };
        let mut m: Matching<Request> = Matching::default();
        m.hear(key(&r("a")), r("a"), 0.0);
        m.journaled(key(&r("a")), 0.1);
        m.journaled(key(&r("b")), 0.2);
        m.hear(key(&r("b")), r("b"), 0.3);
        m.hear(key(&r("c")), r("c"), 0.4);
        let left: Vec<String> = m.take(0.5).into_iter().map(|q| q.task_id).collect();
        assert_eq!(left, vec!["c".to_string()]);
        // what waits longer than MATCH_S is forgotten
        m.hear(key(&r("d")), r("d"), 1.0);
        assert!(m.take(1.0 + MATCH_S).is_empty());
    }
}
