//! The node's behaviour without the middleware: the fleet, the request queue
//! and the window of concurrent solves ([`solving`]), idempotence, coalition
//! repair, the journal's records and their replay, and what to publish. The
//! event loop ([`super::node`]) feeds it messages and timer ticks, runs the
//! [`Job`]s it hands out on its solver threads, writes the [`Record`]s it
//! hands out to the journal, and publishes the [`Output`]s in the order given
//! once their records are durable.
//!
//! Order of an answer's messages: nothing while the request is solved (the
//! candidates are a snapshot, not locked); at its commit the
//! `CoalitionAssignment` first, then every member's `IDLE -> ALLOCATED` and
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
//! A `TaskEvent` for a task still queued or being solved is kept and applied
//! right after that task is answered.
//!
//! # Coalition repair
//!
//! A coalition loses members when a member goes `OFFLINE` (silent for longer
//! than `stale_after_s`), or when a `TaskEvent` FAILED names some of them.
//! The node then looks for replacements among the idle candidates that
//! restore the task's requirements and constraints (a greedy cover and trim
//! over the remaining members and the idle robots, [`crate::core::repair`]),
//! and publishes the revised `CoalitionAssignment` for the same task id with
//! `revision` one higher:
//!
//! - The lost member leaves the task. An `OFFLINE` member stays `OFFLINE`
//!   (a transition `OFFLINE -> OFFLINE` with the task id says that it left the
//!   task) and comes back `IDLE` when heard again; a member named by FAILED
//!   goes `IDLE` (as every `TaskEvent` release does) and is not a candidate
//!   for this repair.
//! - The added members go `IDLE -> ALLOCATED -> BUSY` (reason: the repair).
//! - `ASSIGNED`: the revised coalition covers the task again (possibly with no
//!   new member, when the remaining ones still cover it).
//! - `INFEASIBLE`: no repair exists; `robot_ids` are the members that remain
//!   (they stay `BUSY`: the operator decides with a `TaskEvent`), and `reason`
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
//! With [`Coordinator::enable_journal`], every change of the durable state
//! yields a [`Record`] ([`Coordinator::take_records`]): a request on receipt,
//! each answer (which consumes the oldest queued request with its task id),
//! each event with a known code, each revision, and marks of what has been
//! published. [`Coordinator::restore`] replays them through the same rules, so
//! after a restart the stored answers, the queue (requests received but not
//! answered, the ones being solved included), the pending events, the
//! coalitions and the unrepaired tasks are as they were. Telemetry is not
//! journaled: restored members are created as first seen at the restart, so
//! they show `BUSY` and, if they are not heard within `stale_after_s`, go
//! `OFFLINE` and are repaired like any lost member. After a restore that left
//! requests queued or tasks active, requests and repairs wait `stale_after_s`
//! (the fleet's capabilities, battery and pose come back meanwhile) before
//! they are served.
use std::collections::{BTreeSet, HashMap, HashSet, VecDeque};

use log::{debug, info, warn};

use crate::core::exact::ExactLimits;
use crate::core::fleet::{Capabilities, Fleet, RobotState, Transition};
use crate::core::model::{Robot, Task};
use crate::core::problem::FeasibilityWeights;
use crate::core::repair::repair;
use crate::core::solve::{PsoParams, SolverConfig};

use super::journal::Record;
use super::msgs::{
    CoalitionAssignment, FleetStatus, Header, RobotBattery, RobotCapabilities, RobotPose,
    RobotStateSnapshot, RobotStateTransition, SubTaskAssignment, TaskEvent, TaskRequest,
};
use super::params::Params;
use super::request::task_seed;

mod solving;
pub use solving::{concurrency, pool_threads};

/// Seconds between two retries of the repair of unrepaired tasks.
pub const REPAIR_RETRY_S: f64 = 1.0;

/// Most robots the fleet holds: a message from a robot not known yet is
/// dropped (counted, logged sparingly) once this many are, so robots
/// announced without end cannot grow the node's memory without bound. Ten
/// times the largest fleet the node is measured with.
pub const MAX_ROBOTS: usize = 100_000;

/// Most `TaskEvent`s kept for tasks still queued or being solved (applied
/// once the task is answered); one more is dropped with a warning.
pub const MAX_PENDING_EVENTS: usize = 10_000;

/// Something to publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// On `coalition/assignments`.
    Assignment(CoalitionAssignment),
    /// On `coalition/robot_states`.
    Transition(RobotStateTransition),
}

/// A solve to run off the event loop.
#[derive(Debug, Clone)]
pub struct Job {
    /// Which request in the window it is for (give it back to
    /// [`Coordinator::on_solved`]).
    pub ticket: u64,
    /// The task id.
    pub task_id: String,
    /// Solve of this request: 0 first, one more for each re-solve after a
    /// conflict.
    pub attempt: u32,
    /// The candidates: a snapshot of the idle fleet (not locked).
    pub robots: Vec<Robot>,
    /// The task.
    pub task: Task,
    /// The solver's configuration.
    pub cfg: SolverConfig,
}

/// What [`Coordinator::restore`] brought back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Restored {
    /// Records replayed.
    pub records: usize,
    /// Requests queued again (received but not answered before the stop).
    pub queued: usize,
    /// Tasks with members (or unrepaired) after the replay.
    pub active: usize,
    /// Robots that are members of a task again.
    pub members: usize,
    /// Answers and revisions that may not have been published before the
    /// stop (after the last publication mark).
    pub unpublished: usize,
    /// What to publish at start: the possibly unpublished answers in journal
    /// order, then the latest answer of every active task not among them.
    pub republish: Vec<CoalitionAssignment>,
    /// Requests and repairs wait until this time (s, the clock of `now`).
    pub hold_until: f64,
}

struct Answered {
    request: TaskRequest,
    answer: CoalitionAssignment,
    /// The task the solve used (defaults filled in), for repairs.
    task: Option<Task>,
}

/// A repair waiting to run.
#[derive(Debug, Clone)]
struct PendingRepair {
    task_id: String,
    /// Members that went OFFLINE (they leave the task if still offline when
    /// the repair runs).
    lost: Vec<String>,
    /// Members a FAILED event released (already out; no candidates for it).
    failed: Vec<String>,
    /// What happened, for the reason.
    cause: String,
}

/// The state code of a robot state in `RobotStateTransition`.
pub fn state_code(s: RobotState) -> u8 {
    match s {
        RobotState::Idle => RobotStateTransition::IDLE,
        RobotState::Allocated => RobotStateTransition::ALLOCATED,
        RobotState::Busy => RobotStateTransition::BUSY,
        RobotState::Offline => RobotStateTransition::OFFLINE,
    }
}

/// A domain transition as a message.
pub fn transition_msg(t: Transition) -> RobotStateTransition {
    RobotStateTransition {
        header: Header::now(),
        robot_id: t.robot_id,
        from_state: state_code(t.from),
        to_state: state_code(t.to),
        task_id: t.task_id,
        reason: t.reason,
    }
}

fn event_name(e: u8) -> Option<&'static str> {
    match e {
        TaskEvent::COMPLETED => Some("COMPLETED"),
        TaskEvent::FAILED => Some("FAILED"),
        TaskEvent::CANCELLED => Some("CANCELLED"),
        _ => None,
    }
}

/// `ASSIGNED`, `INFEASIBLE` or `REJECTED`.
pub fn status_name(s: u8) -> &'static str {
    match s {
        CoalitionAssignment::ASSIGNED => "ASSIGNED",
        CoalitionAssignment::INFEASIBLE => "INFEASIBLE",
        _ => "REJECTED",
    }
}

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

/// The solver configuration for `task_id` under the parameters `p`.
pub fn solver_config(p: &Params, task_id: &str) -> SolverConfig {
    SolverConfig {
        algorithm: p.algorithm,
        profile: p.profile,
        population: usize::try_from(p.population).unwrap_or(2),
        iterations: usize::try_from(p.iterations).unwrap_or(0),
        pso: PsoParams {
            w: p.w,
            c1: p.c1,
            c2: p.c2,
            alpha: p.alpha,
            beta: p.beta,
        },
        feasibility: FeasibilityWeights {
            w_t: p.feasibility_weight_t,
            w_c: p.feasibility_weight_c,
        },
        seed: task_seed(p.seed, task_id),
        filter: true,
        deadline: match u64::try_from(p.solve_budget_ms) {
            Ok(ms) if ms > 0 => Some(std::time::Duration::from_millis(ms)),
            _ => None,
        },
        threads: pool_threads(p),
        exact: ExactLimits {
            time: (p.exact_time_limit_s > 0.0)
                .then(|| std::time::Duration::from_secs_f64(p.exact_time_limit_s)),
            ..ExactLimits::default()
        },
        ..SolverConfig::default()
    }
}

/// The node's state.
pub struct Coordinator {
    fleet: Fleet,
    /// Requests received, not taken into the window yet, in arrival order.
    queue: VecDeque<TaskRequest>,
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
    pending_events: Vec<TaskEvent>,
    params: Params,
    /// Records not yet taken (`None`: no journal).
    journal: Option<Vec<Record>>,
    next_seq: u64,
    published_mark: u64,
    repairs: Vec<PendingRepair>,
    unrepaired: BTreeSet<String>,
    last_retry: f64,
    hold_until: f64,
    replaying: bool,
}

impl Coordinator {
    /// A node with no robots, whose robots go offline after `stale_after_s`,
    /// with the other parameters at their defaults.
    pub fn new(stale_after_s: f64) -> Coordinator {
        Coordinator::with_params(&Params {
            stale_after_s,
            ..Params::default()
        })
    }

    /// A node with no robots under the parameters `p`.
    pub fn with_params(p: &Params) -> Coordinator {
        Coordinator {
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
        }
    }

    /// The fleet.
    pub fn fleet(&self) -> &Fleet {
        &self.fleet
    }

    /// Changes the staleness limit.
    pub fn set_stale_after(&mut self, s: f64) {
        self.params.stale_after_s = s;
        self.fleet.set_stale_after(s);
    }

    /// Applies new parameters (staleness limit, feasibility weights of
    /// repairs; a solve takes its own snapshot in [`Coordinator::next_job`]).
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
    pub fn stored_answer(&self, task_id: &str) -> Option<&CoalitionAssignment> {
        self.answered.get(task_id).map(|a| &a.answer)
    }

    /// Turns the journal on: from now on every change of the durable state
    /// yields a record (see [`Coordinator::take_records`]).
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
    /// `upto` has been handed to DDS (journaled as a publication mark).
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

    /// `None` for a robot not known yet when the fleet is full
    /// ([`MAX_ROBOTS`]): its message is dropped. Otherwise `Some`, with the
    /// id when the robot is not known yet.
    fn admits(&mut self, robot_id: &str) -> Option<Option<String>> {
        if self.fleet.state(robot_id).is_some() {
            return Some(None);
        }
        if self.fleet.len() < MAX_ROBOTS {
            return Some(Some(robot_id.to_string()));
        }
        self.robots_refused += 1;
        if self.robots_refused == 1 || self.robots_refused.is_multiple_of(10_000) {
            warn!(
                "robot {robot_id:?}: message dropped, the fleet already holds {MAX_ROBOTS} robots (new robots refused so far: {} message(s))",
                self.robots_refused
            );
        }
        None
    }

    fn robot_update(r: Result<Option<Transition>, crate::core::fleet::Dropped>) -> Option<Output> {
        match r {
            Ok(t) => t.map(|t| Output::Transition(transition_msg(t))),
            Err(d) => {
                if d.first_for_robot {
                    warn!("{d} (further drops from this robot are only counted)");
                }
                None
            }
        }
    }

    /// A `RobotCapabilities` message at time `now` (s, monotonic).
    pub fn on_capabilities(&mut self, m: RobotCapabilities, now: f64) -> Option<Output> {
        let new = self.admits(&m.robot_id)?;
        let r = self.fleet.update_capabilities(
            Capabilities {
                robot_id: m.robot_id,
                sensing: m.sensing,
                actuating: m.actuating,
                speed: m.speed,
                cost: m.deployment_cost,
            },
            now,
        );
        self.note(new);
        Self::robot_update(r)
    }

    /// A `RobotBattery` message.
    pub fn on_battery(&mut self, m: RobotBattery, now: f64) -> Option<Output> {
        let new = self.admits(&m.robot_id)?;
        let r = self
            .fleet
            .update_battery(m.robot_id, f64::from(m.percentage), now);
        self.note(new);
        Self::robot_update(r)
    }

    /// A `RobotPose` message.
    pub fn on_pose(&mut self, m: RobotPose, now: f64) -> Option<Output> {
        let new = self.admits(&m.robot_id)?;
        let r = self
            .fleet
            .update_pose(m.robot_id, m.position.to_array(), now);
        self.note(new);
        Self::robot_update(r)
    }

    /// Remembers a robot the fleet did not know before this message, if the
    /// message made it known.
    fn note(&mut self, new: Option<String>) {
        if let Some(id) = new {
            if self.fleet.len() > self.ids.len() {
                self.ids.push(id);
            }
        }
    }

    /// Every known robot's current state, sorted by id, in chunks of at most
    /// `chunk` robots (at least one chunk), numbered `number`.
    pub fn snapshot(&self, number: u32, chunk: usize) -> Vec<RobotStateSnapshot> {
        let mut ids: Vec<&String> = self.ids.iter().collect();
        ids.sort();
        let u = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        let parts: Vec<&[&String]> = if ids.is_empty() {
            vec![&[]]
        } else {
            ids.chunks(chunk.max(1)).collect()
        };
        let header = Header::now();
        parts
            .iter()
            .enumerate()
            .map(|(k, part)| RobotStateSnapshot {
                header: header.clone(),
                snapshot: number,
                chunk: u(k),
                chunks: u(parts.len()),
                robots: u(ids.len()),
                robot_ids: part.iter().map(|id| (*id).clone()).collect(),
                states: part
                    .iter()
                    .map(|id| {
                        self.fleet
                            .state(id)
                            .map_or(RobotStateTransition::IDLE, state_code)
                    })
                    .collect(),
                task_ids: part
                    .iter()
                    .map(|id| self.fleet.task_of(id).unwrap_or("").to_string())
                    .collect(),
            })
            .collect()
    }

    /// A `TaskEvent`: releases the named members (or all) of its task; a
    /// FAILED naming members also schedules a repair of the task.
    pub fn on_event(&mut self, m: TaskEvent, out: &mut Vec<Output>) {
        let Some(what) = event_name(m.event) else {
            warn!(
                "task event for {:?} ignored: event {} is not COMPLETED (0), FAILED (1) or CANCELLED (2)",
                m.task_id, m.event
            );
            return;
        };
        let pending = self.is_pending(&m.task_id);
        let known = pending
            || self.fleet.is_active(&m.task_id)
            || self.unrepaired.contains(&m.task_id)
            || self.repairs.iter().any(|r| r.task_id == m.task_id);
        if !known {
            // Nothing to change: not journaled, so events for unknown tasks
            // cannot grow the journal.
            debug!(
                "task {:?} {what}: unknown or finished task, ignored",
                m.task_id
            );
            return;
        }
        if pending && self.pending_events.len() >= MAX_PENDING_EVENTS {
            self.events_refused += 1;
            if self.events_refused == 1 || self.events_refused.is_multiple_of(1000) {
                warn!(
                    "task {:?} {what} dropped: {MAX_PENDING_EVENTS} events already wait for their tasks to be answered ({} dropped so far)",
                    m.task_id, self.events_refused
                );
            }
            return;
        }
        self.record(|seq| Record::Event {
            seq,
            task_id: m.task_id.clone(),
            event: m.event,
            robot_ids: m.robot_ids.clone(),
            msg: m.clone(),
        });
        if pending {
            info!(
                "task {:?} {what} before it was answered: applied once it is",
                m.task_id
            );
            self.pending_events.push(m);
            return;
        }
        if !self.fleet.is_active(&m.task_id) {
            // A FAILED that names robots which are no longer members changes nothing:
            // in particular it must not cancel the repair an earlier FAILED queued
            // (that repair publishes the revision that says where the task stands).
            let names_non_members = m.event == TaskEvent::FAILED && !m.robot_ids.is_empty();
            if !names_non_members && self.close(&m.task_id) {
                info!(
                    "task {:?} {what}: the task had no members left; it is closed (no more repairs)",
                    m.task_id
                );
            } else {
                info!(
                    "task {:?} {what}: the task has no members, nothing to release",
                    m.task_id
                );
            }
            return;
        }
        let ids = if m.robot_ids.is_empty() {
            None
        } else {
            Some(m.robot_ids.as_slice())
        };
        let before = self.fleet.members(&m.task_id);
        let reason = format!("task {} {what}", m.task_id);
        let released = self.fleet.release(&m.task_id, ids, &reason);
        let after = self.fleet.members(&m.task_id);
        let removed: Vec<String> = before.into_iter().filter(|r| !after.contains(r)).collect();
        info!(
            "task {:?} {what}: {} member(s) released, {} still busy in it",
            m.task_id,
            removed.len(),
            after.len()
        );
        out.extend(
            released
                .into_iter()
                .map(|t| Output::Transition(transition_msg(t))),
        );
        if m.event == TaskEvent::FAILED && !m.robot_ids.is_empty() && !removed.is_empty() {
            let cause = format!("TaskEvent FAILED named {}", list(&removed));
            self.queue_repair(&m.task_id, Vec::new(), removed, cause);
        } else if after.is_empty() {
            self.close(&m.task_id);
        }
    }

    /// Ends the repairs of a task without members; true if it was unrepaired
    /// or had a repair waiting.
    fn close(&mut self, task_id: &str) -> bool {
        let n = self.repairs.len();
        self.repairs.retain(|r| r.task_id != task_id);
        self.unrepaired.remove(task_id) || self.repairs.len() != n
    }

    fn queue_repair(
        &mut self,
        task_id: &str,
        lost: Vec<String>,
        failed: Vec<String>,
        cause: String,
    ) {
        if let Some(p) = self.repairs.iter_mut().find(|p| p.task_id == task_id) {
            p.lost.extend(lost);
            p.failed.extend(failed);
            p.cause = format!("{}; {cause}", p.cause);
        } else {
            self.repairs.push(PendingRepair {
                task_id: task_id.to_string(),
                lost,
                failed,
                cause,
            });
        }
    }

    /// The periodic check: robots silent for too long go offline; members
    /// that did are repaired (unless a solve runs or a restore holds), and
    /// unrepaired tasks are retried every [`REPAIR_RETRY_S`].
    pub fn tick(&mut self, now: f64, out: &mut Vec<Output>) {
        let stale = self.fleet.check_stale(now);
        if !stale.is_empty() {
            info!(
                "{} robot(s) went OFFLINE (silent on battery and pose)",
                stale.len()
            );
        }
        for t in &stale {
            if t.from == RobotState::Busy && !t.task_id.is_empty() {
                let cause = format!("{} went OFFLINE ({})", t.robot_id, t.reason);
                self.queue_repair(&t.task_id, vec![t.robot_id.clone()], Vec::new(), cause);
            }
        }
        out.extend(
            stale
                .into_iter()
                .map(|t| Output::Transition(transition_msg(t))),
        );
        self.run_repairs(now, out);
    }

    fn run_repairs(&mut self, now: f64, out: &mut Vec<Output>) {
        if self.is_holding(now) || self.replaying {
            return;
        }
        let done: HashSet<String> = self.repairs.iter().map(|r| r.task_id.clone()).collect();
        for r in std::mem::take(&mut self.repairs) {
            self.repair_task(r, now, false, out);
        }
        if !self.unrepaired.is_empty() && now - self.last_retry >= REPAIR_RETRY_S {
            self.last_retry = now;
            let retry: Vec<String> = self
                .unrepaired
                .iter()
                .filter(|t| !done.contains(*t))
                .cloned()
                .collect();
            for task_id in retry {
                let r = PendingRepair {
                    task_id,
                    lost: Vec::new(),
                    failed: Vec::new(),
                    cause: "retry of an unrepaired coalition".into(),
                };
                self.repair_task(r, now, true, out);
            }
        }
    }

    /// A member without full data (restored, not heard yet) as the repair
    /// sees it: no capabilities, at the target.
    fn placeholder(id: &str, task: &Task) -> Robot {
        let (r, d) = task
            .subtasks
            .first()
            .map(|s| (s.sensing.len(), s.actuating.len()))
            .unwrap_or((0, 0));
        Robot {
            id: id.to_string(),
            sensing: vec![0.0; r],
            actuating: vec![0.0; d],
            battery: 0.0,
            speed: 1.0,
            cost: 0.0,
            position: task.target,
        }
    }

    fn repair_task(&mut self, p: PendingRepair, now: f64, retry: bool, out: &mut Vec<Output>) {
        let task_id = p.task_id.clone();
        let Some(entry) = self.answered.get(&task_id) else {
            return;
        };
        let revisable =
            entry.answer.status == CoalitionAssignment::ASSIGNED || entry.answer.revision > 0;
        let (Some(task), true) = (entry.task.clone(), revisable) else {
            return;
        };
        let revision = entry.answer.revision.saturating_add(1);
        let members_now = self.fleet.members(&task_id);
        let mut lost: Vec<String> = p
            .lost
            .iter()
            .filter(|id| members_now.contains(id) && !self.fleet.is_online(id))
            .cloned()
            .collect();
        lost.sort();
        lost.dedup();
        if lost.is_empty() && p.failed.is_empty() && !retry {
            debug!(
                "task {task_id:?}: the lost member(s) came back before the repair; nothing to do"
            );
            return;
        }
        let mut transitions: Vec<Transition> = Vec::new();
        if !lost.is_empty() {
            let why = format!("left task {task_id}: {}", p.cause);
            transitions.extend(self.fleet.release(&task_id, Some(&lost), &why));
            for id in &lost {
                transitions.push(Transition {
                    robot_id: id.clone(),
                    from: RobotState::Offline,
                    to: RobotState::Offline,
                    task_id: task_id.clone(),
                    reason: why.clone(),
                });
            }
        }
        let mut removed: Vec<String> = lost.iter().chain(p.failed.iter()).cloned().collect();
        removed.sort();
        removed.dedup();
        let kept_ids = self.fleet.members(&task_id);
        let kept: Vec<Robot> = kept_ids
            .iter()
            .map(|id| {
                self.fleet
                    .robot(id)
                    .unwrap_or_else(|| Self::placeholder(id, &task))
            })
            .collect();
        let excluded: HashSet<&String> = removed.iter().collect();
        let idle: Vec<Robot> = self
            .fleet
            .candidates(task.min_battery, now)
            .into_iter()
            .filter(|r| !excluded.contains(&r.id))
            .collect();
        let weights = FeasibilityWeights {
            w_t: self.params.feasibility_weight_t,
            w_c: self.params.feasibility_weight_c,
        };
        let left = if removed.is_empty() {
            String::new()
        } else {
            format!("; {} left the coalition", list(&removed))
        };
        // The team each remaining member served (coverage `subtasks`: kept).
        let kept_teams: Vec<Option<usize>> = match self.answered.get(&task_id) {
            Some(e) => kept_ids
                .iter()
                .map(|id| {
                    e.answer
                        .subtasks
                        .iter()
                        .position(|s| s.robot_ids.contains(id))
                })
                .collect(),
            None => Vec::new(),
        };
        let (answer, added) = match repair(&kept, &kept_teams, &idle, &task, weights) {
            Ok(r) => {
                if !r.added.is_empty() {
                    let why = format!("replacement in the coalition for task {task_id} (repair)");
                    for mut t in self.fleet.lock(&r.added, &task_id) {
                        t.reason = why.clone();
                        transitions.push(t);
                    }
                    for mut t in self.fleet.assign(&task_id, &r.added) {
                        t.reason = why.clone();
                        transitions.push(t);
                    }
                }
                let what = if r.added.is_empty() {
                    "the remaining members still cover the task".to_string()
                } else {
                    format!(
                        "added {} (greedy cover and trim over {} idle candidates)",
                        list(&r.added),
                        r.candidates
                    )
                };
                self.unrepaired.remove(&task_id);
                let a = CoalitionAssignment {
                    header: Header::now(),
                    task_id: task_id.clone(),
                    status: CoalitionAssignment::ASSIGNED,
                    reason: format!("revision {revision}: {}{left}; {what}", p.cause),
                    robot_count: u32::try_from(r.members.len()).unwrap_or(u32::MAX),
                    robot_ids: r.members,
                    subtasks: r
                        .subtasks
                        .into_iter()
                        .map(|s| {
                            let mut robot_ids = s.robots;
                            robot_ids.sort();
                            SubTaskAssignment {
                                name: s.name,
                                robot_ids,
                                covered: s.covered,
                            }
                        })
                        .collect(),
                    time: r.point[0],
                    cost: r.point[1],
                    candidates: u32::try_from(r.candidates).unwrap_or(u32::MAX),
                    front_size: 1,
                    solve_seconds: r.seconds,
                    algorithm: "repair".into(),
                    revision,
                };
                (a, r.added)
            }
            Err(e) => {
                if retry {
                    debug!("task {task_id:?}: still no repair: {}", e.reason);
                    return;
                }
                self.unrepaired.insert(task_id.clone());
                let a = CoalitionAssignment {
                    header: Header::now(),
                    task_id: task_id.clone(),
                    status: CoalitionAssignment::INFEASIBLE,
                    reason: format!(
                        "revision {revision}: {}{left}; no repair: {}; the {} remaining member(s) stay BUSY in the task until a TaskEvent releases them, and the repair is retried every {REPAIR_RETRY_S} s",
                        p.cause,
                        e.reason,
                        kept_ids.len()
                    ),
                    robot_count: u32::try_from(kept_ids.len()).unwrap_or(u32::MAX),
                    robot_ids: kept_ids.clone(),
                    candidates: u32::try_from(e.candidates).unwrap_or(u32::MAX),
                    algorithm: "repair".into(),
                    revision,
                    ..CoalitionAssignment::default()
                };
                (a, Vec::new())
            }
        };
        match answer.status {
            CoalitionAssignment::ASSIGNED => info!(
                "task {task_id:?}: revision {revision} ASSIGNED {} robot(s): {}",
                answer.robot_count, answer.reason
            ),
            _ => warn!(
                "task {task_id:?}: revision {revision} INFEASIBLE: {}",
                answer.reason
            ),
        }
        let members = answer.robot_ids.clone();
        self.record(|seq| Record::Revision {
            seq,
            task_id: task_id.clone(),
            status: status_name(answer.status).to_string(),
            revision,
            removed,
            added,
            members,
            msg: answer.clone(),
        });
        if let Some(e) = self.answered.get_mut(&task_id) {
            e.answer = answer.clone();
        }
        out.push(Output::Assignment(answer));
        out.extend(
            transitions
                .into_iter()
                .map(|t| Output::Transition(transition_msg(t))),
        );
    }

    /// The `FleetStatus` now.
    pub fn status(&self) -> FleetStatus {
        let c = self.fleet.counts();
        let u = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        FleetStatus {
            header: Header::now(),
            robots_known: u(c.robots_known),
            idle: u(c.idle),
            allocated: u(c.allocated),
            busy: u(c.busy),
            offline: u(c.offline),
            tasks_queued: u(self.queued()),
            tasks_active: u(c.tasks_active),
        }
    }

    fn answer(
        &mut self,
        req: &TaskRequest,
        a: CoalitionAssignment,
        store: bool,
        task: Option<Task>,
        members: Vec<String>,
        out: &mut Vec<Output>,
    ) {
        match a.status {
            CoalitionAssignment::ASSIGNED => info!(
                "task {:?}: ASSIGNED {} robot(s) {:?} (time {:.1} s, cost {:.2}) from {} candidates, front {}, {} in {:.3} s",
                a.task_id,
                a.robot_count,
                a.robot_ids.iter().take(8).collect::<Vec<_>>(),
                a.time,
                a.cost,
                a.candidates,
                a.front_size,
                a.algorithm,
                a.solve_seconds
            ),
            s => info!("task {:?}: {}: {}", a.task_id, status_name(s), a.reason),
        }
        self.record(|seq| Record::Answer {
            seq,
            task_id: a.task_id.clone(),
            status: status_name(a.status).to_string(),
            revision: a.revision,
            stored: store,
            members,
            task: task.clone(),
            msg: a.clone(),
        });
        if store {
            self.answered.insert(
                a.task_id.clone(),
                Answered {
                    request: req.clone(),
                    answer: a.clone(),
                    task,
                },
            );
        }
        out.push(Output::Assignment(a));
    }

    fn apply_pending(&mut self, task_id: &str, out: &mut Vec<Output>) {
        if self.pending_events.is_empty() {
            return;
        }
        if self.is_pending(task_id) {
            return;
        }
        let (now, later): (Vec<TaskEvent>, Vec<TaskEvent>) =
            std::mem::take(&mut self.pending_events)
                .into_iter()
                .partition(|e| e.task_id == task_id);
        self.pending_events = later;
        for e in now {
            self.on_event(e, out);
        }
    }

    /// Replays a journal's records (see the module documentation) into this
    /// coordinator, which must be new; `now` is the time of the restart on
    /// the clock later calls use. Returns what was restored, with the
    /// answers to publish again at start.
    pub fn restore(&mut self, records: Vec<Record>, now: f64) -> Restored {
        self.replaying = true;
        let mut sink = Vec::new();
        let n = records.len();
        let mut seen: Vec<(u64, CoalitionAssignment)> = Vec::new();
        let mut watermark = 0u64;
        let mut max_seq = 0u64;
        for r in records {
            max_seq = max_seq.max(r.seq());
            match r {
                Record::Request { msg, .. } => self.queue.push_back(msg),
                Record::Answer {
                    seq,
                    task_id,
                    stored,
                    members,
                    task,
                    msg,
                    ..
                } => {
                    let request = match self.queue.iter().position(|q| q.task_id == task_id) {
                        Some(i) => self.queue.remove(i),
                        None => {
                            warn!("journal: answer #{seq} for {task_id:?} without a queued request (ignored for idempotence)");
                            None
                        }
                    };
                    if let (true, Some(request)) = (stored, request) {
                        self.answered.insert(
                            task_id.clone(),
                            Answered {
                                request,
                                answer: msg.clone(),
                                task,
                            },
                        );
                    }
                    for m in &members {
                        if !self.fleet.restore_member(&task_id, m, now) {
                            warn!("journal: {m:?} already belongs to another task; not restored as a member of {task_id:?}");
                        }
                    }
                    seen.push((seq, msg));
                    self.apply_pending(&task_id, &mut sink);
                }
                Record::Event { msg, .. } => self.on_event(msg, &mut sink),
                Record::Revision {
                    seq,
                    task_id,
                    removed,
                    added,
                    msg,
                    ..
                } => {
                    self.fleet.release(&task_id, Some(&removed), "restored");
                    for m in &added {
                        if !self.fleet.restore_member(&task_id, m, now) {
                            warn!("journal: {m:?} already belongs to another task; not restored as a member of {task_id:?}");
                        }
                    }
                    self.repairs.retain(|p| p.task_id != task_id);
                    if msg.status == CoalitionAssignment::ASSIGNED {
                        self.unrepaired.remove(&task_id);
                    } else {
                        self.unrepaired.insert(task_id.clone());
                    }
                    if let Some(e) = self.answered.get_mut(&task_id) {
                        e.answer = msg.clone();
                    }
                    seen.push((seq, msg));
                }
                Record::Published { upto, .. } => watermark = watermark.max(upto),
            }
        }
        // Keep only the memberships: releases during the replay left robots
        // known without any data, which the live fleet must not count.
        let memberships = self.fleet.memberships();
        self.fleet = Fleet::new(self.params.stale_after_s);
        self.ids = memberships
            .iter()
            .flat_map(|(_, ids)| ids.iter().cloned())
            .collect();
        let mut members = 0;
        for (task, ids) in &memberships {
            for id in ids {
                if self.fleet.restore_member(task, id, now) {
                    members += 1;
                }
            }
        }
        self.next_seq = self.next_seq.max(max_seq + 1);
        self.published_mark = watermark;
        self.replaying = false;
        let mut republish: Vec<CoalitionAssignment> = seen
            .into_iter()
            .filter(|(s, _)| *s > watermark)
            .map(|(_, a)| a)
            .collect();
        let unpublished = republish.len();
        let mut active: Vec<&String> = self
            .answered
            .keys()
            .filter(|t| self.fleet.is_active(t) || self.unrepaired.contains(*t))
            .collect();
        active.sort();
        let n_active = active.len();
        for t in active {
            if let Some(e) = self.answered.get(t) {
                if !republish.contains(&e.answer) {
                    republish.push(e.answer.clone());
                }
            }
        }
        if !self.queue.is_empty() || n_active > 0 || !self.repairs.is_empty() {
            self.hold_until = now + self.params.stale_after_s;
        }
        self.last_retry = now;
        Restored {
            records: n,
            queued: self.queue.len(),
            active: n_active,
            members,
            unpublished,
            republish,
            hold_until: self.hold_until,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::solve::{default_threads, Algorithm, Outcome, Profile};
    use crate::ros::msgs::{LocationalConstraint, Point, SubTask};

    /// `n` robots, each with one unit of every kind, battery 0.9, at x = i.
    fn coord(n: usize) -> Coordinator {
        let mut c = Coordinator::new(5.0);
        for i in 0..n {
            let id = format!("r{i:02}");
            c.on_capabilities(
                RobotCapabilities {
                    robot_id: id.clone(),
                    sensing: vec![1.0, 1.0],
                    actuating: vec![1.0],
                    speed: 1.0,
                    deployment_cost: 1.0 + i as f64,
                    ..RobotCapabilities::default()
                },
                0.0,
            );
            c.on_battery(
                RobotBattery {
                    robot_id: id.clone(),
                    percentage: 0.9,
                    ..RobotBattery::default()
                },
                0.0,
            );
            c.on_pose(
                RobotPose {
                    robot_id: id,
                    position: Point {
                        x: i as f64,
                        y: 0.0,
                        z: 0.0,
                    },
                    ..RobotPose::default()
                },
                0.0,
            );
        }
        c
    }

    fn request(id: &str, need: f64) -> TaskRequest {
        TaskRequest {
            task_id: id.into(),
            target: Point::default(),
            subtasks: vec![SubTask {
                name: "s".into(),
                sensing: vec![need, 0.0],
                actuating: vec![0.0],
            }],
            locational_constraints: vec![LocationalConstraint::default()],
            min_battery: -1.0,
            ..TaskRequest::default()
        }
    }

    fn params() -> Params {
        Params {
            population: 20,
            iterations: 10,
            concurrent_solves: 1,
            ..Params::default()
        }
    }

    fn assignments(out: &[Output]) -> Vec<&CoalitionAssignment> {
        out.iter()
            .filter_map(|o| match o {
                Output::Assignment(a) => Some(a),
                _ => None,
            })
            .collect()
    }

    fn transitions(out: &[Output]) -> Vec<&RobotStateTransition> {
        out.iter()
            .filter_map(|o| match o {
                Output::Transition(t) => Some(t),
                _ => None,
            })
            .collect()
    }

    fn run(c: &mut Coordinator, out: &mut Vec<Output>) {
        while let Some(job) = c.next_job(&params(), 0.0, out) {
            let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
            c.on_solved(job.ticket, Ok(o), out);
        }
    }

    #[test]
    fn no_fleet_is_infeasible_and_rejects_name_fields() {
        let mut c = Coordinator::new(5.0);
        let mut out = Vec::new();
        c.on_request(request("t0", 1.0));
        c.on_request(TaskRequest::default());
        assert!(c.next_job(&params(), 0.0, &mut out).is_none());
        let a = assignments(&out);
        assert_eq!(a[0].status, CoalitionAssignment::INFEASIBLE);
        assert!(a[0].reason.contains("no robots known"), "{}", a[0].reason);
        assert_eq!(a[1].status, CoalitionAssignment::REJECTED);
        assert!(a[1].reason.starts_with("task_id"), "{}", a[1].reason);
    }

    #[test]
    fn solve_then_commit_moves_only_the_members() {
        let mut c = coord(6);
        let mut out = Vec::new();
        c.on_request(request("t1", 2.0));
        assert_eq!(c.status().tasks_queued, 1);
        let job = c.next_job(&params(), 0.0, &mut out).unwrap();
        assert_eq!(job.robots.len(), 6);
        assert!(out.is_empty(), "candidates are not locked: no transition");
        assert_eq!((c.status().allocated, c.status().idle), (0, 6));
        // one solve at a time with concurrent_solves 1
        c.on_request(request("t2", 1.0));
        assert!(c.next_job(&params(), 0.0, &mut out).is_none());
        let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
        c.on_solved(job.ticket, Ok(o), &mut out);
        let a = assignments(&out)[0].clone();
        assert_eq!(a.status, CoalitionAssignment::ASSIGNED, "{}", a.reason);
        assert!(a.robot_count >= 2);
        let mut sorted = a.robot_ids.clone();
        sorted.sort();
        assert_eq!(a.robot_ids, sorted);
        // order: the assignment, then each member's IDLE -> ALLOCATED, then
        // ALLOCATED -> BUSY; nobody else moves
        let n = a.robot_count as usize;
        assert_eq!(out.len(), 1 + 2 * n);
        assert!(matches!(&out[0], Output::Assignment(x) if *x == a));
        for id in &a.robot_ids {
            assert_eq!(
                moves(&out, id),
                vec![(S::IDLE, S::ALLOCATED), (S::ALLOCATED, S::BUSY)]
            );
        }
        assert!(transitions(&out).iter().all(|t| t.task_id == "t1"));
        let s = c.status();
        assert_eq!(
            (s.busy, s.idle, s.allocated, s.tasks_active, s.tasks_queued),
            (a.robot_count, 6 - a.robot_count, 0, 1, 1)
        );
        // t2 gets only the idle ones: never two coalitions
        out.clear();
        run(&mut c, &mut out);
        let b = assignments(&out)[0].clone();
        assert!(b.robot_ids.iter().all(|id| !a.robot_ids.contains(id)));
        // release t1 with an event
        out.clear();
        c.on_event(
            TaskEvent {
                task_id: "t1".into(),
                event: TaskEvent::COMPLETED,
                ..TaskEvent::default()
            },
            &mut out,
        );
        assert_eq!(transitions(&out).len(), a.robot_count as usize);
        assert!(transitions(&out)
            .iter()
            .all(|t| t.to_state == RobotStateTransition::IDLE && t.task_id == "t1"));
    }

    fn concurrent(n: i64) -> Params {
        Params {
            concurrent_solves: n,
            ..params()
        }
    }

    /// Starts what `p` allows, returning the jobs.
    fn start_all(c: &mut Coordinator, p: &Params, out: &mut Vec<Output>) -> Vec<Job> {
        let mut jobs = Vec::new();
        c.start_next(p, 0.0, out, |j| jobs.push(j));
        jobs
    }

    fn solve_job(j: &Job) -> Outcome {
        crate::core::solve::solve(&j.robots, &j.task, &j.cfg)
    }

    #[test]
    fn several_solves_at_once_commit_in_arrival_order() {
        let mut c = coord(12);
        let mut out = Vec::new();
        for k in 0..3 {
            let mut r = request(&format!("t{k}"), 1.0);
            r.target.x = 4.0 * k as f64;
            c.on_request(r);
        }
        c.on_request(request("bad", f64::NAN));
        let p = concurrent(2);
        let jobs = start_all(&mut c, &p, &mut out);
        assert_eq!(jobs.len(), 2, "concurrent_solves 2");
        assert!(jobs
            .iter()
            .all(|j| j.robots.len() == 12 && j.cfg.threads == 1));
        assert_eq!((c.solving(), c.status().tasks_queued), (2, 4));
        assert!(out.is_empty());
        // The second ends first: held until the first is committed.
        c.on_solved(jobs[1].ticket, Ok(solve_job(&jobs[1])), &mut out);
        assert!(out.is_empty(), "t1 waits for t0");
        let more = start_all(&mut c, &p, &mut out);
        assert_eq!(more.len(), 1, "t2 starts in the freed slot");
        c.on_solved(jobs[0].ticket, Ok(solve_job(&jobs[0])), &mut out);
        let ids: Vec<&str> = assignments(&out)
            .iter()
            .map(|a| a.task_id.as_str())
            .collect();
        assert_eq!(ids, vec!["t0", "t1"]);
        c.on_solved(more[0].ticket, Ok(solve_job(&more[0])), &mut out);
        assert!(start_all(&mut c, &p, &mut out).is_empty());
        let a = assignments(&out);
        let ids: Vec<&str> = a.iter().map(|a| a.task_id.as_str()).collect();
        assert_eq!(ids, vec!["t0", "t1", "t2", "bad"], "arrival order");
        assert_eq!(a[3].status, CoalitionAssignment::REJECTED);
        let mut owner = HashSet::new();
        for x in &a[..3] {
            assert_eq!(x.status, CoalitionAssignment::ASSIGNED, "{}", x.reason);
            for id in &x.robot_ids {
                assert!(owner.insert(id.clone()), "{id} in two coalitions");
            }
        }
        assert_eq!(c.status().tasks_queued, 0);
        assert_eq!(c.status().busy as usize, owner.len());
    }

    #[test]
    fn a_selection_taken_by_an_earlier_commit_is_solved_again() {
        let mut c = coord(6);
        let mut out = Vec::new();
        // The same task twice under two ids: the same best coalition.
        c.on_request(request("first", 2.0));
        c.on_request(request("second", 2.0));
        let p = concurrent(2);
        let jobs = start_all(&mut c, &p, &mut out);
        assert_eq!(jobs.len(), 2);
        let second = solve_job(&jobs[1]);
        let first = solve_job(&jobs[0]);
        assert_eq!(
            first.selected, second.selected,
            "both picked the same robots"
        );
        c.on_solved(jobs[1].ticket, Ok(second), &mut out);
        c.on_solved(jobs[0].ticket, Ok(first), &mut out);
        let a = assignments(&out);
        assert_eq!(a.len(), 1, "only the first is committed");
        let taken = a[0].robot_ids.clone();
        // The second is solved again on the fleet left, at the front.
        let again = start_all(&mut c, &p, &mut out);
        assert_eq!(again.len(), 1);
        assert_eq!((again[0].task_id.as_str(), again[0].attempt), ("second", 1));
        assert_eq!(again[0].robots.len(), 6 - taken.len());
        assert!(again[0].robots.iter().all(|r| !taken.contains(&r.id)));
        c.on_solved(again[0].ticket, Ok(solve_job(&again[0])), &mut out);
        let a = assignments(&out);
        assert_eq!(a.len(), 2);
        assert_eq!(
            a[1].status,
            CoalitionAssignment::ASSIGNED,
            "{}",
            a[1].reason
        );
        assert!(a[1].robot_ids.iter().all(|id| !taken.contains(id)));
        assert_eq!(c.fleet().members("first"), taken);
    }

    #[test]
    fn a_request_beyond_the_bound_is_rejected_and_changes_nothing() {
        let mut c = coord(4);
        c.enable_journal();
        let p = Params {
            max_queued_requests: 2,
            ..params()
        };
        c.set_params(&p);
        assert!(c.on_request(request("a", 1.0)).is_none());
        assert!(c.on_request(request("b", 1.0)).is_none());
        let records = c.take_records().len();
        let before = c.status();
        let Some(Output::Assignment(r)) = c.on_request(request("c", 1.0)) else {
            panic!("no answer beyond the bound");
        };
        assert_eq!(r.status, CoalitionAssignment::REJECTED);
        assert!(r.reason.starts_with("max_queued_requests"), "{}", r.reason);
        assert!(r.reason.contains("= 2"), "{}", r.reason);
        assert_eq!(records, 2);
        assert!(c.take_records().is_empty(), "not journaled");
        let after = c.status();
        assert_eq!(
            (after.tasks_queued, after.idle),
            (before.tasks_queued, before.idle)
        );
        // Room again once one is answered: the same id is accepted then.
        let mut out = Vec::new();
        run(&mut c, &mut out);
        assert_eq!(assignments(&out).len(), 2);
        assert!(c.on_request(request("c", 1.0)).is_none());
    }

    #[test]
    fn robots_beyond_the_bound_and_events_for_unknown_tasks_leave_no_trace() {
        let mut c = Coordinator::new(5.0);
        c.enable_journal();
        for i in 0..MAX_ROBOTS {
            c.on_battery(
                RobotBattery {
                    robot_id: format!("r{i}"),
                    percentage: 0.5,
                    ..RobotBattery::default()
                },
                0.0,
            );
        }
        assert_eq!(c.fleet().len(), MAX_ROBOTS);
        let one_more = RobotBattery {
            robot_id: "new".into(),
            percentage: 0.5,
            ..RobotBattery::default()
        };
        assert!(c.on_battery(one_more, 0.0).is_none());
        assert_eq!(c.fleet().len(), MAX_ROBOTS);
        assert!(c.fleet().state("new").is_none());
        // A known robot is still heard.
        let back = c.on_battery(
            RobotBattery {
                robot_id: "r7".into(),
                percentage: 0.6,
                ..RobotBattery::default()
            },
            0.0,
        );
        assert!(back.is_none());
        assert_eq!(c.fleet().robot("r7"), None, "no capabilities yet");
        let mut out = Vec::new();
        for k in 0..100 {
            c.on_event(
                TaskEvent {
                    task_id: format!("nobody-{k}"),
                    event: TaskEvent::COMPLETED,
                    ..TaskEvent::default()
                },
                &mut out,
            );
        }
        assert!(out.is_empty());
        assert!(
            c.take_records().is_empty(),
            "unknown tasks: nothing journaled"
        );
    }

    #[test]
    fn idempotent_task_ids() {
        let mut c = coord(4);
        let mut out = Vec::new();
        c.on_request(request("t1", 1.0));
        run(&mut c, &mut out);
        let first = assignments(&out)[0].clone();
        out.clear();
        let mut again = request("t1", 1.0);
        again.header.stamp.sec = 42;
        c.on_request(again);
        c.on_request(request("t1", 2.0));
        run(&mut c, &mut out);
        let a = assignments(&out);
        assert_eq!(a[0], &first, "stored answer again, unchanged");
        assert_eq!(a[1].status, CoalitionAssignment::REJECTED);
        assert!(a[1].reason.starts_with("task_id"), "{}", a[1].reason);
        assert!(transitions(&out).is_empty(), "no second coalition");
        // a rejected id stays free
        out.clear();
        let mut bad = request("t9", 1.0);
        bad.max_time = -1.0;
        c.on_request(bad);
        c.on_request(request("t9", 1.0));
        run(&mut c, &mut out);
        let a = assignments(&out);
        assert_eq!(a[0].status, CoalitionAssignment::REJECTED);
        assert!(a[0].reason.starts_with("max_time"));
        assert_eq!(a[1].status, CoalitionAssignment::ASSIGNED);
    }

    #[test]
    fn no_candidates_and_solver_failure() {
        let mut c = coord(2);
        let mut out = Vec::new();
        let mut r = request("hi", 1.0);
        r.min_battery = 0.95;
        c.on_request(r);
        assert!(c.next_job(&params(), 0.0, &mut out).is_none());
        let a = assignments(&out)[0];
        assert_eq!(a.status, CoalitionAssignment::INFEASIBLE);
        assert!(a.reason.contains("no candidate"), "{}", a.reason);
        out.clear();
        c.on_request(request("boom", 1.0));
        let job = c.next_job(&params(), 0.0, &mut out).unwrap();
        out.clear();
        c.on_solved(job.ticket, Err("panicked".into()), &mut out);
        let a = assignments(&out)[0];
        assert_eq!(a.status, CoalitionAssignment::INFEASIBLE);
        assert!(a.reason.contains("solver failed"));
        assert_eq!(c.status().idle, 2, "nothing was locked");
        assert_eq!(out.len(), 1, "the answer alone: no transition");
        // not stored: the same id can be tried again
        out.clear();
        c.on_request(request("boom", 1.0));
        run(&mut c, &mut out);
        assert_eq!(assignments(&out)[0].status, CoalitionAssignment::ASSIGNED);
    }

    #[test]
    fn event_during_solve_is_applied_after() {
        let mut c = coord(3);
        let mut out = Vec::new();
        c.on_request(request("t", 1.0));
        let job = c.next_job(&params(), 0.0, &mut out).unwrap();
        c.on_event(
            TaskEvent {
                task_id: "t".into(),
                event: TaskEvent::CANCELLED,
                ..TaskEvent::default()
            },
            &mut out,
        );
        out.clear();
        let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
        c.on_solved(job.ticket, Ok(o), &mut out);
        assert_eq!(assignments(&out)[0].status, CoalitionAssignment::ASSIGNED);
        let s = c.status();
        assert_eq!(
            (s.busy, s.idle, s.tasks_active),
            (0, 3, 0),
            "cancel applied"
        );
        // unknown event codes and tasks are ignored
        out.clear();
        c.on_event(
            TaskEvent {
                task_id: "t".into(),
                event: 7,
                ..TaskEvent::default()
            },
            &mut out,
        );
        c.on_event(TaskEvent::default(), &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn staleness_is_published() {
        let mut c = coord(2);
        let mut out = Vec::new();
        c.on_battery(
            RobotBattery {
                robot_id: "r01".into(),
                percentage: 0.9,
                ..RobotBattery::default()
            },
            4.0,
        );
        c.tick(6.0, &mut out);
        let t = transitions(&out);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].robot_id, "r00");
        assert_eq!(t[0].to_state, RobotStateTransition::OFFLINE);
        assert_eq!(c.status().offline, 1);
        let back = c
            .on_pose(
                RobotPose {
                    robot_id: "r00".into(),
                    ..RobotPose::default()
                },
                7.0,
            )
            .unwrap();
        assert!(matches!(back, Output::Transition(t) if t.to_state == RobotStateTransition::IDLE));
    }

    fn run_at(c: &mut Coordinator, now: f64, out: &mut Vec<Output>) {
        while let Some(job) = c.next_job(&params(), now, out) {
            let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
            c.on_solved(job.ticket, Ok(o), out);
        }
    }

    fn heard(c: &mut Coordinator, ids: &[String], now: f64) {
        for id in ids {
            c.on_battery(
                RobotBattery {
                    robot_id: id.clone(),
                    percentage: 0.9,
                    ..RobotBattery::default()
                },
                now,
            );
        }
    }

    fn ids(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("r{i:02}")).collect()
    }

    /// (from, to) of every transition of `robot`, in order.
    fn moves(out: &[Output], robot: &str) -> Vec<(u8, u8)> {
        transitions(out)
            .iter()
            .filter(|t| t.robot_id == robot)
            .map(|t| (t.from_state, t.to_state))
            .collect()
    }

    use RobotStateTransition as S;

    #[test]
    fn a_silent_member_is_replaced_by_a_repair() {
        let mut c = coord(6);
        let mut out = Vec::new();
        c.on_request(request("t", 2.0));
        run(&mut c, &mut out);
        let a = assignments(&out)[0].clone();
        assert_eq!((a.status, a.robot_count, a.revision), (0, 2, 0));
        let lost = a.robot_ids[0].clone();
        let others: Vec<String> = ids(6).into_iter().filter(|id| *id != lost).collect();
        heard(&mut c, &others, 4.0);
        out.clear();
        c.tick(6.0, &mut out);
        let revs = assignments(&out);
        assert_eq!(revs.len(), 1);
        let r = revs[0].clone();
        assert_eq!(r.status, CoalitionAssignment::ASSIGNED, "{}", r.reason);
        assert_eq!((r.revision, r.task_id.as_str()), (1, "t"));
        assert_eq!(r.algorithm, "repair");
        assert!(!r.robot_ids.contains(&lost));
        assert!(r.robot_ids.contains(&a.robot_ids[1]), "the others stay");
        assert_eq!(r.robot_count, 2);
        assert_eq!(r.subtasks.len(), 1);
        assert!(
            r.reason.contains(&format!("{lost} went OFFLINE")),
            "{}",
            r.reason
        );
        assert_eq!(
            moves(&out, &lost),
            vec![(S::BUSY, S::OFFLINE), (S::OFFLINE, S::OFFLINE)],
            "it goes offline, then leaves the task"
        );
        let new = r
            .robot_ids
            .iter()
            .find(|id| !a.robot_ids.contains(id))
            .unwrap()
            .clone();
        assert_eq!(
            moves(&out, &new),
            vec![(S::IDLE, S::ALLOCATED), (S::ALLOCATED, S::BUSY)]
        );
        assert!(transitions(&out)
            .iter()
            .filter(|t| t.robot_id == new)
            .all(|t| t.task_id == "t" && t.reason.contains("repair")));
        // Order: the staleness check's BUSY -> OFFLINE, then the revision,
        // then the transitions it made.
        let at = |want: &dyn Fn(&Output) -> bool| out.iter().position(want).unwrap();
        let revision = at(&|o| matches!(o, Output::Assignment(_)));
        let offline = at(&|o| {
            matches!(o, Output::Transition(t)
            if t.robot_id == lost && t.to_state == S::OFFLINE && t.from_state == S::BUSY)
        });
        let left = at(&|o| {
            matches!(o, Output::Transition(t)
            if t.robot_id == lost && t.from_state == S::OFFLINE)
        });
        let added = at(&|o| matches!(o, Output::Transition(t) if t.robot_id == new));
        assert!(offline < revision && revision < left && revision < added);
        assert_eq!(c.fleet().members("t"), r.robot_ids);
        assert_eq!(c.stored_answer("t"), Some(&r));
        // The lost robot comes back IDLE: it left the task.
        let back = c
            .on_battery(
                RobotBattery {
                    robot_id: lost.clone(),
                    percentage: 0.9,
                    ..RobotBattery::default()
                },
                7.0,
            )
            .unwrap();
        assert!(
            matches!(back, Output::Transition(t) if t.to_state == S::IDLE && t.task_id.is_empty())
        );
        // A repeated request gets the revised answer.
        out.clear();
        c.on_request(request("t", 2.0));
        run_at(&mut c, 7.0, &mut out);
        assert_eq!(assignments(&out), vec![&r]);
    }

    #[test]
    fn failed_members_are_replaced_by_others() {
        let mut c = coord(6);
        let mut out = Vec::new();
        c.on_request(request("t", 2.0));
        run(&mut c, &mut out);
        let a = assignments(&out)[0].clone();
        let failed = a.robot_ids[0].clone();
        out.clear();
        c.on_event(
            TaskEvent {
                task_id: "t".into(),
                event: TaskEvent::FAILED,
                robot_ids: vec![failed.clone()],
                ..TaskEvent::default()
            },
            &mut out,
        );
        assert_eq!(moves(&out, &failed), vec![(S::BUSY, S::IDLE)]);
        assert!(assignments(&out).is_empty(), "the repair runs at the tick");
        c.tick(0.1, &mut out);
        let r = assignments(&out)[0].clone();
        assert_eq!((r.status, r.revision), (CoalitionAssignment::ASSIGNED, 1));
        assert!(
            !r.robot_ids.contains(&failed),
            "a failed robot is no candidate"
        );
        assert_eq!(r.robot_count, 2);
        assert!(r.reason.contains("FAILED named"), "{}", r.reason);
        // FAILED without ids: the whole task failed, nothing is repaired.
        out.clear();
        c.on_event(
            TaskEvent {
                task_id: "t".into(),
                event: TaskEvent::FAILED,
                ..TaskEvent::default()
            },
            &mut out,
        );
        c.tick(0.2, &mut out);
        assert!(assignments(&out).is_empty());
        assert_eq!(c.status().busy, 0);
    }

    #[test]
    fn no_repair_says_why_keeps_the_rest_and_is_retried() {
        let mut c = coord(2);
        let mut out = Vec::new();
        c.on_request(request("t", 2.0));
        run(&mut c, &mut out);
        assert_eq!(assignments(&out)[0].robot_count, 2);
        heard(&mut c, &["r01".to_string()], 4.0);
        out.clear();
        c.tick(6.0, &mut out);
        let r = assignments(&out)[0].clone();
        assert_eq!((r.status, r.revision), (CoalitionAssignment::INFEASIBLE, 1));
        assert_eq!(r.robot_ids, vec!["r01"], "the remaining member is listed");
        assert!(r.reason.contains("no repair"), "{}", r.reason);
        assert!(r.reason.contains("r00 went OFFLINE"), "{}", r.reason);
        assert_eq!(c.unrepaired(), vec!["t"]);
        assert_eq!((c.status().busy, c.status().tasks_active), (1, 1));
        // r00 is back (IDLE now); the retry a second later repairs the task.
        heard(&mut c, &ids(2), 6.5);
        out.clear();
        c.tick(6.6, &mut out);
        assert!(
            assignments(&out).is_empty(),
            "not yet a second since the last try"
        );
        c.tick(7.1, &mut out);
        let r2 = assignments(&out)[0].clone();
        assert_eq!((r2.status, r2.revision), (CoalitionAssignment::ASSIGNED, 2));
        assert_eq!(r2.robot_ids, ids(2));
        assert!(c.unrepaired().is_empty());
        // A failed retry publishes nothing; COMPLETED closes an unrepaired task.
        heard(&mut c, &["r01".to_string()], 10.0);
        out.clear();
        c.tick(11.6, &mut out);
        assert_eq!(assignments(&out)[0].revision, 3);
        out.clear();
        c.tick(13.0, &mut out);
        assert!(assignments(&out).is_empty());
        c.on_event(
            TaskEvent {
                task_id: "t".into(),
                event: TaskEvent::COMPLETED,
                ..TaskEvent::default()
            },
            &mut out,
        );
        assert!(c.unrepaired().is_empty());
        assert_eq!(c.status().tasks_active, 0);
    }

    #[test]
    fn a_repair_runs_while_a_solve_runs_and_wins_its_robots() {
        let mut c = coord(6);
        let mut out = Vec::new();
        c.on_request(request("t1", 2.0));
        run(&mut c, &mut out);
        let a = assignments(&out)[0].clone();
        c.on_request(request("t2", 2.0));
        let job = c.next_job(&params(), 3.0, &mut out).unwrap();
        let lost = a.robot_ids[0].clone();
        let others: Vec<String> = ids(6).into_iter().filter(|id| *id != lost).collect();
        heard(&mut c, &others, 4.0);
        out.clear();
        c.tick(6.0, &mut out);
        assert_eq!(
            moves(&out, &lost),
            vec![(S::BUSY, S::OFFLINE), (S::OFFLINE, S::OFFLINE)]
        );
        let r = assignments(&out)[0].clone();
        assert_eq!((r.task_id.as_str(), r.revision), ("t1", 1));
        assert_eq!(r.status, CoalitionAssignment::ASSIGNED, "{}", r.reason);
        // t2's snapshot had the robot the repair took: t2 is solved again.
        let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
        let picked_taken = o
            .selected
            .as_ref()
            .is_some_and(|s| s.robots.iter().any(|id| r.robot_ids.contains(id)));
        out.clear();
        c.on_solved(job.ticket, Ok(o), &mut out);
        if picked_taken {
            assert!(
                assignments(&out).is_empty(),
                "not committed over the repair"
            );
            let again = c.next_job(&params(), 6.1, &mut out).unwrap();
            assert_eq!(again.attempt, 1);
            let o = crate::core::solve::solve(&again.robots, &again.task, &again.cfg);
            c.on_solved(again.ticket, Ok(o), &mut out);
        }
        let b = assignments(&out)[0].clone();
        assert_eq!(b.task_id, "t2");
        assert!(b.robot_ids.iter().all(|id| !r.robot_ids.contains(id)));
    }

    #[test]
    fn a_restart_restores_tasks_queue_and_idempotence() {
        let mut c = coord(6);
        c.enable_journal();
        let mut out = Vec::new();
        c.on_request(request("t1", 2.0));
        run(&mut c, &mut out);
        let t1 = assignments(&out)[0].clone();
        let mut records = c.take_records();
        assert_eq!(records.len(), 2, "request, answer");
        // t2 is being solved, t3 waits, when the node dies.
        c.on_request(request("t2", 1.0));
        c.on_request(request("t3", 1.0));
        let _job = c.next_job(&params(), 0.0, &mut out).unwrap();
        records.extend(c.take_records());
        let mut b = Coordinator::new(5.0);
        b.enable_journal();
        let r = b.restore(records, 0.0);
        assert_eq!((r.records, r.queued, r.active, r.members), (4, 2, 1, 2));
        assert_eq!(r.republish, vec![t1.clone()], "unpublished, and active");
        assert_eq!(r.hold_until, 5.0);
        assert_eq!(b.fleet().members("t1"), t1.robot_ids);
        let s = b.status();
        assert_eq!((s.busy, s.tasks_active, s.tasks_queued), (2, 1, 2));
        assert!(b.take_records().is_empty(), "the replay journals nothing");
        // Nothing is served while the fleet reports again.
        out.clear();
        assert!(b.next_job(&params(), 1.0, &mut out).is_none());
        assert!(out.is_empty());
        // Every robot reports but one member of t1.
        let silent = t1.robot_ids[0].clone();
        for i in 0..6 {
            let id = format!("r{i:02}");
            if id == silent {
                continue;
            }
            b.on_capabilities(
                RobotCapabilities {
                    robot_id: id.clone(),
                    sensing: vec![1.0, 1.0],
                    actuating: vec![1.0],
                    speed: 1.0,
                    deployment_cost: 1.0,
                    ..RobotCapabilities::default()
                },
                4.0,
            );
            heard(&mut b, std::slice::from_ref(&id), 4.0);
            b.on_pose(
                RobotPose {
                    robot_id: id,
                    position: Point {
                        x: i as f64,
                        y: 0.0,
                        z: 0.0,
                    },
                    ..RobotPose::default()
                },
                4.0,
            );
        }
        out.clear();
        b.tick(5.5, &mut out);
        run_at(&mut b, 5.5, &mut out);
        let a: Vec<CoalitionAssignment> = assignments(&out).into_iter().cloned().collect();
        // The silent restored member is lost and repaired, then t2 and t3.
        assert_eq!(moves(&out, &silent)[0], (S::BUSY, S::OFFLINE));
        assert_eq!((a[0].task_id.as_str(), a[0].revision), ("t1", 1));
        assert_eq!(
            a[0].status,
            CoalitionAssignment::ASSIGNED,
            "{}",
            a[0].reason
        );
        assert_eq!((a[1].task_id.as_str(), a[2].task_id.as_str()), ("t2", "t3"));
        let mut seen = std::collections::HashSet::new();
        for x in &a {
            for id in &x.robot_ids {
                assert!(seen.insert(id.clone()), "{id} in two coalitions");
            }
        }
        // The same request for t1 after the restart: the stored answer.
        out.clear();
        b.on_request(request("t1", 2.0));
        run_at(&mut b, 5.6, &mut out);
        assert_eq!(assignments(&out), vec![&a[0]]);
        assert!(transitions(&out).is_empty());
        // ... and the journal goes on with increasing numbers.
        let more = b.take_records();
        assert!(more.windows(2).all(|w| w[0].seq() < w[1].seq()));
        assert!(more[0].seq() > 4);
    }

    #[test]
    fn solver_config_from_params() {
        let p = Params {
            algorithm: Algorithm::Spea2,
            profile: Profile::Paper,
            population: 7,
            iterations: 3,
            alpha: 0.4,
            beta: 0.6,
            feasibility_weight_t: 0.8,
            feasibility_weight_c: 0.2,
            ..Params::default()
        };
        let cfg = solver_config(&p, "t");
        assert_eq!(cfg.algorithm, Algorithm::Spea2);
        assert_eq!(cfg.profile, Profile::Paper);
        assert_eq!((cfg.population, cfg.iterations), (7, 3));
        assert_eq!(cfg.pso.alpha, 0.4);
        assert_eq!(cfg.feasibility.w_t, 0.8);
        assert_eq!(cfg.seed, task_seed(1, "t"));
        assert_eq!(
            cfg.threads,
            default_threads(),
            "solver_threads 0: every core"
        );
        let p3 = Params {
            solver_threads: 3,
            ..p
        };
        assert_eq!(solver_config(&p3, "t").threads, 3);
        assert_eq!(
            cfg.exact.time,
            Some(std::time::Duration::from_secs(10)),
            "default"
        );
        let p4 = Params {
            algorithm: Algorithm::Exact,
            exact_time_limit_s: 0.0,
            ..p3
        };
        let cfg = solver_config(&p4, "t");
        assert_eq!(cfg.algorithm, Algorithm::Exact);
        assert_eq!(cfg.exact.time, None, "0: no limit");
    }
}
