//! The exact Pareto front within the task's thresholds, by an epsilon-constraint
//! sweep over integer programs; and the exact single-objective extremes
//! ([`single_objective`]).
//!
//! # Method
//!
//! Candidates are ordered by arrival time (ties by index). Every coalition `S` has a
//! unique *last* member `h(S)` in that order (its *level*), and `time(S) = time(h)`.
//! For every level `h` with `time(h) <= max_time` and bound `K` the subproblem
//!
//! ```text
//! P(h, K): minimize  sum_i cost_i x_i + cost_h
//!          s.t.      sum_i min(e_ik, N_k) x_i >= N_k = R_k - e_hk   for every column k with N_k > 0
//!                    sum_i x_i      <= K - 1
//!                    sum_i cost_i x_i <= max_cost - cost_h          (when max_cost is finite)
//!                    x_i in {0, 1}, i ranging over the candidates before h
//! ```
//!
//! is solved exactly, where `e_ik` are the extended rows of [`Problem::ext_row`]
//! (capabilities, then the carriers' amounts of every `same` constraint) and `R_k`
//! [`Problem::ext_requirement`]: for problems without `different` constraints these
//! linear covering constraints are exactly feasibility (capping a coefficient at the
//! need changes no 0/1 solution and tightens the relaxation).
//!
//! The sweep keeps a *staircase*: `stair[k]`, the lowest cost of the points found so
//! far (at earlier or equal times) with at most `k` members. A point of level `h`
//! with `k` members and cost `c` is new exactly when `c < stair[k]`; otherwise a
//! known point weakly dominates it. For each level `h`, `K` starts at `max_robots`
//! and only decreases:
//!
//! 1. *Bounds.* The linear relaxation of `P(h, K)` gives a lower bound `L` on every
//!    cost at this level; no point with `k >= s` members can be new, where `s` is the
//!    fewest members with `stair[s] <= cost_h + L`. `K` drops to `s - 1`, and the
//!    relaxation is solved again until `K` settles; a level whose `K` falls below 2
//!    (no room for another member) is settled without any integer program.
//! 2. *Sweep.* `P(h, K)` is solved (warm-started from the cheapest known coalition
//!    with at most `K - 1` members, which covers the task and lies in the prefix);
//!    its solution `(c, k)` is offered to the front, and `K` drops to one less than
//!    `min(k, s(c))`, `s(c)` the fewest members with `stair <= c`, until the program
//!    is infeasible.
//!
//! This is complete: a Pareto-optimal `(t, c, k)` with last member `h` has
//! `c < stair[k]` before its level is reached (else it would be dominated), so no
//! bound step removes `k`; the sweep's `K` first drops to `k` or below from a
//! solution with `>= k` members or a cost `< c` (a solution with fewer than `k`
//! members and cost `<= c` would dominate it), and the solution of `P(h, K)` for that
//! `K` weakly dominates it, hence has the same objective vector.
//!
//! Work that cannot change the front is left out: candidates that add nothing to any
//! needed column (removing them lowers cost and count), candidates that at least
//! `K - 1` others dominate ([`prune`]), and levels whose whole prefix cannot cover the
//! task.
//!
//! # Solver, exactness and limits
//!
//! The subproblems are solved by [`microlp`] (pure Rust, branch and bound on a
//! simplex) with a zero MIP gap. Each solution is rounded to 0/1, re-evaluated by
//! [`Problem::evaluate`] (exact feasibility) and rejected as an error when that check
//! fails. Optimality is as exact as the solver's tolerances (relative 1e-9 on the
//! objective), far below the 0.01 resolution of generated costs; the unit tests
//! compare the result with [`super::enumerate::true_front`] on small problems.
//!
//! [`ExactLimits`] bounds the work: a wall time (checked between programs and handed
//! to the solver as the remaining time) and a number of programs (deterministic, for
//! tests). When a limit is reached the answer is the front found so far with
//! [`ExactFront::optimal`] false, never an error: every point in it is feasible and
//! within the thresholds, but points with later last members are missing and a point
//! found by an interrupted program may be dominated by one not found.
//!
//! `different` constraints are not linear in the membership bits; problems that
//! have them are refused ([`ExactError::DifferentConstraints`]).
//!
//! # Coverage `subtasks`
//!
//! With two or more sub-tasks ([`Problem::team_rules`]) feasibility assigns every
//! member to one sub-task's team, and each team covers its own requirement
//! `R_kc` ([`Problem::team_requirement`]). Each program then has variables
//! `x_ik` (candidate `i` in team `k`, created only where `i` adds to a column team
//! `k` needs; a member adding nothing there can leave it without harm),
//! `y_i = sum_k x_ik <= 1`, the covering constraints
//! `sum_i min(e_ic, R_kc) x_ik >= R_kc` per team and positive column, and cost and
//! count on the `y_i`. The level's last member `h` is not subtracted from the
//! needs (it serves one team, not all): it gets its own `x_hk` with
//! `sum_k x_hk = 1`, outside cost and count. The sweep, the staircase and the
//! bounds are the same in both modes. The pruning stays exact: rows capped at the
//! whole task's requirement `T_c >= R_kc` keep the order of rows capped at any
//! team's `R_kc`, so a dominator left out of a solution can take the pruned
//! member's place in its team. Every solution's teams, read from the `x_ik`, are
//! verified as a witness, the coalition re-evaluated, and both kept on the front
//! ([`Archive::offer_with_teams`]). The programs grow with the sub-task count
//! (three sub-tasks: about three times the variables and covering rows), so
//! each is first answered from per-team tables (module `decompose`: every team's
//! cheapest covers by count over the prefix, with and without `h`): their
//! min-plus combination is the level's bound in place of the relaxation, and
//! the program's optimum when the covers attaining it share no robot; only
//! the others go to the solver.

//! # References
//!
//! - Y. Haimes, L. Lasdon, D. Wismer, "On a bicriterion formulation of the problems
//!   of integrated system identification and system optimization", IEEE Trans.
//!   Systems, Man, and Cybernetics 1(3), 1971 (the epsilon-constraint method).
//! - G. Mavrotas, "Effective implementation of the epsilon-constraint method in
//!   multi-objective mathematical programming problems", Applied Mathematics and
//!   Computation 213(2), 2009 (skipping redundant steps with bounds, AUGMECON).
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (branch and bound).

mod branch;
#[cfg(test)]
pub(crate) mod cases;
mod decompose;
mod lagrange;
mod lazy;
mod program;
pub(crate) mod prune;
pub mod stairs;
mod sweep;
pub mod teamwise;
mod types;

pub mod single_objective;

use super::pareto::Point;
use super::problem::{Archive, Evaluation, Problem, Scratch};
use std::time::{Duration, Instant};

/// Why the exact front could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// The problem has a `different` constraint, which is not linear.
    #[error("the exact method handles only `same` locational constraints (this problem has a `different` one)")]
    DifferentConstraints,
    /// The solver failed or returned a solution that is not feasible.
    #[error("integer-programming solver: {0}")]
    Solver(String),
}

/// How much work the exact methods may do. The default is unlimited.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExactLimits {
    /// Wall time.
    pub time: Option<Duration>,
    /// Programs (integer programs and relaxations) solved; deterministic.
    pub programs: Option<u64>,
    /// An extreme search ([`single_objective`]) stops before its per-robot programs,
    /// not proven, when more candidates than this are left after its exact
    /// pruning: its coalition is then the best known (for the smallest, the
    /// type programs' coalition, whose count is proven when it meets
    /// [`single_objective::ExtremeResult::bound`]); `Some(0)` skips the fixing too.
    /// Deterministic. The exact front ignores it.
    pub candidates: Option<usize>,
}

impl ExactLimits {
    /// No limit.
    pub fn none() -> Self {
        Self::default()
    }

    /// A wall-time limit only.
    pub fn time(limit: Duration) -> Self {
        ExactLimits {
            time: Some(limit),
            ..ExactLimits::default()
        }
    }

    /// Whether one more program may start, `used` programs after `start`.
    pub(crate) fn allow(&self, start: Instant, used: u64) -> bool {
        self.programs.is_none_or(|m| used < m) && self.time.is_none_or(|t| start.elapsed() < t)
    }

    /// The wall time left after `start` (`None`: no time limit).
    pub(crate) fn remaining(&self, start: Instant) -> Option<Duration> {
        self.time.map(|t| t.saturating_sub(start.elapsed()))
    }

    /// What is left of the time and programs after `used` programs since
    /// `start` (no candidate limit); `None` when nothing is.
    pub(crate) fn left(&self, start: Instant, used: u64) -> Option<ExactLimits> {
        let left = ExactLimits {
            time: self.remaining(start),
            programs: self.programs.map(|m| m.saturating_sub(used)),
            candidates: None,
        };
        let spent = left.programs == Some(0) || left.time.is_some_and(|l| l.is_zero());
        (!spent).then_some(left)
    }
}

/// The result of [`exact_front`].
#[derive(Debug, Clone)]
pub struct ExactFront {
    /// The front: every non-dominated feasible objective vector within the
    /// thresholds once, with one coalition (sorted candidate indices) that attains
    /// it. Complete when `optimal`.
    pub archive: Archive,
    /// True when the sweep finished with every program proven optimal (false when
    /// a limit stopped it).
    pub optimal: bool,
    /// Integer programs solved.
    pub subproblems: u64,
    /// Linear relaxations solved.
    pub relaxations: u64,
    /// Levels (last members) whose prefix could cover the task.
    pub levels: usize,
    /// Levels settled by relaxation bounds alone.
    pub settled_by_bound: u64,
    /// Wall time, seconds.
    pub seconds: f64,
}

impl ExactFront {
    fn empty() -> Self {
        ExactFront {
            archive: Archive::new(),
            optimal: true,
            subproblems: 0,
            relaxations: 0,
            levels: 0,
            settled_by_bound: 0,
            seconds: 0.0,
        }
    }

    /// The front's objective vectors.
    pub fn points(&self) -> Vec<Point> {
        self.archive.points()
    }
}

/// The model the programs represent exactly: no `different` constraint (both
/// coverage modes).
fn check_model(problem: &Problem) -> Result<(), ExactError> {
    if problem.has_different() {
        return Err(ExactError::DifferentConstraints);
    }
    Ok(())
}

/// The cheapest coalition of `archive` with at most `most` members, all of
/// them `allowed`, with its teams (0 where it has none): a start for a
/// program over those candidates.
fn cheapest_start(
    archive: &Archive,
    most: usize,
    allowed: impl Fn(usize) -> bool,
) -> Option<Vec<(u32, u16)>> {
    archive
        .entries()
        .iter()
        .filter(|e| e.members.len() <= most)
        .filter(|e| e.members.iter().all(|&m| allowed(m as usize)))
        .min_by(|a, b| a.eval.point[1].total_cmp(&b.eval.point[1]))
        .map(|e| {
            let team = |j: usize| e.teams.get(j).copied().unwrap_or(0);
            e.members
                .iter()
                .enumerate()
                .map(|(j, &m)| (m, team(j)))
                .collect()
        })
}

/// Re-checks a program's solution: `pairs` (candidate, team) sorted by candidate,
/// the teams verified as a witness in coverage `subtasks`, the coalition
/// evaluated by [`Problem::evaluate`]. Returns the members, their teams (empty in
/// coverage `task`) and the evaluation; a solution that fails either check is a
/// solver error.
pub(crate) fn checked(
    problem: &Problem,
    mut pairs: Vec<(u32, u16)>,
    scratch: &mut Scratch,
) -> Result<(Vec<u32>, Vec<u16>, Evaluation), ExactError> {
    pairs.sort_unstable();
    let members: Vec<u32> = pairs.iter().map(|p| p.0).collect();
    let teams: Vec<u16> = match problem.team_rules() {
        Some(rules) => {
            let teams: Vec<u16> = pairs.iter().map(|p| p.1).collect();
            if !rules.verify(problem, &members, &teams, scratch.teams_mut()) {
                return Err(ExactError::Solver(format!(
                    "the teams of a solution of {} members do not staff every sub-task",
                    members.len()
                )));
            }
            teams
        }
        None => Vec::new(),
    };
    // Verified teams are a proof of feasibility in coverage `subtasks` (the
    // problem's own search may run out of its node budget on tight
    // coalitions); in coverage `task` the evaluation decides.
    let eval = match teams.is_empty() {
        true => problem.evaluate(&members, scratch),
        false => Evaluation {
            point: problem.objectives(&members),
            sat_t: 1.0,
            sat_c: 1.0,
            p_feas: 1.0,
            feasible: true,
        },
    };
    if !eval.feasible {
        return Err(ExactError::Solver(format!(
            "a solution of {} members is not feasible",
            members.len()
        )));
    }
    Ok((members, teams, eval))
}

/// Computes the exact feasible Pareto front of `problem` within its thresholds
/// (`max_robots`, `max_time`, `max_cost`; see the module docs), within `limits`.
///
/// Errors: [`ExactError::DifferentConstraints`], [`ExactError::Solver`].
pub fn exact_front(problem: &Problem, limits: &ExactLimits) -> Result<ExactFront, ExactError> {
    check_model(problem)?;
    sweep::run(problem, limits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::enumerate::true_front;
    use crate::core::generate::generate;
    use crate::core::model::{Coverage, Relation};
    use crate::core::pareto::same_point;
    use crate::core::problem::{filter_robots, FeasibilityWeights};
    use rand::SeedableRng;

    use cases::{assert_same_front, front_within_thresholds, generated_problem};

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
                let got = exact_front(&p, &ExactLimits::none()).unwrap();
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
            let p = cases::random_task_problem(&mut rng, case);
            let want = front_within_thresholds(&p);
            let got = exact_front(&p, &ExactLimits::none()).unwrap().points();
            assert_same_front(&got, &want, &format!("case {case}"));
            nonempty += usize::from(!want.is_empty());
        }
        assert!(nonempty >= 25, "only {nonempty} cases had a front");
    }

    /// The exact front's coalitions in coverage `subtasks` carry teams that
    /// staff every sub-task (sums recomputed from the rows).
    fn assert_staffed(p: &Problem, got: &ExactFront, what: &str) {
        for e in got.archive.entries() {
            assert!(e.eval.feasible, "{what}");
            assert!(same_point(&e.eval.point, &p.objectives(&e.members)));
            assert!(cases::teams_cover(p, &e.members, &e.teams), "{what}: {e:?}");
        }
    }

    #[test]
    fn matches_enumeration_in_subtasks_coverage_on_generated_scenarios() {
        let (mut nonempty, mut differs) = (0, 0);
        for seed in 1..=10 {
            for robots in [8, 11, 14] {
                let s = generate(robots, seed, 1);
                let c = filter_robots(&s.robots, s.task.min_battery);
                let mut task = s.task.clone();
                task.coverage = Coverage::Subtasks;
                let p = Problem::new(&s.robots, &c, &task, FeasibilityWeights::default());
                let want = true_front(&p).unwrap().archive.points();
                let got = exact_front(&p, &ExactLimits::none()).unwrap();
                let what = format!("seed {seed}, {robots} robots");
                assert!(got.optimal, "{what}");
                assert_same_front(&got.points(), &want, &what);
                assert_staffed(&p, &got, &what);
                task.coverage = Coverage::Task;
                let q = Problem::new(&s.robots, &c, &task, FeasibilityWeights::default());
                let task_front = exact_front(&q, &ExactLimits::none()).unwrap().points();
                nonempty += usize::from(!want.is_empty());
                differs += usize::from(
                    task_front.len() != want.len()
                        || want
                            .iter()
                            .any(|w| !task_front.iter().any(|t| same_point(w, t))),
                );
            }
        }
        assert!(nonempty >= 5, "only {nonempty} instances had a front");
        assert!(
            differs >= 5,
            "only {differs} instances told the modes apart"
        );
    }

    #[test]
    fn matches_enumeration_in_subtasks_coverage_on_random_problems() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        let mut nonempty = 0;
        for case in 0..60 {
            let p = cases::random_subtasks_problem(&mut rng, case, 13);
            let want = front_within_thresholds(&p);
            let got = exact_front(&p, &ExactLimits::none()).unwrap();
            assert_same_front(&got.points(), &want, &format!("case {case}"));
            assert_staffed(&p, &got, &format!("case {case}"));
            nonempty += usize::from(!want.is_empty());
        }
        assert!(nonempty >= 25, "only {nonempty} cases had a front");
    }

    #[test]
    fn refuses_different_constraints_in_subtasks_coverage() {
        let s = generate(10, 1, 1);
        let idx: Vec<usize> = (0..s.robots.len()).collect();
        let mut task = s.task.clone();
        task.coverage = Coverage::Subtasks;
        task.locational_constraints[0].relation = Relation::Different;
        let p = Problem::new(&s.robots, &idx, &task, FeasibilityWeights::default());
        assert_eq!(
            exact_front(&p, &ExactLimits::none()).unwrap_err(),
            ExactError::DifferentConstraints
        );
        assert_eq!(
            single_objective::min_cost(&p, &ExactLimits::none()).unwrap_err(),
            ExactError::DifferentConstraints
        );
    }

    #[test]
    fn refuses_different_constraints() {
        let mut s = generate(10, 1, 1);
        s.task.coverage = crate::core::model::Coverage::Task;
        let mut task = s.task.clone();
        task.locational_constraints[0].relation = Relation::Different;
        let idx: Vec<usize> = (0..s.robots.len()).collect();
        let p = Problem::new(&s.robots, &idx, &task, FeasibilityWeights::default());
        assert_eq!(
            exact_front(&p, &ExactLimits::none()).unwrap_err(),
            ExactError::DifferentConstraints
        );
    }

    #[test]
    fn a_program_budget_gives_a_partial_front_marked_not_optimal() {
        let p = generated_problem(200, 3, 2);
        let full = exact_front(&p, &ExactLimits::none()).unwrap();
        assert!(full.optimal);
        let programs = full.subproblems + full.relaxations;
        assert!(programs > 4, "{programs} programs");
        let limits = ExactLimits {
            programs: Some(programs / 2),
            ..ExactLimits::default()
        };
        let part = exact_front(&p, &limits).unwrap();
        assert!(!part.optimal);
        assert!(part.subproblems + part.relaxations <= programs / 2);
        // What it found is feasible and no point of it is dominated by the full front
        // unless the full front has a point with an equal or better vector.
        for e in part.archive.entries() {
            assert!(e.eval.feasible);
            assert!(full
                .points()
                .iter()
                .any(|q| crate::core::pareto::weakly_dominates(q, &e.eval.point)));
        }
        assert!(part.archive.len() < full.archive.len());
    }

    #[test]
    fn empty_problem_has_empty_front() {
        let p = generated_problem(0, 1, 1);
        let f = exact_front(&p, &ExactLimits::none()).unwrap();
        assert!(f.archive.is_empty());
        assert_eq!(f.subproblems, 0);
    }
}
