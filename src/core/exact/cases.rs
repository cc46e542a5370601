//! Small problems for the exact methods' tests (checked against enumeration
//! and brute force), and the checks those tests share.
use crate::core::enumerate::true_front;
use crate::core::generate::generate;
use crate::core::model::{
    Coverage, CriteriaWeights, LocationalConstraint, Relation, Robot, SubTask, Task,
};
use crate::core::pareto::{same_point, Point};
use crate::core::problem::{filter_robots, FeasibilityWeights, Problem};
use rand::Rng;

/// Asserts that two fronts hold the same objective vectors.
pub(super) fn assert_same_front(a: &[Point], b: &[Point], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for p in a {
        assert!(b.iter().any(|q| same_point(p, q)), "{what}: {p:?} missing");
    }
}

/// The enumerated front's points within the thresholds (a point dominating
/// one within them is within them too, so this is the front within them).
pub(super) fn front_within_thresholds(p: &Problem) -> Vec<Point> {
    true_front(p)
        .unwrap()
        .archive
        .points()
        .into_iter()
        .filter(|q| p.thresholds.violated(q).is_none())
        .collect()
}

/// A task of `subtasks` and `constraints` at the origin, with thresholds that
/// do not bind (at most 50 robots).
pub(crate) fn task_of(
    subtasks: Vec<SubTask>,
    constraints: Vec<LocationalConstraint>,
    coverage: Coverage,
) -> Task {
    Task {
        id: "t".into(),
        target: [0.0; 3],
        subtasks,
        locational_constraints: constraints,
        max_robots: 50,
        max_time: 1e9,
        max_cost: 1e9,
        min_battery: 0.0,
        criteria_weights: CriteriaWeights::default(),
        coverage,
    }
}

/// A `same` constraint on sensor and actuator `k`.
pub(crate) fn same_on(k: usize) -> LocationalConstraint {
    LocationalConstraint {
        sensor: k,
        actuator: k,
        relation: Relation::Same,
    }
}

/// A `generate` scenario in coverage `task`, battery-filtered.
pub(super) fn generated_problem(robots: usize, seed: u64, demand: u32) -> Problem {
    let mut s = generate(robots, seed, demand);
    s.task.coverage = Coverage::Task;
    let c = filter_robots(&s.robots, s.task.min_battery);
    Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default())
}

/// Up to `n_max` robots with 2 sensing and 2 actuating kinds, few distinct costs
/// and times (so that ties occur), 2 or 3 sub-tasks with small requirements, 0 to
/// 2 `same` constraints, coverage `subtasks`; odd cases get binding thresholds.
pub(super) fn random_subtasks_problem(
    rng: &mut rand_pcg::Pcg64,
    case: usize,
    n_max: usize,
) -> Problem {
    let n = rng.gen_range(1..=n_max);
    let robots: Vec<Robot> = (0..n)
        .map(|i| Robot {
            id: format!("r{i}"),
            sensing: (0..2).map(|_| f64::from(rng.gen_range(0..=2))).collect(),
            actuating: (0..2).map(|_| f64::from(rng.gen_range(0..=2))).collect(),
            battery: 1.0,
            speed: 1.0,
            cost: f64::from(rng.gen_range(1..=4)) * 0.5,
            position: [f64::from(rng.gen_range(1..5)) * 10.0, 0.0, 0.0],
        })
        .collect();
    let subtasks = (0..rng.gen_range(2..=3))
        .map(|k| SubTask {
            name: format!("s{k}"),
            sensing: vec![
                f64::from(rng.gen_range(0..=2)),
                f64::from(rng.gen_range(1..=2)),
            ],
            actuating: vec![
                f64::from(rng.gen_range(0..=2)),
                f64::from(rng.gen_range(0..=1)),
            ],
        })
        .collect();
    let constraints = (0..rng.gen_range(0..=2)).map(same_on).collect();
    let mut task = task_of(subtasks, constraints, Coverage::Subtasks);
    if case % 2 == 1 {
        task.max_robots = rng.gen_range(2..=6);
        task.max_time = f64::from(rng.gen_range(20..=50));
        task.max_cost = f64::from(rng.gen_range(4..=16)) * 0.5;
    }
    let idx: Vec<usize> = (0..n).collect();
    Problem::new(&robots, &idx, &task, FeasibilityWeights::default())
}

/// True when every team of a coalition (`teams[j]` of `members[j]`) covers its
/// sub-task's requirement on every extended column, recomputed from the rows.
pub(super) fn teams_cover(p: &Problem, members: &[u32], teams: &[u16]) -> bool {
    members.len() == teams.len()
        && (0..p.teams()).all(|t| {
            let req = p.team_requirement(t);
            (0..p.ext_width()).all(|c| {
                let sum: f64 = members
                    .iter()
                    .zip(teams)
                    .filter(|(_, &k)| k as usize == t)
                    .map(|(&m, _)| p.ext_row(m as usize)[c])
                    .sum();
                sum >= req[c] - 1e-9
            })
        })
}

/// Up to 16 robots with 2 sensing and 2 actuating kinds (integral capabilities
/// in two cases of three, tenths in the third), few distinct costs and times,
/// one sub-task, 0 to 2 `same` constraints, coverage `task`; odd cases get
/// binding thresholds.
pub(super) fn random_task_problem(rng: &mut rand_pcg::Pcg64, case: usize) -> Problem {
    let n = rng.gen_range(1..=16);
    let integral = !case.is_multiple_of(3);
    let cap = |rng: &mut rand_pcg::Pcg64| -> f64 {
        if rng.gen_bool(0.35) {
            0.0
        } else if integral {
            f64::from(rng.gen_range(1..=3))
        } else {
            (rng.gen_range(0.1..3.0f64) * 10.0).round() / 10.0
        }
    };
    let robots: Vec<Robot> = (0..n)
        .map(|i| Robot {
            id: format!("r{i}"),
            sensing: (0..2).map(|_| cap(rng)).collect(),
            actuating: (0..2).map(|_| cap(rng)).collect(),
            battery: 1.0,
            speed: 1.0,
            cost: f64::from(rng.gen_range(1..=4)) * 0.5,
            position: [f64::from(rng.gen_range(1..5)) * 10.0, 0.0, 0.0],
        })
        .collect();
    let subtask = SubTask {
        name: "a".into(),
        sensing: vec![
            f64::from(rng.gen_range(0..=4)),
            f64::from(rng.gen_range(1..=4)),
        ],
        actuating: vec![f64::from(rng.gen_range(0..=4)), 0.0],
    };
    let constraints = (0..rng.gen_range(0..=2)).map(same_on).collect();
    let mut task = task_of(vec![subtask], constraints, Coverage::Task);
    // Every other case with binding thresholds: the front within them is
    // the enumerated front's points within them (a point dominating one
    // within the thresholds is within them too).
    if case % 2 == 1 {
        task.max_robots = rng.gen_range(1..=4);
        task.max_time = f64::from(rng.gen_range(20..=50));
        task.max_cost = f64::from(rng.gen_range(2..=12)) * 0.5;
    }
    let idx: Vec<usize> = (0..n).collect();
    Problem::new(&robots, &idx, &task, FeasibilityWeights::default())
}
