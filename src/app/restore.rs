//! The restart: a journal's records replayed through the same rules that
//! made them, so the stored answers, the queue (requests received but not
//! answered, the ones being solved included), the pending events, the
//! coalitions and the unrepaired tasks are as they were before the stop.
use log::warn;

use crate::core::fleet::Fleet;

use super::{Answer, Answered, App, Record, Status};

/// What [`App::restore`] brought back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Restored {
    /// Records replayed.
    pub records: usize,
    /// Requests queued again (received but not answered before the stop).
    pub queued: usize,
    /// Tasks with members (or unrepaired) after the replay.
    pub active: usize,
    /// Robots that are members of a task again.
    pub members: usize,
    /// Answers and revisions that may not have been published before the
    /// stop (after the last publication mark).
    pub unpublished: usize,
    /// What to publish at start: the possibly unpublished answers in journal
    /// order, then the latest answer of every active task not among them.
    pub republish: Vec<Answer>,
    /// Requests and repairs wait until this time (s, the clock of `now`).
    pub hold_until: f64,
}

/// The answers met during a replay, by sequence number, and the last mark.
#[derive(Debug, Default)]
pub(super) struct Replay {
    pub(super) seen: Vec<(u64, Answer)>,
    pub(super) watermark: u64,
    pub(super) max_seq: u64,
}

impl App {
    /// Replays a journal's records into this app, which must be new; `now`
    /// is the time of the restart on the clock later calls use. Returns what
    /// was restored, with the answers to publish again at start.
    pub fn restore(&mut self, records: Vec<Record>, now: f64) -> Restored {
        self.replaying = true;
        let n = records.len();
        let mut replay = std::mem::take(&mut self.followed);
        for r in records {
            self.replay(r, now, &mut replay);
        }
        let members = self.keep_memberships(now);
        self.next_seq = self.next_seq.max(replay.max_seq + 1);
        self.published_mark = replay.watermark;
        self.replaying = false;
        let (republish, unpublished, active) = self.to_republish(replay);
        if !self.queue.is_empty() || active > 0 || !self.repairs.is_empty() {
            self.hold_until = now + self.params.stale_after_s;
        }
        self.last_retry = now;
        Restored {
            records: n,
            queued: self.queue.len(),
            active,
            members,
            unpublished,
            republish,
            hold_until: self.hold_until,
        }
    }

    pub(super) fn replay(&mut self, r: Record, now: f64, replay: &mut Replay) {
        let mut sink = Vec::new();
        replay.max_seq = replay.max_seq.max(r.seq());
        match r {
            Record::Request { request, .. } => self.queue.push_back(request),
            Record::Answer {
                seq,
                stored,
                members,
                task,
                answer,
            } => {
                let task_id = answer.task_id.clone();
                let request = match self.queue.iter().position(|q| q.task_id == task_id) {
                    Some(i) => self.queue.remove(i),
                    None => {
                        warn!("journal: answer #{seq} for {task_id:?} without a queued request (ignored for idempotence)");
                        None
                    }
                };
                if let (true, Some(request)) = (stored, request) {
                    let entry = Answered {
                        request,
                        answer: answer.clone(),
                        task,
                    };
                    self.answered.insert(task_id.clone(), entry);
                }
                self.restore_members(&task_id, &members, now);
                replay.seen.push((seq, answer));
                self.apply_pending(&task_id, &mut sink);
            }
            Record::Event { event, .. } => self.event(event, &mut sink),
            Record::Revision {
                seq,
                removed,
                added,
                answer,
                ..
            } => {
                self.replay_revision(&removed, &added, &answer, now);
                replay.seen.push((seq, answer));
            }
            Record::Preempted {
                task_id, robot_ids, ..
            } => {
                self.fleet.release(&task_id, Some(&robot_ids), "restored");
            }
            Record::Published { upto, .. } => replay.watermark = replay.watermark.max(upto),
            Record::Term { .. } => {}
        }
    }

    fn replay_revision(&mut self, removed: &[String], added: &[String], answer: &Answer, now: f64) {
        let task_id = &answer.task_id;
        self.fleet.release(task_id, Some(removed), "restored");
        self.restore_members(task_id, added, now);
        self.repairs.retain(|p| p.task_id != *task_id);
        if answer.status == Status::Assigned {
            self.unrepaired.remove(task_id);
        } else {
            self.unrepaired.insert(task_id.clone());
        }
        if let Some(e) = self.answered.get_mut(task_id) {
            e.answer = answer.clone();
        }
    }

    fn restore_members(&mut self, task_id: &str, members: &[String], now: f64) {
        for m in members {
            if !self.fleet.restore_member(task_id, m, now) {
                warn!("journal: {m:?} already belongs to another task; not restored as a member of {task_id:?}");
            }
        }
    }

    /// Keeps only the memberships: releases during the replay left robots
    /// known without any data, which the live fleet must not count. Returns
    /// the members restored.
    fn keep_memberships(&mut self, now: f64) -> usize {
        let memberships = self.fleet.memberships();
        self.fleet = Fleet::new(self.params.stale_after_s);
        self.ids = memberships
            .iter()
            .flat_map(|(_, ids)| ids.iter().cloned())
            .collect();
        let mut members = 0;
        for (task, ids) in &memberships {
            for id in ids {
                if self.fleet.restore_member(task, id, now) {
                    members += 1;
                }
            }
        }
        members
    }

    /// The answers after the publication mark, then the latest answer of
    /// every active task not among them; with how many were after the mark
    /// and how many tasks are active.
    pub(super) fn to_republish(&self, replay: Replay) -> (Vec<Answer>, usize, usize) {
        let mut republish: Vec<Answer> = replay
            .seen
            .into_iter()
            .filter(|(s, _)| *s > replay.watermark)
            .map(|(_, a)| a)
            .collect();
        let unpublished = republish.len();
        let mut active: Vec<&String> = self
            .answered
            .keys()
            .filter(|t| self.fleet.is_active(t) || self.unrepaired.contains(*t))
            .collect();
        active.sort();
        let n_active = active.len();
        for t in active {
            if let Some(e) = self.answered.get(t) {
                if !republish.contains(&e.answer) {
                    republish.push(e.answer.clone());
                }
            }
        }
        (republish, unpublished, n_active)
    }
}
