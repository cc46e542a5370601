//! The selected coalition under time weight 1 is the fastest feasible coalition:
//! checked against the nearest-first rule computed here from the scenario (in
//! coverage `task` feasibility is the capability sums plus the carriers' sums of
//! the `same` constraints, so the shortest feasible prefix in arrival order gives
//! the least possible time), on generated fleets of 1,000, 5,000 and 10,000 robots.
//! Under cost weight 1 and robot-count weight 1, in both coverage modes, the
//! selected coalition passes an independent model check and is the cheapest
//! and smallest one: checked against an oracle that shares no code with the
//! solve (`oracle.rs`: a 0-1 program over a provably sufficient pool, solved by
//! branch and bound, with its relaxation's bound as a certificate).
use crate::oracle::{optimum, Model, Objective};
use coalition::core::generate::generate;
use coalition::core::model::{Coverage, CriteriaWeights, Relation, Scenario};
use coalition::core::solve::{solve, CoalitionSummary, FrontMode, SolverConfig};

/// Both front modes: the whole front, and the node's (the answer only).
const MODES: [FrontMode; 2] = [FrontMode::Full, FrontMode::Answer];

fn config(front: FrontMode) -> SolverConfig {
    SolverConfig {
        front,
        ..SolverConfig::default()
    }
}

/// The arrival time of the last member of the shortest feasible prefix.
fn nearest_first_time(sc: &Scenario) -> Option<f64> {
    let t = &sc.task;
    let (s_req, a_req) = t.requirement();
    let mut cands: Vec<(f64, usize)> = sc
        .robots
        .iter()
        .enumerate()
        .filter(|(_, r)| r.battery >= t.min_battery)
        .map(|(i, r)| {
            let d: f64 = (0..3)
                .map(|k| (r.position[k] - t.target[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            (d / r.speed, i)
        })
        .collect();
    cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut s, mut a) = (vec![0.0; s_req.len()], vec![0.0; a_req.len()]);
    let mut carried = vec![(0.0, 0.0); t.locational_constraints.len()];
    for (time, i) in cands {
        let r = &sc.robots[i];
        s.iter_mut().zip(&r.sensing).for_each(|(x, y)| *x += y);
        a.iter_mut().zip(&r.actuating).for_each(|(x, y)| *x += y);
        for (c, lc) in carried.iter_mut().zip(&t.locational_constraints) {
            assert_eq!(lc.relation, Relation::Same);
            if r.sensing[lc.sensor] > 0.0 && r.actuating[lc.actuator] > 0.0 {
                c.0 += r.sensing[lc.sensor];
                c.1 += r.actuating[lc.actuator];
            }
        }
        let sums = s
            .iter()
            .zip(&s_req)
            .chain(a.iter().zip(&a_req))
            .all(|(x, q)| *x >= q - 1e-9);
        let same = carried
            .iter()
            .zip(&t.locational_constraints)
            .all(|(c, lc)| c.0 >= s_req[lc.sensor] - 1e-9 && c.1 >= a_req[lc.actuator] - 1e-9);
        if sums && same {
            return Some(time);
        }
    }
    None
}

#[test]
fn time_weight_selects_the_fastest_feasible_coalition() {
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let mut sc = generate(robots, seed, demand);
            sc.task.coverage = Coverage::Task;
            let best = nearest_first_time(&sc).expect("feasible");
            for front in MODES {
                let out = solve(&sc.robots, &sc.task, &config(front));
                let sel = out.selected.expect("selected");
                assert!(sel.robot_count <= sc.task.max_robots);
                assert!(
                    (sel.time - best).abs() <= 1e-9 * best.max(1.0),
                    "{robots} robots, seed {seed}, {front}: selected time {} vs fastest {best}",
                    sel.time
                );
            }
        }
    }
}

/// The solve's selection under `weights`, as teams of robot indices (one team
/// in coverage `task`), after the model check.
fn selected_teams(
    sc: &Scenario,
    model: &Model,
    weights: CriteriaWeights,
    front: FrontMode,
) -> (CoalitionSummary, Vec<Vec<usize>>) {
    let mut task = sc.task.clone();
    task.criteria_weights = weights;
    let out = solve(&sc.robots, &task, &config(front));
    let sel = out.selected.expect("selected");
    let teams = match task.coverage {
        Coverage::Task => vec![model.index(&sel.robots)],
        Coverage::Subtasks => sel
            .subtasks
            .iter()
            .map(|s| model.index(&s.robots))
            .collect(),
    };
    model
        .check(&teams)
        .unwrap_or_else(|e| panic!("the selected coalition fails the model check: {e}"));
    (sel, teams)
}

const COST: CriteriaWeights = CriteriaWeights {
    time: 0.0,
    cost: 1.0,
    robots: 0.0,
};
const COUNT: CriteriaWeights = CriteriaWeights {
    time: 0.0,
    cost: 0.0,
    robots: 1.0,
};

/// Under cost weight 1 and under robot-count weight 1 the selected coalition
/// passes the model check and is the oracle's cheapest / smallest (`oracle.rs`:
/// a 0-1 program over a provably sufficient pool); the relaxation's bound, a
/// certificate computed here, is met.
#[test]
fn cost_and_count_weights_select_the_cheapest_and_smallest() {
    let mut cases = 0;
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let mut sc = generate(robots, seed, demand);
            sc.task.coverage = Coverage::Task;
            let model = Model::new(&sc.robots, &sc.task);
            assert!(
                model.pool().len() < model.candidates().len(),
                "{robots} robots: nothing pruned"
            );
            for (weights, objective) in [(COST, Objective::Cost), (COUNT, Objective::Count)] {
                let best = optimum(&model, objective).expect("a feasible coalition");
                let got = selected_value(&sc, &model, weights, objective);
                let case = format!("{robots} robots, seed {seed}: selected {objective:?} {got}");
                assert!(
                    got >= best.lower_bound - 1e-6,
                    "{case} below the certificate {}",
                    best.lower_bound
                );
                assert!(
                    (got - best.value).abs() <= 1e-9 * best.value.max(1.0),
                    "{case}, the oracle's optimum {}",
                    best.value
                );
                cases += 1;
            }
            if robots == 1000 {
                // The default solve's front holds both (the late exact seeds).
                let (cost, count) = front_least(&sc, &model);
                let best = |o| optimum(&model, o).expect("feasible").value;
                assert!(
                    (cost - best(Objective::Cost)).abs() < 1e-9,
                    "seed {seed}: front's least cost {cost}"
                );
                assert_eq!(
                    count,
                    best(Objective::Count),
                    "seed {seed}: front's fewest members"
                );
            }
        }
    }
    assert_eq!(cases, 3 * 3 * 2);
}

/// The least cost and the fewest members on the front of the default solve,
/// each front coalition passing the model check.
fn front_least(sc: &Scenario, model: &Model) -> (f64, f64) {
    let out = solve(&sc.robots, &sc.task, &SolverConfig::default());
    assert!(!out.front.is_empty());
    for c in &out.front {
        let teams = match sc.task.coverage {
            Coverage::Task => vec![model.index(&c.robots)],
            Coverage::Subtasks => c.subtasks.iter().map(|s| model.index(&s.robots)).collect(),
        };
        if let Err(e) = model.check(&teams) {
            panic!("a front coalition fails the model check: {e}");
        }
    }
    let least = |f: &dyn Fn(&CoalitionSummary) -> f64| {
        out.front.iter().map(f).fold(f64::INFINITY, f64::min)
    };
    (least(&|c| c.cost), least(&|c| c.robot_count as f64))
}

/// The selected coalition's cost or count under `weights`, the same in both
/// front modes (each selection passing the model check).
fn selected_value(
    sc: &Scenario,
    model: &Model,
    weights: CriteriaWeights,
    objective: Objective,
) -> f64 {
    let values: Vec<f64> = MODES
        .iter()
        .map(|&front| {
            let (sel, _) = selected_teams(sc, model, weights, front);
            match objective {
                Objective::Cost => sel.cost,
                Objective::Count => sel.robot_count as f64,
            }
        })
        .collect();
    assert!(
        (values[0] - values[1]).abs() <= 1e-9 * values[0].max(1.0),
        "{objective:?}: full front {} vs answer mode {}",
        values[0],
        values[1]
    );
    values[0]
}

/// Coverage `subtasks` (teams are disjoint): under robot-count weight 1 the
/// selected coalition passes the model check and meets the certificate
/// "every team's own fewest members, summed" (each team's minimum by the
/// oracle alone), so no coalition has fewer members; under cost weight 1 its
/// cost is at least the teams' own cheapest, summed, and on 1,000 robots it is
/// the oracle's cheapest of the whole program.
#[test]
fn cost_and_count_weights_select_the_cheapest_and_smallest_in_subtasks_coverage() {
    let mut cases = 0;
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let mut sc = generate(robots, seed, demand);
            sc.task.coverage = Coverage::Subtasks;
            let model = Model::new(&sc.robots, &sc.task);
            let alone = |objective| -> f64 {
                (0..model.teams.len())
                    .map(|t| optimum(&model.alone(t), objective).expect("a team").value)
                    .sum()
            };
            let case = format!("{robots} robots, seed {seed}");
            let count = selected_value(&sc, &model, COUNT, Objective::Count);
            assert_eq!(
                count,
                alone(Objective::Count),
                "{case}: selected count vs the teams' fewest, summed"
            );
            let cost = selected_value(&sc, &model, COST, Objective::Cost);
            assert!(
                cost >= alone(Objective::Cost) - 1e-9,
                "{case}: cost {cost} below the teams' cheapest"
            );
            if robots == 1000 {
                let best = optimum(&model, Objective::Cost).expect("a feasible coalition");
                assert!(
                    (cost - best.value).abs() <= 1e-9 * best.value,
                    "{case}: cost {cost} vs {best:?}"
                );
            }
            cases += 1;
        }
    }
    assert_eq!(cases, 3 * 3);
}
