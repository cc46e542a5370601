//! The exact joint plan: a 0-1 program over robot x task x sub-task team,
//! solved stage by stage in the spec's lexicographic order (tasks staffed per
//! priority level from the highest down, then the summed arrival time, then the
//! summed cost).
//!
//! # Formulation
//!
//! For every task `t` its candidates are the robots that pass `min_battery`,
//! arrive within `min(max_time, deadline)` and cost at most `max_cost`, ranked by
//! arrival `tau_1 <= tau_2 <= ...`. Variables: `y_t` (staffed), `x_itk` (robot
//! of rank `i` in team `k` of task `t`, created only where its extended row, see
//! [`crate::core::problem::Problem::ext_row`], adds to a column team `k` needs),
//! and the chain `u_ti in [0, 1]`:
//!
//! ```text
//! sum_i min(e_ic, R_kc) x_itk >= R_kc y_t      every team k, column c with R_kc > 0
//! sum_k x_itk <= y_t,  sum_k x_itk <= u_ti,  u_t(i+1) <= u_ti
//! sum_{t,k} x_itk <= 1                          every robot
//! arrival_t = sum_i (tau_i - tau_(i-1)) u_ti    (tau_0 = 0)
//! ```
//!
//! plus `max_robots` and `max_cost` per task where they can bind. The covering
//! rows are exactly feasibility for `same` constraints in both coverage modes
//! (the single-task exact sweep's rows, `core::exact`); at the optimum of any
//! stage that charges arrival, `u_ti` is 1 exactly up to the last member's rank,
//! so the chain's sum is that member's arrival. `different` constraints are not
//! linear in the bits; waves that have them are refused
//! ([`JointError::Different`]).
//!
//! # Stages
//!
//! 1. For every priority level, highest first: maximize the tasks staffed at
//!    that level with the levels above held at their optimum. A level is
//!    settled without a program when the known plan staffs every task of it
//!    that passes a necessary test alone (its candidates' summed rows cover
//!    its requirement).
//! 2. With every level held: minimize the summed arrival. Here a task's
//!    candidates are cut at `UB - (sum of the N - 1 smallest lower bounds of
//!    the other tasks)`, `UB` the known plan's summed arrival, `N` the tasks
//!    staffed and a task's lower bound the arrival of its shortest feasible
//!    prefix of candidates by arrival (its fastest coalition alone; a prefix
//!    the teams' search cannot decide counts as feasible): a plan using a
//!    later robot is slower than `UB`. When every task is staffed, tasks whose
//!    cut candidates share no robot form independent groups, each solved alone
//!    with its own tighter cut (module `split`).
//! 3. With the sum held (within 1e-9 relative): minimize the summed cost.
//!
//! Every program is warm-started with the best plan known (the caller's, or an
//! earlier stage's). The solver is [`microlp`] (branch and bound on a dual
//! simplex, zero MIP gap).
//!
//! # What is proven
//!
//! When every stage finishes, [`JointOutcome::optimal`] is true: no plan is
//! better in the spec's order (up to the solver's tolerances, relative 1e-9,
//! far below the generator's 0.1 m and 0.01 resolution). A stage stopped by
//! [`JointLimits`] (branch-and-bound nodes per program, deterministic; a wall
//! time as the safety cap) ends the run: the answer is the best plan found,
//! `optimal` false, and [`JointBound`] the proven bounds so far. Every
//! coalition is re-evaluated by [`Problem::evaluate`]; the caller re-checks
//! the plan with [`super::check::check_plan`].
//!
//! # References
//!
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete
//!   programming problems", Econometrica 28(3), 1960 (branch and bound).
//! - M. Ehrgott, "Multicriteria Optimization", Springer 2005, ch. 5
//!   (lexicographic optimization by a sequence of single-objective programs).
//! - L. A. Wolsey, "Integer Programming", Wiley 1998, sec. 1.5 (the
//!   incremental formulation of a maximum over ordered values).
mod program;
mod split;
#[cfg(test)]
mod tests;

use super::{with_deadline, MultiScenario, PlanScore, TaskPlan};
use crate::core::problem::{filter_robots, Problem, Scratch};
use crate::core::solve::{summary, CoalitionSummary};
use program::{Fixed, Objective, Program, Selection, Solved};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// Relative tolerance of the summed arrival held in stage 3.
const HOLD: f64 = 1e-9;

/// Why the joint program cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointError {
    /// A task has a `different` constraint (not linear in the bits).
    #[error(
        "task {0} has a `different` locational constraint; the joint program covers `same` only"
    )]
    Different(String),
    /// The solver failed.
    #[error("the integer-programming solver failed: {0}")]
    Solver(String),
    /// A solution failed re-evaluation (numerical trouble).
    #[error("task {0}: the program's coalition is not feasible on re-evaluation")]
    Refuted(String),
}

/// The work limits of [`joint`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Branch-and-bound nodes per program (deterministic).
    pub nodes: u64,
    /// Wall time of the whole run (a safety cap; results depend on it only
    /// when it is reached).
    pub time: Duration,
}

/// Proven bounds: `levels[j]` the most tasks any plan staffs at that level given
/// the levels before it at their optimum (highest level first, up to the first
/// level not settled); `sum_time` the least summed arrival of any plan with the
/// proven staffing (when every level is settled).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointBound {
    /// `(level, most staffed)`, highest level first.
    pub levels: Vec<(u32, usize)>,
    /// Lower bound on the summed arrival.
    pub sum_time: Option<f64>,
}

/// What [`joint`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct JointOutcome {
    /// Every task's coalition (in the scenario's order).
    pub selected: Vec<Option<CoalitionSummary>>,
    /// True when every stage finished: no plan is better.
    pub optimal: bool,
    /// The proven bounds.
    pub bound: JointBound,
    /// Integer programs solved.
    pub programs: usize,
}

/// One task's data.
pub(super) struct TaskData {
    problem: Problem,
    priority: u32,
    /// Candidate indices by arrival within the limits.
    ranks: Vec<usize>,
    /// Rank of every candidate (`usize::MAX`: outside the limits).
    rank_of: Vec<usize>,
    /// A lower bound on the task's arrival (`None`: it cannot be staffed).
    lower: Option<f64>,
    /// The rank of the candidate arriving at `lower`.
    lower_rank: Option<usize>,
}

impl TaskData {
    fn new(scenario: &MultiScenario, k: usize) -> TaskData {
        let pt = &scenario.tasks[k];
        let task = with_deadline(pt);
        let candidates = filter_robots(&scenario.robots, task.min_battery);
        let problem = Problem::new(&scenario.robots, &candidates, &task, Default::default());
        let ranks: Vec<usize> = problem
            .by_arrival()
            .into_iter()
            .filter(|&c| problem.time_of(c) <= task.max_time && problem.cost_of(c) <= task.max_cost)
            .collect();
        let mut rank_of = vec![usize::MAX; problem.len()];
        for (r, &c) in ranks.iter().enumerate() {
            rank_of[c] = r;
        }
        let mut data = TaskData {
            problem,
            priority: pt.priority,
            ranks,
            rank_of,
            lower: None,
            lower_rank: None,
        };
        data.lower_rank = data.lower_bound().map(|r| data.first_feasible(r));
        data.lower = data.lower_rank.map(|r| data.problem.time_of(data.ranks[r]));
        data
    }

    /// `tau_r - tau_(r-1)`.
    fn delta(&self, r: usize) -> f64 {
        let t = |r: usize| self.problem.time_of(self.ranks[r]);
        if r == 0 {
            t(0)
        } else {
            t(r) - t(r - 1)
        }
    }

    /// The last rank of the shortest prefix whose summed rows cover the task's
    /// requirement (necessary for any coalition: the teams are disjoint).
    fn lower_bound(&self) -> Option<usize> {
        let need = self.problem.ext_requirement();
        let mut sums = vec![0.0; need.len()];
        for (r, &c) in self.ranks.iter().enumerate() {
            for (s, e) in sums.iter_mut().zip(self.problem.ext_row(c)) {
                *s += e;
            }
            if need.iter().zip(&sums).all(|(&n, &s)| s + 1e-9 >= n) {
                return Some(r);
            }
        }
        None
    }

    /// The first rank from `from` whose prefix is feasible or undecided by the
    /// teams' search (then no coalition arrives before that rank's arrival:
    /// every shorter prefix was decided infeasible, and feasibility only grows
    /// with members).
    fn first_feasible(&self, from: usize) -> usize {
        let mut scratch = Scratch::default();
        let mut prefix: Vec<u32> = self.ranks[..from].iter().map(|&c| c as u32).collect();
        for r in from..self.ranks.len() {
            prefix.push(self.ranks[r] as u32);
            let gave_up = scratch.team_stats().gave_up;
            if self.problem.evaluate(&prefix, &mut scratch).feasible
                || scratch.team_stats().gave_up > gave_up
            {
                return r;
            }
        }
        from
    }

    /// A coalition summary's `(candidate, team)` pairs (`fleet`: the fleet's
    /// index of every robot id); `None` when a member is not a candidate within
    /// the limits.
    fn selection(&self, s: &CoalitionSummary, fleet: &HashMap<&str, usize>) -> Option<Selection> {
        let mut out = Vec::with_capacity(s.robots.len());
        for id in &s.robots {
            let source = *fleet.get(id.as_str())?;
            let c = (0..self.problem.len())
                .find(|&c| self.problem.source_index(c) == source)
                .filter(|&c| self.rank_of[c] != usize::MAX)?;
            let team = s.subtasks.iter().position(|st| st.robots.contains(id));
            out.push((c as u32, team.unwrap_or(0) as u16));
        }
        out.sort_unstable();
        Some(out)
    }
}

/// The best plan known during the run, with its score.
struct Known {
    sel: Vec<Option<Selection>>,
    score: PlanScore,
}

impl Known {
    fn new(tasks: &[TaskData], sel: Vec<Option<Selection>>) -> Known {
        let lines: Vec<TaskPlan> = tasks
            .iter()
            .zip(&sel)
            .map(|(d, s)| TaskPlan {
                id: String::new(),
                priority: d.priority,
                selected: s.as_ref().map(|s| {
                    let members: Vec<u32> = s.iter().map(|p| p.0).collect();
                    let [time, cost, _] = d.problem.objectives(&members);
                    CoalitionSummary {
                        robots: Vec::new(),
                        time,
                        cost,
                        robot_count: members.len(),
                        subtasks: Vec::new(),
                    }
                }),
                reason: String::new(),
            })
            .collect();
        Known {
            score: PlanScore::of(&lines),
            sel,
        }
    }

    /// `sel` replaces the known plan when it is better.
    fn offer(&mut self, tasks: &[TaskData], sel: Vec<Option<Selection>>) {
        let other = Known::new(tasks, sel);
        if other.score.compare(&self.score).is_gt() {
            *self = other;
        }
    }

    /// Task `t`'s arrival in the known plan (0 when unstaffed).
    fn time(&self, tasks: &[TaskData], t: usize) -> f64 {
        self.sel[t].as_ref().map_or(0.0, |s| {
            let members: Vec<u32> = s.iter().map(|p| p.0).collect();
            tasks[t].problem.objectives(&members)[0]
        })
    }

    fn staffed(&self, tasks: &[TaskData], level: u32) -> usize {
        tasks
            .iter()
            .zip(&self.sel)
            .filter(|(d, s)| d.priority == level && s.is_some())
            .count()
    }
}

/// The run's state across the stages.
struct Run<'a> {
    tasks: &'a [TaskData],
    fleet: usize,
    limits: JointLimits,
    end: Instant,
    known: Known,
    programs: usize,
}

impl Run<'_> {
    /// Solves one program over the tasks `set` (`cut[j]`: the candidates of
    /// `set[j]`); `None` when the wall cap has passed.
    fn solve(
        &mut self,
        set: &[usize],
        cut: &[usize],
        obj: Objective,
        fixed: &Fixed,
    ) -> Result<Option<Solved>, JointError> {
        let left = self.end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(None);
        }
        let sub: Vec<&TaskData> = set.iter().map(|&t| &self.tasks[t]).collect();
        let hint: Vec<Option<Selection>> = set.iter().map(|&t| self.known.sel[t].clone()).collect();
        let program = Program::build(&sub, self.fleet, cut, obj, fixed);
        self.programs += 1;
        let solved = program.solve(&sub, Some(&hint), self.limits.nodes, left)?;
        if let Some(best) = solved.as_ref().and_then(|s| s.best.clone()) {
            let mut sel = self.known.sel.clone();
            for (&t, s) in set.iter().zip(Program::candidates(&sub, best)) {
                sel[t] = s;
            }
            self.known.offer(self.tasks, sel);
        }
        Ok(solved)
    }

    /// Stage 1; `Ok(false)` when a level was not settled.
    fn staff(&mut self, fixed: &mut Fixed, bound: &mut JointBound) -> Result<bool, JointError> {
        let mut levels: Vec<u32> = self.tasks.iter().map(|d| d.priority).collect();
        levels.sort_unstable_by(|a, b| b.cmp(a));
        levels.dedup();
        let full: Vec<usize> = self.tasks.iter().map(|d| d.ranks.len()).collect();
        let all: Vec<usize> = (0..self.tasks.len()).collect();
        for level in levels {
            let most = self
                .tasks
                .iter()
                .filter(|d| d.priority == level && d.lower.is_some())
                .count();
            if self.known.staffed(self.tasks, level) < most {
                let solved = self.solve(&all, &full, Objective::Staff(level), fixed)?;
                if !solved.as_ref().is_some_and(|s| s.proven) {
                    let b = solved.map_or(most, |s| ((-s.bound) + 1e-6).floor().max(0.0) as usize);
                    bound.levels.push((level, b.min(most)));
                    return Ok(false);
                }
            }
            let n = self.known.staffed(self.tasks, level);
            bound.levels.push((level, n));
            fixed.levels.push((level, n));
        }
        Ok(true)
    }

    /// The candidates of the tasks `set` a plan no slower than the known one
    /// on them can use (`cut[j]` for `set[j]`).
    fn cuts(&self, set: &[usize]) -> Vec<usize> {
        let ub: f64 = set.iter().map(|&t| self.known.time(self.tasks, t)).sum();
        let n = set.iter().filter(|&&t| self.known.sel[t].is_some()).count();
        set.iter()
            .map(|&t| {
                let mut others: Vec<f64> = set
                    .iter()
                    .filter(|&&o| o != t)
                    .filter_map(|&o| self.tasks[o].lower)
                    .collect();
                others.sort_by(f64::total_cmp);
                let rest: f64 = others.iter().take(n.saturating_sub(1)).sum();
                let cap = ub - rest + 1e-6 * (1.0 + ub);
                let d = &self.tasks[t];
                d.ranks
                    .iter()
                    .take_while(|&&c| d.problem.time_of(c) <= cap)
                    .count()
            })
            .collect()
    }

    /// Stages 2 and 3, over independent groups of tasks when every task is
    /// staffed ([`split`]); `Ok(true)` when all finished.
    fn sums(&mut self, fixed: &Fixed, bound: &mut JointBound) -> Result<bool, JointError> {
        let all: Vec<usize> = (0..self.tasks.len()).collect();
        let parts = if self.known.sel.iter().all(Option::is_some) {
            split::parts(self, all)
        } else {
            let cut = self.cuts(&all);
            vec![(all, cut)]
        };
        let (mut proven, mut lower) = (true, 0.0);
        for (set, cut) in parts {
            let mut f = split::fixed_for(self.tasks, &set, fixed);
            let Some(time) = self.solve(&set, &cut, Objective::Time, &f)? else {
                return Ok(false);
            };
            lower += time.bound;
            if !time.proven {
                proven = false;
                continue;
            }
            f.time = Some(time.value + HOLD * (1.0 + time.value.abs()));
            proven &= self
                .solve(&set, &cut, Objective::Cost, &f)?
                .is_some_and(|s| s.proven);
        }
        bound.sum_time = Some(lower);
        Ok(proven)
    }
}

/// The exact joint plan of `scenario` (see the module docs), warm-started with
/// `known` (a plan's coalitions in the scenario's order, e.g. the anytime
/// planner's).
pub fn joint(
    scenario: &MultiScenario,
    known: Option<&[Option<CoalitionSummary>]>,
    limits: JointLimits,
) -> Result<JointOutcome, JointError> {
    let end = Instant::now() + limits.time;
    let tasks: Vec<TaskData> = (0..scenario.tasks.len())
        .map(|k| TaskData::new(scenario, k))
        .collect();
    if let Some(k) = tasks.iter().position(|d| d.problem.has_different()) {
        return Err(JointError::Different(scenario.tasks[k].task.id.clone()));
    }
    let index: HashMap<&str, usize> = scenario
        .robots
        .iter()
        .enumerate()
        .map(|(i, r)| (r.id.as_str(), i))
        .collect();
    let start: Vec<Option<Selection>> = match known {
        Some(k) => tasks
            .iter()
            .zip(k)
            .map(|(d, s)| s.as_ref().and_then(|s| d.selection(s, &index)))
            .collect(),
        None => vec![None; tasks.len()],
    };
    let mut run = Run {
        fleet: scenario.robots.len(),
        tasks: &tasks,
        limits,
        end,
        known: Known::new(&tasks, start),
        programs: 0,
    };
    let (mut fixed, mut bound) = (Fixed::default(), JointBound::default());
    let optimal = run.staff(&mut fixed, &mut bound)? && run.sums(&fixed, &mut bound)?;
    let programs = run.programs;
    let selected = summaries(scenario, &tasks, run.known.sel)?;
    Ok(JointOutcome {
        selected,
        optimal,
        bound,
        programs,
    })
}

/// The coalitions of `sel`, each re-evaluated.
fn summaries(
    scenario: &MultiScenario,
    tasks: &[TaskData],
    sel: Vec<Option<Selection>>,
) -> Result<Vec<Option<CoalitionSummary>>, JointError> {
    let mut scratch = Scratch::default();
    tasks
        .iter()
        .zip(sel)
        .enumerate()
        .map(|(k, (d, s))| {
            let Some(s) = s else { return Ok(None) };
            let members: Vec<u32> = s.iter().map(|p| p.0).collect();
            let teams: Vec<u16> = s.iter().map(|p| p.1).collect();
            let e = d.problem.evaluate(&members, &mut scratch);
            if !e.feasible {
                return Err(JointError::Refuted(scenario.tasks[k].task.id.clone()));
            }
            Ok(Some(summary(&d.problem, &members, e.point, &teams)))
        })
        .collect()
}
