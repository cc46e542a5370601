//! First come, first served: the tasks in file (arrival) order, each solved by
//! [`solve`] over the robots not taken yet, with its deadline folded into
//! `max_time`. The baseline every planner is measured against.
use super::{with_deadline, MultiScenario, Plan, TaskPlan};
use crate::core::model::Robot;
use crate::core::solve::{solve, CoalitionSummary, SolverConfig};
use std::collections::HashMap;
use std::time::Instant;

/// Which task holds each robot (by index into the fleet), and the ids' index.
#[derive(Debug, Clone)]
pub struct Owners {
    /// `owner[i]`: the index of the task robot `i` serves.
    pub owner: Vec<Option<usize>>,
    index: HashMap<String, usize>,
}

impl Owners {
    /// Nobody taken yet.
    pub fn new(robots: &[Robot]) -> Owners {
        Owners {
            owner: vec![None; robots.len()],
            index: robots
                .iter()
                .enumerate()
                .map(|(i, r)| (r.id.clone(), i))
                .collect(),
        }
    }

    /// Gives the coalition's robots to task `task`.
    pub fn take(&mut self, coalition: &CoalitionSummary, task: usize) {
        for id in &coalition.robots {
            if let Some(&i) = self.index.get(id) {
                self.owner[i] = Some(task);
            }
        }
    }

    /// Frees the coalition's robots.
    pub fn release(&mut self, coalition: &CoalitionSummary) {
        for id in &coalition.robots {
            if let Some(&i) = self.index.get(id) {
                self.owner[i] = None;
            }
        }
    }

    /// The robots free for `task` (not taken, or taken by it), cloned.
    pub fn free_for(&self, robots: &[Robot], task: Option<usize>) -> Vec<Robot> {
        robots
            .iter()
            .zip(&self.owner)
            .filter(|(_, o)| o.is_none() || **o == task)
            .map(|(r, _)| r.clone())
            .collect()
    }

    /// The tasks (indices, sorted, once) holding any of `ids`.
    pub fn holders(&self, ids: &[String]) -> Vec<usize> {
        let mut out: Vec<usize> = ids
            .iter()
            .filter_map(|id| self.index.get(id).and_then(|&i| self.owner[i]))
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Why task `k` got nothing: the tasks holding the robots of `alone` (its
/// coalition over the whole fleet), or its own infeasibility (`note`).
pub fn reason(
    scenario: &MultiScenario,
    owners: &Owners,
    alone: Option<&[String]>,
    note: &str,
) -> String {
    match alone {
        Some(ids) => {
            let names: Vec<&str> = owners
                .holders(ids)
                .into_iter()
                .map(|t| scenario.tasks[t].task.id.as_str())
                .collect();
            format!(
                "the robots it needs went to tasks ranked before it: {}",
                if names.is_empty() {
                    "none (no coalition of the robots left)".to_string()
                } else {
                    names.join(", ")
                }
            )
        }
        None => format!("infeasible on its own: {note}"),
    }
}

/// The line of a task given nothing, with its reason (one more [`solve`] over
/// the whole fleet tells the two reasons apart).
pub fn unstaffed_line(
    scenario: &MultiScenario,
    owners: &Owners,
    k: usize,
    cfg: &SolverConfig,
) -> TaskPlan {
    let t = &scenario.tasks[k];
    let alone = solve(&scenario.robots, &with_deadline(t), cfg);
    TaskPlan {
        id: t.task.id.clone(),
        priority: t.priority,
        selected: None,
        reason: reason(
            scenario,
            owners,
            alone.selected.as_ref().map(|s| s.robots.as_slice()),
            &alone.selection_note,
        ),
    }
}

/// First come, first served (see the module docs).
pub fn fcfs(scenario: &MultiScenario, cfg: &SolverConfig) -> Plan {
    let start = Instant::now();
    let mut owners = Owners::new(&scenario.robots);
    let mut lines: Vec<Option<TaskPlan>> = Vec::with_capacity(scenario.tasks.len());
    for (k, t) in scenario.tasks.iter().enumerate() {
        let free = owners.free_for(&scenario.robots, None);
        let out = solve(&free, &with_deadline(t), cfg);
        lines.push(out.selected.map(|s| {
            owners.take(&s, k);
            TaskPlan {
                id: t.task.id.clone(),
                priority: t.priority,
                selected: Some(s),
                reason: String::new(),
            }
        }));
    }
    let tasks = lines
        .into_iter()
        .enumerate()
        .map(|(k, l)| l.unwrap_or_else(|| unstaffed_line(scenario, &owners, k, cfg)))
        .collect();
    Plan::new("fcfs", start.elapsed().as_secs_f64(), tasks)
}
