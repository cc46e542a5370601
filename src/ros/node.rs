//! The node: participant, endpoints, parameter services and the event loop.
//!
//! One smol thread runs the ros2-client spinner (discovery, parameter
//! services) and the event loop, which selects over the five subscriptions,
//! the status and staleness timers, the solvers' results, the journal's
//! durability reports, parameter changes and the shutdown signal. A
//! publishing thread writes the event loop's outputs (a full reliable send
//! window then delays outputs, never inputs; see `Outs::run`). Answers and
//! fleet status go out ahead of state transitions: an answer is handed to DDS
//! before the transitions of the fleet update it made (the application layer
//! gives it first), and transitions wait in a queue of their own that conflates a
//! robot's pending transitions ([`super::backlog`]): a slow `robot_states`
//! subscriber delays them but loses none that matters. The behaviour itself
//! is in [`crate::app`]; this module only moves messages, converting them
//! at the edge ([`super::convert`]). A request that
//! arrives makes the event loop take every request already received, so a
//! burst is read before the reader's history overflows. Solves run on a pool
//! of solver threads (see `Solver`; as many as `concurrent_solves` allows),
//! so the subscriptions keep being served meanwhile; the application layer
//! commits their results in arrival order.
//!
//! Parameters live in an `Arc<Mutex<Params>>` shared with ros2-client's
//! parameter validator and set action: every set through the parameter
//! services is checked with `Params::updated`, stored, and announced to the
//! event loop, which applies it (staleness limit, status period) and mirrors a
//! derived complement (`alpha` set alone moves `beta`) into the node's
//! parameter store. Every request takes a snapshot of the parameters when its
//! solve starts.
//!
//! With a `state_dir`, the node keeps the journal of [`crate::app::journal`]:
//! it is replayed into the application layer before the event loop starts (the possibly
//! unpublished answers and the active assignments are published again first),
//! and a writer thread appends its records. The outputs made
//! with records are held until the writer reports them durable (fsync), so
//! nothing is published before its record is on disk; outputs made without
//! records keep their place behind held ones. The publishing thread reports
//! which answers it has handed to DDS, and the event loop journals that mark.
//!
//! Staleness is checked every [`CHECK_PERIOD_S`] (or every `status_period_s`
//! if shorter), so a lost member is repaired soon after `stale_after_s`.
use std::pin::pin;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use log::{error, info};
use ros2_client::{Context, Node, NodeName, NodeOptions};

use crate::app::journal::{self, Journal, Record, Writer};
use crate::app::{concurrency, Params};

use super::args::RosEnv;
use super::marker_msgs::MarkerArray;
use super::param_services::ParamServices;
use super::participant;
use super::start_error::StartError;

mod endpoints;
mod event_loop;
mod publishing;
mod solver_pool;

use endpoints::Endpoints;
use publishing::{publish_markers, Publishing};
use solver_pool::Solver;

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

/// Longest time between two staleness checks (and repair passes), seconds.
pub const CHECK_PERIOD_S: f64 = 0.1;

/// Robots per chunk of `coalition/robot_states_snapshot` (about 30 KB with
/// ids and task ids of a dozen characters: far below the 200 KB beyond which
/// Fast DDS's default socket buffer loses messages).
pub const SNAPSHOT_CHUNK: usize = 1000;

/// Shortest time between two snapshots, seconds (one is published only when
/// the fleet state changed since the last).
pub const SNAPSHOT_PERIOD_S: f64 = 2.0;

/// Most requests (or events) taken from the reader in one go once one came:
/// a burst is absorbed before the reader's keep-last history overflows.
const DRAIN_MAX: usize = 1000;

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
fn open_journal(p: &Params) -> Result<Option<(Journal, Vec<Record>)>, StartError> {
    if p.state_dir.is_empty() {
        info!("state_dir is empty: no journal, a restart forgets tasks and coalitions");
        return Ok(None);
    }
    let dir = std::path::Path::new(&p.state_dir);
    let (j, loaded) = Journal::open(dir)?;
    journal::log_warnings(j.path(), &loaded);
    info!(
        "journal {}: {} record(s) to restore",
        j.path().display(),
        loaded.records.len()
    );
    Ok(Some((j, loaded.records)))
}

/// The event loop's ends of the journal.
struct JournalEnds {
    /// Record batches (and restarts) for the writer thread.
    records: smol::channel::Sender<journal::Write>,
    /// Highest durable sequence number after each write.
    durable: smol::channel::Receiver<u64>,
    /// The journal's records at start, to replay.
    restore: Vec<Record>,
}

/// The node with its parameters declared: every set through the parameter
/// services is checked against the shared parameters, stored, and its name
/// sent on `changed`.
fn create_node(
    context: &Context,
    settings: &Settings,
    shared: &Arc<Mutex<Params>>,
    changed: smol::channel::Sender<String>,
) -> Result<Node, StartError> {
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        // Served by `ParamServices` (descriptors with ranges and read-only flags).
        .start_parameter_services(false);
    for (n, v) in settings.params.declarations() {
        options = options.declare_parameter(n, v);
    }
    let for_validator = Arc::clone(shared);
    let for_action = Arc::clone(shared);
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
                let _ = changed.try_send(name.to_string());
            }
            Ok(())
        }));
    let (ns, name) = (&settings.namespace, &settings.name);
    let node_name = NodeName::new(ns, name)
        .map_err(|e| StartError::name("node", &format!("{ns}/{name}"), &e))?;
    let node = context
        .new_node(node_name, options)
        .map_err(|e| StartError::middleware("create the node")(&e))?;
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
    Ok(node)
}

/// The journal's writer thread and the event loop's ends of it.
fn start_writer(
    journal: Option<(Journal, Vec<Record>)>,
) -> Result<(Option<Writer>, Option<JournalEnds>), StartError> {
    let Some((j, restore)) = journal else {
        return Ok((None, None));
    };
    let w = journal::spawn_writer(j)?;
    let ends = JournalEnds {
        records: w.records.clone(),
        durable: w.durable.clone(),
        restore,
    };
    Ok((Some(w), Some(ends)))
}

/// Every record sent is written before the journal thread ends.
fn close_writer(writer: Option<Writer>) {
    if let Some(mut w) = writer {
        drop(w.records);
        if let Some(t) = w.thread.take() {
            if t.join().is_err() {
                error!("the journal thread panicked");
            }
        }
    }
}

/// Starts ros2-client's spinner (discovery, parameter services) on `executor`.
fn spin(node: &mut Node, executor: &smol::LocalExecutor<'_>) -> Result<(), StartError> {
    let spinner = node
        .spinner()
        .map_err(|e| StartError::middleware("start the spinner")(&e))?;
    executor
        .spawn(async move {
            if let Err(e) = spinner.spin().await {
                error!("the ROS spinner stopped: {e}");
            }
        })
        .detach();
    Ok(())
}

fn log_solver(p: &Params) {
    info!(
        "algorithm {} (profile {}, population {}, iterations {}, seed {}), min_battery {}, stale_after_s {}",
        p.algorithm, p.profile, p.population, p.iterations, p.seed, p.min_battery, p.stale_after_s
    );
}

/// Runs the node until `shutdown` receives (or closes). Errors are start-up
/// failures (participant, node, endpoints).
pub fn run(settings: Settings, shutdown: smol::channel::Receiver<()>) -> Result<(), StartError> {
    let journal = open_journal(&settings.params)?;
    let context = participant::context(&settings.env)?;
    let shared = Arc::new(Mutex::new(settings.params.clone()));
    let (param_tx, param_rx) = smol::channel::unbounded::<String>();
    let mut node = create_node(&context, &settings, &shared, param_tx)?;
    let Endpoints {
        subs,
        outs,
        markers: markers_out,
    } = Endpoints::create(&mut node, &settings)?;
    let param_services = ParamServices::create(&mut node)?;
    // One picture waits at most: a slower writer skips pictures, never piles them up.
    let (markers_tx, markers_rx) = smol::channel::bounded::<Vec<MarkerArray>>(1);
    let executor = smol::LocalExecutor::new();
    spin(&mut node, &executor)?;
    log_solver(&lock(&shared));
    let (publishing, queues, published_rx) = Publishing::start(outs, markers_tx)?;
    let (writer, journal) = start_writer(journal)?;
    let solver = Solver::start(concurrency(&lock(&shared)))?;
    let main = event_loop::run(event_loop::Context {
        node: &node,
        subs: &subs,
        queues,
        shared: &shared,
        solver: &solver,
        param_rx,
        published_rx,
        journal,
        shutdown,
    });
    // The parameter services and the marker writer run beside the event loop
    // (same thread) and stop with it.
    let beside = futures::future::join(
        param_services.run(&node),
        publish_markers(markers_out, markers_rx),
    );
    smol::block_on(executor.run(futures::future::select(pin!(main), pin!(beside))));
    info!("shutting down");
    close_writer(writer);
    publishing.finish(&executor);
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
