//! Exact single-objective extremes, for seeding the optimizers: the cheapest and
//! the smallest coalition within the thresholds, and the cheapest or smallest
//! within a prefix of the arrival order with a given member forced in.
//!
//! # API
//!
//! - [`min_cost`]: min cost s.t. feasible, `robots <= max_robots`,
//!   `time <= max_time`; ties: fewer robots, then lower time.
//! - [`min_count`]: min robot count s.t. feasible, `time <= max_time`,
//!   `cost <= max_cost` (and `<= max_robots`); ties: lower cost, then lower time.
//! - [`min_in_prefix`]: min cost or count over the coalitions made of `forced`
//!   and members of `prefix`, at most `most` in all, with the same ties (the rule
//!   for the fastest coalition when the trimmed shortest feasible prefix is too
//!   large: `prefix` the candidates before `forced` in arrival order).
//!
//! Each answers an [`ExtremeResult`]: the best coalition found, whether it is
//! proven optimal (`proven`; with `best: None` and `proven` true no coalition
//! meets the constraints), and the programs solved. [`ExactLimits`] bounds the
//! work (a wall time, or a number of programs); a limit is never an error.
//!
//! # Method
//!
//! Candidates that add nothing to a needed column are dropped, then those that
//! at least `most - 1` others dominate with arrival time included
//! ([`super::prune::survivors`]: capped row `>=`, cost `<=`, time `<=`; swapping a
//! pruned member for a dominator left out keeps feasibility and worsens no
//! objective, so the lexicographic optimum survives). Then up to three integer
//! programs ([`super::program`]): the primary objective; the secondary one with
//! the primary held at its optimum (cost within a relative 1e-9); and, for the
//! time tie, the same program over the candidates arriving strictly before the
//! latest member, repeated until infeasible.
//!
//! # References
//!
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (branch and bound).
//! - M. Ehrgott, "Multicriteria Optimization", 2nd ed., Springer 2005, ch. 5
//!   (lexicographic optimization).
use super::program::{Answer, Program};
use super::prune::survivors;
use super::{ExactError, ExactLimits};
use crate::core::problem::{Evaluation, Problem, Scratch, CAP_TOL};
use std::time::Instant;

/// The objective an extreme minimizes first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// Total cost (ties: fewer robots, then lower time).
    Cost,
    /// Robot count (ties: lower cost, then lower time).
    Count,
}

/// A coalition found by an extreme search.
#[derive(Debug, Clone, PartialEq)]
pub struct Extreme {
    /// Sorted candidate indices.
    pub members: Vec<u32>,
    /// Its evaluation (feasible).
    pub eval: Evaluation,
}

/// The answer of an extreme search.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtremeResult {
    /// The best coalition found (`None`: none found).
    pub best: Option<Extreme>,
    /// True when `best` is proven optimal, or when `best` is `None` and no
    /// coalition meets the constraints.
    pub proven: bool,
    /// A proven lower bound on the primary objective (the optimum when `proven`
    /// and `best` is some; 0 when nothing better is known).
    pub bound: f64,
    /// Programs (integer programs) solved.
    pub programs: u64,
    /// Candidates left after pruning.
    pub candidates: usize,
}

/// The cheapest feasible coalition with at most `max_robots` members arriving by
/// `max_time` (see the module docs).
pub fn min_cost(problem: &Problem, limits: &ExactLimits) -> Result<ExtremeResult, ExactError> {
    whole(problem, Objective::Cost, limits)
}

/// The smallest feasible coalition arriving by `max_time` and costing at most
/// `max_cost` (see the module docs).
pub fn min_count(problem: &Problem, limits: &ExactLimits) -> Result<ExtremeResult, ExactError> {
    whole(problem, Objective::Count, limits)
}

fn whole(
    problem: &Problem,
    objective: Objective,
    limits: &ExactLimits,
) -> Result<ExtremeResult, ExactError> {
    let pool: Vec<usize> = (0..problem.len())
        .filter(|&i| problem.time_of(i) <= problem.thresholds.max_time)
        .collect();
    let most = problem.thresholds.max_robots;
    search(problem, &pool, None, most, objective, limits)
}

/// The best coalition of `forced` and members of `prefix` (candidate indices)
/// with at most `most` members, cost within `max_cost` (see the module docs).
pub fn min_in_prefix(
    problem: &Problem,
    prefix: &[usize],
    forced: usize,
    most: usize,
    objective: Objective,
    limits: &ExactLimits,
) -> Result<ExtremeResult, ExactError> {
    let pool: Vec<usize> = prefix.iter().copied().filter(|&i| i != forced).collect();
    search(problem, &pool, Some(forced), most, objective, limits)
}

/// The lexicographic search of the module docs over `pool` (plus `forced`).
fn search(
    problem: &Problem,
    pool: &[usize],
    forced: Option<usize>,
    most: usize,
    objective: Objective,
    limits: &ExactLimits,
) -> Result<ExtremeResult, ExactError> {
    if problem.has_different() {
        return Err(ExactError::DifferentConstraints);
    }
    let start = Instant::now();
    let mut result = ExtremeResult {
        best: None,
        proven: true,
        bound: 0.0,
        programs: 0,
        candidates: 0,
    };
    let req = problem.ext_requirement();
    let (mut columns, mut need) = (Vec::new(), Vec::new());
    let base = forced.map(|f| problem.ext_row(f));
    for &k in problem.ext_positive() {
        let d = req[k] - base.map_or(0.0, |r| r[k]);
        if d > CAP_TOL {
            columns.push(k);
            need.push(d);
        }
    }
    let forced_cost = forced.map_or(0.0, |f| problem.cost_of(f));
    let others = most.saturating_sub(usize::from(forced.is_some()));
    if forced.is_none() && (most == 0 || columns.is_empty()) {
        // Nothing fits (or the task needs nothing, which a valid task never does).
        return Ok(result);
    }
    let mut vars = survivors(problem, pool, &columns, &need, others.max(1), true);
    result.candidates = vars.len();
    let cost_cap = Some(problem.thresholds.max_cost - forced_cost);
    let mut scratch = Scratch::default();
    let mut best: Option<Vec<u32>> = None;
    // Primary, then secondary objective, then earlier and earlier arrivals.
    let mut caps = (others, cost_cap);
    for step in 0.. {
        let budget_left = limits.programs.is_none_or(|m| result.programs < m)
            && limits.time.is_none_or(|t| start.elapsed() < t);
        if !budget_left {
            result.proven = false;
            break;
        }
        let by_count = match (step, objective) {
            (0, Objective::Count) | (1, Objective::Cost) => true,
            (0, Objective::Cost) | (1, Objective::Count) => false,
            _ => objective == Objective::Count,
        };
        let program = Program {
            problem,
            vars: &vars,
            columns: &columns,
            need: &need,
            most: caps.0,
            cost_cap: caps.1,
            by_count,
        };
        result.programs += 1;
        let remaining = limits.time.map(|t| t.saturating_sub(start.elapsed()));
        let answer = if columns.is_empty() {
            // The forced member alone covers the task (or nothing is needed).
            Answer::Found {
                chosen: Vec::new(),
                proven: true,
                bound: Some(0.0),
            }
        } else {
            program.solve(best.as_deref(), remaining)?
        };
        let (chosen, proven, bound) = match answer {
            Answer::Infeasible => break,
            Answer::Stopped => {
                result.proven = false;
                break;
            }
            Answer::Found {
                chosen,
                proven,
                bound,
            } => (chosen, proven, bound),
        };
        if step == 0 {
            result.bound = if proven {
                primary(problem, &chosen, forced_cost, forced.is_some(), objective)
            } else {
                bound.unwrap_or(0.0).max(0.0)
            };
        }
        let members = with_forced(&chosen, forced);
        let eval = problem.evaluate(&members, &mut scratch);
        if !eval.feasible || members.is_empty() {
            return Err(ExactError::Solver(format!(
                "an extreme of {} members is not feasible",
                members.len()
            )));
        }
        result.best = Some(Extreme {
            members: members.clone(),
            eval,
        });
        best = Some(chosen.clone());
        if !proven {
            result.proven = false;
            break;
        }
        if columns.is_empty() {
            break;
        }
        // Hold what is optimal so far: the count and the cost (within 1e-9).
        let cost = chosen
            .iter()
            .map(|&m| problem.cost_of(m as usize))
            .sum::<f64>();
        caps = (chosen.len(), Some(cost + 1e-9 * (1.0 + cost.abs())));
        if step >= 1 {
            // Time tie: only candidates arriving strictly before the latest one.
            let latest = chosen
                .iter()
                .map(|&m| problem.time_of(m as usize))
                .fold(0.0, f64::max);
            if forced.is_some_and(|f| problem.time_of(f) >= latest) {
                break; // the forced member sets the time
            }
            vars.retain(|&i| problem.time_of(i) < latest);
            best = None;
        }
    }
    Ok(result)
}

/// The primary objective of the chosen members plus the forced one.
fn primary(problem: &Problem, chosen: &[u32], forced_cost: f64, forced: bool, o: Objective) -> f64 {
    match o {
        Objective::Count => (chosen.len() + usize::from(forced)) as f64,
        Objective::Cost => {
            forced_cost
                + chosen
                    .iter()
                    .map(|&m| problem.cost_of(m as usize))
                    .sum::<f64>()
        }
    }
}

fn with_forced(chosen: &[u32], forced: Option<usize>) -> Vec<u32> {
    let mut members = chosen.to_vec();
    if let Some(f) = forced {
        members.push(f as u32);
    }
    members.sort_unstable();
    members.dedup();
    members
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::generate::generate;
    use crate::core::model::{
        CriteriaWeights, LocationalConstraint, Relation, Robot, SubTask, Task,
    };
    use crate::core::pareto::Point;
    use crate::core::problem::{filter_robots, FeasibilityWeights};
    use rand::{Rng, SeedableRng};

    fn random_problem(rng: &mut rand_pcg::Pcg64, case: usize) -> Problem {
        let n = rng.gen_range(1..=13);
        let robots: Vec<Robot> = (0..n)
            .map(|i| Robot {
                id: format!("r{i}"),
                sensing: (0..2).map(|_| f64::from(rng.gen_range(0..=3))).collect(),
                actuating: (0..2).map(|_| f64::from(rng.gen_range(0..=2))).collect(),
                battery: 1.0,
                speed: 1.0,
                // Few distinct costs and times, so that ties occur.
                cost: f64::from(rng.gen_range(1..=3)),
                position: [f64::from(rng.gen_range(1..4)) * 10.0, 0.0, 0.0],
            })
            .collect();
        let mut task = Task {
            id: "t".into(),
            target: [0.0; 3],
            subtasks: vec![SubTask {
                name: "a".into(),
                sensing: vec![
                    f64::from(rng.gen_range(0..=4)),
                    f64::from(rng.gen_range(1..=4)),
                ],
                actuating: vec![f64::from(rng.gen_range(0..=3)), 0.0],
            }],
            locational_constraints: (0..rng.gen_range(0..=1))
                .map(|_| LocationalConstraint {
                    sensor: 0,
                    actuator: 0,
                    relation: Relation::Same,
                })
                .collect(),
            max_robots: 50,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
        };
        if case % 2 == 1 {
            task.max_robots = rng.gen_range(1..=4);
            task.max_time = f64::from(rng.gen_range(10..=30));
            task.max_cost = f64::from(rng.gen_range(2..=9));
        }
        let idx: Vec<usize> = (0..n).collect();
        Problem::new(&robots, &idx, &task, FeasibilityWeights::default())
    }

    /// Lexicographic best of the feasible subsets of `pool` (bit masks) plus
    /// `forced`, with at most `most` members and the problem's cost threshold
    /// (and, without `forced`, its time threshold).
    fn brute(
        p: &Problem,
        pool: &[usize],
        forced: Option<usize>,
        most: usize,
        o: Objective,
    ) -> Option<Point> {
        let mut sc = Scratch::default();
        let mut best: Option<Point> = None;
        for mask in 0u32..(1 << pool.len()) {
            let mut m: Vec<u32> = (0..pool.len())
                .filter(|&b| mask & (1 << b) != 0)
                .map(|b| pool[b] as u32)
                .collect();
            m.extend(forced.map(|f| f as u32));
            m.sort_unstable();
            if m.is_empty() || m.len() > most {
                continue;
            }
            let e = p.evaluate(&m, &mut sc);
            let th = &p.thresholds;
            if !e.feasible
                || e.point[1] > th.max_cost
                || (forced.is_none() && e.point[0] > th.max_time)
            {
                continue;
            }
            let key = |q: &Point| match o {
                Objective::Cost => [q[1], q[2], q[0]],
                Objective::Count => [q[2], q[1], q[0]],
            };
            let better = best.is_none_or(|b| {
                let (x, y) = (key(&e.point), key(&b));
                x.partial_cmp(&y) == Some(std::cmp::Ordering::Less)
            });
            if better {
                best = Some(e.point);
            }
        }
        best
    }

    fn same(a: Option<Point>, b: Option<Point>) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-9),
            _ => false,
        }
    }

    #[test]
    fn whole_extremes_match_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let mut found = 0;
        for case in 0..80 {
            let p = random_problem(&mut rng, case);
            let all: Vec<usize> = (0..p.len()).collect();
            let most = p.thresholds.max_robots;
            for (o, r) in [
                (Objective::Cost, min_cost(&p, &ExactLimits::none()).unwrap()),
                (
                    Objective::Count,
                    min_count(&p, &ExactLimits::none()).unwrap(),
                ),
            ] {
                assert!(r.proven, "case {case}");
                let got = r.best.as_ref().map(|b| b.eval.point);
                let want = brute(&p, &all, None, most, o);
                assert!(same(got, want), "case {case} {o:?}: {got:?} vs {want:?}");
                if let Some(b) = &r.best {
                    assert!(b.eval.feasible);
                    let primary = if o == Objective::Cost {
                        b.eval.point[1]
                    } else {
                        b.eval.point[2]
                    };
                    assert!(
                        (r.bound - primary).abs() <= 1e-9,
                        "bound {} vs {primary}",
                        r.bound
                    );
                    found += 1;
                }
            }
        }
        assert!(found >= 60, "only {found} extremes existed");
    }

    #[test]
    fn prefix_extremes_match_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut found = 0;
        for case in 0..80 {
            let p = random_problem(&mut rng, case);
            if p.is_empty() {
                continue;
            }
            let order = p.by_arrival();
            let pos = rng.gen_range(0..order.len());
            let most = rng.gen_range(1..=5);
            let o = if case % 3 == 0 {
                Objective::Count
            } else {
                Objective::Cost
            };
            let r = min_in_prefix(&p, &order[..pos], order[pos], most, o, &ExactLimits::none())
                .unwrap();
            assert!(r.proven);
            let got = r.best.as_ref().map(|b| b.eval.point);
            let want = brute(&p, &order[..pos], Some(order[pos]), most, o);
            assert!(same(got, want), "case {case} {o:?}: {got:?} vs {want:?}");
            if let Some(b) = &r.best {
                assert!(b.members.contains(&(order[pos] as u32)));
                found += 1;
            }
        }
        assert!(found >= 30, "only {found} prefix extremes existed");
    }

    #[test]
    fn a_program_budget_gives_the_best_found_marked_not_proven() {
        let s = generate(300, 2, 3);
        let c = filter_robots(&s.robots, s.task.min_battery);
        let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
        let full = min_cost(&p, &ExactLimits::none()).unwrap();
        assert!(full.proven && full.best.is_some());
        assert!(full.programs >= 2, "primary and secondary programs");
        let one = ExactLimits {
            time: None,
            programs: Some(1),
        };
        let part = min_cost(&p, &one).unwrap();
        assert_eq!(part.programs, 1);
        assert!(!part.proven, "the tie-breaking programs were not run");
        let (a, b) = (part.best.unwrap().eval.point, full.best.unwrap().eval.point);
        assert!(
            (a[1] - b[1]).abs() <= 1e-9,
            "the primary optimum is known after one program"
        );
        let none = ExactLimits {
            time: None,
            programs: Some(0),
        };
        let r = min_count(&p, &none).unwrap();
        assert!(r.best.is_none() && !r.proven && r.programs == 0);
    }
}
