//! The event loop's side of the hot standby (the rules are the application
//! layer's: [`crate::app::roles`], [`crate::app::follow`]): announcing this
//! instance on `coalition/leader`, acting on its role changes, sending the
//! journal's records to the standbys (live, and to one catching up), and,
//! as a standby, applying the active's records and acknowledging them.
//!
//! While a standby is live the active publishes an output only once its
//! record is durable here and applied by a standby (its announced journal
//! position): a takeover then never answers a request differently from what
//! a client already saw.
use std::collections::HashMap;

use log::info;

use crate::app::follow::Follower;
use crate::app::journal::{last_term, Record, Write};
use crate::app::roles::{Change, Role, Roles};
use crate::app::{Answer, Output, Params};
use crate::ros::convert;
use crate::ros::msgs::{Header, JournalRecords, Leader};

use super::super::publishing::{send, Publish};
use super::EventLoop;

/// Most bytes of records in one `JournalRecords` message (one record more
/// when a single record is larger).
const MESSAGE_BYTES: usize = 60 * 1024;

/// The standby machinery's state.
pub(super) struct Failover {
    pub(super) roles: Roles,
    follower: Follower,
    /// This instance's journal as `(seq, line)`, in order: what a standby
    /// catching up is sent.
    history: Vec<(u64, String)>,
    /// The own journal's records, until this instance becomes active on
    /// them or follows another.
    own: Option<Vec<Record>>,
    /// Per syncing peer: the position sent up to, and when.
    sent: HashMap<String, (u64, f64)>,
    /// The highest record durable in this instance's journal (or made,
    /// without one).
    local_durable: u64,
}

impl Failover {
    /// An instance `name` starting at `now` on its own journal `own`.
    pub(super) fn new(name: &str, p: &Params, own: Vec<Record>, now: f64) -> Failover {
        let seq = own.last().map(Record::seq).unwrap_or(0);
        let rank = i32::try_from(p.instance_rank).unwrap_or(i32::MAX);
        let roles = Roles::new(name, rank, p.failover_lease_s, last_term(&own), seq, now);
        Failover {
            roles,
            follower: Follower::new(),
            history: lines(&own),
            own: Some(own),
            sent: HashMap::new(),
            local_durable: seq,
        }
    }
}

fn lines(records: &[Record]) -> Vec<(u64, String)> {
    records
        .iter()
        .filter_map(|r| r.to_line().ok().map(|l| (r.seq(), l)))
        .collect()
}

/// `lines` (which directly follow record `after`) as messages of `term`, none
/// over [`MESSAGE_BYTES`], each saying which record it follows.
fn messages(term: u32, mut after: u64, lines: &[(u64, String)]) -> Vec<JournalRecords> {
    let mut out = Vec::new();
    let mut rest = lines;
    while !rest.is_empty() {
        let mut bytes = 0;
        let n = rest
            .iter()
            .take_while(|(_, l)| {
                bytes += l.len();
                bytes <= MESSAGE_BYTES
            })
            .count()
            .max(1);
        let (now, later) = rest.split_at(n);
        out.push(JournalRecords {
            header: Header::now(),
            term,
            after_seq: after,
            records: now.iter().map(|(_, l)| l.clone()).collect(),
        });
        after = now.last().map_or(after, |(s, _)| *s);
        rest = later;
    }
    out
}

impl EventLoop<'_> {
    /// True while this instance is the active one.
    pub(super) fn is_active(&self) -> bool {
        self.fo.roles.role() == Role::Active
    }

    /// The leader timer: role decisions, catch-ups, gaps, the announcement.
    pub(super) fn leader_tick(&mut self, out: &mut Vec<Output>) {
        let now = self.now();
        if let Some(c) = self.fo.roles.tick(now) {
            self.change(c, now, out);
        }
        self.catch_up(now);
        if self
            .fo
            .follower
            .waiting_since()
            .is_some_and(|t| now - t > self.fo.roles.lease())
        {
            // A batch was lost: ask for the records again from here.
            self.fo.roles.behind();
        }
        self.release(now);
        self.announce();
    }

    /// Another instance's announcement.
    pub(super) fn on_leader(&mut self, m: Leader, out: &mut Vec<Output>) {
        let Some(a) = convert::announce(m) else {
            return;
        };
        let now = self.now();
        let syncing = a.role == Role::Syncing;
        if let Some(c) = self.fo.roles.heard(a, now) {
            self.change(c, now, out);
            self.announce();
        }
        if self.is_active() {
            self.release(now);
            if syncing {
                self.catch_up(now);
            }
        } else {
            self.check_complete();
        }
    }

    /// Records of the active's journal (ignored while active, or from
    /// another term than the one followed).
    pub(super) fn on_records(&mut self, m: JournalRecords) {
        if self.is_active() || m.term != self.fo.roles.term() {
            return;
        }
        let now = self.now();
        let ready = self.fo.follower.offer(m.after_seq, &m.records, now);
        let Some(last) = ready.last().map(Record::seq) else {
            return;
        };
        self.fo.history.extend(lines(&ready));
        let journaled = match &self.records_tx {
            Some(tx) => tx.try_send(Write::Append(ready.clone())).is_ok(),
            None => false,
        };
        self.app.follow(ready, &mut self.fo.follower, now);
        if !journaled {
            self.applied(last);
        }
    }

    /// A journal write is durable up to `upto`.
    pub(super) fn durable(&mut self, upto: u64) {
        if self.is_active() {
            self.made(upto);
            let now = self.now();
            self.release(now);
        } else {
            // A report of the journal before a restart is not this one's.
            self.applied(upto.min(self.fo.follower.applied()));
        }
    }

    /// A standby's records up to `seq` are durable (or applied, without a
    /// journal): announced at once, since the active waits for it.
    fn applied(&mut self, seq: u64) {
        if seq <= self.fo.local_durable {
            return;
        }
        self.fo.local_durable = seq;
        self.fo.roles.set_seq(seq);
        self.check_complete();
        self.announce();
    }

    /// A syncing standby that has what the active announced is complete.
    fn check_complete(&mut self) {
        let r = &mut self.fo.roles;
        if r.role() == Role::Syncing && r.leader_seq().is_some_and(|s| r.announce().seq >= s) {
            r.complete();
            if r.role() == Role::Standby {
                info!(
                    "standby of {} (term {}): the journal is complete up to #{}",
                    r.leader().unwrap_or("?"),
                    r.term(),
                    r.announce().seq
                );
                self.announce();
            }
        }
    }

    /// While active: the records just made, kept for a catch-up and sent to
    /// every live instance (none heard: nothing is sent; one that appears
    /// catches up from the position it announces).
    pub(super) fn replicate(&mut self, records: &[Record]) {
        let after = self.fo.history.last().map_or(0, |(s, _)| *s);
        let new = lines(records);
        if !self.fo.roles.alone(self.now()) {
            for m in messages(self.fo.roles.term(), after, &new) {
                let _ = self.queues.answers.try_send(Publish::Records(m));
            }
        }
        self.fo.history.extend(new);
    }

    /// While active: the records a syncing standby lacks, one message at a
    /// time each (again after a lease without progress).
    fn catch_up(&mut self, now: f64) {
        let lease = self.fo.roles.lease();
        for (peer, at) in self.fo.roles.syncing(now) {
            let due = match self.fo.sent.get(&peer) {
                Some(&(upto, when)) => at >= upto || now - when > lease,
                None => true,
            };
            let start = self.fo.history.partition_point(|(s, _)| *s <= at);
            if !due || start >= self.fo.history.len() {
                continue;
            }
            let term = self.fo.roles.term();
            let Some(m) = messages(term, at, &self.fo.history[start..])
                .into_iter()
                .next()
            else {
                continue;
            };
            let last = start + m.records.len().saturating_sub(1);
            let upto = self.fo.history.get(last).map_or(at, |(s, _)| *s);
            self.fo.sent.insert(peer, (upto, now));
            let _ = self.queues.answers.try_send(Publish::Records(m));
        }
    }

    /// While active: publishes what waits for records durable here and,
    /// while a standby is live, applied by it.
    pub(super) fn release(&mut self, now: f64) {
        if !self.is_active() {
            return;
        }
        let local = self.fo.local_durable;
        let mark = self
            .fo
            .roles
            .standby_has(now)
            .map_or(local, |s| s.min(local));
        self.held.durable(mark, &self.queues);
    }

    /// The announcement, now.
    pub(super) fn announce(&self) {
        let m = convert::leader(self.fo.roles.announce());
        let _ = self.queues.answers.try_send(Publish::Leader(m));
    }

    /// Records up to `seq` are durable (or made, without a journal): the
    /// position this instance announces, which a syncing standby must reach.
    pub(super) fn made(&mut self, seq: u64) {
        self.fo.local_durable = self.fo.local_durable.max(seq);
        self.fo.roles.set_seq(self.fo.local_durable);
    }

    /// A request heard while not active (kept until a record matches it).
    pub(super) fn heard_request(&mut self, r: crate::app::Request) {
        let now = self.now();
        self.fo.follower.heard_request(r, now);
    }

    /// An event heard while not active.
    pub(super) fn heard_event(&mut self, e: crate::app::Event) {
        let now = self.now();
        self.fo.follower.heard_event(e, now);
    }

    fn change(&mut self, c: Change, now: f64, out: &mut Vec<Output>) {
        match c {
            Change::Activate { term } => self.activate(term, now, out),
            Change::Follow { leader, term } => self.follow_leader(&leader, term),
        }
    }

    /// Becomes active in `term`: on the own journal (start) or on the state
    /// followed (takeover); publishes the answers to publish again at the
    /// new term, then takes the requests heard meanwhile.
    fn activate(&mut self, term: u32, now: f64, out: &mut Vec<Output>) {
        let republish: Vec<Answer> = match self.fo.own.take() {
            Some(records) => {
                let again = self.restore(records, now);
                self.app.take_heard(&mut self.fo.follower, now, out);
                again
            }
            None => self.app.take_over(&mut self.fo.follower, now, out),
        };
        let name = self.fo.roles.announce().name.clone();
        self.app.record_term(term, &name);
        self.queues.term.set(term);
        self.fo.sent.clear();
        info!(
            "active in term {term}: publishing {} answer(s) again",
            republish.len()
        );
        send(
            republish.into_iter().map(Output::Answer).collect(),
            None,
            &self.queues,
        );
    }

    /// Follows the active `leader` of `term` from its journal's start: the
    /// state so far is dropped (the fleet's telemetry kept), and so is what
    /// waited to be published; the journal file so far is kept aside.
    fn follow_leader(&mut self, leader: &str, term: u32) {
        let was = self.queues.term.get();
        let own = self.fo.own.take();
        let had_records = own.is_none_or(|r| !r.is_empty());
        self.app = self.app.without_tasks();
        self.fo.follower.restart();
        self.fo.history.clear();
        self.fo.sent.clear();
        self.fo.local_durable = 0;
        self.fo.roles.set_seq(0);
        self.held.clear();
        if let (Some(tx), true) = (&self.records_tx, had_records) {
            let stamp = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let _ = tx.try_send(Write::Restart(format!("before-term-{term}-{stamp}")));
        }
        info!("following {leader} (term {term}; this instance's last term {was}): rebuilding the state from its journal");
    }
}
