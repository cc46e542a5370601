//! The cheapest coalition in coverage `subtasks`, team by team.
//!
//! A program with a variable per robot and sub-task took seconds at 1,000
//! robots; each team alone is a plain cover ([`Problem::team_alone`]), which
//! the single-cover machinery of [`super::single_objective`] solves in milliseconds.
//!
//! # Method
//!
//! The teams of a feasible coalition are disjoint, and team `t`'s members
//! cover team `t`'s requirement (its `same` constraints included). So the sum
//! over the teams of each team's cheapest cover, each found alone over the
//! candidates, bounds the cost of every feasible coalition from below; and
//! when those covers share no robot their union is a feasible coalition (its
//! teams the witness) of exactly that cost: the cheapest.
//!
//! When they share a robot `r` (in teams `T`), the search branches: in child
//! `j`, `r` may serve team `T_j` only (the other teams of `T` re-solved
//! without it). Every coalition keeps `r` in at most one team, so the children
//! together hold every coalition, and each child's sum of team optima bounds
//! its coalitions. Nodes are taken best bound first; the first one whose
//! covers are disjoint is the cheapest coalition. A coalition found on the way
//! by staffing the teams one after the other (the dearest first, each without
//! the robots the earlier ones took) is an upper bound: a node bounded at or
//! above it is cut, and when every open node is, that coalition is the
//! cheapest.
//!
//! What it gives up: ties in cost are not broken by count or time (the first
//! cheapest found is kept), and a union breaking `max_robots` ends the proof
//! (the best coalition known is returned, not proven). Every team program
//! counts against [`ExactLimits`]; at most [`NODES`] nodes are expanded.
//!
//! # References
//!
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (best-bound branch and bound).
//! - M. Guignard, S. Kim, "Lagrangean decomposition: a model yielding stronger
//!   Lagrangean bounds", Mathematical Programming 39, 1987 (splitting a
//!   program into blocks whose optima add up to a bound, copies of a variable
//!   made to agree by branching).
use super::single_objective::{min_cost_in, Extreme, ExtremeResult};
use super::{ExactError, ExactLimits};
use crate::core::problem::{Problem, Scratch};
use std::collections::HashMap;
use std::time::Instant;

/// Most nodes the search expands.
pub const NODES: usize = 64;

/// Every team's cheapest cover given its excluded candidates.
#[derive(Debug, Clone)]
struct Node {
    /// Per team: candidates it may not use (sorted).
    excluded: Vec<Vec<usize>>,
    /// Per team: its cheapest cover (sorted members) and cost.
    covers: Vec<(Vec<u32>, f64)>,
}

impl Node {
    fn bound(&self) -> f64 {
        self.covers.iter().map(|c| c.1).sum()
    }

    /// A robot in two or more teams' covers, with those teams.
    fn conflict(&self) -> Option<(u32, Vec<usize>)> {
        for (t, (members, _)) in self.covers.iter().enumerate() {
            for &m in members {
                let teams: Vec<usize> = (0..self.covers.len())
                    .filter(|&u| u == t || self.covers[u].0.binary_search(&m).is_ok())
                    .collect();
                if teams.len() > 1 {
                    return Some((m, teams));
                }
            }
        }
        None
    }
}

/// What solving one team gave.
enum Team {
    Cover(Vec<u32>, f64),
    /// No cover of that team exists (proven).
    None,
    /// A limit stopped it, or its cover is not proven cheapest.
    Halted,
}

/// Team covers kept from one search to the next over fewer candidates (the
/// searches of a time staircase, each over the candidates arriving before a
/// smaller bound): a team's cheapest cover with some candidates excluded stays
/// its cheapest over any smaller pool that still holds it, and a team with no
/// cover has none over a smaller pool. So a search looks a team up first and
/// solves its program only when the cover kept has a member outside its pool.
#[derive(Debug, Default)]
pub struct TeamCovers {
    /// Every team's problem alone (built once).
    alone: Vec<Problem>,
    /// Per (team, excluded candidates): the time bound of the search that
    /// solved it, and the cheapest cover it proved over its pool (`None`: no
    /// cover exists there).
    known: HashMap<(usize, Vec<usize>), (f64, Option<Cover>)>,
}

/// A team's cover: its members (sorted) and their cost.
type Cover = (Vec<u32>, f64);

/// The search's fixed parts and its work so far.
struct Search<'a> {
    problem: &'a Problem,
    covers: &'a mut TeamCovers,
    pool: Vec<usize>,
    /// The pool's candidates arrive strictly before this.
    before: f64,
    limits: &'a ExactLimits,
    start: Instant,
    programs: u64,
    scratch: Scratch,
}

impl Search<'_> {
    /// Team `t`'s cheapest cover without the candidates of `excluded`: the
    /// one kept ([`TeamCovers`]) when its members are all in the pool, else
    /// solved (and kept when proven).
    fn team(&mut self, t: usize, excluded: &[usize]) -> Result<Team, ExactError> {
        let key = (t, excluded.to_vec());
        let before = self.before;
        // Kept from a search over at least this pool (a bound no smaller).
        match self.covers.known.get(&key).filter(|k| k.0 >= before) {
            Some((_, None)) => return Ok(Team::None),
            Some((_, Some((m, c))))
                if m.iter().all(|&i| self.problem.time_of(i as usize) < before) =>
            {
                return Ok(Team::Cover(m.clone(), *c));
            }
            _ => {}
        }
        let found = self.solve_team(t, excluded)?;
        match &found {
            Team::Cover(m, c) => {
                self.covers
                    .known
                    .insert(key, (before, Some((m.clone(), *c))));
            }
            Team::None => {
                self.covers.known.insert(key, (before, None));
            }
            Team::Halted => {}
        }
        Ok(found)
    }

    /// Team `t`'s cheapest cover without the candidates of `excluded`, by its
    /// program.
    fn solve_team(&mut self, t: usize, excluded: &[usize]) -> Result<Team, ExactError> {
        let Some(limits) = self.limits.left(self.start, self.programs) else {
            return Ok(Team::Halted);
        };
        let pool: Vec<usize> = self
            .pool
            .iter()
            .copied()
            .filter(|i| excluded.binary_search(i).is_err())
            .collect();
        let r = min_cost_in(&self.covers.alone[t], &pool, &limits)?;
        self.programs += r.programs;
        Ok(match (r.proven, r.best) {
            (true, Some(b)) => Team::Cover(b.members, b.eval.point[1]),
            (true, None) => Team::None,
            (false, _) => Team::Halted,
        })
    }

    /// The coalition of the node's disjoint covers, checked (`None` when it
    /// breaks `max_robots`).
    fn union(&mut self, node: &Node) -> Result<Option<Extreme>, ExactError> {
        let pairs: Vec<(u32, u16)> = node
            .covers
            .iter()
            .enumerate()
            .flat_map(|(t, c)| c.0.iter().map(move |&m| (m, t as u16)))
            .collect();
        if pairs.len() > self.problem.thresholds.max_robots {
            return Ok(None);
        }
        let (members, teams, eval) = super::checked(self.problem, pairs, &mut self.scratch)?;
        Ok(Some(Extreme {
            members,
            eval,
            teams,
        }))
    }

    /// The teams staffed one after the other, the dearest cover first, each
    /// without the robots the earlier ones took: a feasible coalition when
    /// every team still finds a cover (and the union fits `max_robots`).
    fn one_after_another(&mut self, root: &Node) -> Result<Option<Extreme>, ExactError> {
        let mut order: Vec<usize> = (0..root.covers.len()).collect();
        order.sort_by(|&a, &b| root.covers[b].1.total_cmp(&root.covers[a].1));
        let mut node = root.clone();
        let mut taken: Vec<usize> = Vec::new();
        for t in order {
            let mut excluded = node.excluded[t].clone();
            excluded.extend(&taken);
            excluded.sort_unstable();
            excluded.dedup();
            let clash = node.covers[t]
                .0
                .iter()
                .any(|m| taken.binary_search(&(*m as usize)).is_ok());
            if clash {
                match self.team(t, &excluded)? {
                    Team::Cover(m, c) => node.covers[t] = (m, c),
                    Team::None | Team::Halted => return Ok(None),
                }
            }
            taken.extend(node.covers[t].0.iter().map(|&m| m as usize));
            taken.sort_unstable();
        }
        self.union(&node)
    }
}

/// The cheapest feasible coalition of a problem in coverage `subtasks` with
/// two or more teams (see the module docs); `None` for any other problem.
pub fn min_cost_by_teams(
    problem: &Problem,
    limits: &ExactLimits,
) -> Option<Result<ExtremeResult, ExactError>> {
    min_cost_by_teams_before(problem, limits, f64::INFINITY)
}

/// [`min_cost_by_teams`] over the candidates arriving strictly before
/// `before` (and by `max_time`): the cheapest coalition whose time is less
/// than `before`.
pub fn min_cost_by_teams_before(
    problem: &Problem,
    limits: &ExactLimits,
    before: f64,
) -> Option<Result<ExtremeResult, ExactError>> {
    min_cost_by_teams_within(problem, limits, before, &mut TeamCovers::default())
}

/// [`min_cost_by_teams_before`] with the team covers of earlier searches of
/// the same problem (those over pools at least as large are used), which it
/// extends.
pub fn min_cost_by_teams_within(
    problem: &Problem,
    limits: &ExactLimits,
    before: f64,
    covers: &mut TeamCovers,
) -> Option<Result<ExtremeResult, ExactError>> {
    if covers.alone.is_empty() {
        covers.alone = (0..problem.teams())
            .map(|t| problem.team_alone(t))
            .collect::<Option<_>>()?;
    }
    if covers.alone.is_empty() {
        return None;
    }
    let pool = (0..problem.len())
        .filter(|&i| problem.time_of(i) <= problem.thresholds.max_time)
        .filter(|&i| problem.time_of(i) < before)
        .collect();
    let mut s = Search {
        problem,
        covers,
        pool,
        before,
        limits,
        start: Instant::now(),
        programs: 0,
        scratch: Scratch::default(),
    };
    Some(search(&mut s))
}

/// The best-bound search of the module docs.
fn search(s: &mut Search) -> Result<ExtremeResult, ExactError> {
    super::check_model(s.problem)?;
    let mut result = ExtremeResult {
        best: None,
        proven: true,
        bound: 0.0,
        programs: 0,
        candidates: s.pool.len(),
    };
    let Some(root) = s.root(&mut result)? else {
        return Ok(finish(result, s));
    };
    result.bound = root.bound();
    let max_cost = s.problem.thresholds.max_cost;
    let tol = |c: f64| 1e-9 * (1.0 + c.abs());
    if root.conflict().is_some() {
        result.best = s
            .one_after_another(&root)?
            .filter(|b| b.eval.point[1] <= max_cost + tol(max_cost));
    }
    let mut open = vec![root];
    let mut expanded = 0;
    loop {
        // The open node of the least bound.
        let Some(at) = (0..open.len()).min_by(|&a, &b| open[a].bound().total_cmp(&open[b].bound()))
        else {
            return Ok(finish(result, s)); // every node cut or dead: proven
        };
        let lower = open[at].bound();
        let upper = result.best.as_ref().map(|b| b.eval.point[1]);
        if upper.is_some_and(|u| lower >= u - tol(u)) || lower > max_cost + tol(max_cost) {
            // Nothing open beats the best known (or fits the cost cap).
            if result.best.is_some() {
                result.bound = result.best.as_ref().map_or(lower, |b| b.eval.point[1]);
            }
            return Ok(finish(result, s));
        }
        result.bound = result.bound.max(lower);
        let node = open.swap_remove(at);
        let Some((robot, shared)) = node.conflict() else {
            match s.union(&node)? {
                Some(best) => {
                    result.bound = best.eval.point[1];
                    result.best = Some(best);
                }
                None => result.proven = false,
            }
            return Ok(finish(result, s));
        };
        expanded += 1;
        if expanded > NODES || !s.branch(&node, robot as usize, &shared, &mut open)? {
            result.proven = false;
            return Ok(finish(result, s));
        }
    }
}

impl Search<'_> {
    /// Every team's cheapest cover over the whole pool; `None` when a team
    /// has none (or a limit stopped it: then `result` is not proven).
    fn root(&mut self, result: &mut ExtremeResult) -> Result<Option<Node>, ExactError> {
        let teams = self.covers.alone.len();
        let mut root = Node {
            excluded: vec![Vec::new(); teams],
            covers: Vec::with_capacity(teams),
        };
        for t in 0..teams {
            match self.team(t, &[])? {
                Team::Cover(m, c) => root.covers.push((m, c)),
                Team::None => return Ok(None),
                Team::Halted => {
                    result.proven = false;
                    return Ok(None);
                }
            }
        }
        Ok(Some(root))
    }

    /// The children of `node` on `robot`, which the teams `shared` all use:
    /// in each, the robot serves one team of `shared` only (the others
    /// re-solved without it); those where a team finds no cover are dropped,
    /// the others pushed to `open`. False when a limit stopped it.
    fn branch(
        &mut self,
        node: &Node,
        robot: usize,
        shared: &[usize],
        open: &mut Vec<Node>,
    ) -> Result<bool, ExactError> {
        'children: for &keep in shared {
            let mut child = node.clone();
            for &t in shared.iter().filter(|&&t| t != keep) {
                let excluded = &mut child.excluded[t];
                if let Err(at) = excluded.binary_search(&robot) {
                    excluded.insert(at, robot);
                }
                let excluded = child.excluded[t].clone();
                match self.team(t, &excluded)? {
                    Team::Cover(m, c) => child.covers[t] = (m, c),
                    Team::None => continue 'children,
                    Team::Halted => return Ok(false),
                }
            }
            open.push(child);
        }
        Ok(true)
    }
}

fn finish(mut result: ExtremeResult, s: &Search) -> ExtremeResult {
    result.programs = s.programs;
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The least cost of a feasible coalition within the thresholds, by
    /// trying every subset.
    fn brute(p: &Problem) -> Option<f64> {
        brute_before(p, f64::INFINITY)
    }

    /// [`brute`] over the coalitions arriving strictly before `before`.
    fn brute_before(p: &Problem, before: f64) -> Option<f64> {
        let n = p.len();
        let mut scratch = Scratch::default();
        let mut best: Option<f64> = None;
        for mask in 1u32..(1 << n) {
            let members: Vec<u32> = (0..n as u32).filter(|&i| mask >> i & 1 == 1).collect();
            let e = p.evaluate(&members, &mut scratch);
            if e.feasible
                && e.point[0] < before
                && p.thresholds.violated(&e.point).is_none()
                && best.is_none_or(|b| e.point[1] < b)
            {
                best = Some(e.point[1]);
            }
        }
        best
    }

    /// The covers kept from one bound to the next give the cheapest cost of
    /// every bound of a time staircase, as a search from nothing does.
    #[test]
    fn kept_covers_give_the_fresh_costs() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(41);
        let mut steps = 0;
        for case in 0..80 {
            let p = super::super::cases::random_subtasks_problem(&mut rng, case, 12);
            let mut covers = TeamCovers::default();
            let mut before = f64::INFINITY;
            loop {
                let none = ExactLimits::none();
                let Some(Ok(kept)) = min_cost_by_teams_within(&p, &none, before, &mut covers)
                else {
                    break;
                };
                let fresh = min_cost_by_teams_before(&p, &none, before)
                    .unwrap()
                    .unwrap();
                let cost = |r: &ExtremeResult| r.best.as_ref().map(|b| b.eval.point[1]);
                assert_eq!(kept.proven, fresh.proven, "case {case}");
                match (cost(&kept), cost(&fresh)) {
                    (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-9, "case {case}"),
                    (None, None) => break,
                    other => panic!("case {case}: {other:?}"),
                }
                steps += 1;
                let Some(b) = kept.best else { break };
                before = b.eval.point[0];
            }
        }
        assert!(steps >= 30, "only {steps} steps");
    }

    /// Within a time bound: the cheapest coalition arriving strictly before
    /// it, by brute force over the candidates that do.
    #[test]
    fn cheapest_before_a_time_matches_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(37);
        let mut compared = 0;
        for case in 0..120 {
            let p = super::super::cases::random_subtasks_problem(&mut rng, case, 12);
            let Some(Ok(all)) = min_cost_by_teams(&p, &ExactLimits::none()) else {
                continue;
            };
            let Some(first) = all.best.filter(|_| all.proven) else {
                continue;
            };
            // The bound: the cheapest coalition's own time (so that it is excluded).
            let before = first.eval.point[0];
            let r = min_cost_by_teams_before(&p, &ExactLimits::none(), before)
                .unwrap()
                .unwrap();
            if !r.proven {
                continue;
            }
            match (r.best.as_ref(), brute_before(&p, before)) {
                (Some(b), Some(w)) => {
                    assert!(b.eval.point[0] < before, "case {case}");
                    assert!((b.eval.point[1] - w).abs() <= 1e-9, "case {case}");
                    compared += 1;
                }
                (None, None) => {}
                other => panic!("case {case}: {other:?}"),
            }
        }
        assert!(
            compared >= 15,
            "only {compared} cases had an earlier coalition"
        );
    }

    #[test]
    fn cheapest_cost_matches_brute_force_in_subtasks_coverage() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(31);
        let (mut found, mut branched) = (0, 0);
        for case in 0..120 {
            let p = super::super::cases::random_subtasks_problem(&mut rng, case, 12);
            let Some(r) = min_cost_by_teams(&p, &ExactLimits::none()) else {
                continue;
            };
            let r = r.unwrap();
            let want = brute(&p);
            if !r.proven {
                // Only a union above max_robots ends the proof.
                assert!(
                    r.best.is_none_or(|b| Some(b.eval.point[1]) >= want),
                    "case {case}"
                );
                continue;
            }
            let got = r.best.as_ref().map(|b| b.eval.point[1]);
            match (got, want) {
                (Some(g), Some(w)) => {
                    assert!((g - w).abs() <= 1e-9, "case {case}: {g} vs {w}");
                    assert!(
                        (r.bound - w).abs() <= 1e-9,
                        "case {case}: bound {}",
                        r.bound
                    );
                    found += 1;
                }
                (None, None) => {}
                other => panic!("case {case}: {other:?}"),
            }
            branched += usize::from(r.programs > 3 * p.teams() as u64);
        }
        assert!(found >= 40, "only {found} cases had a coalition");
        assert!(branched >= 5, "only {branched} cases branched");
    }
}
