use super::check::{check_plan, PlanCheckError};
use super::fcfs::fcfs;
use super::planner::{plan, PlannerConfig};
use super::waves::{generate_multi, MultiSpec};
use super::*;
use crate::core::solve::solve;
use std::time::Duration;

/// The planner with a wall-time cap no plan here reaches: each stops at its
/// work budget alone (the default 2 s cap could cut a plan on a loaded
/// machine, and then it depends on the machine's speed).
fn unhurried() -> PlannerConfig {
    PlannerConfig {
        budget: Duration::from_secs(86_400),
        ..PlannerConfig::default()
    }
}

fn line(id: &str, priority: u32, time: Option<f64>, cost: f64) -> TaskPlan {
    TaskPlan {
        id: id.into(),
        priority,
        selected: time.map(|time| CoalitionSummary {
            robots: vec![],
            time,
            cost,
            robot_count: 1,
            subtasks: vec![],
        }),
        reason: String::new(),
    }
}

#[test]
fn plans_compare_by_priority_levels_then_time_then_cost() {
    let a = PlanScore::of(&[line("a", 2, Some(500.0), 1.0), line("b", 0, None, 0.0)]);
    let b = PlanScore::of(&[line("a", 2, None, 0.0), line("b", 0, Some(1.0), 1.0)]);
    assert!(
        a.compare(&b).is_gt(),
        "a high-priority task beats a low one"
    );
    let c = PlanScore::of(&[
        line("a", 2, Some(500.0), 1.0),
        line("b", 0, Some(900.0), 1.0),
    ]);
    assert!(
        c.compare(&a).is_gt(),
        "more staffed at the same top level wins"
    );
    let d = PlanScore::of(&[
        line("a", 2, Some(400.0), 5.0),
        line("b", 0, Some(900.0), 1.0),
    ]);
    assert!(d.compare(&c).is_gt(), "then less summed time");
    let e = PlanScore::of(&[
        line("a", 2, Some(400.0), 4.0),
        line("b", 0, Some(900.0), 1.0),
    ]);
    assert!(e.compare(&d).is_gt(), "then less summed cost");
    assert!(e.compare(&e).is_eq());
}

/// Two one-kind tasks: r0 is near both; r1 serves only t0 (t1 needs battery
/// 0.5). First come, first served gives r0 to t0 and leaves t1 with nothing.
fn scarce() -> MultiScenario {
    let text = r#"{
      "robots": [
        {"id": "r0", "sensing": [1], "actuating": [1], "battery": 0.9, "speed": 1.0, "cost": 1.0, "position": [0, 0, 0]},
        {"id": "r1", "sensing": [1], "actuating": [1], "battery": 0.3, "speed": 1.0, "cost": 1.0, "position": [100, 0, 0]}
      ],
      "tasks": [
        {"id": "t0", "target": [1, 0, 0], "subtasks": [{"name": "s", "sensing": [1], "actuating": [1]}]},
        {"id": "t1", "target": [2, 0, 0], "subtasks": [{"name": "s", "sensing": [1], "actuating": [1]}],
         "min_battery": 0.5, "priority": 0, "deadline": 50}
      ]
    }"#;
    MultiScenario::from_json(text).expect("valid")
}

#[test]
fn the_planner_staffs_what_first_come_first_served_cannot() {
    let s = scarce();
    let base = fcfs(&s, &Default::default());
    assert_eq!(base.staffed, 1);
    assert!(
        base.tasks[1].reason.contains("t0"),
        "{}",
        base.tasks[1].reason
    );
    let p = plan(&s, &PlannerConfig::default());
    assert_eq!(p.staffed, 2, "{p:?}");
    assert!(p.score().compare(&base.score()).is_gt());
    check_plan(&s, &p).expect("valid plan");
    check_plan(&s, &base).expect("valid plan");
}

#[test]
fn the_check_refuses_a_shared_robot_and_a_missed_deadline() {
    let s = scarce();
    let mut p = plan(&s, &PlannerConfig::default());
    let mut shared = p.clone();
    let first = shared.tasks[0].selected.clone();
    shared.tasks[1].selected = first;
    assert!(matches!(
        check_plan(&s, &shared),
        Err(PlanCheckError::Shared { .. })
    ));
    // t1's deadline is 50 s: r1 (98 s away) misses it. Its battery (0.3) is
    // below t1's min_battery too: lowered here, so only the deadline fails.
    let mut late = s.clone();
    late.tasks[1].task.min_battery = 0.0;
    let sel = p.tasks[1].selected.as_mut().expect("t1 staffed");
    sel.robots = vec!["r1".into()];
    sel.time = 98.0;
    assert!(
        sel.subtasks.is_empty(),
        "one sub-task: the line lists no split"
    );
    p.tasks[0].selected = None;
    let err = check_plan(&late, &p).expect_err("late");
    assert!(err.to_string().contains("deadline"), "{err}");
}

#[test]
fn one_task_is_planned_as_solve_answers_it() {
    let mut s = generate_multi(
        60,
        3,
        1,
        MultiSpec {
            tasks: 1,
            levels: 1,
            deadline: None,
        },
    );
    let cfg = PlannerConfig::default();
    let p = plan(&s, &cfg);
    let direct = solve(&s.robots, &s.tasks[0].task, &cfg.solver);
    assert_eq!(p.tasks[0].selected, direct.selected);
    s.tasks.push(s.tasks[0].clone());
    s.tasks[1].task.id = "other".into();
    check_plan(&s, &plan(&s, &cfg)).expect("valid");
}

#[test]
fn generated_waves_give_checked_plans_no_worse_in_staffing_than_fcfs() {
    for (robots, tasks) in [(100, 10), (200, 20)] {
        let s = generate_multi(
            robots,
            1,
            2,
            MultiSpec {
                tasks,
                levels: 3,
                deadline: Some(600.0),
            },
        );
        let base = fcfs(&s, &Default::default());
        let p = plan(&s, &unhurried());
        check_plan(&s, &base).expect("fcfs valid");
        check_plan(&s, &p).expect("planner valid");
        // Staffed tasks per level, highest first (every level in both).
        let (got, fcfs) = (p.score().levels, base.score().levels);
        assert!(got >= fcfs, "{robots} robots: {got:?} vs {fcfs:?}");
    }
}

#[test]
fn bad_fields_are_named() {
    let s = scarce();
    let mut v = s.to_value().expect("value");
    v["tasks"][1]["priority"] = serde_json::json!(-1);
    let e = MultiScenario::from_json(&v.to_string()).expect_err("bad");
    assert_eq!(e.path, "tasks[1].priority");
    v["tasks"][1]["priority"] = serde_json::json!(1);
    v["tasks"][0]["max_robots"] = serde_json::json!("x");
    let e = MultiScenario::from_json(&v.to_string()).expect_err("bad");
    assert_eq!(e.path, "tasks[0].max_robots");
    let back = MultiScenario::from_json(&s.to_value().expect("v").to_string()).expect("round trip");
    assert_eq!(back, s);
}

#[test]
fn the_same_wave_gives_the_same_plan_twice() {
    for (robots, tasks) in [(100, 5), (200, 10)] {
        let s = generate_multi(
            robots,
            2,
            2,
            MultiSpec {
                tasks,
                levels: 2,
                deadline: None,
            },
        );
        let cfg = unhurried();
        let mut a = plan(&s, &cfg);
        let mut b = plan(&s, &cfg);
        (a.seconds, b.seconds) = (0.0, 0.0);
        assert_eq!(a, b, "{robots} robots, {tasks} tasks");
    }
}
