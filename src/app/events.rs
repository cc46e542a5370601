//! Task events: an operator's COMPLETED, FAILED or CANCELLED releases the
//! named members (or all) of a task; a FAILED naming members schedules a
//! repair. An event for a task still queued or being solved waits until the
//! task is answered (at most [`MAX_PENDING_EVENTS`]); an event for an unknown
//! or finished task changes nothing and is not journaled.
use log::{debug, info};

use super::{list, warn_sparingly, App, Event, EventKind, Output, Record, MAX_PENDING_EVENTS};

impl App {
    /// A task event: releases the named members (or all) of its task; a
    /// FAILED naming members also schedules a repair of the task.
    pub fn event(&mut self, m: Event, out: &mut Vec<Output>) {
        let what = m.kind.name();
        let pending = self.is_pending(&m.task_id);
        let known = pending
            || self.fleet.is_active(&m.task_id)
            || self.unrepaired.contains(&m.task_id)
            || self.repairs.iter().any(|r| r.task_id == m.task_id);
        if !known {
            // Not journaled, so events for unknown tasks cannot grow the journal.
            debug!(
                "task {:?} {what}: unknown or finished task, ignored",
                m.task_id
            );
            return;
        }
        if pending && self.pending_events.len() >= MAX_PENDING_EVENTS {
            warn_sparingly(&mut self.events_refused, 1000, |n| {
                format!("task {:?} {what} dropped: {MAX_PENDING_EVENTS} events already wait for their tasks to be answered ({n} dropped so far)", m.task_id)
            });
            return;
        }
        self.record(|seq| Record::Event {
            seq,
            event: m.clone(),
        });
        if pending {
            info!(
                "task {:?} {what} before it was answered: applied once it is",
                m.task_id
            );
            self.pending_events.push(m);
        } else if self.fleet.is_active(&m.task_id) {
            self.release(m, out);
        } else {
            self.close_without_members(&m);
        }
    }

    /// An event for a task without members: closes its repairs, unless it
    /// is a FAILED naming robots, which are no longer members and so change
    /// nothing (in particular it must not cancel the repair an earlier FAILED
    /// queued: that repair publishes the revision that says where the task
    /// stands).
    fn close_without_members(&mut self, m: &Event) {
        let what = m.kind.name();
        let names_non_members = m.kind == EventKind::Failed && !m.robot_ids.is_empty();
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
    }

    /// Releases the event's members of an active task.
    fn release(&mut self, m: Event, out: &mut Vec<Output>) {
        let what = m.kind.name();
        let ids = (!m.robot_ids.is_empty()).then_some(m.robot_ids.as_slice());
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
        out.extend(released.into_iter().map(Output::Transition));
        if m.kind == EventKind::Failed && !m.robot_ids.is_empty() && !removed.is_empty() {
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

    /// Applies the events that waited for `task_id` to be answered.
    pub(super) fn apply_pending(&mut self, task_id: &str, out: &mut Vec<Output>) {
        if self.pending_events.is_empty() || self.is_pending(task_id) {
            return;
        }
        let (now, later): (Vec<Event>, Vec<Event>) = std::mem::take(&mut self.pending_events)
            .into_iter()
            .partition(|e| e.task_id == task_id);
        self.pending_events = later;
        for e in now {
            self.event(e, out);
        }
    }
}
