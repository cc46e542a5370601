//! One subproblem of the sweep as a (mixed) integer program for [`microlp`]: the
//! cheapest set of candidates covering the needs left after the level's last
//! member, with at most a given number of members and an optional cost cap, and
//! its linear relaxation (a lower bound on that cost).
use super::ExactError;
use crate::core::problem::{Problem, CAP_TOL};
use microlp::{ComparisonOp, OptimizationDirection, SolutionStatus, SolveOptions};
use std::time::Duration;

/// A subproblem over the candidates `vars`.
pub(super) struct Program<'a> {
    pub problem: &'a Problem,
    /// Candidates that may join (indices into the problem).
    pub vars: &'a [usize],
    /// Extended columns that still need something, with their needs.
    pub columns: &'a [usize],
    pub need: &'a [f64],
    /// At most this many of `vars` may be chosen.
    pub most: usize,
    /// The chosen candidates' total cost may not exceed this (a constraint only
    /// when it binds at all).
    pub cost_cap: Option<f64>,
    /// Minimize the number of chosen candidates instead of their cost.
    pub by_count: bool,
}

/// The answer of the integer program.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Answer {
    /// No subset meets the constraints.
    Infeasible,
    /// The chosen candidates; `proven` when the solver proved them optimal (else
    /// the best found before the time limit, `bound` the solver's proven lower
    /// bound on the objective then).
    Found {
        chosen: Vec<u32>,
        proven: bool,
        bound: Option<f64>,
    },
    /// The time limit passed before any solution was found.
    Stopped,
}

impl Program<'_> {
    /// Builds the program; `integral` chooses binary or `[0, 1]` variables.
    fn build(&self, integral: bool) -> (microlp::Problem, Vec<microlp::Variable>) {
        let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
        let vars: Vec<microlp::Variable> = self
            .vars
            .iter()
            .map(|&i| {
                let c = if self.by_count {
                    1.0
                } else {
                    self.problem.cost_of(i)
                };
                if integral {
                    lp.add_binary_var(c)
                } else {
                    lp.add_var(c, (0.0, 1.0))
                }
            })
            .collect();
        for (&k, &need) in self.columns.iter().zip(self.need) {
            let terms: Vec<(microlp::Variable, f64)> = self
                .vars
                .iter()
                .zip(&vars)
                .filter_map(|(&i, &v)| {
                    // Capping at the need keeps the integer program and
                    // tightens its relaxation.
                    let a = self.problem.ext_row(i)[k].min(need);
                    (a > 0.0).then_some((v, a))
                })
                .collect();
            // The solver's feasibility tolerance is tighter than CAP_TOL; asking
            // for need - CAP_TOL matches the problem's acceptance rule.
            lp.add_constraint(terms.as_slice(), ComparisonOp::Ge, need - CAP_TOL);
        }
        if self.most < self.vars.len() {
            let terms: Vec<(microlp::Variable, f64)> = vars.iter().map(|&v| (v, 1.0)).collect();
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, self.most as f64);
        }
        let total: f64 = self.vars.iter().map(|&i| self.problem.cost_of(i)).sum();
        if let Some(cap) = self.cost_cap.filter(|&cap| cap < total) {
            let terms: Vec<(microlp::Variable, f64)> = self
                .vars
                .iter()
                .zip(&vars)
                .map(|(&i, &v)| (v, self.problem.cost_of(i)))
                .collect();
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, cap);
        }
        (lp, vars)
    }

    /// A lower bound on the program's optimal cost (its linear relaxation), or
    /// `None` when even the relaxation is infeasible.
    pub(super) fn relaxation(&self) -> Result<Option<f64>, ExactError> {
        let (lp, _) = self.build(false);
        match lp.solve() {
            Ok(outcome) => match outcome.solution() {
                Some(s) => Ok(Some(s.objective())),
                None => Err(ExactError::Solver("relaxation interrupted".into())),
            },
            Err(microlp::Error::Infeasible) => Ok(None),
            Err(e) => Err(ExactError::Solver(e.to_string())),
        }
    }

    /// Solves the integer program, starting from `warm` (candidates of `vars`)
    /// when given, within `limit`.
    pub(super) fn solve(
        &self,
        warm: Option<&[u32]>,
        limit: Option<Duration>,
    ) -> Result<Answer, ExactError> {
        if self.columns.is_empty() {
            return Ok(Answer::Found {
                chosen: Vec::new(),
                proven: true,
                bound: Some(0.0),
            });
        }
        if self.most == 0 || self.vars.is_empty() {
            return Ok(Answer::Infeasible);
        }
        let (lp, vars) = self.build(true);
        let mut options = SolveOptions::default();
        options.time_limit = limit.map(|t| t.max(Duration::from_millis(1)));
        options.warm_start = warm.map(|w| {
            self.vars
                .iter()
                .zip(&vars)
                .map(|(&i, &v)| (v, f64::from(u8::from(w.contains(&(i as u32))))))
                .collect()
        });
        let outcome = match lp.solve_with(options) {
            Ok(o) => o,
            Err(microlp::Error::Infeasible) => return Ok(Answer::Infeasible),
            Err(e) => return Err(ExactError::Solver(e.to_string())),
        };
        let Some(solution) = outcome.solution() else {
            return Ok(Answer::Stopped);
        };
        let chosen = self
            .vars
            .iter()
            .zip(&vars)
            .filter(|(_, &v)| solution.var_value_raw(v) > 0.5)
            .map(|(&i, _)| i as u32)
            .collect();
        Ok(Answer::Found {
            chosen,
            proven: solution.status() == SolutionStatus::Optimal,
            bound: solution.stats().best_bound,
        })
    }
}
