//! The application layer at its API, without DDS: commits in arrival order,
//! idempotence, bounds, events, repairs and restarts.
use coalition::app::interface::{Constraint, Need};
use coalition::app::*;
use coalition::core::fleet::{Capabilities, RobotState, Transition};
use std::collections::HashSet;

use coalition::app::request::task_seed;
use coalition::core::solve::{default_threads, Algorithm, Outcome, Profile};

/// A node with no robots whose robots go offline after `stale_after_s`.
fn app(stale_after_s: f64) -> App {
    App::new(&Params {
        stale_after_s,
        ..Params::default()
    })
}

fn battery(id: &str, percentage: f64) -> RobotUpdate {
    RobotUpdate::Battery {
        robot_id: id.into(),
        percentage,
    }
}

fn pose(id: &str, x: f64) -> RobotUpdate {
    RobotUpdate::Pose {
        robot_id: id.into(),
        position: [x, 0.0, 0.0],
    }
}

fn event(task_id: &str, kind: EventKind, robot_ids: &[&str]) -> Event {
    Event {
        task_id: task_id.into(),
        kind,
        robot_ids: robot_ids.iter().map(|r| r.to_string()).collect(),
    }
}

/// `n` robots, each with one unit of every kind, battery 0.9, at x = i.
fn coord(n: usize) -> App {
    let mut c = app(5.0);
    for i in 0..n {
        let id = format!("r{i:02}");
        let caps = Capabilities {
            robot_id: id.clone(),
            sensing: vec![1.0, 1.0],
            actuating: vec![1.0],
            speed: 1.0,
            cost: 1.0 + i as f64,
        };
        c.robot(RobotUpdate::Capabilities(caps), 0.0);
        c.robot(battery(&id, 0.9), 0.0);
        c.robot(pose(&id, i as f64), 0.0);
    }
    c
}

fn request(id: &str, need: f64) -> Request {
    Request {
        task_id: id.into(),
        subtasks: vec![Need {
            name: "s".into(),
            sensing: vec![need, 0.0],
            actuating: vec![0.0],
        }],
        locational_constraints: vec![Constraint::default()],
        min_battery: -1.0,
        ..Request::default()
    }
}

fn params() -> Params {
    Params {
        population: 20,
        iterations: 10,
        concurrent_solves: 1,
        ..Params::default()
    }
}

fn assignments(out: &[Output]) -> Vec<&Answer> {
    out.iter()
        .filter_map(|o| match o {
            Output::Answer(a) => Some(a),
            _ => None,
        })
        .collect()
}

fn transitions(out: &[Output]) -> Vec<&Transition> {
    out.iter()
        .filter_map(|o| match o {
            Output::Transition(t) => Some(t),
            _ => None,
        })
        .collect()
}

fn run(c: &mut App, out: &mut Vec<Output>) {
    while let Some(job) = c.next_job(&params(), 0.0, out) {
        let o = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
        c.solved(job.ticket, Ok(o), out);
    }
}

#[test]
fn no_fleet_is_infeasible_and_rejects_name_fields() {
    let mut c = app(5.0);
    let mut out = Vec::new();
    c.request(request("t0", 1.0));
    c.request(Request::default());
    assert!(c.next_job(&params(), 0.0, &mut out).is_none());
    let a = assignments(&out);
    assert_eq!(a[0].status, Status::Infeasible);
    assert!(a[0].reason.contains("no robots known"), "{}", a[0].reason);
    assert_eq!(a[1].status, Status::Rejected);
    assert!(a[1].reason.starts_with("task_id"), "{}", a[1].reason);
}

#[test]
fn solve_then_commit_moves_only_the_members() {
    let mut c = coord(6);
    let mut out = Vec::new();
    c.request(request("t1", 2.0));
    assert_eq!(c.status().tasks_queued, 1);
    let job = c.next_job(&params(), 0.0, &mut out).unwrap();
    assert_eq!(job.robots.len(), 6);
    assert!(out.is_empty(), "candidates are not locked: no transition");
    assert_eq!((c.status().allocated, c.status().idle), (0, 6));
    // one solve at a time with concurrent_solves 1
    c.request(request("t2", 1.0));
    assert!(c.next_job(&params(), 0.0, &mut out).is_none());
    let o = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
    c.solved(job.ticket, Ok(o), &mut out);
    let a = assignments(&out)[0].clone();
    assert_eq!(a.status, Status::Assigned, "{}", a.reason);
    assert!(a.robot_count >= 2);
    let mut sorted = a.robot_ids.clone();
    sorted.sort();
    assert_eq!(a.robot_ids, sorted);
    // order: the assignment, then each member's IDLE -> ALLOCATED, then
    // ALLOCATED -> BUSY; nobody else moves
    let n = a.robot_count as usize;
    assert_eq!(out.len(), 1 + 2 * n);
    assert!(matches!(&out[0], Output::Answer(x) if *x == a));
    for id in &a.robot_ids {
        assert_eq!(
            moves(&out, id),
            vec![(S::IDLE, S::ALLOCATED), (S::ALLOCATED, S::BUSY)]
        );
    }
    assert!(transitions(&out).iter().all(|t| t.task_id == "t1"));
    let s = c.status();
    assert_eq!(
        (s.busy, s.idle, s.allocated, s.tasks_active, s.tasks_queued),
        (a.robot_count, 6 - a.robot_count, 0, 1, 1)
    );
    // t2 gets only the idle ones: never two coalitions
    out.clear();
    run(&mut c, &mut out);
    let b = assignments(&out)[0].clone();
    assert!(b.robot_ids.iter().all(|id| !a.robot_ids.contains(id)));
    // release t1 with an event
    out.clear();
    c.event(event("t1", EventKind::Completed, &[]), &mut out);
    assert_eq!(transitions(&out).len(), a.robot_count as usize);
    assert!(transitions(&out)
        .iter()
        .all(|t| t.to == RobotState::Idle && t.task_id == "t1"));
}

fn concurrent(n: i64) -> Params {
    Params {
        concurrent_solves: n,
        ..params()
    }
}

/// Starts what `p` allows, returning the jobs.
fn start_all(c: &mut App, p: &Params, out: &mut Vec<Output>) -> Vec<Job> {
    let mut jobs = Vec::new();
    c.start_next(p, 0.0, out, |j| jobs.push(j));
    jobs
}

fn solve_job(j: &Job) -> Outcome {
    coalition::core::solve::solve(&j.robots, &j.task, &j.cfg)
}

#[test]
fn several_solves_at_once_commit_in_arrival_order() {
    let mut c = coord(12);
    let mut out = Vec::new();
    for k in 0..3 {
        let mut r = request(&format!("t{k}"), 1.0);
        r.target[0] = 4.0 * k as f64;
        c.request(r);
    }
    c.request(request("bad", f64::NAN));
    let p = concurrent(2);
    let jobs = start_all(&mut c, &p, &mut out);
    assert_eq!(jobs.len(), 2, "concurrent_solves 2");
    assert!(jobs
        .iter()
        .all(|j| j.robots.len() == 12 && j.cfg.threads == 1));
    assert_eq!((c.solving(), c.status().tasks_queued), (2, 4));
    assert!(out.is_empty());
    // The second ends first: held until the first is committed.
    c.solved(jobs[1].ticket, Ok(solve_job(&jobs[1])), &mut out);
    assert!(out.is_empty(), "t1 waits for t0");
    let more = start_all(&mut c, &p, &mut out);
    assert_eq!(more.len(), 1, "t2 starts in the freed slot");
    c.solved(jobs[0].ticket, Ok(solve_job(&jobs[0])), &mut out);
    let ids: Vec<&str> = assignments(&out)
        .iter()
        .map(|a| a.task_id.as_str())
        .collect();
    assert_eq!(ids, vec!["t0", "t1"]);
    c.solved(more[0].ticket, Ok(solve_job(&more[0])), &mut out);
    assert!(start_all(&mut c, &p, &mut out).is_empty());
    let a = assignments(&out);
    let ids: Vec<&str> = a.iter().map(|a| a.task_id.as_str()).collect();
    assert_eq!(ids, vec!["t0", "t1", "t2", "bad"], "arrival order");
    assert_eq!(a[3].status, Status::Rejected);
    let mut owner = HashSet::new();
    for x in &a[..3] {
        assert_eq!(x.status, Status::Assigned, "{}", x.reason);
        for id in &x.robot_ids {
            assert!(owner.insert(id.clone()), "{id} in two coalitions");
        }
    }
    assert_eq!(c.status().tasks_queued, 0);
    assert_eq!(c.status().busy as usize, owner.len());
}

#[test]
fn a_selection_taken_by_an_earlier_commit_is_solved_again() {
    let mut c = coord(6);
    let mut out = Vec::new();
    // The same task twice under two ids: the same best coalition.
    c.request(request("first", 2.0));
    c.request(request("second", 2.0));
    let p = concurrent(2);
    let jobs = start_all(&mut c, &p, &mut out);
    assert_eq!(jobs.len(), 2);
    let second = solve_job(&jobs[1]);
    let first = solve_job(&jobs[0]);
    assert_eq!(
        first.selected, second.selected,
        "both picked the same robots"
    );
    c.solved(jobs[1].ticket, Ok(second), &mut out);
    c.solved(jobs[0].ticket, Ok(first), &mut out);
    let a = assignments(&out);
    assert_eq!(a.len(), 1, "only the first is committed");
    let taken = a[0].robot_ids.clone();
    // The second is solved again on the fleet left, at the front.
    let again = start_all(&mut c, &p, &mut out);
    assert_eq!(again.len(), 1);
    assert_eq!((again[0].task_id.as_str(), again[0].attempt), ("second", 1));
    assert_eq!(again[0].robots.len(), 6 - taken.len());
    assert!(again[0].robots.iter().all(|r| !taken.contains(&r.id)));
    c.solved(again[0].ticket, Ok(solve_job(&again[0])), &mut out);
    let a = assignments(&out);
    assert_eq!(a.len(), 2);
    assert_eq!(a[1].status, Status::Assigned, "{}", a[1].reason);
    assert!(a[1].robot_ids.iter().all(|id| !taken.contains(id)));
    assert_eq!(c.fleet().members("first"), taken);
}

#[test]
fn a_request_beyond_the_bound_is_rejected_and_changes_nothing() {
    let mut c = coord(4);
    c.enable_journal();
    let p = Params {
        max_queued_requests: 2,
        ..params()
    };
    c.set_params(&p);
    assert!(c.request(request("a", 1.0)).is_none());
    assert!(c.request(request("b", 1.0)).is_none());
    let records = c.take_records().len();
    let before = c.status();
    let Some(Output::Answer(r)) = c.request(request("c", 1.0)) else {
        panic!("no answer beyond the bound");
    };
    assert_eq!(r.status, Status::Rejected);
    assert!(r.reason.starts_with("max_queued_requests"), "{}", r.reason);
    assert!(r.reason.contains("= 2"), "{}", r.reason);
    assert_eq!(records, 2);
    assert!(c.take_records().is_empty(), "not journaled");
    let after = c.status();
    assert_eq!(
        (after.tasks_queued, after.idle),
        (before.tasks_queued, before.idle)
    );
    // Room again once one is answered: the same id is accepted then.
    let mut out = Vec::new();
    run(&mut c, &mut out);
    assert_eq!(assignments(&out).len(), 2);
    assert!(c.request(request("c", 1.0)).is_none());
}

#[test]
fn robots_beyond_the_bound_and_events_for_unknown_tasks_leave_no_trace() {
    let mut c = app(5.0);
    c.enable_journal();
    for i in 0..MAX_ROBOTS {
        c.robot(battery(&format!("r{i}"), 0.5), 0.0);
    }
    assert_eq!(c.fleet().len(), MAX_ROBOTS);
    assert!(c.robot(battery("new", 0.5), 0.0).is_none());
    assert_eq!(c.fleet().len(), MAX_ROBOTS);
    assert!(c.fleet().state("new").is_none());
    // A known robot is still heard.
    let back = c.robot(battery("r7", 0.6), 0.0);
    assert!(back.is_none());
    assert_eq!(c.fleet().robot("r7"), None, "no capabilities yet");
    let mut out = Vec::new();
    for k in 0..100 {
        c.event(
            event(&format!("nobody-{k}"), EventKind::Completed, &[]),
            &mut out,
        );
    }
    assert!(out.is_empty());
    assert!(
        c.take_records().is_empty(),
        "unknown tasks: nothing journaled"
    );
    // r7's battery heard above counts: with capabilities and a pose, r7 is a
    // robot with that battery.
    let caps = Capabilities {
        robot_id: "r7".into(),
        sensing: vec![1.0],
        actuating: vec![1.0],
        speed: 1.0,
        cost: 1.0,
    };
    c.robot(RobotUpdate::Capabilities(caps), 0.0);
    c.robot(pose("r7", 1.0), 0.0);
    let heard = c.fleet().robot("r7").map(|r| r.battery);
    assert!(heard.is_some_and(|b| (b - 0.6).abs() < 1e-6), "{heard:?}");
}

#[test]
fn idempotent_task_ids() {
    let mut c = coord(4);
    let mut out = Vec::new();
    c.request(request("t1", 1.0));
    run(&mut c, &mut out);
    let first = assignments(&out)[0].clone();
    out.clear();
    c.request(request("t1", 1.0));
    c.request(request("t1", 2.0));
    run(&mut c, &mut out);
    let a = assignments(&out);
    assert_eq!(a[0], &first, "stored answer again, unchanged");
    assert_eq!(a[1].status, Status::Rejected);
    assert!(a[1].reason.starts_with("task_id"), "{}", a[1].reason);
    assert!(transitions(&out).is_empty(), "no second coalition");
    // a rejected id stays free
    out.clear();
    let mut bad = request("t9", 1.0);
    bad.max_time = -1.0;
    c.request(bad);
    c.request(request("t9", 1.0));
    run(&mut c, &mut out);
    let a = assignments(&out);
    assert_eq!(a[0].status, Status::Rejected);
    assert!(a[0].reason.starts_with("max_time"));
    assert_eq!(a[1].status, Status::Assigned);
}

#[test]
fn no_candidates_and_solver_failure() {
    let mut c = coord(2);
    let mut out = Vec::new();
    let mut r = request("hi", 1.0);
    r.min_battery = 0.95;
    c.request(r);
    assert!(c.next_job(&params(), 0.0, &mut out).is_none());
    let a = assignments(&out)[0];
    assert_eq!(a.status, Status::Infeasible);
    assert!(a.reason.contains("no candidate"), "{}", a.reason);
    out.clear();
    c.request(request("boom", 1.0));
    let job = c.next_job(&params(), 0.0, &mut out).unwrap();
    out.clear();
    c.solved(job.ticket, Err("panicked".into()), &mut out);
    let a = assignments(&out)[0];
    assert_eq!(a.status, Status::Infeasible);
    assert!(a.reason.contains("solver failed"));
    assert_eq!(c.status().idle, 2, "nothing was locked");
    assert_eq!(out.len(), 1, "the answer alone: no transition");
    // not stored: the same id can be tried again
    out.clear();
    c.request(request("boom", 1.0));
    run(&mut c, &mut out);
    assert_eq!(assignments(&out)[0].status, Status::Assigned);
}

#[test]
fn event_during_solve_is_applied_after() {
    let mut c = coord(3);
    let mut out = Vec::new();
    c.request(request("t", 1.0));
    let job = c.next_job(&params(), 0.0, &mut out).unwrap();
    c.event(event("t", EventKind::Cancelled, &[]), &mut out);
    out.clear();
    let o = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
    c.solved(job.ticket, Ok(o), &mut out);
    assert_eq!(assignments(&out)[0].status, Status::Assigned);
    let s = c.status();
    assert_eq!(
        (s.busy, s.idle, s.tasks_active),
        (0, 3, 0),
        "cancel applied"
    );
    // events for unknown tasks are ignored (unknown event codes do not get
    // past the adapter's conversion)
    out.clear();
    c.event(event("", EventKind::Completed, &[]), &mut out);
    c.event(event("t", EventKind::Failed, &["r00"]), &mut out);
    assert!(out.is_empty());
}

#[test]
fn staleness_is_published() {
    let mut c = coord(2);
    let mut out = Vec::new();
    c.robot(battery("r01", 0.9), 4.0);
    c.tick(6.0, &mut out);
    let t = transitions(&out);
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].robot_id, "r00");
    assert_eq!(t[0].to, RobotState::Offline);
    assert_eq!(c.status().offline, 1);
    let back = c.robot(pose("r00", 0.0), 7.0).unwrap();
    assert!(matches!(back, Output::Transition(t) if t.to == RobotState::Idle));
}

fn run_at(c: &mut App, now: f64, out: &mut Vec<Output>) {
    while let Some(job) = c.next_job(&params(), now, out) {
        let o = coalition::core::solve::solve(&job.robots, &job.task, &job.cfg);
        c.solved(job.ticket, Ok(o), out);
    }
}

fn heard(c: &mut App, ids: &[String], now: f64) {
    for id in ids {
        c.robot(battery(id, 0.9), now);
    }
}

fn ids(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("r{i:02}")).collect()
}

/// (from, to) of every transition of `robot`, in order.
fn moves(out: &[Output], robot: &str) -> Vec<(RobotState, RobotState)> {
    transitions(out)
        .iter()
        .filter(|t| t.robot_id == robot)
        .map(|t| (t.from, t.to))
        .collect()
}

/// The states under the names of the message's constants.
#[allow(non_snake_case)]
mod S {
    pub use coalition::core::fleet::RobotState::{
        Allocated as ALLOCATED, Busy as BUSY, Idle as IDLE, Offline as OFFLINE,
    };
}

#[test]
fn a_silent_member_is_replaced_by_a_repair() {
    let mut c = coord(6);
    let mut out = Vec::new();
    c.request(request("t", 2.0));
    run(&mut c, &mut out);
    let a = assignments(&out)[0].clone();
    assert_eq!(
        (a.status, a.robot_count, a.revision),
        (Status::Assigned, 2, 0)
    );
    let lost = a.robot_ids[0].clone();
    let others: Vec<String> = ids(6).into_iter().filter(|id| *id != lost).collect();
    heard(&mut c, &others, 4.0);
    out.clear();
    c.tick(6.0, &mut out);
    let revs = assignments(&out);
    assert_eq!(revs.len(), 1);
    let r = revs[0].clone();
    assert_eq!(r.status, Status::Assigned, "{}", r.reason);
    assert_eq!((r.revision, r.task_id.as_str()), (1, "t"));
    assert_eq!(r.algorithm, "repair");
    assert!(!r.robot_ids.contains(&lost));
    assert!(r.robot_ids.contains(&a.robot_ids[1]), "the others stay");
    assert_eq!(r.robot_count, 2);
    assert_eq!(r.subtasks.len(), 1);
    assert!(
        r.reason.contains(&format!("{lost} went OFFLINE")),
        "{}",
        r.reason
    );
    assert_eq!(
        moves(&out, &lost),
        vec![(S::BUSY, S::OFFLINE), (S::OFFLINE, S::OFFLINE)],
        "it goes offline, then leaves the task"
    );
    let new = r
        .robot_ids
        .iter()
        .find(|id| !a.robot_ids.contains(id))
        .unwrap()
        .clone();
    assert_eq!(
        moves(&out, &new),
        vec![(S::IDLE, S::ALLOCATED), (S::ALLOCATED, S::BUSY)]
    );
    assert!(transitions(&out)
        .iter()
        .filter(|t| t.robot_id == new)
        .all(|t| t.task_id == "t" && t.reason.contains("repair")));
    // Order: the staleness check's BUSY -> OFFLINE, then the revision,
    // then the transitions it made.
    let at = |want: &dyn Fn(&Output) -> bool| out.iter().position(want).unwrap();
    let revision = at(&|o| matches!(o, Output::Answer(_)));
    let offline = at(&|o| {
        matches!(o, Output::Transition(t)
        if t.robot_id == lost && t.to == S::OFFLINE && t.from == S::BUSY)
    });
    let left = at(&|o| {
        matches!(o, Output::Transition(t)
        if t.robot_id == lost && t.from == S::OFFLINE)
    });
    let added = at(&|o| matches!(o, Output::Transition(t) if t.robot_id == new));
    assert!(offline < revision && revision < left && revision < added);
    assert_eq!(c.fleet().members("t"), r.robot_ids);
    assert_eq!(c.stored_answer("t"), Some(&r));
    // The lost robot comes back IDLE: it left the task.
    let back = c.robot(battery(&lost, 0.9), 7.0).unwrap();
    assert!(matches!(back, Output::Transition(t) if t.to == S::IDLE && t.task_id.is_empty()));
    // A repeated request gets the revised answer.
    out.clear();
    c.request(request("t", 2.0));
    run_at(&mut c, 7.0, &mut out);
    assert_eq!(assignments(&out), vec![&r]);
}

#[test]
fn failed_members_are_replaced_by_others() {
    let mut c = coord(6);
    let mut out = Vec::new();
    c.request(request("t", 2.0));
    run(&mut c, &mut out);
    let a = assignments(&out)[0].clone();
    let failed = a.robot_ids[0].clone();
    out.clear();
    c.event(event("t", EventKind::Failed, &[failed.as_str()]), &mut out);
    assert_eq!(moves(&out, &failed), vec![(S::BUSY, S::IDLE)]);
    assert!(assignments(&out).is_empty(), "the repair runs at the tick");
    c.tick(0.1, &mut out);
    let r = assignments(&out)[0].clone();
    assert_eq!((r.status, r.revision), (Status::Assigned, 1));
    assert!(
        !r.robot_ids.contains(&failed),
        "a failed robot is no candidate"
    );
    assert_eq!(r.robot_count, 2);
    assert!(r.reason.contains("FAILED named"), "{}", r.reason);
    // FAILED without ids: the whole task failed, nothing is repaired.
    out.clear();
    c.event(event("t", EventKind::Failed, &[]), &mut out);
    c.tick(0.2, &mut out);
    assert!(assignments(&out).is_empty());
    assert_eq!(c.status().busy, 0);
}

#[test]
fn no_repair_says_why_keeps_the_rest_and_is_retried() {
    let mut c = coord(2);
    let mut out = Vec::new();
    c.request(request("t", 2.0));
    run(&mut c, &mut out);
    assert_eq!(assignments(&out)[0].robot_count, 2);
    heard(&mut c, &["r01".to_string()], 4.0);
    out.clear();
    c.tick(6.0, &mut out);
    let r = assignments(&out)[0].clone();
    assert_eq!((r.status, r.revision), (Status::Infeasible, 1));
    assert_eq!(r.robot_ids, vec!["r01"], "the remaining member is listed");
    assert!(r.reason.contains("no repair"), "{}", r.reason);
    assert!(r.reason.contains("r00 went OFFLINE"), "{}", r.reason);
    assert_eq!(c.unrepaired(), vec!["t"]);
    assert_eq!((c.status().busy, c.status().tasks_active), (1, 1));
    // r00 is back (IDLE now); the retry a second later repairs the task.
    heard(&mut c, &ids(2), 6.5);
    out.clear();
    c.tick(6.6, &mut out);
    assert!(
        assignments(&out).is_empty(),
        "not yet a second since the last try"
    );
    c.tick(7.1, &mut out);
    let r2 = assignments(&out)[0].clone();
    assert_eq!((r2.status, r2.revision), (Status::Assigned, 2));
    assert_eq!(r2.robot_ids, ids(2));
    assert!(c.unrepaired().is_empty());
    // A failed retry publishes nothing; COMPLETED closes an unrepaired task.
    heard(&mut c, &["r01".to_string()], 10.0);
    out.clear();
    c.tick(11.6, &mut out);
    assert_eq!(assignments(&out)[0].revision, 3);
    out.clear();
    c.tick(13.0, &mut out);
    assert!(assignments(&out).is_empty());
    c.event(event("t", EventKind::Completed, &[]), &mut out);
    assert!(c.unrepaired().is_empty());
    assert_eq!(c.status().tasks_active, 0);
}

/// t1 is assigned, t2's solve is handed out, then one of t1's members goes
/// offline and the repair takes a robot of t2's snapshot: the app, t2's job,
/// the repair's answer and the robot it took.
fn repair_during_a_solve() -> (App, Job, Answer, String) {
    let mut c = coord(6);
    let mut out = Vec::new();
    c.request(request("t1", 2.0));
    run(&mut c, &mut out);
    let a = assignments(&out)[0].clone();
    c.request(request("t2", 2.0));
    let job = c.next_job(&params(), 3.0, &mut out).unwrap();
    let lost = a.robot_ids[0].clone();
    let others: Vec<String> = ids(6).into_iter().filter(|id| *id != lost).collect();
    heard(&mut c, &others, 4.0);
    out.clear();
    c.tick(6.0, &mut out);
    assert_eq!(
        moves(&out, &lost),
        vec![(S::BUSY, S::OFFLINE), (S::OFFLINE, S::OFFLINE)]
    );
    let r = assignments(&out)[0].clone();
    assert_eq!((r.task_id.as_str(), r.revision), ("t1", 1));
    assert_eq!(r.status, Status::Assigned, "{}", r.reason);
    let taken: Vec<&String> = r
        .robot_ids
        .iter()
        .filter(|id| !a.robot_ids.contains(id))
        .collect();
    assert_eq!(
        taken.len(),
        1,
        "the repair takes one robot: {:?}",
        r.robot_ids
    );
    let taken = taken[0].clone();
    assert!(
        job.robots.iter().any(|rb| rb.id == taken),
        "from t2's snapshot"
    );
    (c, job, r, taken)
}

/// t2's solve on its snapshot with only the robots `keep` lets through.
fn solve_on(job: &Job, keep: impl Fn(&str) -> bool) -> Outcome {
    let robots: Vec<_> = job.robots.iter().filter(|r| keep(&r.id)).cloned().collect();
    coalition::core::solve::solve(&robots, &job.task, &job.cfg)
}

#[test]
fn a_repair_that_takes_a_selected_robot_makes_the_solve_run_again() {
    let (mut c, job, r, taken) = repair_during_a_solve();
    // Two candidates left, the taken one among them: t2 (need 2) selects both.
    let other = job
        .robots
        .iter()
        .map(|rb| rb.id.clone())
        .find(|id| *id != taken)
        .unwrap();
    let o = solve_on(&job, |id| id == taken || id == other);
    let picked = o
        .selected
        .as_ref()
        .map(|s| s.robots.clone())
        .unwrap_or_default();
    assert!(
        picked.contains(&taken),
        "the case: t2 selected the taken robot ({picked:?})"
    );
    let mut out = Vec::new();
    c.solved(job.ticket, Ok(o), &mut out);
    assert!(
        assignments(&out).is_empty(),
        "not committed over the repair"
    );
    let again = c.next_job(&params(), 6.1, &mut out).unwrap();
    assert_eq!(again.attempt, 1);
    assert!(again.robots.iter().all(|rb| !r.robot_ids.contains(&rb.id)));
    let o = coalition::core::solve::solve(&again.robots, &again.task, &again.cfg);
    c.solved(again.ticket, Ok(o), &mut out);
    let b = assignments(&out)[0].clone();
    assert_eq!(
        (b.task_id.as_str(), b.status),
        ("t2", Status::Assigned),
        "{}",
        b.reason
    );
    assert!(b.robot_ids.iter().all(|id| !r.robot_ids.contains(id)));
}

#[test]
fn a_repair_that_takes_no_selected_robot_lets_the_solve_commit() {
    let (mut c, job, r, taken) = repair_during_a_solve();
    let o = solve_on(&job, |id| id != taken);
    let mut out = Vec::new();
    c.solved(job.ticket, Ok(o), &mut out);
    let b = assignments(&out)[0].clone();
    assert_eq!(
        (b.task_id.as_str(), b.status),
        ("t2", Status::Assigned),
        "{}",
        b.reason
    );
    assert!(b.robot_ids.iter().all(|id| !r.robot_ids.contains(id)));
    assert!(
        c.next_job(&params(), 6.1, &mut out).is_none(),
        "no second solve"
    );
}

#[test]
fn a_restart_restores_tasks_queue_and_idempotence() {
    let mut c = coord(6);
    c.enable_journal();
    let mut out = Vec::new();
    c.request(request("t1", 2.0));
    run(&mut c, &mut out);
    let t1 = assignments(&out)[0].clone();
    let mut records = c.take_records();
    assert_eq!(records.len(), 2, "request, answer");
    // t2 is being solved, t3 waits, when the node dies.
    c.request(request("t2", 1.0));
    c.request(request("t3", 1.0));
    let _job = c.next_job(&params(), 0.0, &mut out).unwrap();
    records.extend(c.take_records());
    let mut b = app(5.0);
    b.enable_journal();
    let r = b.restore(records, 0.0);
    assert_eq!((r.records, r.queued, r.active, r.members), (4, 2, 1, 2));
    assert_eq!(r.republish, vec![t1.clone()], "unpublished, and active");
    assert_eq!(r.hold_until, 5.0);
    assert_eq!(b.fleet().members("t1"), t1.robot_ids);
    let s = b.status();
    assert_eq!((s.busy, s.tasks_active, s.tasks_queued), (2, 1, 2));
    assert!(b.take_records().is_empty(), "the replay journals nothing");
    // Nothing is served while the fleet reports again.
    out.clear();
    assert!(b.next_job(&params(), 1.0, &mut out).is_none());
    assert!(out.is_empty());
    // Every robot reports but one member of t1.
    let silent = t1.robot_ids[0].clone();
    for i in 0..6 {
        let id = format!("r{i:02}");
        if id == silent {
            continue;
        }
        let caps = Capabilities {
            robot_id: id.clone(),
            sensing: vec![1.0, 1.0],
            actuating: vec![1.0],
            speed: 1.0,
            cost: 1.0,
        };
        b.robot(RobotUpdate::Capabilities(caps), 4.0);
        heard(&mut b, std::slice::from_ref(&id), 4.0);
        b.robot(pose(&id, i as f64), 4.0);
    }
    out.clear();
    b.tick(5.5, &mut out);
    run_at(&mut b, 5.5, &mut out);
    let a: Vec<Answer> = assignments(&out).into_iter().cloned().collect();
    // The silent restored member is lost and repaired, then t2 and t3.
    assert_eq!(moves(&out, &silent)[0], (S::BUSY, S::OFFLINE));
    assert_eq!((a[0].task_id.as_str(), a[0].revision), ("t1", 1));
    assert_eq!(a[0].status, Status::Assigned, "{}", a[0].reason);
    assert_eq!((a[1].task_id.as_str(), a[2].task_id.as_str()), ("t2", "t3"));
    let mut seen = std::collections::HashSet::new();
    for x in &a {
        for id in &x.robot_ids {
            assert!(seen.insert(id.clone()), "{id} in two coalitions");
        }
    }
    // The same request for t1 after the restart: the stored answer.
    out.clear();
    b.request(request("t1", 2.0));
    run_at(&mut b, 5.6, &mut out);
    assert_eq!(assignments(&out), vec![&a[0]]);
    assert!(transitions(&out).is_empty());
    // ... and the journal goes on with increasing numbers.
    let more = b.take_records();
    assert!(more.windows(2).all(|w| w[0].seq() < w[1].seq()));
    assert!(more[0].seq() > 4);
}

#[test]
fn solver_config_from_params() {
    let p = Params {
        algorithm: Algorithm::Spea2,
        profile: Profile::Paper,
        population: 7,
        iterations: 3,
        alpha: 0.4,
        beta: 0.6,
        feasibility_weight_t: 0.8,
        feasibility_weight_c: 0.2,
        ..Params::default()
    };
    let cfg = solver_config(&p, "t");
    assert_eq!(cfg.algorithm, Algorithm::Spea2);
    assert_eq!(cfg.profile, Profile::Paper);
    assert_eq!((cfg.population, cfg.iterations), (7, 3));
    assert_eq!(cfg.pso.alpha, 0.4);
    assert_eq!(cfg.feasibility.w_t, 0.8);
    assert_eq!(cfg.seed, task_seed(1, "t"));
    assert_eq!(
        cfg.threads,
        default_threads(),
        "solver_threads 0: every core"
    );
    let p3 = Params {
        solver_threads: 3,
        ..p
    };
    assert_eq!(solver_config(&p3, "t").threads, 3);
    assert_eq!(
        cfg.exact.time,
        Some(std::time::Duration::from_secs(10)),
        "default"
    );
    let p4 = Params {
        algorithm: Algorithm::Exact,
        exact_time_limit_s: 0.0,
        ..p3
    };
    let cfg = solver_config(&p4, "t");
    assert_eq!(cfg.algorithm, Algorithm::Exact);
    assert_eq!(cfg.exact.time, None, "0: no limit");
}
