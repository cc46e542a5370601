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
//! A greedy cover gives a first solution. For `min count` the fewest members are
//! then found over capability types ([`super::types`]: interchangeable robots
//! are one general-integer variable, which branch and bound settles where a
//! 0/1 program per robot could not); when that coalition keeps within the cost
//! cap its count is proven minimal ([`ExtremeResult::bound`]) and what follows
//! is the cheapest coalition of that many members (the cost tie), the count
//! coalition its first solution. Reduced-cost fixing against the first solution's weight
//! ([`super::lagrange`], which may also find a lighter cover from its
//! multipliers) drops every candidate that is in no cover as light as that one.
//! When more candidates than [`ExactLimits::candidates`] are left, the search
//! stops there with that cover, not proven. Candidates that add nothing to a
//! needed column are dropped, then those that at least `most - 1` others
//! dominate with arrival time included ([`super::prune::survivors`]: capped row `>=`, cost `<=`, time `<=`; swapping a
//! pruned member for a dominator left out keeps feasibility and worsens no
//! objective, so the lexicographic optimum survives). Then a short series of
//! integer programs ([`super::program`]), every one minimizing cost under a cap
//! on the member count (branch and bound settles these far faster than a count
//! objective under a cost constraint): the cheapest with at most `most` members;
//! then the cap lowered to one less than the best's count, until infeasible, with
//! the cost held at the optimum for `min cost` (within a relative 1e-9), free
//! for `min count` (whose series stops early when the count relaxation, rounded
//! up, proves the count minimal); last, for the time tie, the same count and cost
//! over the candidates arriving strictly before the latest member, until
//! infeasible. Each program is warm-started from the best so far.
//!
//! For the cheapest with more than [`GUESS_ABOVE`] candidates left, the first
//! program is preceded by up to two at guessed caps `u` (a quarter and half of
//! the way from the Lagrangian bound to the best cover known, [`GUESSES`]):
//! the fixing at `u` keeps only the candidates that can be in a cover of
//! weight at most `u`, so a program over those with its cost capped at `u`
//! that finds a cover has found the optimum, and one that proves none exists
//! moves on to the next guess; a guess's program stops after [`GUESS_NODES`]
//! nodes (then the program over every candidate left decides, from the best
//! cover found). What it gives is measured in `results/extremes.md`.
//!
//! # References
//!
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (branch and bound).
//! - M. Ehrgott, "Multicriteria Optimization", 2nd ed., Springer 2005, ch. 5
//!   (lexicographic optimization).
use super::lagrange;
use super::lazy::Lazy;
use super::program::{Answer, Cover, Program};
use super::prune::survivors;
use super::types::{self, Fewest};
use super::{ExactError, ExactLimits};
use crate::core::problem::{Evaluation, Problem, Scratch, CAP_TOL};
use std::time::{Duration, Instant};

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
    /// In coverage `subtasks`, the team of each member (empty when not known,
    /// and always in coverage `task`).
    pub teams: Vec<u16>,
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
    search(problem, &pool, None, most, objective, limits, Tuning::TIES)
}

/// The least cost of a feasible coalition of candidates of `pool` (each
/// arriving by `max_time`), with at most `max_robots` members: [`min_cost`]
/// without its ties (a cheapest coalition, not the one of fewest members and
/// earliest arrival among the cheapest; the programs that settle the ties are
/// the hardest ones).
pub(super) fn min_cost_in(
    problem: &Problem,
    pool: &[usize],
    limits: &ExactLimits,
) -> Result<ExtremeResult, ExactError> {
    let most = problem.thresholds.max_robots;
    let tuning = Tuning {
        ties: false,
        ..Tuning::TIES
    };
    search(problem, pool, None, most, Objective::Cost, limits, tuning)
}

/// The least cost of a feasible coalition of `forced` (when given) and
/// members of `pool`, at most `most` members in all: [`min_in_prefix`] without
/// its ties (the team tables of [`super::decompose`]).
pub(super) fn min_cost_with(
    problem: &Problem,
    pool: &[usize],
    forced: Option<usize>,
    most: usize,
    limits: &ExactLimits,
) -> Result<ExtremeResult, ExactError> {
    let tuning = Tuning {
        ties: false,
        ..Tuning::TIES
    };
    search(problem, pool, forced, most, Objective::Cost, limits, tuning)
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
    search(
        problem,
        &pool,
        Some(forced),
        most,
        objective,
        limits,
        Tuning::TIES,
    )
}

/// How a search goes about its programs (the answer is the same either way,
/// bar ties without `ties`).
#[derive(Debug, Clone, Copy)]
struct Tuning {
    /// Settle the ties (fewer members, then earlier arrival, among the
    /// cheapest); without, a cost search stops at its first optimum.
    ties: bool,
    /// Try guessed caps when more candidates than this are left ([`GUESS_ABOVE`]).
    guess_above: usize,
}

impl Tuning {
    /// The ties settled, the guesses above [`GUESS_ABOVE`] candidates.
    const TIES: Tuning = Tuning {
        ties: true,
        guess_above: GUESS_ABOVE,
    };
}

/// The state of one extreme search: the program's fixed parts and the best
/// coalition so far.
struct Search<'a> {
    problem: &'a Problem,
    limits: &'a ExactLimits,
    start: Instant,
    /// The aggregate needs (for pruning and the greedy cover).
    columns: Vec<usize>,
    need: Vec<f64>,
    /// The programs' needs (per team in coverage `subtasks`).
    cover: Cover,
    forced: Option<usize>,
    /// The forced member's cost (0 without one).
    forced_cost: f64,
    /// The cost threshold left to the members besides the forced one.
    max_cost: f64,
    scratch: Scratch,
    result: ExtremeResult,
    /// The best so far: chosen members besides `forced` with their teams, their
    /// cost.
    best: Option<Known>,
}

/// A cover besides the forced member: its members with their teams, its cost.
type Known = (Vec<(u32, u16)>, f64);

/// What one program gave.
enum Step {
    /// A solution (now the best).
    Better,
    /// Proven: nothing meets the constraints.
    Infeasible,
    /// A limit stopped the search.
    Halted,
    /// The node limit of the program stopped it (the search goes on).
    Unsettled,
}

/// What the type programs settled about the smallest count.
enum Count {
    /// No coalition meets the constraints.
    Nothing,
    /// The count is proven, its coalition within the cost cap (now the best).
    Known(usize),
    /// Not settled: the per-robot programs decide.
    Open,
}

/// What the guessed caps gave.
enum Guess {
    /// A guess's program found the optimum over these candidates.
    Settled(Vec<usize>),
    /// No guess settled it: the program over every candidate left decides.
    Open,
    /// A limit stopped the search.
    Halted,
}

/// What a cover must meet to be a solution of the programs (besides a count):
/// the cost cap, and teams that make it feasible with the forced member.
#[derive(Clone, Copy)]
struct Fit<'a> {
    problem: &'a Problem,
    forced: Option<usize>,
    max_cost: f64,
}

impl Fit<'_> {
    /// The cover `g` of cost `c` with its teams, when it has at most `most`
    /// members and meets the constraints.
    fn admit(&self, g: Vec<u32>, c: f64, most: usize, scratch: &mut Scratch) -> Option<Known> {
        if g.len() > most || c > self.max_cost {
            return None;
        }
        with_teams(self.problem, g, self.forced, scratch).map(|g| (g, c))
    }
}

impl<'a> Search<'a> {
    /// The search's needs (coverage `task`: those left after the forced
    /// member; coverage `subtasks`: the whole requirement, the forced member
    /// serving one team) and an empty, proven result.
    fn new(problem: &'a Problem, forced: Option<usize>, limits: &'a ExactLimits) -> Self {
        let subtasks = problem.team_rules().is_some();
        let req = problem.ext_requirement();
        let (mut columns, mut need) = (Vec::new(), Vec::new());
        let base = forced.filter(|_| !subtasks).map(|f| problem.ext_row(f));
        for &k in problem.ext_positive() {
            let d = req[k] - base.map_or(0.0, |r| r[k]);
            if d > CAP_TOL {
                columns.push(k);
                need.push(d);
            }
        }
        let cover = match subtasks {
            true => Cover::subtasks(problem, forced),
            false => Cover::single(columns.clone(), need.clone()),
        };
        let forced_cost = forced.map_or(0.0, |f| problem.cost_of(f));
        Search {
            problem,
            limits,
            start: Instant::now(),
            columns,
            need,
            cover,
            forced,
            forced_cost,
            max_cost: problem.thresholds.max_cost - forced_cost,
            scratch: Scratch::default(),
            result: ExtremeResult {
                best: None,
                proven: true,
                bound: 0.0,
                programs: 0,
                candidates: 0,
            },
            best: None,
        }
    }

    fn fit(&self) -> Fit<'a> {
        Fit {
            problem: self.problem,
            forced: self.forced,
            max_cost: self.max_cost,
        }
    }
}

impl Search<'_> {
    /// The cheapest set of `vars` with at most `most` members and cost at most
    /// `cap` (besides the forced member); a solution becomes the best.
    fn cheapest(&mut self, vars: &[usize], most: usize, cap: f64) -> Result<Step, ExactError> {
        self.cheapest_within(vars, most, cap, None)
    }

    /// [`Search::cheapest`] within `nodes` branch-and-bound nodes (`None`: no
    /// limit): past them the answer is [`Step::Unsettled`], a cover found
    /// becoming the best.
    fn cheapest_within(
        &mut self,
        vars: &[usize],
        most: usize,
        cap: f64,
        nodes: Option<u64>,
    ) -> Result<Step, ExactError> {
        let Some(remaining) = take_program(self.limits, self.start, &mut self.result.programs)
        else {
            return Ok(Step::Halted);
        };
        let program = Program {
            problem: self.problem,
            vars,
            cover: &self.cover,
            most,
            cost_cap: Some(cap),
            by_count: false,
            branch_first: true,
            nodes,
        };
        let warm = self.best.as_ref().map(|b| b.0.clone());
        let found = match program.solve(warm.as_deref(), remaining)? {
            Answer::Infeasible => return Ok(Step::Infeasible),
            Answer::Stopped if nodes.is_some() => return Ok(Step::Unsettled),
            Answer::Stopped => return Ok(Step::Halted),
            Answer::Found(found) => found,
        };
        let cost = found
            .chosen
            .iter()
            .map(|&m| self.problem.cost_of(m as usize))
            .sum();
        let pairs: Vec<(u32, u16)> = found.chosen.into_iter().zip(found.teams).collect();
        let mut all = pairs.clone();
        all.extend(self.forced.map(|f| (f as u32, found.forced_team)));
        self.result.best = Some(verified(self.problem, all, &mut self.scratch)?);
        self.best = Some((pairs, cost));
        Ok(match (found.proven, nodes) {
            (true, _) => Step::Better,
            (false, Some(_)) => Step::Unsettled,
            (false, None) => Step::Halted,
        })
    }

    /// The best's member count besides the forced one, and its cost.
    fn best_count_cost(&self) -> (usize, f64) {
        self.best.as_ref().map_or((0, 0.0), |b| (b.0.len(), b.1))
    }

    /// The result when a limit stopped the search: not proven.
    fn halted(mut self) -> ExtremeResult {
        self.result.proven = false;
        self.result
    }

    /// True when the forced member alone is feasible: nothing is cheaper or
    /// smaller (the result, when it keeps within the cost threshold).
    fn forced_alone(&mut self, objective: Objective) -> bool {
        let Some(f) = self.forced else {
            return false;
        };
        let eval = self.problem.evaluate(&[f as u32], &mut self.scratch);
        if !eval.feasible {
            return false;
        }
        if eval.point[1] <= self.problem.thresholds.max_cost {
            self.result.bound = primary(&eval, objective);
            let members = with_forced(&[], self.forced);
            self.result.best = Some(unassigned(members, eval));
        }
        true
    }

    /// For `min count`, the smallest count over capability types
    /// ([`super::types`]), at most that of the `greedy` cover; once known (and
    /// within the cost cap) only the cheapest coalition of that many members
    /// is left to find, and its coalition becomes the best and the `greedy`
    /// cover.
    fn fewest(
        &mut self,
        objective: Objective,
        pool: &[usize],
        others: usize,
        greedy: &mut Option<Known>,
    ) -> Result<Count, ExactError> {
        if objective == Objective::Cost {
            return Ok(Count::Open);
        }
        let most = greedy.as_ref().map_or(others, |(g, _)| g.len());
        let (problem, limits, start) = (self.problem, self.limits, self.start);
        let programs = &mut self.result.programs;
        let mut allow = || take_program(limits, start, programs);
        match types::fewest(problem, pool, &self.cover, most, &mut allow)? {
            Fewest::Infeasible if greedy.is_none() => return Ok(Count::Nothing),
            Fewest::Found { pairs, forced_team } => {
                let c: f64 = pairs.iter().map(|p| problem.cost_of(p.0 as usize)).sum();
                let k = pairs.len();
                self.result.bound = (k + usize::from(self.forced.is_some())) as f64;
                if c <= self.max_cost {
                    let mut all = pairs.clone();
                    all.extend(self.forced.map(|f| (f as u32, forced_team)));
                    self.result.best = Some(verified(problem, all, &mut self.scratch)?);
                    *greedy = Some((pairs, c));
                    return Ok(Count::Known(k));
                }
            }
            Fewest::Infeasible | Fewest::Halted => {}
        }
        Ok(Count::Open)
    }

    /// Exact reduced-cost fixing of `pool` against the `greedy` cover's weight
    /// ([`super::lagrange`]; a lighter cover it finds replaces `greedy`).
    /// `None` where it is of no use: in coverage `subtasks` with a forced
    /// member (who serves one team, so the teams' full needs are no
    /// relaxation), with no candidate allowed for the programs, and for the
    /// cost tie of a `known_count` over more candidates than the programs may
    /// see (its bound ignores the count).
    fn fix(
        &mut self,
        pool: &[usize],
        by: Objective,
        others: usize,
        known_count: bool,
        greedy: &mut Option<Known>,
    ) -> Option<lagrange::Fixed> {
        let limits = self.limits;
        let beyond = limits.candidates.is_some_and(|m| pool.len() > m);
        let subtasks = self.problem.team_rules().is_some();
        if (subtasks && self.forced.is_some())
            || limits.candidates == Some(0)
            || (known_count && beyond)
        {
            return None;
        }
        let problem = self.problem;
        let upper = greedy.as_ref().map(|(g, c)| match by {
            Objective::Cost => *c,
            Objective::Count => g.len() as f64,
        });
        let weight = |i: usize| match by {
            Objective::Cost => problem.cost_of(i),
            Objective::Count => 1.0,
        };
        let (fit, scratch) = (self.fit(), &mut self.scratch);
        let accept = |m: &[usize]| {
            let c = m.iter().map(|&i| problem.cost_of(i)).sum();
            let chosen = m.iter().map(|&i| i as u32).collect();
            fit.admit(chosen, c, others, scratch)
                .map(|a| *greedy = Some(a))
                .is_some()
        };
        let teams = &self.cover.teams;
        Some(lagrange::fix(problem, pool, teams, weight, upper, accept))
    }

    /// Too many candidates left for the programs: the best cover known, not
    /// proven (with a forced member, whose team is not known here, without
    /// teams: the caller assigns them).
    fn best_known(&mut self, greedy: Option<Known>) {
        self.result.proven = false;
        let Some((g, _)) = greedy else {
            return;
        };
        if self.forced.is_none() {
            if let Ok(best) = verified(self.problem, g, &mut self.scratch) {
                self.result.best = Some(best);
            }
            return;
        }
        let chosen: Vec<u32> = g.iter().map(|p| p.0).collect();
        let members = with_forced(&chosen, self.forced);
        let eval = self.problem.evaluate(&members, &mut self.scratch);
        if eval.feasible {
            self.result.best = Some(unassigned(members, eval));
        }
    }

    /// The cheapest cover's first programs, at the guessed caps of the module
    /// docs ([`GUESSES`]).
    fn guesses(&mut self, f: &lagrange::Fixed, room: usize) -> Result<Guess, ExactError> {
        for frac in GUESSES {
            let u = f.bound + frac * (f.upper - f.bound);
            if !u.is_finite() || u >= self.max_cost {
                break;
            }
            let within = f.within(u);
            let guess = survivors(
                self.problem,
                &within,
                &self.columns,
                &self.need,
                room.max(1),
                true,
            );
            let known = self.best.take();
            match self.cheapest_within(&guess, room, u, Some(GUESS_NODES))? {
                Step::Infeasible => self.best = known,
                Step::Halted => return Ok(Guess::Halted),
                Step::Better => return Ok(Guess::Settled(guess)),
                // A lighter cover may have been found (now the best, a warm
                // start): the full program settles it.
                Step::Unsettled => {
                    self.best = self.best.take().or(known);
                    break;
                }
            }
        }
        Ok(Guess::Open)
    }

    /// The primary optimum over `vars`, first at guessed caps where the
    /// fixing `guesses` gives them: the candidates it was found over, or
    /// `None` when the search ends here (nothing is feasible, or a limit
    /// stopped it: then not proven).
    fn primary(
        &mut self,
        vars: Vec<usize>,
        guesses: Option<&lagrange::Fixed>,
        room: usize,
    ) -> Result<Option<Vec<usize>>, ExactError> {
        let step = match guesses.map(|f| self.guesses(f, room)).transpose()? {
            Some(Guess::Halted) => Step::Halted,
            Some(Guess::Settled(guess)) => return Ok(Some(guess)),
            Some(Guess::Open) | None => self.cheapest(&vars, room, self.max_cost)?,
        };
        match step {
            Step::Better => Ok(Some(vars)),
            Step::Infeasible => Ok(None),
            Step::Halted | Step::Unsettled => {
                self.result.proven = false;
                Ok(None)
            }
        }
    }

    /// The ties after the primary optimum over `vars`: the count lowered
    /// (below `others`, down to what is proven least), the cost held at the
    /// optimum for `min cost` (within a relative 1e-9), free for `min count`;
    /// then the same count and cost arriving earlier. Sets the bound.
    fn ties(
        mut self,
        mut vars: Vec<usize>,
        objective: Objective,
        count: Option<usize>,
        others: usize,
    ) -> Result<ExtremeResult, ExactError> {
        let (_, c0) = self.best_count_cost();
        let fewest = match (objective, count) {
            (Objective::Cost, _) => 0,
            (Objective::Count, Some(k)) => k,
            (Objective::Count, None) => count_bound(&self, &vars, others, self.max_cost)?,
        };
        let cap = match objective {
            Objective::Cost => with_tolerance(c0),
            Objective::Count => self.max_cost,
        };
        self.result.bound = match objective {
            Objective::Cost => self.forced_cost + c0,
            Objective::Count => (fewest + usize::from(self.forced.is_some())) as f64,
        };
        if !self.fewer(&vars, fewest, cap)? || !self.earlier(&mut vars)? {
            return Ok(self.halted());
        }
        if let Some(b) = &self.result.best {
            self.result.bound = primary(&b.eval, objective);
        }
        Ok(self.result)
    }

    /// Lowers the best's count while a program over `vars` with cost at most
    /// `cap` finds one, down to `fewest`; false when a limit stopped it.
    fn fewer(&mut self, vars: &[usize], fewest: usize, cap: f64) -> Result<bool, ExactError> {
        loop {
            let (k, _) = self.best_count_cost();
            if k <= fewest {
                return Ok(true);
            }
            match self.cheapest(vars, k - 1, cap)? {
                Step::Infeasible => return Ok(true),
                Step::Halted | Step::Unsettled => return Ok(false),
                Step::Better => {}
            }
        }
    }

    /// Time: the same count and cost with every member arriving before the
    /// best's latest, until none does; false when a limit stopped it.
    fn earlier(&mut self, vars: &mut Vec<usize>) -> Result<bool, ExactError> {
        let problem = self.problem;
        let (k, c) = self.best_count_cost();
        let cap = with_tolerance(c);
        loop {
            let latest = self.best.as_ref().map_or(0.0, |b| {
                b.0.iter()
                    .map(|&(m, _)| problem.time_of(m as usize))
                    .fold(0.0, f64::max)
            });
            if self.forced.is_some_and(|f| problem.time_of(f) >= latest) {
                return Ok(true); // the forced member sets the time
            }
            vars.retain(|&i| problem.time_of(i) < latest);
            match self.cheapest(vars, k, cap)? {
                Step::Infeasible => return Ok(true),
                Step::Halted | Step::Unsettled => return Ok(false),
                Step::Better => {}
            }
        }
    }
}

/// `c` and a relative 1e-9 above it.
fn with_tolerance(c: f64) -> f64 {
    c + 1e-9 * (1.0 + c.abs())
}

/// An extreme whose teams are not known.
fn unassigned(members: Vec<u32>, eval: Evaluation) -> Extreme {
    let teams = Vec::new();
    Extreme {
        members,
        eval,
        teams,
    }
}

/// The most members besides the forced one (at most `others`) of a solution
/// as good as the `greedy` cover: as many of the cheapest candidates of `pool`
/// as fit in its cost (min cost), or its count (min count).
fn room(
    problem: &Problem,
    pool: &[usize],
    greedy: Option<&Known>,
    by: Objective,
    others: usize,
) -> usize {
    match (greedy, by) {
        (None, _) => others,
        (Some((g, _)), Objective::Count) => g.len(),
        (Some((_, c)), Objective::Cost) => {
            let mut costs: Vec<f64> = pool.iter().map(|&i| problem.cost_of(i)).collect();
            costs.sort_by(f64::total_cmp);
            let mut total = 0.0;
            costs
                .iter()
                .take_while(|&&x| {
                    total += x;
                    total <= with_tolerance(*c)
                })
                .count()
        }
    }
    .min(others)
}

/// The lexicographic search of the module docs over `pool` (plus `forced`).
/// Every program minimizes cost (which branch and bound settles far faster than
/// a count objective under a cost constraint); counts are lowered by caps.
/// Without `tuning.ties` a cost search stops at its first optimum.
fn search(
    problem: &Problem,
    pool: &[usize],
    forced: Option<usize>,
    most: usize,
    objective: Objective,
    limits: &ExactLimits,
    tuning: Tuning,
) -> Result<ExtremeResult, ExactError> {
    super::check_model(problem)?;
    let mut s = Search::new(problem, forced, limits);
    // Nothing fits (or the task needs nothing, which a valid task never
    // does), or the forced member alone is the answer.
    if (forced.is_none() && (most == 0 || s.columns.is_empty())) || s.forced_alone(objective) {
        return Ok(s.result);
    }
    let others = most.saturating_sub(usize::from(forced.is_some()));
    let fit = s.fit();
    let mut greedy = greedy_cover(problem, pool, &s.columns, &s.need, objective)
        .and_then(|(g, c)| fit.admit(g, c, others, &mut s.scratch));
    let count = match s.fewest(objective, pool, others, &mut greedy)? {
        Count::Nothing => return Ok(s.result),
        Count::Known(k) => Some(k),
        Count::Open => None,
    };
    // With the count known, ties are broken by cost: what follows is the
    // cheapest coalition of that many members.
    let (by, others) = match count {
        Some(k) => (Objective::Cost, k),
        None => (objective, others),
    };
    let fixing = s.fix(pool, by, others, count.is_some(), &mut greedy);
    let fixed = fixing.as_ref().map(lagrange::Fixed::all);
    let pool = fixed.as_deref().unwrap_or(pool);
    if limits.candidates.is_some_and(|m| pool.len() > m) {
        s.best_known(greedy);
        return Ok(s.result);
    }
    let room = room(problem, pool, greedy.as_ref(), by, others);
    let vars = survivors(problem, pool, &s.columns, &s.need, room.max(1), true);
    s.result.candidates = vars.len();
    s.best = greedy.filter(|(g, _)| g.iter().all(|m| vars.contains(&(m.0 as usize))));
    // Primary objective (cost, or count by lowering the cap), then the ties.
    let big = vars.len() > tuning.guess_above;
    let guesses = fixing.as_ref().filter(|_| by == Objective::Cost && big);
    let Some(vars) = s.primary(vars, guesses, room)? else {
        return Ok(s.result);
    };
    if !tuning.ties && objective == Objective::Cost {
        s.result.bound = s.forced_cost + s.best_count_cost().1;
        return Ok(s.result);
    }
    s.ties(vars, objective, count, room)
}

/// The caps the cheapest coalition's first programs try, as shares of the gap
/// from the Lagrangian bound to the best cover known (see [`search`]).
const GUESSES: [f64; 2] = [0.25, 0.5];

/// Candidates left after the pruning above which the guessed caps are tried
/// (below, the program over every candidate left is fast by itself, and a
/// guess only spends one of the programs a limit allows).
const GUESS_ABOVE: usize = 60;

/// Branch-and-bound nodes of a guessed cap's program; past them the guesses
/// stop and the program over every candidate left decides. A count, not a
/// wall time, so that the answer does not depend on the machine.
const GUESS_NODES: u64 = 2_000;

/// Counts one more program when `limits` allow it (`None`: they do not), and
/// gives the wall time left for it.
fn take_program(
    limits: &ExactLimits,
    start: Instant,
    programs: &mut u64,
) -> Option<Option<Duration>> {
    let open = limits.allow(start, *programs);
    *programs += u64::from(open);
    open.then(|| limits.remaining(start))
}

/// A coalition of `(candidate, team)` pairs checked by [`super::checked`].
fn verified(
    problem: &Problem,
    pairs: Vec<(u32, u16)>,
    scratch: &mut Scratch,
) -> Result<Extreme, ExactError> {
    let (members, teams, eval) = super::checked(problem, pairs, scratch)?;
    Ok(Extreme {
        members,
        eval,
        teams,
    })
}

/// A greedy cover of `need` from `pool`: repeatedly the candidate with the most
/// still-needed capped capability (relative to each column's need) per unit of
/// cost (`Cost`) or in all (`Count`), until covered. Returns the members (sorted)
/// and their cost, or `None` when the pool cannot cover the need.
fn greedy_cover(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    objective: Objective,
) -> Option<(Vec<u32>, f64)> {
    let mut left = need.to_vec();
    let score = |p: usize, left: &[f64]| {
        let i = pool[p];
        let row = problem.ext_row(i);
        let gain: f64 = columns
            .iter()
            .zip(need)
            .zip(left)
            .filter(|(_, &d)| d > CAP_TOL)
            .map(|((&k, &n), &d)| row[k].min(d) / n)
            .sum();
        match objective {
            Objective::Cost => gain / problem.cost_of(i).max(1e-12),
            Objective::Count => gain,
        }
    };
    // The candidate of best score each time (ties to the first in the pool),
    // rescored lazily ([`super::lazy`]).
    let mut best = Lazy::new((0..pool.len()).map(|p| (p, score(p, &left))));
    let mut chosen = Vec::new();
    let mut cost = 0.0;
    while left.iter().any(|&d| d > CAP_TOL) {
        let p = best.pop(|p| Some(score(p, &left)))?;
        let i = pool[p];
        let row = problem.ext_row(i);
        for (d, &k) in left.iter_mut().zip(columns) {
            *d -= row[k];
        }
        chosen.push(i as u32);
        cost += problem.cost_of(i);
    }
    chosen.sort_unstable();
    Some((chosen, cost))
}

/// A lower bound on the members besides the forced one (the count relaxation,
/// rounded up).
fn count_bound(s: &Search, vars: &[usize], most: usize, cap: f64) -> Result<usize, ExactError> {
    let program = Program {
        problem: s.problem,
        vars,
        cover: &s.cover,
        most,
        cost_cap: Some(cap),
        by_count: true,
        branch_first: false,
        nodes: None,
    };
    Ok(program
        .relaxation()?
        .map_or(0, |lb| (lb - 1e-6).ceil().max(0.0) as usize))
}

/// The primary objective of an evaluated coalition.
fn primary(e: &Evaluation, o: Objective) -> f64 {
    match o {
        Objective::Cost => e.point[1],
        Objective::Count => e.point[2],
    }
}

/// `chosen` (a cover of the aggregate needs) with the teams that make it,
/// together with `forced`, feasible; `None` when it is not (a greedy cover of
/// the sums may leave a sub-task unstaffed in coverage `subtasks`).
fn with_teams(
    problem: &Problem,
    chosen: Vec<u32>,
    forced: Option<usize>,
    scratch: &mut Scratch,
) -> Option<Vec<(u32, u16)>> {
    let members = with_forced(&chosen, forced);
    let teams = problem.assign(&members, scratch)?;
    let team = |m: u32| members.binary_search(&m).map_or(0, |j| teams[j]);
    Some(chosen.iter().map(|&m| (m, team(m))).collect())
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
    use super::super::cases::{same_on, task_of};
    use super::*;
    use crate::core::generate::generate;
    use crate::core::model::{Coverage, Robot, SubTask};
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
        let subtask = SubTask {
            name: "a".into(),
            sensing: vec![
                f64::from(rng.gen_range(0..=4)),
                f64::from(rng.gen_range(1..=4)),
            ],
            actuating: vec![f64::from(rng.gen_range(0..=3)), 0.0],
        };
        let constraints = (0..rng.gen_range(0..=1)).map(|_| same_on(0)).collect();
        let mut task = task_of(vec![subtask], constraints, Coverage::Task);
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

    /// Checks `min_cost` and `min_count` of `p` against brute force (proven,
    /// the same point, feasible, the bound equal to the optimum); returns how
    /// many extremes existed.
    fn check_whole_extremes(p: &Problem, case: usize) -> usize {
        let all: Vec<usize> = (0..p.len()).collect();
        let most = p.thresholds.max_robots;
        let mut found = 0;
        for (o, r) in [
            (Objective::Cost, min_cost(p, &ExactLimits::none()).unwrap()),
            (
                Objective::Count,
                min_count(p, &ExactLimits::none()).unwrap(),
            ),
        ] {
            assert!(r.proven, "case {case}");
            let got = r.best.as_ref().map(|b| b.eval.point);
            let want = brute(p, &all, None, most, o);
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
        found
    }

    /// The guessed caps (tried here on every program, whatever the number of
    /// candidates) give the brute-force optimum, and the same cost as the
    /// search without them on generated scenarios.
    #[test]
    fn guessed_caps_keep_the_optimum() {
        let always = Tuning {
            ties: true,
            guess_above: 0,
        };
        let never = Tuning {
            ties: true,
            guess_above: usize::MAX,
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        let mut found = 0;
        for case in 0..80 {
            let p = random_problem(&mut rng, case);
            let all: Vec<usize> = (0..p.len()).collect();
            let pool: Vec<usize> = (0..p.len())
                .filter(|&i| p.time_of(i) <= p.thresholds.max_time)
                .collect();
            let most = p.thresholds.max_robots;
            let limits = ExactLimits::none();
            let r = search(&p, &pool, None, most, Objective::Cost, &limits, always).unwrap();
            assert!(r.proven, "case {case}");
            let got = r.best.as_ref().map(|b| b.eval.point);
            let want = brute(&p, &all, None, most, Objective::Cost);
            assert!(same(got, want), "case {case}: {got:?} vs {want:?}");
            found += usize::from(got.is_some());
        }
        assert!(found >= 30, "only {found} cheapest coalitions existed");
        for seed in 1..=3 {
            let mut sc = generate(600, seed, 3);
            sc.task.coverage = Coverage::Task;
            let c = filter_robots(&sc.robots, sc.task.min_battery);
            let p = Problem::new(&sc.robots, &c, &sc.task, FeasibilityWeights::default());
            let pool: Vec<usize> = (0..p.len()).collect();
            let most = p.thresholds.max_robots;
            let limits = ExactLimits::none();
            let cost = |t: Tuning| {
                let r = search(&p, &pool, None, most, Objective::Cost, &limits, t).unwrap();
                assert!(r.proven, "seed {seed}");
                r.best.map(|b| b.eval.point)
            };
            let (a, b) = (cost(always), cost(never));
            assert!(a.is_some() && same(a, b), "seed {seed}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn whole_extremes_match_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let mut found = 0;
        for case in 0..80 {
            let p = random_problem(&mut rng, case);
            found += check_whole_extremes(&p, case);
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
    fn extremes_match_brute_force_in_subtasks_coverage() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(23);
        let mut found = 0;
        for case in 0..60 {
            let p = super::super::cases::random_subtasks_problem(&mut rng, case, 12);
            found += check_whole_extremes(&p, case);
            let order = p.by_arrival();
            let pos = rng.gen_range(0..order.len());
            let (most, o) = (rng.gen_range(1..=5), Objective::Cost);
            let r = min_in_prefix(&p, &order[..pos], order[pos], most, o, &ExactLimits::none())
                .unwrap();
            let got = r.best.as_ref().map(|b| b.eval.point);
            let want = brute(&p, &order[..pos], Some(order[pos]), most, o);
            assert!(same(got, want), "case {case} prefix: {got:?} vs {want:?}");
        }
        assert!(found >= 25, "only {found} extremes existed");
    }

    #[test]
    fn a_program_budget_gives_the_best_found_marked_not_proven() {
        let mut s = generate(300, 2, 3);
        s.task.coverage = Coverage::Task;
        let c = filter_robots(&s.robots, s.task.min_battery);
        let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
        let full = min_cost(&p, &ExactLimits::none()).unwrap();
        assert!(full.proven && full.best.is_some());
        assert!(full.programs >= 2, "primary and secondary programs");
        let one = ExactLimits {
            programs: Some(1),
            ..ExactLimits::default()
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
            programs: Some(0),
            ..ExactLimits::default()
        };
        let r = min_count(&p, &none).unwrap();
        assert!(r.best.is_none() && !r.proven && r.programs == 0);
    }
}
