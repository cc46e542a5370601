//! The scenario generator (spec `problem.md`, "The scenario file"), following the
//! paper's setting: 3 sensing and 3 actuating kinds, 3 sub-tasks and the locational
//! constraints `s1 = a1, s2 = a2, s3 = a3` (as `same` constraints on kind k).
//!
//! Distributions:
//! - robot capabilities: uniform integers in `0..=3` per kind;
//! - battery `U[0, 1]`, speed `U[0.5, 2.0]` m/s, cost `U[1, 10]`;
//! - positions uniform in the 1000 m x 1000 m square `[0, 1000]^2` at `z = 0`; the
//!   target uniform in the same square;
//! - sub-task requirements: uniform integers in `1..=D` per kind (`D` = demand);
//! - `max_robots = 50`, `min_battery = 0.4`, `max_time = max_cost = 1e9`, criteria
//!   weights time 1, cost 0, robots 0.
//!
//! Rounding, so that files are readable: battery to 3 decimals (0.001), speed to
//! 3 decimals (0.001 m/s), cost to 2 decimals, positions and target to 0.1 m. The
//! rounded values stay inside the stated ranges (bounds included).
//!
//! Determinism: the generator is [`crate::core::optimizer::rng_from_seed`]
//! (`Pcg64::seed_from_u64`). The task is drawn first (target, then the sub-tasks'
//! sensing and actuating requirements in order), then the robots in order (per robot:
//! 3 sensing, 3 actuating, battery, speed, cost, x, y). Hence the same seed and
//! arguments give the same scenario, and for the same seed and demand a smaller fleet
//! is a prefix of a larger one with the same task.
//!
//! Ids: robots `r0`..`r{N-1}`, task `t{seed}`, sub-tasks `sub1`..`sub3`.
//!
//! Small fleets are often infeasible under three `same` constraints (10 robots,
//! `D = 1`: about 3 seeds in 4 have a feasible coalition); nothing here hides that.
use super::model::{
    Coverage, CriteriaWeights, LocationalConstraint, Relation, Robot, Scenario, SubTask, Task,
};
use super::optimizer::rng_from_seed;
use rand::Rng;

/// Sensing kinds (r) of a generated scenario.
pub const SENSING_KINDS: usize = 3;
/// Actuating kinds (d) of a generated scenario.
pub const ACTUATING_KINDS: usize = 3;
/// Sub-tasks of a generated task.
pub const SUBTASKS: usize = 3;
/// Largest capability quantity of a generated robot (quantities are `0..=MAX_CAPABILITY`).
pub const MAX_CAPABILITY: u32 = 3;
/// Side of the square area, metres.
pub const AREA_SIDE: f64 = 1000.0;
/// The generator's default demand `D` (sub-task requirements uniform in `1..=D`).
pub const DEFAULT_DEMAND: u32 = 2;

/// Rounds `x` to `decimals` decimal places.
fn round_to(x: f64, decimals: i32) -> f64 {
    let f = 10f64.powi(decimals);
    (x * f).round() / f
}

/// A point uniform in the area (one decimal), on the ground.
fn point(rng: &mut rand_pcg::Pcg64) -> [f64; 3] {
    let x = round_to(rng.gen_range(0.0..=AREA_SIDE), 1);
    let y = round_to(rng.gen_range(0.0..=AREA_SIDE), 1);
    [x, y, 0.0]
}

/// Robot `r{i}`, drawn in the order of the module docs.
fn robot(i: usize, rng: &mut rand_pcg::Pcg64) -> Robot {
    let sensing = (0..SENSING_KINDS)
        .map(|_| f64::from(rng.gen_range(0..=MAX_CAPABILITY)))
        .collect();
    let actuating = (0..ACTUATING_KINDS)
        .map(|_| f64::from(rng.gen_range(0..=MAX_CAPABILITY)))
        .collect();
    let battery = round_to(rng.gen_range(0.0..=1.0), 3);
    let speed = round_to(rng.gen_range(0.5..=2.0), 3);
    let cost = round_to(rng.gen_range(1.0..=10.0), 2);
    let position = point(rng);
    Robot {
        id: format!("r{i}"),
        sensing,
        actuating,
        battery,
        speed,
        cost,
        position,
    }
}

/// Generates a scenario with `robots` robots, seeded by `seed`, with sub-task
/// requirements uniform integers in `1..=demand` per kind (see the module docs for
/// every distribution and the rounding). A `demand` of 0 is treated as 1.
pub fn generate(robots: usize, seed: u64, demand: u32) -> Scenario {
    let demand = demand.max(1);
    let mut rng = rng_from_seed(seed);
    let target = point(&mut rng);
    let subtasks = (1..=SUBTASKS)
        .map(|k| SubTask {
            name: format!("sub{k}"),
            sensing: (0..SENSING_KINDS)
                .map(|_| f64::from(rng.gen_range(1..=demand)))
                .collect(),
            actuating: (0..ACTUATING_KINDS)
                .map(|_| f64::from(rng.gen_range(1..=demand)))
                .collect(),
        })
        .collect();
    let fleet = (0..robots).map(|i| robot(i, &mut rng)).collect();
    let locational_constraints = (0..SENSING_KINDS.min(ACTUATING_KINDS))
        .map(|k| LocationalConstraint {
            sensor: k,
            actuator: k,
            relation: Relation::Same,
        })
        .collect();
    Scenario {
        robots: fleet,
        task: Task {
            id: format!("t{seed}"),
            target,
            subtasks,
            locational_constraints,
            max_robots: 50,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.4,
            criteria_weights: CriteriaWeights::default(),
            coverage: Coverage::default(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_bytes() {
        let a = serde_json::to_string(&generate(50, 7, 2)).unwrap();
        let b = serde_json::to_string(&generate(50, 7, 2)).unwrap();
        assert_eq!(a, b);
        let c = serde_json::to_string(&generate(50, 8, 2)).unwrap();
        assert_ne!(a, c);
        let d = serde_json::to_string(&generate(50, 7, 3)).unwrap();
        assert_ne!(a, d);
    }

    #[test]
    fn output_is_valid_and_round_trips() {
        for seed in 0..20 {
            let s = generate(30, seed, 1 + (seed % 4) as u32);
            s.validate().unwrap();
            let text = serde_json::to_string_pretty(&s).unwrap();
            let back = Scenario::from_json(&text).unwrap();
            assert_eq!(back, s);
            assert_eq!(
                serde_json::to_string_pretty(&back).unwrap(),
                text,
                "byte-identical after a round trip"
            );
        }
    }

    #[test]
    fn values_in_their_ranges_and_rounded() {
        let demand = 4;
        let s = generate(500, 3, demand);
        assert_eq!(s.robots.len(), 500);
        let on_grid = |x: f64, decimals: i32| (round_to(x, decimals) - x).abs() < 1e-12;
        for (i, r) in s.robots.iter().enumerate() {
            assert_eq!(r.id, format!("r{i}"));
            assert_eq!(r.sensing.len(), 3);
            assert_eq!(r.actuating.len(), 3);
            for &c in r.sensing.iter().chain(&r.actuating) {
                assert!((0.0..=3.0).contains(&c) && c.fract() == 0.0, "{c}");
            }
            assert!((0.0..=1.0).contains(&r.battery) && on_grid(r.battery, 3));
            assert!((0.5..=2.0).contains(&r.speed) && on_grid(r.speed, 3));
            assert!((1.0..=10.0).contains(&r.cost) && on_grid(r.cost, 2));
            for k in 0..2 {
                assert!((0.0..=AREA_SIDE).contains(&r.position[k]));
                assert!(on_grid(r.position[k], 1));
            }
            assert_eq!(r.position[2], 0.0);
        }
        let t = &s.task;
        assert_eq!(t.id, "t3");
        assert_eq!(t.subtasks.len(), 3);
        for st in &t.subtasks {
            for &q in st.sensing.iter().chain(&st.actuating) {
                assert!((1.0..=f64::from(demand)).contains(&q) && q.fract() == 0.0);
            }
        }
        assert_eq!(t.locational_constraints.len(), 3);
        for (k, c) in t.locational_constraints.iter().enumerate() {
            assert_eq!((c.sensor, c.actuator, c.relation), (k, k, Relation::Same));
        }
        assert_eq!(t.max_robots, 50);
        assert_eq!(t.min_battery, 0.4);
        assert_eq!((t.max_time, t.max_cost), (1e9, 1e9));
        assert_eq!(t.criteria_weights.as_array(), [1.0, 0.0, 0.0]);
        // Roughly uniform: mean battery near 0.5, every capability value occurs.
        let mean = s.robots.iter().map(|r| r.battery).sum::<f64>() / 500.0;
        assert!((mean - 0.5).abs() < 0.06, "{mean}");
        for v in 0..=3 {
            assert!(s.robots.iter().any(|r| r.sensing[0] == f64::from(v)));
        }
    }

    #[test]
    fn smaller_fleet_is_a_prefix() {
        let small = generate(10, 11, 2);
        let large = generate(40, 11, 2);
        assert_eq!(small.task, large.task);
        assert_eq!(small.robots[..], large.robots[..10]);
    }

    #[test]
    fn demand_zero_is_one_and_empty_fleet_is_fine() {
        let s = generate(0, 1, 0);
        assert!(s.robots.is_empty());
        assert!(s.task.subtasks.iter().all(|st| st
            .sensing
            .iter()
            .chain(&st.actuating)
            .all(|&q| q == 1.0)));
    }
}
