//! The node's application layer: its behaviour on domain types, with no
//! middleware. [`App`] holds the fleet, the request queue and the window of
//! concurrent solves ([`solving`]), idempotence, coalition repair
//! ([`repairs`]), the journal's records ([`journal`]) and their replay
//! ([`restore`]), and says what to publish ([`Output`]). The ROS adapter
//! (`crate::ros`) converts messages to [`interface`] at the edge, feeds them and
//! timer ticks in, runs the [`Job`]s handed out on its solver threads, writes
//! the [`Record`]s handed out to the journal, and publishes the outputs in the
//! order given once their records are durable.
//!
//! The API, each call returning (or appending to `out`) what to publish:
//!
//! | call | what |
//! | --- | --- |
//! | [`App::robot`] | a robot's capabilities, battery or pose |
//! | [`App::request`] | a task request: journaled and queued (or `REJECTED` at the bound) |
//! | [`App::event`] | a task event: releases members, schedules repairs |
//! | [`App::start_work`] / [`App::done`] | hand out solves and waves' plans, take their results, commit in order ([`waves`]; [`App::start_next`] / [`App::solved`]: single solves only) |
//! | [`App::tick`] | the periodic check: staleness, repairs, retries |
//! | [`App::restore`] | replay a journal at start |
//! | [`App::status`] / [`App::snapshot`] | counts and every robot's state |
//!
//! Order of an answer's messages: nothing while the request is solved (the
//! candidates are a snapshot, not locked); at its commit the
//! answer first, then every member's `IDLE -> ALLOCATED` and
//! `ALLOCATED -> BUSY` (`ALLOCATED`: selected, the coalition being
//! committed); candidates not selected do not move. A revision likewise: the
//! revised assignment, then the transitions it made. The fleet state has
//! settled before any of these is handed out (a request that comes next
//! already sees the members `BUSY`); a subscriber to both topics must not
//! count on the transitions arriving before the answer (nor after: they are
//! separate topics).
//!
//! Idempotence: `ASSIGNED` and `INFEASIBLE` answers are stored by task id; a
//! later request with that id gets the stored answer again (its latest
//! revision) when it is the same request (header aside), and a `REJECTED`
//! naming `task_id` when it differs. A `REJECTED` answer is not stored (the
//! request changed nothing, so the id stays free), nor is an answer after a
//! solver failure. With a journal the stored answers survive restarts.
//!
//! A task event for a task still queued or being solved is kept and applied
//! right after that task is answered.
//!
//! # Coalition repair
//!
//! A coalition loses members when a member goes `OFFLINE` (silent for longer
//! than `stale_after_s`), or when a task event FAILED names some of them.
//! The node then looks for replacements among the idle candidates that
//! restore the task's requirements and constraints (a greedy cover and trim
//! over the remaining members and the idle robots, [`crate::core::repair`]),
//! and publishes the revised answer for the same task id with
//! `revision` one higher:
//!
//! - The lost member leaves the task. An `OFFLINE` member stays `OFFLINE`
//!   (a transition `OFFLINE -> OFFLINE` with the task id says that it left the
//!   task) and comes back `IDLE` when heard again; a member named by FAILED
//!   goes `IDLE` (as every release by a task event does) and is not a candidate
//!   for this repair.
//! - The added members go `IDLE -> ALLOCATED -> BUSY` (reason: the repair).
//! - `ASSIGNED`: the revised coalition covers the task again (possibly with no
//!   new member, when the remaining ones still cover it).
//! - `INFEASIBLE`: no repair exists; `robot_ids` are the members that remain
//!   (they stay `BUSY`: the operator decides with a task event), and `reason`
//!   says why. The node retries such a task every second while it is
//!   unrepaired and publishes the next revision only when a retry succeeds.
//!
//! A FAILED event without robot ids (the whole task failed) releases every
//! member and repairs nothing. Repairs run at the next tick, solves running
//! or not (nothing is locked; a solve whose selection a repair took is solved
//! again at its commit). A member that comes back before its repair runs
//! stays in the coalition.
//!
//! # Bounds
//!
//! Nothing a message brings grows without bound: requests beyond
//! `max_queued_requests` (waiting or being solved) are answered `REJECTED`
//! naming it; events for tasks still queued are kept up to
//! [`MAX_PENDING_EVENTS`]; events for unknown or finished tasks change
//! nothing and are not journaled; robots beyond [`MAX_ROBOTS`] are not
//! admitted; stored answers grow only with answered task ids (idempotence).
//!
//! # Journal and restart
//!
//! With [`App::enable_journal`], every change of the durable state
//! yields a [`Record`] ([`App::take_records`]): a request on receipt,
//! each answer (which consumes the oldest queued request with its task id),
//! each event with a known code, each revision, and marks of what has been
//! published. [`App::restore`] replays them through the same rules, so
//! after a restart the stored answers, the queue (requests received but not
//! answered, the ones being solved included), the pending events, the
//! coalitions and the unrepaired tasks are as they were. Telemetry is not
//! journaled: restored members are created as first seen at the restart, so
//! they show `BUSY` and, if they are not heard within `stale_after_s`, go
//! `OFFLINE` and are repaired like any lost member. After a restore that left
//! requests queued or tasks active, requests and repairs wait `stale_after_s`
//! (the fleet's capabilities, battery and pose come back meanwhile) before
//! they are served.
use std::collections::{BTreeSet, HashMap, VecDeque};

use log::warn;

use crate::core::fleet::Fleet;
use crate::core::model::Task;

mod events;
pub mod follow;
pub mod interface;
pub mod journal;
pub mod params;
mod preemption;
mod repairs;
pub mod request;
mod restore;
mod robots;
pub mod roles;
pub mod solving;
pub mod waves;

pub use follow::Follower;
pub use interface::{
    Answer, Counts, Done, Event, EventKind, Job, Output, Request, Status, Team, Wave, Work,
};
pub use journal::Record;
pub use params::Params;
pub use restore::Restored;
pub use robots::RobotUpdate;
pub use solving::{concurrency, pool_threads, solver_config};

/// Seconds between two retries of the repair of unrepaired tasks.
pub const REPAIR_RETRY_S: f64 = 1.0;

/// Most robots the fleet holds: a message from a robot not known yet is
/// dropped (counted, logged sparingly) once this many are, so robots
/// announced without end cannot grow the node's memory without bound. Ten
/// times the largest fleet the node is measured with.
pub const MAX_ROBOTS: usize = 100_000;

/// Most task events kept for tasks still queued or being solved (applied
/// once the task is answered); one more is dropped with a warning.
pub const MAX_PENDING_EVENTS: usize = 10_000;

/// A stored answer and what it answered.
struct Answered {
    request: Request,
    answer: Answer,
    /// The task the solve used (defaults filled in), for repairs.
    task: Option<Task>,
}

/// The node's state.
pub struct App {
    fleet: Fleet,
    /// Requests received, not taken into the window yet, in arrival order.
    queue: VecDeque<Request>,
    /// Requests taken (solving, solved, to decide), in arrival order.
    window: VecDeque<solving::Flight>,
    /// Solves running (requests in the window at `Stage::Solving`).
    running: usize,
    next_ticket: u64,
    /// Requests answered `REJECTED` for the queue bound.
    over_bound: u64,
    /// Selections found taken at their commit (each solved again).
    resolves: u64,
    /// Messages from robots not known yet, dropped because the fleet holds
    /// [`MAX_ROBOTS`] robots.
    robots_refused: u64,
    /// Events dropped because [`MAX_PENDING_EVENTS`] wait already.
    events_refused: u64,
    /// Every robot the fleet knows, in the order first heard of.
    ids: Vec<String>,
    answered: HashMap<String, Answered>,
    pending_events: Vec<Event>,
    params: Params,
    /// Records not yet taken (`None`: no journal).
    journal: Option<Vec<Record>>,
    next_seq: u64,
    published_mark: u64,
    repairs: Vec<repairs::PendingRepair>,
    unrepaired: BTreeSet<String>,
    last_retry: f64,
    hold_until: f64,
    replaying: bool,
    /// The time of the last call that gave one (for repairs made at a commit).
    now: f64,
    /// Requests queued so far (the planning window sees arrivals by it).
    received: u64,
    gather: Option<waves::Gather>,
    /// What records applied so far said to publish (a restore, a standby).
    followed: restore::Replay,
}

impl App {
    /// A node with no robots under the parameters `p`.
    pub fn new(p: &Params) -> App {
        App {
            fleet: Fleet::new(p.stale_after_s),
            queue: VecDeque::new(),
            window: VecDeque::new(),
            running: 0,
            next_ticket: 1,
            over_bound: 0,
            resolves: 0,
            robots_refused: 0,
            events_refused: 0,
            ids: Vec::new(),
            answered: HashMap::new(),
            pending_events: Vec::new(),
            params: p.clone(),
            journal: None,
            next_seq: 1,
            published_mark: 0,
            repairs: Vec::new(),
            unrepaired: BTreeSet::new(),
            last_retry: f64::NEG_INFINITY,
            hold_until: f64::NEG_INFINITY,
            replaying: false,
            now: 0.0,
            received: 0,
            gather: None,
            followed: restore::Replay::default(),
        }
    }

    /// The end of work handed out by [`App::start_work`]: committed as
    /// [`App::solved`] or [`App::planned`] does.
    pub fn done(&mut self, d: Done, out: &mut Vec<Output>) {
        match d {
            Done::Solved { ticket, result } => self.solved(ticket, result, out),
            Done::Planned { ticket, result } => self.planned(ticket, result, out),
        }
    }

    /// The fleet.
    pub fn fleet(&self) -> &Fleet {
        &self.fleet
    }

    /// Applies new parameters (staleness limit, feasibility weights of
    /// repairs; a solve takes its own snapshot in [`App::start_next`]).
    pub fn set_params(&mut self, p: &Params) {
        self.params = p.clone();
        self.fleet.set_stale_after(p.stale_after_s);
    }

    /// True while requests and repairs wait after a restore (see
    /// [`Restored::hold_until`]).
    pub fn is_holding(&self, now: f64) -> bool {
        now < self.hold_until
    }

    /// Tasks whose last revision found no repair (retried every
    /// [`REPAIR_RETRY_S`]).
    pub fn unrepaired(&self) -> Vec<String> {
        self.unrepaired.iter().cloned().collect()
    }

    /// The stored answer (latest revision) of `task_id`.
    pub fn stored_answer(&self, task_id: &str) -> Option<&Answer> {
        self.answered.get(task_id).map(|a| &a.answer)
    }

    /// Turns the journal on: from now on every change of the durable state
    /// yields a record (see [`App::take_records`]).
    pub fn enable_journal(&mut self) {
        if self.journal.is_none() {
            self.journal = Some(Vec::new());
        }
    }

    /// The records made since the last call, in order; they must be durable
    /// before the outputs made with them are published.
    pub fn take_records(&mut self) -> Vec<Record> {
        self.journal
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Every answer and revision whose record has a sequence number up to
    /// `upto` has been handed to the middleware (journaled as a mark).
    pub fn mark_published(&mut self, upto: u64) {
        if upto > self.published_mark {
            self.published_mark = upto;
            self.record(|seq| Record::Published { seq, upto });
        }
    }

    fn record(&mut self, make: impl FnOnce(u64) -> Record) {
        if self.replaying {
            return;
        }
        if let Some(j) = self.journal.as_mut() {
            let seq = self.next_seq;
            self.next_seq += 1;
            j.push(make(seq));
        }
    }

    /// The counts the fleet status reports, now.
    pub fn status(&self) -> Counts {
        let c = self.fleet.counts();
        let u = request::count;
        Counts {
            robots_known: u(c.robots_known),
            idle: u(c.idle),
            allocated: u(c.allocated),
            busy: u(c.busy),
            offline: u(c.offline),
            tasks_queued: u(self.queued()),
            tasks_active: u(c.tasks_active),
        }
    }
}

/// Up to eight ids, then how many more.
fn list(ids: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut s = ids
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if ids.len() > SHOWN {
        s.push_str(&format!(" and {} more", ids.len() - SHOWN));
    }
    s
}

/// Counts one more of something logged sparingly: true the first time and
/// every `every`-th time after (when it is to be logged).
pub fn count_and_log_now(count: &mut u64, every: u64) -> bool {
    *count += 1;
    *count == 1 || count.is_multiple_of(every)
}

/// Logs a refusal the first time and every `every`-th time after.
fn warn_sparingly(count: &mut u64, every: u64, message: impl FnOnce(u64) -> String) {
    if count_and_log_now(count, every) {
        warn!("{}", message(*count));
    }
}
