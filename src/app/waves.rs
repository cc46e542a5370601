//! Waves: the requests pending together, planned as one (parameter
//! `plan_together`, on by default).
//!
//! A request waits in the queue while the planning window is open
//! (`planning_window_s`: until no other request has arrived for that long, at
//! most ten times that after the first), and while anything earlier is in the
//! window (being solved or planned, or waiting for its commit). Then every
//! queued request is taken at once, in arrival order (one per task id; a
//! repeated id waits for the next wave, at most [`MAX_WAVE`] a wave): those
//! that need no solve (answered ids, invalid requests) are decided at the
//! front as always; when two or more need a solve, one job plans them all
//! over one snapshot of the idle fleet with
//! [`crate::core::multi_task::planner::plan`] (higher priority first, then
//! the least summed arrival, then the least summed cost), and each gets its
//! answer from the plan. A lone request is solved alone, exactly as without
//! waves. The plan's coalitions are disjoint, so they commit in arrival order
//! like single answers (a member lost meanwhile: that request is solved again
//! alone). A request the plan leaves without a coalition is answered
//! `INFEASIBLE` with the plan's reason (its own infeasibility, or the tasks
//! ranked before it that took the robots it needed), unless preemption
//! staffs it.
use std::collections::{HashSet, VecDeque};

use log::{info, warn};

use crate::core::multi_task::planner::PlannerConfig;
use crate::core::multi_task::{MultiScenario, Plan, PlanTask};

use super::interface::Stamp;
use super::request::{count, team, to_task};
use super::solving::{solver_config, Attempt, Flight, Stage};
use super::{Answer, App, Output, Params, Request, Status, Wave, Work};

/// Most requests planned in one wave (the rest wait for the next).
pub const MAX_WAVE: usize = 500;

/// When the requests now queued started and last grew.
#[derive(Debug, Clone, Copy)]
pub(super) struct Gather {
    /// Requests received when last seen.
    seen: u64,
    first: f64,
    last: f64,
}

impl App {
    /// Notes the arrivals since the last call; true while the planning
    /// window is open for the requests queued.
    pub(super) fn gathering(&mut self, params: &Params, now: f64) -> bool {
        if self.queue.is_empty() {
            self.gather = None;
            return false;
        }
        let received = self.received;
        let g = self.gather.get_or_insert(Gather {
            seen: received,
            first: now,
            last: now,
        });
        if g.seen != received {
            g.seen = received;
            g.last = now;
        }
        self.wake_at(params).is_some_and(|t| now < t)
    }

    /// When the planning window closes for the requests queued now (`None`:
    /// nothing waits for it).
    pub fn wake_at(&self, params: &Params) -> Option<f64> {
        let w = params.planning_window_s;
        let g = self.gather.filter(|_| w > 0.0 && !self.queue.is_empty())?;
        Some((g.last + w).min(g.first + 10.0 * w))
    }

    /// Takes every queued request into the window as one wave; true when it
    /// started a plan.
    pub(super) fn take_wave(
        &mut self,
        params: &Params,
        now: f64,
        start: &mut dyn FnMut(Work),
    ) -> bool {
        let wave = self.next_ticket;
        self.next_ticket += 1;
        let tasks = self.enter_wave(wave, params);
        let min_battery = tasks
            .iter()
            .map(|t| t.task.min_battery)
            .fold(f64::INFINITY, f64::min);
        let robots = if tasks.len() >= 2 {
            self.fleet.candidates(min_battery, now)
        } else {
            Vec::new()
        };
        if robots.is_empty() {
            // Fewer than two to plan, or no candidate: decided one by one.
            for f in self.window.iter_mut() {
                if matches!(&f.stage, Stage::Planning { wave: w, .. } if *w == wave) {
                    f.stage = Stage::Decide;
                }
            }
            return false;
        }
        for f in self.window.iter_mut() {
            if let Stage::Planning {
                at,
                wave: w,
                candidates,
            } = &mut f.stage
            {
                if *w == wave {
                    let n = robots.iter().filter(|r| r.battery >= at.task.min_battery);
                    *candidates = count(n.count());
                }
            }
        }
        info!(
            "planning {} requests pending together over {} candidates",
            tasks.len(),
            robots.len()
        );
        let first = tasks.first().map(|t| t.task.id.clone()).unwrap_or_default();
        let cfg = PlannerConfig {
            solver: solver_config(params, &first),
            ..PlannerConfig::default()
        };
        self.running += 1;
        start(Work::Plan(Wave {
            ticket: wave,
            scenario: MultiScenario { robots, tasks },
            cfg,
        }));
        true
    }

    /// Moves the queued requests into the window (stage `Planning` for those
    /// to plan), returning their tasks.
    fn enter_wave(&mut self, wave: u64, params: &Params) -> Vec<PlanTask> {
        let mut ids = HashSet::new();
        let mut rest = VecDeque::new();
        let mut tasks = Vec::new();
        while let Some(req) = self.queue.pop_front() {
            if ids.len() >= MAX_WAVE || !ids.insert(req.task_id.clone()) {
                rest.push_back(req);
                continue;
            }
            let ticket = self.next_ticket;
            self.next_ticket += 1;
            let stage = match self.plannable(&req, params) {
                Some(task) => {
                    tasks.push(PlanTask {
                        task: task.clone(),
                        priority: u32::from(req.priority),
                        deadline: None,
                    });
                    Stage::Planning {
                        at: Attempt::first(task),
                        wave,
                        candidates: 0,
                    }
                }
                None => Stage::Decide,
            };
            self.window.push_back(Flight {
                ticket,
                request: req,
                stage,
            });
        }
        self.queue = rest;
        tasks
    }

    /// The task of `req` when it needs a solve (not answered, valid).
    pub(super) fn plannable(
        &self,
        req: &Request,
        params: &Params,
    ) -> Option<crate::core::model::Task> {
        if self.answered.contains_key(&req.task_id) {
            return None;
        }
        to_task(req, self.fleet.dims(), params).ok()
    }

    /// The end of the plan of `wave` (`Err`: a planner failure): each of its
    /// requests gets its answer from the plan; what is ready is committed.
    pub fn planned(&mut self, wave: u64, result: Result<Plan, String>, out: &mut Vec<Output>) {
        let mut found = 0;
        for f in self.window.iter_mut() {
            if !matches!(&f.stage, Stage::Planning { wave: w, .. } if *w == wave) {
                continue;
            }
            let Stage::Planning { at, candidates, .. } =
                std::mem::replace(&mut f.stage, Stage::Decide)
            else {
                continue;
            };
            let answer = match &result {
                Ok(plan) => planned_answer(&f.request.task_id, plan, candidates),
                Err(e) => Err(e.clone()),
            };
            f.stage = Stage::Solved {
                at,
                result: Box::new(answer),
            };
            found += 1;
        }
        if found == 0 {
            warn!("a plan ended for no wave in the window (ticket {wave}, ignored)");
            return;
        }
        self.running = self.running.saturating_sub(1);
        self.commit(out);
    }
}

/// The answer of `task_id` in `plan`.
fn planned_answer(task_id: &str, plan: &Plan, candidates: u32) -> Result<Answer, String> {
    let line = plan
        .tasks
        .iter()
        .find(|t| t.id == task_id)
        .ok_or_else(|| format!("the plan has no line for task {task_id:?}"))?;
    let proof = if plan.optimal {
        "a proven optimal plan"
    } else {
        "the best plan found"
    };
    let mut a = Answer {
        stamp: Stamp::now(),
        task_id: task_id.to_string(),
        candidates,
        solve_seconds: plan.seconds,
        algorithm: plan.algorithm.clone(),
        ..Answer::default()
    };
    match &line.selected {
        Some(s) => {
            a.status = Status::Assigned;
            a.reason = format!(
                "planned together with the {} other request(s) pending with it ({proof}; priority {})",
                plan.tasks.len().saturating_sub(1),
                line.priority
            );
            let mut ids = s.robots.clone();
            ids.sort();
            a.robot_count = count(ids.len());
            a.robot_ids = ids;
            a.time = s.time;
            a.cost = s.cost;
            a.front_size = 1;
            a.subtasks = s
                .subtasks
                .iter()
                .map(|t| team(&t.name, &t.robots, t.covered))
                .collect();
        }
        None => {
            a.status = Status::Infeasible;
            a.reason = format!(
                "planned together with the {} other request(s) pending with it ({proof}): {}",
                plan.tasks.len().saturating_sub(1),
                line.reason
            );
        }
    }
    Ok(a)
}
