use super::*;
use crate::core::multi_task::check::check_plan;
use crate::core::multi_task::waves::{generate_multi, MultiSpec};
use crate::core::multi_task::{Plan, TaskPlan};
use crate::core::solve::SubTaskSplit;

const LIMITS: JointLimits = JointLimits {
    nodes: 1_000_000,
    time: Duration::from_secs(120),
};

/// Every plan of the tiny wave: each robot to no task or one; a task's
/// robots staff it when [`staffed`] says so; the best score. Nothing of the
/// program's (no [`Problem`]): feasibility is the independent check's.
fn brute_force(s: &MultiScenario) -> PlanScore {
    let (n, k) = (s.robots.len(), s.tasks.len());
    let table: Vec<Vec<Option<CoalitionSummary>>> = (0..k)
        .map(|t| (0..1usize << n).map(|mask| staffed(s, t, mask)).collect())
        .collect();
    let mut best: Option<PlanScore> = None;
    let mut owner = vec![0usize; n];
    loop {
        let lines: Vec<TaskPlan> = (0..k)
            .map(|t| {
                let mask = (0..n)
                    .filter(|&i| owner[i] == t + 1)
                    .map(|i| 1 << i)
                    .sum::<usize>();
                line(s, t, table[t][mask].clone())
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

/// Task `t`'s line of a plan.
fn line(s: &MultiScenario, t: usize, selected: Option<CoalitionSummary>) -> TaskPlan {
    TaskPlan {
        id: s.tasks[t].task.id.clone(),
        priority: s.tasks[t].priority,
        selected,
        reason: String::new(),
    }
}

/// The robots of `mask` (bits over the fleet) as task `t`'s coalition, when
/// some split of them into its sub-task teams passes [`check_plan`] (a plan
/// with that line alone); `None` when none does.
fn staffed(s: &MultiScenario, t: usize, mask: usize) -> Option<CoalitionSummary> {
    let task = &s.tasks[t].task;
    let members: Vec<&crate::core::model::Robot> = (0..s.robots.len())
        .filter(|i| mask >> i & 1 == 1)
        .map(|i| &s.robots[i])
        .collect();
    let teams = task.subtasks.len();
    let time = members
        .iter()
        .map(|r| r.travel_time(task.target))
        .fold(0.0, f64::max);
    (0..teams.pow(members.len() as u32)).find_map(|code| {
        let mut subtasks: Vec<SubTaskSplit> = task
            .subtasks
            .iter()
            .map(|st| SubTaskSplit {
                name: st.name.clone(),
                robots: Vec::new(),
                covered: true,
            })
            .collect();
        let mut rest = code;
        for r in &members {
            subtasks[rest % teams].robots.push(r.id.clone());
            rest /= teams;
        }
        let sel = CoalitionSummary {
            robots: members.iter().map(|r| r.id.clone()).collect(),
            time,
            cost: members.iter().map(|r| r.cost).sum(),
            robot_count: members.len(),
            subtasks,
        };
        let mut lines: Vec<TaskPlan> = (0..s.tasks.len()).map(|u| line(s, u, None)).collect();
        lines[t].selected = Some(sel.clone());
        check_plan(s, &Plan::new("brute force", 0.0, lines))
            .is_ok()
            .then_some(sel)
    })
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
    let lb = out.bound.sum_time.expect("a bound on the summed time");
    assert!(
        lb <= best.sum_time + 1e-6,
        "bound {lb} over the optimum's {}",
        best.sum_time
    );
}

#[test]
fn different_constraints_are_refused() {
    let mut s = tiny(6, 1, 2, 1, None);
    s.tasks[1].task.locational_constraints[0].relation = crate::core::model::Relation::Different;
    let e = joint(&s, None, LIMITS).expect_err("refused");
    assert_eq!(e, JointError::Different("t1".into()));
}
