//! Requests from receipt to commit: the bounded queue, the window of
//! requests being solved at once, and the commit in arrival order.
//!
//! A request that arrives is journaled and queued, unless the queue (waiting
//! and in the window) already holds `max_queued_requests`: it is then
//! answered `REJECTED` naming that bound, and nothing else changes (no
//! record, no state). [`App::start_next`] moves requests from the
//! queue into the window, in arrival order, while fewer than
//! `concurrent_solves` solves run: each gets a [`Job`] over a snapshot of the
//! idle fleet at that moment (the candidates are copied, not locked). Results
//! come back in any order ([`App::solved`]); they are committed
//! from the front of the window only, so answers and fleet changes happen in
//! arrival order. At its commit a selection is checked against the fleet:
//! when every selected member is still idle and online the coalition is
//! committed (the answer, then each member's `IDLE -> ALLOCATED ->
//! BUSY`); when an earlier commit (or a repair, or the staleness check) took
//! one of them, the request is solved again on a fresh snapshot while it
//! stays at the front (optimistic concurrency). So a robot is never in two
//! coalitions, and an earlier request never loses a robot to a later one:
//! the later one's snapshot may hold robots the earlier one takes, never the
//! other way round.
//!
//! A request that needs no solve (a task id already answered, an invalid
//! request, no candidate) also waits for its turn at the front, and is
//! decided there with the rules of the serial node, so idempotence does not
//! depend on timing. A request whose task id is already in the window waits
//! in the queue until that one is committed.
//!
//! Threads: with one solve at a time a solve uses every `solver_threads`
//! thread; with several, a solve started while others run or wait uses one
//! thread (a lone request still gets them all). The answer does not depend on
//! the threads; it can depend on the snapshot (which earlier commits it saw).
use log::{debug, info, warn};

use crate::core::exact::ExactLimits;
use crate::core::fleet::RobotState;
use crate::core::model::{Robot, Task};
use crate::core::problem::FeasibilityWeights;
use crate::core::solve::{default_threads, FrontMode, Outcome, PsoParams, SolverConfig};

use super::request::{solved_answer, task_seed, to_task, verdict_answer, Verdict};
use super::{
    list, warn_sparingly, Answer, Answered, App, Job, Output, Params, Record, Request, Status, Work,
};

/// A request taken from the queue, until its commit.
pub(super) struct Flight {
    pub(super) ticket: u64,
    pub(super) request: Request,
    pub(super) stage: Stage,
}

/// One solve of a request: its task and which try it is.
pub(super) struct Attempt {
    pub(super) task: Task,
    /// 0 first, one more for each solve again.
    pub(super) attempt: u32,
    /// The candidates include the members of committed tasks of lower
    /// priority (preemption).
    pub(super) preempt: bool,
}

impl Attempt {
    pub(super) fn first(task: Task) -> Attempt {
        Attempt {
            task,
            attempt: 0,
            preempt: false,
        }
    }
}

/// Where a request in the window stands.
pub(super) enum Stage {
    /// Decided at the front (no solve was needed when it was taken).
    Decide,
    /// Planned with the other requests of the wave `wave` (one job for all).
    Planning {
        at: Attempt,
        wave: u64,
        /// Candidates of its task in the wave's snapshot.
        candidates: u32,
    },
    /// Its solve runs.
    Solving(Attempt),
    /// Its solve (or its wave's plan) ended; committed once it is at the front.
    Solved {
        at: Attempt,
        result: Box<Result<Answer, String>>,
    },
    /// At the front, to be solved again: its selection lost a member, or no
    /// idle robots staff it and it may take members of lower priority.
    Again(Attempt),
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
        // The node answers with one coalition (docs/model.md).
        front: FrontMode::Answer,
        ..SolverConfig::default()
    }
}

/// The pool of solver threads for `p` (`solver_threads`, 0: every core).
pub fn pool_threads(p: &Params) -> usize {
    match usize::try_from(p.solver_threads) {
        Ok(t) if t > 0 => t,
        _ => default_threads(),
    }
}

/// Requests solved at once under `p` (`concurrent_solves`, 0: the pool).
pub fn concurrency(p: &Params) -> usize {
    match usize::try_from(p.concurrent_solves) {
        Ok(c) if c > 0 => c,
        _ => pool_threads(p),
    }
}

impl App {
    /// A task request: journaled, then queued in arrival order; beyond
    /// `max_queued_requests` it is answered `REJECTED` at once instead (the
    /// returned output), and nothing else changes.
    pub fn request(&mut self, m: Request) -> Option<Output> {
        let bound = usize::try_from(self.params.max_queued_requests).unwrap_or(usize::MAX);
        if self.queued() >= bound {
            let queued = self.queued();
            warn_sparingly(&mut self.over_bound, 1000, |n| {
                format!("task request {:?} REJECTED: {queued} requests wait (max_queued_requests {bound}); {n} rejected so far", m.task_id)
            });
            let v = Verdict::Rejected {
                field: "max_queued_requests".into(),
                message: format!(
                    "the node already holds {} requests not answered yet (parameter max_queued_requests = {bound}); send it again later",
                    self.queued()
                ),
            };
            let a = verdict_answer(&m.task_id, &v, 0, &self.params.algorithm.to_string());
            return Some(Output::Answer(a));
        }
        debug!(
            "task request {:?} queued ({} waiting)",
            m.task_id,
            self.queue.len()
        );
        self.record(|seq| Record::Request {
            seq,
            request: m.clone(),
        });
        self.queue.push_back(m);
        self.received += 1;
        None
    }

    /// Requests received and not answered yet (waiting or being solved).
    pub fn queued(&self) -> usize {
        self.queue.len() + self.window.len()
    }

    /// True while a solve runs.
    pub fn is_solving(&self) -> bool {
        self.running > 0
    }

    /// Solves running.
    pub fn solving(&self) -> usize {
        self.running
    }

    /// True when `task_id` waits in the queue or the window.
    pub(super) fn is_pending(&self, task_id: &str) -> bool {
        self.window.iter().any(|f| f.request.task_id == task_id)
            || self.queue.iter().any(|r| r.task_id == task_id)
    }

    /// Answers queued requests that need no solve, and hands out the next
    /// solve unless `concurrent_solves` run or a restore holds. `params` is
    /// the current parameter set, `now` the monotonic time in seconds.
    /// Requests are taken one at a time here, never as a wave (`plan_together`
    /// is ignored): for callers that run one solve at a time.
    pub fn next_job(&mut self, params: &Params, now: f64, out: &mut Vec<Output>) -> Option<Job> {
        let mut job = None;
        self.start(params, now, out, (1, false), &mut |w| {
            if let Work::Solve(j) = w {
                job = Some(j)
            }
        });
        job
    }

    /// [`App::start_work`] with requests taken one at a time, never as a
    /// wave (`plan_together` is ignored).
    pub fn start_next(
        &mut self,
        params: &Params,
        now: f64,
        out: &mut Vec<Output>,
        mut start: impl FnMut(Job),
    ) -> usize {
        self.start(params, now, out, (usize::MAX, false), &mut |w| {
            if let Work::Solve(j) = w {
                start(j)
            }
        })
    }

    /// Commits what is ready at the front of the window, and starts work
    /// (handing each to `start`): a wave of the requests pending together
    /// when `plan_together` holds and nothing earlier is in the window, else
    /// single solves until `concurrent_solves` run; returns how many it
    /// started. A solve again of the front comes first.
    pub fn start_work(
        &mut self,
        params: &Params,
        now: f64,
        out: &mut Vec<Output>,
        mut start: impl FnMut(Work),
    ) -> usize {
        let waves = params.plan_together;
        self.start(params, now, out, (usize::MAX, waves), &mut start)
    }

    /// Starts at most `max` pieces of work, waves among them when `waves`.
    fn start(
        &mut self,
        params: &Params,
        now: f64,
        out: &mut Vec<Output>,
        (max, waves): (usize, bool),
        start: &mut dyn FnMut(Work),
    ) -> usize {
        self.now = now;
        let gathering = self.gathering(params, now) && waves;
        // A follower (a standby) serves nothing: the active does.
        if self.is_holding(now) || self.replaying {
            return 0;
        }
        let mut started = 0;
        loop {
            if started < max && self.settle_front(params, now, out, start) {
                started += 1;
            }
            self.commit(out);
            if matches!(
                self.window.front().map(|f| &f.stage),
                Some(Stage::Decide | Stage::Again(_))
            ) {
                if started >= max {
                    break;
                }
                continue;
            }
            if started >= max || self.running >= concurrency(params) {
                break;
            }
            if waves {
                if !self.window.is_empty() || gathering {
                    break;
                }
                if self.queue.len() >= 2 {
                    started += usize::from(self.take_wave(params, now, start));
                    continue;
                }
            }
            let Some(req) = self.queue.front() else {
                break;
            };
            if self.window.iter().any(|f| f.request.task_id == req.task_id) {
                break;
            }
            let Some(req) = self.queue.pop_front() else {
                break;
            };
            if let Some(job) = self.take(req, params, now) {
                started += 1;
                start(Work::Solve(job));
            }
        }
        started
    }

    /// Takes `req` into the window: its job when it needs a solve now, to be
    /// decided at the front otherwise.
    fn take(&mut self, req: Request, params: &Params, now: f64) -> Option<Job> {
        let ticket = self.next_ticket;
        self.next_ticket += 1;
        let Some((task, robots)) = self.prepare(&req, params, now) else {
            self.window.push_back(Flight {
                ticket,
                request: req,
                stage: Stage::Decide,
            });
            return None;
        };
        let job = self.job(ticket, &req, task.clone(), robots, params, 0);
        self.window.push_back(Flight {
            ticket,
            request: req,
            stage: Stage::Solving(Attempt::first(task)),
        });
        self.running += 1;
        Some(job)
    }

    /// The task of `req` and its candidates (the idle fleet now) when it
    /// needs a solve now (not answered, valid, with candidates); `None` when
    /// it is decided at its commit.
    fn prepare(&mut self, req: &Request, params: &Params, now: f64) -> Option<(Task, Vec<Robot>)> {
        let task = self.plannable(req, params)?;
        let robots = self.fleet.candidates(task.min_battery, now);
        (!robots.is_empty()).then_some((task, robots))
    }

    /// The job of `ticket` over the snapshot `robots`.
    fn job(
        &self,
        ticket: u64,
        req: &Request,
        task: Task,
        robots: Vec<Robot>,
        params: &Params,
        attempt: u32,
    ) -> Job {
        let mut cfg = solver_config(params, &req.task_id);
        let alone = self.running == 0 && self.queue.is_empty();
        if concurrency(params) > 1 && !alone {
            cfg.threads = 1;
        }
        debug!(
            "task {:?}: solve {} over {} candidates ({} thread(s))",
            req.task_id,
            attempt + 1,
            robots.len(),
            cfg.threads
        );
        Job {
            ticket,
            task_id: req.task_id.clone(),
            robots,
            task,
            cfg,
            attempt,
        }
    }

    /// Handles a front that is decided now or solved again; true when it
    /// started a solve.
    fn settle_front(
        &mut self,
        params: &Params,
        now: f64,
        out: &mut Vec<Output>,
        start: &mut dyn FnMut(Work),
    ) -> bool {
        let Some(front) = self.window.front_mut() else {
            return false;
        };
        if !matches!(front.stage, Stage::Decide | Stage::Again(_)) {
            return false;
        }
        let ticket = front.ticket;
        let request = front.request.clone();
        let (at, robots) = match std::mem::replace(&mut front.stage, Stage::Decide) {
            Stage::Again(at) => {
                let robots = self.pool(&at, request.priority, now);
                let at = Attempt {
                    attempt: at.attempt + 1,
                    ..at
                };
                (at, robots)
            }
            Stage::Decide => match self.decide(&request, params, now, out) {
                Some(first) => first,
                None => {
                    self.window.pop_front();
                    self.apply_pending(&request.task_id, out);
                    return false;
                }
            },
            other => {
                front.stage = other;
                return false;
            }
        };
        let job = self.job(
            ticket,
            &request,
            at.task.clone(),
            robots,
            params,
            at.attempt,
        );
        if let Some(f) = self.window.front_mut() {
            f.stage = Stage::Solving(at);
        }
        self.running += 1;
        start(Work::Solve(job));
        true
    }

    /// The serial node's decision for a request at the front: answered now
    /// (stored answer again, `REJECTED`, `INFEASIBLE` without candidates),
    /// or its first solve and candidates when it must be solved (with the
    /// members of lower priority when no robot is idle and it may preempt).
    fn decide(
        &mut self,
        req: &Request,
        params: &Params,
        now: f64,
        out: &mut Vec<Output>,
    ) -> Option<(Attempt, Vec<Robot>)> {
        if self.answered.contains_key(&req.task_id) {
            self.answer_again(req, params, out);
            return None;
        }
        let task = match to_task(req, self.fleet.dims(), params) {
            Ok(t) => t,
            Err(v) => {
                let store = matches!(v, Verdict::Infeasible(_));
                let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm.to_string());
                self.answer(req, a, store, None, Vec::new(), out);
                return None;
            }
        };
        let robots = self.fleet.candidates(task.min_battery, now);
        if !robots.is_empty() {
            return Some((Attempt::first(task), robots));
        }
        if self.may_preempt(req) {
            let at = Attempt {
                preempt: true,
                ..Attempt::first(task.clone())
            };
            let robots = self.pool(&at, req.priority, now);
            if !robots.is_empty() {
                return Some((at, robots));
            }
        }
        let c = self.fleet.counts();
        let v = Verdict::Infeasible(format!(
            "no candidate robot: of {} robots known ({} idle, {} allocated, {} busy, {} offline), none is idle, fresh, fully known (capabilities, battery, pose) and has battery >= {}",
            c.robots_known, c.idle, c.allocated, c.busy, c.offline, task.min_battery
        ));
        let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm.to_string());
        self.answer(req, a, true, None, Vec::new(), out);
        None
    }

    /// A request whose task id is answered: the stored answer again when it
    /// is the same request, else `REJECTED` naming `task_id`.
    fn answer_again(&mut self, req: &Request, params: &Params, out: &mut Vec<Output>) {
        let Some(prev) = self.answered.get(&req.task_id) else {
            return;
        };
        let again = prev.request == *req;
        let prev_answer = prev.answer.clone();
        if again {
            debug!(
                "task {:?}: same request again, stored answer ({}, revision {}) published again",
                req.task_id,
                prev_answer.status.name(),
                prev_answer.revision
            );
            self.answer(req, prev_answer, false, None, Vec::new(), out);
            return;
        }
        let v = Verdict::Rejected {
            field: "task_id".into(),
            message: format!(
                "task id {:?} was already answered ({}) for a different request; use a new task id",
                req.task_id,
                prev_answer.status.name()
            ),
        };
        let a = verdict_answer(&req.task_id, &v, 0, &params.algorithm.to_string());
        self.answer(req, a, false, None, Vec::new(), out);
    }

    /// The end of the solve of `ticket` (`Err`: a solver failure); what is
    /// ready at the front of the window is committed.
    pub fn solved(&mut self, ticket: u64, result: Result<Outcome, String>, out: &mut Vec<Output>) {
        let Some(f) = self.window.iter_mut().find(|f| f.ticket == ticket) else {
            warn!("a solve ended for no request in the window (ticket {ticket}, ignored)");
            return;
        };
        let at = match std::mem::replace(&mut f.stage, Stage::Decide) {
            Stage::Solving(at) => at,
            other => {
                f.stage = other;
                warn!("a solve ended for a request not being solved (ticket {ticket}, ignored)");
                return;
            }
        };
        let answer = result.map(|o| solved_answer(&f.request, &o));
        f.stage = Stage::Solved {
            at,
            result: Box::new(answer),
        };
        self.running = self.running.saturating_sub(1);
        self.commit(out);
    }

    /// Commits the solved requests at the front of the window, in order,
    /// until one is still solving, must be decided, or lost a member.
    pub(super) fn commit(&mut self, out: &mut Vec<Output>) {
        while let Some(front) = self.window.front_mut() {
            let Stage::Solved { .. } = front.stage else {
                return;
            };
            let Stage::Solved { at, result } = std::mem::replace(&mut front.stage, Stage::Decide)
            else {
                return;
            };
            let request = front.request.clone();
            let task_id = request.task_id.clone();
            match *result {
                Ok(a) if a.status == Status::Assigned => {
                    let taken = self.taken(&a.robot_ids, &at, request.priority);
                    if !taken.is_empty() {
                        info!(
                            "task {task_id:?}: {} of its selected robots were taken since its snapshot ({}); solved again",
                            taken.len(),
                            list(&taken)
                        );
                        self.resolves += 1;
                        self.again(at);
                        return;
                    }
                    if at.preempt {
                        self.commit_preempting(&request, a, at.task, out);
                    } else {
                        self.commit_members(&request, a, at.task, out);
                    }
                }
                Ok(a) => {
                    if !at.preempt && self.may_preempt(&request) {
                        info!(
                            "task {task_id:?} (priority {}): no idle robots staff it; solved again with the members of committed tasks of lower priority",
                            request.priority
                        );
                        self.again(Attempt {
                            preempt: true,
                            ..at
                        });
                        return;
                    }
                    self.answer(&request, a, true, None, Vec::new(), out);
                }
                Err(e) => {
                    let v = Verdict::Infeasible(format!("solver failed: {e}"));
                    let a = verdict_answer(&task_id, &v, 0, "");
                    self.answer(&request, a, false, None, Vec::new(), out);
                }
            }
            self.window.pop_front();
            self.apply_pending(&task_id, out);
        }
    }

    /// The front is to be solved again.
    fn again(&mut self, at: Attempt) {
        if let Some(f) = self.window.front_mut() {
            f.stage = Stage::Again(at);
        }
    }

    /// The selected robots that are no longer idle and online (nor, when the
    /// attempt may preempt, busy in a task of lower priority than `priority`).
    fn taken(&self, ids: &[String], at: &Attempt, priority: u8) -> Vec<String> {
        ids.iter()
            .filter(|id| self.fleet.state(id) != Some(RobotState::Idle))
            .filter(|id| !(at.preempt && self.preemptible(id, priority)))
            .cloned()
            .collect()
    }

    /// Commits an `ASSIGNED` answer whose members are all idle: the answer,
    /// then each member's `IDLE -> ALLOCATED` and `ALLOCATED -> BUSY`.
    pub(super) fn commit_members(
        &mut self,
        request: &Request,
        a: Answer,
        task: Task,
        out: &mut Vec<Output>,
    ) {
        let task_id = request.task_id.clone();
        let mut transitions = self.fleet.lock(&a.robot_ids, &task_id);
        for t in &mut transitions {
            t.reason = format!("selected for task {task_id}: committing the coalition");
        }
        transitions.extend(self.fleet.assign(&task_id, &a.robot_ids));
        let busy = self.fleet.members(&task_id);
        if busy.len() != a.robot_ids.len() {
            warn!(
                "task {task_id:?}: {} of the {} selected robots could be made BUSY",
                busy.len(),
                a.robot_ids.len()
            );
        }
        self.answer(request, a, true, Some(task), busy, out);
        out.extend(transitions.into_iter().map(Output::Transition));
    }
}

impl App {
    /// Logs, journals and publishes an answer; stores it for the task id
    /// when `store` (idempotence).
    fn answer(
        &mut self,
        req: &Request,
        a: Answer,
        store: bool,
        task: Option<Task>,
        members: Vec<String>,
        out: &mut Vec<Output>,
    ) {
        match a.status {
            Status::Assigned => info!(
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
            s => info!("task {:?}: {}: {}", a.task_id, s.name(), a.reason),
        }
        self.record(|seq| Record::Answer {
            seq,
            stored: store,
            members,
            task: task.clone(),
            answer: a.clone(),
        });
        if store {
            let answered = Answered {
                request: req.clone(),
                answer: a.clone(),
                task,
            };
            self.answered.insert(a.task_id.clone(), answered);
        }
        out.push(Output::Answer(a));
    }
}
