//! One subproblem of the sweep (or of an extreme search) as an integer program
//! for [`microlp`]: the cheapest set of candidates covering the needs (the task's,
//! or every sub-task team's in coverage `subtasks`, see [`Cover`]), with at most
//! a given number of members and an optional cost cap, and its linear relaxation
//! (a lower bound on that cost).
use super::branch::{self, Found};
use super::ExactError;
use crate::core::problem::{Problem, CAP_TOL};
use microlp::{ComparisonOp, OptimizationDirection, SolutionStatus, SolveOptions};
use std::time::Duration;

/// What a program's chosen members must cover: one need per team.
///
/// Coverage `task` has one team, the task's requirement less the level's last
/// member's row, and one variable `x_i` per candidate. Coverage `subtasks` has a
/// team per sub-task with its full requirement `R_kc`, and variables `x_ik`
/// (candidate `i` in team `k`, only where `i` adds to a column team `k` needs),
/// `sum_k x_ik <= 1`, cost and count on `y_i = sum_k x_ik`; a `forced` candidate
/// (the level's last member) is in exactly one team at no cost or count.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Cover {
    /// Per team: the extended columns with a positive need, and the needs.
    pub teams: Vec<(Vec<usize>, Vec<f64>)>,
    /// A candidate every solution holds in some team (not among the variables;
    /// its cost and count are outside the program).
    pub forced: Option<usize>,
}

impl Cover {
    /// One team needing `need` on `columns`, nobody forced (coverage `task`).
    pub(super) fn single(columns: Vec<usize>, need: Vec<f64>) -> Self {
        Cover {
            teams: vec![(columns, need)],
            forced: None,
        }
    }

    /// The sub-task teams of `problem` at their full requirements (over the
    /// columns with a positive task requirement), `forced` in one of them.
    pub(super) fn subtasks(problem: &Problem, forced: Option<usize>) -> Self {
        let teams = (0..problem.teams())
            .map(|t| {
                let req = problem.team_requirement(t);
                problem
                    .ext_positive()
                    .iter()
                    .filter(|&&c| req[c] > CAP_TOL)
                    .map(|&c| (c, req[c]))
                    .unzip()
            })
            .collect();
        Cover { teams, forced }
    }

    /// True when nothing needs covering.
    fn is_empty(&self) -> bool {
        self.teams.iter().all(|(c, _)| c.is_empty())
    }

    /// The teams candidate `i` can add to (every team when there is one).
    fn slots(&self, problem: &Problem, i: usize) -> Vec<u16> {
        if self.teams.len() == 1 {
            return vec![0];
        }
        let row = problem.ext_row(i);
        (0..self.teams.len())
            .filter(|&t| self.teams[t].0.iter().any(|&c| row[c] > 0.0))
            .map(|t| t as u16)
            .collect()
    }
}

/// A subproblem over the candidates `vars`.
pub(super) struct Program<'a> {
    pub problem: &'a Problem,
    /// Candidates that may join (indices into the problem).
    pub vars: &'a [usize],
    /// What the chosen members (and the forced one) must cover.
    pub cover: &'a Cover,
    /// At most this many of `vars` may be chosen.
    pub most: usize,
    /// The chosen candidates' total cost may not exceed this (a constraint only
    /// when it binds at all).
    pub cost_cap: Option<f64>,
    /// Minimize the number of chosen candidates instead of their cost.
    pub by_count: bool,
    /// Try [`branch::lightest`] first where it applies (one cover, nobody
    /// forced, by cost, at most [`branch::MOST`] members). The extremes do;
    /// the sweep's programs, which microlp settles in about a millisecond
    /// each, do not (the exact front took longer with it, `results/extremes.md`).
    pub branch_first: bool,
    /// At most this many branch-and-bound nodes (the dedicated search's and
    /// the general solver's each); past them the answer is the best found, not
    /// proven. `None`: no limit but the dedicated search's own.
    pub nodes: Option<u64>,
}

/// The answer of the integer program.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Answer {
    /// No subset meets the constraints.
    Infeasible,
    /// A solution.
    Found(Solution),
    /// The time limit passed before any solution was found.
    Stopped,
}

/// The chosen candidates and their teams (`teams[j]` of `chosen[j]`;
/// `forced_team` the forced candidate's); `proven` when the solver proved
/// them optimal (else the best found before a limit).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Solution {
    pub chosen: Vec<u32>,
    pub teams: Vec<u16>,
    pub forced_team: u16,
    pub proven: bool,
}

/// The optimal objective of a linear program (`None`: infeasible).
pub(super) fn relaxed_objective(lp: microlp::Problem) -> Result<Option<f64>, ExactError> {
    match lp.solve() {
        Ok(outcome) => match outcome.solution() {
            Some(s) => Ok(Some(s.objective())),
            None => Err(ExactError::Solver("relaxation interrupted".into())),
        },
        Err(microlp::Error::Infeasible) => Ok(None),
        Err(e) => Err(ExactError::Solver(e.to_string())),
    }
}

/// A constraint that the variables `mine` sum to (`Le`: at most, `Eq`:
/// exactly) one.
fn add_sum(lp: &mut microlp::Problem, mine: &[(u16, microlp::Variable)], op: ComparisonOp) {
    let terms: Vec<_> = mine.iter().map(|&(_, v)| (v, 1.0)).collect();
    lp.add_constraint(terms.as_slice(), op, 1.0);
}

/// The program's variables: per candidate of `vars` (then the forced one, last),
/// its `(team, variable)` pairs.
type Slots = Vec<Vec<(u16, microlp::Variable)>>;

impl<'a> Program<'a> {
    /// The cheapest set of `vars` covering `cover` with at most `most`
    /// members and cost at most `cost_cap`, for the general solver alone (no
    /// dedicated search first, no node limit): a sweep step.
    pub(super) fn cheapest(
        problem: &'a Problem,
        vars: &'a [usize],
        cover: &'a Cover,
        most: usize,
        cost_cap: Option<f64>,
    ) -> Self {
        Program {
            problem,
            vars,
            cover,
            most,
            cost_cap,
            by_count: false,
            branch_first: false,
            nodes: None,
        }
    }
}

impl Program<'_> {
    /// Builds the program; `integral` chooses binary or `[0, 1]` variables.
    fn build(&self, integral: bool) -> (microlp::Problem, Slots) {
        let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
        let p = self.problem;
        let mut slots: Slots = Vec::with_capacity(self.vars.len() + 1);
        for &i in self.vars {
            let c = if self.by_count { 1.0 } else { p.cost_of(i) };
            let mine = self.slot_vars(&mut lp, i, c, integral);
            if mine.len() > 1 {
                add_sum(&mut lp, &mine, ComparisonOp::Le);
            }
            slots.push(mine);
        }
        if let Some(f) = self.cover.forced {
            let mine = self.slot_vars(&mut lp, f, 0.0, integral);
            if !mine.is_empty() {
                add_sum(&mut lp, &mine, ComparisonOp::Eq);
            }
            slots.push(mine);
        }
        self.add_covers(&mut lp, &slots);
        self.add_caps(&mut lp, &slots[..self.vars.len()]);
        (lp, slots)
    }

    /// Candidate `i`'s variables, one per team it can add to, of objective
    /// coefficient `c`.
    fn slot_vars(
        &self,
        lp: &mut microlp::Problem,
        i: usize,
        c: f64,
        integral: bool,
    ) -> Vec<(u16, microlp::Variable)> {
        let mut add = || match integral {
            true => lp.add_binary_var(c),
            false => lp.add_var(c, (0.0, 1.0)),
        };
        let teams = self.cover.slots(self.problem, i);
        teams.into_iter().map(|t| (t, add())).collect()
    }

    /// The covering constraints: per team and needed column.
    fn add_covers(&self, lp: &mut microlp::Problem, slots: &Slots) {
        let p = self.problem;
        let everyone: Vec<usize> = self.vars.iter().copied().chain(self.cover.forced).collect();
        for (t, (columns, need)) in self.cover.teams.iter().enumerate() {
            for (&k, &need) in columns.iter().zip(need) {
                let terms: Vec<(microlp::Variable, f64)> = everyone
                    .iter()
                    .zip(slots)
                    .filter_map(|(&i, mine)| {
                        // Capping at the need keeps the integer program and
                        // tightens its relaxation.
                        let a = p.ext_row(i)[k].min(need);
                        let v = mine.iter().find(|s| s.0 as usize == t)?.1;
                        (a > 0.0).then_some((v, a))
                    })
                    .collect();
                // The solver's feasibility tolerance is tighter than CAP_TOL;
                // asking for need - CAP_TOL matches the problem's acceptance rule.
                lp.add_constraint(terms.as_slice(), ComparisonOp::Ge, need - CAP_TOL);
            }
        }
    }

    /// The count and cost caps on the `chosen` variables, where they bind.
    fn add_caps(&self, lp: &mut microlp::Problem, chosen: &[Vec<(u16, microlp::Variable)>]) {
        let p = self.problem;
        let per_var = |w: &dyn Fn(usize) -> f64| -> Vec<(microlp::Variable, f64)> {
            self.vars
                .iter()
                .zip(chosen)
                .flat_map(|(&i, mine)| mine.iter().map(move |&(_, v)| (v, w(i))))
                .collect()
        };
        if self.most < self.vars.len() {
            lp.add_constraint(
                per_var(&|_| 1.0).as_slice(),
                ComparisonOp::Le,
                self.most as f64,
            );
        }
        let total: f64 = self.vars.iter().map(|&i| p.cost_of(i)).sum();
        if let Some(cap) = self.cost_cap.filter(|&cap| cap < total) {
            let terms = per_var(&|i| p.cost_of(i));
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, cap);
        }
    }

    /// A lower bound on the program's optimal cost (its linear relaxation), or
    /// `None` when even the relaxation is infeasible.
    pub(super) fn relaxation(&self) -> Result<Option<f64>, ExactError> {
        relaxed_objective(self.build(false).0)
    }

    /// Solves the integer program, starting from `warm` (candidates of `vars`
    /// with their teams; a hint the solver ignores when it is not feasible)
    /// when given, within `limit`.
    pub(super) fn solve(
        &self,
        warm: Option<&[(u32, u16)]>,
        limit: Option<Duration>,
    ) -> Result<Answer, ExactError> {
        if self.cover.is_empty() {
            return Ok(Answer::Found(Solution {
                chosen: Vec::new(),
                teams: Vec::new(),
                forced_team: 0,
                proven: true,
            }));
        }
        if self.cover.forced.is_none() && (self.most == 0 || self.vars.is_empty()) {
            return Ok(Answer::Infeasible);
        }
        let mut warm = warm.map(<[(u32, u16)]>::to_vec);
        if let Some(answer) = self.dedicated(&mut warm) {
            return Ok(answer);
        }
        let (lp, slots) = self.build(true);
        let mut options = SolveOptions::default();
        options.time_limit = limit.map(|t| t.max(Duration::from_millis(1)));
        options.warm_start = warm.map(|w| self.hint(&w, &slots));
        options.node_limit = self.nodes;
        let outcome = match lp.solve_with(options) {
            Ok(o) => o,
            Err(microlp::Error::Infeasible) => return Ok(Answer::Infeasible),
            Err(e) => return Err(ExactError::Solver(e.to_string())),
        };
        Ok(match outcome.solution() {
            Some(solution) => self.read(solution, &slots),
            None => Answer::Stopped,
        })
    }

    /// The dedicated search's answer where it applies ([`Program::branch_first`])
    /// and settles the program; where it stops first, its best cover becomes
    /// the `warm` start.
    fn dedicated(&self, warm: &mut Option<Vec<(u32, u16)>>) -> Option<Answer> {
        let applies = self.branch_first
            && self.cover.teams.len() == 1
            && self.cover.forced.is_none()
            && !self.by_count
            && self.most.min(self.vars.len()) <= branch::MOST;
        if !applies {
            return None;
        }
        match self.branch_and_bound(warm.as_deref()) {
            Found::Optimal(chosen) => Some(self.found(chosen)),
            Found::Infeasible => Some(Answer::Infeasible),
            Found::Stopped(best) => {
                if let Some(best) = best {
                    *warm = Some(best.iter().map(|&j| (self.vars[j] as u32, 0)).collect());
                }
                None
            }
        }
    }

    /// The members and teams of the solver's `solution`.
    fn read(&self, solution: &microlp::Solution, slots: &Slots) -> Answer {
        let team_of = |mine: &[(u16, microlp::Variable)]| {
            mine.iter()
                .find(|&&(_, v)| solution.var_value_raw(v) > 0.5)
                .map(|&(t, _)| t)
        };
        let (mut chosen, mut teams) = (Vec::new(), Vec::new());
        for (&i, mine) in self.vars.iter().zip(slots) {
            if let Some(t) = team_of(mine) {
                chosen.push(i as u32);
                teams.push(t);
            }
        }
        let forced_team = match self.cover.forced {
            Some(_) => slots.last().and_then(|m| team_of(m)).unwrap_or(0),
            None => 0,
        };
        Answer::Found(Solution {
            chosen,
            teams,
            forced_team,
            proven: solution.status() == SolutionStatus::Optimal,
        })
    }

    /// [`branch::lightest`] on this program (one cover, nobody forced, by
    /// cost), from the members of `warm` when given.
    fn branch_and_bound(&self, warm: Option<&[(u32, u16)]>) -> Found {
        let p = self.problem;
        let (columns, need) = &self.cover.teams[0];
        let mut rows = Vec::with_capacity(self.vars.len() * columns.len());
        for &i in self.vars {
            let row = p.ext_row(i);
            rows.extend(columns.iter().zip(need).map(|(&k, &d)| row[k].min(d)));
        }
        let weights: Vec<f64> = self.vars.iter().map(|&i| p.cost_of(i)).collect();
        let start: Option<Vec<usize>> = warm.and_then(|w| {
            w.iter()
                .map(|&(m, _)| self.vars.iter().position(|&i| i == m as usize))
                .collect()
        });
        let cover = branch::Cover {
            rows: &rows,
            weights: &weights,
            need,
            most: self.most,
            cap: self.cost_cap,
        };
        let limit = self
            .nodes
            .map_or(branch::NODE_LIMIT, |n| n.min(branch::NODE_LIMIT));
        branch::lightest(&cover, start.as_deref(), limit)
    }

    /// The answer of a proven cover: positions into `vars`, all in team 0.
    fn found(&self, chosen: Vec<usize>) -> Answer {
        Answer::Found(Solution {
            teams: vec![0; chosen.len()],
            chosen: chosen.into_iter().map(|j| self.vars[j] as u32).collect(),
            forced_team: 0,
            proven: true,
        })
    }

    /// The solver's start values for the members `warm` in their teams (a
    /// member whose team has no variable adds nothing there and is left out;
    /// the forced candidate goes into its first team).
    fn hint(&self, warm: &[(u32, u16)], slots: &Slots) -> Vec<(microlp::Variable, f64)> {
        let mut values = Vec::new();
        for (&i, mine) in self.vars.iter().zip(slots) {
            let team = warm.iter().find(|w| w.0 as usize == i).map(|w| w.1);
            for &(t, v) in mine {
                let on = team.is_some_and(|w| w == t || self.cover.teams.len() == 1);
                values.push((v, f64::from(u8::from(on))));
            }
        }
        if self.cover.forced.is_some() {
            if let Some(mine) = slots.last() {
                for (j, &(_, v)) in mine.iter().enumerate() {
                    values.push((v, f64::from(u8::from(j == 0))));
                }
            }
        }
        values
    }
}
