//! Local moves on the front's coalitions, after the search.
//!
//! A coalition on the search's front is often a member or two away from a
//! cheaper one of the same time and count: the search draws members at
//! random, and the staircases' programs give the cheapest coalition of a
//! time, not of every count. So every coalition of the repository is
//! improved by moves that keep it feasible, in three passes, after a pass
//! that adds the front's corners:
//!
//! 0. **The time-count corners** ([`ladder`], coverage `subtasks`, two or
//!    more teams): for each count below the fastest coalition's, down to the
//!    fewest that can staff every team at all, the first arrival of a
//!    coalition of that many members, bisected over the arrival order with
//!    each team's fewest cover. The search leaves these out most.
//! 1. **Single-member moves** ([`moves`]), each member keeping its team:
//!    *drop* the dearest member whose team (the whole coalition in coverage
//!    `task`) still covers its requirement without it; else *swap* a member,
//!    the dearest first, for the cheapest candidate outside the coalition
//!    that costs less, arrives no later than the coalition's time and keeps
//!    the member's team covering. Then up to [`ADVANCES`] times the latest
//!    member is replaced by the cheapest earlier-arriving candidate that
//!    keeps its team covering, and the moves run again under the new time.
//! 2. **The same with the teams assigned anew** (coverage `subtasks`, two or
//!    more teams): where no move of pass 1 applies, the drop or the swap
//!    whose remaining members the exact team check ([`super::teams`], within
//!    [`SEARCH_BUDGET_INNER`] nodes) can staff: in the coverage-`subtasks`
//!    fronts measured, most coalitions next to the exact front were one swap
//!    away once two or three members changed teams. At most
//!    [`REGROUP_TRIES`] replacements per member pass the aggregate check and
//!    go to the team check, whose searches share [`REGROUP_NODES`] nodes per
//!    pass; a member set is checked once per pass; an advance that reaches a
//!    coalition the pass has already moved from stops.
//! 3. **Every team re-staffed** ([`reteam`], coverage `subtasks`): each team
//!    of each coalition replaced by the cheapest cover of its requirement by
//!    at most as many members, from the candidates arriving by the
//!    coalition's time that no other team holds (a depth-first search within
//!    [`cover::COVER_NODES`] nodes); then each two teams together, by the
//!    cheapest disjoint covers of at most as many members in all; and the
//!    moves of pass 2 once more.
//! 4. **Later and cheaper** (coverage `subtasks`, two or more teams): up to
//!    [`DELAYS`] times, a member replaced by the first candidate arriving
//!    after the coalition's time that costs less and keeps the member's team
//!    covering, then the moves of pass 2 under the new time; each result
//!    offered. This walks a count's time-cost staircase from its corner,
//!    which the other passes (none of them raises the time) leave out.
//!
//! Every move of passes 1-3 lowers the cost and raises neither the time nor
//! the count, so the result weakly dominates the coalition it starts from (a
//! corner of pass 0 and a step of pass 4 are new points); it is verified
//! as the exact algorithm's solutions are (`exact::checked`: its teams as a
//! witness in coverage `subtasks`, the evaluation in coverage `task`) and
//! offered to the repository. Without `different` constraints a team's
//! extended sums covering its requirement is exactly feasibility (see
//! [`super::exact`]), which is what the moves check.
//!
//! What it gives up: exchanges of two or more members inside one move other
//! than within one or two whole teams (a coalition whose improvement needs
//! three teams re-staffed together stays as it is); the team check's budget (a set it
//! cannot decide within it is not taken); with `different` constraints and
//! above [`POLISH_UP_TO`] candidates it does not run. What each pass adds and
//! costs is measured in `results/interior.md`.
//!
//! # References
//!
//! - E. Aarts, J. K. Lenstra (eds.), "Local Search in Combinatorial
//!   Optimization", Wiley 1997 (neighbourhoods of single exchanges).
//! - L. Paquete, T. Stützle, "A two-phase local search for the biobjective
//!   traveling salesman problem", EMO 2003 (local search from the points of a
//!   front, each kept when not dominated).
//! - P. Hansen, N. Mladenović, "Variable neighborhood search: principles and
//!   applications", European Journal of Operational Research 130(3), 2001
//!   (a larger neighbourhood where the smaller one is exhausted).
use super::archive::Archive;
use super::exact::checked;
use super::problem::{Problem, Scratch, CAP_TOL};
use super::promethee::net_flows_range_vshape;
use super::teams::SEARCH_BUDGET_INNER;
use moves::{Known, Moves};
use std::collections::HashSet;
use std::time::Instant;

mod cover;
mod ladder;
mod moves;
pub mod reteam;

/// Candidates up to which the moves run (as the staircases of
/// [`super::interior`]).
pub const POLISH_UP_TO: usize = 2_500;

/// Times each coalition is moved earlier (see the module docs).
pub const ADVANCES: usize = 32;

/// Times each coalition is moved later and cheaper (pass 4).
pub const DELAYS: usize = 16;

/// Later arrivals a move later looks at.
pub const DELAY_SCAN: usize = 200;

/// Most replacements of one member that pass 2 sends to the team check.
pub const REGROUP_TRIES: usize = 32;

/// Search nodes the team checks of pass 2 may visit in all (then its
/// regrouping stops; the other moves go on). Deterministic, so fronts do not
/// depend on the machine. At 2,000 robots (D 6, seeds 1-8) pass 2 searched
/// 0.16-0.48 million nodes without it, about 0.2-0.3 µs each.
pub const REGROUP_NODES: u64 = 250_000;

/// Improves every coalition of `archive` by the passes of the module docs
/// and offers the results to it; returns how many it offered. With a
/// `deadline` (a solve's wall-time budget) no coalition is started after it.
/// With `best` `(weights, k)` each pass starts only from the `k` coalitions
/// of highest PROMETHEE II net flow under `weights` (the range as `p`, the
/// repository as it stands then; those over a threshold left out): the part
/// of the front a selection under those weights can pick; the corners of
/// pass 0 (which differ in count only) are added only when the count weight
/// is positive, and the later, cheaper coalitions of pass 4 only when the
/// cost weight is.
pub fn polish(
    problem: &Problem,
    archive: &mut Archive,
    deadline: Option<Instant>,
    best: Option<([f64; 3], usize)>,
) -> usize {
    if problem.len() > POLISH_UP_TO || problem.has_different() || problem.is_empty() {
        return 0;
    }
    let ctx = Context::new(problem, deadline, best);
    let mut offered = 0;
    let counted = best.is_none_or(|(w, _)| w[2] > 0.0);
    if problem.teams() >= 2 && counted {
        offered += ladder::ladder(&ctx, archive);
    }
    offered += ctx.pass(archive, false);
    if problem.teams() >= 2 {
        offered += ctx.pass(archive, true);
        offered += reteam::reteam(&ctx, archive);
        // A later, cheaper coalition can be picked only when cost counts.
        if best.is_none_or(|(w, _)| w[1] > 0.0) {
            offered += ctx.delays(archive);
        }
    }
    offered
}

/// What every pass shares: the problem, its candidates by cost, every team's
/// requirement columns.
pub(crate) struct Context<'a> {
    problem: &'a Problem,
    /// Candidate indices, cheapest first.
    by_cost: Vec<u32>,
    /// Candidate indices in arrival order.
    by_arrival: Vec<u32>,
    /// Per team, its requirement's positive extended columns.
    columns: Vec<Vec<usize>>,
    deadline: Option<Instant>,
    /// The weights and count of the coalitions every pass starts from (all
    /// when `None`).
    best: Option<([f64; 3], usize)>,
}

impl<'a> Context<'a> {
    fn new(
        problem: &'a Problem,
        deadline: Option<Instant>,
        best: Option<([f64; 3], usize)>,
    ) -> Self {
        let mut by_cost: Vec<u32> = (0..problem.len() as u32).collect();
        by_cost.sort_by(|&a, &b| {
            problem
                .cost_of(a as usize)
                .total_cmp(&problem.cost_of(b as usize))
                .then(a.cmp(&b))
        });
        let columns = (0..problem.teams())
            .map(|t| {
                let req = problem.team_requirement(t);
                problem
                    .ext_positive()
                    .iter()
                    .copied()
                    .filter(|&k| req[k] > CAP_TOL)
                    .collect()
            })
            .collect();
        let by_arrival = problem.by_arrival().into_iter().map(|i| i as u32).collect();
        Context {
            problem,
            by_cost,
            by_arrival,
            columns,
            deadline,
            best,
        }
    }

    /// Whether the deadline has passed.
    fn late(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Runs `walk` on every coalition of `archive` whose teams are known or
    /// can be assigned, under the moves (`regroup`: those with the teams
    /// assigned anew too), until the deadline; returns how many coalitions
    /// the walks offered.
    fn each_start(
        &self,
        archive: &mut Archive,
        regroup: bool,
        mut walk: impl FnMut(&mut Moves, &mut Archive, &mut Scratch) -> usize,
    ) -> usize {
        let mut scratch = Scratch::default();
        let mut offered = 0;
        for (members, teams) in self.starts(archive) {
            if self.late() {
                break;
            }
            let Some(teams) = teams_of(self.problem, &members, teams, &mut scratch) else {
                continue;
            };
            let mut mv = Moves::new(self, members, teams, regroup);
            offered += walk(&mut mv, archive, &mut scratch);
        }
        offered
    }

    /// Pass 1 (`regroup` false) or 2 of the module docs over every coalition
    /// of `archive`; returns how many coalitions it offered.
    fn pass(&self, archive: &mut Archive, regroup: bool) -> usize {
        let problem = self.problem;
        let mut known = Known::default();
        let mut seen: HashSet<Vec<u32>> = HashSet::new();
        self.each_start(archive, regroup, |mv, archive, scratch| {
            // The start improved, then ever earlier: the latest member
            // replaced by an earlier one, and the moves again under the new
            // time.
            let mut offered = 0;
            let mut changed = mv.settle(scratch, &mut known);
            for _ in 0..=ADVANCES {
                if changed {
                    offered += usize::from(offer(problem, archive, mv.pairs(), scratch));
                }
                if !mv.advance() || !seen.insert(mv.sorted_members()) {
                    break;
                }
                mv.settle(scratch, &mut known);
                changed = true;
            }
            offered
        })
    }

    /// Pass 4 of the module docs over every coalition of `archive`; returns
    /// how many coalitions it offered. A chain stops where it reaches a
    /// coalition the pass has already moved to.
    fn delays(&self, archive: &mut Archive) -> usize {
        let problem = self.problem;
        let mut known = Known::default();
        let mut seen: HashSet<Vec<u32>> = HashSet::new();
        self.each_start(archive, true, |mv, archive, scratch| {
            let mut offered = 0;
            for _ in 0..DELAYS {
                if !mv.delay() || !seen.insert(mv.sorted_members()) {
                    break;
                }
                mv.settle(scratch, &mut known);
                offered += usize::from(offer(problem, archive, mv.pairs(), scratch));
            }
            offered
        })
    }
}

impl Context<'_> {
    /// The coalitions of `archive` a pass starts from, with their teams
    /// (empty when unknown): all of them, or with [`Context::best`] those of
    /// highest net flow within the thresholds, best first.
    fn starts(&self, archive: &Archive) -> Vec<(Vec<u32>, Vec<u16>)> {
        let entries = archive.entries();
        let mut order: Vec<usize> = (0..entries.len()).collect();
        if let Some((weights, most)) = self.best {
            let th = &self.problem.thresholds;
            order.retain(|&i| th.violated(&entries[i].eval.point).is_none());
            let points: Vec<_> = order.iter().map(|&i| entries[i].eval.point).collect();
            let flows = net_flows_range_vshape(&points, weights).unwrap_or_default();
            let mut ranked: Vec<(f64, usize)> = flows.into_iter().zip(order).collect();
            // Ties as the selection breaks them: lower time, cost, count.
            let point = |i: usize| entries[i].eval.point;
            ranked.sort_by(|a, b| {
                let (pa, pb) = (point(a.1), point(b.1));
                (b.0.total_cmp(&a.0))
                    .then(pa[0].total_cmp(&pb[0]))
                    .then(pa[1].total_cmp(&pb[1]))
                    .then(pa[2].total_cmp(&pb[2]))
                    .then(a.1.cmp(&b.1))
            });
            order = ranked.into_iter().take(most).map(|r| r.1).collect();
        }
        order
            .into_iter()
            .map(|i| (entries[i].members.clone(), entries[i].teams.clone()))
            .collect()
    }
}

/// A coalition's teams: all 0 with a single team, `teams` when there is one
/// per member, else assigned anew (`None`: it cannot be staffed).
fn teams_of(
    problem: &Problem,
    members: &[u32],
    teams: Vec<u16>,
    scratch: &mut Scratch,
) -> Option<Vec<u16>> {
    match (problem.team_rules(), teams.len() == members.len()) {
        (None, _) => Some(vec![0; members.len()]),
        (Some(_), true) => Some(teams),
        (Some(_), false) => problem.assign(members, scratch),
    }
}

/// Verifies a moved coalition (its teams as a witness, or the evaluation)
/// and offers it to `archive` when it keeps within the thresholds; true when
/// it was offered.
fn offer(
    problem: &Problem,
    archive: &mut Archive,
    pairs: Vec<(u32, u16)>,
    scratch: &mut Scratch,
) -> bool {
    let within = checked(problem, pairs, scratch)
        .ok()
        .filter(|c| problem.thresholds.violated(&c.2.point).is_none());
    match within {
        Some((members, teams, eval)) => {
            archive.offer_with_teams(&members, &eval, &teams);
            true
        }
        None => false,
    }
}

#[cfg(test)]
mod tests;
