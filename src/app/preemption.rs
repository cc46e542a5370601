//! Preemption: a request that no idle robots can staff may take members of
//! committed tasks of strictly lower priority (parameter `preemption`).
//!
//! When a request's answer would be `INFEASIBLE` and a committed task of
//! lower priority is active, the request is solved again over the idle
//! candidates and the busy, online members of every such task. At its commit
//! the members it takes leave their tasks (`BUSY -> IDLE`, reason naming the
//! task that took them, then `IDLE -> ALLOCATED -> BUSY` in the new one), the
//! answer says which tasks gave robots, and each task that lost members is
//! repaired at once from the idle robots left (a new revision: `ASSIGNED`, or
//! `INFEASIBLE` with the members that remain), its reason naming the task
//! that took them. A task never loses a robot to one of equal or lower
//! priority. The journal records what was taken before the answer that took
//! it, so a restore moves the same robots.
use std::collections::BTreeMap;

use crate::core::fleet::RobotState;
use crate::core::model::{Robot, Task};

use super::solving::Attempt;
use super::{list, Answer, App, Output, Record, Request};

impl App {
    /// True when `req` may preempt: the parameter is on and a committed task
    /// of lower priority is active.
    pub(super) fn may_preempt(&self, req: &Request) -> bool {
        self.params.preemption
            && self
                .answered
                .iter()
                .any(|(id, e)| e.request.priority < req.priority && self.fleet.is_active(id))
    }

    /// The priority of the committed task `task_id` (none: not answered).
    fn priority_of(&self, task_id: &str) -> Option<u8> {
        self.answered.get(task_id).map(|e| e.request.priority)
    }

    /// True when `robot_id` is busy in a task of lower priority than `priority`.
    pub(super) fn preemptible(&self, robot_id: &str, priority: u8) -> bool {
        self.fleet.state(robot_id) == Some(RobotState::Busy)
            && self
                .fleet
                .task_of(robot_id)
                .and_then(|t| self.priority_of(t))
                .is_some_and(|p| p < priority)
    }

    /// The candidates of a solve again: the idle fleet now, and with
    /// preemption the busy members of tasks of lower priority than
    /// `priority` with battery enough; sorted by id.
    pub(super) fn pool(&mut self, at: &Attempt, priority: u8, now: f64) -> Vec<Robot> {
        let mut robots = self.fleet.candidates(at.task.min_battery, now);
        if at.preempt {
            let lower: Vec<String> = self
                .answered
                .iter()
                .filter(|(_, e)| e.request.priority < priority)
                .flat_map(|(id, _)| self.fleet.members(id))
                .filter(|id| self.fleet.state(id) == Some(RobotState::Busy))
                .collect();
            robots.extend(
                lower
                    .iter()
                    .filter_map(|id| self.fleet.robot(id))
                    .filter(|r| r.battery >= at.task.min_battery),
            );
            robots.sort_by(|a, b| a.id.cmp(&b.id));
        }
        robots
    }

    /// Commits an `ASSIGNED` answer whose members are idle or busy in tasks
    /// of lower priority: those leave their tasks, the coalition is
    /// committed, then every task that lost members is repaired.
    pub(super) fn commit_preempting(
        &mut self,
        req: &Request,
        mut a: Answer,
        task: Task,
        out: &mut Vec<Output>,
    ) {
        let victims = self.victims(&a.robot_ids);
        let mut gave = Vec::new();
        for (victim, ids) in &victims {
            let q = self.priority_of(victim).unwrap_or(0);
            self.record(|seq| Record::Preempted {
                seq,
                task_id: victim.clone(),
                robot_ids: ids.clone(),
                by: req.task_id.clone(),
            });
            let why = format!(
                "taken from task {victim} (priority {q}) by task {} (priority {}): preemption",
                req.task_id, req.priority
            );
            let moved = self.fleet.release(victim, Some(ids), &why);
            out.extend(moved.into_iter().map(Output::Transition));
            gave.push(format!("{} from task {victim} (priority {q})", list(ids)));
        }
        if !gave.is_empty() {
            let note = format!("preemption: took {}", gave.join("; "));
            a.reason = if a.reason.is_empty() {
                note
            } else {
                format!("{}; {note}", a.reason)
            };
        }
        self.commit_members(req, a, task, out);
        for (victim, ids) in victims {
            let cause = format!(
                "{} taken by task {} (priority {}, higher than this task's {})",
                list(&ids),
                req.task_id,
                req.priority,
                self.priority_of(&victim).unwrap_or(0)
            );
            self.queue_repair(&victim, Vec::new(), ids, cause);
        }
        let now = self.now;
        self.run_repairs(now, out);
    }

    /// The selected robots that are busy in other tasks, by task.
    fn victims(&self, ids: &[String]) -> BTreeMap<String, Vec<String>> {
        let mut by_task: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for id in ids {
            if let Some(t) = self.fleet.task_of(id).filter(|t| !t.is_empty()) {
                by_task.entry(t.to_string()).or_default().push(id.clone());
            }
        }
        by_task
    }
}
