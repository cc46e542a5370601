//! The event loop: one method per event source (a robot message, a request,
//! a task event, a solve's end, the status, check and marker timers, a
//! parameter change, a durability report), each feeding the application
//! layer and handing what it says to publish to the publishing queues, held
//! until the journal has the records it was made with.
mod failover;

use std::pin::pin;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use futures::{select, FutureExt, StreamExt};
use log::{debug, error, info, warn};
use ros2_client::Node;

use crate::app::journal::Write;
use crate::app::{
    concurrency, count_and_log_now, Answer, App, Done, Output, Params, Record, RobotUpdate,
};
use crate::ros::markers::{Scene, MAX_MESSAGE_BYTES};
use crate::ros::msgs::{FleetStatus, TaskEvent, TaskRequest};
use crate::ros::{convert, names};

use super::endpoints::Subs;
use super::publishing::{Held, Publish, Queues};
use super::solver_pool::Solver;
use super::{
    check_period, lock, markers_timer, period, JournalEnds, DRAIN_MAX, SNAPSHOT_CHUNK,
    SNAPSHOT_PERIOD_S,
};

/// What the loop needs from the node around it.
pub(super) struct Context<'a> {
    pub(super) node: &'a Node,
    pub(super) subs: &'a Subs,
    pub(super) queues: Queues,
    /// The parameters, shared with the parameter services.
    pub(super) shared: &'a Mutex<Params>,
    pub(super) solver: &'a Solver,
    /// Names of parameters set through the services.
    pub(super) param_rx: smol::channel::Receiver<String>,
    /// Journal marks of the answers handed to DDS.
    pub(super) published_rx: smol::channel::Receiver<u64>,
    pub(super) journal: Option<JournalEnds>,
    pub(super) shutdown: smol::channel::Receiver<()>,
}

/// The last snapshot: its number, when, and what the fleet had then.
#[derive(Default)]
struct Snapshots {
    number: u32,
    at: Option<f64>,
    of: Option<(u64, usize)>,
}

/// The loop's state between events.
struct EventLoop<'a> {
    node: &'a Node,
    queues: Queues,
    shared: &'a Mutex<Params>,
    solver: &'a Solver,
    app: App,
    current: Params,
    held: Held,
    records_tx: Option<smol::channel::Sender<Write>>,
    fo: failover::Failover,
    scene: Scene,
    start: Instant,
    /// Statuses to publish after this event's outputs.
    status_out: Vec<FleetStatus>,
    snapshots: Snapshots,
    read_errors: u64,
    last_dropped: u64,
    last_drop_report: f64,
    pictures_skipped: u64,
}

/// The timers, made anew when their periods change.
struct Timers {
    status: futures::stream::Fuse<smol::Timer>,
    check: futures::stream::Fuse<smol::Timer>,
    markers: futures::stream::Fuse<smol::Timer>,
    /// Announcements and role decisions, every lease / 5.
    leader: futures::stream::Fuse<smol::Timer>,
}

impl Timers {
    fn new(p: &Params) -> Timers {
        Timers {
            status: StreamExt::fuse(smol::Timer::interval(period(p))),
            check: StreamExt::fuse(smol::Timer::interval(check_period(p))),
            markers: StreamExt::fuse(markers_timer(p)),
            leader: StreamExt::fuse(leader_timer(p)),
        }
    }
}

fn leader_timer(p: &Params) -> smol::Timer {
    smol::Timer::interval(Duration::from_secs_f64(p.failover_lease_s / 5.0))
}

/// Runs the loop until the shutdown signal, then publishes what waits for
/// the journal (for a second at most).
pub(super) async fn run(cx: Context<'_>) {
    let Context {
        subs,
        param_rx,
        published_rx,
        journal,
        shutdown,
        ..
    } = cx;
    let mut l = EventLoop::new(cx.node, cx.queues, cx.shared, cx.solver);
    // A receiver that never brings anything when there is no journal.
    let (_never_tx, never_rx) = smol::channel::unbounded::<u64>();
    let mut durable_rx = pin!(journal.map_or(never_rx, |j| l.open(j)));
    let mut published_rx = pin!(published_rx);
    let mut solved_rx = pin!(l.solver.results.clone());
    let mut param_rx = pin!(param_rx);
    let mut shutdown = pin!(shutdown.fuse());
    let mut caps = pin!(subs.caps.async_stream());
    let mut battery = pin!(subs.battery.async_stream());
    let mut pose = pin!(subs.pose.async_stream());
    let mut requests = pin!(subs.requests.async_stream());
    let mut events = pin!(subs.events.async_stream());
    let mut leader = pin!(subs.leader.async_stream());
    let mut journal_in = pin!(subs.journal.async_stream());
    let mut timers = Timers::new(&l.current);
    let mut wake = FutureExt::fuse(smol::Timer::never()); // the planning window's end
    l.announce();
    info!("ready");
    loop {
        let mut out: Vec<Output> = Vec::new();
        let mut draw = false;
        select! {
            r = caps.select_next_some() => l.read(r, names::CAPABILITIES, |l, m| l.robot(convert::capabilities(m), &mut out)),
            r = battery.select_next_some() => l.read(r, names::BATTERY, |l, m| l.robot(convert::battery(m), &mut out)),
            r = pose.select_next_some() => l.read(r, names::POSE, |l, m| l.robot(convert::pose(m), &mut out)),
            r = requests.select_next_some() => {
                l.read(r, names::TASK_REQUESTS, |l, m| l.request(m, &mut out));
                // Every request already received, without waiting.
                for _ in 0..DRAIN_MAX {
                    let Some(Some(r)) = requests.next().now_or_never() else { break };
                    l.read(r, names::TASK_REQUESTS, |l, m| l.request(m, &mut out));
                }
            },
            r = events.select_next_some() => l.read(r, names::TASK_EVENTS, |l, m| l.event(m, &mut out)),
            r = leader.select_next_some() => l.read(r, names::LEADER, |l, m| l.on_leader(m, &mut out)),
            r = journal_in.select_next_some() => l.read(r, names::JOURNAL, |l, m| l.on_records(m)),
            _ = timers.leader.select_next_some() => l.leader_tick(&mut out),
            _ = timers.status.select_next_some() => l.status_tick(),
            _ = timers.check.select_next_some() => l.check(&mut out),
            _ = timers.markers.select_next_some() => draw = true,
            upto = durable_rx.select_next_some() => l.durable(upto),
            seq = published_rx.select_next_some() => if l.is_active() { l.app.mark_published(seq) },
            s = solved_rx.select_next_some() => l.solved(s, &mut out),
            _ = wake => {},
            name = param_rx.select_next_some() => l.param_changed(&name, &mut timers),
            _ = shutdown.next() => break,
            complete => break,
        }
        l.start_solves(&mut out);
        wake = l.wake_timer().unwrap_or(wake);
        l.after(out, draw);
    }
    l.finish(&mut durable_rx).await;
}

impl<'a> EventLoop<'a> {
    fn new(
        node: &'a Node,
        queues: Queues,
        shared: &'a Mutex<Params>,
        solver: &'a Solver,
    ) -> EventLoop<'a> {
        let current = lock(shared).clone();
        let mut app = App::new(&current);
        app.enable_journal();
        app.start_following();
        let fo = failover::Failover::new(&node.fully_qualified_name(), &current, Vec::new(), 0.0);
        EventLoop {
            node,
            queues,
            shared,
            solver,
            app,
            current,
            held: Held::default(),
            records_tx: None,
            fo,
            scene: Scene::new(),
            start: Instant::now(),
            status_out: Vec::new(),
            snapshots: Snapshots::default(),
            read_errors: 0,
            last_dropped: 0,
            last_drop_report: 0.0,
            pictures_skipped: 0,
        }
    }
}

impl EventLoop<'_> {
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Keeps the journal's ends and its records (replayed if this instance
    /// becomes active on them); returns the durability reports.
    fn open(&mut self, j: JournalEnds) -> smol::channel::Receiver<u64> {
        let name = self.node.fully_qualified_name();
        self.fo = failover::Failover::new(&name, &self.current, j.restore, self.now());
        self.records_tx = Some(j.records);
        j.durable
    }

    /// Replays the own journal's records into the app; returns the answers
    /// to publish again.
    fn restore(&mut self, records: Vec<Record>, now: f64) -> Vec<Answer> {
        let mut app = App::new(&self.current);
        app.enable_journal();
        let r = app.restore(records, now);
        // The robots heard while listening at start stay known.
        app.adopt_robots(&self.app, now);
        self.app = app;
        let hold = if r.hold_until > 0.0 {
            format!(
                "; requests and repairs wait {:.1} s for the fleet to report",
                r.hold_until
            )
        } else {
            String::new()
        };
        info!(
            "restored from the journal: {} record(s), {} request(s) queued again, {} active task(s) with {} member(s), {} answer(s) possibly unpublished; publishing {} answer(s) again{hold}",
            r.records, r.queued, r.active, r.members, r.unpublished, r.republish.len()
        );
        r.republish
    }

    /// A message read from `topic`, or a read error (counted, logged
    /// sparingly).
    fn read<M, E: std::fmt::Display>(
        &mut self,
        r: Result<(M, impl Sized), E>,
        topic: &str,
        then: impl FnOnce(&mut Self, M),
    ) {
        match r {
            Ok((m, _)) => then(self, m),
            Err(e) => {
                if count_and_log_now(&mut self.read_errors, 1000) {
                    let n = self.read_errors;
                    warn!("{topic}: cannot read a message ({n} read error(s) so far): {e}");
                }
            }
        }
    }

    fn robot(&mut self, u: RobotUpdate, out: &mut Vec<Output>) {
        let now = self.now();
        out.extend(self.app.robot(u, now));
    }

    /// A request: taken while active, else kept until a replicated record
    /// matches it (or a takeover takes it).
    fn request(&mut self, m: TaskRequest, out: &mut Vec<Output>) {
        self.scene.on_request(&m);
        let r = convert::request(m);
        match self.is_active() {
            true => out.extend(self.app.request(r)),
            false => self.heard_request(r),
        }
    }

    fn event(&mut self, m: TaskEvent, out: &mut Vec<Output>) {
        self.scene.on_event(&m);
        let Some(e) = convert::event(m) else { return };
        match self.is_active() {
            true => self.app.event(e, out),
            false => self.heard_event(e),
        }
    }

    fn solved(&mut self, done: Done, out: &mut Vec<Output>) {
        self.app.done(done, out);
        self.push_status();
    }

    fn push_status(&mut self) {
        self.status_out
            .push(convert::fleet_status(self.app.status()));
    }

    /// The staleness check and the repairs.
    fn check(&mut self, out: &mut Vec<Output>) {
        let n = out.len();
        let now = self.now();
        self.app.tick(now, out);
        if out.len() != n {
            self.push_status();
        }
    }

    /// The status timer: a status, a snapshot when due, the drop report
    /// (none of them while not active).
    fn status_tick(&mut self) {
        if !self.is_active() {
            return;
        }
        let t = self.now();
        self.push_status();
        let state = (self.queues.queued.get(), self.app.fleet().len());
        let s = &mut self.snapshots;
        let due = s.at.is_none_or(|at| t - at >= SNAPSHOT_PERIOD_S) && s.of != Some(state);
        // Not while outputs wait for the journal: a snapshot never shows
        // what is not durable yet.
        if due && self.held.is_empty() {
            s.number = s.number.wrapping_add(1);
            for m in convert::snapshot(&self.app.snapshot(), s.number, SNAPSHOT_CHUNK) {
                let _ = self.queues.answers.try_send(Publish::Snapshot(m));
            }
            s.at = Some(t);
            s.of = Some(state);
        }
        self.report_drops(t);
    }

    /// Every 10 s at most, the invalid robot messages dropped so far.
    fn report_drops(&mut self, t: f64) {
        let fleet = self.app.fleet();
        let dropped = fleet.dropped_total();
        if dropped == self.last_dropped || t - self.last_drop_report < 10.0 {
            return;
        }
        let by: Vec<String> = fleet
            .dropped()
            .into_iter()
            .filter(|(_, n)| *n > 0)
            .map(|(r, n)| format!("{r}: {n}"))
            .collect();
        info!(
            "invalid robot messages dropped so far: {dropped} ({})",
            by.join(", ")
        );
        self.last_dropped = dropped;
        self.last_drop_report = t;
    }

    /// A parameter was set through the services: applied, its derived
    /// complement mirrored into the node's store, timers made anew.
    fn param_changed(&mut self, name: &str, timers: &mut Timers) {
        let next = lock(self.shared).clone();
        for n in next.changed(&self.current) {
            let Some(v) = next.get(n) else { continue };
            info!("parameter {n} = {v:?}");
            if n != name && self.node.get_parameter(n).as_ref() != Some(&v) {
                if let Err(e) = self.node.set_parameter(n, v) {
                    warn!("cannot update parameter {n}: {e}");
                }
            }
        }
        self.app.set_params(&next);
        if next.markers_rate_hz != self.current.markers_rate_hz {
            timers.markers = StreamExt::fuse(markers_timer(&next));
        }
        if next.status_period_s != self.current.status_period_s {
            let t = Timers::new(&next);
            (timers.status, timers.check) = (t.status, t.check);
        }
        if next.failover_lease_s != self.current.failover_lease_s {
            timers.leader = StreamExt::fuse(leader_timer(&next));
            self.fo.roles.set_lease(next.failover_lease_s);
        }
        self.current = lock(self.shared).clone();
    }

    /// A timer for the end of the planning window, when requests wait for it.
    fn wake_timer(&self) -> Option<futures::future::Fuse<smol::Timer>> {
        if !self.is_active() {
            return None;
        }
        let at = self.app.wake_at(&self.current)?;
        let t = self.start + Duration::from_secs_f64(at.max(0.0));
        Some(FutureExt::fuse(smol::Timer::at(t)))
    }

    /// Hands out the solves the window has room for.
    fn start_solves(&mut self, out: &mut Vec<Output>) {
        let now = self.now();
        let idle = self.app.queued() <= self.app.solving() || self.app.is_holding(now);
        if idle || !self.is_active() {
            return;
        }
        let snapshot = lock(self.shared).clone();
        if let Err(e) = self.solver.grow(concurrency(&snapshot)) {
            warn!("{e}");
        }
        let n = out.len();
        let solver = self.solver;
        let started = self
            .app
            .start_work(&snapshot, now, out, |work| solver.solve(work));
        if started > 0 || out.len() != n {
            self.push_status();
        }
    }

    /// After each event: the markers, the records to the writer and to the
    /// standbys, the outputs (held until their records are durable, and
    /// applied by a live standby), the statuses. Nothing while not active.
    fn after(&mut self, out: Vec<Output>, draw: bool) {
        if !self.is_active() {
            self.status_out.clear();
            return;
        }
        let now = self.now();
        for o in &out {
            if let Output::Answer(a) = o {
                self.scene.on_assignment(a, now);
            }
        }
        if draw {
            self.draw(now);
        }
        let records = self.app.take_records();
        let needs = records.last().map(Record::seq);
        if let Some(seq) = needs {
            self.replicate(&records);
            match &self.records_tx {
                // Unbounded: fails only if the writer thread is gone.
                Some(tx) => {
                    if tx.try_send(Write::Append(records)).is_err() {
                        error!("the journal thread is gone: the node's state is NOT safe against a crash");
                    }
                }
                None => self.made(seq),
            }
        }
        self.held.push(needs, out, &self.queues);
        self.release(now);
        for s in self.status_out.drain(..) {
            let _ = self.queues.answers.try_send(Publish::Status(s));
        }
    }

    fn draw(&mut self, now: f64) {
        let frame = &self.current.markers_frame_id;
        let picture = self
            .scene
            .picture(self.app.fleet(), frame, now, MAX_MESSAGE_BYTES);
        let skipped = self.queues.markers.try_send(picture).is_err();
        if skipped && count_and_log_now(&mut self.pictures_skipped, 100) {
            let n = self.pictures_skipped;
            debug!(
                "{}: the writer is behind, {n} marker update(s) skipped",
                names::MARKERS
            );
        }
    }

    /// At shutdown: publishes what waits for the journal, for a second at
    /// most.
    async fn finish(&mut self, durable_rx: &mut std::pin::Pin<&mut smol::channel::Receiver<u64>>) {
        if self.app.is_solving() {
            info!("a solve is still running; it is abandoned (its request stays journaled)");
        }
        let deadline = smol::Timer::after(Duration::from_secs(1));
        let mut deadline = pin!(FutureExt::fuse(deadline));
        while !self.held.is_empty() {
            select! {
                upto = durable_rx.select_next_some() => self.durable(upto),
                _ = deadline.as_mut() => break,
                complete => break,
            }
        }
    }
}
