//! Pass 3 of [`super`]: every team of every coalition re-staffed by the
//! cheapest cover of its requirement.
//!
//! For team `t` of a coalition of time `τ`, the candidates are those
//! arriving by `τ` that cost less than the team and that no other team of the
//! coalition holds; [`cheapest_cover`] finds the cheapest set of at most as
//! many members as the team has that covers its requirement (its extended
//! columns). The teams are taken in order, each against the coalition as the
//! earlier ones left it; a coalition with a team replaced goes through the
//! moves of pass 2 once more and is offered.
//!
//! The cover search: candidates that at least `most` others dominate (capped
//! row `>=`, cost `<=`; [`crate::core::exact::prune::survivors`]) are dropped
//! (a cover holding one leaves a dominator out, and the swap costs no more),
//! the rest taken cheapest first, depth-first, each branch cut when its cost
//! reaches the best so far or when some column's deficit exceeds what the
//! members left, at their best value there, can add. Exact within
//! [`COVER_NODES`] nodes; past them the best found (an improvement or none).
use super::moves::{Known, Moves};
use super::{offer, starts, Context};
use crate::core::archive::Archive;
use crate::core::exact::prune::survivors;
use crate::core::problem::{Problem, Scratch, CAP_TOL};

/// Nodes one cover search may visit.
pub const COVER_NODES: usize = 20_000;

/// Pass 3 of the module docs over every coalition of `archive` with known
/// teams; returns how many coalitions it offered.
pub(super) fn reteam(ctx: &Context, archive: &mut Archive) -> usize {
    let problem = ctx.problem;
    let mut scratch = Scratch::default();
    let mut known = Known::default();
    let mut offered = 0;
    for (members, teams) in starts(archive) {
        if teams.len() != members.len() {
            continue;
        }
        let time = problem.objectives(&members)[0];
        let mut pairs: Vec<(u32, u16)> = members.into_iter().zip(teams).collect();
        let mut improved = false;
        for t in 0..ctx.columns.len() {
            improved |= restaff(ctx, &mut pairs, t, time);
        }
        if !improved {
            continue;
        }
        let (members, teams): (Vec<u32>, Vec<u16>) = pairs.into_iter().unzip();
        let mut mv = Moves::new(ctx, members, teams, true);
        mv.settle(&mut scratch, &mut known);
        offered += usize::from(offer(problem, archive, mv.pairs(), &mut scratch));
    }
    offered
}

/// Replaces team `t` of `pairs` (members and teams) by a cheaper cover of at
/// most as many members arriving by `time`, when one exists; true when it did.
fn restaff(ctx: &Context, pairs: &mut Vec<(u32, u16)>, t: usize, time: f64) -> bool {
    let p = ctx.problem;
    let own: Vec<u32> = pairs
        .iter()
        .filter(|q| q.1 as usize == t)
        .map(|q| q.0)
        .collect();
    let cost: f64 = own.iter().map(|&m| p.cost_of(m as usize)).sum();
    let mut held = vec![false; p.len()];
    for &(m, u) in pairs.iter() {
        held[m as usize] = u as usize != t;
    }
    let pool: Vec<usize> = (0..p.len())
        .filter(|&i| !held[i] && p.time_of(i) <= time && p.cost_of(i) < cost)
        .collect();
    let need = p.team_requirement(t);
    let Some((found, set)) = cheapest_cover(p, &pool, &ctx.columns[t], need, own.len(), cost)
    else {
        return false;
    };
    if found >= cost - CAP_TOL {
        return false;
    }
    pairs.retain(|q| q.1 as usize != t);
    pairs.extend(set.into_iter().map(|m| (m, t as u16)));
    pairs.sort_unstable();
    true
}

/// The cheapest set of at most `most` candidates of `pool` whose extended
/// rows cover `need` on `columns` and that costs less than `below` (`None`:
/// none found within [`COVER_NODES`] nodes), with its cost; see the module
/// docs.
pub fn cheapest_cover(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    most: usize,
    below: f64,
) -> Option<(f64, Vec<u32>)> {
    cover(problem, pool, columns, need, most, Goal::Cheapest(below))
}

/// The set of fewest candidates of `pool`, at most `most`, whose extended rows
/// cover `need` on `columns`, the cheapest of those (`None`: none found within
/// [`COVER_NODES`] nodes); the search of [`cheapest_cover`] with a cap of no
/// member, then one, two, and so on.
pub fn fewest_cover(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    most: usize,
) -> Option<Vec<u32>> {
    cover(problem, pool, columns, need, most, Goal::Fewest).map(|c| c.1)
}

/// What a cover search minimizes.
#[derive(Clone, Copy)]
enum Goal {
    /// The cost, below the bound.
    Cheapest(f64),
    /// The count, then the cost.
    Fewest,
}

/// The search behind [`cheapest_cover`] and [`fewest_cover`].
fn cover(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    most: usize,
    goal: Goal,
) -> Option<(f64, Vec<u32>)> {
    let need: Vec<f64> = columns.iter().map(|&k| need[k]).collect();
    let kept = survivors(problem, pool, columns, &need, most, false);
    let w = columns.len();
    let rows: Vec<f64> = kept
        .iter()
        .flat_map(|&i| {
            let row = problem.ext_row(i);
            columns.iter().zip(&need).map(move |(&k, &d)| row[k].min(d))
        })
        .collect();
    let costs: Vec<f64> = kept.iter().map(|&i| problem.cost_of(i)).collect();
    // Per position, each column's largest value from there on.
    let mut top = vec![0.0f64; (kept.len() + 1) * w];
    for at in (0..kept.len()).rev() {
        for j in 0..w {
            top[at * w + j] = top[(at + 1) * w + j].max(rows[at * w + j]);
        }
    }
    let mut dfs = Dfs {
        rows: &rows,
        costs: &costs,
        top: &top,
        w,
        best: f64::INFINITY,
        found: None,
        path: Vec::new(),
        nodes: 0,
    };
    match goal {
        Goal::Cheapest(below) => {
            dfs.best = below;
            dfs.down(0, most, 0.0, &need);
        }
        // The cheapest of no member, then of one, two, ...: the first found
        // has the fewest (the rounds share the nodes).
        Goal::Fewest => {
            for size in 0..=most {
                dfs.down(0, size, 0.0, &need);
                if dfs.found.is_some() || dfs.nodes > COVER_NODES {
                    break;
                }
            }
        }
    }
    let mut set: Vec<u32> = dfs.found?.iter().map(|&at| kept[at] as u32).collect();
    set.sort_unstable();
    Some((dfs.best, set))
}

/// The depth-first search of [`cheapest_cover`] over the kept candidates
/// (capped rows `w` wide, cheapest first).
struct Dfs<'a> {
    rows: &'a [f64],
    costs: &'a [f64],
    /// Per position, each column's largest value from there on.
    top: &'a [f64],
    w: usize,
    best: f64,
    found: Option<Vec<usize>>,
    path: Vec<usize>,
    nodes: usize,
}

impl Dfs<'_> {
    /// Extends the path (cost `cost`, deficits `deficit`) by at most `left`
    /// candidates from position `from` on.
    fn down(&mut self, from: usize, left: usize, cost: f64, deficit: &[f64]) {
        self.nodes += 1;
        if deficit.iter().all(|&d| d <= CAP_TOL) {
            if cost < self.best {
                self.best = cost;
                self.found = Some(self.path.clone());
            }
            return;
        }
        let w = self.w;
        let mut next = vec![0.0; w];
        for at in from..self.costs.len() {
            if left == 0 || self.nodes > COVER_NODES || cost + self.costs[at] >= self.best {
                return;
            }
            // The rest cannot make up a deficit even at their best value.
            let top = &self.top[at * w..(at + 1) * w];
            if deficit
                .iter()
                .zip(top)
                .any(|(&d, &v)| d > left as f64 * v + CAP_TOL)
            {
                return;
            }
            let row = &self.rows[at * w..(at + 1) * w];
            if !deficit
                .iter()
                .zip(row)
                .any(|(&d, &v)| d > CAP_TOL && v > 0.0)
            {
                continue;
            }
            for ((n, &d), &v) in next.iter_mut().zip(deficit).zip(row) {
                *n = (d - v).max(0.0);
            }
            self.path.push(at);
            self.down(at + 1, left - 1, cost + self.costs[at], &next);
            self.path.pop();
        }
    }
}
