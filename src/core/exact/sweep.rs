//! The epsilon-constraint sweep over the levels (last members) of the arrival
//! order; see the module docs of [`super`].
use super::decompose::{Budget, Settled, Tables};
use super::program::{Answer, Cover, Program};
use super::prune::Dominance;
use super::{ExactError, ExactFront, ExactLimits};
use crate::core::problem::{Archive, Problem, Scratch, CAP_TOL};
use std::time::Instant;

/// `stair[k]`: the lowest cost of a front point found so far with at most `k`
/// members (infinite when none).
struct Staircase(Vec<f64>);

impl Staircase {
    fn new(most: usize) -> Self {
        Staircase(vec![f64::INFINITY; most + 1])
    }

    fn add(&mut self, cost: f64, count: usize) {
        for s in self.0.iter_mut().skip(count) {
            if cost < *s {
                *s = cost;
            }
        }
    }

    /// The fewest members `k` whose best cost is `<= cost` (`len` when none):
    /// a point of a later level with `k` or more members and cost `>= cost`
    /// is weakly dominated.
    fn first_at_most(&self, cost: f64) -> usize {
        self.0
            .iter()
            .position(|&s| s <= cost)
            .unwrap_or(self.0.len())
    }
}

/// The state of one sweep.
struct Sweep<'a> {
    problem: &'a Problem,
    limits: &'a ExactLimits,
    start: Instant,
    columns: Vec<usize>,
    archive: Archive,
    stair: Staircase,
    scratch: Scratch,
    result: ExactFront,
    /// Largest coalition considered (`max_robots`, at most the candidates).
    most: usize,
}

/// The fixed parts of one level's programs.
struct Level<'l> {
    /// The level's last member.
    h: usize,
    /// The candidates before it.
    prefix: &'l [usize],
    cost_h: f64,
    /// The cost left to the members besides `h`.
    cost_cap: Option<f64>,
    cover: Cover,
    /// The candidates of `prefix` that add to a needed column.
    useful: Vec<usize>,
    dominance: &'l Dominance,
}

impl Level<'_> {
    /// The useful candidates that fewer than `others` others dominate.
    fn candidates(&self, others: usize) -> Vec<usize> {
        self.useful
            .iter()
            .copied()
            .filter(|&i| (self.dominance.count(i) as usize) < others)
            .collect()
    }
}

/// Why a sweep step stopped early.
enum Halt {
    Limit,
    Error(ExactError),
}

impl From<ExactError> for Halt {
    fn from(e: ExactError) -> Self {
        Halt::Error(e)
    }
}

pub(super) fn run(problem: &Problem, limits: &ExactLimits) -> Result<ExactFront, ExactError> {
    let start = Instant::now();
    let most = problem.thresholds.max_robots.min(problem.len());
    let mut sweep = Sweep {
        problem,
        limits,
        start,
        columns: problem.ext_positive().to_vec(),
        archive: Archive::new(),
        stair: Staircase::new(most),
        scratch: Scratch::default(),
        result: ExactFront::empty(),
        most,
    };
    let order = problem.by_arrival();
    let mut dominance = Dominance::new(problem, &sweep.columns);
    let mut prefix_sum = vec![0.0; sweep.columns.len()];
    let mut proven = true;
    // Coverage `subtasks`: the team tables answer most programs.
    let mut tables = Tables::new(problem, most.saturating_sub(1));
    for pos in 0..order.len() {
        let h = order[pos];
        if problem.time_of(h) > problem.thresholds.max_time {
            break;
        }
        if let Some(t) = tables.as_mut() {
            if !sweep.on_budget(|b| t.enter(h, &order[..pos], b))? {
                proven = false;
                break;
            }
        }
        let level = sweep.level(h, &order[..pos], &prefix_sum, &dominance, tables.as_mut());
        if let Some(t) = tables.as_mut() {
            t.leave(problem);
        }
        match level {
            Ok(()) => {}
            Err(Halt::Limit) => {
                proven = false;
                break;
            }
            Err(Halt::Error(e)) => return Err(e),
        }
        let row = problem.ext_row(h);
        for (s, &k) in prefix_sum.iter_mut().zip(&sweep.columns) {
            *s += row[k];
        }
        dominance.add(problem, &sweep.columns, h);
    }
    let mut result = sweep.result;
    result.optimal = proven && result.optimal;
    result.archive = sweep.archive;
    result.seconds = start.elapsed().as_secs_f64();
    Ok(result)
}

impl Sweep<'_> {
    /// Whether the budget allows one more program.
    fn budget_left(&self) -> bool {
        let programs = self.result.subproblems + self.result.relaxations;
        self.limits.allow(self.start, programs)
    }

    /// Every front point whose last member is `h`, `prefix` the candidates
    /// before it (their column sums `prefix_sum`, their dominators `dominance`;
    /// in coverage `subtasks` the team tables of this level, `tables`).
    fn level(
        &mut self,
        h: usize,
        prefix: &[usize],
        prefix_sum: &[f64],
        dominance: &Dominance,
        tables: Option<&mut Tables>,
    ) -> Result<(), Halt> {
        let p = self.problem;
        let Some((mut columns, need)) = self.needs(h, prefix_sum) else {
            return Ok(()); // the whole prefix cannot cover the task
        };
        self.result.levels += 1;
        let cost_h = p.cost_of(h);
        if self.alone_feasible(h, columns.is_empty()) {
            // The last member alone is feasible: nothing at this level beats it.
            self.record(h, Vec::new(), Vec::new(), 0)?;
            return Ok(());
        }
        // Coverage `task`: the needs left after h. Coverage `subtasks`: every
        // team's full requirement, h in one of the teams.
        let cover = if p.team_rules().is_some() {
            columns = self.columns.clone();
            Cover::subtasks(p, Some(h))
        } else {
            Cover::single(columns.clone(), need)
        };
        let useful: Vec<usize> = prefix
            .iter()
            .copied()
            .filter(|&i| {
                let row = p.ext_row(i);
                columns.iter().any(|&k| row[k] > 0.0)
            })
            .collect();
        let level = Level {
            h,
            prefix,
            cost_h,
            cost_cap: Some(p.thresholds.max_cost - cost_h),
            cover,
            useful,
            dominance,
        };
        // Members besides h: at most `most - 1`, and (by the staircase) fewer than
        // the count from which a cheaper-or-equal point is already known.
        // cost_h alone is a first lower bound (see the relaxation step below).
        let others = self
            .most
            .saturating_sub(1)
            .min(self.stair.first_at_most(cost_h).saturating_sub(2));
        match self.bound(&level, others, tables.as_deref())? {
            Some(others) => self.sweep(&level, others, tables),
            None => Ok(()),
        }
    }

    /// The needed columns left after `h` and their needs; `None` when the
    /// prefix's column sums `prefix_sum` cannot cover them.
    fn needs(&self, h: usize, prefix_sum: &[f64]) -> Option<(Vec<usize>, Vec<f64>)> {
        let row_h = self.problem.ext_row(h);
        let req = self.problem.ext_requirement();
        let (mut columns, mut need) = (Vec::new(), Vec::new());
        for (c, &k) in self.columns.iter().enumerate() {
            let d = req[k] - row_h[k];
            if d > CAP_TOL {
                if prefix_sum[c] < d - CAP_TOL {
                    return None;
                }
                columns.push(k);
                need.push(d);
            }
        }
        Some((columns, need))
    }

    /// Lower bounds from relaxations (or the team `tables`) shrink the count
    /// of members besides the last one until they settle; `None` when they
    /// settle the level.
    fn bound(
        &mut self,
        level: &Level,
        mut others: usize,
        tables: Option<&Tables>,
    ) -> Result<Option<usize>, Halt> {
        let p = self.problem;
        loop {
            if others == 0 {
                self.result.settled_by_bound += 1;
                return Ok(None);
            }
            if !self.budget_left() {
                return Err(Halt::Limit);
            }
            let lb = match tables {
                // The team tables' bound (no program).
                Some(t) => t
                    .answer(others)
                    .bound
                    .filter(|&lb| level.cost_h + lb <= p.thresholds.max_cost + CAP_TOL),
                None => {
                    let vars = level.candidates(others);
                    self.result.relaxations += 1;
                    Program::cheapest(p, &vars, &level.cover, others, level.cost_cap)
                        .relaxation()?
                }
            };
            let Some(lb) = lb else {
                self.result.settled_by_bound += 1;
                return Ok(None);
            };
            // A safety margin for the relaxation's rounding.
            let bound = level.cost_h + lb - 1e-7 * (1.0 + lb.abs());
            // A point of this level with k members costs >= bound; it is new only
            // when stair[k] > bound, i.e. k < first_at_most(bound).
            let next = self
                .stair
                .first_at_most(bound)
                .saturating_sub(2)
                .min(others);
            if next == others {
                return Ok(Some(others));
            }
            others = next;
        }
    }

    /// The sweep of a level: its program with at most `others` members
    /// besides the last one (from the team `tables` where they settle it),
    /// each solution offered and `others` lowered below it, until infeasible.
    fn sweep(
        &mut self,
        level: &Level,
        mut others: usize,
        mut tables: Option<&mut Tables>,
    ) -> Result<(), Halt> {
        loop {
            if others == 0 {
                return Ok(());
            }
            if !self.budget_left() {
                return Err(Halt::Limit);
            }
            if let Some(t) = tables.as_deref_mut() {
                match self.by_tables(t, level.prefix, level.cost_h, others)? {
                    Settled::Optimal(pairs, team_h) => {
                        let (chosen, teams) = pairs.into_iter().unzip();
                        let (cost, count) = self.record(level.h, chosen, teams, team_h)?;
                        others = self.below(others, cost, count);
                        continue;
                    }
                    Settled::Infeasible => return Ok(()),
                    Settled::Unsettled => {}
                }
            }
            match self.by_program(level, others)? {
                Some(next) => others = next,
                None => return Ok(()),
            }
        }
    }

    /// The level's program with at most `others` members besides its last
    /// one, by the solver: its solution offered, and the next `others`
    /// ([`Sweep::below`]); `None` when infeasible.
    fn by_program(&mut self, level: &Level, others: usize) -> Result<Option<usize>, Halt> {
        let vars = level.candidates(others);
        let warm = self.warm_start(others, &vars);
        let program = Program::cheapest(self.problem, &vars, &level.cover, others, level.cost_cap);
        self.result.subproblems += 1;
        let found = match program.solve(warm.as_deref(), self.limits.remaining(self.start))? {
            Answer::Infeasible => return Ok(None),
            Answer::Stopped => return Err(Halt::Limit),
            Answer::Found(found) => found,
        };
        let (cost, count) = self.record(level.h, found.chosen, found.teams, found.forced_team)?;
        if !found.proven {
            self.result.optimal = false;
            return Err(Halt::Limit);
        }
        Ok(Some(self.below(others, cost, count)))
    }

    /// The members besides the last one the level's next program may have,
    /// after a solution of `cost` with `count` members: fewer than this one's
    /// and than any count whose best known cost is already `<= cost`.
    fn below(&self, others: usize, cost: f64, count: usize) -> usize {
        let below = count.min(self.stair.first_at_most(cost));
        below.saturating_sub(2).min(others)
    }

    /// The level's program with at most `others` members besides its last
    /// one (of cost `cost_h`, after `prefix`) from the team tables: their answer when the
    /// covers attaining the bound are disjoint, else the branching's; the
    /// solver's turn when that is unsettled.
    fn by_tables(
        &mut self,
        t: &mut Tables,
        prefix: &[usize],
        cost_h: f64,
        others: usize,
    ) -> Result<Settled, ExactError> {
        let max_cost = self.problem.thresholds.max_cost - cost_h;
        let answer = t.answer(others);
        match answer.bound {
            None => return Ok(Settled::Infeasible),
            Some(lb) if lb > max_cost + CAP_TOL => return Ok(Settled::Infeasible),
            Some(_) => {}
        }
        if let Some((pairs, team_h)) = answer.coalition {
            self.result.subproblems += 1;
            return Ok(Settled::Optimal(pairs, team_h));
        }
        self.on_budget(|b| t.settle(prefix, others, max_cost, b))
    }

    /// `f` on the team tables' budget: the sweep's limits and programs, the
    /// programs `f` solves counted as subproblems.
    fn on_budget<T>(&mut self, f: impl FnOnce(&mut Budget) -> T) -> T {
        let r = &mut self.result;
        let mut used = r.subproblems + r.relaxations;
        let out = f(&mut Budget {
            limits: self.limits,
            start: self.start,
            programs: &mut used,
        });
        r.subproblems = used - r.relaxations;
        out
    }

    /// Whether the last member `h` alone is feasible (`covers`: its row covers
    /// the task's requirement, which decides it in coverage `task`).
    fn alone_feasible(&mut self, h: usize, covers: bool) -> bool {
        if self.problem.team_rules().is_none() {
            return covers;
        }
        covers
            && self
                .problem
                .evaluate(&[h as u32], &mut self.scratch)
                .feasible
    }

    /// The cheapest coalition found so far with at most `others` members, all of
    /// them in `vars`, with its teams (a feasible start for the next program).
    fn warm_start(&self, others: usize, vars: &[usize]) -> Option<Vec<(u32, u16)>> {
        super::cheapest_start(&self.archive, others, |m| vars.contains(&m))
    }

    /// Checks and offers the coalition `chosen + h` (`teams` of `chosen`,
    /// `team_h` of `h`); returns its cost and count.
    fn record(
        &mut self,
        h: usize,
        chosen: Vec<u32>,
        teams: Vec<u16>,
        team_h: u16,
    ) -> Result<(f64, usize), ExactError> {
        let mut pairs: Vec<(u32, u16)> = chosen.into_iter().zip(teams).collect();
        pairs.push((h as u32, team_h));
        let (members, teams, eval) = super::checked(self.problem, pairs, &mut self.scratch)?;
        let (cost, count) = (eval.point[1], members.len());
        if self.problem.thresholds.violated(&eval.point).is_none() {
            self.archive.offer_with_teams(&members, &eval, &teams);
            self.stair.add(cost, count);
        }
        Ok((cost, count))
    }
}
