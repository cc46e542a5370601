//! Sub-task teams (coverage `subtasks`, spec "Sub-task split and the two coverage
//! modes"): can a coalition's members be assigned to the sub-tasks, each member to
//! exactly one, so that every sub-task's team covers that sub-task's own
//! requirement and every locational constraint holds within every team?
//!
//! # The rule and its cost
//!
//! Every team `k` has a requirement over the problem's extended columns
//! ([`super::problem::Problem::ext_row`]): its sub-task's capability vector
//! `(S_k, A_k)`, and per `same` constraint `(j, l)` the amounts `S_k[j]`, `A_k[l]`
//! that the team's carriers of both kinds must supply. A capability column that a
//! `same` constraint also covers is implied by the carrier column (a carrier's amount
//! is the robot's amount, a non-carrier's 0) and is left out of the check. A
//! `different` constraint is decided per team by [`super::problem::can_split`].
//!
//! The check, cheapest first:
//! 1. **Aggregate** (necessary): the coalition's column sums cover the sum of the
//!    teams' requirements (that is the `task` mode's capability check). O(1) given
//!    the sums the evaluation already has.
//!    Before the exact search (step 4), two more necessary conditions, each
//!    column alone: the members' values capped at the largest team need cover
//!    the teams' total, and the fewest members covering each team's need (its
//!    largest values first) add up to at most the members. O(members x
//!    columns x log members); they answer only what the search would also
//!    answer "infeasible" (the local moves of [`super::polish`] send it
//!    thousands of near-miss sets).
//! 2. **Greedy** (sufficient): members by decreasing relative usefulness, each to
//!    the team it helps most (relative to that team's requirement). O(members x
//!    teams x columns).
//! 3. **Local search** (sufficient, no `different` constraint): from the greedy
//!    assignment, the move of one member to another team or the swap of two
//!    members that lowers the teams' total relative deficit most, while one
//!    does (at most 64 moves).
//! 4. **Exact search** (decides): a short search first (2,000 nodes: most
//!    feasible coalitions are found there), then relaxations that refute most
//!    infeasible cases (the same teams on one group of columns each: a `same`
//!    constraint's carrier pair, or one column), the tightest group first, then
//!    the whole search: depth-first over the members (most useful first),
//!    each member tried in the teams it helps (a member that helps no team cannot
//!    matter for the sums, and a state whose deficits are all at most another's is
//!    no worse); teams with equal deficits are tried once; a branch is cut when for
//!    some column the remaining members' total is below the teams' total deficit;
//!    failed states (member index and deficits) are remembered. With `different`
//!    constraints every member is tried in every team, without memory. Exponential
//!    in the worst case, so it runs within a budget of nodes: a search that runs out
//!    calls the coalition infeasible (never a false "feasible"; counted in
//!    [`TeamStats::gave_up`]). [`SEARCH_BUDGET`] (the default, used for every answer,
//!    front file, enumeration and exact method) decides every case the tests and the
//!    evaluation meet; the optimizers' inner loop uses [`SEARCH_BUDGET_INNER`]
//!    ([`super::problem::Problem::set_search_budget`]): a coalition it cannot decide
//!    in time is treated as infeasible by the search, which may miss it but never
//!    reports an infeasible one.
//!
//! The result is a function of the members alone (no state carried between
//! checks), so fronts do not depend on the number of threads.
//!
//! Feasibility only grows as members are added (an extra member can join any team
//! without hurting it), so every monotone argument of `task` mode holds.
use super::model::{Relation, Task};
use super::problem::split::{can_split, CAP_TOL};
use std::collections::HashSet;

/// The candidates' extended rows, all a team check reads of the problem
/// ([`super::problem::Problem`] implements it; the teams stay below the problem).
pub trait ExtRows {
    /// Number of candidates.
    fn candidates(&self) -> usize;
    /// Extended row of candidate `i` (see [`super::problem::Problem::ext_row`]).
    fn ext_row(&self, i: usize) -> &[f64];
}

/// Nodes the exact search may visit before it gives up and calls the coalition
/// infeasible (never a false "feasible"). Counted in [`TeamStats::gave_up`].
pub const SEARCH_BUDGET: u64 = 1_000_000;

/// Most moves (or swaps) of the local search between the greedy assignment and
/// the exact search.
const IMPROVE_MOVES: usize = 64;

/// Nodes of the short search [`Teams::check`] makes before the relaxations.
pub const QUICK_NODES: u64 = 2_000;

/// The exact search's budget inside an optimizer's evaluations, repairs and trims.
pub const SEARCH_BUDGET_INNER: u64 = 400;

/// A `different` constraint as one team sees it.
#[derive(Debug, Clone, Copy)]
struct Different {
    /// Extended (capability) column of the sensing kind.
    s: usize,
    /// Extended (capability) column of the actuating kind.
    a: usize,
}

/// A `same` constraint: its two carrier columns.
#[derive(Debug, Clone, Copy)]
struct Same {
    col: usize,
}

/// The teams' requirements of one problem in coverage `subtasks`.
#[derive(Debug, Clone)]
pub struct Teams {
    k: usize,
    ew: usize,
    /// Requirement of team `t` in extended column `c`: `req[t * ew + c]`.
    req: Vec<f64>,
    /// Columns the sums check (positive for some team, not implied by another).
    cols: Vec<usize>,
    /// Sum over the teams of `req`, per column of `cols`.
    total: Vec<f64>,
    /// `1 / total` per column of `cols`.
    inv_total: Vec<f64>,
    /// Requirement of team `t` in checked column `j`: `need[t * cols.len() + j]`.
    need: Vec<f64>,
    /// `1 / need` (0 where the need is 0), same layout.
    inv_need: Vec<f64>,
    /// Capability columns (sensing then actuating), for `sat_T`.
    dims: usize,
    same: Vec<Same>,
    different: Vec<Different>,
    names: Vec<String>,
    /// Relaxations that try to prove infeasibility cheaply before the full search:
    /// the same teams on one group of columns each (a `same` constraint's two
    /// carrier columns, or a single column), without `different` constraints.
    relaxed: Vec<Teams>,
    /// Every candidate's place in the order of decreasing usefulness (ties by
    /// index), built at the first ordering ([`Teams::order_members`]).
    ranks: std::sync::OnceLock<Vec<u32>>,
}

/// Counters of how the checks were decided (for the evaluation's report).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct TeamStats {
    /// Checks made.
    pub checks: u64,
    /// Decided by the aggregate sums (infeasible).
    pub aggregate: u64,
    /// Decided feasible by the hint or the greedy assignment.
    pub greedy: u64,
    /// Decided feasible by the local search from the greedy assignment.
    pub improved: u64,
    /// Decided by the exact search.
    pub searched: u64,
    /// Nodes the exact search visited.
    pub nodes: u64,
    /// Searches that ran out of [`SEARCH_BUDGET`].
    pub gave_up: u64,
}

/// Reusable buffers of the team check.
#[derive(Debug, Default, Clone)]
pub struct TeamScratch {
    /// Per member (in the order of the last check's `members`), its team.
    pub assignment: Vec<u16>,
    vals: Vec<f64>,
    order: Vec<usize>,
    /// Sort keys of `order` (rank, position).
    keys: Vec<u64>,
    /// Members the greedy gave no team.
    idle: Vec<usize>,
    /// Members a start from known teams places itself.
    rest: Vec<u32>,
    deficit: Vec<f64>,
    suffix: Vec<f64>,
    /// The exact search's tables: per checked column the members' values in
    /// search order, and the suffix counts of carriers.
    by_col: Vec<f64>,
    carriers: Vec<u32>,
    /// The exact search's frames: per depth the deficits on entry and the
    /// teams to try (team, gain).
    saved: Vec<f64>,
    tries: Vec<(usize, f64)>,
    /// The state key of a search node.
    key: Vec<u64>,
    /// The search states that failed (fast deterministic hashing: a state is
    /// looked up at every node).
    failed: HashSet<Vec<u64>, foldhash::fast::FixedState>,
    team_sums: Vec<f64>,
    both: Vec<(f64, f64)>,
    /// How the checks were decided.
    pub stats: TeamStats,
}

/// The outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamCheck {
    /// An assignment covering every team exists (it is in the scratch's
    /// `assignment`).
    pub feasible: bool,
    /// Share of positive (sub-task, capability) pairs met under the assignment held.
    pub sat_t: f64,
    /// Share of (team, constraint) pairs met under the assignment held.
    pub sat_c: f64,
}

/// The answer for a feasible coalition.
const FEASIBLE: TeamCheck = TeamCheck {
    feasible: true,
    sat_t: 1.0,
    sat_c: 1.0,
};

impl Teams {
    /// The teams of `task` over the extended layout of a problem: `ew` columns,
    /// `dims` capability columns (sensing then actuating, `r` of them sensing),
    /// `same_cols` the first carrier column of every `same` constraint in order.
    /// `None` when the task has a single sub-task (then both modes agree).
    pub fn new(task: &Task, ew: usize, dims: usize, same_cols: &[usize]) -> Option<Teams> {
        let k = task.subtasks.len();
        if k < 2 {
            return None;
        }
        let (req, implied, same, different) = requirements(task, ew, same_cols);
        let cols: Vec<usize> = (0..ew)
            .filter(|&c| !implied[c] && (0..k).any(|t| req[t * ew + c] > 0.0))
            .collect();
        let mut teams = Teams {
            k,
            ew,
            req,
            cols,
            total: Vec::new(),
            inv_total: Vec::new(),
            need: Vec::new(),
            inv_need: Vec::new(),
            dims,
            same,
            different,
            names: task.subtasks.iter().map(|s| s.name.clone()).collect(),
            relaxed: Vec::new(),
            ranks: std::sync::OnceLock::new(),
        };
        teams.lay_out();
        teams.relaxed = teams.relaxations();
        Some(teams)
    }

    /// The per-column tables of the checked columns `cols`.
    fn lay_out(&mut self) {
        let (k, ew) = (self.k, self.ew);
        self.total = self
            .cols
            .iter()
            .map(|&c| (0..k).map(|t| self.req[t * ew + c]).sum())
            .collect();
        self.inv_total = self.total.iter().map(|&x| 1.0 / x).collect();
        self.need = (0..k)
            .flat_map(|t| self.cols.iter().map(move |&c| t * ew + c))
            .map(|at| self.req[at])
            .collect();
        self.inv_need = self
            .need
            .iter()
            .map(|&x| if x > 0.0 { 1.0 / x } else { 0.0 })
            .collect();
    }

    /// The column groups' relaxations (none when there is a single group).
    fn relaxations(&self) -> Vec<Teams> {
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut grouped = vec![false; self.ew];
        for s in &self.same {
            let g: Vec<usize> = [s.col, s.col + 1]
                .into_iter()
                .filter(|c| self.cols.contains(c))
                .collect();
            g.iter().for_each(|&c| grouped[c] = true);
            if !g.is_empty() {
                groups.push(g);
            }
        }
        groups.extend(self.cols.iter().filter(|&&c| !grouped[c]).map(|&c| vec![c]));
        if groups.len() < 2 {
            return Vec::new();
        }
        groups
            .into_iter()
            .map(|cols| {
                let mut relaxed = Teams {
                    cols,
                    different: Vec::new(),
                    relaxed: Vec::new(),
                    ranks: std::sync::OnceLock::new(),
                    ..self.clone()
                };
                relaxed.lay_out();
                relaxed
            })
            .collect()
    }

    /// Number of teams (sub-tasks).
    pub fn len(&self) -> usize {
        self.k
    }

    /// Always false (a `Teams` has at least two teams).
    pub fn is_empty(&self) -> bool {
        self.k == 0
    }

    /// Requirement of team `t` over the extended columns.
    pub fn requirement(&self, t: usize) -> &[f64] {
        &self.req[t * self.ew..(t + 1) * self.ew]
    }

    /// Name of team `t`'s sub-task.
    pub fn name(&self, t: usize) -> &str {
        &self.names[t]
    }

    /// The aggregate check on a coalition's extended sums (necessary).
    pub fn aggregate_ok(&self, sums: &[f64]) -> bool {
        self.cols
            .iter()
            .zip(&self.total)
            .all(|(&c, &r)| sums[c] >= r - CAP_TOL)
    }

    /// Decides whether `members` (sorted candidate indices) can be assigned to the
    /// teams; `sums` are their extended column sums. On success the assignment is in
    /// `scratch.assignment`; otherwise it holds the best greedy one (which `sat_t`,
    /// `sat_c` describe).
    pub fn check(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        sums: &[f64],
        scratch: &mut TeamScratch,
        budget: u64,
    ) -> TeamCheck {
        scratch.stats.checks += 1;
        self.gather(problem, members, scratch);
        let aggregate = !members.is_empty() && self.aggregate_ok(sums);
        self.greedy(problem, members, scratch);
        if aggregate && self.covers(problem, members, scratch) {
            scratch.stats.greedy += 1;
            return FEASIBLE;
        }
        if aggregate && !self.has_different() && self.improve(scratch) {
            scratch.stats.improved += 1;
            return FEASIBLE;
        }
        if !aggregate || self.counted_out(members.len(), scratch) {
            scratch.stats.aggregate += 1;
        } else {
            scratch.stats.searched += 1;
            let greedy = scratch.assignment.clone();
            if self.decide(problem, members, scratch, budget) {
                return FEASIBLE;
            }
            scratch.assignment = greedy;
        }
        let (sat_t, sat_c) = self.satisfaction(problem, members, scratch);
        TeamCheck {
            feasible: false,
            sat_t,
            sat_c,
        }
    }

    /// The exact part of [`Teams::check`], for a coalition whose aggregate
    /// sums cover the teams and whose greedy assignment does not: a short
    /// search first (most feasible coalitions are found within
    /// [`QUICK_NODES`]), then the relaxations, tightest group first (the one
    /// whose members' capped total leaves the least over the teams' total
    /// need), then the search with the whole budget. True when an assignment
    /// was found (it is in the scratch). The same answers as the relaxations
    /// and the whole search alone (the search is deterministic: the short one
    /// is its beginning), sooner.
    fn decide(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        scratch: &mut TeamScratch,
        budget: u64,
    ) -> bool {
        let quick = budget.min(QUICK_NODES);
        match self.search(problem, members, scratch, quick) {
            Some(found) => return found,
            None if quick == budget => return false,
            None => {}
        }
        let mut order: Vec<(f64, usize)> = self
            .relaxed
            .iter()
            .enumerate()
            .map(|(g, r)| (r.slack(problem, members), g))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let refuted = order.iter().any(|&(_, g)| {
            let r = &self.relaxed[g];
            r.gather(problem, members, scratch);
            r.search(problem, members, scratch, budget) == Some(false)
        });
        if refuted {
            return false;
        }
        self.gather(problem, members, scratch);
        self.search(problem, members, scratch, budget) == Some(true)
    }

    /// Two necessary conditions on the gathered members' values, each
    /// column alone (teams are disjoint): their values capped at the largest
    /// team need cover the teams' total need, and the fewest members that
    /// cover each team's need (its largest values first, the most over its
    /// columns) add up to no more than the members. True when one fails:
    /// then no assignment exists.
    fn counted_out(&self, members: usize, scratch: &mut TeamScratch) -> bool {
        let m = self.cols.len();
        let mut fewest = vec![0usize; self.k];
        let column = &mut scratch.suffix;
        for j in 0..m {
            column.clear();
            column.extend((0..members).map(|i| scratch.vals[i * m + j]));
            let cap = (0..self.k)
                .map(|t| self.need[t * m + j])
                .fold(0.0, f64::max);
            let capped: f64 = column.iter().map(|v| v.min(cap)).sum();
            if capped < self.total[j] - CAP_TOL {
                return true;
            }
            column.sort_by(|a, b| b.total_cmp(a));
            for (t, f) in fewest.iter_mut().enumerate() {
                let need = self.need[t * m + j];
                if need <= CAP_TOL {
                    continue;
                }
                let mut sum = 0.0;
                let k = column
                    .iter()
                    .position(|&v| {
                        sum += v;
                        sum >= need - CAP_TOL
                    })
                    .map_or(members + 1, |p| p + 1);
                *f = (*f).max(k);
            }
        }
        fewest.iter().sum::<usize>() > members
    }

    /// The least ratio over the checked columns of the members' total, each
    /// value capped at the largest team need, to the teams' total need.
    fn slack(&self, problem: &impl ExtRows, members: &[u32]) -> f64 {
        let mut least = f64::INFINITY;
        let m = self.cols.len();
        for (j, &c) in self.cols.iter().enumerate() {
            let cap = (0..self.k)
                .map(|t| self.need[t * m + j])
                .fold(0.0, f64::max);
            let total: f64 = members
                .iter()
                .map(|&m| problem.ext_row(m as usize)[c].min(cap))
                .sum();
            least = least.min(total / self.total[j].max(1e-300));
        }
        least
    }

    /// The members' values in the checked columns, row after row.
    fn gather(&self, problem: &impl ExtRows, members: &[u32], scratch: &mut TeamScratch) {
        scratch.vals.clear();
        for &m in members {
            let row = problem.ext_row(m as usize);
            scratch.vals.extend(self.cols.iter().map(|&c| row[c]));
        }
        scratch.assignment.clear();
        scratch.assignment.resize(members.len(), 0);
    }

    /// Relative gain of a member's values `v` for a team with deficits `def`.
    #[inline]
    fn gain(&self, t: usize, v: &[f64], def: &[f64]) -> f64 {
        let m = self.cols.len();
        let inv = &self.inv_need[t * m..(t + 1) * m];
        let mut g = 0.0;
        for j in 0..m {
            let d = def[j];
            if d > CAP_TOL {
                g += less(v[j], d) * inv[j];
            }
        }
        g
    }

    /// Starts the deficits at the teams' requirements.
    fn reset_deficit(&self, scratch: &mut TeamScratch) {
        scratch.deficit.clear();
        scratch.deficit.extend_from_slice(&self.need);
    }

    /// Adds member `i`'s values to team `t` (deficits only fall).
    #[inline]
    fn give(&self, i: usize, t: usize, scratch: &mut TeamScratch) {
        let m = self.cols.len();
        for j in 0..m {
            let d = &mut scratch.deficit[t * m + j];
            *d = (*d - scratch.vals[i * m + j]).max(0.0);
        }
    }

    /// The team member `i` helps most, if any.
    fn best_team(&self, i: usize, scratch: &TeamScratch) -> Option<usize> {
        let m = self.cols.len();
        let v = &scratch.vals[i * m..(i + 1) * m];
        let mut best: Option<(usize, f64)> = None;
        for t in 0..self.k {
            let g = self.gain(t, v, &scratch.deficit[t * m..(t + 1) * m]);
            if g > 1e-12 && best.is_none_or(|(_, b)| g > b) {
                best = Some((t, g));
            }
        }
        best.map(|(t, _)| t)
    }

    /// A candidate's usefulness: its values in the checked columns, each capped
    /// at the teams' total need, relative to that total.
    fn usefulness(&self, row: &[f64]) -> f64 {
        let mut useful = 0.0;
        for (j, &c) in self.cols.iter().enumerate() {
            useful += row[c].min(self.total[j]) * self.inv_total[j];
        }
        useful
    }

    /// Every candidate's place in the order of decreasing usefulness, ties by
    /// index (built once per problem).
    fn ranks(&self, problem: &impl ExtRows) -> &[u32] {
        self.ranks.get_or_init(|| {
            // Sort keys: a usefulness is a sum of non-negative terms (`+ 0.0`
            // turns an empty sum's -0.0 into 0.0), so its bits order like its
            // value; the complement sorts the most useful first.
            let mut keys: Vec<(u64, u32)> = (0..problem.candidates() as u32)
                .map(|i| {
                    let useful = self.usefulness(problem.ext_row(i as usize)) + 0.0f64;
                    (u64::MAX - useful.to_bits(), i)
                })
                .collect();
            keys.sort_unstable();
            let mut ranks = vec![0u32; keys.len()];
            for (r, &(_, i)) in keys.iter().enumerate() {
                ranks[i as usize] = r as u32;
            }
            ranks
        })
    }

    /// Members (sorted candidate indices) ordered by decreasing usefulness
    /// (relative to the total requirement), ties by position: by their ranks
    /// among all candidates, the same order.
    fn order_members(&self, problem: &impl ExtRows, members: &[u32], scratch: &mut TeamScratch) {
        let ranks = self.ranks(problem);
        scratch.keys.clear();
        scratch.keys.extend(
            members
                .iter()
                .enumerate()
                .map(|(p, &m)| (u64::from(ranks[m as usize]) << 32) | p as u64),
        );
        scratch.keys.sort_unstable();
        scratch.order.clear();
        scratch.order.extend(
            scratch
                .keys
                .iter()
                .map(|&k| (k & u64::from(u32::MAX)) as usize),
        );
    }

    /// The greedy assignment of `members` into `scratch.assignment` (and its
    /// deficits).
    fn greedy(&self, problem: &impl ExtRows, members: &[u32], scratch: &mut TeamScratch) {
        self.order_members(problem, members, scratch);
        self.reset_deficit(scratch);
        let order = std::mem::take(&mut scratch.order);
        let mut idle = std::mem::take(&mut scratch.idle);
        idle.clear();
        for &i in &order {
            match self.best_team(i, scratch) {
                Some(t) => {
                    scratch.assignment[i] = t as u16;
                    self.give(i, t, scratch);
                }
                None => idle.push(i),
            }
        }
        // Members that help no team go to the team with the largest relative
        // deficit.
        for &i in &idle {
            let t = self.neediest_team(|at| scratch.deficit[at]);
            scratch.assignment[i] = t as u16;
        }
        scratch.order = order;
        scratch.idle = idle;
    }

    /// The team of largest relative deficit (`deficit(t * m + j)`, at least
    /// 0, over the teams' total need per column), ties to the first: where a
    /// member that adds to no team goes (it helps there if anywhere, e.g. for
    /// `different` constraints).
    fn neediest_team(&self, deficit: impl Fn(usize) -> f64) -> usize {
        let m = self.cols.len();
        let rel = |t: usize| -> f64 {
            (0..m)
                .map(|j| deficit(t * m + j) / self.total[j].max(1e-300))
                .sum()
        };
        (0..self.k)
            .max_by(|&a, &b| rel(a).total_cmp(&rel(b)).then(b.cmp(&a)))
            .unwrap_or(0)
    }

    /// Takes a member's extended row `row` off team `t`'s balance.
    fn charge(&self, t: u16, row: &[f64], balance: &mut [f64]) {
        let m = self.cols.len();
        for (j, &c) in self.cols.iter().enumerate() {
            balance[t as usize * m + j] -= row[c];
        }
    }

    /// Gives a member's extended row `row` back to team `t`'s balance.
    fn uncharge(&self, t: u16, row: &[f64], balance: &mut [f64]) {
        let m = self.cols.len();
        for (j, &c) in self.cols.iter().enumerate() {
            balance[t as usize * m + j] += row[c];
        }
    }

    /// Local search from the scratch's assignment (sums only, no `different`
    /// constraint): while some team is short, the move of one member to another
    /// team, or else the swap of two members of different teams, that lowers the
    /// total relative deficit most (`sum_t sum_j max(0, req_tj - sum_tj) /
    /// total_j`), at most [`IMPROVE_MOVES`] of them. True when every team is
    /// covered (the assignment and the deficits in the scratch then say so);
    /// false says nothing (the exact search decides). O(members x teams x
    /// columns) a move, O(members^2 x columns) a swap round.
    fn improve(&self, scratch: &mut TeamScratch) -> bool {
        let (m, k) = (self.cols.len(), self.k);
        let n = scratch.assignment.len();
        let mut sums = vec![0.0; k * m];
        for i in 0..n {
            let t = scratch.assignment[i] as usize;
            for j in 0..m {
                sums[t * m + j] += scratch.vals[i * m + j];
            }
        }
        for _ in 0..IMPROVE_MOVES {
            if self.sums_cover(&sums) {
                break;
            }
            let Some((i, t, partner)) = self.best_change(&sums, scratch) else {
                return false;
            };
            let u = scratch.assignment[i] as usize;
            self.shift(&mut sums, &scratch.vals[i * m..(i + 1) * m], u, t);
            scratch.assignment[i] = t as u16;
            if let Some(o) = partner {
                self.shift(&mut sums, &scratch.vals[o * m..(o + 1) * m], t, u);
                scratch.assignment[o] = u as u16;
            }
        }
        if !self.sums_cover(&sums) {
            return false;
        }
        for t in 0..k {
            for j in 0..m {
                scratch.deficit[t * m + j] = (self.need[t * m + j] - sums[t * m + j]).max(0.0);
            }
        }
        true
    }

    /// Every team's `sums` (team `t`, checked column `j` at `t * m + j`) cover
    /// its need.
    fn sums_cover(&self, sums: &[f64]) -> bool {
        let m = self.cols.len();
        (0..self.k).all(|t| (0..m).all(|j| sums[t * m + j] >= self.need[t * m + j] - CAP_TOL))
    }

    /// Team `t`'s relative deficit with `delta(j)` added to its sums.
    fn short(&self, sums: &[f64], t: usize, delta: impl Fn(usize) -> f64) -> f64 {
        let m = self.cols.len();
        (0..m)
            .map(|j| (self.need[t * m + j] - sums[t * m + j] - delta(j)).max(0.0) / self.total[j])
            .sum()
    }

    /// Moves the checked values `vals` of one member from team `from`'s sums to
    /// team `to`'s.
    fn shift(&self, sums: &mut [f64], vals: &[f64], from: usize, to: usize) {
        let m = self.cols.len();
        for (j, &x) in vals.iter().enumerate() {
            sums[from * m + j] -= x;
            sums[to * m + j] += x;
        }
    }

    /// The move of one member to another team that lowers the total relative
    /// deficit most, or else the best such swap of two members of different
    /// teams: `(member, its new team, the partner of a swap)`.
    fn best_change(
        &self,
        sums: &[f64],
        scratch: &TeamScratch,
    ) -> Option<(usize, usize, Option<usize>)> {
        let (m, k) = (self.cols.len(), self.k);
        let n = scratch.assignment.len();
        let zero = |_: usize| 0.0;
        let now: Vec<f64> = (0..k).map(|t| self.short(sums, t, zero)).collect();
        let v = |i: usize, j: usize| scratch.vals[i * m + j];
        // (change, member, team, partner)
        let mut best: Option<(f64, usize, usize, Option<usize>)> = None;
        let consider = |best: &mut Option<_>, d: f64, i, t, o| {
            if d < -1e-12 && best.is_none_or(|b: (f64, usize, usize, Option<usize>)| d < b.0) {
                *best = Some((d, i, t, o));
            }
        };
        for i in 0..n {
            let u = scratch.assignment[i] as usize;
            let out = self.short(sums, u, |j| -v(i, j)) - now[u];
            for t in (0..k).filter(|&t| t != u && now[t] > 0.0) {
                let d = out + self.short(sums, t, |j| v(i, j)) - now[t];
                consider(&mut best, d, i, t, None);
            }
        }
        if best.is_none() {
            for i in 0..n {
                let u = scratch.assignment[i] as usize;
                for o in (i + 1)..n {
                    let t = scratch.assignment[o] as usize;
                    if t == u || (now[u] <= 0.0 && now[t] <= 0.0) {
                        continue;
                    }
                    let du = self.short(sums, u, |j| v(o, j) - v(i, j)) - now[u];
                    let dt = self.short(sums, t, |j| v(i, j) - v(o, j)) - now[t];
                    consider(&mut best, du + dt, i, t, Some(o));
                }
            }
        }
        best.map(|(_, i, t, o)| (i, t, o))
    }

    fn has_different(&self) -> bool {
        !self.different.is_empty()
    }

    /// Whether the assignment in the scratch covers every team (sums from the
    /// deficits, `different` constraints from the teams' members).
    fn covers(&self, problem: &impl ExtRows, members: &[u32], scratch: &mut TeamScratch) -> bool {
        scratch.deficit.iter().all(|&d| d <= CAP_TOL)
            && self.different_ok(problem, members, scratch)
    }

    /// Every team's `different` constraints under the scratch's assignment.
    fn different_ok(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        scratch: &mut TeamScratch,
    ) -> bool {
        (0..self.k).all(|t| {
            self.different
                .iter()
                .all(|d| self.different_met(problem, members, t, *d, scratch))
        })
    }

    fn different_met(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        t: usize,
        d: Different,
        scratch: &mut TeamScratch,
    ) -> bool {
        let req = self.requirement(t);
        let (rs, ra) = (req[d.s], req[d.a]);
        let (mut s_only, mut a_only) = (0.0, 0.0);
        scratch.both.clear();
        for (i, &mb) in members.iter().enumerate() {
            if scratch.assignment[i] as usize != t {
                continue;
            }
            let row = problem.ext_row(mb as usize);
            match (row[d.s] > 0.0, row[d.a] > 0.0) {
                (true, true) => scratch.both.push((row[d.s], row[d.a])),
                (true, false) => s_only += row[d.s],
                (false, true) => a_only += row[d.a],
                (false, false) => {}
            }
        }
        can_split(rs - s_only, ra - a_only, &mut scratch.both)
    }

    /// True when the assignment `teams` (one per member, in `members` order) makes
    /// every team cover its sub-task, constraints included: the check of a witness.
    pub fn verify(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        teams: &[u16],
        scratch: &mut TeamScratch,
    ) -> bool {
        if members.is_empty()
            || teams.len() != members.len()
            || teams.iter().any(|&t| t as usize >= self.k)
        {
            return false;
        }
        scratch.assignment.clear();
        scratch.assignment.extend_from_slice(teams);
        self.satisfaction(problem, members, scratch) == (1.0, 1.0)
    }

    /// `(sat_T, sat_C)` under the scratch's assignment: met positive (team,
    /// capability) pairs over all positive pairs, and met (team, constraint) pairs
    /// over all pairs.
    fn satisfaction(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        scratch: &mut TeamScratch,
    ) -> (f64, f64) {
        let ew = self.ew;
        let mut sums = std::mem::take(&mut scratch.team_sums);
        sums.clear();
        sums.resize(self.k * ew, 0.0);
        for (i, &mb) in members.iter().enumerate() {
            let t = scratch.assignment[i] as usize;
            for (s, v) in sums[t * ew..(t + 1) * ew]
                .iter_mut()
                .zip(problem.ext_row(mb as usize))
            {
                *s += v;
            }
        }
        let (mut pairs, mut met) = (0usize, 0usize);
        let (mut cons, mut cons_met) = (0usize, 0usize);
        for t in 0..self.k {
            let req = self.requirement(t);
            let got = &sums[t * ew..(t + 1) * ew];
            for c in 0..self.dims {
                if req[c] > 0.0 {
                    pairs += 1;
                    met += usize::from(got[c] >= req[c] - CAP_TOL);
                }
            }
            for s in &self.same {
                cons += 1;
                let ok = got[s.col] >= req[s.col] - CAP_TOL
                    && got[s.col + 1] >= req[s.col + 1] - CAP_TOL;
                cons_met += usize::from(ok);
            }
            for d in &self.different {
                cons += 1;
                cons_met += usize::from(self.different_met(problem, members, t, *d, scratch));
            }
        }
        scratch.team_sums = sums;
        let sat_t = if pairs == 0 {
            1.0
        } else {
            met as f64 / pairs as f64
        };
        let sat_c = if cons == 0 {
            1.0
        } else {
            cons_met as f64 / cons as f64
        };
        (sat_t, sat_c)
    }

    /// The exact search (see the module docs); on success the assignment is in
    /// the scratch.
    fn search(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        scratch: &mut TeamScratch,
        budget: u64,
    ) -> Option<bool> {
        let m = self.cols.len();
        self.order_members(problem, members, scratch);
        let n = scratch.order.len();
        // Per column, the members' values in search order, their suffix sums
        // and the suffix counts of carriers (values above 0).
        scratch.by_col.clear();
        scratch.by_col.resize(m * n, 0.0);
        scratch.suffix.clear();
        scratch.suffix.resize((n + 1) * m, 0.0);
        scratch.carriers.clear();
        scratch.carriers.resize((n + 1) * m, 0);
        for p in (0..n).rev() {
            let i = scratch.order[p];
            for j in 0..m {
                let v = scratch.vals[i * m + j];
                scratch.by_col[j * n + p] = v;
                scratch.suffix[p * m + j] = scratch.suffix[(p + 1) * m + j] + v;
                scratch.carriers[p * m + j] =
                    scratch.carriers[(p + 1) * m + j] + u32::from(v > 0.0);
            }
        }
        self.reset_deficit(scratch);
        // One frame per depth: the deficits on entry and the teams to try.
        scratch.saved.clear();
        scratch.saved.resize(n * scratch.deficit.len(), 0.0);
        scratch.tries.clear();
        scratch.tries.resize(n * self.k, (0, 0.0));
        scratch.failed.clear();
        let mut nodes = 0u64;
        let found = self.dfs(problem, members, 0, scratch, &mut nodes, budget);
        scratch.stats.nodes += nodes;
        if nodes > budget {
            scratch.stats.gave_up += 1;
        }
        found
    }

    /// Whether the members from search position `p` on can still cover the
    /// deficits, column by column: their total against the teams' total deficit;
    /// then, as the deficits shrink, their values capped at the largest deficit
    /// (a member gives a team at most what it still lacks) and the number of
    /// members carrying the column against the number of teams still short in it.
    fn bound_ok(&self, p: usize, scratch: &TeamScratch) -> bool {
        let m = self.cols.len();
        let n = scratch.order.len();
        // Every column's totals and carrier counts first, then the capped
        // sums of the columns two or more teams are short in (the bound is
        // their conjunction, so the order does not change it).
        for j in 0..m {
            let (need, _, short) = self.column_deficit(j, scratch);
            if need <= CAP_TOL {
                continue;
            }
            if need > scratch.suffix[p * m + j] + CAP_TOL {
                return false;
            }
            if short <= 1 {
                // One short team: the capped sum is at least min(total, need).
                continue;
            }
            if short > scratch.carriers[p * m + j] as usize {
                return false;
            }
        }
        (0..m).all(|j| {
            let (need, largest, short) = self.column_deficit(j, scratch);
            if need <= CAP_TOL || short <= 1 {
                return true;
            }
            // A value of 0 adds 0 to the capped sum (values are not negative).
            let capped: f64 = scratch.by_col[j * n + p..(j + 1) * n]
                .iter()
                .fold(0.0, |s, &v| s + v.min(largest));
            need <= capped + CAP_TOL
        })
    }

    /// Column `j`'s teams' total deficit, largest deficit and number of
    /// teams short in it.
    #[inline]
    fn column_deficit(&self, j: usize, scratch: &TeamScratch) -> (f64, f64, usize) {
        let m = self.cols.len();
        let (mut need, mut largest, mut short) = (0.0f64, 0.0f64, 0usize);
        for t in 0..self.k {
            let d = scratch.deficit[t * m + j];
            need += d;
            largest = largest.max(d);
            short += usize::from(d > CAP_TOL);
        }
        (need, largest, short)
    }

    /// One level of the search: member `scratch.order[p]`. `None` when the budget
    /// ran out. Its frame (the deficits on entry, the teams to try) is depth
    /// `p`'s of the scratch, so a node allocates nothing but a failed state.
    fn dfs(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        p: usize,
        scratch: &mut TeamScratch,
        nodes: &mut u64,
        budget: u64,
    ) -> Option<bool> {
        *nodes += 1;
        if *nodes > budget {
            return None;
        }
        let diff = self.has_different();
        if let Some(settled) = self.settled(problem, members, p, scratch) {
            return Some(settled);
        }
        if !diff {
            self.state_key(p, scratch);
            if scratch.failed.contains(scratch.key.as_slice()) {
                return Some(false);
            }
        }
        let (m, w, k) = (self.cols.len(), scratch.deficit.len(), self.k);
        let i = scratch.order[p];
        let count = self.tries(i, p, scratch);
        let frame = p * w..(p + 1) * w;
        scratch.saved[frame.clone()].copy_from_slice(&scratch.deficit);
        let before = scratch.assignment[i];
        for a in 0..count {
            let t = scratch.tries[p * k + a].0;
            // Teams with the same deficits (and requirement) are interchangeable.
            // The rest of the search depends on the deficits alone.
            let saved = &scratch.saved[frame.clone()];
            let team = |t: usize| &saved[t * m..(t + 1) * m];
            if !diff && (0..a).any(|b| team(scratch.tries[p * k + b].0) == team(t)) {
                continue;
            }
            scratch.assignment[i] = t as u16;
            self.give(i, t, scratch);
            if self.dfs(problem, members, p + 1, scratch, nodes, budget)? {
                return Some(true);
            }
            let (deficit, saved) = (&mut scratch.deficit, &scratch.saved);
            deficit.copy_from_slice(&saved[frame.clone()]);
        }
        // A member that helps no team: its place does not matter for the sums.
        if count == 0 && self.dfs(problem, members, p + 1, scratch, nodes, budget)? {
            return Some(true);
        }
        scratch.assignment[i] = before;
        if !diff {
            // The deficits are those on entry again.
            self.state_key(p, scratch);
            scratch.failed.insert(scratch.key.clone());
        }
        Some(false)
    }

    /// The search state at depth `p` (its position and the deficits) into the
    /// scratch's key.
    fn state_key(&self, p: usize, scratch: &mut TeamScratch) {
        scratch.key.clear();
        scratch.key.push(p as u64);
        let bits = scratch.deficit.iter().map(|d| d.to_bits());
        scratch.key.extend(bits);
    }

    /// The search's answer at depth `p` when the node decides it: covered
    /// (with the `different` constraints), or out of members, or cut by the bound.
    fn settled(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        p: usize,
        scratch: &mut TeamScratch,
    ) -> Option<bool> {
        if scratch.deficit.iter().all(|&d| d <= CAP_TOL)
            && (!self.has_different() || self.different_ok(problem, members, scratch))
        {
            return Some(true);
        }
        if p == scratch.order.len() || !self.bound_ok(p, scratch) {
            return Some(false);
        }
        None
    }

    /// The teams to try member `i` in at depth `p`, most helped first (ties by
    /// team): those it helps, or every team with `different` constraints.
    /// They go to depth `p`'s frame of the scratch; their number.
    fn tries(&self, i: usize, p: usize, scratch: &mut TeamScratch) -> usize {
        let (m, k) = (self.cols.len(), self.k);
        let diff = self.has_different();
        let v = &scratch.vals[i * m..(i + 1) * m];
        let mut count = 0;
        for t in 0..k {
            let g = self.gain(t, v, &scratch.deficit[t * m..(t + 1) * m]);
            if diff || g > 1e-12 {
                scratch.tries[p * k + count] = (t, g);
                count += 1;
            }
        }
        let frame = &mut scratch.tries[p * k..p * k + count];
        frame.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        count
    }
}

/// The lesser of two values that are not NaN (`f64::min` without its NaN
/// handling: the same value, fewer instructions on the hottest loops).
#[inline]
fn less(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Every team's requirement over the extended columns (team `t` at
/// `t * ew..`: its sub-task's capabilities, then per `same` constraint, at its
/// column of `same_cols`, the amounts it asks of both kinds), which capability
/// columns a `same` constraint implies, and the constraints as the teams see them.
fn requirements(
    task: &Task,
    ew: usize,
    same_cols: &[usize],
) -> (Vec<f64>, Vec<bool>, Vec<Same>, Vec<Different>) {
    let r = task.subtasks[0].sensing.len();
    let k = task.subtasks.len();
    let mut req = vec![0.0; k * ew];
    let mut same = Vec::new();
    let mut different = Vec::new();
    let mut implied = vec![false; ew];
    for (t, st) in task.subtasks.iter().enumerate() {
        let row = &mut req[t * ew..(t + 1) * ew];
        for (c, v) in st.sensing.iter().chain(&st.actuating).enumerate() {
            row[c] = *v;
        }
        let mut next_same = same_cols.iter();
        for lc in &task.locational_constraints {
            let (s, a) = (lc.sensor, r + lc.actuator);
            match lc.relation {
                Relation::Same => {
                    if let Some(&col) = next_same.next() {
                        row[col] = row[s];
                        row[col + 1] = row[a];
                        implied[s] = true;
                        implied[a] = true;
                        if t == 0 {
                            same.push(Same { col });
                        }
                    }
                }
                Relation::Different => {
                    if t == 0 {
                        different.push(Different { s, a });
                    }
                }
            }
        }
    }
    (req, implied, same, different)
}

/// A coalition being built team by team (the scaled QMOPSO's repair and trim in
/// coverage `subtasks`): every member has a team, and every team's sums are kept,
/// so a coalition whose teams all cover their requirements is feasible by
/// construction (the teams are the witness), with no search. Sums only; problems
/// with `different` constraints use the general check.
#[derive(Debug, Default, Clone)]
pub struct TeamState {
    /// `(member, team)`, sorted by member.
    pub members: Vec<(u32, u16)>,
    /// Deficit of team `t` in checked column `j`: `deficit[t * m + j]` (>= 0 means
    /// still missing; may go negative: the slack).
    balance: Vec<f64>,
}

impl TeamState {
    /// The teams' deficits per checked column (negative: slack), for a later
    /// [`Teams::start_from`] with these members and teams.
    pub fn balance(&self) -> &Vec<f64> {
        &self.balance
    }
}

impl Teams {
    /// Number of checked columns.
    fn width(&self) -> usize {
        self.cols.len()
    }

    /// Starts `state` from `members` (sorted) with the greedy assignment.
    pub fn start(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        state: &mut TeamState,
        scratch: &mut TeamScratch,
    ) {
        self.gather(problem, members, scratch);
        self.greedy(problem, members, scratch);
        let m = self.width();
        state.members.clear();
        state.balance.clear();
        state.balance.extend_from_slice(&self.need);
        for (i, &mb) in members.iter().enumerate() {
            let t = scratch.assignment[i];
            state.members.push((mb, t));
            for j in 0..m {
                state.balance[t as usize * m + j] -= scratch.vals[i * m + j];
            }
        }
    }

    /// Starts `state` from `members` (sorted): those also in `known` (sorted
    /// members, their teams and the balance they leave, from
    /// [`TeamState::balance`]) keep their team there, the others join, most
    /// useful first, the team they add most to (relative to its deficits; one
    /// that adds to none joins the team of largest relative deficit, as in the
    /// greedy assignment). The balance starts from `known`'s, less the members
    /// of `known` that are not in `members` (about a tenth of them in a swarm
    /// at 10,000 robots); an empty balance is computed afresh.
    pub fn start_from(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        known: (&[u32], &[u16], &[f64]),
        state: &mut TeamState,
        scratch: &mut TeamScratch,
    ) {
        let (known, known_teams, known_balance) = known;
        let fresh = known_balance.len() != self.need.len();
        state.members.clear();
        state.balance.clear();
        state
            .balance
            .extend_from_slice(if fresh { &self.need } else { known_balance });
        let mut rest = std::mem::take(&mut scratch.rest);
        rest.clear();
        // Both sorted: one walk through `known` (most members are in it).
        let mut at = 0;
        for &mb in members {
            while at < known.len() && known[at] < mb {
                if !fresh {
                    self.uncharge(
                        known_teams[at],
                        problem.ext_row(known[at] as usize),
                        &mut state.balance,
                    );
                }
                at += 1;
            }
            if at < known.len() && known[at] == mb {
                let t = known_teams[at];
                state.members.push((mb, t));
                if fresh {
                    self.charge(t, problem.ext_row(mb as usize), &mut state.balance);
                }
                at += 1;
            } else {
                rest.push(mb);
            }
        }
        if !fresh {
            for (&mb, &t) in known[at..].iter().zip(&known_teams[at..]) {
                self.uncharge(t, problem.ext_row(mb as usize), &mut state.balance);
            }
        }
        self.join_greedily(problem, &rest, state, scratch);
        scratch.rest = rest;
    }

    /// Adds `rest` to `state`, most useful first, each to the team it adds most
    /// to (one that adds to none to the team of largest relative deficit).
    fn join_greedily(
        &self,
        problem: &impl ExtRows,
        rest: &[u32],
        state: &mut TeamState,
        scratch: &mut TeamScratch,
    ) {
        self.order_members(problem, rest, scratch);
        let order = std::mem::take(&mut scratch.order);
        for &p in &order {
            let mb = rest[p];
            let row = problem.ext_row(mb as usize);
            let (t, gain) = self.best_for(row, state);
            let t = if gain > 1e-12 {
                t
            } else {
                self.neediest_team(|at| state.balance[at].max(0.0)) as u16
            };
            self.add(mb, t, row, state);
        }
        scratch.order = order;
    }

    /// Starts `state` from `members` (sorted) with the known assignment `teams`
    /// (one per member).
    pub fn start_with(
        &self,
        problem: &impl ExtRows,
        members: &[u32],
        teams: &[u16],
        state: &mut TeamState,
    ) {
        state.members.clear();
        state.balance.clear();
        state.balance.extend_from_slice(&self.need);
        for (&mb, &t) in members.iter().zip(teams) {
            state.members.push((mb, t));
            self.charge(t, problem.ext_row(mb as usize), &mut state.balance);
        }
    }

    /// The teams whose requirement alone is not covered by the extended sums `sums`
    /// (e.g. of every candidate): those sub-tasks nobody can staff.
    pub fn uncoverable(&self, sums: &[f64]) -> Vec<usize> {
        (0..self.k)
            .filter(|&t| {
                self.cols
                    .iter()
                    .any(|&c| sums[c] < self.req[t * self.ew + c] - CAP_TOL)
            })
            .collect()
    }

    /// True when team `t` covers its requirement in `state`.
    pub fn team_covered(&self, t: usize, state: &TeamState) -> bool {
        let m = self.width();
        state.balance[t * m..(t + 1) * m]
            .iter()
            .all(|&b| b <= CAP_TOL)
    }

    /// True when every team covers its requirement in `state`.
    pub fn all_covered(&self, state: &TeamState) -> bool {
        state.balance.iter().all(|&b| b <= CAP_TOL)
    }

    /// The best team for a new member with extended row `row`: the largest gain
    /// relative to the teams' remaining deficits (0 when it helps none).
    pub fn best_for(&self, row: &[f64], state: &TeamState) -> (u16, f64) {
        let m = self.width();
        let mut best = (0u16, 0.0);
        for t in 0..self.k {
            let balance = &state.balance[t * m..(t + 1) * m];
            let inv = &self.inv_need[t * m..(t + 1) * m];
            let mut g = 0.0;
            // A covered column adds exactly 0 (rows are not negative): the
            // same sum as skipping it, without a branch on every column.
            for ((&c, &d), &w) in self.cols.iter().zip(balance).zip(inv) {
                let d = if d > CAP_TOL { d } else { 0.0 };
                g += less(row[c], d) * w;
            }
            if g > best.1 {
                best = (t as u16, g);
            }
        }
        best
    }

    /// Adds `member` (not yet in) to team `t`.
    pub fn add(&self, member: u32, t: u16, row: &[f64], state: &mut TeamState) {
        let at = state
            .members
            .binary_search_by_key(&member, |x| x.0)
            .unwrap_or_else(|e| e);
        state.members.insert(at, (member, t));
        self.charge(t, row, &mut state.balance);
    }

    /// True when team `t` still covers its requirement without a member of
    /// extended row `row`.
    pub fn is_spare(&self, t: u16, row: &[f64], state: &TeamState) -> bool {
        let (t, m) = (t as usize, self.width());
        let balance = &state.balance[t * m..(t + 1) * m];
        // Every column, without an early exit (one unpredictable branch per
        // column otherwise).
        self.cols.iter().zip(balance).fold(true, |ok, (&c, &b)| {
            ok & ((row[c] <= CAP_TOL) | (b + row[c] <= CAP_TOL))
        })
    }

    /// Removes `member` if its team still covers its requirement without it;
    /// true when removed.
    pub fn remove_if_spare(&self, member: u32, row: &[f64], state: &mut TeamState) -> bool {
        let Ok(at) = state.members.binary_search_by_key(&member, |x| x.0) else {
            return false;
        };
        let t = state.members[at].1;
        let spare = self.is_spare(t, row, state);
        if spare {
            state.members.remove(at);
            self.uncharge(t, row, &mut state.balance);
        }
        spare
    }

    /// The teams' total remaining deficit per extended column (0 elsewhere), for
    /// steering a repair.
    pub fn shortfall(&self, state: &TeamState, out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        let m = self.width();
        for t in 0..self.k {
            for (j, &c) in self.cols.iter().enumerate() {
                out[c] += state.balance[t * m + j].max(0.0);
            }
        }
    }

    /// True when the problem has `different` constraints (the team state cannot
    /// decide those).
    pub fn has_different_constraints(&self) -> bool {
        self.has_different()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{Coverage, LocationalConstraint, Robot};
    use crate::core::problem::{FeasibilityWeights, Problem, Scratch};

    fn robot(id: &str, s: [f64; 2], a: [f64; 2]) -> Robot {
        Robot {
            position: [1.0, 0.0, 0.0],
            ..Robot::for_tests(id, &s, &a)
        }
    }

    fn task(subs: &[([f64; 2], [f64; 2])], lc: Vec<LocationalConstraint>, cov: Coverage) -> Task {
        let names: Vec<String> = (1..=subs.len()).map(|k| format!("sub{k}")).collect();
        let subs: Vec<(&str, &[f64], &[f64])> = (names.iter().zip(subs))
            .map(|(n, (s, a))| (n.as_str(), &s[..], &a[..]))
            .collect();
        Task {
            locational_constraints: lc,
            coverage: cov,
            ..Task::for_tests(&subs)
        }
    }

    fn problem(robots: &[Robot], t: &Task) -> Problem {
        let idx: Vec<usize> = (0..robots.len()).collect();
        Problem::new(robots, &idx, t, FeasibilityWeights::default())
    }

    /// Whether the count conditions refute `members` of `p`.
    fn counted_out(p: &Problem, members: &[u32], sc: &mut Scratch) -> bool {
        let rules = p.team_rules().expect("teams");
        rules.gather(p, members, sc.teams_mut());
        rules.counted_out(members.len(), sc.teams_mut())
    }

    /// What the exact search (no count conditions) says of `members`:
    /// `Some(true)` staffed, `Some(false)` proven unstaffable (by the search or
    /// by a relaxation's), `None` when every search gave up within
    /// [`SEARCH_BUDGET`] (never counted as either).
    fn searched(p: &Problem, members: &[u32], sc: &mut Scratch) -> Option<bool> {
        let rules = p.team_rules().expect("teams");
        rules.gather(p, members, sc.teams_mut());
        let found = rules.search(p, members, sc.teams_mut(), SEARCH_BUDGET);
        let mut refuted = || {
            rules.relaxed.iter().any(|r| {
                r.gather(p, members, sc.teams_mut());
                r.search(p, members, sc.teams_mut(), SEARCH_BUDGET) == Some(false)
            })
        };
        found.or_else(|| refuted().then_some(false))
    }

    /// What the aggregate sums let pass and no assignment staffs: one member
    /// for two teams (the count), a value beyond one team's need counted for
    /// another (the capped sums); a set that can be staffed is not refuted.
    #[test]
    fn count_conditions_refute_sets_the_aggregate_lets_pass() {
        let none = [0.0, 0.0];
        let robots = vec![
            robot("both", [2.0, 2.0], none),
            robot("big", [4.0, 0.0], none),
            robot("small", [0.5, 0.0], none),
            robot("two", [2.0, 0.0], none),
        ];
        let mut sc = Scratch::default();
        // sub1 needs kind 0, sub2 kind 1: `both` covers the sum alone.
        let split = task(
            &[([2.0, 0.0], none), ([0.0, 2.0], none)],
            vec![],
            Coverage::Subtasks,
        );
        let p = problem(&robots, &split);
        assert!(counted_out(&p, &[0], &mut sc));
        assert_eq!(searched(&p, &[0], &mut sc), Some(false));
        // Both need 2 of kind 0: `big` and `small` sum to 4.5 >= 4.
        let same = task(
            &[([2.0, 0.0], none), ([2.0, 0.0], none)],
            vec![],
            Coverage::Subtasks,
        );
        let p = problem(&robots, &same);
        assert!(counted_out(&p, &[1, 2], &mut sc));
        assert_eq!(searched(&p, &[1, 2], &mut sc), Some(false));
        assert!(!counted_out(&p, &[1, 3], &mut sc));
        assert_eq!(searched(&p, &[1, 3], &mut sc), Some(true));
    }

    /// On generated fleets, no set the conditions refute can be staffed (by
    /// the exact search alone), and they refute some that the aggregate sums
    /// let pass.
    #[test]
    fn count_conditions_never_refute_a_staffable_set() {
        use rand::{Rng, SeedableRng};
        let mut refuted = 0;
        for seed in 1..=3 {
            let mut g = crate::core::generate::generate(200, seed, 3);
            g.task.coverage = Coverage::Subtasks;
            let p = problem(&g.robots, &g.task);
            let rules = p.team_rules().expect("teams");
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let mut sc = Scratch::default();
            for _ in 0..400 {
                let size = rng.gen_range(2..12);
                let mut members: Vec<u32> = (0..size)
                    .map(|_| rng.gen_range(0..p.len() as u32))
                    .collect();
                members.sort_unstable();
                members.dedup();
                let mut sums = vec![0.0; p.ext_requirement().len()];
                for &m in &members {
                    for (s, r) in sums.iter_mut().zip(p.ext_row(m as usize)) {
                        *s += r;
                    }
                }
                if !rules.aggregate_ok(&sums) || !counted_out(&p, &members, &mut sc) {
                    continue;
                }
                refuted += 1;
                assert_eq!(
                    searched(&p, &members, &mut sc),
                    Some(false),
                    "seed {seed}: {members:?} refuted but not proven unstaffable"
                );
            }
        }
        assert!(refuted > 0, "no set refuted");
    }

    /// Brute force over every assignment: the definition of the `subtasks` mode.
    fn brute(robots: &[Robot], t: &Task, members: &[usize]) -> bool {
        let k = t.subtasks.len();
        let n = members.len();
        if n == 0 {
            return false;
        }
        let mut code = vec![0usize; n];
        loop {
            let ok = (0..k).all(|team| {
                let ids: Vec<Robot> = members
                    .iter()
                    .zip(&code)
                    .filter(|(_, &c)| c == team)
                    .map(|(&m, _)| robots[m].clone())
                    .collect();
                let mut single = t.clone();
                single.subtasks = vec![t.subtasks[team].clone()];
                single.coverage = Coverage::Task;
                if single.subtasks[0]
                    .sensing
                    .iter()
                    .chain(&single.subtasks[0].actuating)
                    .all(|&x| x == 0.0)
                {
                    return true;
                }
                if ids.is_empty() {
                    return false;
                }
                let p = problem(&ids, &single);
                let all: Vec<u32> = (0..ids.len() as u32).collect();
                p.evaluate(&all, &mut Scratch::default()).feasible
            });
            if ok {
                return true;
            }
            let mut d = 0;
            loop {
                if d == n {
                    return false;
                }
                code[d] += 1;
                if code[d] < k {
                    break;
                }
                code[d] = 0;
                d += 1;
            }
        }
    }

    #[test]
    fn task_feasible_but_no_team_split() {
        // Two sub-tasks each needing s0 = 2; the coalition has one robot with s0 = 4.
        // Task mode: 4 >= 2 + 2, feasible. Sub-task mode: the robot serves one
        // sub-task only, the other has nobody.
        let robots = vec![robot("r0", [4.0, 0.0], [0.0, 0.0])];
        let subs = [([2.0, 0.0], [0.0, 0.0]), ([2.0, 0.0], [0.0, 0.0])];
        let mut sc = Scratch::default();
        let p = problem(&robots, &task(&subs, vec![], Coverage::Task));
        assert!(p.evaluate(&[0], &mut sc).feasible);
        let p = problem(&robots, &task(&subs, vec![], Coverage::Subtasks));
        let e = p.evaluate(&[0], &mut sc);
        assert!(!e.feasible);
        // One of the two (sub-task, s0) pairs is met under any assignment.
        assert!((e.sat_t - 0.5).abs() < 1e-12, "{e:?}");
        // Two robots of s0 = 2: one per sub-task.
        let robots = vec![
            robot("r0", [2.0, 0.0], [0.0, 0.0]),
            robot("r1", [2.0, 0.0], [0.0, 0.0]),
        ];
        let p = problem(&robots, &task(&subs, vec![], Coverage::Subtasks));
        assert!(p.evaluate(&[0, 1], &mut sc).feasible);
        let a = p.assign(&[0, 1], &mut sc).expect("feasible");
        assert_ne!(a[0], a[1]);
    }

    #[test]
    fn greedy_trap_is_found_by_the_search() {
        // sub1 needs s0 = 3; sub2 needs s0 = 2 and s1 = 1. Robots: A (s0 3, s1 1),
        // B (s0 3). Greedy gives A to sub1 (most useful first, most gain there?) or
        // not; whatever it does, the search must find A -> sub2, B -> sub1.
        let robots = vec![
            robot("a", [3.0, 1.0], [0.0, 0.0]),
            robot("b", [3.0, 0.0], [0.0, 0.0]),
        ];
        let subs = [([3.0, 0.0], [0.0, 0.0]), ([2.0, 1.0], [0.0, 0.0])];
        let p = problem(&robots, &task(&subs, vec![], Coverage::Subtasks));
        let mut sc = Scratch::default();
        let a = p.assign(&[0, 1], &mut sc).expect("feasible");
        assert_eq!(a, vec![1, 0]);
    }

    #[test]
    fn same_constraint_holds_within_each_team() {
        let same = LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: Relation::Same,
        };
        // Each sub-task needs s0 = 1 and a0 = 1 from carriers of both. r0 carries both
        // (1, 1); r1 has s0 only, r2 a0 only: r1 + r2 cover a team's sums but carry
        // neither jointly.
        let robots = vec![
            robot("r0", [1.0, 0.0], [1.0, 0.0]),
            robot("r1", [1.0, 0.0], [0.0, 0.0]),
            robot("r2", [0.0, 0.0], [1.0, 0.0]),
            robot("r3", [2.0, 0.0], [2.0, 0.0]),
        ];
        let subs = [([1.0, 0.0], [1.0, 0.0]), ([1.0, 0.0], [1.0, 0.0])];
        let t = task(&subs, vec![same], Coverage::Subtasks);
        let p = problem(&robots, &t);
        let mut sc = Scratch::default();
        assert!(!p.evaluate(&[0, 1, 2], &mut sc).feasible);
        assert!(p.evaluate(&[0, 3], &mut sc).feasible);
        let mut tt = t.clone();
        tt.coverage = Coverage::Task;
        // In task mode the carriers r0 + r3 alone suffice too, and {r0, r1, r2}
        // fails (carriers supply 1 < 2).
        let q = problem(&robots, &tt);
        assert!(q.evaluate(&[0, 3], &mut sc).feasible);
        assert!(!q.evaluate(&[0, 1, 2], &mut sc).feasible);
    }

    /// A start from known teams: the shared members keep theirs, a new member
    /// joins the team it adds to, and the balances are the teams' own sums.
    #[test]
    fn start_from_known_teams_keeps_them_and_places_the_rest() {
        // Sub-task 1 needs s0 = 2, sub-task 2 needs a0 = 2.
        let subs = [([2.0, 0.0], [0.0, 0.0]), ([0.0, 0.0], [2.0, 0.0])];
        let robots = vec![
            robot("r0", [2.0, 0.0], [0.0, 0.0]),
            robot("r1", [0.0, 0.0], [2.0, 0.0]),
            robot("r2", [2.0, 0.0], [2.0, 0.0]),
        ];
        let p = problem(&robots, &task(&subs, vec![], Coverage::Subtasks));
        let t = p.team_rules().expect("two sub-tasks");
        let mut sc = Scratch::default();
        let mut state = TeamState::default();
        // r2 is known in team 0 (where it is not needed alone): kept there, so
        // the new r1 goes to team 1, the only one it adds to.
        t.start_from(&p, &[1, 2], (&[2], &[0], &[]), &mut state, sc.teams_mut());
        assert_eq!(state.members, vec![(1, 1), (2, 0)]);
        assert!(t.all_covered(&state));
        // Sub-task 1 needs s0 = 4, sub-task 2 a0 = 1; r2 (s0 = 2) known in
        // team 0. Team 1's relative deficit is the larger, yet the new r0
        // (s0 = 2) adds only to team 0, and goes there.
        let subs = [([4.0, 0.0], [0.0, 0.0]), ([0.0, 0.0], [1.0, 0.0])];
        let robots = vec![
            robot("r0", [2.0, 0.0], [0.0, 0.0]),
            robot("r1", [0.0, 0.0], [1.0, 0.0]),
            robot("r2", [2.0, 0.0], [0.0, 0.0]),
        ];
        let p = problem(&robots, &task(&subs, vec![], Coverage::Subtasks));
        let t = p.team_rules().expect("two sub-tasks");
        t.start_from(&p, &[0, 2], (&[2], &[0], &[]), &mut state, sc.teams_mut());
        assert_eq!(state.members, vec![(0, 0), (2, 0)]);
        assert!(t.team_covered(0, &state) && !t.team_covered(1, &state));
        // On generated fleets: members kept, balances recomputed from the rows,
        // and the same from the known coalition's balance as afresh.
        for (seed, from_known) in [
            (1, false),
            (2, false),
            (3, false),
            (1, true),
            (2, true),
            (3, true),
        ] {
            let g = crate::core::generate::generate(200, seed, 3);
            let idx: Vec<usize> = (0..g.robots.len()).collect();
            let p = Problem::new(&g.robots, &idx, &g.task, FeasibilityWeights::default());
            let t = p.team_rules().expect("three sub-tasks");
            // Known members the new coalition drops: inside it and past its end.
            let known: Vec<u32> = (0..70).collect();
            let teams: Vec<u16> = (0..70).map(|i| (i % 3) as u16).collect();
            let members: Vec<u32> = (0..60).filter(|i| i % 4 != 1).collect();
            let mut before = TeamState::default();
            t.start_with(&p, &known, &teams, &mut before);
            let from: &[f64] = if from_known { before.balance() } else { &[] };
            t.start_from(
                &p,
                &members,
                (&known, &teams, from),
                &mut state,
                sc.teams_mut(),
            );
            let got: Vec<u32> = state.members.iter().map(|x| x.0).collect();
            assert_eq!(got, members, "seed {seed}");
            let m = t.width();
            let mut balance = t.need.clone();
            for &(mb, team) in &state.members {
                if (mb as usize) < known.len() {
                    assert_eq!(team, teams[mb as usize], "seed {seed}, member {mb}");
                }
                let row = p.ext_row(mb as usize);
                for (j, &c) in t.cols.iter().enumerate() {
                    balance[team as usize * m + j] -= row[c];
                }
            }
            for (a, b) in balance.iter().zip(&state.balance) {
                assert!(
                    (a - b).abs() < 1e-9,
                    "seed {seed}: {balance:?} {:?}",
                    state.balance
                );
            }
        }
    }

    #[test]
    fn matches_brute_force_on_random_cases() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut feasible = 0;
        let mut searched = 0;
        let mut improved = 0;
        for case in 0..600 {
            let n = rng.gen_range(1..7);
            let robots: Vec<Robot> = (0..n)
                .map(|i| {
                    let mut v = || f64::from(rng.gen_range(0..3u32));
                    robot(&format!("r{i}"), [v(), v()], [v(), v()])
                })
                .collect();
            let k = rng.gen_range(2..4);
            let subs: Vec<([f64; 2], [f64; 2])> = (0..k)
                .map(|_| {
                    let mut v = || f64::from(rng.gen_range(0..3u32));
                    ([v(), v()], [v(), v()])
                })
                .collect();
            let rel = if case % 3 == 0 {
                Relation::Different
            } else {
                Relation::Same
            };
            let lc = if case % 4 == 1 {
                vec![]
            } else {
                vec![LocationalConstraint {
                    sensor: 0,
                    actuator: 0,
                    relation: rel,
                }]
            };
            let t = task(&subs, lc, Coverage::Subtasks);
            if t.validate(2, 2).is_err() {
                continue;
            }
            let p = problem(&robots, &t);
            let members: Vec<u32> = (0..n as u32).collect();
            let mut sc = Scratch::default();
            let got = p.evaluate(&members, &mut sc).feasible;
            let idx: Vec<usize> = (0..n).collect();
            assert_eq!(
                got,
                brute(&robots, &t, &idx),
                "case {case}: {robots:?} {t:?}"
            );
            feasible += usize::from(got);
            searched += sc.team_stats().searched;
            improved += sc.team_stats().improved;
        }
        assert!(feasible > 50, "only {feasible} feasible cases");
        assert!(searched > 0, "the exact search never ran");
        // The local search decided some cases the greedy assignment missed.
        assert!(improved > 0, "the local search never decided a case");
    }
}
