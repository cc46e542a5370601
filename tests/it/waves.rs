//! The application layer's waves (requests pending together planned as one),
//! preemption and deadlines, at its API without DDS.
use crate::support::answers;
use coalition::app::interface::{Constraint, Need};
use coalition::app::*;
use coalition::core::fleet::{Capabilities, RobotState};
use coalition::core::multi_task::check::check_plan;
use coalition::core::multi_task::Plan;
use std::collections::HashSet;

/// `n` robots with one unit of sensing kind 0 and of actuating kind 0 each
/// (the default constraint asks both of the same members), battery 0.9, at x = i
/// (speed 1, so robot i arrives at a target at x = 0 after i s).
fn fleet(n: usize) -> App {
    let mut c = App::new(&params());
    for i in 0..n {
        let id = format!("r{i:02}");
        let caps = Capabilities {
            robot_id: id.clone(),
            sensing: vec![1.0, 0.0],
            actuating: vec![1.0],
            speed: 1.0,
            cost: 1.0,
        };
        c.robot(RobotUpdate::Capabilities(caps), 0.0);
        c.robot(
            RobotUpdate::Battery {
                robot_id: id.clone(),
                percentage: 0.9,
            },
            0.0,
        );
        c.robot(
            RobotUpdate::Pose {
                robot_id: id,
                position: [i as f64, 0.0, 0.0],
            },
            0.0,
        );
    }
    c
}

/// A request needing `need` units of sensing kind 0 at x = `x`.
fn request(id: &str, need: f64, x: f64, priority: u8) -> Request {
    Request {
        task_id: id.into(),
        target: [x, 0.0, 0.0],
        subtasks: vec![Need {
            name: "s".into(),
            sensing: vec![need, 0.0],
            actuating: vec![0.0],
        }],
        locational_constraints: vec![Constraint::default()],
        min_battery: -1.0,
        priority,
        ..Request::default()
    }
}

fn params() -> Params {
    Params {
        population: 20,
        iterations: 10,
        planning_window_s: 0.0,
        ..Params::default()
    }
}

/// Hands out work and runs it until none is left; every wave's plan is
/// checked against the independent model and kept with its wave.
fn drive(c: &mut App, p: &Params, now: f64, out: &mut Vec<Output>) -> Vec<(Wave, Plan)> {
    let mut waves = Vec::new();
    loop {
        let mut work = Vec::new();
        c.start_work(p, now, out, |w| work.push(w));
        if work.is_empty() {
            return waves;
        }
        for w in work {
            let wave = match &w {
                Work::Plan(wave) => Some(wave.clone()),
                Work::Solve(_) => None,
            };
            let done = w.run();
            if let (Some(wave), Done::Planned { result, .. }) = (wave, &done) {
                let plan = result.as_ref().expect("the planner runs");
                check_plan(&wave.scenario, plan).expect("the plan passes the independent check");
                waves.push((wave, plan.clone()));
            }
            c.done(done, out);
        }
    }
}

#[test]
fn a_wave_is_one_plan_and_each_request_gets_its_line() {
    let mut c = fleet(12);
    let p = params();
    for (k, x) in [0.0, 3.0, 6.0, 9.0].into_iter().enumerate() {
        c.request(request(&format!("t{k}"), 2.0, x, 0));
    }
    let mut out = Vec::new();
    let waves = drive(&mut c, &p, 0.0, &mut out);
    assert_eq!(waves.len(), 1, "four requests pending together: one wave");
    let (wave, expected) = &waves[0];
    assert_eq!(wave.scenario.tasks.len(), 4);
    let got = answers(&out);
    assert_eq!(got.len(), 4, "one answer per request");
    let ids: Vec<&str> = got.iter().map(|a| a.task_id.as_str()).collect();
    assert_eq!(ids, ["t0", "t1", "t2", "t3"], "answered in arrival order");
    let mut seen = HashSet::new();
    for a in &got {
        let line = expected.tasks.iter().find(|t| t.id == a.task_id).unwrap();
        let planned = line
            .selected
            .as_ref()
            .expect("12 robots staff four tasks of 2");
        assert_eq!(a.status, Status::Assigned, "{}", a.reason);
        assert_eq!(
            a.robot_ids, planned.robots,
            "{} as the plan says",
            a.task_id
        );
        assert!(a.reason.contains("planned together"), "{}", a.reason);
        for r in &a.robot_ids {
            assert!(seen.insert(r.clone()), "{r} in two coalitions");
            assert_eq!(c.fleet().state(r), Some(RobotState::Busy));
        }
    }
}

#[test]
fn a_lone_request_is_solved_alone() {
    let mut c = fleet(6);
    c.request(request("alone", 2.0, 0.0, 0));
    let mut out = Vec::new();
    let mut work = Vec::new();
    c.start_work(&params(), 0.0, &mut out, |w| work.push(w));
    assert_eq!(work.len(), 1);
    let Work::Solve(job) = &work[0] else {
        panic!("a lone request is a single solve, not a plan");
    };
    assert_eq!(job.task_id, "alone");
}

#[test]
fn requests_wait_for_the_planning_window_then_go_together() {
    let mut c = fleet(12);
    let p = Params {
        planning_window_s: 0.1,
        ..params()
    };
    let mut out = Vec::new();
    let mut work = Vec::new();
    c.request(request("a", 2.0, 0.0, 0));
    c.start_work(&p, 0.0, &mut out, |w| work.push(w));
    assert!(work.is_empty(), "the window is open");
    assert_eq!(c.wake_at(&p), Some(0.1));
    c.request(request("b", 2.0, 5.0, 0));
    c.start_work(&p, 0.05, &mut out, |w| work.push(w));
    assert!(work.is_empty(), "a new arrival keeps the window open");
    let wake = c.wake_at(&p).unwrap();
    assert!((wake - 0.15).abs() < 1e-12, "{wake}");
    c.start_work(&p, wake, &mut out, |w| work.push(w));
    assert_eq!(work.len(), 1);
    let Work::Plan(wave) = &work[0] else {
        panic!("both requests are planned as one wave");
    };
    assert_eq!(wave.scenario.tasks.len(), 2);
    assert_eq!(c.wake_at(&p), None, "nothing waits any more");
}

#[test]
fn requests_arriving_while_a_wave_is_planned_form_the_next_wave() {
    let mut c = fleet(20);
    let p = params();
    let mut out = Vec::new();
    c.request(request("a", 2.0, 0.0, 0));
    c.request(request("b", 2.0, 4.0, 0));
    let mut first = Vec::new();
    c.start_work(&p, 0.0, &mut out, |w| first.push(w));
    assert_eq!(first.len(), 1);
    c.request(request("c", 2.0, 8.0, 0));
    c.request(request("d", 2.0, 12.0, 0));
    let mut none = Vec::new();
    c.start_work(&p, 0.0, &mut out, |w| none.push(w));
    assert!(
        none.is_empty(),
        "later requests wait for the wave before them"
    );
    for w in first {
        c.done(w.run(), &mut out);
    }
    let waves = drive(&mut c, &p, 0.0, &mut out);
    assert_eq!(waves.len(), 1);
    let ids: Vec<&str> = waves[0]
        .0
        .scenario
        .tasks
        .iter()
        .map(|t| t.task.id.as_str())
        .collect();
    assert_eq!(ids, ["c", "d"]);
    let got = answers(&out);
    assert_eq!(got.len(), 4);
    assert!(got.iter().all(|a| a.status == Status::Assigned));
    let taken: HashSet<&String> = got[..2].iter().flat_map(|a| &a.robot_ids).collect();
    assert!(
        waves[0]
            .0
            .scenario
            .robots
            .iter()
            .all(|r| !taken.contains(&r.id)),
        "the next wave's snapshot holds no robot the first one took"
    );
}

/// A fleet of four committed to a routine task of priority 0.
fn committed(p: &Params) -> (App, Vec<Output>) {
    let mut c = fleet(4);
    c.set_params(p);
    c.request(request("routine", 4.0, 0.0, 0));
    let mut out = Vec::new();
    drive(&mut c, p, 0.0, &mut out);
    let a = c.stored_answer("routine").unwrap();
    assert_eq!(a.status, Status::Assigned, "{}", a.reason);
    assert_eq!(a.robot_count, 4);
    (c, out)
}

#[test]
fn a_critical_request_takes_members_of_a_routine_task() {
    let p = params();
    let (mut c, _) = committed(&p);
    let mut out = Vec::new();
    c.request(request("critical", 2.0, 0.0, 2));
    drive(&mut c, &p, 0.0, &mut out);
    let got = answers(&out);
    let critical = got.iter().find(|a| a.task_id == "critical").unwrap();
    assert_eq!(critical.status, Status::Assigned, "{}", critical.reason);
    assert!(
        critical.reason.contains("preemption"),
        "{}",
        critical.reason
    );
    assert!(critical.reason.contains("routine"), "{}", critical.reason);
    assert_eq!(critical.robot_ids.len(), 2, "the loops below run");
    let revision = got.iter().find(|a| a.task_id == "routine").unwrap();
    assert_eq!(revision.revision, 1);
    assert_eq!(
        revision.status,
        Status::Infeasible,
        "no idle robot replaces them"
    );
    assert!(revision.reason.contains("critical"), "{}", revision.reason);
    for r in &critical.robot_ids {
        assert_eq!(c.fleet().task_of(r), Some("critical"));
        assert!(!revision.robot_ids.contains(r), "{r} in two coalitions");
    }
    let moved: Vec<_> = out
        .iter()
        .filter_map(|o| match o {
            Output::Transition(t) if critical.robot_ids.contains(&t.robot_id) => Some(t),
            _ => None,
        })
        .collect();
    for r in &critical.robot_ids {
        let chain: Vec<(RobotState, RobotState)> = moved
            .iter()
            .filter(|t| &t.robot_id == r)
            .map(|t| (t.from, t.to))
            .collect();
        assert_eq!(
            chain,
            [
                (RobotState::Busy, RobotState::Idle),
                (RobotState::Idle, RobotState::Allocated),
                (RobotState::Allocated, RobotState::Busy)
            ],
            "{r}'s transitions"
        );
    }
}

#[test]
fn equal_priority_and_preemption_off_take_nothing() {
    for (priority, preemption) in [(0, true), (2, false)] {
        let p = Params {
            preemption,
            ..params()
        };
        let (mut c, _) = committed(&p);
        let mut out = Vec::new();
        c.request(request("later", 2.0, 0.0, priority));
        drive(&mut c, &p, 0.0, &mut out);
        let got = answers(&out);
        assert_eq!(got.len(), 1, "no revision of the routine task");
        assert_eq!(got[0].status, Status::Infeasible, "{}", got[0].reason);
        assert_eq!(c.fleet().members("routine").len(), 4);
    }
}

#[test]
fn a_restore_moves_the_same_robots_as_the_preemption() {
    let p = params();
    let mut c = fleet(4);
    c.enable_journal();
    c.request(request("routine", 4.0, 0.0, 0));
    let mut out = Vec::new();
    drive(&mut c, &p, 0.0, &mut out);
    c.request(request("critical", 2.0, 0.0, 2));
    drive(&mut c, &p, 0.0, &mut out);
    let records = c.take_records();
    assert!(records
        .iter()
        .any(|r| matches!(r, Record::Preempted { by, .. } if by == "critical")));
    let mut back = App::new(&p);
    back.enable_journal();
    back.restore(records, 1.0);
    assert_eq!(back.fleet().memberships(), c.fleet().memberships());
}

#[test]
fn a_deadline_no_coalition_meets_is_infeasible_with_the_earliest_arrival() {
    let mut c = fleet(6);
    let mut req = request("late", 3.0, -10.0, 0);
    req.deadline = 5.0;
    c.request(req);
    let mut out = Vec::new();
    drive(&mut c, &params(), 0.0, &mut out);
    let a = &answers(&out)[0];
    assert_eq!(a.status, Status::Infeasible, "{}", a.reason);
    // The third-nearest robot (r02) is 12 m away at 1 m/s.
    assert!(
        a.reason
            .contains("deadline 5 s: the earliest arrival found is 12.0 s"),
        "{}",
        a.reason
    );
}

#[test]
fn a_negative_deadline_is_rejected_naming_it() {
    let mut c = fleet(3);
    let mut req = request("bad", 1.0, 0.0, 0);
    req.deadline = -1.0;
    c.request(req);
    let mut out = Vec::new();
    drive(&mut c, &params(), 0.0, &mut out);
    let a = &answers(&out)[0];
    assert_eq!(a.status, Status::Rejected);
    assert!(a.reason.starts_with("deadline"), "{}", a.reason);
}

mod properties {
    use super::*;
    use coalition::app::EventKind;
    use proptest::prelude::*;
    use std::collections::HashMap;

    #[derive(Debug, Clone)]
    enum Op {
        /// Requests sent together (id, demand, priority), then the work run.
        Burst(Vec<(u8, u8, u8)>),
        /// A task event for `t{id}`.
        Done(u8, u8),
    }

    fn op() -> impl Strategy<Value = Op> {
        prop_oneof![
            3 => prop::collection::vec((0u8..10, 1u8..4, 0u8..3), 1..5).prop_map(Op::Burst),
            1 => (0u8..10, 0u8..3).prop_map(|(id, k)| Op::Done(id, k)),
        ]
    }

    fn props() -> Params {
        Params {
            population: 10,
            iterations: 5,
            stale_after_s: 1e6,
            planning_window_s: 0.0,
            ..Params::default()
        }
    }

    /// Random sessions with waves, priorities and preemption on a fleet of
    /// eight (returns how many preemptions it made): every request answered once within its burst, no robot in two
    /// coalitions, each robot's transitions a chain, no task losing a robot to
    /// one of equal or lower priority, and a restore from the journal giving
    /// the same coalitions and stored answers.
    fn session(ops: &[Op]) -> Result<usize, TestCaseError> {
        let p = props();
        let mut c = fleet(8);
        c.set_params(&p);
        c.enable_journal();
        let mut priority: HashMap<String, u8> = HashMap::new();
        let mut state: HashMap<String, RobotState> = HashMap::new();
        let mut records = Vec::new();
        for op in ops {
            let mut out = Vec::new();
            let mut sent = 0;
            match op {
                Op::Burst(reqs) => {
                    for &(id, demand, prio) in reqs {
                        let r = request(&format!("t{id}"), f64::from(demand), f64::from(id), prio);
                        priority.entry(r.task_id.clone()).or_insert(prio);
                        c.request(r);
                        sent += 1;
                    }
                }
                Op::Done(id, k) => {
                    let kind = [
                        EventKind::Completed,
                        EventKind::Failed,
                        EventKind::Cancelled,
                    ][*k as usize];
                    let e = Event {
                        task_id: format!("t{id}"),
                        kind,
                        robot_ids: Vec::new(),
                    };
                    c.event(e, &mut out);
                }
            }
            drive(&mut c, &p, 0.0, &mut out);
            prop_assert_eq!(c.queued(), 0);
            let new = c.take_records();
            let answered = new
                .iter()
                .filter(|r| matches!(r, Record::Answer { .. }))
                .count();
            prop_assert_eq!(answered, sent, "one answer per request sent");
            for o in &out {
                if let Output::Transition(t) = o {
                    let from = state.get(&t.robot_id).copied().unwrap_or(RobotState::Idle);
                    prop_assert_eq!(from, t.from, "transition chain of {}", t.robot_id);
                    state.insert(t.robot_id.clone(), t.to);
                }
            }
            let mut owner = HashSet::new();
            for (_, members) in c.fleet().memberships() {
                for m in members {
                    prop_assert!(owner.insert(m.clone()), "{} in two coalitions", m);
                }
            }
            records.extend(new);
        }
        let mut preempted = 0;
        for r in &records {
            if let Record::Preempted { task_id, by, .. } = r {
                prop_assert!(
                    priority[by] > priority[task_id],
                    "{} took robots of {}",
                    by,
                    task_id
                );
                preempted += 1;
            }
        }
        let mut back = App::new(&p);
        back.enable_journal();
        back.restore(records, 1.0);
        prop_assert_eq!(back.fleet().memberships(), c.fleet().memberships());
        for k in 0..10 {
            let id = format!("t{k}");
            prop_assert_eq!(back.stored_answer(&id), c.stored_answer(&id), "{}", id);
        }
        Ok(preempted)
    }

    #[test]
    fn waves_keep_the_nodes_guarantees() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let preempted = AtomicUsize::new(0);
        let config = ProptestConfig {
            cases: 40,
            ..ProptestConfig::default()
        };
        let mut runner = proptest::test_runner::TestRunner::new(config);
        let ops = prop::collection::vec(op(), 1..12);
        runner
            .run(&ops, |ops| {
                preempted.fetch_add(session(&ops)?, Ordering::Relaxed);
                Ok(())
            })
            .unwrap();
        assert!(
            preempted.load(Ordering::Relaxed) > 0,
            "no session preempted: the property never met the case"
        );
    }
}
