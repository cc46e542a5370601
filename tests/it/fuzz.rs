//! Bad input at volume, in process: property-based fuzzing (proptest) of scenario
//! parsing, of the CDR decoding and validation of every incoming message, and of
//! the node's application layer under random sequences of valid and malformed
//! messages.
//! Every case must end in an answer or an error naming a field, never a panic, and
//! the fleet state must stay consistent (no robot in two coalitions).
//!
//! The seeds in `tests/data/fuzz/` (valid and near-valid inputs) are the corpus the
//! mutations start from; proptest's own shrinking finds minimal failing inputs.
use coalition::app::interface::{Constraint, Need};
use coalition::app::{
    Answer, App, Event, EventKind, Output, Params, Record, Request, RobotUpdate, Status,
};
use coalition::core::fleet::{Capabilities, RobotState};
use coalition::core::model::Scenario;
use coalition::ros::convert;
use coalition::ros::msgs::{
    Header, LocationalConstraint, Point, RobotBattery, RobotCapabilities, RobotPose, SubTask,
    TaskEvent, TaskRequest,
};
use proptest::prelude::*;
use rustdds::serialization::{deserialize_from_cdr_with_rep_id, to_writer_with_rep_id};
use rustdds::RepresentationIdentifier as Rep;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::HashMap;

fn corpus(name: &str) -> String {
    let path = format!("{}/tests/data/fuzz/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn cdr<T: Serialize>(v: &T) -> Vec<u8> {
    let mut out = Vec::new();
    to_writer_with_rep_id(&mut out, v, Rep::CDR_LE).expect("serialize");
    out
}

fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Option<T> {
    deserialize_from_cdr_with_rep_id::<T>(bytes, Rep::CDR_LE)
        .ok()
        .map(|(v, _)| v)
}

/// Replaces the `k`-th number of a JSON text by `x` (a structure-aware mutation).
fn replace_number(text: &str, k: usize, x: &str) -> String {
    let bytes = text.as_bytes();
    let mut count = 0;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let starts = (c == b'-' || c.is_ascii_digit())
            && (i == 0 || matches!(bytes[i - 1], b':' | b',' | b'[' | b' '));
        if starts {
            let mut j = i + 1;
            while j < bytes.len()
                && matches!(bytes[j], b'0'..=b'9' | b'.' | b'e' | b'E' | b'-' | b'+')
            {
                j += 1;
            }
            if count == k {
                return format!("{}{}{}", &text[..i], x, &text[j..]);
            }
            count += 1;
            i = j;
        } else {
            i += 1;
        }
    }
    text.to_string()
}

/// How many numbers `tests/data/fuzz/scenario.json` holds (12 robots of 12
/// numbers, 34 in the task); `every_corpus_number_is_mutable` checks it.
const SCENARIO_NUMBERS: usize = 178;

#[test]
fn every_corpus_number_is_mutable() {
    let base = corpus("scenario.json");
    assert_ne!(replace_number(&base, SCENARIO_NUMBERS - 1, "X"), base);
    assert_eq!(replace_number(&base, SCENARIO_NUMBERS, "X"), base);
    // The last number is the task's last criteria weight.
    let last = replace_number(&base, SCENARIO_NUMBERS - 1, "X");
    assert!(last.contains("\"robots\": X}"), "{last}");
}

/// Every front coalition of `out`, re-evaluated with the model over the whole
/// scenario: known distinct robots, each at or above `min_battery` (the filter),
/// feasible (requirements and locational constraints), and the reported time,
/// cost and size equal to the model's objectives.
fn front_is_feasible(
    s: &Scenario,
    out: &coalition::core::solve::Outcome,
) -> Result<(), TestCaseError> {
    use coalition::core::problem::{FeasibilityWeights, Problem, Scratch};
    let all: Vec<usize> = (0..s.robots.len()).collect();
    let problem = Problem::new(&s.robots, &all, &s.task, FeasibilityWeights::default());
    let mut scratch = Scratch::default();
    for c in &out.front {
        let mut members = Vec::new();
        for id in &c.robots {
            let i = s.robots.iter().position(|r| &r.id == id);
            prop_assert!(i.is_some(), "unknown robot {} on the front", id);
            let i = i.unwrap_or(0);
            prop_assert!(
                s.robots[i].battery >= s.task.min_battery,
                "{} below min_battery",
                id
            );
            members.push(i as u32);
        }
        members.sort_unstable();
        members.dedup();
        prop_assert_eq!(
            members.len(),
            c.robots.len(),
            "a robot twice in {:?}",
            c.robots
        );
        let e = problem.evaluate(&members, &mut scratch);
        prop_assert!(
            e.feasible,
            "infeasible coalition on the front: {:?} ({:?})",
            c.robots,
            e
        );
        let close =
            |a: f64, b: f64| a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
        prop_assert!(
            close(e.point[0], c.time)
                && close(e.point[1], c.cost)
                && e.point[2] == c.robot_count as f64,
            "reported ({}, {}, {}) vs the model's {:?}",
            c.time,
            c.cost,
            c.robot_count,
            e.point
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn scenario_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Scenario::from_json(&text) {
            prop_assert!(!e.path.is_empty() && !e.message.is_empty());
        }
    }

    /// Any number of the corpus scenario (robots' and task's alike) replaced by
    /// an edge value: the scenario is rejected naming a field, or it is valid
    /// and every coalition on its front is feasible under the model, passes the
    /// battery filter and carries the model's objective vector.
    #[test]
    fn scenario_number_mutations_are_answered(k in 0usize..SCENARIO_NUMBERS, x in prop::sample::select(vec![
        "-1", "0", "1e308", "1e999", "-0.0", "0.5", "3", "4294967296", "-7.5", "1.0000001", "null", "\"a\"", "[]", "{}",
    ])) {
        let base = corpus("scenario.json");
        let text = replace_number(&base, k, x);
        match Scenario::from_json(&text) {
            Ok(s) => {
                prop_assert!(s.validate().is_ok());
                let cfg = coalition::core::solve::SolverConfig { population: 10, iterations: 5, ..Default::default() };
                let out = coalition::core::solve::solve(&s.robots, &s.task, &cfg);
                front_is_feasible(&s, &out)?;
            }
            Err(e) => prop_assert!(!e.path.is_empty() && !e.message.is_empty(), "{e:?}"),
        }
    }

    #[test]
    fn mutated_task_request_cdr_is_answered_with_a_reason(pos in 0usize..200, byte in any::<u8>()) {
        let mut bytes = cdr(&request_msg("t", 1.0));
        if pos < bytes.len() {
            bytes[pos] = byte;
        }
        let mut co = app(5.0);
        let mut out = Vec::new();
        if let Some(m) = decode::<TaskRequest>(&bytes) {
            co.request(convert::request(m));
            prop_assert!(co.next_job(&Params::default(), 0.0, &mut out).is_none());
            let answers: Vec<&Answer> = out.iter().filter_map(|o| match o { Output::Answer(a) => Some(a), _ => None }).collect();
            prop_assert_eq!(answers.len(), 1);
            prop_assert!(!answers[0].reason.is_empty());
        }
    }
}

/// Valid CDR encodings of every incoming message type (the prefixes the byte
/// mutations start from).
fn valid_incoming() -> Vec<Vec<u8>> {
    let caps = RobotCapabilities {
        header: header(),
        robot_id: "r1".into(),
        sensing: vec![1.0, 2.0],
        actuating: vec![0.5, 0.0],
        speed: 1.5,
        deployment_cost: 3.0,
    };
    let battery = RobotBattery {
        header: header(),
        robot_id: "r1".into(),
        percentage: 0.7,
    };
    let pose = RobotPose {
        header: header(),
        robot_id: "r1".into(),
        position: Point {
            x: 1.0,
            y: 2.0,
            z: 0.0,
        },
    };
    let event = TaskEvent {
        header: header(),
        task_id: "t".into(),
        event: TaskEvent::FAILED,
        robot_ids: vec!["r1".into(), "r2".into()],
    };
    vec![
        cdr(&caps),
        cdr(&battery),
        cdr(&pose),
        cdr(&event),
        cdr(&request_msg("t", 1.0)),
    ]
}

/// A valid message of a random type with a few bytes overwritten, its tail cut
/// or random bytes appended: inputs that mostly still decode, so the handlers
/// behind the decoder are what gets fuzzed.
fn mutated_incoming() -> impl Strategy<Value = Vec<u8>> {
    (
        0usize..5,
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
        prop::option::of(any::<prop::sample::Index>()),
        prop::collection::vec(any::<u8>(), 0..8),
    )
        .prop_map(|(kind, writes, cut, tail)| {
            let mut bytes = valid_incoming().swap_remove(kind);
            for (at, b) in writes {
                let i = at.index(bytes.len());
                bytes[i] = b;
            }
            if let Some(at) = cut {
                bytes.truncate(at.index(bytes.len() + 1));
            }
            bytes.extend(tail);
            bytes
        })
}

/// Which handlers one incoming byte string reached (capabilities, battery, pose,
/// event, request).
type Reached = [bool; 5];

/// Decodes `bytes` as every incoming type and hands what decodes, converted as
/// the node converts it, to a fresh app, checking what the app did with it: a
/// robot message is stored or counted as dropped, a request with no fleet is
/// answered at once with a reason.
fn feed_incoming(bytes: &[u8]) -> Result<Reached, TestCaseError> {
    let mut reached = [false; 5];
    let robot_kept = |u: RobotUpdate| {
        let mut co = app(5.0);
        co.robot(u, 0.0);
        co.fleet().len() == 1 || co.fleet().dropped_total() == 1
    };
    if let Some(m) = decode::<RobotCapabilities>(bytes) {
        prop_assert!(
            robot_kept(convert::capabilities(m)),
            "capabilities neither stored nor counted"
        );
        reached[0] = true;
    }
    if let Some(m) = decode::<RobotBattery>(bytes) {
        prop_assert!(
            robot_kept(convert::battery(m)),
            "battery neither stored nor counted"
        );
        reached[1] = true;
    }
    if let Some(m) = decode::<RobotPose>(bytes) {
        prop_assert!(
            robot_kept(convert::pose(m)),
            "pose neither stored nor counted"
        );
        reached[2] = true;
    }
    if let Some(m) = decode::<TaskEvent>(bytes) {
        let mut co = app(5.0);
        let mut out = Vec::new();
        if let Some(e) = convert::event(m) {
            co.event(e, &mut out);
        }
        // No task exists: nothing to release, nothing published.
        prop_assert!(out.is_empty(), "{out:?}");
        reached[3] = true;
    }
    if let Some(m) = decode::<TaskRequest>(bytes) {
        let mut co = app(5.0);
        let mut out = Vec::new();
        co.request(convert::request(m));
        // With no robot, nothing is solved: the request is answered now.
        prop_assert!(co.next_job(&Params::default(), 0.0, &mut out).is_none());
        let answers = answers(&out);
        prop_assert_eq!(answers.len(), 1);
        prop_assert!(!answers[0].reason.is_empty());
        prop_assert_ne!(answers[0].status, Status::Assigned);
        reached[4] = true;
    }
    Ok(reached)
}

/// A node with no robots whose robots go offline after `stale_after_s`.
fn app(stale_after_s: f64) -> App {
    App::new(&Params {
        stale_after_s,
        ..Params::default()
    })
}

/// The answers among `out`, in order.
fn answers(out: &[Output]) -> Vec<&Answer> {
    out.iter()
        .filter_map(|o| match o {
            Output::Answer(a) => Some(a),
            _ => None,
        })
        .collect()
}

/// Mutated CDR of every incoming message type never panics the decoder or the
/// handlers, and most of it does reach a handler (counted per type, so the
/// property is not vacuous: uniform random bytes almost never decode).
#[test]
fn incoming_cdr_mutations_reach_the_handlers() {
    use proptest::test_runner::{Config, TestRunner};
    const CASES: u32 = 600;
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    });
    let counts = std::cell::RefCell::new([0u32; 5]);
    let any_handler = std::cell::Cell::new(0u32);
    runner
        .run(&mutated_incoming(), |bytes| {
            let reached = feed_incoming(&bytes)?;
            let mut c = counts.borrow_mut();
            for (n, r) in c.iter_mut().zip(reached) {
                *n += u32::from(r);
            }
            any_handler.set(any_handler.get() + u32::from(reached.iter().any(|&r| r)));
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    let (counts, any) = (counts.into_inner(), any_handler.get());
    eprintln!("of {CASES} mutated messages, {any} reached a handler; per handler (caps, battery, pose, event, request): {counts:?}");
    // Each of the five types is a fifth of the cases and most mutations keep it
    // decodable.
    assert!(any >= CASES / 2, "only {any} of {CASES} reached a handler");
    for (name, n) in ["capabilities", "battery", "pose", "event", "request"]
        .iter()
        .zip(counts)
    {
        assert!(
            n >= CASES / 40,
            "the {name} handler was reached {n} times of {CASES}"
        );
    }
}

fn header() -> Header {
    Header::default()
}

fn request_msg(id: &str, demand: f64) -> TaskRequest {
    TaskRequest {
        header: header(),
        task_id: id.into(),
        target: Point {
            x: 10.0,
            y: 10.0,
            z: 0.0,
        },
        subtasks: vec![SubTask {
            name: "s".into(),
            sensing: vec![demand, 0.0],
            actuating: vec![demand, 0.0],
        }],
        locational_constraints: vec![LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: LocationalConstraint::SAME,
        }],
        max_robots: 5,
        max_time: 0.0,
        max_cost: 0.0,
        min_battery: -1.0,
        weight_time: 0.0,
        weight_cost: 0.0,
        weight_robots: 0.0,
        coverage: TaskRequest::COVERAGE_DEFAULT,
        priority: 0,
        deadline: 0.0,
    }
}

fn request(id: &str, demand: f64) -> Request {
    Request {
        task_id: id.into(),
        target: [10.0, 10.0, 0.0],
        subtasks: vec![Need {
            name: "s".into(),
            sensing: vec![demand, 0.0],
            actuating: vec![demand, 0.0],
        }],
        locational_constraints: vec![Constraint {
            sensor: 0,
            actuator: 0,
            relation: Constraint::SAME,
        }],
        max_robots: 5,
        min_battery: -1.0,
        ..Request::default()
    }
}

/// One step of a random session against the app.
#[derive(Debug, Clone)]
enum Op {
    /// A valid robot in one go (capabilities, battery, pose).
    Robot {
        robot: u8,
    },
    Caps {
        robot: u8,
        bad: u8,
    },
    Battery {
        robot: u8,
        pct: f32,
    },
    Pose {
        robot: u8,
        x: f64,
    },
    Request {
        id: u8,
        demand: u8,
        bad: u8,
    },
    Event {
        id: u8,
        kind: u8,
        /// A robot the event names (none: every member).
        robot: Option<u8>,
    },
    Tick {
        dt: u8,
    },
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => (0u8..12).prop_map(|robot| Op::Robot { robot }),
        1 => (0u8..12, 0u8..6).prop_map(|(robot, bad)| Op::Caps { robot, bad }),
        1 => (0u8..12, prop::sample::select(vec![0.0f32, 0.3, 0.9, 1.0, 1.5, -0.1, f32::NAN])).prop_map(|(robot, pct)| Op::Battery { robot, pct }),
        1 => (0u8..12, prop::sample::select(vec![0.0, 5.0, 50.0, f64::INFINITY, f64::NAN])).prop_map(|(robot, x)| Op::Pose { robot, x }),
        3 => (0u8..8, 1u8..4, 0u8..8).prop_map(|(id, demand, bad)| Op::Request { id, demand, bad }),
        1 => (0u8..8, 0u8..4, prop::option::of(0u8..12)).prop_map(|(id, kind, robot)| Op::Event { id, kind, robot }),
        1 => (0u8..4).prop_map(|dt| Op::Tick { dt }),
    ]
}

fn apply(co: &mut App, op: &Op, now: f64, out: &mut Vec<Output>) {
    let rid = |r: u8| format!("r{r}");
    match *op {
        Op::Robot { robot } => {
            for o in [
                Op::Caps { robot, bad: 0 },
                Op::Battery { robot, pct: 0.9 },
                Op::Pose { robot, x: 5.0 },
            ] {
                apply(co, &o, now, out);
            }
        }
        Op::Caps { robot, bad } => {
            let mut m = Capabilities {
                robot_id: rid(robot),
                sensing: vec![f64::from(robot % 3), 1.0],
                actuating: vec![f64::from(robot % 2) + 1.0, 0.0],
                speed: 1.0 + f64::from(robot) * 0.1,
                cost: f64::from(robot),
            };
            match bad {
                1 => m.sensing.push(1.0),
                2 => m.speed = -1.0,
                3 => m.cost = f64::NAN,
                4 => m.robot_id.clear(),
                _ => {}
            }
            out.extend(co.robot(RobotUpdate::Capabilities(m), now));
        }
        Op::Battery { robot, pct } => {
            let u = RobotUpdate::Battery {
                robot_id: rid(robot),
                percentage: f64::from(pct),
            };
            out.extend(co.robot(u, now));
        }
        Op::Pose { robot, x } => {
            let u = RobotUpdate::Pose {
                robot_id: rid(robot),
                position: [x, 0.0, 0.0],
            };
            out.extend(co.robot(u, now));
        }
        Op::Request { id, demand, bad } => {
            let mut r = request(&format!("t{id}"), f64::from(demand));
            match bad {
                1 => r.task_id.clear(),
                2 => r.subtasks[0].sensing.push(1.0),
                3 => r.locational_constraints[0].sensor = 7,
                4 => r.weight_cost = -1.0,
                5 => r.target[0] = f64::NAN,
                _ => {}
            }
            co.request(r);
        }
        Op::Event { id, kind, robot } => {
            // Code 3 is none: the adapter's conversion drops it (tested there).
            let kinds = [
                EventKind::Completed,
                EventKind::Failed,
                EventKind::Cancelled,
            ];
            if let Some(&kind) = kinds.get(usize::from(kind)) {
                let e = Event {
                    task_id: format!("t{id}"),
                    kind,
                    robot_ids: robot.map(rid).into_iter().collect(),
                };
                co.event(e, out);
            }
        }
        Op::Tick { dt: _ } => co.tick(now, out),
    }
}

/// Runs every solve the app hands out, to completion.
fn settle(co: &mut App, params: &Params, now: f64, out: &mut Vec<Output>) {
    while let Some(job) = co.next_job(params, now, out) {
        let outcome = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
        co.solved(job.ticket, Ok(outcome), out);
    }
}

/// No robot is a member of two tasks.
fn disjoint(co: &App) -> Result<(), TestCaseError> {
    let mut owner: HashMap<String, String> = HashMap::new();
    for (task, members) in co.fleet().memberships() {
        for m in members {
            prop_assert!(
                owner.insert(m.clone(), task.clone()).is_none(),
                "{m} in two tasks"
            );
        }
    }
    Ok(())
}

/// The published transitions, replayed (`state`: each robot's last state and
/// task), give the app's own view of the fleet: every known robot
/// is in the state its transitions say (IDLE when it never had one), and a
/// robot ALLOCATED or BUSY is so for the task its last transition named.
fn replays_to_the_fleet(
    co: &App,
    state: &HashMap<String, (RobotState, String)>,
) -> Result<(), TestCaseError> {
    for robot in 0..12u8 {
        let id = format!("r{robot}");
        let Some(actual) = co.fleet().state(&id) else {
            prop_assert!(
                !state.contains_key(&id),
                "{id}: transitions published for an unknown robot"
            );
            continue;
        };
        let (replayed, task) = state
            .get(&id)
            .cloned()
            .unwrap_or((RobotState::Idle, String::new()));
        prop_assert_eq!(actual, replayed, "state of {} ({:?})", id, actual);
        if replayed == RobotState::Allocated || replayed == RobotState::Busy {
            prop_assert_eq!(
                co.fleet().task_of(&id),
                Some(task.as_str()),
                "task of {}",
                id
            );
        }
    }
    Ok(())
}

/// Coalitions, stored answers (by task t0..t7) and unrepaired tasks.
type DurableView = (Vec<(String, Vec<String>)>, Vec<Option<Answer>>, Vec<String>);

/// What must survive a restart: the coalitions, the stored answers (latest
/// revision), the unrepaired tasks.
fn durable_view(co: &App) -> DurableView {
    let answers = (0..8)
        .map(|k| co.stored_answer(&format!("t{k}")).cloned())
        .collect();
    (co.fleet().memberships(), answers, co.unrepaired())
}

fn fuzz_params() -> Params {
    Params {
        population: 10,
        iterations: 5,
        stale_after_s: 3.0,
        ..Params::default()
    }
}

/// Random sessions of valid and malformed messages: every request is answered
/// exactly once per submission (a repeat gets the stored answer again), every
/// REJECTED names a field, revisions (repairs) only follow an ASSIGNED answer
/// and count up by one, no robot is BUSY for two tasks, and the published
/// transitions replay to the app's own view of the fleet.
fn session(ops: &[Op], tally: &mut Tally) -> Result<(), TestCaseError> {
    let params = fuzz_params();
    let mut co = App::new(&params);
    let mut now = 0.0;
    let mut requests = 0usize;
    let mut answers = 0usize;
    let mut revision: HashMap<String, u32> = HashMap::new();
    let mut state: HashMap<String, (RobotState, String)> = HashMap::new();
    for op in ops {
        if let Op::Tick { dt } = op {
            now += f64::from(*dt);
        }
        if matches!(op, Op::Request { .. }) {
            requests += 1;
        }
        tally.count(op);
        let mut out = Vec::new();
        apply(&mut co, op, now, &mut out);
        settle(&mut co, &params, now, &mut out);
        for o in out {
            match o {
                Output::Answer(a) => {
                    tally.answer(&a);
                    // Requests are answered within their own operation;
                    // repairs run only at ticks.
                    if !matches!(op, Op::Tick { .. }) {
                        answers += 1;
                        if a.status == Status::Assigned && a.revision == 0 {
                            revision.entry(a.task_id.clone()).or_insert(0);
                        }
                    } else {
                        let last = revision.get(&a.task_id).copied();
                        prop_assert!(last.is_some(), "revision of a task never ASSIGNED: {:?}", a);
                        let last = last.unwrap_or(0);
                        prop_assert_eq!(a.revision, last + 1, "revisions count up by one");
                        prop_assert_eq!(a.algorithm.as_str(), "repair");
                        prop_assert!(a.reason.starts_with("revision "), "{}", a.reason);
                        revision.insert(a.task_id.clone(), a.revision);
                    }
                    if a.status == Status::Rejected {
                        prop_assert!(a.reason.contains(':'), "reason names a field: {}", a.reason);
                    }
                    if a.status == Status::Assigned {
                        prop_assert!(!a.robot_ids.is_empty());
                    }
                }
                Output::Transition(t) => {
                    if let Some((from, _)) = state.get(&t.robot_id) {
                        prop_assert_eq!(*from, t.from, "transition chain of {}", t.robot_id);
                    }
                    state.insert(t.robot_id.clone(), (t.to, t.task_id.clone()));
                }
            }
        }
        prop_assert!(!co.is_solving());
        prop_assert_eq!(co.queued(), 0);
        replays_to_the_fleet(&co, &state)?;
        disjoint(&co)?;
        let c = co.fleet().counts();
        prop_assert_eq!(
            c.idle + c.allocated + c.busy + c.offline <= c.robots_known,
            true
        );
        prop_assert_eq!(c.allocated, 0, "nothing stays locked between solves");
    }
    prop_assert_eq!(answers, requests, "every request answered exactly once");
    tally.dropped += co.fleet().dropped_total();
    tally.sessions += 1;
    Ok(())
}

/// What the fuzzed sessions tried and what came of it.
#[derive(Debug, Default)]
struct Tally {
    sessions: u64,
    ops: u64,
    robot_messages: u64,
    dropped: u64,
    requests: u64,
    events: u64,
    ticks: u64,
    rejected: u64,
    assigned: u64,
    infeasible: u64,
    revisions_assigned: u64,
    revisions_infeasible: u64,
}

impl Tally {
    fn count(&mut self, op: &Op) {
        self.ops += 1;
        match op {
            Op::Robot { .. } => self.robot_messages += 3,
            Op::Caps { .. } | Op::Battery { .. } | Op::Pose { .. } => self.robot_messages += 1,
            Op::Request { .. } => self.requests += 1,
            Op::Event { .. } => self.events += 1,
            Op::Tick { .. } => self.ticks += 1,
        }
    }

    fn answer(&mut self, a: &Answer) {
        let repair = a.algorithm == "repair" && a.revision > 0;
        match (a.status, repair) {
            (Status::Rejected, _) => self.rejected += 1,
            (Status::Assigned, false) => self.assigned += 1,
            (Status::Assigned, true) => self.revisions_assigned += 1,
            (_, false) => self.infeasible += 1,
            (_, true) => self.revisions_infeasible += 1,
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 120, ..ProptestConfig::default() })]

    /// Random sessions of valid and malformed messages: every request is answered
    /// exactly once per submission (a repeat gets the stored answer again), every
    /// REJECTED names a field, revisions (repairs) only follow an ASSIGNED answer
    /// and count up by one, no robot is BUSY for two tasks, and the published
    /// transitions replay to the app's own view of the fleet.
    #[test]
    fn app_sessions_keep_the_fleet_consistent(ops in prop::collection::vec(op(), 1..60)) {
        session(&ops, &mut Tally::default())?;
    }

    /// The journal: a crash after any record (the file cut there) restores an
    /// app whose coalitions are disjoint, whose queue holds exactly the
    /// requests journaled but not answered, and which answers each of them once
    /// after the restart; a crash at the end of an operation restores exactly
    /// the coalitions, stored answers and unrepaired tasks the node had.
    #[test]
    fn a_restart_from_any_journal_prefix_is_consistent(
        ops in prop::collection::vec(op(), 1..50),
        cut in 0.0f64..1.0,
    ) {
        let params = fuzz_params();
        let mut co = App::new(&params);
        co.enable_journal();
        let mut now = 0.0;
        let mut records = Vec::new();
        let mut views = Vec::new(); // (records so far, durable view, now)
        for op in &ops {
            if let Op::Tick { dt } = op {
                now += f64::from(*dt);
            }
            let mut out = Vec::new();
            apply(&mut co, op, now, &mut out);
            settle(&mut co, &params, now, &mut out);
            // The node journals the publication of what it sent.
            if let Some(last) = co.take_records().into_iter().inspect(|r| records.push(r.clone())).last() {
                co.mark_published(last.seq());
                records.extend(co.take_records());
            }
            views.push((records.len(), durable_view(&co), now));
        }
        // A crash at the end of an operation.
        let (n, view, t) = views[((cut * views.len() as f64) as usize).min(views.len() - 1)].clone();
        let mut back = App::new(&params);
        back.enable_journal();
        let r = back.restore(records[..n].to_vec(), t);
        prop_assert_eq!(r.queued, 0);
        prop_assert_eq!(r.unpublished, 0, "every answer was marked published");
        prop_assert_eq!(durable_view(&back), view, "restored state differs");
        // A crash after any record.
        let k = ((cut * records.len() as f64) as usize).min(records.len());
        let prefix = records[..k].to_vec();
        let mut pending: Vec<String> = Vec::new();
        for rec in &prefix {
            match rec {
                Record::Request { request, .. } => pending.push(request.task_id.clone()),
                Record::Answer { answer, .. } => {
                    let i = pending.iter().position(|p| *p == answer.task_id);
                    prop_assert!(i.is_some(), "an answer without its request");
                    if let Some(i) = i {
                        pending.remove(i);
                    }
                }
                _ => {}
            }
        }
        let mut back = App::new(&params);
        back.enable_journal();
        let r = back.restore(prefix, 0.0);
        prop_assert_eq!(r.queued, pending.len());
        disjoint(&back)?;
        // The restored members are known again; after the hold every queued
        // request is answered once.
        let mut out = Vec::new();
        for robot in 0..12 {
            apply(&mut back, &Op::Robot { robot }, 0.5, &mut out);
        }
        prop_assert!(back.next_job(&params, 0.5, &mut out).is_none() || r.hold_until <= 0.5);
        let later = r.hold_until.max(0.0) + 0.1;
        back.tick(later, &mut out);
        out.clear();
        settle(&mut back, &params, later, &mut out);
        let answered: Vec<String> = out.iter().filter_map(|o| match o {
            Output::Answer(a) if a.revision == 0 => Some(a.task_id.clone()),
            _ => None,
        }).collect();
        let mut want = pending.clone();
        want.sort();
        let mut got = answered.clone();
        got.sort();
        prop_assert_eq!(got, want, "each queued request answered once after the restart");
        prop_assert_eq!(back.queued(), 0);
        disjoint(&back)?;
    }
}

/// The session machinery above does reach assignments (so the properties are not
/// vacuous): a known-good session assigns, and a repeat gets the same answer.
#[test]
fn a_known_session_assigns_and_repeats_the_answer() {
    let mut co = app(3.0);
    let params = Params {
        population: 10,
        iterations: 5,
        ..Params::default()
    };
    let mut out = Vec::new();
    for robot in 0..6 {
        apply(&mut co, &Op::Robot { robot }, 0.0, &mut out);
    }
    for _ in 0..2 {
        apply(
            &mut co,
            &Op::Request {
                id: 1,
                demand: 2,
                bad: 0,
            },
            0.0,
            &mut out,
        );
        while let Some(job) = co.next_job(&params, 0.0, &mut out) {
            let outcome = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
            co.solved(job.ticket, Ok(outcome), &mut out);
        }
    }
    let answers = answers(&out);
    assert_eq!(answers.len(), 2);
    assert_eq!(answers[0].status, Status::Assigned, "{}", answers[0].reason);
    assert_eq!(answers[0], answers[1], "the stored answer again");
    assert!(!co.fleet().members("t1").is_empty());
}

/// The counts of a fixed, reproducible fuzz run of 300 app sessions,
/// with proof that every kind of outcome, repairs included, is reached; the
/// section "fuzz counts" of `results/reliability.md` quotes them, and this test
/// checks that it does (update the line there when the app's behaviour
/// changes on purpose).
#[test]
fn fuzz_counts_are_reported() {
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 300,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    let tally = std::cell::RefCell::new(Tally::default());
    runner
        .run(&prop::collection::vec(op(), 1..60), |ops| {
            session(&ops, &mut tally.borrow_mut())
        })
        .unwrap();
    let t = tally.into_inner();
    eprintln!("fuzz counts: {t:?}");
    assert!(t.sessions >= 300);
    assert!(
        t.rejected > 0 && t.assigned > 0 && t.infeasible > 0,
        "{t:?}"
    );
    assert!(
        t.revisions_assigned > 0 && t.revisions_infeasible > 0,
        "{t:?}"
    );
    assert!(t.dropped > 0, "{t:?}");
    let line = format!("fuzz counts: {t:?}");
    let report = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/results/reliability.md"
    ))
    .expect("results/reliability.md");
    assert!(
        report.lines().any(|l| l.trim_matches('`') == line),
        "results/reliability.md does not quote this run's counts; the line is:\n{line}"
    );
}
