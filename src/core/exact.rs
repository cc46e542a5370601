//! An exact Pareto front for problems too large to enumerate (hundreds of
//! candidates), by an epsilon-constraint sweep with an integer-programming solver.
//!
//! # Method
//!
//! Candidates are ordered by arrival time (ties by index). Every coalition `S` has a
//! unique *last* member `h(S)` in that order, and `time(S) = time(h)`. For every
//! candidate `h` and bound `K` the subproblem
//!
//! ```text
//! P(h, K): minimize  sum_i cost_i x_i + cost_h
//!          s.t.      sum_i e_ik x_i >= R_k - e_hk   for every positive extended column k
//!                    sum_i x_i      <= K - 1
//!                    x_i in {0, 1}, i ranging over the candidates before h
//! ```
//!
//! is solved exactly, where `e_ik` are the extended rows of [`Problem::ext_row`]
//! (capabilities, then the carriers' amounts of every `same` constraint) and `R_k`
//! [`Problem::ext_requirement`]: for problems without `different` constraints these
//! linear covering constraints are exactly feasibility. For each `h` the sweep starts
//! with `K` unbounded and then sets `K` to one less than the member count of the
//! last solution, until the subproblem is infeasible. The non-dominated set of all
//! solutions found is the complete front: a Pareto-optimal `(t, c, k)` with last
//! member `h` is reached when the sweep's `K` first drops to `k` or below (the
//! solution before it had `>= k` members; a solution with fewer than `k` members and
//! cost `<= c` would dominate it), and the solution of `P(h, K)` for that `K`
//! weakly dominates it, hence has the same objective vector.
//!
//! Candidates that add nothing to any column the subproblem still needs are left
//! out (removing them from a solution keeps it feasible and lowers cost and count),
//! and a level `h` whose whole prefix cannot cover the task is skipped.
//!
//! # Solver and exactness
//!
//! The subproblems are solved by [`microlp`] (pure Rust, branch and bound on an
//! exact-arithmetic-free simplex) with a zero MIP gap; only a solution whose status is
//! *proven optimal* is accepted. Each solution is rounded to 0/1, re-evaluated by
//! [`Problem::evaluate`] (exact feasibility) and rejected as an error when that check
//! fails. Optimality is as exact as the solver's tolerances (relative 1e-9 on the
//! objective), far below the 0.01 resolution of generated costs; the unit tests
//! compare the result with [`super::enumerate::true_front`] on small problems.
//!
//! `different` constraints are not linear in the membership bits; problems that
//! have them are refused ([`ExactError::DifferentConstraints`]).
use super::pareto::Point;
use super::problem::{Archive, Problem, Scratch, CAP_TOL};
use microlp::{ComparisonOp, OptimizationDirection, SolutionStatus};
use std::time::{Duration, Instant};

/// Why the exact front could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// The problem has a `different` constraint, which is not linear.
    #[error("the exact method handles only `same` locational constraints (this problem has a `different` one)")]
    DifferentConstraints,
    /// The time limit passed before the sweep finished.
    #[error("time limit of {limit:.0} s reached after {subproblems} subproblems")]
    TimeLimit {
        /// The limit, seconds.
        limit: f64,
        /// Subproblems solved until then.
        subproblems: u64,
    },
    /// The solver failed or returned a solution that is not proven optimal or not
    /// feasible.
    #[error("integer-programming solver: {0}")]
    Solver(String),
}

/// The result of [`exact_front`].
#[derive(Debug, Clone)]
pub struct ExactFront {
    /// The exact front: every non-dominated feasible objective vector once, with one
    /// coalition (sorted candidate indices) that attains it.
    pub archive: Archive,
    /// Integer programs solved.
    pub subproblems: u64,
    /// Levels (last members) whose prefix could cover the task.
    pub levels: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

impl ExactFront {
    /// The front's objective vectors.
    pub fn points(&self) -> Vec<Point> {
        self.archive.points()
    }
}

/// Computes the exact feasible Pareto front of `problem` (see the module docs).
/// `limit` bounds the wall time (checked between subproblems, and passed to the
/// solver as the remaining time).
///
/// Errors: [`ExactError::DifferentConstraints`], [`ExactError::TimeLimit`],
/// [`ExactError::Solver`].
pub fn exact_front(problem: &Problem, limit: Option<Duration>) -> Result<ExactFront, ExactError> {
    let start = Instant::now();
    if problem.has_different() {
        return Err(ExactError::DifferentConstraints);
    }
    let n = problem.len();
    let order = problem.by_arrival();
    let columns: Vec<usize> = problem.ext_positive().to_vec();
    let req: Vec<f64> = columns
        .iter()
        .map(|&k| problem.ext_requirement()[k])
        .collect();

    let mut archive = Archive::new();
    let mut scratch = Scratch::default();
    let mut subproblems = 0u64;
    let mut levels = 0usize;
    // Running column sums of the prefix order[..pos].
    let mut prefix_sum = vec![0.0; columns.len()];
    for pos in 0..n {
        let h = order[pos];
        let row_h = problem.ext_row(h);
        let need: Vec<f64> = columns
            .iter()
            .zip(&req)
            .map(|(&k, &r)| r - row_h[k])
            .collect();
        let coverable = need
            .iter()
            .zip(&prefix_sum)
            .all(|(&d, &s)| d <= CAP_TOL || s >= d - CAP_TOL);
        if coverable {
            levels += 1;
            let mut bound: Option<usize> = None;
            loop {
                if let Some(l) = limit {
                    if start.elapsed() >= l {
                        return Err(ExactError::TimeLimit {
                            limit: l.as_secs_f64(),
                            subproblems,
                        });
                    }
                }
                let remaining = limit.map(|l| l.saturating_sub(start.elapsed()));
                subproblems += 1;
                let Some(mut members) =
                    solve_level(problem, &order[..pos], &columns, &need, bound, remaining)?
                else {
                    break;
                };
                members.push(h as u32);
                members.sort_unstable();
                let eval = problem.evaluate(&members, &mut scratch);
                if !eval.feasible {
                    return Err(ExactError::Solver(format!(
                        "solution of {} members for level {pos} is not feasible",
                        members.len()
                    )));
                }
                archive.offer(&members, &eval);
                let count = members.len();
                if count <= 1 {
                    break;
                }
                bound = Some(count - 1);
            }
        }
        for (s, &k) in prefix_sum.iter_mut().zip(&columns) {
            *s += row_h[k];
        }
    }
    Ok(ExactFront {
        archive,
        subproblems,
        levels,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Solves one subproblem: the cheapest subset of `prefix` covering `need` on
/// `columns` with at most `bound - 1` members (unbounded when `None`). Returns the
/// chosen candidates, or `None` when no subset is feasible.
fn solve_level(
    problem: &Problem,
    prefix: &[usize],
    columns: &[usize],
    need: &[f64],
    bound: Option<usize>,
    remaining: Option<Duration>,
) -> Result<Option<Vec<u32>>, ExactError> {
    let active: Vec<usize> = (0..columns.len()).filter(|&c| need[c] > CAP_TOL).collect();
    if active.is_empty() {
        // The last member alone covers the task.
        return Ok(Some(Vec::new()));
    }
    let others = bound.map(|k| k.saturating_sub(1));
    if others == Some(0) {
        return Ok(None);
    }
    // Only candidates that add to a needed column can be in an optimal solution.
    let useful: Vec<usize> = prefix
        .iter()
        .copied()
        .filter(|&i| {
            let row = problem.ext_row(i);
            active.iter().any(|&c| row[columns[c]] > 0.0)
        })
        .collect();
    let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
    if let Some(t) = remaining {
        lp.set_time_limit(t.max(Duration::from_millis(1)));
    }
    let vars: Vec<microlp::Variable> = useful
        .iter()
        .map(|&i| lp.add_binary_var(problem.cost_of(i)))
        .collect();
    for &c in &active {
        let k = columns[c];
        let terms: Vec<(microlp::Variable, f64)> = useful
            .iter()
            .zip(&vars)
            .filter_map(|(&i, &v)| {
                let a = problem.ext_row(i)[k];
                (a > 0.0).then_some((v, a))
            })
            .collect();
        // The solver's own feasibility tolerance is tighter than CAP_TOL; asking for
        // need - CAP_TOL matches the problem's acceptance rule.
        lp.add_constraint(terms.as_slice(), ComparisonOp::Ge, need[c] - CAP_TOL);
    }
    if let Some(m) = others {
        if m < useful.len() {
            let terms: Vec<(microlp::Variable, f64)> = vars.iter().map(|&v| (v, 1.0)).collect();
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, m as f64);
        }
    }
    let outcome = match lp.solve() {
        Ok(o) => o,
        Err(microlp::Error::Infeasible) => return Ok(None),
        Err(e) => return Err(ExactError::Solver(e.to_string())),
    };
    let Some(solution) = outcome.solution() else {
        return Err(ExactError::Solver(format!(
            "interrupted ({:?}) before a solution was found",
            outcome.termination_reason()
        )));
    };
    if solution.status() != SolutionStatus::Optimal {
        return Err(ExactError::Solver(format!(
            "solution not proven optimal ({:?})",
            solution.termination_reason()
        )));
    }
    let chosen = useful
        .iter()
        .zip(&vars)
        .filter(|(_, &v)| solution.var_value_raw(v) > 0.5)
        .map(|(&i, _)| i as u32)
        .collect();
    Ok(Some(chosen))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::enumerate::true_front;
    use crate::core::generate::generate;
    use crate::core::model::{
        CriteriaWeights, LocationalConstraint, Relation, Robot, SubTask, Task,
    };
    use crate::core::pareto::same_point;
    use crate::core::problem::{filter_robots, FeasibilityWeights};
    use rand::{Rng, SeedableRng};

    fn assert_same_front(a: &[Point], b: &[Point], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
        for p in a {
            assert!(b.iter().any(|q| same_point(p, q)), "{what}: {p:?} missing");
        }
    }

    fn generated_problem(robots: usize, seed: u64, demand: u32) -> Problem {
        let mut s = generate(robots, seed, demand);
        s.task.coverage = crate::core::model::Coverage::Task;
        let c = filter_robots(&s.robots, s.task.min_battery);
        Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default())
    }

    #[test]
    fn matches_enumeration_on_generated_scenarios() {
        let mut nonempty = 0;
        for seed in 1..=12 {
            for (robots, demand) in [(10, 1), (20, 1), (30, 2)] {
                let p = generated_problem(robots, seed, demand);
                if p.len() > 20 {
                    continue;
                }
                let want = true_front(&p).unwrap().archive.points();
                let got = exact_front(&p, None).unwrap();
                assert_same_front(
                    &got.points(),
                    &want,
                    &format!("seed {seed}, {robots} robots"),
                );
                for e in got.archive.entries() {
                    assert!(e.eval.feasible);
                    assert!(same_point(&e.eval.point, &p.objectives(&e.members)));
                }
                nonempty += usize::from(!want.is_empty());
            }
        }
        assert!(nonempty >= 10, "only {nonempty} instances had a front");
    }

    /// Random problems with `same` constraints, non-integral capabilities and equal
    /// times and costs (so that ties occur).
    #[test]
    fn matches_enumeration_on_random_problems() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(99);
        let mut nonempty = 0;
        for case in 0..60 {
            let n = rng.gen_range(1..=16);
            let integral = case % 3 != 0;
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
                    sensing: (0..2).map(|_| cap(&mut rng)).collect(),
                    actuating: (0..2).map(|_| cap(&mut rng)).collect(),
                    battery: 1.0,
                    speed: 1.0,
                    cost: f64::from(rng.gen_range(1..=4)) * 0.5,
                    position: [f64::from(rng.gen_range(1..5)) * 10.0, 0.0, 0.0],
                })
                .collect();
            let task = Task {
                id: "t".into(),
                target: [0.0; 3],
                subtasks: vec![SubTask {
                    name: "a".into(),
                    sensing: vec![
                        f64::from(rng.gen_range(0..=4)),
                        f64::from(rng.gen_range(1..=4)),
                    ],
                    actuating: vec![f64::from(rng.gen_range(0..=4)), 0.0],
                }],
                locational_constraints: (0..rng.gen_range(0..=2))
                    .map(|k| LocationalConstraint {
                        sensor: k,
                        actuator: k,
                        relation: Relation::Same,
                    })
                    .collect(),
                max_robots: 50,
                max_time: 1e9,
                max_cost: 1e9,
                min_battery: 0.0,
                criteria_weights: CriteriaWeights::default(),
                coverage: crate::core::model::Coverage::Task,
            };
            let idx: Vec<usize> = (0..n).collect();
            let p = Problem::new(&robots, &idx, &task, FeasibilityWeights::default());
            let want = true_front(&p).unwrap().archive.points();
            let got = exact_front(&p, None).unwrap().points();
            assert_same_front(&got, &want, &format!("case {case}"));
            nonempty += usize::from(!want.is_empty());
        }
        assert!(nonempty >= 30, "only {nonempty} cases had a front");
    }

    #[test]
    fn refuses_different_constraints() {
        let s = generate(10, 1, 1);
        let mut task = s.task.clone();
        task.locational_constraints[0].relation = Relation::Different;
        let idx: Vec<usize> = (0..s.robots.len()).collect();
        let p = Problem::new(&s.robots, &idx, &task, FeasibilityWeights::default());
        assert_eq!(
            exact_front(&p, None).unwrap_err(),
            ExactError::DifferentConstraints
        );
    }

    #[test]
    fn time_limit_is_reported() {
        let p = generated_problem(400, 3, 3);
        match exact_front(&p, Some(Duration::from_millis(1))) {
            Err(ExactError::TimeLimit { .. }) => {}
            other => panic!("expected a time limit, got {other:?}"),
        }
    }

    #[test]
    fn empty_problem_has_empty_front() {
        let p = generated_problem(0, 1, 1);
        let f = exact_front(&p, None).unwrap();
        assert!(f.archive.is_empty());
        assert_eq!(f.subproblems, 0);
    }
}
