//! The fewest members that can cover the needs, over capability *types*.
//!
//! Under a count objective robots with the same capped row are interchangeable,
//! so a 0/1 program over robots has a great many equivalent solutions, and a
//! count objective gives branch and bound ties it cannot close (per robot, the
//! smallest coalition at 10,000 robots was out of reach). Here a variable counts
//! the robots of one type in one team.
//!
//! # Method
//!
//! 1. *Types.* Candidates whose extended rows, capped at the largest need of
//!    each column over the teams, are equal form one type (capping at the need
//!    never changes whether a sum reaches it, in any team). A type's members are
//!    ordered by cost, then arrival time, then index; at most `most` of them
//!    can be used.
//! 2. *Dominance.* A type whose row is componentwise `<=` that of other types
//!    holding together at least `most` usable robots is dropped: a coalition of
//!    at most `most` members holding one of its robots leaves a robot of a
//!    dominating type out, and swapping the two keeps every team's cover and
//!    the count; the relation is a strict partial order, so repeated swaps end.
//!    Types are visited by decreasing row sum (every dominator first) and
//!    compared with the kept ones only: a type with dominators weighing `most`
//!    has kept dominators weighing as much (the argument of
//!    [`super::prune::survivors`]).
//! 3. *Bound.* The linear relaxation of the count program, rounded up: no
//!    coalition has fewer members.
//! 4. *Feasibility.* For `k` from the bound up to `most`, the integer program
//!    "the type counts cover every team's needs with at most `k` members", with
//!    a zero objective (the first integer point ends the search; a count
//!    objective would make branch and bound prove optimality over every tie).
//!    The first `k` with a solution is the minimum, since `k - 1` was proven
//!    infeasible. The solution takes the first members of each type (the
//!    cheapest), in the teams the program chose.
//! 5. *Teams one at a time* (coverage `subtasks`, nobody forced). The teams are
//!    disjoint, so the sum of every team's fewest members, each found alone by
//!    steps 1-4 over the whole pool, is a lower bound. The teams are then
//!    staffed one after the other, the largest first, each from what the
//!    earlier ones left, within its own fewest: when that succeeds for every
//!    team the coalition meets the bound and is the minimum. Otherwise step 4
//!    runs on the joint program from the better of the two bounds (with every
//!    team's variables: one general integer per type and team), and only under
//!    a wall time (one such program can take many seconds,
//!    `results/extremes.md`); without one the answer is a halt.
//!
//! Costs play no part: ties in the count are broken by the caller. Each integer
//! program and the relaxation count as one program against the limits.
//!
//! # References
//!
//! - F. Margot, "Symmetry in integer linear programming", in 50 Years of
//!   Integer Programming 1958-2008, Springer 2010 (aggregating interchangeable
//!   variables into general integers).
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (branch and bound).
use super::program::{relaxed_objective, Cover};
use super::ExactError;
use crate::core::problem::{Problem, CAP_TOL};
use foldhash::fast::FixedState;
use microlp::{ComparisonOp, OptimizationDirection, SolveOptions, Variable};
use std::cmp::Ordering;
use std::collections::HashMap;
use std::time::Duration;

/// Robots with equal capped rows.
#[derive(Debug, Clone)]
struct Type {
    /// The capped row over [`Types::columns`].
    row: Vec<f64>,
    /// Members by cost, then arrival time, then index (at most `most`).
    members: Vec<usize>,
}

/// What [`fewest`] found.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Fewest {
    /// A coalition with the fewest members: `(candidate, team)` pairs besides
    /// the forced candidate, and the forced candidate's team.
    Found {
        pairs: Vec<(u32, u16)>,
        forced_team: u16,
    },
    /// No coalition of at most `most` members (besides the forced one) covers
    /// the needs.
    Infeasible,
    /// A limit stopped the search first.
    Halted,
}

/// The limits left to [`fewest`]: `allow()` answers `None` when no program may
/// be solved any more, else the time left for the next one; every call is
/// counted as one program.
pub(super) type Allow<'a> = &'a mut dyn FnMut() -> Option<Option<Duration>>;

/// The coalition with the fewest members of `pool` (at most `most`, besides
/// `cover.forced`) covering `cover` (see the module docs).
pub(super) fn fewest(
    problem: &Problem,
    pool: &[usize],
    cover: &Cover,
    most: usize,
    allow: Allow,
) -> Result<Fewest, ExactError> {
    let mut first = 1;
    let joint = cover.teams.len() > 1 && cover.forced.is_none();
    if joint {
        match team_by_team(problem, pool, cover, most, allow)? {
            Split::Done(found) => return Ok(found),
            Split::Bound(sum) => first = sum,
        }
    }
    let (columns, caps) = key_columns(cover);
    let types = dominant(group(problem, pool, &columns, &caps, most), most);
    let program = TypeProgram {
        problem,
        types: &types,
        columns: &columns,
        cover,
    };
    if allow().is_none() {
        return Ok(Fewest::Halted);
    }
    let Some(lower) = program.relaxation()? else {
        return Ok(Fewest::Infeasible);
    };
    let first = first.max(((lower - 1e-6).ceil().max(0.0) as usize).max(1));
    for k in first..=most {
        let limit = match allow() {
            // The joint program of several teams only runs under a wall
            // time: its branch and bound can take minutes.
            Some(None) if joint => None,
            other => other,
        };
        let Some(limit) = limit else {
            return Ok(Fewest::Halted);
        };
        // Only coalitions of at most k members matter now: prune for k.
        let fewer = dominant(types.clone(), k);
        let program = TypeProgram {
            types: &fewer,
            ..program
        };
        match program.feasible(k, limit)? {
            Outcome::Found(found) => return Ok(found),
            Outcome::Infeasible => {}
            Outcome::Stopped => return Ok(Fewest::Halted),
        }
    }
    Ok(Fewest::Infeasible)
}

/// What [`team_by_team`] gave.
enum Split {
    /// An answer (the teams' fewest members, each found alone, fit together;
    /// or a team alone cannot be covered; or a limit stopped the search).
    Done(Fewest),
    /// The teams' fewest members add up to this lower bound, but their
    /// coalitions found one after the other need more.
    Bound(usize),
}

/// Step 5 of the module docs: the teams one at a time. Teams are disjoint, so
/// the sum of each team's fewest members (found alone, over the whole pool) is
/// a lower bound; the teams are then staffed one after the other, largest
/// first, each from the candidates the earlier ones left, and when every team
/// still gets its own fewest the coalition meets the bound.
fn team_by_team(
    problem: &Problem,
    pool: &[usize],
    cover: &Cover,
    most: usize,
    allow: Allow,
) -> Result<Split, ExactError> {
    let alone = |t: usize| Cover::single(cover.teams[t].0.clone(), cover.teams[t].1.clone());
    let mut fewest_of = Vec::with_capacity(cover.teams.len());
    for t in 0..cover.teams.len() {
        match fewest(problem, pool, &alone(t), most, allow)? {
            Fewest::Found { pairs, .. } => fewest_of.push(pairs.len()),
            other => return Ok(Split::Done(other)),
        }
    }
    let bound: usize = fewest_of.iter().sum();
    if bound > most {
        return Ok(Split::Done(Fewest::Infeasible));
    }
    let mut order: Vec<usize> = (0..cover.teams.len()).collect();
    order.sort_by_key(|&t| std::cmp::Reverse(fewest_of[t]));
    let mut left = pool.to_vec();
    let mut all = Vec::new();
    for t in order {
        let Fewest::Found { pairs, .. } = fewest(problem, &left, &alone(t), fewest_of[t], allow)?
        else {
            return Ok(Split::Bound(bound));
        };
        left.retain(|i| !pairs.iter().any(|p| p.0 as usize == *i));
        all.extend(pairs.into_iter().map(|(i, _)| (i, t as u16)));
    }
    Ok(Split::Done(Fewest::Found {
        pairs: all,
        forced_team: 0,
    }))
}

/// The union of the teams' columns, each with its largest need.
fn key_columns(cover: &Cover) -> (Vec<usize>, Vec<f64>) {
    let mut pairs: Vec<(usize, f64)> = Vec::new();
    for (columns, need) in &cover.teams {
        for (&k, &d) in columns.iter().zip(need) {
            match pairs.iter_mut().find(|p| p.0 == k) {
                Some(p) => p.1 = p.1.max(d),
                None => pairs.push((k, d)),
            }
        }
    }
    pairs.sort_by_key(|p| p.0);
    pairs.into_iter().unzip()
}

/// The candidates of `pool` that add to some column, grouped by capped row.
fn group(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    caps: &[f64],
    most: usize,
) -> Vec<Type> {
    let w = columns.len();
    let (flat, ids) = capped(problem, pool, columns, caps);
    let row_of = |j: usize| &flat[j * w..(j + 1) * w];
    // The distinct rows by hashing, then the types by row and each type's
    // members by cost, arrival and index: the order of one sort of the
    // candidates by all four.
    let mut buckets = buckets(&flat, w, &ids);
    let by_row = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(Ordering::Equal)
    };
    buckets.sort_by(|a, b| by_row(row_of(a.0), row_of(b.0)));
    buckets
        .into_iter()
        .map(|(j, mut members)| {
            members.sort_by(|&i, &k| {
                (problem.cost_of(i).total_cmp(&problem.cost_of(k)))
                    .then(problem.time_of(i).total_cmp(&problem.time_of(k)))
                    .then(i.cmp(&k))
            });
            members.truncate(most.max(1));
            Type {
                row: row_of(j).to_vec(),
                members,
            }
        })
        .collect()
}

/// The rows of the candidates of `pool` that add to some column, capped at
/// `caps` and laid end to end, and those candidates.
fn capped(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    caps: &[f64],
) -> (Vec<f64>, Vec<usize>) {
    let w = columns.len();
    let mut flat = Vec::with_capacity(pool.len() * w);
    let mut ids = Vec::with_capacity(pool.len());
    for &i in pool {
        let row = problem.ext_row(i);
        let at = flat.len();
        flat.extend(columns.iter().zip(caps).map(|(&k, &d)| row[k].min(d)));
        if flat[at..].iter().any(|&x| x > 0.0) {
            ids.push(i);
        } else {
            flat.truncate(at);
        }
    }
    (flat, ids)
}

/// The candidates `ids` (of rows `flat`, `w` wide) by distinct row: each
/// row's first position and its candidates, in the order first seen.
fn buckets(flat: &[f64], w: usize, ids: &[usize]) -> Vec<(usize, Vec<usize>)> {
    let mut index: HashMap<Vec<u64>, usize, FixedState> = HashMap::default();
    let mut key: Vec<u64> = Vec::with_capacity(w);
    let mut buckets: Vec<(usize, Vec<usize>)> = Vec::new();
    for (j, &i) in ids.iter().enumerate() {
        key.clear();
        // `+ 0.0`: -0.0 and 0.0 are one value (as `==` has them).
        key.extend(
            flat[j * w..(j + 1) * w]
                .iter()
                .map(|&x| (x + 0.0).to_bits()),
        );
        match index.get(key.as_slice()) {
            Some(&b) => buckets[b].1.push(i),
            None => {
                index.insert(key.clone(), buckets.len());
                buckets.push((j, vec![i]));
            }
        }
    }
    buckets
}

/// The types that fewer than `most` usable robots of other types dominate
/// (step 2 of the module docs).
fn dominant(mut types: Vec<Type>, most: usize) -> Vec<Type> {
    let sum = |t: &Type| t.row.iter().sum::<f64>();
    types.sort_by(|a, b| sum(b).total_cmp(&sum(a)));
    let mut kept: Vec<Type> = Vec::new();
    for t in types {
        let mut weight = 0;
        for k in &kept {
            if k.row.iter().zip(&t.row).all(|(x, y)| x >= y) {
                weight += k.members.len();
                if weight >= most {
                    break;
                }
            }
        }
        if weight < most {
            kept.push(t);
        }
    }
    kept
}

/// What one feasibility program gave.
enum Outcome {
    Found(Fewest),
    Infeasible,
    Stopped,
}

/// The count program over types (step 3 and 4 of the module docs).
struct TypeProgram<'a> {
    problem: &'a Problem,
    types: &'a [Type],
    columns: &'a [usize],
    cover: &'a Cover,
}

/// Per type (then the forced candidate, last): its `(team, variable)` pairs.
type Slots = Vec<Vec<(u16, Variable)>>;

impl TypeProgram<'_> {
    /// The teams a row adds to (every team when there is one).
    fn slots(&self, row: impl Fn(usize) -> f64) -> Vec<u16> {
        if self.cover.teams.len() == 1 {
            return vec![0];
        }
        let teams = self.cover.teams.iter().enumerate();
        teams
            .filter(|(_, (columns, _))| columns.iter().any(|&c| row(c) > 0.0))
            .map(|(t, _)| t as u16)
            .collect()
    }

    /// The program with at most `most` members (none: no count constraint);
    /// `integral` chooses integer or continuous type counts. The objective is
    /// the member count when continuous, zero when integral.
    fn build(&self, most: Option<usize>, integral: bool) -> (microlp::Problem, Slots) {
        let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
        let weight = if integral { 0.0 } else { 1.0 };
        let mut slots: Slots = Vec::with_capacity(self.types.len() + 1);
        for t in self.types {
            let n = t.members.len();
            let at = |c: usize| self.columns.binary_search(&c).map_or(0.0, |j| t.row[j]);
            let mine: Vec<(u16, Variable)> = self
                .slots(at)
                .into_iter()
                .map(|team| {
                    let v = match integral {
                        true => lp.add_integer_var(weight, (0, n as i32)),
                        false => lp.add_var(weight, (0.0, n as f64)),
                    };
                    (team, v)
                })
                .collect();
            if mine.len() > 1 {
                let terms: Vec<_> = mine.iter().map(|&(_, v)| (v, 1.0)).collect();
                lp.add_constraint(terms.as_slice(), ComparisonOp::Le, n as f64);
            }
            slots.push(mine);
        }
        if let Some(f) = self.cover.forced {
            let row = self.problem.ext_row(f);
            let mine: Vec<(u16, Variable)> = self
                .slots(|c| row[c])
                .into_iter()
                .map(|team| {
                    let v = match integral {
                        true => lp.add_binary_var(0.0),
                        false => lp.add_var(0.0, (0.0, 1.0)),
                    };
                    (team, v)
                })
                .collect();
            if !mine.is_empty() {
                let terms: Vec<_> = mine.iter().map(|&(_, v)| (v, 1.0)).collect();
                lp.add_constraint(terms.as_slice(), ComparisonOp::Eq, 1.0);
            }
            slots.push(mine);
        }
        self.cover_constraints(&mut lp, &slots);
        if let Some(k) = most {
            let terms: Vec<_> = slots[..self.types.len()]
                .iter()
                .flatten()
                .map(|&(_, v)| (v, 1.0))
                .collect();
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, k as f64);
        }
        (lp, slots)
    }

    /// Every team's need on every column, the rows capped at that need.
    fn cover_constraints(&self, lp: &mut microlp::Problem, slots: &Slots) {
        let forced = self.cover.forced.map(|f| self.problem.ext_row(f));
        for (team, (columns, need)) in self.cover.teams.iter().enumerate() {
            let in_team = |mine: &Vec<(u16, Variable)>| {
                mine.iter().find(|s| s.0 as usize == team).map(|s| s.1)
            };
            for (&k, &d) in columns.iter().zip(need) {
                let Ok(j) = self.columns.binary_search(&k) else {
                    continue;
                };
                let mut terms: Vec<(Variable, f64)> = self
                    .types
                    .iter()
                    .zip(slots)
                    .filter_map(|(t, mine)| {
                        let a = t.row[j].min(d);
                        (a > 0.0).then_some((in_team(mine)?, a))
                    })
                    .collect();
                if let (Some(row), Some(mine)) = (forced, slots.get(self.types.len())) {
                    let a = row[k].min(d);
                    terms.extend(in_team(mine).filter(|_| a > 0.0).map(|v| (v, a)));
                }
                // As in the per-robot programs: need - CAP_TOL is the
                // problem's own acceptance rule.
                lp.add_constraint(terms.as_slice(), ComparisonOp::Ge, d - CAP_TOL);
            }
        }
    }

    /// The relaxation's member count (`None`: even it is infeasible).
    fn relaxation(&self) -> Result<Option<f64>, ExactError> {
        relaxed_objective(self.build(None, false).0)
    }

    /// Whether some type counts with at most `k` members cover the needs, and
    /// the coalition when they do.
    fn feasible(&self, k: usize, limit: Option<Duration>) -> Result<Outcome, ExactError> {
        let (lp, slots) = self.build(Some(k), true);
        let mut options = SolveOptions::default();
        options.time_limit = limit.map(|t| t.max(Duration::from_millis(1)));
        let outcome = match lp.solve_with(options) {
            Ok(o) => o,
            Err(microlp::Error::Infeasible) => return Ok(Outcome::Infeasible),
            Err(e) => return Err(ExactError::Solver(e.to_string())),
        };
        let Some(solution) = outcome.solution() else {
            return Ok(Outcome::Stopped);
        };
        let mut pairs = Vec::new();
        for (t, mine) in self.types.iter().zip(&slots) {
            let mut members = t.members.iter();
            for &(team, v) in mine {
                let n = solution.var_value_raw(v).round().max(0.0) as usize;
                pairs.extend(members.by_ref().take(n).map(|&i| (i as u32, team)));
            }
        }
        let forced_team = slots
            .get(self.types.len())
            .filter(|_| self.cover.forced.is_some())
            .and_then(|mine| {
                let on = |v: Variable| solution.var_value_raw(v) > 0.5;
                mine.iter().find(|&&(_, v)| on(v)).map(|&(t, _)| t)
            })
            .unwrap_or(0);
        Ok(Outcome::Found(Fewest::Found { pairs, forced_team }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::exact::cases::{random_subtasks_problem, teams_cover};
    use crate::core::problem::Scratch;
    use rand::SeedableRng;

    /// The fewest members of `pool` forming a feasible coalition, by trying
    /// every subset.
    fn brute(p: &Problem, pool: &[usize], most: usize) -> Option<usize> {
        let mut scratch = Scratch::default();
        let mut best: Option<usize> = None;
        for mask in 1u32..(1 << pool.len()) {
            let n = mask.count_ones() as usize;
            if n > most || best.is_some_and(|b| n >= b) {
                continue;
            }
            let members: Vec<u32> = (0..pool.len())
                .filter(|&j| mask >> j & 1 == 1)
                .map(|j| pool[j] as u32)
                .collect();
            if p.evaluate(&members, &mut scratch).feasible {
                best = Some(n);
            }
        }
        best
    }

    #[test]
    fn fewest_members_match_brute_force_in_subtasks_coverage() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(41);
        let (mut found, mut split) = (0, 0);
        for case in 0..120 {
            let p = random_subtasks_problem(&mut rng, case, 12);
            let pool: Vec<usize> = (0..p.len())
                .filter(|&i| p.time_of(i) <= p.thresholds.max_time)
                .collect();
            let most = p.thresholds.max_robots;
            let want = brute(&p, &pool, most);
            let cover = Cover::subtasks(&p, None);
            // Without a wall time the joint program is not run: the answer is
            // then either the teams-one-at-a-time minimum or a halt. With one,
            // a day that no case comes near, so the answer never depends on
            // the machine's speed: it must be the brute force's.
            let mut untimed = || Some(None);
            let quick = fewest(&p, &pool, &cover, most, &mut untimed).unwrap();
            let mut timed = || Some(Some(Duration::from_secs(86_400)));
            let full = fewest(&p, &pool, &cover, most, &mut timed).unwrap();
            for (got, what) in [(&quick, "untimed"), (&full, "timed")] {
                match got {
                    Fewest::Found { pairs, .. } => {
                        let members: Vec<u32> = pairs.iter().map(|q| q.0).collect();
                        let teams: Vec<u16> = pairs.iter().map(|q| q.1).collect();
                        assert!(teams_cover(&p, &members, &teams), "case {case} {what}");
                        assert_eq!(Some(pairs.len()), want, "case {case} {what}");
                    }
                    Fewest::Infeasible => assert_eq!(want, None, "case {case} {what}"),
                    Fewest::Halted => assert_eq!(what, "untimed", "case {case}"),
                }
            }
            found += usize::from(want.is_some());
            split += usize::from(matches!(quick, Fewest::Found { .. }));
        }
        assert!(found >= 40, "only {found} cases had a feasible coalition");
        assert!(
            split >= 20,
            "teams one at a time decided only {split} cases"
        );
    }
}
