//! Roles of the coordinator instances under one namespace: exactly one is
//! active (answers and publishes), the others follow its journal as
//! standbys and the best-ranked complete one takes over when the active
//! falls silent for a lease.
//!
//! Every instance announces itself ([`Announce`]) every lease / 5 and when
//! its role, term or journal position changes. [`Roles`] keeps what it heard
//! of the others and decides:
//!
//! - **Start.** An instance starts [`Role::Syncing`] on its own journal and
//!   listens for one lease. An active heard: it follows that one (its own
//!   journal is dropped and rebuilt from the active's). None: among the
//!   instances starting on their own journals, the one with the most recent
//!   journal (term, then sequence), then the lowest rank, then the name,
//!   becomes active in the next term.
//! - **Takeover.** A [`Role::Standby`] whose active has been silent for a
//!   lease takes the next term unless a live standby ranks better (lower
//!   `instance_rank`, then name). A syncing instance that follows an active
//!   never takes over: its state is not complete.
//! - **Fencing.** An instance that hears a higher term than its own, or an
//!   active of its own term that ranks better, stops being active at once and
//!   resynchronises from the new active. A returning instance of a better
//!   rank does not take the role back while another is active.
//!
//! The times are the caller's clock in seconds; nothing here reads a clock.
//!
//! # References
//!
//! - D. Ongaro, J. Ousterhout, "In Search of an Understandable Consensus
//!   Algorithm", USENIX ATC 2014: terms that fence an old leader, and the
//!   most up-to-date log winning an election. Here a lease and a fixed rank
//!   order stand in for votes: with two instances there is no majority to
//!   vote, and a partition is documented as the limit.
//! - Open-RMF `rmf_traffic_ros2`: a monitor mirroring the schedule node that
//!   takes over when its DDS liveliness lease expires.
use std::collections::HashMap;

/// What an instance is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Answers requests and publishes the node's outputs.
    Active,
    /// Follows the active's journal with the same state: may take over.
    Standby,
    /// Catching up (or listening at start): may not take over yet, unless it
    /// starts on its own journal and no active is heard.
    Syncing,
}

/// One instance's announcement.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Announce {
    /// The fully qualified node name.
    pub name: String,
    /// The term it is active in; a standby: the highest term it has seen.
    pub term: u32,
    /// Lower takes over first.
    pub rank: i32,
    /// Its role.
    pub role: Role,
    /// The last journal record written (active) or applied (standby).
    pub seq: u64,
}

/// What the caller must do after [`Roles::heard`] or [`Roles::tick`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Change {
    /// Become active in `term`: from the own journal at start, or by taking
    /// over from the followed state.
    Activate {
        /// The new term.
        term: u32,
    },
    /// Follow the active `leader` of `term` from its journal's first record:
    /// drop the state made or followed so far (at start, after fencing, or
    /// when a new active took over).
    Follow {
        /// The active's node name.
        leader: String,
        /// Its term.
        term: u32,
    },
}

struct Peer {
    said: Announce,
    heard: f64,
}

/// The role logic of one instance.
pub struct Roles {
    me: Announce,
    lease: f64,
    /// When listening started (start-up) or the last active was heard.
    quiet_since: f64,
    /// True while the state is this instance's own journal (start-up), so
    /// that it may become active without a complete copy of another's.
    own_journal: bool,
    /// The active followed (`None`: none yet).
    leader: Option<String>,
    peers: HashMap<String, Peer>,
}

impl Roles {
    /// An instance `name` of rank `rank` starting at `now` on its own
    /// journal, whose last record is `seq` of term `term`.
    pub fn new(name: &str, rank: i32, lease: f64, term: u32, seq: u64, now: f64) -> Roles {
        Roles {
            me: Announce {
                name: name.to_string(),
                term,
                rank,
                role: Role::Syncing,
                seq,
            },
            lease,
            quiet_since: now,
            own_journal: true,
            leader: None,
            peers: HashMap::new(),
        }
    }

    /// What this instance announces now.
    pub fn announce(&self) -> &Announce {
        &self.me
    }

    /// The role now.
    pub fn role(&self) -> Role {
        self.me.role
    }

    /// The term now (active: its own; else the highest seen).
    pub fn term(&self) -> u32 {
        self.me.term
    }

    /// The active followed, if any.
    pub fn leader(&self) -> Option<&str> {
        self.leader.as_deref()
    }

    /// The lease (s).
    pub fn lease(&self) -> f64 {
        self.lease
    }

    /// Sets the lease (a parameter change).
    pub fn set_lease(&mut self, lease: f64) {
        self.lease = lease;
    }

    /// The journal position announced (records written or applied).
    pub fn set_seq(&mut self, seq: u64) {
        self.me.seq = seq;
    }

    /// The followed state is complete: this instance may take over.
    pub fn complete(&mut self) {
        if self.me.role == Role::Syncing && self.leader.is_some() {
            self.me.role = Role::Standby;
        }
    }

    /// The followed state has a gap: back to syncing, so that the active
    /// sends the records again from the announced position.
    pub fn behind(&mut self) {
        if self.me.role == Role::Standby {
            self.me.role = Role::Syncing;
        }
    }

    /// Another instance's announcement, heard at `now`.
    pub fn heard(&mut self, a: Announce, now: f64) -> Option<Change> {
        if a.name == self.me.name {
            return None;
        }
        let change = self.fenced_by(&a);
        if a.role == Role::Active && change.is_none() && self.leader.as_deref() == Some(&a.name) {
            self.quiet_since = now;
        }
        self.peers.insert(
            a.name.clone(),
            Peer {
                said: a,
                heard: now,
            },
        );
        if let Some(Change::Follow { term, .. }) = &change {
            self.me.term = *term;
            self.me.role = Role::Syncing;
            self.own_journal = false;
            self.quiet_since = now;
        }
        change
    }

    /// Whether `a` makes this instance follow it: an active of a higher
    /// term; while active here, one of the same term that ranks better; while
    /// not, any active of at least this term when none is followed yet.
    fn fenced_by(&mut self, a: &Announce) -> Option<Change> {
        if a.role != Role::Active
            || (self.leader.as_deref() == Some(&a.name) && a.term == self.me.term)
        {
            return None;
        }
        let follow = a.term > self.me.term
            || if self.me.role == Role::Active {
                a.term == self.me.term && ranks_before(a, &self.me)
            } else {
                self.leader.is_none() && a.term == self.me.term
            };
        if !follow {
            return None;
        }
        self.leader = Some(a.name.clone());
        Some(Change::Follow {
            leader: a.name.clone(),
            term: a.term,
        })
    }

    /// The periodic check at `now`: a takeover or the end of start-up.
    pub fn tick(&mut self, now: f64) -> Option<Change> {
        if self.me.role == Role::Active || self.active_live(now) {
            return None;
        }
        if now - self.quiet_since < self.lease {
            return None;
        }
        let go = match self.me.role {
            Role::Standby => !self
                .live(now)
                .any(|p| p.role == Role::Standby && ranks_before(p, &self.me)),
            Role::Syncing if self.own_journal => !self.live(now).any(|p| {
                p.role == Role::Standby || (p.role == Role::Syncing && more_recent(p, &self.me))
            }),
            _ => false,
        };
        if !go {
            return None;
        }
        let seen = self.peers.values().map(|p| p.said.term).max().unwrap_or(0);
        let term = self.me.term.max(seen) + 1;
        self.me.term = term;
        self.me.role = Role::Active;
        self.leader = None;
        self.own_journal = false;
        Some(Change::Activate { term })
    }

    /// True when an active was heard within the lease.
    fn active_live(&self, now: f64) -> bool {
        self.live(now)
            .any(|p| p.role == Role::Active && p.term >= self.me.term)
    }

    fn live(&self, now: f64) -> impl Iterator<Item = &Announce> {
        let lease = self.lease;
        self.peers
            .values()
            .filter(move |p| now - p.heard < lease)
            .map(|p| &p.said)
    }

    /// True when no other instance has been heard for a lease.
    pub fn alone(&self, now: f64) -> bool {
        self.live(now).next().is_none()
    }

    /// While active: the highest journal position a live standby of this
    /// term has applied (`None`: no standby is live, nothing to wait for).
    pub fn standby_has(&self, now: f64) -> Option<u64> {
        if self.me.role != Role::Active {
            return None;
        }
        self.live(now)
            .filter(|p| p.role == Role::Standby && p.term == self.me.term)
            .map(|p| p.seq)
            .max()
    }

    /// While active: the live instances catching up with this one, each with
    /// the position it has reached.
    pub fn syncing(&self, now: f64) -> Vec<(String, u64)> {
        if self.me.role != Role::Active {
            return Vec::new();
        }
        let mut v: Vec<(String, u64)> = self
            .live(now)
            .filter(|p| p.role == Role::Syncing && p.term == self.me.term)
            .map(|p| (p.name.clone(), p.seq))
            .collect();
        v.sort();
        v
    }

    /// The journal position the followed active announced last.
    pub fn leader_seq(&self) -> Option<u64> {
        let l = self.leader.as_ref()?;
        self.peers.get(l).map(|p| p.said.seq)
    }
}

/// Takeover order: lower rank, then name.
fn ranks_before(a: &Announce, b: &Announce) -> bool {
    (a.rank, &a.name) < (b.rank, &b.name)
}

/// Start-up order: the most recent journal (term, then sequence), then rank.
fn more_recent(a: &Announce, b: &Announce) -> bool {
    (a.term, a.seq) > (b.term, b.seq) || ((a.term, a.seq) == (b.term, b.seq) && ranks_before(a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn said(name: &str, term: u32, rank: i32, role: Role, seq: u64) -> Announce {
        Announce {
            name: name.into(),
            term,
            rank,
            role,
            seq,
        }
    }

    #[test]
    fn alone_an_instance_becomes_active_after_one_lease_of_silence() {
        let mut r = Roles::new("/a", 0, 0.5, 3, 10, 0.0);
        assert_eq!(r.tick(0.4), None);
        assert_eq!(r.tick(0.5), Some(Change::Activate { term: 4 }));
        assert_eq!(r.role(), Role::Active);
        assert_eq!(r.tick(5.0), None, "an active stays active");
    }

    #[test]
    fn an_instance_that_hears_an_active_at_start_follows_it_and_never_takes_over_incomplete() {
        let mut r = Roles::new("/b", 0, 0.5, 0, 0, 0.0);
        let c = r.heard(said("/a", 2, 1, Role::Active, 40), 0.1);
        assert_eq!(
            c,
            Some(Change::Follow {
                leader: "/a".into(),
                term: 2
            })
        );
        assert_eq!(r.role(), Role::Syncing);
        // the active goes silent before the copy is complete: no takeover
        assert_eq!(r.tick(5.0), None);
        r.complete();
        assert_eq!(r.role(), Role::Standby);
        assert_eq!(r.tick(5.0), Some(Change::Activate { term: 3 }));
    }

    #[test]
    fn a_standby_waits_for_the_lease_and_for_better_ranked_standbys() {
        let mut b = Roles::new("/b", 1, 0.5, 0, 0, 0.0);
        b.heard(said("/a", 1, 0, Role::Active, 5), 0.0);
        b.complete();
        b.heard(said("/a", 1, 0, Role::Active, 5), 0.3);
        b.heard(said("/c", 1, 0, Role::Standby, 5), 0.5);
        assert_eq!(b.tick(0.7), None, "the active was heard within the lease");
        assert_eq!(
            b.tick(0.9),
            None,
            "a live standby of a better rank goes first"
        );
        // the better standby is silent too: b goes
        assert_eq!(b.tick(1.0), Some(Change::Activate { term: 2 }));
    }

    #[test]
    fn a_higher_term_fences_the_active_and_a_better_rank_does_not_take_back() {
        let mut a = Roles::new("/a", 0, 0.5, 0, 0, 0.0);
        assert_eq!(a.tick(0.6), Some(Change::Activate { term: 1 }));
        // a link cut: b took term 2 meanwhile
        let c = a.heard(said("/b", 2, 1, Role::Active, 9), 6.0);
        assert_eq!(
            c,
            Some(Change::Follow {
                leader: "/b".into(),
                term: 2
            })
        );
        assert_eq!(a.role(), Role::Syncing);
        a.complete();
        // a (rank 0) stays standby while b (rank 1) is active
        a.heard(said("/b", 2, 1, Role::Active, 9), 6.2);
        assert_eq!(a.tick(6.4), None);
        assert_eq!(a.role(), Role::Standby);
    }

    #[test]
    fn two_actives_of_one_term_keep_the_better_ranked() {
        let mut b = Roles::new("/b", 1, 0.5, 0, 0, 0.0);
        assert_eq!(b.tick(0.5), Some(Change::Activate { term: 1 }));
        let c = b.heard(said("/a", 1, 0, Role::Active, 0), 0.6);
        assert!(matches!(c, Some(Change::Follow { .. })));
        let mut a = Roles::new("/a", 0, 0.5, 0, 0, 0.0);
        assert_eq!(a.tick(0.5), Some(Change::Activate { term: 1 }));
        assert_eq!(a.heard(said("/b", 1, 1, Role::Active, 0), 0.6), None);
        assert_eq!(a.role(), Role::Active);
    }

    #[test]
    fn at_start_the_most_recent_journal_goes_first() {
        let mut a = Roles::new("/a", 0, 0.5, 1, 10, 0.0);
        let mut b = Roles::new("/b", 1, 0.5, 2, 3, 0.0);
        a.heard(b.announce().clone(), 0.2);
        b.heard(a.announce().clone(), 0.2);
        assert_eq!(a.tick(0.6), None, "b's journal is of a later term");
        assert_eq!(b.tick(0.6), Some(Change::Activate { term: 3 }));
    }

    #[test]
    fn the_active_waits_only_for_live_standbys_of_its_term() {
        let mut a = Roles::new("/a", 0, 0.5, 0, 0, 0.0);
        a.tick(0.5);
        assert_eq!(a.standby_has(0.6), None);
        a.heard(said("/b", 1, 1, Role::Syncing, 3), 0.6);
        assert_eq!(a.standby_has(0.7), None);
        assert_eq!(a.syncing(0.7), vec![("/b".to_string(), 3)]);
        a.heard(said("/b", 1, 1, Role::Standby, 7), 0.8);
        assert_eq!(a.standby_has(0.9), Some(7));
        assert_eq!(
            a.standby_has(1.4),
            None,
            "silent for a lease: not waited for"
        );
    }
}
