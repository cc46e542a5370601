//! The node: participant, endpoints, parameter services and the event loop.
//!
//! One smol thread runs the ros2-client spinner (discovery, parameter
//! services) and the event loop, which selects over the five subscriptions,
//! the status and staleness timers, the solvers' results, the journal's
//! durability reports, parameter changes and the shutdown signal. A
//! publishing thread writes the event loop's outputs (a full reliable send
//! window then delays outputs, never inputs; see `Outs::run`). Answers and
//! fleet status go out ahead of state transitions: an answer is handed to DDS
//! before the transitions of the fleet update it made (the coordinator gives
//! it first), and transitions wait in a queue of their own that conflates a
//! robot's pending transitions ([`super::backlog`]): a slow `robot_states`
//! subscriber delays them but loses none that matters. The behaviour itself
//! is in [`Coordinator`]; this module only moves messages. A request that
//! arrives makes the event loop take every request already received, so a
//! burst is read before the reader's history overflows. Solves run on a pool
//! of solver threads (see `Solver`; as many as `concurrent_solves` allows),
//! so the subscriptions keep being served meanwhile; the coordinator commits
//! their results in arrival order.
//!
//! Parameters live in an `Arc<Mutex<Params>>` shared with ros2-client's
//! parameter validator and set action: every set through the parameter
//! services is checked with [`Params::updated`], stored, and announced to the
//! event loop, which applies it (staleness limit, status period) and mirrors a
//! derived complement (`alpha` set alone moves `beta`) into the node's
//! parameter store. Every request takes a snapshot of the parameters when its
//! solve starts.
//!
//! With a `state_dir`, the node keeps the journal of [`super::journal`]: it is
//! replayed into the coordinator before the event loop starts (the possibly
//! unpublished answers and the active assignments are published again first),
//! and a writer thread appends the coordinator's records. The outputs made
//! with records are held until the writer reports them durable (fsync), so
//! nothing is published before its record is on disk; outputs made without
//! records keep their place behind held ones. The publishing thread reports
//! which answers it has handed to DDS, and the event loop journals that mark.
//!
//! Staleness is checked every [`CHECK_PERIOD_S`] (or every `status_period_s`
//! if shorter), so a lost member is repaired soon after `stale_after_s`.
use std::collections::VecDeque;
use std::pin::pin;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use futures::{select, StreamExt};
use log::{debug, error, info, warn};
use ros2_client::qos::{Durability, History, QosProfile, Reliability};
use ros2_client::{Name, Node, NodeName, NodeOptions, Publisher, Subscription};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::core::solve::{solve, Outcome};

use super::args::RosEnv;
use super::backlog::Conflating;
use super::coordinator::{concurrency, Coordinator, Job, Output, MAX_ROBOTS};
use super::journal::{self, Journal, Record};
use super::marker_msgs::MarkerArray;
use super::markers::{Scene, MAX_MESSAGE_BYTES};
use super::msgs::{
    CoalitionAssignment, FleetStatus, RobotBattery, RobotCapabilities, RobotPose,
    RobotStateSnapshot, RobotStateTransition, RosType, TaskEvent, TaskRequest,
};
use super::names;
use super::param_services::ParamServices;
use super::params::Params;
use super::{participant, qos};

/// What the node is started with.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Node name (after remapping).
    pub name: String,
    /// Namespace, absolute (`/` for the root).
    pub namespace: String,
    /// The ROS environment.
    pub env: RosEnv,
    /// Start-up parameter values (already checked).
    pub params: Params,
    /// Topic remapping rules `(from, to)`.
    pub remaps: Vec<(String, String)>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn describe(q: &QosProfile) -> String {
    format!(
        "{}, {}, {}",
        match q.reliability {
            Reliability::BestEffort => "best effort",
            Reliability::Reliable { .. } => "reliable",
        },
        match q.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient local",
        },
        match q.history {
            History::KeepLast { depth } => format!("keep last {depth}"),
            History::KeepAll => "keep all".to_string(),
        }
    )
}

fn subscribe<M: RosType + DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, String> {
    let name = Name::parse(topic).map_err(|e| format!("bad topic name {topic}: {e}"))?;
    let t = node
        .create_topic(&name, M::type_name(), &qos)
        .map_err(|e| format!("cannot create topic {topic}: {e}"))?;
    let s = node
        .create_subscription::<M>(&t, Some(qos.clone()))
        .map_err(|e| format!("cannot subscribe to {topic}: {e}"))?;
    info!(
        "subscribed to {topic} [{}/msg/{}] ({})",
        M::PACKAGE,
        M::NAME,
        describe(&qos)
    );
    Ok(s)
}

fn advertise<M: RosType + Serialize>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, String> {
    let name = Name::parse(topic).map_err(|e| format!("bad topic name {topic}: {e}"))?;
    let t = node
        .create_topic(&name, M::type_name(), &qos)
        .map_err(|e| format!("cannot create topic {topic}: {e}"))?;
    let p = node
        .create_publisher::<M>(&t, Some(qos.clone()))
        .map_err(|e| format!("cannot publish on {topic}: {e}"))?;
    info!(
        "publishing on {topic} [{}/msg/{}] ({})",
        M::PACKAGE,
        M::NAME,
        describe(&qos)
    );
    Ok(p)
}

/// A publisher that counts and logs (sparingly) its failures.
struct Out<M: Serialize> {
    publisher: Publisher<M>,
    topic: String,
    failures: u64,
}

impl<M: Serialize> Out<M> {
    async fn publish(&mut self, m: M) {
        if let Err(e) = self.publisher.async_publish(m).await {
            self.failures += 1;
            if self.failures == 1 || self.failures.is_multiple_of(1000) {
                warn!(
                    "{}: publish failed ({} failure(s) so far): {e}",
                    self.topic, self.failures
                );
            }
        }
    }
}

/// Longest time between two staleness checks (and repair passes), seconds.
pub const CHECK_PERIOD_S: f64 = 0.1;

/// Transitions waiting beyond which the queue in front of the `robot_states`
/// writer is conflated per robot ([`Conflating`]): RustDDS's reliable send
/// window, so that only a writer blocked by a slow reader conflates.
const CONFLATE_AFTER: usize = 8192;

/// Robots per chunk of `coalition/robot_states_snapshot` (about 30 KB with
/// ids and task ids of a dozen characters: far below the 200 KB beyond which
/// Fast DDS's default socket buffer loses messages).
pub const SNAPSHOT_CHUNK: usize = 1000;

/// Shortest time between two snapshots, seconds (one is published only when
/// the fleet state changed since the last).
pub const SNAPSHOT_PERIOD_S: f64 = 2.0;

/// The publishing thread turns to the answers after this many transitions.
const TRANSITIONS_PER_YIELD: usize = 128;

/// Most requests (or events) taken from the reader in one go once one came:
/// a burst is absorbed before the reader's keep-last history overflows.
const DRAIN_MAX: usize = 1000;

/// An answer or a status for the publishing thread. An answer may carry the
/// journal sequence number up to which it completes the published answers.
enum Publish {
    Assignment(CoalitionAssignment, Option<u64>),
    Status(FleetStatus),
    Snapshot(RobotStateSnapshot),
}

struct Subs {
    caps: Subscription<RobotCapabilities>,
    battery: Subscription<RobotBattery>,
    pose: Subscription<RobotPose>,
    requests: Subscription<TaskRequest>,
    events: Subscription<TaskEvent>,
}

struct Outs {
    assignments: Out<CoalitionAssignment>,
    states: Out<RobotStateTransition>,
    status: Out<FleetStatus>,
    snapshot: Out<RobotStateSnapshot>,
}

struct Endpoints {
    subs: Subs,
    outs: Outs,
}

impl Endpoints {
    fn create(node: &mut Node, s: &Settings) -> Result<Endpoints, String> {
        let t = |rel: &str| names::resolve(&s.namespace, rel, &s.remaps);
        let depth = usize::try_from(s.params.capabilities_depth).unwrap_or(1);
        fn out<M: Serialize>(topic: String, publisher: Publisher<M>) -> Out<M> {
            Out {
                publisher,
                topic,
                failures: 0,
            }
        }
        Ok(Endpoints {
            subs: Subs {
                caps: subscribe(node, &t(names::CAPABILITIES), qos::capabilities(depth))?,
                battery: subscribe(node, &t(names::BATTERY), qos::telemetry())?,
                pose: subscribe(node, &t(names::POSE), qos::telemetry())?,
                requests: subscribe(node, &t(names::TASK_REQUESTS), qos::task_input())?,
                events: subscribe(node, &t(names::TASK_EVENTS), qos::task_input())?,
            },
            outs: Outs {
                assignments: out(
                    t(names::ASSIGNMENTS),
                    advertise(node, &t(names::ASSIGNMENTS), qos::assignments())?,
                ),
                states: out(
                    t(names::ROBOT_STATES),
                    advertise(node, &t(names::ROBOT_STATES), qos::robot_states())?,
                ),
                status: out(
                    t(names::FLEET_STATUS),
                    advertise(node, &t(names::FLEET_STATUS), qos::fleet_status())?,
                ),
                snapshot: out(
                    t(names::ROBOT_STATES_SNAPSHOT),
                    advertise(
                        node,
                        &t(names::ROBOT_STATES_SNAPSHOT),
                        qos::robot_states_snapshot(MAX_ROBOTS.div_ceil(SNAPSHOT_CHUNK)),
                    )?,
                ),
            },
        })
    }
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
    async fn run(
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
                }
            }
        };
        futures::join!(a, t);
    }
}

/// The event loop's ends of the publishing queues.
struct Queues {
    /// Transitions (shared with the publishing thread).
    transitions: Arc<Mutex<Conflating>>,
    /// Transitions queued so far (what changed, for the snapshots).
    queued: std::cell::Cell<u64>,
    /// Tells the publishing thread that transitions are waiting (one signal
    /// is enough, so a full channel is fine).
    wake: smol::channel::Sender<()>,
    answers: smol::channel::Sender<Publish>,
    /// Marker pictures for [`publish_markers`] (bounded: one waits at most).
    markers: smol::channel::Sender<Vec<MarkerArray>>,
}

impl Queues {
    /// Queues `ts` for the publishing thread (conflated per robot) and
    /// wakes it.
    fn transitions(&self, ts: Vec<RobotStateTransition>) {
        if ts.is_empty() {
            return;
        }
        self.queued.set(self.queued.get() + ts.len() as u64);
        lock(&self.transitions).extend(ts);
        // Full: the publishing thread has a signal to take already.
        let _ = self.wake.try_send(());
    }
}

/// The message of a panic payload.
fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "solver panicked".to_string()
    }
}

/// A solve's result: the job's ticket and task id, and the outcome.
type Solved = (u64, String, Result<Outcome, String>);

/// Solves `job`, catching a panic as an error.
fn run_job(job: Job) -> Solved {
    let Job {
        ticket,
        task_id,
        attempt,
        robots,
        task,
        cfg,
    } = job;
    debug!(
        "task {task_id:?}: solve {} over {} candidates ({} population {} iterations {}, {} thread(s))",
        attempt + 1,
        robots.len(),
        cfg.algorithm,
        cfg.population,
        cfg.iterations,
        cfg.threads
    );
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| solve(&robots, &task, &cfg)))
        .map_err(panic_message);
    (ticket, task_id, r)
}

/// The pool of solver threads, each started once (a thread per request cost
/// a millisecond or more of each answer's latency) and taking jobs from one
/// shared channel: as many run at once as there are threads, and the
/// coordinator hands out at most `concurrent_solves` at a time. Results go
/// back on the event loop's channel in the order they end. The threads end
/// when the event loop drops its end of `jobs`.
struct Solver {
    jobs: smol::channel::Sender<Job>,
    /// The workers' end of `jobs`, for the threads added later.
    queue: smol::channel::Receiver<Job>,
    /// The workers' end of `results`, and for a job that cannot be handed over.
    done: smol::channel::Sender<Solved>,
    /// The results, in the order the solves end.
    results: smol::channel::Receiver<Solved>,
    threads: std::cell::Cell<usize>,
}

impl Solver {
    fn start(threads: usize) -> Result<Solver, String> {
        let (jobs, queue) = smol::channel::unbounded::<Job>();
        let (done, results) = smol::channel::unbounded::<Solved>();
        let s = Solver {
            jobs,
            queue,
            done,
            results,
            threads: std::cell::Cell::new(0),
        };
        s.grow(threads)?;
        Ok(s)
    }

    /// Starts threads until there are `n` (`concurrent_solves` may grow at
    /// run time; extra threads then wait idle).
    fn grow(&self, n: usize) -> Result<(), String> {
        while self.threads.get() < n {
            let k = self.threads.get();
            let (rx, tx) = (self.queue.clone(), self.done.clone());
            std::thread::Builder::new()
                .name(format!("solver-{k}"))
                .stack_size(64 << 20)
                .spawn(move || {
                    while let Ok(job) = rx.recv_blocking() {
                        // The receiver is gone only when the node shuts down.
                        if tx.send_blocking(run_job(job)).is_err() {
                            break;
                        }
                    }
                })
                .map_err(|e| format!("cannot start solver thread {k}: {e}"))?;
            self.threads.set(k + 1);
        }
        Ok(())
    }

    /// Hands `job` to the pool (its result comes back as usual, a failure
    /// too).
    fn solve(&self, job: Job) {
        if let Err(e) = self.jobs.try_send(job) {
            let job = e.into_inner();
            let _ = self.done.try_send((
                job.ticket,
                job.task_id,
                Err("the solver threads are gone".to_string()),
            ));
        }
    }
}

/// Publishes each marker picture, message after message.
async fn publish_markers(
    mut out: Out<MarkerArray>,
    pictures: smol::channel::Receiver<Vec<MarkerArray>>,
) {
    while let Ok(picture) = pictures.recv().await {
        for m in picture {
            out.publish(m).await;
        }
    }
}

/// The marker timer: every 1/`markers_rate_hz` s, never at 0.
fn markers_timer(p: &Params) -> smol::Timer {
    if p.markers_rate_hz > 0.0 {
        smol::Timer::interval(Duration::from_secs_f64(1.0 / p.markers_rate_hz.min(100.0)))
    } else {
        smol::Timer::never()
    }
}

fn period(p: &Params) -> Duration {
    Duration::from_secs_f64(p.status_period_s.clamp(0.001, 86_400.0))
}

fn check_period(p: &Params) -> Duration {
    Duration::from_secs_f64(p.status_period_s.clamp(0.001, CHECK_PERIOD_S))
}

/// The journal of `state_dir` and what it held (`None` without a state_dir).
fn open_journal(p: &Params) -> Result<Option<(Journal, Vec<Record>)>, String> {
    if p.state_dir.is_empty() {
        info!("state_dir is empty: no journal, a restart forgets tasks and coalitions");
        return Ok(None);
    }
    let dir = std::path::Path::new(&p.state_dir);
    let (j, loaded) = Journal::open(dir).map_err(|e| format!("parameter 'state_dir': {e}"))?;
    journal::log_warnings(j.path(), &loaded);
    info!(
        "journal {}: {} record(s) to restore",
        j.path().display(),
        loaded.records.len()
    );
    Ok(Some((j, loaded.records)))
}

/// Runs the node until `shutdown` receives (or closes). Errors are start-up
/// failures (participant, node, endpoints).
pub fn run(settings: Settings, shutdown: smol::channel::Receiver<()>) -> Result<(), String> {
    let journal = open_journal(&settings.params)?;
    let context = participant::context(&settings.env)?;
    let shared = Arc::new(Mutex::new(settings.params.clone()));
    let (param_tx, param_rx) = smol::channel::unbounded::<String>();

    let mut options = NodeOptions::new()
        .enable_rosout(true)
        // Served by `ParamServices` (descriptors with ranges and read-only flags).
        .start_parameter_services(false);
    for (n, v) in settings.params.declarations() {
        options = options.declare_parameter(n, v);
    }
    let for_validator = Arc::clone(&shared);
    let for_action = Arc::clone(&shared);
    options = options
        .parameter_validator(Box::new(move |name, value| {
            lock(&for_validator)
                .updated(name, value)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }))
        .parameter_set_action(Box::new(move |name, value| {
            let mut p = lock(&for_action);
            let next = p.updated(name, value).map_err(|e| e.to_string())?;
            if next != *p {
                *p = next;
                // Unbounded: only fails once the event loop is gone.
                let _ = param_tx.try_send(name.to_string());
            }
            Ok(())
        }));

    let node_name = NodeName::new(&settings.namespace, &settings.name).map_err(|e| {
        format!(
            "bad node name {}/{}: {e}",
            settings.namespace, settings.name
        )
    })?;
    let mut node = context
        .new_node(node_name, options)
        .map_err(|e| format!("cannot create the node: {e}"))?;
    info!(
        "node {} on ROS_DOMAIN_ID {} ({}), discovery range {}",
        node.fully_qualified_name(),
        settings.env.domain_id,
        if settings.env.localhost_only() {
            "localhost only"
        } else {
            "all interfaces"
        },
        settings.env.range
    );
    let endpoints = Endpoints::create(&mut node, &settings)?;
    let param_services = ParamServices::create(&mut node)?;
    let markers_topic = names::resolve(&settings.namespace, names::MARKERS, &settings.remaps);
    let markers_out = Out {
        publisher: advertise(&mut node, &markers_topic, qos::markers())?,
        topic: markers_topic,
        failures: 0,
    };
    // One picture waits at most: a slower writer skips pictures, never piles them up.
    let (markers_tx, markers_rx) = smol::channel::bounded::<Vec<MarkerArray>>(1);
    let spinner = node
        .spinner()
        .map_err(|e| format!("cannot start the spinner: {e}"))?;
    {
        let p = lock(&shared);
        info!(
            "algorithm {} (profile {}, population {}, iterations {}, seed {}), min_battery {}, stale_after_s {}",
            p.algorithm, p.profile, p.population, p.iterations, p.seed, p.min_battery, p.stale_after_s
        );
    }

    let Endpoints { subs, outs } = endpoints;
    let states_topic = outs.states.topic.clone();
    let transitions = Arc::new(Mutex::new(Conflating::new(CONFLATE_AFTER)));
    let transitions_out = Arc::clone(&transitions);
    let transitions_left = Arc::clone(&transitions);
    let (wake_tx, wake_rx) = smol::channel::bounded::<()>(1);
    let (answers_tx, answers_rx) = smol::channel::unbounded::<Publish>();
    let (published_tx, published_rx) = smol::channel::unbounded::<u64>();
    let (mut writer, records) = match journal {
        Some((j, records)) => (Some(journal::spawn_writer(j)?), Some(records)),
        None => (None, None),
    };
    let solver = Solver::start(concurrency(&lock(&shared)))?;
    let executor = smol::LocalExecutor::new();
    executor
        .spawn(async move {
            if let Err(e) = spinner.spin().await {
                error!("the ROS spinner stopped: {e}");
            }
        })
        .detach();
    // Publishing runs on a thread of its own: thousands of transitions a
    // request then never keep the event loop from reading its inputs (a
    // reliable keep-last reader that is not read in time loses samples).
    let (published_done_tx, published_done_rx) = smol::channel::bounded::<()>(1);
    let publishing = std::thread::Builder::new()
        .name("publish".into())
        .spawn(move || {
            smol::block_on(outs.run(transitions_out, wake_rx, answers_rx, published_tx));
            let _ = published_done_tx.try_send(());
        })
        .map_err(|e| format!("cannot start the publishing thread: {e}"))?;
    let durability = writer.as_ref().map(|w| JournalEnds {
        records: w.records.clone(),
        durable: w.durable.clone(),
        restore: records.unwrap_or_default(),
    });
    let main = event_loop(
        &node,
        &subs,
        Queues {
            transitions,
            wake: wake_tx,
            answers: answers_tx,
            markers: markers_tx,
            queued: std::cell::Cell::new(0),
        },
        &shared,
        &solver,
        param_rx,
        published_rx,
        durability,
        shutdown,
    );
    // The parameter services and the marker writer run beside the event loop
    // (same thread) and stop with it.
    let beside = futures::future::join(
        param_services.run(&node),
        publish_markers(markers_out, markers_rx),
    );
    smol::block_on(executor.run(futures::future::select(pin!(main), pin!(beside))));
    info!("shutting down");
    // Every record sent is written before the journal thread ends.
    if let Some(mut w) = writer.take() {
        drop(w.records);
        if let Some(t) = w.thread.take() {
            if t.join().is_err() {
                error!("the journal thread panicked");
            }
        }
    }
    // The event loop dropped its senders: let the publishing thread flush
    // what is queued, for a second at most.
    let done = published_done_rx.recv();
    let flushed = matches!(
        smol::block_on(executor.run(futures::future::select(
            pin!(done),
            smol::Timer::after(Duration::from_secs(1)),
        ))),
        futures::future::Either::Left(_)
    );
    if flushed {
        if publishing.join().is_err() {
            error!("the publishing thread panicked");
        }
    } else {
        warn!("outputs still queued after 1 s are dropped");
    }
    let (conflated, cancelled) = {
        let q = lock(&transitions_left);
        (q.conflated(), q.cancelled())
    };
    if conflated > 0 {
        info!(
            "{states_topic}: {conflated} state transition(s) merged into a pending one of the same robot while the writer waited ({cancelled} net-zero run(s) gone)"
        );
    }
    // Nothing runs now (the executor is only driven inside block_on). The node
    // goes first so that its stop signal still finds the spinner's channel open
    // (dropping the executor first makes ros2-client log a spurious error);
    // then the executor with the spinner task, then the context.
    drop(param_services);
    drop(subs);
    drop(node);
    drop(executor);
    drop(context);
    Ok(())
}

/// The event loop's ends of the journal.
struct JournalEnds {
    /// Record batches for the writer thread.
    records: smol::channel::Sender<Vec<Record>>,
    /// Highest durable sequence number after each write.
    durable: smol::channel::Receiver<u64>,
    /// The journal's records at start, to replay.
    restore: Vec<Record>,
}

/// Outputs waiting for their records to be durable, in order.
#[derive(Default)]
struct Held {
    items: VecDeque<(u64, Vec<Output>)>,
    durable: u64,
}

impl Held {
    /// Sends `out` now, or holds it until `needs` is durable (and behind
    /// anything held).
    fn push(&mut self, needs: Option<u64>, out: Vec<Output>, queues: &Queues) {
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
    fn durable(&mut self, upto: u64, queues: &Queues) {
        self.durable = self.durable.max(upto);
        while self.items.front().is_some_and(|(n, _)| *n <= self.durable) {
            if let Some((n, out)) = self.items.pop_front() {
                send(out, Some(n), queues);
            }
        }
    }
}

/// Queues outputs for the publishing thread, the answers (in order) before
/// the transitions (in order); the last answer carries `seq` (the journal
/// mark it completes).
fn send(out: Vec<Output>, seq: Option<u64>, queues: &Queues) {
    let last = out.iter().rposition(|o| matches!(o, Output::Assignment(_)));
    let mut transitions = Vec::new();
    for (i, o) in out.into_iter().enumerate() {
        match o {
            Output::Transition(t) => transitions.push(t),
            Output::Assignment(a) => {
                let mark = if Some(i) == last { seq } else { None };
                // Unbounded: fails only if the publishing thread is gone.
                let _ = queues.answers.try_send(Publish::Assignment(a, mark));
            }
        }
    }
    queues.transitions(transitions);
}

#[allow(clippy::too_many_arguments)]
async fn event_loop(
    node: &Node,
    subs: &Subs,
    queues: Queues,
    shared: &Mutex<Params>,
    solver: &Solver,
    param_rx: smol::channel::Receiver<String>,
    published_rx: smol::channel::Receiver<u64>,
    durability: Option<JournalEnds>,
    shutdown: smol::channel::Receiver<()>,
) {
    let start = Instant::now();
    let now = || start.elapsed().as_secs_f64();
    let mut current = lock(shared).clone();
    let mut coord = Coordinator::with_params(&current);
    let mut held = Held::default();
    let (records_tx, durable_rx) = match durability {
        Some(d) => {
            coord.enable_journal();
            let r = coord.restore(d.restore, now());
            info!(
                "restored from the journal: {} record(s), {} request(s) queued again, {} active task(s) with {} member(s), {} answer(s) possibly unpublished; publishing {} answer(s) again{}",
                r.records,
                r.queued,
                r.active,
                r.members,
                r.unpublished,
                r.republish.len(),
                if r.hold_until > 0.0 {
                    format!(
                        "; requests and repairs wait {:.1} s for the fleet to report",
                        r.hold_until
                    )
                } else {
                    String::new()
                }
            );
            send(
                r.republish.into_iter().map(Output::Assignment).collect(),
                None,
                &queues,
            );
            (Some(d.records), Some(d.durable))
        }
        None => (None, None),
    };
    // A receiver that never brings anything when there is no journal.
    let (_never_tx, never_rx) = smol::channel::unbounded::<u64>();
    let mut durable_rx = pin!(durable_rx.unwrap_or(never_rx));
    let mut published_rx = pin!(published_rx);
    let mut solved_rx = pin!(solver.results.clone());
    let mut param_rx = pin!(param_rx);
    let mut shutdown = pin!(shutdown.fuse());

    let mut caps = pin!(subs.caps.async_stream());
    let mut battery = pin!(subs.battery.async_stream());
    let mut pose = pin!(subs.pose.async_stream());
    let mut requests = pin!(subs.requests.async_stream());
    let mut events = pin!(subs.events.async_stream());
    let mut timer = smol::Timer::interval(period(&current)).fuse();
    let mut check = smol::Timer::interval(check_period(&current)).fuse();
    let mut markers_tick = markers_timer(&current).fuse();
    let mut scene = Scene::new();
    let mut pictures_skipped: u64 = 0;

    let mut status_out = Vec::new();
    // The last snapshot: its number, when, and what the fleet had then.
    let mut snapshot_no: u32 = 0;
    let mut snapshot_at = f64::NEG_INFINITY;
    let mut snapshot_of: Option<(u64, usize)> = None;
    let mut read_errors: u64 = 0;
    let mut last_dropped: u64 = 0;
    let mut last_drop_report = 0.0;
    status_out.push(coord.status());
    info!("ready");

    loop {
        let mut out: Vec<Output> = Vec::new();
        let mut read_error: Option<(&str, String)> = None;
        let mut stop = false;
        let mut ticked = false;
        let mut checked = false;
        let mut drain_requests = false;
        let mut draw = false;
        let mut param_changed: Option<String> = None;
        select! {
            r = caps.select_next_some() => match r {
                Ok((m, _)) => out.extend(coord.on_capabilities(m, now())),
                Err(e) => read_error = Some((names::CAPABILITIES, e.to_string())),
            },
            r = battery.select_next_some() => match r {
                Ok((m, _)) => out.extend(coord.on_battery(m, now())),
                Err(e) => read_error = Some((names::BATTERY, e.to_string())),
            },
            r = pose.select_next_some() => match r {
                Ok((m, _)) => out.extend(coord.on_pose(m, now())),
                Err(e) => read_error = Some((names::POSE, e.to_string())),
            },
            r = requests.select_next_some() => match r {
                Ok((m, _)) => {
                    scene.on_request(&m);
                    out.extend(coord.on_request(m));
                    drain_requests = true;
                }
                Err(e) => read_error = Some((names::TASK_REQUESTS, e.to_string())),
            },
            r = events.select_next_some() => match r {
                Ok((m, _)) => {
                    scene.on_event(&m);
                    coord.on_event(m, &mut out)
                }
                Err(e) => read_error = Some((names::TASK_EVENTS, e.to_string())),
            },
            _ = timer.select_next_some() => ticked = true,
            _ = check.select_next_some() => checked = true,
            _ = markers_tick.select_next_some() => draw = true,
            upto = durable_rx.select_next_some() => held.durable(upto, &queues),
            seq = published_rx.select_next_some() => coord.mark_published(seq),
            (ticket, task_id, result) = solved_rx.select_next_some() => {
                debug!("task {task_id:?}: solve finished");
                coord.on_solved(ticket, result, &mut out);
                status_out.push(coord.status());
            },
            name = param_rx.select_next_some() => param_changed = Some(name),
            _ = shutdown.next() => stop = true,
            complete => stop = true,
        }
        if stop {
            break;
        }
        if drain_requests {
            // Every request already received, without waiting.
            for _ in 0..DRAIN_MAX {
                match futures::FutureExt::now_or_never(requests.next()) {
                    Some(Some(Ok((m, _)))) => {
                        scene.on_request(&m);
                        out.extend(coord.on_request(m));
                    }
                    Some(Some(Err(e))) => read_error = Some((names::TASK_REQUESTS, e.to_string())),
                    _ => break,
                }
            }
        }
        if let Some((topic, e)) = read_error {
            read_errors += 1;
            if read_errors == 1 || read_errors.is_multiple_of(1000) {
                warn!("{topic}: cannot read a message ({read_errors} read error(s) so far): {e}");
            }
        }
        if checked {
            let n = out.len();
            coord.tick(now(), &mut out);
            if out.len() != n {
                status_out.push(coord.status());
            }
        }
        if ticked {
            let t = now();
            status_out.push(coord.status());
            let state = (queues.queued.get(), coord.fleet().len());
            let due = t - snapshot_at >= SNAPSHOT_PERIOD_S && snapshot_of != Some(state);
            // Not while outputs wait for the journal: a snapshot never shows
            // what is not durable yet.
            if due && held.items.is_empty() {
                snapshot_no = snapshot_no.wrapping_add(1);
                for m in coord.snapshot(snapshot_no, SNAPSHOT_CHUNK) {
                    let _ = queues.answers.try_send(Publish::Snapshot(m));
                }
                snapshot_at = t;
                snapshot_of = Some(state);
            }
            let dropped = coord.fleet().dropped_total();
            if dropped != last_dropped && t - last_drop_report >= 10.0 {
                let by: Vec<String> = coord
                    .fleet()
                    .dropped()
                    .into_iter()
                    .filter(|(_, n)| *n > 0)
                    .map(|(r, n)| format!("{r}: {n}"))
                    .collect();
                info!(
                    "invalid robot messages dropped so far: {dropped} ({})",
                    by.join(", ")
                );
                last_dropped = dropped;
                last_drop_report = t;
            }
        }
        if let Some(name) = param_changed {
            let next = lock(shared).clone();
            for n in next.changed(&current) {
                if let Some(v) = next.get(n) {
                    info!("parameter {n} = {v:?}");
                    // Mirror a derived complement into the node's store.
                    if n != name && node.get_parameter(n).as_ref() != Some(&v) {
                        if let Err(e) = node.set_parameter(n, v) {
                            warn!("cannot update parameter {n}: {e}");
                        }
                    }
                }
            }
            coord.set_params(&next);
            if next.markers_rate_hz != current.markers_rate_hz {
                markers_tick = markers_timer(&next).fuse();
            }
            if next.status_period_s != current.status_period_s {
                timer = smol::Timer::interval(period(&next)).fuse();
                check = smol::Timer::interval(check_period(&next)).fuse();
            }
            current = lock(shared).clone();
        }
        if coord.queued() > coord.solving() && !coord.is_holding(now()) {
            let snapshot = lock(shared).clone();
            if let Err(e) = solver.grow(concurrency(&snapshot)) {
                warn!("{e}");
            }
            let n = out.len();
            let started = coord.start_next(&snapshot, now(), &mut out, |job| solver.solve(job));
            if started > 0 || out.len() != n {
                status_out.push(coord.status());
            }
        }
        for o in &out {
            if let Output::Assignment(a) = o {
                scene.on_assignment(a, now());
            }
        }
        if draw {
            let picture = scene.picture(
                coord.fleet(),
                &current.markers_frame_id,
                now(),
                MAX_MESSAGE_BYTES,
            );
            if queues.markers.try_send(picture).is_err() {
                pictures_skipped += 1;
                if pictures_skipped == 1 || pictures_skipped.is_multiple_of(100) {
                    debug!(
                        "{}: the writer is behind, {pictures_skipped} marker update(s) skipped",
                        names::MARKERS
                    );
                }
            }
        }
        // Records first (to the writer thread), then the outputs, held until
        // their records are durable.
        let records = coord.take_records();
        let needs = records.last().map(Record::seq);
        if let (Some(tx), false) = (&records_tx, records.is_empty()) {
            // Unbounded: fails only if the writer thread is gone.
            if tx.try_send(records).is_err() {
                error!("the journal thread is gone: the node's state is NOT safe against a crash");
            }
        }
        held.push(needs.filter(|_| records_tx.is_some()), out, &queues);
        for s in status_out.drain(..) {
            let _ = queues.answers.try_send(Publish::Status(s));
        }
    }
    if coord.is_solving() {
        info!("a solve is still running; it is abandoned (its request stays journaled)");
    }
    // Publish what waits for the journal, for a second at most.
    let deadline = smol::Timer::after(Duration::from_secs(1));
    let mut deadline = pin!(futures::FutureExt::fuse(deadline));
    while !held.items.is_empty() {
        select! {
            upto = durable_rx.select_next_some() => held.durable(upto, &queues),
            _ = deadline.as_mut() => break,
            complete => break,
        }
    }
}
