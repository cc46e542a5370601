//! Drop and swap moves on the front's coalitions, after the search.
//!
//! A coalition on the search's front is often one member away from a cheaper
//! one of the same time and count: the search draws members at random, and
//! the staircases' programs give the cheapest coalition of a time, not of every
//! count. So every coalition of the repository is improved by single-member
//! moves, each keeping it feasible:
//!
//! - *drop* the dearest member whose team (the whole coalition in coverage
//!   `task`) still covers its requirement without it;
//! - else *swap* a member, the dearest first, for the cheapest candidate
//!   outside the coalition that costs less, arrives no later than the
//!   coalition's time, and keeps the member's team covering its requirement.
//!
//! Every move lowers the cost and raises neither the time nor the count, so
//! the result weakly dominates the coalition it starts from; it is verified
//! as the exact algorithm's solutions are (`exact::checked`: its
//! teams as a witness in coverage `subtasks`, the evaluation in coverage
//! `task`) and offered to the repository. Without `different` constraints a
//! team's extended sums covering its requirement is exactly feasibility (see
//! [`super::exact`]), which is what the moves check.
//!
//! What it gives up: one member at a time (a coalition that needs two members
//! exchanged at once stays as it is); with `different` constraints and above
//! [`POLISH_UP_TO`] candidates it does not run.
//!
//! # References
//!
//! - E. Aarts, J. K. Lenstra (eds.), "Local Search in Combinatorial
//!   Optimization", Wiley 1997 (neighbourhoods of single exchanges).
//! - L. Paquete, T. Stützle, "A two-phase local search for the biobjective
//!   traveling salesman problem", EMO 2003 (local search from the points of a
//!   front, each kept when not dominated).
use super::archive::Archive;
use super::exact::checked;
use super::problem::{Problem, Scratch, CAP_TOL};

/// Candidates up to which the moves run (as the staircases of
/// [`super::interior`]).
pub const POLISH_UP_TO: usize = 2_500;

/// Improves every coalition of `archive` by the moves of the module docs and
/// offers the results to it; returns how many it offered.
pub fn polish(problem: &Problem, archive: &mut Archive) -> usize {
    if problem.len() > POLISH_UP_TO || problem.has_different() || problem.is_empty() {
        return 0;
    }
    let mut by_cost: Vec<u32> = (0..problem.len() as u32).collect();
    by_cost.sort_by(|&a, &b| {
        problem
            .cost_of(a as usize)
            .total_cmp(&problem.cost_of(b as usize))
            .then(a.cmp(&b))
    });
    // Per team, its requirement's positive extended columns.
    let columns: Vec<Vec<usize>> = (0..problem.teams())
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
    let mut scratch = Scratch::default();
    let starts: Vec<(Vec<u32>, Vec<u16>)> = archive
        .entries()
        .iter()
        .map(|e| (e.members.clone(), e.teams.clone()))
        .collect();
    let mut offered = 0;
    for (members, teams) in starts {
        let teams = match (problem.team_rules(), teams.len() == members.len()) {
            (None, _) => vec![0; members.len()],
            (Some(_), true) => teams,
            (Some(_), false) => match problem.assign(&members, &mut scratch) {
                Some(t) => t,
                None => continue,
            },
        };
        let mut mv = Moves::new(problem, &columns, members, teams);
        // The start improved, then ever earlier: the latest member replaced
        // by an earlier one, and the moves again under the new time.
        let mut changed = mv.settle(&by_cost);
        for _ in 0..=ADVANCES {
            if changed {
                // Verified: the teams as a witness, or the evaluation.
                let within = checked(problem, mv.pairs(), &mut scratch)
                    .ok()
                    .filter(|c| problem.thresholds.violated(&c.2.point).is_none());
                if let Some((members, teams, eval)) = within {
                    archive.offer_with_teams(&members, &eval, &teams);
                    offered += 1;
                }
            }
            if !mv.advance(&by_cost) {
                break;
            }
            mv.settle(&by_cost);
            changed = true;
        }
    }
    offered
}

/// Times each coalition is moved earlier (see `Moves::advance`).
pub const ADVANCES: usize = 32;

/// A coalition under moves: its members and their teams, each team's
/// extended sums.
struct Moves<'a> {
    problem: &'a Problem,
    members: Vec<u32>,
    teams: Vec<u16>,
    sums: Vec<Vec<f64>>,
    /// Per team, its requirement's positive extended columns.
    columns: &'a [Vec<usize>],
    inside: Vec<bool>,
}

impl<'a> Moves<'a> {
    fn new(
        problem: &'a Problem,
        columns: &'a [Vec<usize>],
        members: Vec<u32>,
        teams: Vec<u16>,
    ) -> Self {
        let width = problem.ext_requirement().len();
        let mut sums = vec![vec![0.0; width]; columns.len()];
        let mut inside = vec![false; problem.len()];
        for (&m, &t) in members.iter().zip(&teams) {
            let row = problem.ext_row(m as usize);
            for (s, r) in sums[t as usize].iter_mut().zip(row) {
                *s += r;
            }
            inside[m as usize] = true;
        }
        Moves {
            problem,
            members,
            teams,
            sums,
            columns,
            inside,
        }
    }

    /// The coalition's time: its latest member's arrival.
    fn time(&self) -> f64 {
        self.problem.objectives(&self.members)[0]
    }

    /// Drops and swaps under the coalition's time until none applies; true
    /// when one did.
    fn settle(&mut self, by_cost: &[u32]) -> bool {
        let time = self.time();
        let mut moved = false;
        while self.drop_one() || self.swap_one(by_cost, time) {
            moved = true;
        }
        moved
    }

    /// Replaces the latest member by the cheapest candidate arriving strictly
    /// earlier that keeps its team covering; false when there is none.
    fn advance(&mut self, by_cost: &[u32]) -> bool {
        let p = self.problem;
        let Some(j) = (0..self.members.len()).max_by(|&a, &b| {
            let (ma, mb) = (self.members[a] as usize, self.members[b] as usize);
            p.time_of(ma).total_cmp(&p.time_of(mb)).then(ma.cmp(&mb))
        }) else {
            return false;
        };
        let (m, t) = (self.members[j], self.teams[j] as usize);
        let before = p.time_of(m as usize);
        let found = by_cost.iter().copied().find(|&r| {
            !self.inside[r as usize] && p.time_of(r as usize) < before && self.covers(t, m, Some(r))
        });
        match found {
            Some(r) => {
                self.apply(j, Some(r));
                true
            }
            None => false,
        }
    }

    /// The members with their teams.
    fn pairs(&self) -> Vec<(u32, u16)> {
        self.members
            .iter()
            .copied()
            .zip(self.teams.iter().copied())
            .collect()
    }

    /// Whether team `t` still covers its requirement with `out` leaving it
    /// and `join` (when given) joining it.
    fn covers(&self, t: usize, out: u32, join: Option<u32>) -> bool {
        let req = self.problem.team_requirement(t);
        let row_out = self.problem.ext_row(out as usize);
        let row_in = join.map(|j| self.problem.ext_row(j as usize));
        self.columns[t].iter().all(|&k| {
            let add = row_in.map_or(0.0, |r| r[k]);
            self.sums[t][k] - row_out[k] + add >= req[k] - CAP_TOL
        })
    }

    /// Positions of the members, dearest first.
    fn dearest_first(&self) -> Vec<usize> {
        let p = self.problem;
        let mut order: Vec<usize> = (0..self.members.len()).collect();
        order.sort_by(|&a, &b| {
            let (ma, mb) = (self.members[a] as usize, self.members[b] as usize);
            p.cost_of(mb).total_cmp(&p.cost_of(ma)).then(ma.cmp(&mb))
        });
        order
    }

    /// Drops the dearest member its team can do without (never the last one).
    fn drop_one(&mut self) -> bool {
        if self.members.len() <= 1 {
            return false;
        }
        for j in self.dearest_first() {
            let (m, t) = (self.members[j], self.teams[j] as usize);
            if self.covers(t, m, None) {
                self.apply(j, None);
                return true;
            }
        }
        false
    }

    /// Swaps the dearest member that has a cheaper replacement arriving by
    /// `time` for the cheapest one.
    fn swap_one(&mut self, by_cost: &[u32], time: f64) -> bool {
        let p = self.problem;
        for j in self.dearest_first() {
            let (m, t) = (self.members[j], self.teams[j] as usize);
            let cost_m = p.cost_of(m as usize);
            let found = by_cost
                .iter()
                .copied()
                .take_while(|&r| p.cost_of(r as usize) < cost_m)
                .find(|&r| {
                    !self.inside[r as usize]
                        && p.time_of(r as usize) <= time
                        && self.covers(t, m, Some(r))
                });
            if let Some(r) = found {
                self.apply(j, Some(r));
                return true;
            }
        }
        false
    }

    /// Member `j` leaves (for `join`, in its team, when given).
    fn apply(&mut self, j: usize, join: Option<u32>) {
        let p = self.problem;
        let (m, t) = (self.members[j], self.teams[j] as usize);
        for (s, r) in self.sums[t].iter_mut().zip(p.ext_row(m as usize)) {
            *s -= r;
        }
        self.inside[m as usize] = false;
        match join {
            Some(r) => {
                for (s, x) in self.sums[t].iter_mut().zip(p.ext_row(r as usize)) {
                    *s += x;
                }
                self.inside[r as usize] = true;
                self.members[j] = r;
            }
            None => {
                self.members.swap_remove(j);
                self.teams.swap_remove(j);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::extremes::quick;
    use crate::core::generate::generate;
    use crate::core::model::{Coverage, CriteriaWeights, Robot, SubTask, Task};
    use crate::core::pareto::weakly_dominates;
    use crate::core::problem::{filter_robots, FeasibilityWeights};

    fn problem(robots: usize, seed: u64, coverage: Coverage) -> Problem {
        let mut s = generate(robots, seed, 3);
        s.task.coverage = coverage;
        let c = filter_robots(&s.robots, s.task.min_battery);
        Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default())
    }

    fn robot(id: &str, sensing: f64, cost: f64, distance: f64) -> Robot {
        Robot {
            id: id.into(),
            sensing: vec![sensing, 0.0],
            actuating: vec![0.0, 0.0],
            battery: 1.0,
            speed: 1.0,
            cost,
            position: [distance, 0.0, 0.0],
        }
    }

    /// r0 + r1 drops r1, swaps r0 for the cheaper r2 (same time), then moves
    /// earlier to r3: the repository ends with {r2} and {r3}.
    #[test]
    fn a_coalition_drops_swaps_and_moves_earlier() {
        let robots = [
            robot("r0", 2.0, 10.0, 10.0),
            robot("r1", 1.0, 1.0, 10.0),
            robot("r2", 2.0, 3.0, 10.0),
            robot("r3", 2.0, 5.0, 5.0),
        ];
        let task = Task {
            id: "t".into(),
            target: [0.0, 0.0, 0.0],
            subtasks: vec![SubTask {
                name: "x".into(),
                sensing: vec![2.0, 0.0],
                actuating: vec![0.0, 0.0],
            }],
            locational_constraints: Vec::new(),
            max_robots: 10,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
            coverage: Coverage::Task,
        };
        let p = Problem::new(&robots, &[0, 1, 2, 3], &task, FeasibilityWeights::default());
        let mut archive = Archive::new();
        let start = [0u32, 1];
        let eval = p.evaluate(&start, &mut Scratch::default());
        archive.offer_with_teams(&start, &eval, &[]);
        assert_eq!(polish(&p, &mut archive), 2);
        let mut sets: Vec<Vec<u32>> = archive
            .entries()
            .iter()
            .map(|e| e.members.clone())
            .collect();
        sets.sort();
        assert_eq!(sets, vec![vec![2], vec![3]]);
    }

    /// Every coalition the moves offer is feasible, and every start is
    /// weakly dominated by the repository afterwards; the greedy and fastest
    /// seeds of these scenarios are improved (the moves apply).
    #[test]
    fn moves_keep_coalitions_feasible_and_dominate_their_starts() {
        for coverage in [Coverage::Task, Coverage::Subtasks] {
            let mut offered = 0;
            for seed in 1..=3 {
                let p = problem(300, seed, coverage);
                let mut archive = Archive::new();
                let starts = quick(&p);
                let mut scratch = Scratch::default();
                for s in &starts {
                    let eval = p.evaluate(&s.members, &mut scratch);
                    assert!(eval.feasible);
                    archive.offer_with_teams(&s.members, &eval, &s.teams);
                }
                offered += polish(&p, &mut archive);
                for e in archive.entries() {
                    assert!(
                        p.evaluate(&e.members, &mut scratch).feasible,
                        "{coverage:?}"
                    );
                    if let Some(rules) = p.team_rules() {
                        assert!(rules.verify(&p, &e.members, &e.teams, scratch.teams_mut()));
                    }
                }
                for s in &starts {
                    let start = p.objectives(&s.members);
                    assert!(
                        archive
                            .entries()
                            .iter()
                            .any(|e| weakly_dominates(&e.eval.point, &start)),
                        "{coverage:?} seed {seed}: a start lost"
                    );
                }
            }
            assert!(offered > 0, "{coverage:?}: no move applied");
        }
    }
}
