//! Coalition repair: a member lost (gone `OFFLINE`) or failed (named by a
//! FAILED event) is replaced from the idle candidates by a greedy cover and
//! trim ([`crate::core::repair`]), and the task's answer is revised (one
//! revision higher): `ASSIGNED` when the coalition covers the task again,
//! `INFEASIBLE` with the remaining members when no repair exists (then
//! retried every [`REPAIR_RETRY_S`] until one does).
use std::collections::HashSet;

use log::{debug, info, warn};

use crate::core::fleet::{RobotState, Transition};
use crate::core::model::{Robot, Task};
use crate::core::problem::FeasibilityWeights;
use crate::core::repair::{repair, NoRepair, Repaired};

use super::interface::Stamp;
use super::request::{count, team};
use super::{list, Answer, App, Output, Record, Status, REPAIR_RETRY_S};

/// A repair waiting to run.
#[derive(Debug, Clone)]
pub(super) struct PendingRepair {
    pub(super) task_id: String,
    /// Members that went OFFLINE (they leave the task if still offline when
    /// the repair runs).
    lost: Vec<String>,
    /// Members a FAILED event released (already out; no candidates for it).
    failed: Vec<String>,
    /// What happened, for the reason.
    cause: String,
}

impl App {
    pub(super) fn queue_repair(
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
    /// that did are repaired (unless a restore holds), and unrepaired tasks
    /// are retried every [`REPAIR_RETRY_S`].
    pub fn tick(&mut self, now: f64, out: &mut Vec<Output>) {
        self.now = now;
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
        out.extend(stale.into_iter().map(Output::Transition));
        self.run_repairs(now, out);
    }

    pub(super) fn run_repairs(&mut self, now: f64, out: &mut Vec<Output>) {
        if self.is_holding(now) || self.replaying {
            return;
        }
        let done: HashSet<String> = self.repairs.iter().map(|r| r.task_id.clone()).collect();
        for r in std::mem::take(&mut self.repairs) {
            self.repair_task(r, now, false, out);
        }
        if self.unrepaired.is_empty() || now - self.last_retry < REPAIR_RETRY_S {
            return;
        }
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

    fn repair_task(&mut self, p: PendingRepair, now: f64, retry: bool, out: &mut Vec<Output>) {
        let task_id = p.task_id.clone();
        let Some((task, revision)) = self.revisable(&task_id) else {
            return;
        };
        let lost = self.still_lost(&p);
        if lost.is_empty() && p.failed.is_empty() && !retry {
            debug!(
                "task {task_id:?}: the lost member(s) came back before the repair; nothing to do"
            );
            return;
        }
        let mut transitions = self.leave(&task_id, &lost, &p.cause);
        let mut removed: Vec<String> = lost.iter().chain(p.failed.iter()).cloned().collect();
        removed.sort();
        removed.dedup();
        let kept = self.fleet.members(&task_id);
        let left = if removed.is_empty() {
            String::new()
        } else {
            format!("; {} left the coalition", list(&removed))
        };
        let cause = format!("revision {revision}: {}{left}", p.cause);
        let (answer, added) = match self.find_repair(&task, &kept, &removed, now) {
            Ok(r) => {
                transitions.extend(self.staff(&task_id, &r.added));
                self.unrepaired.remove(&task_id);
                let added = r.added.clone();
                (repaired(&task_id, revision, &cause, r), added)
            }
            Err(e) if retry => {
                debug!("task {task_id:?}: still no repair: {}", e.reason);
                return;
            }
            Err(e) => {
                self.unrepaired.insert(task_id.clone());
                (
                    unrepaired(&task_id, revision, &cause, &kept, &e),
                    Vec::new(),
                )
            }
        };
        self.revise(answer, removed, added, transitions, out);
    }

    /// The task and the next revision number of an answered task that can be
    /// revised (assigned once, or revised before).
    fn revisable(&self, task_id: &str) -> Option<(Task, u32)> {
        let entry = self.answered.get(task_id)?;
        let revisable = entry.answer.status == Status::Assigned || entry.answer.revision > 0;
        let task = entry.task.clone().filter(|_| revisable)?;
        Some((task, entry.answer.revision.saturating_add(1)))
    }

    /// The repair's lost members that are still members and still offline.
    fn still_lost(&self, p: &PendingRepair) -> Vec<String> {
        let members_now = self.fleet.members(&p.task_id);
        let mut lost: Vec<String> = p
            .lost
            .iter()
            .filter(|id| members_now.contains(id) && !self.fleet.is_online(id))
            .cloned()
            .collect();
        lost.sort();
        lost.dedup();
        lost
    }

    /// Takes the `lost` members out of the task: they stay `OFFLINE` (a
    /// transition `OFFLINE -> OFFLINE` with the task id says they left it).
    fn leave(&mut self, task_id: &str, lost: &[String], cause: &str) -> Vec<Transition> {
        if lost.is_empty() {
            return Vec::new();
        }
        let why = format!("left task {task_id}: {cause}");
        let mut transitions = self.fleet.release(task_id, Some(lost), &why);
        transitions.extend(lost.iter().map(|id| Transition {
            robot_id: id.clone(),
            from: RobotState::Offline,
            to: RobotState::Offline,
            task_id: task_id.to_string(),
            reason: why.clone(),
        }));
        transitions
    }

    /// The repair over the remaining members (`kept`) and the idle
    /// candidates now, the `removed` ones left out.
    fn find_repair(
        &mut self,
        task: &Task,
        kept: &[String],
        removed: &[String],
        now: f64,
    ) -> Result<Repaired, NoRepair> {
        let robots: Vec<Robot> = kept
            .iter()
            .map(|id| {
                self.fleet
                    .robot(id)
                    .unwrap_or_else(|| placeholder(id, task))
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
        // The team each remaining member served (coverage `subtasks`: kept).
        let teams: Vec<Option<usize>> = match self.answered.get(&task.id) {
            Some(e) => kept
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
        repair(&robots, &teams, &idle, task, weights)
    }

    /// Makes the repair's new members `BUSY` in the task.
    fn staff(&mut self, task_id: &str, added: &[String]) -> Vec<Transition> {
        if added.is_empty() {
            return Vec::new();
        }
        let why = format!("replacement in the coalition for task {task_id} (repair)");
        let mut transitions = self.fleet.lock(added, task_id);
        transitions.extend(self.fleet.assign(task_id, added));
        for t in &mut transitions {
            t.reason = why.clone();
        }
        transitions
    }

    /// Journals, stores and publishes a revision, then its transitions.
    fn revise(
        &mut self,
        answer: Answer,
        removed: Vec<String>,
        added: Vec<String>,
        transitions: Vec<Transition>,
        out: &mut Vec<Output>,
    ) {
        let task_id = answer.task_id.clone();
        match answer.status {
            Status::Assigned => info!(
                "task {task_id:?}: revision {} ASSIGNED {} robot(s): {}",
                answer.revision, answer.robot_count, answer.reason
            ),
            _ => warn!(
                "task {task_id:?}: revision {} INFEASIBLE: {}",
                answer.revision, answer.reason
            ),
        }
        let members = answer.robot_ids.clone();
        self.record(|seq| Record::Revision {
            seq,
            removed,
            added,
            members,
            answer: answer.clone(),
        });
        if let Some(e) = self.answered.get_mut(&task_id) {
            e.answer = answer.clone();
        }
        out.push(Output::Answer(answer));
        out.extend(transitions.into_iter().map(Output::Transition));
    }
}

/// A member without full data (restored, not heard yet) as the repair sees
/// it: no capabilities, at the target.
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

/// The revision of a repaired coalition.
fn repaired(task_id: &str, revision: u32, cause: &str, r: Repaired) -> Answer {
    let what = if r.added.is_empty() {
        "the remaining members still cover the task".to_string()
    } else {
        format!(
            "added {} (greedy cover and trim over {} idle candidates)",
            list(&r.added),
            r.candidates
        )
    };
    Answer {
        stamp: Stamp::now(),
        task_id: task_id.to_string(),
        status: Status::Assigned,
        reason: format!("{cause}; {what}"),
        robot_count: count(r.members.len()),
        robot_ids: r.members,
        subtasks: r
            .subtasks
            .iter()
            .map(|s| team(&s.name, &s.robots, s.covered))
            .collect(),
        time: r.point[0],
        cost: r.point[1],
        candidates: count(r.candidates),
        front_size: 1,
        solve_seconds: r.seconds,
        algorithm: "repair".into(),
        revision,
    }
}

/// The revision of a coalition no repair restores: the remaining members.
fn unrepaired(task_id: &str, revision: u32, cause: &str, kept: &[String], e: &NoRepair) -> Answer {
    Answer {
        stamp: Stamp::now(),
        task_id: task_id.to_string(),
        status: Status::Infeasible,
        reason: format!(
            "{cause}; no repair: {}; the {} remaining member(s) stay BUSY in the task until a TaskEvent releases them, and the repair is retried every {REPAIR_RETRY_S} s",
            e.reason,
            kept.len()
        ),
        robot_count: count(kept.len()),
        robot_ids: kept.to_vec(),
        candidates: count(e.candidates),
        algorithm: "repair".into(),
        revision,
        ..Answer::default()
    }
}
