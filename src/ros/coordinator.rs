//! The node's behaviour without the middleware: the fleet, the request queue,
//! idempotence, locking, and what to publish. The event loop ([`super::node`])
//! feeds it messages and timer ticks, runs the [`Job`]s it hands out on a
//! solver thread, and publishes the [`Output`]s in the order given.
//!
//! Order of an answer's messages: the candidates' `ALLOCATED` transitions when
//! the solve starts; when it ends, the members' `BUSY` transitions, then the
//! `IDLE` transitions of the candidates not selected, then the
//! `CoalitionAssignment` (so the fleet has settled once the answer is out).
//!
//! Idempotence: `ASSIGNED` and `INFEASIBLE` answers are stored by task id; a
//! later request with that id gets the stored answer again when it is the same
//! request (header aside), and a `REJECTED` naming `task_id` when it differs.
//! A `REJECTED` answer is not stored (the request changed nothing, so the id
//! stays free), nor is an answer after a solver failure.
//!
//! A `TaskEvent` for a task still queued or being solved is kept and applied
//! right after that task is answered.
use std::collections::{HashMap, VecDeque};

use log::{debug, info, warn};

use crate::core::fleet::{Capabilities, Fleet, RobotState, Transition};
use crate::core::model::{Robot, Task};
use crate::core::problem::FeasibilityWeights;
use crate::core::solve::{Algorithm, Outcome, Profile, PsoParams, SolverConfig};

use super::msgs::{
    CoalitionAssignment, FleetStatus, Header, RobotBattery, RobotCapabilities, RobotPose,
    RobotStateTransition, TaskEvent, TaskRequest,
};
use super::params::Params;
use super::request::{outcome_answer, same_request, task_seed, to_task, verdict_answer, Verdict};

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
    /// The task id.
    pub task_id: String,
    /// The candidates (locked).
    pub robots: Vec<Robot>,
    /// The task.
    pub task: Task,
    /// The solver's configuration.
    pub cfg: SolverConfig,
}

struct Answered {
    request: TaskRequest,
    answer: CoalitionAssignment,
}

struct Solving {
    request: TaskRequest,
    task_id: String,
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

fn status_name(s: u8) -> &'static str {
    match s {
        CoalitionAssignment::ASSIGNED => "ASSIGNED",
        CoalitionAssignment::INFEASIBLE => "INFEASIBLE",
        _ => "REJECTED",
    }
}

/// The solver configuration for `task_id` under the parameters `p`.
pub fn solver_config(p: &Params, task_id: &str) -> SolverConfig {
    SolverConfig {
        algorithm: p.algorithm.parse().unwrap_or(Algorithm::Qmopso),
        profile: p.profile.parse().unwrap_or(Profile::Scaled),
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
        deadline: None,
        ..SolverConfig::default()
    }
}

/// The node's state.
pub struct Coordinator {
    fleet: Fleet,
    queue: VecDeque<TaskRequest>,
    answered: HashMap<String, Answered>,
    solving: Option<Solving>,
    pending_events: Vec<TaskEvent>,
}

impl Coordinator {
    /// A node with no robots, whose robots go offline after `stale_after_s`.
    pub fn new(stale_after_s: f64) -> Coordinator {
        Coordinator {
            fleet: Fleet::new(stale_after_s),
            queue: VecDeque::new(),
            answered: HashMap::new(),
            solving: None,
            pending_events: Vec::new(),
        }
    }

    /// The fleet.
    pub fn fleet(&self) -> &Fleet {
        &self.fleet
    }

    /// Changes the staleness limit.
    pub fn set_stale_after(&mut self, s: f64) {
        self.fleet.set_stale_after(s);
    }

    /// True while a solve runs.
    pub fn is_solving(&self) -> bool {
        self.solving.is_some()
    }

    /// Requests waiting.
    pub fn queued(&self) -> usize {
        self.queue.len()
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
        Self::robot_update(self.fleet.update_capabilities(
            Capabilities {
                robot_id: m.robot_id,
                sensing: m.sensing,
                actuating: m.actuating,
                speed: m.speed,
                cost: m.deployment_cost,
            },
            now,
        ))
    }

    /// A `RobotBattery` message.
    pub fn on_battery(&mut self, m: RobotBattery, now: f64) -> Option<Output> {
        Self::robot_update(
            self.fleet
                .update_battery(m.robot_id, f64::from(m.percentage), now),
        )
    }

    /// A `RobotPose` message.
    pub fn on_pose(&mut self, m: RobotPose, now: f64) -> Option<Output> {
        Self::robot_update(
            self.fleet
                .update_pose(m.robot_id, m.position.to_array(), now),
        )
    }

    /// A `TaskRequest`: queued in arrival order.
    pub fn on_request(&mut self, m: TaskRequest) {
        debug!(
            "task request {:?} queued ({} waiting)",
            m.task_id,
            self.queue.len()
        );
        self.queue.push_back(m);
    }

    /// A `TaskEvent`: releases the named members (or all) of its task.
    pub fn on_event(&mut self, m: TaskEvent, out: &mut Vec<Output>) {
        let Some(what) = event_name(m.event) else {
            warn!(
                "task event for {:?} ignored: event {} is not COMPLETED (0), FAILED (1) or CANCELLED (2)",
                m.task_id, m.event
            );
            return;
        };
        let pending = self
            .solving
            .as_ref()
            .is_some_and(|s| s.task_id == m.task_id)
            || self.queue.iter().any(|r| r.task_id == m.task_id);
        if pending {
            info!(
                "task {:?} {what} before it was answered: applied once it is",
                m.task_id
            );
            self.pending_events.push(m);
            return;
        }
        if !self.fleet.is_active(&m.task_id) {
            info!(
                "task {:?} {what}: the task has no members, nothing to release",
                m.task_id
            );
            return;
        }
        let ids = if m.robot_ids.is_empty() {
            None
        } else {
            Some(m.robot_ids.as_slice())
        };
        let reason = format!("task {} {what}", m.task_id);
        let released = self.fleet.release(&m.task_id, ids, &reason);
        info!(
            "task {:?} {what}: {} member(s) released, {} still busy in it",
            m.task_id,
            released.len(),
            self.fleet.members(&m.task_id).len()
        );
        out.extend(
            released
                .into_iter()
                .map(|t| Output::Transition(transition_msg(t))),
        );
    }

    /// The periodic check: robots silent for too long go offline.
    pub fn tick(&mut self, now: f64, out: &mut Vec<Output>) {
        let stale = self.fleet.check_stale(now);
        if !stale.is_empty() {
            info!(
                "{} robot(s) went OFFLINE (silent on battery and pose)",
                stale.len()
            );
        }
        out.extend(
            stale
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
            tasks_queued: u(self.queue.len()),
            tasks_active: u(c.tasks_active),
        }
    }

    fn answer(
        &mut self,
        req: &TaskRequest,
        a: CoalitionAssignment,
        store: bool,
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
            s => warn!("task {:?}: {}: {}", a.task_id, status_name(s), a.reason),
        }
        if store {
            self.answered.insert(
                a.task_id.clone(),
                Answered {
                    request: req.clone(),
                    answer: a.clone(),
                },
            );
        }
        out.push(Output::Assignment(a));
    }

    /// Answers queued requests that need no solve, and hands out the next
    /// solve (locking its candidates) unless one is running. `params` is the
    /// current parameter set, `now` the monotonic time in seconds.
    pub fn next_job(&mut self, params: &Params, now: f64, out: &mut Vec<Output>) -> Option<Job> {
        if self.solving.is_some() {
            return None;
        }
        while let Some(req) = self.queue.pop_front() {
            if let Some(prev) = self.answered.get(&req.task_id) {
                if same_request(&prev.request, &req) {
                    info!(
                        "task {:?}: same request again, stored answer ({}) published again",
                        req.task_id,
                        status_name(prev.answer.status)
                    );
                    out.push(Output::Assignment(prev.answer.clone()));
                } else {
                    let v = Verdict::Rejected {
                        field: "task_id".into(),
                        message: format!(
                            "task id {:?} was already answered ({}) for a different request; use a new task id",
                            req.task_id,
                            status_name(prev.answer.status)
                        ),
                    };
                    let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm);
                    self.answer(&req, a, false, out);
                }
                self.apply_pending(&req.task_id, out);
                continue;
            }
            let task = match to_task(&req, self.fleet.dims(), params) {
                Ok(t) => t,
                Err(v) => {
                    let store = matches!(v, Verdict::Infeasible(_));
                    let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm);
                    self.answer(&req, a, store, out);
                    self.apply_pending(&req.task_id, out);
                    continue;
                }
            };
            let robots = self.fleet.candidates(task.min_battery, now);
            if robots.is_empty() {
                let c = self.fleet.counts();
                let v = Verdict::Infeasible(format!(
                    "no candidate robot: of {} robots known ({} idle, {} allocated, {} busy, {} offline), none is idle, fresh, fully known (capabilities, battery, pose) and has battery >= {}",
                    c.robots_known, c.idle, c.allocated, c.busy, c.offline, task.min_battery
                ));
                let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm);
                self.answer(&req, a, true, out);
                self.apply_pending(&req.task_id, out);
                continue;
            }
            let ids: Vec<String> = robots.iter().map(|r| r.id.clone()).collect();
            let locked = self.fleet.lock(&ids, &req.task_id);
            debug!("task {:?}: {} candidates locked", req.task_id, locked.len());
            out.extend(
                locked
                    .into_iter()
                    .map(|t| Output::Transition(transition_msg(t))),
            );
            let cfg = solver_config(params, &req.task_id);
            let task_id = req.task_id.clone();
            self.solving = Some(Solving {
                request: req,
                task_id: task_id.clone(),
            });
            return Some(Job {
                task_id,
                robots,
                task,
                cfg,
            });
        }
        None
    }

    /// The end of the running solve: `Err` carries a solver failure.
    pub fn on_solved(&mut self, result: Result<Outcome, String>, out: &mut Vec<Output>) {
        let Some(Solving { request, task_id }) = self.solving.take() else {
            warn!("a solve ended while none was running (ignored)");
            return;
        };
        match result {
            Ok(outcome) => {
                let a = outcome_answer(&task_id, &outcome);
                let members: &[String] = if a.status == CoalitionAssignment::ASSIGNED {
                    &a.robot_ids
                } else {
                    &[]
                };
                let transitions = self.fleet.assign(&task_id, members);
                let busy = self.fleet.members(&task_id);
                if busy.len() != members.len() {
                    warn!(
                        "task {task_id:?}: {} of the {} selected robots could be made BUSY",
                        busy.len(),
                        members.len()
                    );
                }
                // Members' BUSY first, then the others' IDLE, then the answer:
                // once the answer is out, the fleet has settled.
                out.extend(
                    transitions
                        .into_iter()
                        .map(|t| Output::Transition(transition_msg(t))),
                );
                self.answer(&request, a, true, out);
            }
            Err(e) => {
                let released = self.fleet.unlock(&task_id);
                let n = released.len();
                out.extend(
                    released
                        .into_iter()
                        .map(|t| Output::Transition(transition_msg(t))),
                );
                let v = Verdict::Infeasible(format!("solver failed: {e}"));
                let a = verdict_answer(&task_id, &v, n, "");
                self.answer(&request, a, false, out);
            }
        }
        self.apply_pending(&task_id, out);
    }

    fn apply_pending(&mut self, task_id: &str, out: &mut Vec<Output>) {
        if self.pending_events.is_empty() {
            return;
        }
        let still_queued = self.queue.iter().any(|r| r.task_id == task_id);
        if still_queued {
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
}

#[cfg(test)]
mod tests {
    use super::*;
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
            c.on_solved(Ok(o), out);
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
    fn lock_solve_assign_and_release() {
        let mut c = coord(6);
        let mut out = Vec::new();
        c.on_request(request("t1", 2.0));
        assert_eq!(c.status().tasks_queued, 1);
        let job = c.next_job(&params(), 0.0, &mut out).unwrap();
        assert_eq!(job.robots.len(), 6);
        assert_eq!(transitions(&out).len(), 6);
        assert!(transitions(&out)
            .iter()
            .all(|t| t.to_state == RobotStateTransition::ALLOCATED));
        assert_eq!(c.status().allocated, 6);
        // a second request waits while a solve runs
        c.on_request(request("t2", 1.0));
        assert!(c.next_job(&params(), 0.0, &mut out).is_none());
        out.clear();
        let o = crate::core::solve::solve(&job.robots, &job.task, &job.cfg);
        c.on_solved(Ok(o), &mut out);
        let a = assignments(&out)[0].clone();
        assert_eq!(a.status, CoalitionAssignment::ASSIGNED, "{}", a.reason);
        assert!(a.robot_count >= 2);
        let mut sorted = a.robot_ids.clone();
        sorted.sort();
        assert_eq!(a.robot_ids, sorted);
        // order: BUSY transitions, then the IDLE ones, then the assignment
        let pos = out
            .iter()
            .position(|o| matches!(o, Output::Assignment(_)))
            .unwrap();
        assert_eq!(pos, out.len() - 1);
        assert_eq!(pos, 6);
        let n = a.robot_count as usize;
        assert!(out[..n].iter().all(
            |o| matches!(o, Output::Transition(t) if t.to_state == RobotStateTransition::BUSY)
        ));
        assert!(out[n..pos].iter().all(
            |o| matches!(o, Output::Transition(t) if t.to_state == RobotStateTransition::IDLE)
        ));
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
        let _job = c.next_job(&params(), 0.0, &mut out).unwrap();
        out.clear();
        c.on_solved(Err("panicked".into()), &mut out);
        let a = assignments(&out)[0];
        assert_eq!(a.status, CoalitionAssignment::INFEASIBLE);
        assert!(a.reason.contains("solver failed"));
        assert_eq!(c.status().idle, 2, "candidates released");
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
        c.on_solved(Ok(o), &mut out);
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

    #[test]
    fn solver_config_from_params() {
        let p = Params {
            algorithm: "spea2".into(),
            profile: "paper".into(),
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
    }
}
