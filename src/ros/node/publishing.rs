//! The publishing thread's side: answers and statuses first, transitions
//! in batches behind them (conflated per robot when the writer is blocked),
//! marker pictures on their own; and the event loop's side: outputs held
//! until their journal records are durable.
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use crate::app::Output;
use crate::ros::backlog::Conflating;
use crate::ros::convert;
use crate::ros::marker_msgs::MarkerArray;
use crate::ros::msgs::{
    CoalitionAssignment, FleetStatus, JournalRecords, Leader, RobotStateSnapshot,
    RobotStateTransition,
};
use crate::ros::start_error::StartError;

use super::endpoints::{Out, Outs};
use super::lock;

/// The publishing thread turns to the answers after this many transitions.
const TRANSITIONS_PER_YIELD: usize = 128;

/// An answer or a status for the publishing thread. An answer may carry the
/// journal sequence number up to which it completes the published answers.
pub(super) enum Publish {
    Assignment(CoalitionAssignment, Option<u64>),
    Status(FleetStatus),
    Snapshot(RobotStateSnapshot),
    Leader(Leader),
    Records(JournalRecords),
}

impl Outs {
    /// Publishes the answers and statuses of `answers` and the transitions
    /// of `transitions`, each in order, until the event loop closes them
    /// (`wake` closed: the transitions still pending are published, then it
    /// returns). Answers and statuses go first: they are polled before the
    /// transitions, which are published in batches of
    /// [`TRANSITIONS_PER_YIELD`] between which the answers get their turn.
    /// So transitions never hold an answer back, and a slow `robot_states`
    /// reader (once RustDDS's reliable send window of 8192 unacknowledged
    /// samples is full, its writer blocks) delays only the transitions, whose
    /// queue holds at most one per robot (conflated, see [`Conflating`]).
    pub(super) async fn run(
        self,
        transitions: Arc<Mutex<Conflating>>,
        wake: smol::channel::Receiver<()>,
        answers: smol::channel::Receiver<Publish>,
        published: smol::channel::Sender<u64>,
    ) {
        let Outs {
            mut assignments,
            mut states,
            mut status,
            mut snapshot,
            mut leader,
            mut journal,
        } = self;
        let t = async {
            loop {
                let batch = lock(&transitions).take(TRANSITIONS_PER_YIELD);
                if batch.is_empty() {
                    if wake.recv().await.is_ok() {
                        continue;
                    }
                    // The event loop is gone: what it left, then stop.
                    let rest = lock(&transitions).take(usize::MAX);
                    for m in rest {
                        states.publish(m).await;
                    }
                    break;
                }
                for m in batch {
                    states.publish(m).await;
                }
                // Let the answers go out in between.
                smol::future::yield_now().await;
            }
        };
        let a = async {
            while let Ok(p) = answers.recv().await {
                match p {
                    Publish::Assignment(m, seq) => {
                        assignments.publish(m).await;
                        if let Some(seq) = seq {
                            // Unbounded; only fails once the event loop is gone.
                            let _ = published.try_send(seq);
                        }
                    }
                    Publish::Status(m) => status.publish(m).await,
                    Publish::Snapshot(m) => snapshot.publish(m).await,
                    Publish::Leader(m) => leader.publish(m).await,
                    Publish::Records(m) => journal.publish(m).await,
                }
            }
        };
        futures::join!(a, t);
    }
}

/// The event loop's ends of the publishing queues.
pub(super) struct Queues {
    /// Transitions (shared with the publishing thread).
    pub(super) transitions: Arc<Mutex<Conflating>>,
    /// Transitions queued so far (what changed, for the snapshots).
    pub(super) queued: std::cell::Cell<u64>,
    /// Tells the publishing thread that transitions are waiting (one signal
    /// is enough, so a full channel is fine).
    pub(super) wake: smol::channel::Sender<()>,
    pub(super) answers: smol::channel::Sender<Publish>,
    /// Marker pictures for [`publish_markers`] (bounded: one waits at most).
    pub(super) markers: smol::channel::Sender<Vec<MarkerArray>>,
    /// The term the outputs are published in (the instance's while active).
    pub(super) term: std::cell::Cell<u32>,
}

impl Queues {
    /// Queues `ts` for the publishing thread (conflated per robot) and
    /// wakes it.
    pub(super) fn transitions(&self, ts: Vec<RobotStateTransition>) {
        if ts.is_empty() {
            return;
        }
        self.queued.set(self.queued.get() + ts.len() as u64);
        lock(&self.transitions).extend(ts);
        // Full: the publishing thread has a signal to take already.
        let _ = self.wake.try_send(());
    }
}

/// Publishes each marker picture, message after message.
pub(super) async fn publish_markers(
    mut out: Out<MarkerArray>,
    pictures: smol::channel::Receiver<Vec<MarkerArray>>,
) {
    while let Ok(picture) = pictures.recv().await {
        for m in picture {
            out.publish(m).await;
        }
    }
}

/// Outputs waiting for their records to be durable, in order.
#[derive(Default)]
pub(super) struct Held {
    items: VecDeque<(u64, Vec<Output>)>,
    durable: u64,
}

impl Held {
    /// Sends `out` now, or holds it until `needs` is durable (and behind
    /// anything held).
    pub(super) fn push(&mut self, needs: Option<u64>, out: Vec<Output>, queues: &Queues) {
        let needs = match (needs, self.items.back()) {
            (Some(n), _) => n,
            (None, Some((n, _))) => *n,
            (None, None) => 0,
        };
        if needs <= self.durable && self.items.is_empty() {
            send(out, Some(needs).filter(|&n| n > 0), queues);
        } else if !out.is_empty() {
            self.items.push_back((needs, out));
        }
    }

    /// `upto` is durable: sends what waited for it.
    pub(super) fn durable(&mut self, upto: u64, queues: &Queues) {
        self.durable = self.durable.max(upto);
        while self.items.front().is_some_and(|(n, _)| *n <= self.durable) {
            if let Some((n, out)) = self.items.pop_front() {
                send(out, Some(n), queues);
            }
        }
    }

    /// Drops what waits (an instance that stops being active publishes none
    /// of it).
    pub(super) fn clear(&mut self) {
        self.items.clear();
    }

    /// True while outputs wait for their records.
    pub(super) fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// Queues outputs for the publishing thread, the answers (in order) before
/// the transitions (in order); the last answer carries `seq` (the journal
/// mark it completes).
pub(super) fn send(out: Vec<Output>, seq: Option<u64>, queues: &Queues) {
    let last = out.iter().rposition(|o| matches!(o, Output::Answer(_)));
    let mut transitions = Vec::new();
    for (i, o) in out.into_iter().enumerate() {
        match o {
            Output::Transition(t) => transitions.push(convert::transition(t, queues.term.get())),
            Output::Answer(a) => {
                let mark = if Some(i) == last { seq } else { None };
                let m = convert::assignment(&a, queues.term.get());
                // Unbounded: fails only if the publishing thread is gone.
                let _ = queues.answers.try_send(Publish::Assignment(m, mark));
            }
        }
    }
    queues.transitions(transitions);
}

/// Transitions waiting beyond which the queue in front of the `robot_states`
/// writer is conflated per robot ([`Conflating`]): RustDDS's reliable send
/// window, so that only a writer blocked by a slow reader conflates.
const CONFLATE_AFTER: usize = 8192;

/// The publishing thread. Publishing runs on a thread of its own: thousands
/// of transitions a request then never keep the event loop from reading its
/// inputs (a reliable keep-last reader that is not read in time loses
/// samples).
pub(super) struct Publishing {
    thread: std::thread::JoinHandle<()>,
    done: smol::channel::Receiver<()>,
    transitions: Arc<Mutex<Conflating>>,
    states_topic: String,
}

impl Publishing {
    /// Starts the thread over `outs`; returns it with the event loop's ends
    /// of its queues and the marks of the answers it has handed to DDS.
    pub(super) fn start(
        outs: Outs,
        markers: smol::channel::Sender<Vec<MarkerArray>>,
    ) -> Result<(Publishing, Queues, smol::channel::Receiver<u64>), StartError> {
        let states_topic = outs.states.topic.clone();
        let transitions = Arc::new(Mutex::new(Conflating::new(CONFLATE_AFTER)));
        let transitions_out = Arc::clone(&transitions);
        let (wake_tx, wake_rx) = smol::channel::bounded::<()>(1);
        let (answers_tx, answers_rx) = smol::channel::unbounded::<Publish>();
        let (published_tx, published_rx) = smol::channel::unbounded::<u64>();
        let (done_tx, done) = smol::channel::bounded::<()>(1);
        let thread = std::thread::Builder::new()
            .name("publish".into())
            .spawn(move || {
                smol::block_on(outs.run(transitions_out, wake_rx, answers_rx, published_tx));
                let _ = done_tx.try_send(());
            })
            .map_err(|source| StartError::Thread {
                name: "the publishing thread".into(),
                source,
            })?;
        let queues = Queues {
            transitions: Arc::clone(&transitions),
            wake: wake_tx,
            answers: answers_tx,
            markers,
            queued: std::cell::Cell::new(0),
            term: std::cell::Cell::new(0),
        };
        let p = Publishing {
            thread,
            done,
            transitions,
            states_topic,
        };
        Ok((p, queues, published_rx))
    }

    /// After the event loop dropped its ends: lets the thread flush what is
    /// queued, for a second at most, and logs what was conflated.
    pub(super) fn finish(self, executor: &smol::LocalExecutor<'_>) {
        let done = self.done.recv();
        let flushed = matches!(
            smol::block_on(executor.run(futures::future::select(
                std::pin::pin!(done),
                smol::Timer::after(std::time::Duration::from_secs(1)),
            ))),
            futures::future::Either::Left(_)
        );
        if !flushed {
            log::warn!("outputs still queued after 1 s are dropped");
        } else if self.thread.join().is_err() {
            log::error!("the publishing thread panicked");
        }
        let (conflated, cancelled) = {
            let q = lock(&self.transitions);
            (q.conflated(), q.cancelled())
        };
        if conflated > 0 {
            log::info!(
                "{}: {conflated} state transition(s) merged into a pending one of the same robot while the writer waited ({cancelled} net-zero run(s) gone)",
                self.states_topic
            );
        }
    }
}
