//! The selected coalition under time weight 1 is the fastest feasible coalition:
//! checked against the nearest-first rule computed here from the scenario (in
//! coverage `task` feasibility is the capability sums plus the carriers' sums of
//! the `same` constraints, so the shortest feasible prefix in arrival order gives
//! the least possible time), on generated fleets of 1,000, 5,000 and 10,000 robots.
//! Under cost weight 1 and robot-count weight 1 the selected coalition is the
//! exact cheapest and smallest one (proven by the exact extremes without any
//! limit, which agree with enumeration on small cases in the library's tests);
//! in coverage `subtasks` the selected count is the smallest, proven by the
//! type programs' bound.
use coalition::core::exact::single_objective::{min_cost, min_count};
use coalition::core::exact::ExactLimits;
use coalition::core::generate::generate;
use coalition::core::model::{Coverage, CriteriaWeights, Relation, Scenario};
use coalition::core::problem::{filter_robots, FeasibilityWeights, Problem};
use coalition::core::solve::{solve, FrontMode, SolverConfig};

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

#[test]
fn cost_and_count_weights_select_the_exact_cheapest_and_smallest() {
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let mut sc = generate(robots, seed, demand);
            sc.task.coverage = Coverage::Task;
            let c = filter_robots(&sc.robots, sc.task.min_battery);
            let p = Problem::new(&sc.robots, &c, &sc.task, FeasibilityWeights::default());
            let (cheapest, smallest) = (
                min_cost(&p, &ExactLimits::none()).expect("exact cheapest"),
                min_count(&p, &ExactLimits::none()).expect("exact smallest"),
            );
            assert!(cheapest.proven && smallest.proven);
            let cost = cheapest.best.expect("a cheapest coalition").eval.point[1];
            let count = smallest.best.expect("a smallest coalition").eval.point[2];
            for (w_cost, w_count) in [(1.0, 0.0), (0.0, 1.0)] {
                let mut task = sc.task.clone();
                task.criteria_weights = CriteriaWeights {
                    time: 0.0,
                    cost: w_cost,
                    robots: w_count,
                };
                for front in MODES {
                    let out = solve(&sc.robots, &task, &config(front));
                    let sel = out.selected.expect("selected");
                    if w_cost > 0.0 {
                        assert!(
                            sel.cost <= cost * (1.0 + 1e-9),
                            "{robots} robots, seed {seed}, {front}: selected cost {} vs cheapest {cost}",
                            sel.cost
                        );
                    } else {
                        assert_eq!(
                            sel.robot_count as f64, count,
                            "{robots} robots, seed {seed}, {front}: selected count vs smallest"
                        );
                    }
                }
            }
        }
    }
}

/// Coverage `subtasks`: under robot-count weight 1 the selected coalition has
/// the fewest members possible, the minimum proven by the type programs' bound
/// (every team's own fewest members, summed, met by a coalition).
#[test]
fn count_weight_selects_the_smallest_in_subtasks_coverage() {
    let types_only = ExactLimits {
        candidates: Some(0),
        ..ExactLimits::default()
    };
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let mut sc = generate(robots, seed, demand);
            sc.task.coverage = Coverage::Subtasks;
            let c = filter_robots(&sc.robots, sc.task.min_battery);
            let p = Problem::new(&sc.robots, &c, &sc.task, FeasibilityWeights::default());
            let smallest = min_count(&p, &types_only).expect("smallest");
            let count = smallest.best.expect("a smallest coalition").eval.point[2];
            assert_eq!(
                count, smallest.bound,
                "{robots} robots, seed {seed}: not proven"
            );
            sc.task.criteria_weights = CriteriaWeights {
                time: 0.0,
                cost: 0.0,
                robots: 1.0,
            };
            for front in MODES {
                let out = solve(&sc.robots, &sc.task, &config(front));
                let sel = out.selected.expect("selected");
                assert_eq!(
                    sel.robot_count as f64, count,
                    "{robots} robots, seed {seed}, {front}: selected count vs smallest"
                );
            }
        }
    }
}
