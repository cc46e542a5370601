//! The regret experiment: how far the coalition each algorithm selects is from
//! the best one that exists, under the weight vectors (1,0,0), (0,1,0), (0,0,1)
//! and (1,1,1), in both coverage modes; and, in coverage `task`, whether each
//! selected coalition staffs every sub-task.
//!
//! The reference of a weight vector is the exact front's PROMETHEE II choice
//! under the same weights where the exact front finishes within its limit; else
//! the exact single-objective optima (the fastest coalition by the nearest-first
//! rule, the cheapest and the smallest by [`min_cost`] and [`min_count`]). Where
//! an optimum is not proven (a limit reached: in coverage `subtasks` the
//! programs carry a variable per robot and sub-task and often do), the
//! reference is the best value known: that
//! bound and every front of the scenario, so a ratio is never below 1 for a
//! single objective but is then not a proven regret.
//!
//! The ratio is `selected / reference` of the objective the weight vector puts
//! first (time, cost, robots; for (1,1,1) each of the three).
use super::experiment_plan::{Config, Plan, Size};
use super::experiments::{generate_in, points, problem_of, record, run, run_id, Progress};
use super::raw::{RawData, RegretRecord, StaffingRecord};
use crate::core::exact::single_objective::{min_cost, min_count, ExtremeResult};
use crate::core::exact::{exact_front, ExactLimits};
use crate::core::extreme_seeds::fastest;
use crate::core::metrics::Point;
use crate::core::model::{Coverage, CriteriaWeights, Scenario};
use crate::core::optimizer::NoObserver;
use crate::core::problem::{Problem, Scratch};
use crate::core::solve::{finish, select, split_subtasks, Algorithm, CoalitionSummary, Profile};
use std::collections::HashMap;
use std::time::Duration;

/// The weight vectors (time, cost, robots) of the regret table.
pub const WEIGHTS: [[f64; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
];

/// The id of the nearest-first rule in the regret records.
pub const NEAREST: &str = "nearest-first";

/// Reference kinds.
pub const EXACT_FRONT: &str = "exact front";
/// The proven single-objective optima.
pub const EXACT_EXTREMES: &str = "exact extremes";
/// Some optimum not proven: the best value known.
pub const BEST_FOUND: &str = "best found";

/// A weight vector as its id in the raw files (`1-0-0`).
pub fn weights_id(w: [f64; 3]) -> String {
    format!("{}-{}-{}", w[0], w[1], w[2])
}

/// The configurations compared: QMOPSO in both profiles, NSGA-II and SPEA-II
/// (with the default, scaled initialization).
pub fn regret_configs() -> Vec<Config> {
    vec![
        Config::new(Algorithm::Qmopso, Profile::Scaled),
        Config::new(Algorithm::Qmopso, Profile::Paper),
        Config::new(Algorithm::Nsga2, Profile::Scaled),
        Config::new(Algorithm::Spea2, Profile::Scaled),
    ]
}

// ---------------------------------------------------------------------------
// References
// ---------------------------------------------------------------------------

/// The exact single-objective optima: `(value, proven)` of time, cost, count.
type Extremes = [(Option<f64>, bool); 3];

fn exact_extremes(problem: &Problem, limit: f64) -> Extremes {
    let limits = ExactLimits::time(Duration::from_secs_f64(limit));
    let time = fastest(problem, &mut Scratch::default()).map_or((None, false), |s| {
        (Some(problem.objectives(&s.members)[0]), s.proven)
    });
    let from = |r: Result<ExtremeResult, _>, k: usize| match r {
        // The optimum is known when proven, or when the value meets the
        // proven bound (the type programs' count, its cost tie open).
        Ok(r) => {
            let value = r.best.map(|b| b.eval.point[k]);
            let met = value.is_some_and(|v| v <= r.bound + 1e-9 * (1.0 + v.abs()));
            (value, r.proven || met)
        }
        Err(_) => (None, false),
    };
    [
        time,
        from(min_cost(problem, &limits), 1),
        from(min_count(problem, &limits), 2),
    ]
}

/// The exact front as the front file shows it, when it finishes within `limit`.
fn exact_summaries(
    problem: &Problem,
    scenario: &Scenario,
    limit: f64,
) -> Option<Vec<CoalitionSummary>> {
    let f = exact_front(problem, &ExactLimits::time(Duration::from_secs_f64(limit))).ok()?;
    f.optimal
        .then(|| finish(problem, &f.archive, &scenario.task, scenario.robots.len()).front)
}

/// The objectives a weight vector puts first.
fn primaries(w: [f64; 3]) -> Vec<usize> {
    (0..3).filter(|&k| w[k] > 0.0).collect()
}

/// The reference of weight vector `w`: its kind and the value of each primary
/// objective. `known` holds every point of the scenario's fronts within the
/// thresholds (for the best-found fallback).
fn reference(
    problem: &Problem,
    exact: Option<&[CoalitionSummary]>,
    extremes: &Extremes,
    known: &[Point],
    w: [f64; 3],
) -> (&'static str, [Option<f64>; 3]) {
    let mut values = [None; 3];
    if let Some(front) = exact {
        if let Ok(i) = select(front, &problem.thresholds, w) {
            let p = front[i].point();
            for k in primaries(w) {
                values[k] = Some(p[k]);
            }
        }
        return (EXACT_FRONT, values);
    }
    let mut kind = EXACT_EXTREMES;
    for k in primaries(w) {
        let (value, proven) = extremes[k];
        if proven {
            values[k] = value;
        } else {
            kind = BEST_FOUND;
            values[k] = known
                .iter()
                .map(|p| p[k])
                .chain(value)
                .min_by(f64::total_cmp);
        }
    }
    (kind, values)
}

fn ratios(selected: Option<Point>, optimal: &[Option<f64>; 3]) -> [Option<f64>; 3] {
    let mut out = [None; 3];
    if let Some(p) = selected {
        for k in 0..3 {
            out[k] = optimal[k].map(|o| {
                if o > 0.0 {
                    p[k] / o
                } else if p[k] <= 0.0 {
                    1.0
                } else {
                    f64::INFINITY
                }
            });
        }
    }
    out
}

// ---------------------------------------------------------------------------
// Runs
// ---------------------------------------------------------------------------

/// One selection of one scenario: configuration id, weights, the selected
/// coalition's point and members, and its sub-task split.
struct Selection {
    config: String,
    weights: [f64; 3],
    point: Option<Point>,
    members: Vec<String>,
    split_covered: bool,
}

/// The candidate indices of robot ids in `problem`, sorted.
fn indices(problem: &Problem, ids: &[String]) -> Vec<u32> {
    let index: HashMap<&str, u32> = (0..problem.len())
        .map(|i| (problem.id(i), i as u32))
        .collect();
    let mut v: Vec<u32> = ids
        .iter()
        .filter_map(|r| index.get(r.as_str()).copied())
        .collect();
    v.sort_unstable();
    v
}

/// Runs the configurations under every weight vector and the nearest-first rule;
/// returns the selections and every front point within the thresholds.
fn selections(
    plan: &Plan,
    raw: &mut RawData,
    progress: &Progress,
    scenario: &Scenario,
    problem: &Problem,
    size: Size,
    seed: u64,
) -> (Vec<Selection>, Vec<Point>) {
    let coverage = scenario.task.coverage;
    let mut out = Vec::new();
    let mut known = Vec::new();
    for w in WEIGHTS {
        let mut s = scenario.clone();
        s.task.criteria_weights = CriteriaWeights {
            time: w[0],
            cost: w[1],
            robots: w[2],
        };
        for cfg in regret_configs() {
            let o = run(
                &s,
                &cfg,
                plan.population,
                plan.iterations,
                seed,
                &mut NoObserver,
            );
            let experiment = format!("regret-{coverage}-{}", weights_id(w));
            let id = run_id(&experiment, size.robots, seed, &cfg.id);
            raw.runs.push(record(id, "regret", size, seed, &cfg, &o));
            known.extend(
                points(&o)
                    .into_iter()
                    .filter(|p| problem.thresholds.violated(p).is_none()),
            );
            out.push(Selection {
                config: cfg.id.clone(),
                weights: w,
                point: o.selected.as_ref().map(CoalitionSummary::point),
                members: o.selected.map(|c| c.robots).unwrap_or_default(),
                split_covered: !o.subtasks.is_empty() && o.subtasks.iter().all(|t| t.covered),
            });
        }
    }
    progress.say(&format!(
        "regret ({coverage}): {} robots, seed {seed}: {} runs",
        size.robots,
        out.len()
    ));
    out.extend(nearest_selections(problem, scenario));
    (out, known)
}

/// The nearest-first rule's coalition, the same under every weight vector.
fn nearest_selections(problem: &Problem, scenario: &Scenario) -> Vec<Selection> {
    let nearest = fastest(problem, &mut Scratch::default()).filter(|f| {
        problem
            .thresholds
            .violated(&problem.objectives(&f.members))
            .is_none()
    });
    let (point, members) = match &nearest {
        Some(f) => (
            Some(problem.objectives(&f.members)),
            f.members
                .iter()
                .map(|&m| problem.id(m as usize).to_string())
                .collect(),
        ),
        None => (None, Vec::new()),
    };
    let split = split_subtasks(problem, &scenario.task, &members);
    let split_covered = point.is_some()
        && (scenario.task.coverage == Coverage::Subtasks
            || (!split.is_empty() && split.iter().all(|t| t.covered)));
    WEIGHTS
        .map(|w| Selection {
            config: NEAREST.into(),
            weights: w,
            point,
            members: members.clone(),
            split_covered,
        })
        .into()
}

/// The regret records (and staffing records) of one scenario.
fn scenario_regret(
    plan: &Plan,
    raw: &mut RawData,
    progress: &Progress,
    coverage: Coverage,
    size: Size,
    seed: u64,
    with_front: bool,
) {
    let scenario = generate_in(coverage, size.robots, seed, size.demand);
    let problem = problem_of(&scenario);
    let exact = if with_front {
        exact_summaries(&problem, &scenario, plan.regret.front_limit_seconds)
    } else {
        None
    };
    let extremes = exact_extremes(&problem, plan.regret.extreme_limit_seconds);
    let (sels, known) = selections(plan, raw, progress, &scenario, &problem, size, seed);
    let mut staffed = scenario.clone();
    staffed.task.coverage = Coverage::Subtasks;
    let teams = problem_of(&staffed);
    let mut scratch = Scratch::default();
    for s in sels {
        let (kind, optimal) = reference(&problem, exact.as_deref(), &extremes, &known, s.weights);
        raw.regret.push(RegretRecord {
            coverage: coverage.to_string(),
            robots: size.robots,
            demand: size.demand,
            seed,
            config: s.config.clone(),
            weights: weights_id(s.weights),
            reference: kind.into(),
            selected: s.point,
            optimal,
            ratio: ratios(s.point, &optimal),
        });
        if s.point.is_some() {
            let members = indices(&teams, &s.members);
            raw.staffing.push(StaffingRecord {
                coverage: coverage.to_string(),
                robots: size.robots,
                demand: size.demand,
                seed,
                config: s.config,
                weights: weights_id(s.weights),
                split_covered: s.split_covered,
                staffable: teams.assign(&members, &mut scratch).is_some(),
            });
        }
    }
}

/// The regret experiment in coverage `coverage`: every regret size and seed.
pub fn regret(plan: &Plan, raw: &mut RawData, progress: &Progress, coverage: Coverage) {
    let sizes = plan
        .regret
        .front_sizes
        .iter()
        .map(|&s| (s, true))
        .chain(plan.regret.extreme_sizes.iter().map(|&s| (s, false)));
    for (size, with_front) in sizes {
        for &seed in &plan.seeds {
            scenario_regret(plan, raw, progress, coverage, size, seed, with_front);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::solve::Profile;

    fn tiny_plan() -> Plan {
        let mut plan = Plan::quick(1, 3);
        plan.population = 20;
        plan.iterations = 10;
        plan.regret.front_sizes = vec![Size {
            robots: 120,
            demand: 2,
        }];
        plan.regret.extreme_sizes = vec![Size {
            robots: 300,
            demand: 3,
        }];
        plan
    }

    #[test]
    fn ratios_against_an_exact_reference_are_at_least_one() {
        let plan = tiny_plan();
        let mut raw = RawData::default();
        let progress = Progress::new(true);
        regret(&plan, &mut raw, &progress, Coverage::Task);
        // 2 scenarios, 4 weight vectors, 4 configurations and the nearest-first rule.
        assert_eq!(raw.regret.len(), 2 * 4 * 5);
        let mut exact = 0;
        for r in &raw.regret {
            let single = r.weights != "1-1-1";
            if r.reference == BEST_FOUND || !(single || r.reference == EXACT_EXTREMES) {
                continue;
            }
            for v in r.ratio.iter().flatten() {
                assert!(*v >= 1.0 - 1e-9, "{r:?}");
                exact += 1;
            }
        }
        assert!(exact > 0, "no ratio against an exact reference");
        // The nearest-first rule is the exact fastest coalition.
        let mut nearest = 0;
        for r in raw
            .regret
            .iter()
            .filter(|r| r.config == NEAREST && r.weights == "1-0-0" && r.reference != BEST_FOUND)
        {
            let v = r.ratio[0].expect("a time ratio against an exact reference");
            assert!((v - 1.0).abs() < 1e-9, "{r:?}");
            nearest += 1;
        }
        assert!(
            nearest > 0,
            "no nearest-first row against an exact reference"
        );
        // Only the objectives the weights put first have a ratio.
        for r in &raw.regret {
            let w = WEIGHTS
                .iter()
                .find(|w| weights_id(**w) == r.weights)
                .copied();
            let w = w.unwrap_or([0.0; 3]);
            for (k, wk) in w.iter().enumerate() {
                if *wk == 0.0 {
                    assert!(r.ratio[k].is_none() && r.optimal[k].is_none(), "{r:?}");
                }
            }
        }
        assert_eq!(
            regret_configs()[0],
            Config::new(Algorithm::Qmopso, Profile::Scaled)
        );
    }

    #[test]
    fn selections_in_coverage_subtasks_staff_every_sub_task() {
        let mut plan = tiny_plan();
        plan.regret.extreme_sizes.clear();
        let mut raw = RawData::default();
        regret(&plan, &mut raw, &Progress::new(true), Coverage::Subtasks);
        assert!(!raw.staffing.is_empty());
        for s in &raw.staffing {
            assert_eq!(s.coverage, "subtasks");
            assert!(s.staffable, "{s:?}");
        }
    }

    #[test]
    fn ratio_of_a_zero_reference() {
        let r = ratios(Some([2.0, 0.0, 3.0]), &[Some(1.0), Some(0.0), None]);
        assert_eq!(r, [Some(2.0), Some(1.0), None]);
        assert_eq!(ratios(None, &[Some(1.0); 3]), [None; 3]);
    }
}
