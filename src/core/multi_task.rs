//! Several tasks at once: the multi-task scenario, plans, their order, an
//! independent check of a plan, and the planners (spec `problem.md`, "Several
//! tasks at once").
//!
//! A disaster brings many tasks together, and the robots one task takes are the
//! robots another cannot have. Solving every task alone in arrival order (first
//! come, first served, [`fcfs`]) gives each task the best coalition of the robots
//! left and can leave later tasks with nothing although a joint allocation staffs
//! them all. [`planner`] plans the tasks together.
//!
//! - [`scenario`]: the multi-task scenario file (`"tasks": [...]`, each task with
//!   an optional `priority` and `deadline`), parsed with errors naming the field;
//! - [`Plan`] and [`PlanScore`]: a plan and the spec's lexicographic order (tasks
//!   staffed per priority level from the highest down, then the summed arrival
//!   time, then the summed cost);
//! - [`check`]: a feasibility check of a plan written against the spec, not
//!   against [`crate::core::problem::Problem`], so that it can judge the planners;
//! - [`fcfs`]: the baseline; [`planner`]: the default planner of `coalition plan`;
//! - [`exact`]: the exact joint 0-1 program, in the spec's order.
//!
//! What is proven: a plan is optimal (`optimal` in the plan file) only when the
//! exact joint program finished on it; every plan the planners return passes
//! [`check`] (they re-check and drop what fails), and a single task is answered
//! exactly as [`crate::core::solve::solve`] answers it.
//!
//! # References
//!
//! - Open-RMF task allocation (`rmf_task`): all pending requests assigned across
//!   all robots together, greedily, with a priority scheme; one robot per task.
//! - A. Capezzuto, D. Tarapore, S. D. Ramchurn, "Anytime and efficient
//!   multi-agent coordination for disaster response" (CFSTP, coalition formation
//!   with spatial and temporal constraints: tasks with deadlines, maximizing the
//!   tasks completed in time).
//! - J.-F. Cordeau, G. Laporte et al. / Potvin and Rousseau, regret-based
//!   insertion heuristics (serve first the request that loses most by waiting).
pub mod check;
pub mod exact;
pub mod fcfs;
pub mod planner;
pub mod scenario;
pub mod waves;

use super::model::Task;
use super::solve::CoalitionSummary;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BTreeMap;

pub use scenario::{MultiScenario, PlanTask};

/// Tolerance of the sums compared in [`PlanScore`] (seconds, cost units).
pub const SUM_TOLERANCE: f64 = 1e-9;

/// One task's line of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskPlan {
    /// Task id.
    pub id: String,
    /// The task's priority.
    pub priority: u32,
    /// Its coalition, or null when it is given nothing.
    pub selected: Option<CoalitionSummary>,
    /// Empty when staffed; else why not (its own infeasibility, or the tasks
    /// that took the robots it needed).
    pub reason: String,
}

/// A plan: the plan file of `coalition plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The planner that made it (`fcfs`, `planner`).
    pub algorithm: String,
    /// Planning wall time, seconds.
    pub seconds: f64,
    /// True only when no plan is better (the exact joint program finished).
    pub optimal: bool,
    /// Tasks given a coalition.
    pub staffed: usize,
    /// Tasks given a coalition per priority level (the level as a string key).
    pub staffed_by_priority: BTreeMap<String, usize>,
    /// Summed arrival time of the staffed tasks.
    pub sum_time: f64,
    /// Summed cost of the staffed tasks.
    pub sum_cost: f64,
    /// One line per task, in the scenario's order.
    pub tasks: Vec<TaskPlan>,
}

impl Plan {
    /// A plan from its task lines; the totals are computed here.
    pub fn new(algorithm: &str, seconds: f64, tasks: Vec<TaskPlan>) -> Plan {
        let score = PlanScore::of(&tasks);
        let staffed_by_priority = score
            .levels
            .iter()
            .map(|&(p, n)| (p.to_string(), n))
            .collect();
        Plan {
            algorithm: algorithm.to_string(),
            seconds,
            optimal: false,
            staffed: score.levels.iter().map(|l| l.1).sum(),
            staffed_by_priority,
            sum_time: score.sum_time,
            sum_cost: score.sum_cost,
            tasks,
        }
    }

    /// The plan's place in the spec's order.
    pub fn score(&self) -> PlanScore {
        PlanScore::of(&self.tasks)
    }
}

/// What the spec's order compares: staffed tasks per priority level (every level
/// of the tasks, highest first, zero counts included), then the sums.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanScore {
    /// `(priority, tasks staffed)` for every priority level, highest first.
    pub levels: Vec<(u32, usize)>,
    /// Summed arrival time of the staffed tasks.
    pub sum_time: f64,
    /// Summed cost of the staffed tasks.
    pub sum_cost: f64,
}

impl PlanScore {
    /// The score of a list of task lines.
    pub fn of(tasks: &[TaskPlan]) -> PlanScore {
        let mut by_level: BTreeMap<u32, usize> = BTreeMap::new();
        let (mut sum_time, mut sum_cost) = (0.0, 0.0);
        for t in tasks {
            let n = by_level.entry(t.priority).or_insert(0);
            if let Some(s) = &t.selected {
                *n += 1;
                sum_time += s.time;
                sum_cost += s.cost;
            }
        }
        PlanScore {
            levels: by_level.into_iter().rev().collect(),
            sum_time,
            sum_cost,
        }
    }

    /// The spec's order: `Greater` when `self` is the better plan. Both scores
    /// must be of the same tasks (a level missing from one counts 0 there).
    pub fn compare(&self, other: &PlanScore) -> Ordering {
        let mut levels: Vec<u32> = self
            .levels
            .iter()
            .chain(&other.levels)
            .map(|l| l.0)
            .collect();
        levels.sort_unstable_by(|a, b| b.cmp(a));
        levels.dedup();
        let count = |s: &PlanScore, p: u32| s.levels.iter().find(|l| l.0 == p).map_or(0, |l| l.1);
        for p in levels {
            match count(self, p).cmp(&count(other, p)) {
                Ordering::Equal => {}
                o => return o,
            }
        }
        let less_is_better = |a: f64, b: f64| {
            if (a - b).abs() <= SUM_TOLERANCE * (1.0 + a.abs().max(b.abs())) {
                Ordering::Equal
            } else if a < b {
                Ordering::Greater
            } else {
                Ordering::Less
            }
        };
        less_is_better(self.sum_time, other.sum_time)
            .then_with(|| less_is_better(self.sum_cost, other.sum_cost))
    }
}

/// `task` with its deadline folded into `max_time` (both are hard limits on the
/// arrival of the last member).
pub fn with_deadline(task: &PlanTask) -> Task {
    let mut t = task.task.clone();
    if let Some(d) = task.deadline {
        t.max_time = t.max_time.min(d);
    }
    t
}

#[cfg(test)]
mod tests;
