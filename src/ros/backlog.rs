//! The `robot_states` transitions waiting for the DDS writer: first in, first
//! out while the writer keeps up, conflated per robot once it falls behind.
//! Nothing is dropped, and the queue's length stays bounded by about twice
//! the number of robots.
//!
//! `coalition/robot_states` is reliable; RustDDS's reliable writer blocks
//! once its send window (8192 unacknowledged samples) is full, so with a slow
//! subscriber the transitions the node makes pile up in front of it. Instead
//! of dropping the oldest (which could be any robot's, a member's `BUSY`
//! among them), a queue longer than its threshold is compacted: each robot's
//! pending transitions become one, which keeps the first one's `from_state`
//! and takes the last one's `to_state`, task id, reason and stamp. What a
//! reader knows about every robot once the queue has drained therefore equals
//! the node's state. A robot whose pending run goes from `IDLE` back to
//! `IDLE` (such as `IDLE -> ALLOCATED -> BUSY -> IDLE`) has nothing left to
//! say and disappears; other runs are kept, even with equal ends
//! (`BUSY -> ... -> BUSY` for another task, `OFFLINE -> ... -> OFFLINE`),
//! because the task or the reason changed.
//!
//! A reader that keeps up sees every transition: the queue is only compacted
//! when it is longer than the threshold (the node uses the writer's send
//! window, so a queue that long means the writer is blocked), and then again
//! only once it has doubled since the last compaction, so a push costs O(1)
//! amortized. Order: a compacted robot takes the place of its oldest pending
//! transition; one robot's transitions are never reordered.
use std::collections::{HashMap, VecDeque};

use super::msgs::RobotStateTransition;

/// A FIFO of state transitions, compacted per robot when it grows long.
#[derive(Debug)]
pub struct Conflating {
    items: VecDeque<RobotStateTransition>,
    threshold: usize,
    /// Length after the last compaction (the next one waits for twice it).
    compacted_len: usize,
    /// Transitions merged into an earlier one of the same robot.
    conflated: u64,
    /// Robots whose pending run came back to `IDLE` and disappeared.
    cancelled: u64,
}

impl Conflating {
    /// An empty queue compacted beyond `threshold` transitions (at least 1).
    pub fn new(threshold: usize) -> Conflating {
        Conflating {
            items: VecDeque::new(),
            threshold: threshold.max(1),
            compacted_len: 0,
            conflated: 0,
            cancelled: 0,
        }
    }

    /// Transitions waiting.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// No transition waiting.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Transitions merged into an earlier one so far.
    pub fn conflated(&self) -> u64 {
        self.conflated
    }

    /// Net-zero runs that disappeared so far.
    pub fn cancelled(&self) -> u64 {
        self.cancelled
    }

    /// Appends `t`, compacting the queue when it has grown too long.
    pub fn push(&mut self, t: RobotStateTransition) {
        self.items.push_back(t);
        if self.items.len() > self.threshold.max(2 * self.compacted_len) {
            self.compact();
        }
    }

    /// Appends every transition of `ts` in order (see [`Conflating::push`]).
    pub fn extend(&mut self, ts: impl IntoIterator<Item = RobotStateTransition>) {
        for t in ts {
            self.push(t);
        }
    }

    /// Takes up to `max` of the oldest transitions, oldest first.
    pub fn take(&mut self, max: usize) -> Vec<RobotStateTransition> {
        let n = max.min(self.items.len());
        let out: Vec<RobotStateTransition> = self.items.drain(..n).collect();
        self.compacted_len = self.compacted_len.saturating_sub(n);
        out
    }

    /// One transition per robot, at the place of its oldest.
    fn compact(&mut self) {
        let mut out: Vec<Option<RobotStateTransition>> = Vec::with_capacity(self.items.len());
        let mut at: HashMap<String, usize> = HashMap::new();
        for t in self.items.drain(..) {
            match at.get(&t.robot_id) {
                Some(&i) => {
                    self.conflated += 1;
                    let from = out[i].as_ref().map_or(t.from_state, |p| p.from_state);
                    out[i] = Some(RobotStateTransition {
                        from_state: from,
                        ..t
                    });
                }
                None => {
                    at.insert(t.robot_id.clone(), out.len());
                    out.push(Some(t));
                }
            }
        }
        let idle = RobotStateTransition::IDLE;
        for slot in &mut out {
            let net_zero = slot
                .as_ref()
                .is_some_and(|t| t.from_state == idle && t.to_state == idle);
            if net_zero {
                self.cancelled += 1;
                *slot = None;
            }
        }
        self.items = out.into_iter().flatten().collect();
        self.compacted_len = self.items.len();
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
    fn below_the_threshold_every_transition_passes_in_order() {
        let mut q = Conflating::new(8);
        q.extend([
            t("a", S::IDLE, S::ALLOCATED, "t"),
            t("b", S::BUSY, S::IDLE, "u"),
            t("a", S::ALLOCATED, S::BUSY, "t"),
        ]);
        assert_eq!(q.len(), 3);
        assert_eq!(
            moves(&q.take(10)),
            vec![
                ("a", S::IDLE, S::ALLOCATED, "t"),
                ("b", S::BUSY, S::IDLE, "u"),
                ("a", S::ALLOCATED, S::BUSY, "t")
            ]
        );
        assert!(q.is_empty());
        assert_eq!((q.conflated(), q.cancelled()), (0, 0));
    }

    #[test]
    fn beyond_it_a_robots_transitions_conflate_to_the_latest() {
        let mut q = Conflating::new(3);
        q.push(t("a", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("b", S::IDLE, S::OFFLINE, ""));
        q.push(t("a", S::ALLOCATED, S::BUSY, "t"));
        q.push(t("c", S::IDLE, S::ALLOCATED, "t"));
        let got = q.take(10);
        assert_eq!(
            moves(&got),
            vec![
                ("a", S::IDLE, S::BUSY, "t"),
                ("b", S::IDLE, S::OFFLINE, ""),
                ("c", S::IDLE, S::ALLOCATED, "t")
            ]
        );
        assert_eq!(got[0].reason, "1->2", "the latest reason");
        assert_eq!(q.conflated(), 1);
    }

    #[test]
    fn a_net_zero_run_disappears() {
        let mut q = Conflating::new(2);
        q.push(t("a", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("b", S::IDLE, S::ALLOCATED, "t"));
        q.push(t("a", S::ALLOCATED, S::IDLE, "t"));
        assert_eq!((q.len(), q.cancelled()), (1, 1));
        assert_eq!(moves(&q.take(10)), vec![("b", S::IDLE, S::ALLOCATED, "t")]);
    }

    #[test]
    fn equal_ends_with_another_task_are_kept() {
        let mut q = Conflating::new(4);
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
    fn the_queue_stays_within_twice_the_robots_whatever_the_churn() {
        let mut q = Conflating::new(4);
        let mut longest = 0;
        let mut known: HashMap<String, u8> = HashMap::new();
        for k in 0..10_000 {
            let (from, to) = if k % 2 == 0 {
                (S::IDLE, S::ALLOCATED)
            } else {
                (S::ALLOCATED, S::IDLE)
            };
            q.push(t(&format!("r{}", (k / 2) % 10), from, to, "t"));
            longest = longest.max(q.len());
            // A slow reader takes one now and then.
            if k % 7 == 0 {
                for m in q.take(1) {
                    known.insert(m.robot_id, m.to_state);
                }
            }
        }
        assert!(longest <= 21, "{longest} waiting for 10 robots");
        for m in q.take(usize::MAX) {
            known.insert(m.robot_id, m.to_state);
        }
        // Every robot ended IDLE, and so does what the reader knows.
        assert!(known.values().all(|&s| s == S::IDLE), "{known:?}");
        assert!(q.conflated() > 0 && q.cancelled() > 0);
    }
}
