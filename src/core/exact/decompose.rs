//! Team-by-team programs for the exact sweep in coverage `subtasks`.
//!
//! A program of the sweep with a variable per robot and sub-task took microlp
//! seconds at 1,000 robots; each team alone is a plain cover, which the
//! single-cover machinery of [`super::single_objective`] solves in milliseconds. So the
//! sweep's program `P(h, K)` (the cheapest coalition of the level's last member
//! `h` and at most `K` members of the prefix before it) is first answered from
//! per-team tables:
//!
//! - `A_t[s]`: the cheapest cover of team `t`'s requirement by at most `s`
//!   candidates of the prefix;
//! - `B_t[s]`: the cheapest set of at most `s` candidates of the prefix that
//!   covers team `t` together with `h`.
//!
//! # Method
//!
//! The teams of a feasible coalition are disjoint and `h` serves exactly one
//! of them, `t*`; team `t*` less `h` is a set counted by `B_t*`, every other
//! team by its `A_t`. So
//!
//! ```text
//! L(h, K) = min over t* and s_1 + ... + s_T <= K of  B_t*[s_t*] + sum_{t != t*} A_t[s_t]
//! ```
//!
//! (a min-plus convolution of the tables) bounds the cost of every coalition
//! of `P(h, K)` besides `h` from below; when the covers that attain it share no
//! robot, their union with `h` is a feasible coalition (its teams the witness)
//! of exactly that cost, the program's optimum. When they share a robot `r`
//! the program is branched on ([`Tables::settle`]): in child `j` of the teams
//! `T` holding `r`, `r` may serve team `T_j` only of them (the other teams'
//! tables rebuilt without it); every coalition keeps `r` in one team at most,
//! so the children hold every coalition and each child's combination bounds
//! its own. Nodes are taken least bound first, and the first whose covers are
//! disjoint is the optimum. Past [`NODES`] nodes the sweep's solver takes the
//! program.
//!
//! The tables cost a few single-cover programs per level, and `A` needs no
//! program at all: the cheapest cover of team `t` by at most `s` candidates of
//! the prefix with `h` added either leaves `h` out (`A_t[s]`) or holds it
//! (`cost_h + B_t[s - 1]`), so after each level `A_t[s]` becomes the lesser.
//! `B_t` comes from the cheapest set with the cap at the largest count, then at
//! one less than the size of the set found, until none exists.
//!
//! What it gives up: ties between equally cheap covers are not explored (the
//! first attaining combination decides whether the program is answered here),
//! and the tables are kept for every level, also those the sweep settles by
//! bounds (the recursion of `A` needs each level's `B`).
//!
//! # References
//!
//! - M. Guignard, S. Kim, "Lagrangean decomposition: a model yielding stronger
//!   Lagrangean bounds", Mathematical Programming 39, 1987 (a program split into
//!   blocks whose optima add up to a bound).
//! - R. Bellman, "Dynamic Programming", Princeton University Press, 1957 (the
//!   min-plus combination of the blocks' tables under a shared capacity).
use super::single_objective::min_cost_with;
use super::{ExactError, ExactLimits};
use crate::core::problem::{Problem, CAP_TOL};
use std::collections::HashMap;
use std::time::Instant;

/// Most nodes the branching of one program expands before the solver takes
/// the program (chosen by the exact fronts' times in `results/exact.md`).
pub const NODES: usize = 256;

/// The work the tables may do: the sweep's limits and start, and the
/// programs it has solved (which the tables' programs add to).
pub(super) struct Budget<'b> {
    pub limits: &'b ExactLimits,
    pub start: Instant,
    pub programs: &'b mut u64,
}

/// A set of candidates (sorted indices) and its cost.
type Set = (f64, Vec<u32>);

/// One team's table: entry `s` the cheapest set of at most `s` candidates
/// (`None`: no such set).
type Table = Vec<Option<Set>>;

/// What a program's answer from the tables is.
pub(super) struct Answer {
    /// The least cost besides `h` of any coalition of the program (`None`:
    /// the tables prove it infeasible).
    pub bound: Option<f64>,
    /// The coalition attaining it, when its teams' covers are disjoint: the
    /// members besides `h` with their teams, and `h`'s team.
    pub coalition: Option<(Vec<(u32, u16)>, u16)>,
}

/// How the branching of a program whose covers share a robot ended.
pub(super) enum Settled {
    /// Its optimum: the members besides `h` with their teams, and `h`'s team.
    Optimal(Vec<(u32, u16)>, u16),
    /// No coalition of the program exists.
    Infeasible,
    /// [`NODES`] or a work limit stopped it.
    Unsettled,
}

/// A node of the branching: `h`'s team, the candidates each team may not use
/// (sorted), the teams' tables under them, and their combination's bound and
/// counts.
struct Node {
    last: usize,
    excluded: Vec<Vec<u32>>,
    tables: Vec<Table>,
    bound: f64,
    split: Vec<usize>,
}

/// A table under exclusions: team, whether `h` is in it, the excluded.
type Key = (usize, bool, Vec<u32>);

/// The tables over the prefix of the sweep's current level.
pub(super) struct Tables {
    /// Every team's problem alone (coverage `task`, the team's requirement).
    alone: Vec<Problem>,
    /// `A_t` over the prefix before the current level.
    prefix: Vec<Table>,
    /// `B_t` of the current level's last member.
    level: Vec<Table>,
    /// The largest count besides the last member (`max_robots - 1`).
    most: usize,
    /// The current level's last member.
    h: usize,
    /// This level's tables under exclusions, built by the branching.
    cache: HashMap<Key, Table>,
}

impl Tables {
    /// Empty tables for `problem` with at most `most` members besides the last
    /// one; `None` unless it has two or more teams (coverage `subtasks`).
    pub(super) fn new(problem: &Problem, most: usize) -> Option<Self> {
        let alone: Vec<Problem> = (0..problem.teams())
            .map(|t| problem.team_alone(t))
            .collect::<Option<_>>()?;
        if alone.len() < 2 {
            return None;
        }
        let empty = vec![vec![None; most + 1]; alone.len()];
        Some(Tables {
            alone,
            prefix: empty.clone(),
            level: empty,
            most,
            h: usize::MAX,
            cache: HashMap::new(),
        })
    }

    /// Computes the `B` tables of level `h` over `prefix` (the candidates
    /// before it). Counts its programs in the `budget`; false when a limit
    /// stopped a program before its proof (the tables are then unusable).
    pub(super) fn enter(
        &mut self,
        h: usize,
        prefix: &[usize],
        budget: &mut Budget,
    ) -> Result<bool, ExactError> {
        self.h = h;
        self.cache.clear();
        for t in 0..self.alone.len() {
            let Some(table) = self.table_of(t, Some(h), prefix, budget)? else {
                return Ok(false);
            };
            self.level[t] = table;
        }
        Ok(true)
    }

    /// Team `t`'s table over `pool`: `B_t` with `forced` the last member,
    /// `A_t` without (`None`: a limit stopped it).
    fn table_of(
        &self,
        t: usize,
        forced: Option<usize>,
        pool: &[usize],
        budget: &mut Budget,
    ) -> Result<Option<Table>, ExactError> {
        let team = &self.alone[t];
        let mut table: Table = vec![None; self.most + 1];
        let req = team.ext_requirement();
        let zero = vec![0.0; req.len()];
        let row = forced.map_or(&zero[..], |h| team.ext_row(h));
        if team
            .ext_positive()
            .iter()
            .all(|&k| row[k] >= req[k] - CAP_TOL)
        {
            // Nothing left to cover.
            table.iter_mut().for_each(|e| *e = Some((0.0, Vec::new())));
            return Ok(Some(table));
        }
        let (h, cost_h) = forced.map_or((usize::MAX, 0.0), |h| (h, team.cost_of(h)));
        let extra = usize::from(forced.is_some());
        let mut cap = self.most;
        loop {
            let Some(left) = budget.limits.left(budget.start, *budget.programs) else {
                return Ok(None);
            };
            let r = min_cost_with(team, pool, forced, cap + extra, &left)?;
            *budget.programs += r.programs.max(1);
            if !r.proven {
                return Ok(None);
            }
            let Some(best) = r.best else {
                return Ok(Some(table)); // none with at most `cap` members
            };
            let others: Vec<u32> = best
                .members
                .into_iter()
                .filter(|&m| m as usize != h)
                .collect();
            let size = others.len();
            let set = (best.eval.point[1] - cost_h, others);
            for e in &mut table[size..=cap] {
                *e = Some(set.clone());
            }
            if size == 0 {
                return Ok(Some(table));
            }
            cap = size - 1;
        }
    }

    /// Adds the current level's last member to the prefix (the `A` update).
    pub(super) fn leave(&mut self, problem: &Problem) {
        let h = self.h;
        let cost_h = problem.cost_of(h);
        for (a, b) in self.prefix.iter_mut().zip(&self.level) {
            for s in (1..a.len()).rev() {
                let Some((c, set)) = &b[s - 1] else {
                    continue;
                };
                let with = cost_h + c;
                if a[s].as_ref().is_none_or(|(old, _)| with < *old) {
                    let mut members = set.clone();
                    members.push(h as u32);
                    members.sort_unstable();
                    a[s] = Some((with, members));
                }
            }
        }
    }

    /// The program of the current level with at most `others` members besides
    /// its last one (see the module docs).
    pub(super) fn answer(&self, others: usize) -> Answer {
        let teams = self.alone.len();
        let mut best: Option<(f64, usize, Vec<usize>)> = None;
        for last in 0..teams {
            let table = |t: usize| self.table(t, last);
            if let Some((c, split)) = combine(&table, teams, others) {
                if best.as_ref().is_none_or(|b| c < b.0) {
                    best = Some((c, last, split));
                }
            }
        }
        let Some((bound, last, split)) = best else {
            return Answer {
                bound: None,
                coalition: None,
            };
        };
        let pairs = members_of(&split, |t| self.table(t, last));
        let disjoint = shared_robot(&pairs).is_none();
        Answer {
            bound: Some(bound),
            coalition: disjoint.then_some((pairs, last as u16)),
        }
    }

    /// Team `t`'s table with the last member in team `last`: `B_t` there,
    /// `A_t` elsewhere.
    fn table(&self, t: usize, last: usize) -> &Table {
        match t == last {
            true => &self.level[t],
            false => &self.prefix[t],
        }
    }
}

impl Tables {
    /// The program of [`Tables::answer`] whose covers share a robot, by
    /// branching: the robot `r` shared by teams `T`, child `j` lets `r` serve
    /// team `T_j` only of them (every coalition keeps `r` in one team at most,
    /// so the children hold every coalition), each child bounded by its teams'
    /// tables without the excluded. Nodes are taken least bound first (one
    /// root per team of `h`); the first whose covers are disjoint is the
    /// optimum. `max_cost` caps the cost besides `h`.
    pub(super) fn settle(
        &mut self,
        prefix: &[usize],
        others: usize,
        max_cost: f64,
        budget: &mut Budget,
    ) -> Result<Settled, ExactError> {
        let teams = self.alone.len();
        // Nodes to build (`h`'s team, the exclusions): first the roots.
        let mut pending: Vec<(usize, Vec<Vec<u32>>)> = (0..teams)
            .map(|last| (last, vec![Vec::new(); teams]))
            .collect();
        let mut open: Vec<Node> = Vec::new();
        let mut expanded = 0;
        loop {
            for (last, excluded) in pending.drain(..) {
                match self.node(prefix, last, excluded, others, budget)? {
                    Some(Some(n)) if n.bound <= max_cost + CAP_TOL => open.push(n),
                    Some(_) => {}
                    None => return Ok(Settled::Unsettled),
                }
            }
            let Some(at) = (0..open.len()).min_by(|&a, &b| open[a].bound.total_cmp(&open[b].bound))
            else {
                return Ok(Settled::Infeasible);
            };
            let node = open.swap_remove(at);
            let pairs = members_of(&node.split, |t| &node.tables[t]);
            let Some((r, with_r)) = shared_robot(&pairs) else {
                return Ok(Settled::Optimal(pairs, node.last as u16));
            };
            expanded += 1;
            if expanded > NODES {
                return Ok(Settled::Unsettled);
            }
            for &j in &with_r {
                let mut excluded = node.excluded.clone();
                for &u in with_r.iter().filter(|&&u| u != j) {
                    if let Err(at) = excluded[u].binary_search(&r) {
                        excluded[u].insert(at, r);
                    }
                }
                pending.push((node.last, excluded));
            }
        }
    }

    /// The node of `h` in team `last` under `excluded` (over `prefix`, the
    /// candidates before `h`): `Some(None)` when its tables admit no
    /// coalition, `None` when a limit stopped a table.
    fn node(
        &mut self,
        prefix: &[usize],
        last: usize,
        excluded: Vec<Vec<u32>>,
        others: usize,
        budget: &mut Budget,
    ) -> Result<Option<Option<Node>>, ExactError> {
        let mut tables = Vec::with_capacity(excluded.len());
        for (t, out) in excluded.iter().enumerate() {
            let with_h = t == last;
            if out.is_empty() {
                tables.push(self.table(t, last).clone());
                continue;
            }
            let key = (t, with_h, out.clone());
            if let Some(table) = self.cache.get(&key) {
                tables.push(table.clone());
                continue;
            }
            let pool: Vec<usize> = prefix
                .iter()
                .copied()
                .filter(|&i| out.binary_search(&(i as u32)).is_err())
                .collect();
            let forced = with_h.then_some(self.h);
            let Some(table) = self.table_of(t, forced, &pool, budget)? else {
                return Ok(None);
            };
            self.cache.insert(key, table.clone());
            tables.push(table);
        }
        let Some((bound, split)) = combine(&|t: usize| &tables[t], tables.len(), others) else {
            return Ok(Some(None));
        };
        Ok(Some(Some(Node {
            last,
            excluded,
            tables,
            bound,
            split,
        })))
    }
}

/// The members of the covers `split` picks (entry `split[t]` of team `t`'s
/// table) with their teams, sorted.
fn members_of<'a>(split: &[usize], table: impl Fn(usize) -> &'a Table) -> Vec<(u32, u16)> {
    let mut pairs: Vec<(u32, u16)> = Vec::new();
    for (t, &s) in split.iter().enumerate() {
        if let Some((_, set)) = &table(t)[s] {
            pairs.extend(set.iter().map(|&m| (m, t as u16)));
        }
    }
    pairs.sort_unstable();
    pairs
}

/// A robot in two or more teams of `pairs` (sorted), with those teams.
fn shared_robot(pairs: &[(u32, u16)]) -> Option<(u32, Vec<usize>)> {
    let at = pairs.windows(2).position(|w| w[0].0 == w[1].0)?;
    let r = pairs[at].0;
    let teams = pairs[at..]
        .iter()
        .take_while(|p| p.0 == r)
        .map(|p| p.1 as usize)
        .collect();
    Some((r, teams))
}

/// The least sum of one entry per table, the entries' counts adding up to at
/// most `most`, with the count taken from each table (`None`: no entry
/// combination exists).
fn combine<'a>(
    table: &impl Fn(usize) -> &'a Table,
    teams: usize,
    most: usize,
) -> Option<(f64, Vec<usize>)> {
    // best[t][c]: the least sum over tables 0..=t within `c` members, and the
    // count given to table t there.
    let mut best: Vec<Vec<Option<(f64, usize)>>> = Vec::with_capacity(teams);
    for t in 0..teams {
        let tab = table(t);
        let mut row = vec![None; most + 1];
        for (c, slot) in row.iter_mut().enumerate() {
            for s in 0..=c.min(tab.len() - 1) {
                let Some((cost, _)) = &tab[s] else {
                    continue;
                };
                let before = match t {
                    0 => Some(0.0),
                    _ => best[t - 1][c - s].map(|b| b.0),
                };
                if let Some(b) = before {
                    let sum = b + cost;
                    if slot.is_none_or(|(old, _): (f64, usize)| sum < old) {
                        *slot = Some((sum, s));
                    }
                }
            }
        }
        best.push(row);
    }
    let (sum, _) = best[teams - 1][most]?;
    let mut split = vec![0; teams];
    let mut c = most;
    for t in (0..teams).rev() {
        let (_, s) = best[t][c]?;
        split[t] = s;
        c -= s;
    }
    Some((sum, split))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(entries: &[Option<f64>]) -> Table {
        entries
            .iter()
            .enumerate()
            .map(|(s, e)| e.map(|c| (c, (0..s as u32).collect())))
            .collect()
    }

    #[test]
    fn combine_shares_the_count_among_the_tables() {
        // Team 0: 10 with one member, 4 with two; team 1: 7 with one, 1 with two.
        let a = table(&[None, Some(10.0), Some(4.0), Some(4.0)]);
        let b = table(&[None, Some(7.0), Some(1.0), Some(1.0)]);
        let tabs = [a, b];
        let at = |t: usize| &tabs[t];
        // Two members: one each (17).
        assert_eq!(combine(&at, 2, 2), Some((17.0, vec![1, 1])));
        // Three: the second member where it saves most (team 0: 10 -> 4).
        assert_eq!(combine(&at, 2, 3), Some((11.0, vec![2, 1])));
        // Four: both at two (5).
        assert_eq!(combine(&at, 2, 4), Some((5.0, vec![2, 2])));
        // One member cannot staff two teams.
        assert_eq!(combine(&at, 2, 1), None);
    }

    #[test]
    fn a_shared_robot_comes_with_every_team_that_holds_it() {
        let pairs = [(1, 0), (4, 0), (4, 1), (4, 2), (7, 1)];
        assert_eq!(shared_robot(&pairs), Some((4, vec![0, 1, 2])));
        assert_eq!(shared_robot(&[(1, 0), (4, 1)]), None);
    }
}
