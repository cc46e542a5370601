//! The `robot_states` transitions waiting for the DDS writer, conflated per
//! robot: nothing is dropped, and the queue never holds more than one
//! transition per robot.
//!
//! `coalition/robot_states` is reliable; RustDDS's reliable writer blocks
//! once its send window (8192 unacknowledged samples) is full, so with a slow
//! subscriber the transitions the node makes pile up in front of it. Instead
//! of dropping the oldest (which could be any robot's, a member's `BUSY`
//! among them), a robot's pending transition absorbs the robot's next one:
//! it keeps its `from_state` and takes the newer one's `to_state`, task id,
//! reason and stamp. What a reader knows about every robot once the queue
//! has drained therefore equals the node's state. A pending transition that
//! comes back to `IDLE` from `IDLE` (a net-zero run such as
//! `IDLE -> ALLOCATED -> IDLE`) disappears; other conflated runs are kept,
//! even when their ends are equal (`BUSY -> ... -> BUSY` for another task,
//! `OFFLINE -> ... -> OFFLINE`), because the task or the reason changed.
//!
//! Order: robots leave in the order their oldest pending transition came;
//! one robot's transitions are never reordered (there is only one pending).
use std::collections::{HashMap, VecDeque};

use super::msgs::RobotStateTransition;

/// Per-robot conflating FIFO of state transitions.
#[derive(Debug, Default)]
pub struct Conflating {
    /// Robots with a pending entry, each once, oldest first.
    order: VecDeque<String>,
    /// Pending transition per robot (`None`: conflated away, still in `order`).
    pending: HashMap<String, Option<RobotStateTransition>>,
    /// Transitions merged into a pending one of the same robot.
    conflated: u64,
    /// Pending runs that came back to where they started and disappeared.
    cancelled: u64,
}

impl Conflating {
    /// An empty queue.
    pub fn new() -> Conflating {
        Conflating::default()
    }

    /// Robots with a transition waiting.
    pub fn len(&self) -> usize {
        self.pending.values().filter(|p| p.is_some()).count()
    }

    /// No transition waiting.
    pub fn is_empty(&self) -> bool {
        self.pending.values().all(Option::is_none)
    }

    /// Transitions merged into a pending one so far.
    pub fn conflated(&self) -> u64 {
        self.conflated
    }

    /// Net-zero runs that disappeared so far.
    pub fn cancelled(&self) -> u64 {
        self.cancelled
    }

    /// Appends `t`, or merges it into its robot's pending transition.
    pub fn push(&mut self, t: RobotStateTransition) {
        match self.pending.get_mut(&t.robot_id) {
            Some(slot @ Some(_)) => {
                self.conflated += 1;
                let from = slot.as_ref().map_or(t.from_state, |p| p.from_state);
                let idle = RobotStateTransition::IDLE;
                if from == idle && t.to_state == idle {
                    self.cancelled += 1;
                    *slot = None;
                } else {
                    *slot = Some(RobotStateTransition {
                        from_state: from,
                        ..t
                    });
                }
            }
            Some(slot @ None) => *slot = Some(t),
            None => {
                self.order.push_back(t.robot_id.clone());
                self.pending.insert(t.robot_id.clone(), Some(t));
            }
        }
    }

    /// Appends every transition of `ts` in order (see [`Conflating::push`]).
    pub fn extend(&mut self, ts: impl IntoIterator<Item = RobotStateTransition>) {
        for t in ts {
            self.push(t);
        }
    }

    /// Takes up to `max` pending transitions, oldest robot first.
    pub fn take(&mut self, max: usize) -> Vec<RobotStateTransition> {
        let mut out = Vec::new();
        while out.len() < max {
            let Some(id) = self.order.pop_front() else {
                break;
            };
            if let Some(Some(t)) = self.pending.remove(&id) {
                out.push(t);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use RobotStateTransition as S;

    fn t(robot: &str, from: u8, to: u8, task: &str) -> S {
        S {
            robot_id: robot.into(),
            from_state: from,
            to_state: to,
            task_id: task.into(),
            reason: format!("{from}->{to}"),
            ..S::default()
        }
    }

    fn moves(v: &[S]) -> Vec<(&str, u8, u8, &str)> {
        v.iter()
            .map(|t| {
                (
                    t.robot_id.as_str(),
                    t.from_state,
                    t.to_state,
                    t.task_id.as_str(),
                )
            })
            .collect()
    }

    #[test]
    fn distinct_robots_pass_in_order_untouched() {
        let mut q = Conflating::new();
        q.extend([t("a", S::IDLE, S::BUSY, "t"), t("b", S::BUSY, S::IDLE, "u")]);
        assert_eq!(q.len(), 2);
        assert_eq!(
            moves(&q.take(10)),
            vec![("a", S::IDLE, S::BUSY, "t"), ("b", S::BUSY, S::IDLE, "u")]
        );
        assert!(q.is_empty());
        assert_eq!((q.conflated(), q.cancelled()), (0, 0));
    }

    #[test]
    fn a_robots_pending_transitions_conflate_to_the_latest() {
        let mut q = Conflating::new();
        q.push(t("a", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("b", S::IDLE, S::OFFLINE, ""));
        q.push(t("a", S::ALLOCATED, S::BUSY, "t"));
        let got = q.take(10);
        assert_eq!(
            moves(&got),
            vec![("a", S::IDLE, S::BUSY, "t"), ("b", S::IDLE, S::OFFLINE, "")]
        );
        assert_eq!(got[0].reason, "1->2", "the latest reason");
        assert_eq!(q.conflated(), 1);
    }

    #[test]
    fn a_net_zero_run_disappears_and_the_robot_keeps_its_place() {
        let mut q = Conflating::new();
        q.push(t("a", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("b", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("a", S::ALLOCATED, S::IDLE, "t"));
        assert_eq!((q.len(), q.cancelled()), (1, 1));
        q.push(t("a", S::IDLE, S::BUSY, "u"));
        assert_eq!(
            moves(&q.take(10)),
            vec![
                ("a", S::IDLE, S::BUSY, "u"),
                ("b", S::IDLE, S::ALLOCATED, "t")
            ]
        );
    }

    #[test]
    fn equal_ends_with_another_task_are_kept() {
        let mut q = Conflating::new();
        q.push(t("a", S::BUSY, S::IDLE, "t"));
        q.push(t("a", S::IDLE, S::ALLOCATED, "u"));
        q.push(t("a", S::ALLOCATED, S::BUSY, "u"));
        q.push(t("b", S::BUSY, S::OFFLINE, "t"));
        q.push(t("b", S::OFFLINE, S::OFFLINE, "t"));
        assert_eq!(
            moves(&q.take(10)),
            vec![
                ("a", S::BUSY, S::BUSY, "u"),
                ("b", S::BUSY, S::OFFLINE, "t")
            ]
        );
    }

    #[test]
    fn take_is_bounded_and_the_queue_holds_one_entry_per_robot() {
        let mut q = Conflating::new();
        for k in 0..1000 {
            let (from, to) = if k % 2 == 0 {
                (S::IDLE, S::ALLOCATED)
            } else {
                (S::ALLOCATED, S::IDLE)
            };
            q.push(t("a", from, to, "t"));
            q.push(t(&format!("r{}", k % 3), S::IDLE, S::OFFLINE, ""));
        }
        assert_eq!(q.order.len(), 4, "one entry per robot, whatever the churn");
        assert_eq!(q.take(2).len(), 2);
        assert_eq!(q.take(usize::MAX).len(), 1, "a's run was net zero");
        assert!(q.is_empty());
    }
}
