//! The single-objective extremes every scaled search starts from: the fastest
//! coalition (exact), and greedy cheapest and smallest coalitions, all within the
//! task's thresholds ([`quick`]), and the exact cheapest and smallest
//! ([`exact_jobs`]). [`super::solve`] offers the quick ones to the repository
//! before the first iteration and the exact ones later, their searches run
//! beside the first iterations ([`super::optimizer::Late`]), so the front
//! always holds them (and the swarm's preference classes are pulled from
//! them).
//!
//! # The fastest coalition (exact)
//!
//! `time(C)` is the arrival of `C`'s last member in arrival order, and
//! feasibility only grows as members are added (in both coverage modes). So with
//! the candidates in arrival order, the shortest feasible prefix `P` ends with
//! the member `h` whose
//! arrival is the least time any feasible coalition can have, and every feasible
//! subset of `P` holds `h`. Dropping redundant members of `P` other than `h`, most
//! expensive first, keeps that time and lowers cost and count. When the result
//! breaks `max_robots` or `max_cost`, longer prefixes are tried in turn (then the
//! result is the best found, not proven fastest).
//!
//! `P` is found from the shortest prefix whose sums cover the requirement (a
//! lower bound; the answer in coverage `task`). In coverage `subtasks` a prefix
//! needs a team assignment, and proving that none exists is most of a check's
//! cost: short checks (a team search of [`QUICK_NODES`] nodes, which finds the
//! teams of most feasible prefixes and proves nothing infeasible) gallop up to
//! a prefix known feasible; then the prefixes below it are checked exactly,
//! one at a time down to the first infeasible one: one proof of
//! infeasibility at most (a feasible prefix's check is mostly the greedy
//! assignment's). The same prefix and teams as exact checks throughout (the search is
//! deterministic, a short one its beginning).
//!
//! # The cheapest and the smallest coalitions (greedy)
//!
//! A greedy cover over the candidates that arrive within `max_time`: repeatedly
//! the candidate with the largest relative cover of what is still missing per
//! unit of cost (cheapest) or in absolute terms (smallest), then the redundant
//! members dropped. In coverage `subtasks` the cover and the drop work team by
//! team ([`TeamState`]), so the result's teams are its witness.
//!
//! # References
//! - D. Mouradian, et al., "A Coalition Formation Algorithm for Multi-Robot Task
//!   Allocation in Large-Scale Natural Disasters", IWCMC 2017 (the model).
//! - V. Chvátal, "A greedy heuristic for the set-covering problem", Mathematics of
//!   Operations Research 4(3), 1979 (the greedy cover by gain per unit of cost).
use super::exact::single_objective::{self as exact, ExtremeResult};
use super::exact::{teamwise, ExactError, ExactLimits};
use super::problem::{Problem, Scratch, CAP_TOL};
use super::teams::{TeamState, Teams, QUICK_NODES, SEARCH_BUDGET};
use std::time::{Duration, Instant};

/// A coalition to seed a search with.
#[derive(Debug, Clone, PartialEq)]
pub struct Seeded {
    /// Sorted candidate indices.
    pub members: Vec<u32>,
    /// In coverage `subtasks` with several sub-tasks, the team of every member;
    /// else empty.
    pub teams: Vec<u16>,
    /// Which extreme (`fastest`, `cheapest`, `smallest`).
    pub what: &'static str,
    /// True when it is proven optimal for its objective within the thresholds.
    pub proven: bool,
}

/// Search nodes of a team check while the fastest coalition's search gallops
/// up to a feasible prefix without proving it shortest: none, the greedy
/// assignment and its local search only (on the benchmark's scenario they find
/// the same prefix as 200 nodes do, in half the time of the exact search).
const GALLOP_NODES: u64 = 0;

/// Prefix extensions tried after the shortest feasible prefix when its reduced
/// coalition breaks a threshold.
const EXTENSIONS: usize = 64;

/// The fastest feasible coalition within `max_robots` and `max_cost` (see the
/// module docs), or `None` when no feasible coalition exists.
pub fn fastest(problem: &Problem, scratch: &mut Scratch) -> Option<Seeded> {
    fastest_from(problem, scratch, true)
}

/// [`fastest`], or with `prove` false in coverage `subtasks` the coalition of
/// the first prefix the short checks find feasible, with no proof that no
/// shorter one is (proven only when the sums' lower bound is that prefix).
fn fastest_from(problem: &Problem, scratch: &mut Scratch, prove: bool) -> Option<Seeded> {
    // The shortest prefix whose sums cover the requirement (a lower bound, exact
    // when sums decide feasibility), from running sums in arrival order.
    let n = problem.len();
    let mut prefixes = Prefixes {
        problem,
        order: (0..n).collect(),
        sorted: 0,
        known: Vec::new(),
    };
    let bound = prefixes.sums_cover()?;
    let lo = match problem.needs_member_check() {
        true => prefixes.shortest(bound, prove, scratch)?,
        false => bound,
    };
    let th = problem.thresholds;
    let mut last = None;
    for len in lo..n.min(lo + EXTENSIONS + 1) {
        let (prefix, teams) = prefixes.check(len, SEARCH_BUDGET, scratch)?;
        let keep = prefixes.order[len - 1] as u32;
        let (members, teams) = reduce(problem, prefix, teams, Some(keep), scratch);
        let point = problem.objectives(&members);
        let fits = members.len() <= th.max_robots && point[1] <= th.max_cost;
        let seeded = Seeded {
            members,
            teams,
            what: "fastest",
            proven: len == lo && fits && (prove || lo == bound),
        };
        if fits {
            return Some(seeded);
        }
        last = Some(seeded);
    }
    last
}

/// The prefixes of the arrival order checked for a team assignment.
struct Prefixes<'a> {
    problem: &'a Problem,
    /// The candidates, the first `sorted` of them in arrival order (ties by
    /// index) and every later one arriving no sooner: the order is sorted only
    /// as far as a prefix is asked for (the fastest coalition needs tens of
    /// the thousands).
    order: Vec<usize>,
    sorted: usize,
    /// The feasible prefixes found, by length, with their teams (a check in
    /// coverage `subtasks` can take milliseconds, and a proof of
    /// infeasibility most of them).
    known: Vec<(usize, Vec<u32>, Vec<u16>)>,
}

/// The shortest head of the arrival order sorted at once.
const FIRST_SORTED: usize = 256;

impl Prefixes<'_> {
    /// Sorts the arrival order at least `len` long: a partial selection of
    /// the next ones, then their sort (the order is total, so the head is the
    /// full sort's).
    fn sort_to(&mut self, len: usize) {
        if len <= self.sorted {
            return;
        }
        let n = self.order.len();
        let to = len.max(2 * self.sorted).max(FIRST_SORTED).min(n);
        let time = |i: usize| self.problem.time_of(i);
        let by_time = |a: &usize, b: &usize| time(*a).total_cmp(&time(*b)).then(a.cmp(b));
        let rest = &mut self.order[self.sorted..];
        if to < n {
            rest.select_nth_unstable_by(to - self.sorted - 1, by_time);
        }
        rest[..to - self.sorted].sort_unstable_by(by_time);
        self.sorted = to;
    }

    /// The length of the shortest prefix whose extended sums cover the
    /// requirement, if any.
    fn sums_cover(&mut self) -> Option<usize> {
        let problem = self.problem;
        let req = problem.ext_requirement();
        let pos = problem.ext_positive();
        let mut sums = vec![0.0; problem.ext_width()];
        for k in 0..self.order.len() {
            self.sort_to(k + 1);
            let row = problem.ext_row(self.order[k]);
            for &c in pos {
                sums[c] += row[c];
            }
            if pos.iter().all(|&c| sums[c] >= req[c] - CAP_TOL) {
                return Some(k + 1);
            }
        }
        None
    }

    /// A check of the prefix of `len` within `budget` search nodes: its
    /// members and teams when feasible and found.
    fn check(
        &mut self,
        len: usize,
        budget: u64,
        scratch: &mut Scratch,
    ) -> Option<(Vec<u32>, Vec<u16>)> {
        if let Some((_, p, t)) = self.known.iter().find(|k| k.0 == len) {
            return Some((p.clone(), t.clone()));
        }
        self.sort_to(len);
        let mut prefix: Vec<u32> = self.order[..len].iter().map(|&i| i as u32).collect();
        prefix.sort_unstable();
        let teams = self.problem.assign_within(&prefix, scratch, budget)?;
        self.known.push((len, prefix.clone(), teams.clone()));
        Some((prefix, teams))
    }

    /// The shortest feasible prefix from `lo` up in coverage `subtasks` (with
    /// `prove` false, the first the short checks find feasible): galloping
    /// with short checks, then exact checks down from there (see the
    /// module docs).
    fn shortest(&mut self, lo: usize, prove: bool, scratch: &mut Scratch) -> Option<usize> {
        let n = self.order.len();
        let (mut step, mut at) = (1, lo);
        let short = if prove { QUICK_NODES } else { GALLOP_NODES };
        while self.check(at, short, scratch).is_none() {
            if at == n {
                self.check(n, SEARCH_BUDGET, scratch)?;
                break;
            }
            at = (lo + step).min(n);
            step *= 2;
        }
        // Down from the feasible `at` one prefix at a time: the first
        // infeasible one ends it (feasibility only grows with the prefix),
        // so at most one proof of infeasibility, the costly kind (bisection
        // made one per halving: 20,000 robots seed 1, two of 23-27 ms).
        let (a, mut b) = (if prove { lo } else { at }, at);
        while b > a && self.check(b - 1, SEARCH_BUDGET, scratch).is_some() {
            b -= 1;
        }
        Some(b)
    }
}

/// Greedy cheapest (`by_cost`) or smallest coalition over the candidates that
/// arrive within `max_time` (see the module docs); `None` when the greedy cover
/// does not reach feasibility.
pub fn greedy_cover(problem: &Problem, by_cost: bool, scratch: &mut Scratch) -> Option<Seeded> {
    let mut g = Greedy::new(problem, by_cost, scratch);
    let cap = problem.thresholds.max_robots.min(problem.len()).max(1) * 2;
    while g.chosen.len() < cap {
        let missing = g.missing();
        if !missing && (g.rules.is_some() || feasible_members(problem, &g.chosen, scratch)) {
            break;
        }
        let i = g.best(missing)?;
        g.add(i);
    }
    let (chosen, teams) = g.finish(scratch)?;
    let (members, teams) = reduce(problem, chosen, teams, None, scratch);
    Some(Seeded {
        members,
        teams,
        what: if by_cost { "cheapest" } else { "smallest" },
        proven: false,
    })
}

/// A greedy cover under way ([`greedy_cover`]).
struct Greedy<'a> {
    problem: &'a Problem,
    by_cost: bool,
    pool: Vec<u32>,
    chosen: Vec<u32>,
    taken: Vec<bool>,
    /// In coverage `subtasks` (without `different` constraints), the team
    /// rules and the teams so far; else the column sums.
    rules: Option<&'a Teams>,
    state: TeamState,
    sums: Vec<f64>,
    /// What is still missing, per extended column.
    deficit: Vec<f64>,
}

impl<'a> Greedy<'a> {
    fn new(problem: &'a Problem, by_cost: bool, scratch: &mut Scratch) -> Self {
        let ew = problem.ext_width();
        let rules = problem
            .team_rules()
            .filter(|t| !t.has_different_constraints());
        let mut state = TeamState::default();
        if let Some(t) = rules {
            t.start(problem, &[], &mut state, scratch.teams_mut());
        }
        Greedy {
            problem,
            by_cost,
            pool: greedy_pool(problem, by_cost),
            chosen: Vec::new(),
            taken: vec![false; problem.len()],
            rules,
            state,
            sums: vec![0.0; ew],
            deficit: vec![0.0; ew],
        }
    }

    /// Updates the deficit; true when a needed column is still short.
    fn missing(&mut self) -> bool {
        let req = self.problem.ext_requirement();
        match self.rules {
            Some(t) => t.shortfall(&self.state, &mut self.deficit),
            None => {
                for (c, d) in self.deficit.iter_mut().enumerate() {
                    *d = (req[c] - self.sums[c]).max(0.0);
                }
            }
        }
        let positive = self.problem.ext_positive();
        positive.iter().any(|&c| self.deficit[c] > CAP_TOL)
    }

    /// The candidate of the largest relative cover of the deficit (per unit
    /// of cost when `by_cost`; when nothing is `missing`, any useful one).
    fn best(&self, missing: bool) -> Option<u32> {
        let problem = self.problem;
        let req = problem.ext_requirement();
        let mut best: Option<(u32, f64)> = None;
        for &i in &self.pool {
            if self.taken[i as usize] {
                continue;
            }
            let row = problem.ext_row(i as usize);
            let gain = match self.rules {
                Some(t) => t.best_for(row, &self.state).1,
                None => {
                    problem
                        .ext_positive()
                        .iter()
                        .map(|&c| row[c].min(self.deficit[c]) / req[c])
                        .sum::<f64>()
                        + if missing { 0.0 } else { 1e-9 }
                }
            };
            let score = if self.by_cost {
                gain / problem.cost_of(i as usize).max(1e-9)
            } else {
                gain
            };
            if gain > 0.0 && best.is_none_or(|(_, s)| score > s) {
                best = Some((i, score));
            }
        }
        best.map(|b| b.0)
    }

    fn add(&mut self, i: u32) {
        self.taken[i as usize] = true;
        self.chosen.push(i);
        let row = self.problem.ext_row(i as usize);
        match self.rules {
            Some(t) => {
                let (team, _) = t.best_for(row, &self.state);
                t.add(i, team, row, &mut self.state);
            }
            None => self.sums.iter_mut().zip(row).for_each(|(s, r)| *s += r),
        }
    }

    /// The cover (sorted) and its teams, when feasible.
    fn finish(mut self, scratch: &mut Scratch) -> Option<(Vec<u32>, Vec<u16>)> {
        self.chosen.sort_unstable();
        let teams = match self.rules {
            Some(t) if t.all_covered(&self.state) => {
                self.state.members.iter().map(|x| x.1).collect()
            }
            Some(_) => return None,
            None if feasible_members(self.problem, &self.chosen, scratch) => Vec::new(),
            None => return None,
        };
        Some((self.chosen, teams))
    }
}

/// Candidates the greedy cover looks at: those arriving within `max_time`, at
/// most [`POOL`] of them, best first by relative usefulness (per unit of cost
/// when `by_cost`).
fn greedy_pool(problem: &Problem, by_cost: bool) -> Vec<u32> {
    let req = problem.ext_requirement();
    let pos = problem.ext_positive();
    let mut scored: Vec<(f64, u32)> = (0..problem.len() as u32)
        .filter(|&i| problem.time_of(i as usize) <= problem.thresholds.max_time)
        .map(|i| {
            let row = problem.ext_row(i as usize);
            let useful: f64 = pos.iter().map(|&c| row[c].min(req[c]) / req[c]).sum();
            let score = if by_cost {
                useful / problem.cost_of(i as usize).max(1e-9)
            } else {
                useful
            };
            (score, i)
        })
        .filter(|&(s, _)| s > 0.0)
        .collect();
    let by_score = |a: &(f64, u32), b: &(f64, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if scored.len() > POOL {
        scored.select_nth_unstable_by(POOL - 1, by_score);
        scored.truncate(POOL);
    }
    scored.sort_by(by_score);
    scored.into_iter().map(|(_, i)| i).collect()
}

/// Most candidates a greedy cover scans.
const POOL: usize = 400;

fn feasible_members(problem: &Problem, members: &[u32], scratch: &mut Scratch) -> bool {
    !members.is_empty() && problem.evaluate(members, scratch).feasible
}

/// Drops redundant members of a feasible coalition (`teams`: its witness in
/// coverage `subtasks`, else empty), never `keep`, most expensive first. Returns
/// the members (sorted) and their teams.
fn reduce(
    problem: &Problem,
    members: Vec<u32>,
    teams: Vec<u16>,
    keep: Option<u32>,
    scratch: &mut Scratch,
) -> (Vec<u32>, Vec<u16>) {
    let mut order: Vec<u32> = members
        .iter()
        .copied()
        .filter(|&m| Some(m) != keep)
        .collect();
    order.sort_by(|&a, &b| {
        problem
            .cost_of(b as usize)
            .total_cmp(&problem.cost_of(a as usize))
            .then(a.cmp(&b))
    });
    let rules = problem
        .team_rules()
        .filter(|t| !t.has_different_constraints());
    match rules {
        Some(rules) if teams.len() == members.len() => {
            let mut state = TeamState::default();
            rules.start_with(problem, &members, &teams, &mut state);
            for m in order {
                if state.members.len() <= 1 {
                    break;
                }
                rules.remove_if_spare(m, problem.ext_row(m as usize), &mut state);
            }
            state.members.into_iter().unzip()
        }
        _ => reduce_by_sums(problem, members, &order, scratch),
    }
}

/// [`reduce`] without a team witness: sums with slack per column, an exact
/// check where sums cannot decide; the candidates tried in `order`.
fn reduce_by_sums(
    problem: &Problem,
    members: Vec<u32>,
    order: &[u32],
    scratch: &mut Scratch,
) -> (Vec<u32>, Vec<u16>) {
    let ew = problem.ext_width();
    let req = problem.ext_requirement();
    let mut sums = vec![0.0; ew];
    problem.add_rows(&members, &mut sums);
    let mut current = members;
    for &m in order {
        if current.len() <= 1 {
            break;
        }
        let row = problem.ext_row(m as usize);
        let fits = problem
            .ext_positive()
            .iter()
            .all(|&c| sums[c] - row[c] >= req[c] - CAP_TOL);
        if !fits {
            continue;
        }
        let Ok(at) = current.binary_search(&m) else {
            continue;
        };
        current.remove(at);
        if problem.needs_member_check() && !problem.evaluate(&current, scratch).feasible {
            current.insert(at, m);
            continue;
        }
        sums.iter_mut().zip(row).for_each(|(s, r)| *s -= r);
    }
    let teams = match problem.team_rules() {
        Some(_) => problem.assign(&current, scratch).unwrap_or_default(),
        None => Vec::new(),
    };
    (current, teams)
}

/// Candidates left after the exact pruning (reduced-cost fixing and dominance)
/// up to which the cheapest and smallest coalitions are also solved exactly
/// by per-robot programs ([`super::exact::single_objective`], each within
/// [`EXACT_EXTREME_PROGRAMS`]); above it the programs cost more than the whole
/// search, and the best coalition known is seeded instead (measured in
/// `results/extremes.md`). The smallest count is settled before that, by the
/// type programs ([`super::exact::single_objective`]'s `min count`); only its
/// cost tie is left to the per-robot programs.
pub const EXACT_EXTREMES_UP_TO: usize = 1_000;

/// Work limit of each exact extreme, in programs solved (the best found so far is
/// used when it runs out). A count, not a wall time, so that a solve's front does
/// not depend on the machine's speed or load.
pub const EXACT_EXTREME_PROGRAMS: u64 = 40;

/// Candidates up to which coverage `subtasks` seeds the cheapest coalition
/// found team by team ([`crate::core::exact::teamwise`], within
/// [`TEAMWISE_PROGRAMS`]), the best found where the programs run out. Above
/// it the greedy covers stand alone. Measured in `results/extremes.md`.
pub const EXACT_TEAMWISE_UP_TO: usize = 7_000;

/// Work limit of the team-by-team cheapest, in programs: each branch of its
/// search re-solves teams, and a team's program over many candidates may first
/// try guessed caps (programs too), so it needs more than
/// [`EXACT_EXTREME_PROGRAMS`] (`results/extremes.md`).
pub const TEAMWISE_PROGRAMS: u64 = 80;

/// Which objectives the task ranks by at all (a positive weight): the exact
/// extremes that cost solve time in coverage `subtasks` are added only for
/// those.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Weighted {
    /// The time weight is positive.
    pub time: bool,
    /// The cost weight is positive.
    pub cost: bool,
    /// The robot-count weight is positive.
    pub count: bool,
    /// Only the weighted criteria's exact extremes (a solve that only
    /// answers, one positive weight): in coverage `task` too, and the exact
    /// fastest only when time is weighted.
    pub only: bool,
}

/// The cheapest coalition of coverage `subtasks`, team by team, within
/// [`TEAMWISE_PROGRAMS`] (the best found when not proven).
fn cheapest_by_teams(problem: &Problem, time: Option<Duration>) -> Option<Seeded> {
    let limits = ExactLimits {
        time,
        programs: Some(TEAMWISE_PROGRAMS),
        ..ExactLimits::default()
    };
    let r = teamwise::min_cost_by_teams(problem, &limits)?.ok()?;
    let best = r.best.filter(|b| b.eval.feasible)?;
    Some(Seeded {
        members: best.members,
        teams: best.teams,
        what: "cheapest",
        proven: r.proven,
    })
}

/// An exact extreme search ([`exact::min_cost`] or [`exact::min_count`]).
type ExtremeFn = fn(&Problem, &ExactLimits) -> Result<ExtremeResult, ExactError>;

/// An exact extreme's search, run beside the search's first iterations
/// ([`super::optimizer::Late`]); its seeds (none when it finds no feasible
/// coalition).
pub type Job<'a> = Box<dyn FnOnce() -> Vec<Seeded> + Send + 'a>;

/// The extremes a search starts from, all fast: the fastest coalition (exact
/// in coverage `task`; in coverage `subtasks` that of the first prefix short
/// team checks find feasible, the proof that no shorter one is left to
/// [`exact_jobs`]) and the greedy cheapest and smallest covers. Empty when no coalition is
/// feasible (then there is nothing for the exact searches to find either).
pub fn quick(problem: &Problem) -> Vec<Seeded> {
    let mut scratch = Scratch::default();
    let Some(f) = fastest_from(problem, &mut scratch, false) else {
        return Vec::new();
    };
    let mut out = vec![f];
    out.extend(greedy_cover(problem, true, &mut scratch));
    out.extend(greedy_cover(problem, false, &mut scratch));
    out
}

/// The exact extremes' searches, independent of each other, in the order
/// their seeds are offered: in coverage `task` the exact cheapest and the
/// exact smallest. In coverage `subtasks` the exact fastest when the `quick`
/// one is not proven, the exact cheapest (team by team, up
/// to [`EXACT_TEAMWISE_UP_TO`] candidates) when `weighted.cost`, and the exact
/// smallest when `weighted.count` (the smallest's type programs take too long
/// for every request, `results/extremes.md`). With `weighted.only` (one
/// positive weight, a solve that only answers) only that criterion's search
/// runs, in both coverages. With a `deadline` (a solve's `solve_budget_ms`) the searches
/// stop there too, with the best found so far (then not proven); without one
/// they are bounded by programs and nodes only, so the seeds do not depend on
/// the machine.
pub fn exact_jobs<'a>(
    problem: &'a Problem,
    quick: &[Seeded],
    weighted: Weighted,
    deadline: Option<Instant>,
) -> Vec<Job<'a>> {
    let left = move || deadline.map(|d| d.saturating_duration_since(Instant::now()));
    // In coverage `subtasks` with several sub-tasks the exact cost programs
    // carry a variable per robot and sub-task, and a single one can take
    // seconds: the cheapest comes team by team instead, and the smallest from
    // the type programs alone (no candidate is left for the per-robot
    // programs of its cost tie).
    let teams = problem.team_rules().is_some();
    let run = move |what: &'static str, extreme: ExtremeFn| -> Job<'a> {
        Box::new(move || {
            let limits = ExactLimits {
                time: left(),
                programs: Some(EXACT_EXTREME_PROGRAMS),
                candidates: Some(if teams { 0 } else { EXACT_EXTREMES_UP_TO }),
            };
            exact_seed(problem, what, extreme(problem, &limits))
                .into_iter()
                .collect()
        })
    };
    let mut jobs: Vec<Job<'a>> = Vec::new();
    let unproven = quick.iter().any(|s| s.what == "fastest" && !s.proven);
    if unproven && problem.needs_member_check() && (weighted.time || !weighted.only) {
        jobs.push(Box::new(move || {
            fastest(problem, &mut Scratch::default())
                .into_iter()
                .collect()
        }));
    }
    if !teams && (weighted.cost || !weighted.only) {
        jobs.push(run("cheapest", exact::min_cost));
    } else if weighted.cost && problem.len() <= EXACT_TEAMWISE_UP_TO {
        jobs.push(Box::new(move || {
            cheapest_by_teams(problem, left()).into_iter().collect()
        }));
    }
    if (!teams && !weighted.only) || weighted.count {
        jobs.push(run("smallest", exact::min_count));
    }
    jobs
}

/// Every extreme of the problem that exists, one after the other: the
/// [`quick`] ones, then those of the [`exact_jobs`].
pub fn extremes(problem: &Problem, weighted: Weighted, deadline: Option<Instant>) -> Vec<Seeded> {
    let mut out = quick(problem);
    if !out.is_empty() {
        let jobs = exact_jobs(problem, &out, weighted, deadline);
        for job in jobs {
            out.extend(job());
        }
    }
    out
}

/// The seed of an exact extreme's result: its best coalition when feasible,
/// with its teams in coverage `subtasks` (assigned when the search gave none);
/// none for `different` constraints (refused: the greedy covers stand alone
/// there) or when no team assignment is found.
fn exact_seed(
    problem: &Problem,
    what: &'static str,
    result: Result<ExtremeResult, ExactError>,
) -> Option<Seeded> {
    let r = result.ok()?;
    let best = r.best.filter(|b| b.eval.feasible)?;
    let teams = match problem.team_rules() {
        Some(_) if !best.teams.is_empty() => best.teams,
        Some(_) => problem.assign(&best.members, &mut Scratch::default())?,
        None => Vec::new(),
    };
    Some(Seeded {
        members: best.members,
        teams,
        what,
        proven: r.proven,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::generate::generate;
    use crate::core::model::Coverage;
    use crate::core::problem::{filter_robots, FeasibilityWeights};

    /// In coverage `subtasks` the fastest coalition arrives when the shortest
    /// feasible prefix's last member does, found by a plain scan of exact
    /// checks (short checks decide nothing there).
    #[test]
    fn fastest_in_subtasks_is_the_shortest_feasible_prefix() {
        let mut checked = 0;
        for (robots, demand, seed) in [
            (60, 2, 1),
            (120, 3, 2),
            (200, 3, 3),
            (300, 4, 4),
            (400, 5, 5),
        ] {
            let s = generate(robots, seed, demand);
            let c = filter_robots(&s.robots, s.task.min_battery);
            let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
            let order = p.by_arrival();
            let mut sc = Scratch::default();
            let shortest = (1..=order.len()).find(|&len| {
                let mut prefix: Vec<u32> = order[..len].iter().map(|&i| i as u32).collect();
                prefix.sort_unstable();
                p.assign(&prefix, &mut sc).is_some()
            });
            let got = fastest(&p, &mut sc);
            match shortest {
                None => assert!(got.is_none(), "seed {seed}"),
                Some(len) => {
                    let f = got.expect("a feasible prefix exists");
                    let time = p.objectives(&f.members)[0];
                    assert_eq!(time, p.time_of(order[len - 1]), "seed {seed}");
                    assert!(p.evaluate(&f.members, &mut sc).feasible, "seed {seed}");
                    checked += 1;
                }
            }
        }
        assert!(checked >= 4, "only {checked} feasible cases");
        // By hand, where the galloping steps over the answer: two sub-tasks
        // each needing s0 = 2. In arrival order r0 (s0 = 4: the sums cover
        // from the first prefix, the teams do not), two robots of no use, r3
        // (s0 = 2): the shortest feasible prefix has 4 members; the short
        // checks gallop over 1, 2, 3, 5.
        use crate::core::exact::cases::task_of;
        use crate::core::model::{Robot, SubTask};
        let robot = |i: usize, s0: f64| Robot {
            id: format!("r{i}"),
            sensing: vec![s0, 0.0],
            actuating: vec![0.0, 1.0],
            battery: 1.0,
            speed: 1.0,
            cost: 1.0,
            position: [10.0 * (i + 1) as f64, 0.0, 0.0],
        };
        let robots: Vec<Robot> = [4.0, 0.0, 0.0, 2.0, 2.0, 2.0]
            .iter()
            .enumerate()
            .map(|(i, &s0)| robot(i, s0))
            .collect();
        let sub = |k: usize| SubTask {
            name: format!("sub{k}"),
            sensing: vec![2.0, 0.0],
            actuating: vec![0.0, 0.0],
        };
        let mut task = task_of(vec![sub(1), sub(2)], Vec::new(), Coverage::Subtasks);
        task.max_robots = 10;
        let idx: Vec<usize> = (0..robots.len()).collect();
        let p = Problem::new(&robots, &idx, &task, FeasibilityWeights::default());
        let f = fastest(&p, &mut Scratch::default()).expect("feasible");
        assert_eq!(f.members, vec![0, 3]);
        assert_eq!(p.objectives(&f.members)[0], 40.0);
        // Without the proof: the first prefix found feasible (5), its last
        // member kept (r3 and r4, arriving at 50), not proven; the exact one
        // comes from the late jobs.
        let q = quick(&p);
        assert_eq!((q[0].members.clone(), q[0].proven), (vec![3, 4], false));
        assert_eq!(p.objectives(&q[0].members)[0], 50.0);
        let both = Weighted {
            time: false,
            cost: false,
            count: false,
            only: false,
        };
        let late: Vec<Seeded> = exact_jobs(&p, &q, both, None)
            .into_iter()
            .flat_map(|j| j())
            .collect();
        assert_eq!(late.first(), Some(&f));
    }

    #[test]
    fn every_extreme_is_found_in_both_coverages() {
        let both = Weighted {
            time: true,
            cost: true,
            count: true,
            only: false,
        };
        for (coverage, seed) in [
            (Coverage::Task, 1),
            (Coverage::Task, 2),
            (Coverage::Subtasks, 1),
        ] {
            let mut s = generate(600, seed, 3);
            s.task.coverage = coverage;
            let c = filter_robots(&s.robots, s.task.min_battery);
            let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
            let all = extremes(&p, both, None);
            let names: Vec<&str> = all.iter().map(|x| x.what).collect();
            assert!(
                names.contains(&"fastest") && names.contains(&"smallest"),
                "{names:?}"
            );
            assert!(names.contains(&"cheapest"), "{names:?}");
            for x in &all {
                let e = p.evaluate(&x.members, &mut Scratch::default());
                assert!(e.feasible, "{coverage:?} {}", x.what);
            }
            // The quick fastest is never faster than the exact one, and the
            // same time when it says it is proven.
            let time = |s: &Seeded| p.objectives(&s.members)[0];
            let exact = fastest(&p, &mut Scratch::default()).expect("feasible");
            let first = &quick(&p)[0];
            assert!(time(first) >= time(&exact));
            assert!(!first.proven || time(first) == time(&exact));
        }
    }
}
