use super::*;
use crate::core::multi_task::check::check_plan;
use crate::core::multi_task::waves::{generate_multi, MultiSpec};
use crate::core::multi_task::{Plan, TaskPlan};

const LIMITS: JointLimits = JointLimits {
    nodes: 1_000_000,
    time: Duration::from_secs(120),
};

/// Every plan of the tiny wave: each robot to no task or one, each coalition
/// decided by [`Problem::evaluate`]; the best score.
fn brute_force(s: &MultiScenario) -> PlanScore {
    let (n, k) = (s.robots.len(), s.tasks.len());
    let tasks: Vec<TaskData> = (0..k).map(|t| TaskData::new(s, t)).collect();
    let mut scratch = Scratch::default();
    let mut best: Option<PlanScore> = None;
    let mut owner = vec![0usize; n];
    loop {
        let lines: Vec<TaskPlan> = (0..k)
            .map(|t| {
                let d = &tasks[t];
                let members: Vec<u32> = (0..d.problem.len())
                    .filter(|&c| owner[d.problem.source_index(c)] == t + 1)
                    .map(|c| c as u32)
                    .collect();
                let all_mine = owner.iter().filter(|&&o| o == t + 1).count() == members.len();
                let e = d.problem.evaluate(&members, &mut scratch);
                let th = &d.problem.thresholds;
                let ok = all_mine
                    && e.feasible
                    && e.point[0] <= th.max_time
                    && e.point[1] <= th.max_cost
                    && members.len() <= th.max_robots;
                TaskPlan {
                    id: String::new(),
                    priority: d.priority,
                    selected: ok.then(|| CoalitionSummary {
                        robots: Vec::new(),
                        time: e.point[0],
                        cost: e.point[1],
                        robot_count: members.len(),
                        subtasks: Vec::new(),
                    }),
                    reason: String::new(),
                }
            })
            .collect();
        let score = PlanScore::of(&lines);
        if best.as_ref().is_none_or(|b| score.compare(b).is_gt()) {
            best = Some(score);
        }
        let Some(i) = owner.iter().position(|&o| o < k) else {
            break;
        };
        owner[i] += 1;
        for o in &mut owner[..i] {
            *o = 0;
        }
    }
    best.unwrap_or_else(|| PlanScore::of(&[]))
}

fn plan_of(s: &MultiScenario, out: &JointOutcome) -> Plan {
    let lines = s
        .tasks
        .iter()
        .zip(&out.selected)
        .map(|(t, sel)| TaskPlan {
            id: t.task.id.clone(),
            priority: t.priority,
            selected: sel.clone(),
            reason: String::new(),
        })
        .collect();
    Plan::new("exact", 0.0, lines)
}

fn tiny(
    robots: usize,
    seed: u64,
    tasks: usize,
    levels: u32,
    deadline: Option<f64>,
) -> MultiScenario {
    let mut s = generate_multi(
        robots,
        seed,
        1,
        MultiSpec {
            tasks,
            levels,
            deadline,
        },
    );
    for r in &mut s.robots {
        r.battery = r.battery.max(0.5);
    }
    for t in &mut s.tasks {
        t.task.subtasks.truncate(2);
    }
    s
}

#[test]
fn the_joint_program_matches_brute_force_on_tiny_waves() {
    let mut contested = 0;
    for seed in 1..=12 {
        let (tasks, levels, deadline) = match seed % 3 {
            0 => (2, 1, None),
            1 => (3, 2, None),
            _ => (2, 2, Some(600.0)),
        };
        let s = tiny(
            if tasks == 3 { 8 } else { 9 },
            seed,
            tasks,
            levels,
            deadline,
        );
        let truth = brute_force(&s);
        let out = joint(&s, None, LIMITS).expect("solves");
        assert!(out.optimal, "seed {seed}: not proven");
        let plan = plan_of(&s, &out);
        check_plan(&s, &plan).expect("valid");
        assert!(
            plan.score().compare(&truth).is_eq(),
            "seed {seed}: joint {:?} vs brute force {truth:?}",
            plan.score()
        );
        contested += usize::from(truth.levels.iter().map(|l| l.1).sum::<usize>() < tasks);
    }
    assert!(contested > 0, "some wave leaves a task unstaffed");
}

#[test]
fn a_warm_start_and_a_node_limit_keep_the_plan_valid() {
    let s = generate_multi(
        200,
        1,
        2,
        MultiSpec {
            tasks: 5,
            levels: 1,
            deadline: None,
        },
    );
    let cfg = crate::core::multi_task::planner::PlannerConfig {
        exact: None,
        ..Default::default()
    };
    let start = crate::core::multi_task::planner::plan(&s, &cfg);
    let known: Vec<Option<CoalitionSummary>> =
        start.tasks.iter().map(|t| t.selected.clone()).collect();
    let tight = JointLimits {
        nodes: 1,
        time: Duration::from_secs(60),
    };
    let out = joint(&s, Some(&known), tight).expect("runs");
    let partial = plan_of(&s, &out);
    check_plan(&s, &partial).expect("valid");
    assert!(
        !partial.score().compare(&start.score()).is_lt(),
        "never worse than the warm start"
    );
    let full = joint(&s, Some(&out.selected), LIMITS).expect("runs");
    assert!(full.optimal);
    let best = plan_of(&s, &full).score();
    assert!(
        !partial.score().compare(&best).is_gt(),
        "the optimum is at least as good"
    );
    if let Some(lb) = out.bound.sum_time {
        assert!(lb <= best.sum_time + 1e-6);
    }
}

#[test]
fn different_constraints_are_refused() {
    let mut s = tiny(6, 1, 2, 1, None);
    s.tasks[1].task.locational_constraints[0].relation = crate::core::model::Relation::Different;
    let e = joint(&s, None, LIMITS).expect_err("refused");
    assert_eq!(e, JointError::Different("t1".into()));
}
