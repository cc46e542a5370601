//! Coalition repair: when members of an active coalition are lost (a member
//! went `OFFLINE`, or a `TaskEvent` FAILED named some members), find
//! replacements among the idle candidates that restore the task's capability
//! requirements and locational constraints, keeping every remaining member.
//!
//! This is a small optimization over the remaining robots, not a new solve:
//!
//! 1. The problem is built over the remaining members (fixed, always kept) and
//!    the idle candidates whose own arrival time and cost are within the task's
//!    `max_time` / `max_cost` (a member over either would break the threshold
//!    by itself).
//! 2. Greedy cover: while the coalition is infeasible, add the candidate that
//!    covers most of the remaining shortfall, relative to each requirement,
//!    over every positive column of the extended rows (the capability sums and
//!    the carriers' sums of every `same` constraint); ties go to the earlier
//!    arrival, then the lower cost, then the candidate order (ids sorted).
//!    When only `different` constraints are unmet (sums alone cannot decide
//!    them), add the candidate that meets most constraints, ties as above.
//! 3. Trim: drop added members, slowest first, while the coalition stays
//!    feasible (every objective can only improve).
//! 4. Feasibility is checked exactly with [`Problem::evaluate`], and the
//!    result against `max_robots`, `max_time` and `max_cost`.
//!
//! The members are then split among the sub-tasks as for a solve
//! ([`split_subtasks`]). At 10,000 candidates a repair takes milliseconds.
//!
//! In coverage `subtasks` (several sub-tasks, no `different` constraint) the
//! repair keeps the teams: every remaining member stays in the team it served
//! (`kept_teams`), the greedy cover adds each candidate to the team it helps most
//! (so a lost member is replaced within its own sub-task's team where that team
//! is short), the trim drops added members whose team covers its sub-task without
//! them, and the answer's teams are the ones built (every sub-task covered).
use std::time::Instant;

use super::model::{Robot, Task};
use super::pareto::Point;
use super::problem::{FeasibilityWeights, Problem, Scratch, CAP_TOL};
use super::solve::{split_subtasks, summary, SubTaskSplit};
use super::teams::{TeamState, Teams};

/// A repaired coalition.
#[derive(Debug, Clone, PartialEq)]
pub struct Repaired {
    /// Every member (the remaining ones and the added ones), sorted.
    pub members: Vec<String>,
    /// The added members, sorted (empty when the remaining members still
    /// cover the task).
    pub added: Vec<String>,
    /// `[time, cost, robot_count]` of the repaired coalition.
    pub point: Point,
    /// The members split among the sub-tasks.
    pub subtasks: Vec<SubTaskSplit>,
    /// Idle candidates that could be added (after the threshold filter).
    pub candidates: usize,
    /// Wall time of the repair in seconds.
    pub seconds: f64,
}

/// Why no repair exists, with the number of usable candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct NoRepair {
    /// What rules out a repair.
    pub reason: String,
    /// Idle candidates that could have been added.
    pub candidates: usize,
}

/// Repairs the coalition of `task`: `kept` are the remaining members (always
/// kept), `idle` the idle candidates (already filtered by battery); see the
/// module documentation.
pub fn repair(
    kept: &[Robot],
    kept_teams: &[Option<usize>],
    idle: &[Robot],
    task: &Task,
    weights: FeasibilityWeights,
) -> Result<Repaired, NoRepair> {
    let start = Instant::now();
    let robots: Vec<Robot> = kept.iter().chain(idle.iter()).cloned().collect();
    let all: Vec<usize> = (0..robots.len()).collect();
    let problem = Problem::new(&robots, &all, task, weights);
    let th = problem.thresholds;
    let f = kept.len();
    let usable: Vec<u32> = (f..robots.len())
        .filter(|&c| problem.time_of(c) <= th.max_time && problem.cost_of(c) <= th.max_cost)
        .filter_map(|c| u32::try_from(c).ok())
        .collect();
    let r = Repair {
        problem: &problem,
        f,
        usable,
    };
    let found = match problem
        .team_rules()
        .filter(|t| !t.has_different_constraints())
    {
        Some(rules) => r.cover_teams(rules, kept_teams)?,
        None => (r.trim(r.cover()?), Vec::new()),
    };
    finish_repair(&r, task, found, start)
}

/// One repair's problem (the remaining members are candidates `0..f`, the idle
/// ones follow) and the idle candidates within the thresholds.
struct Repair<'a> {
    problem: &'a Problem,
    f: usize,
    usable: Vec<u32>,
}

impl Repair<'_> {
    fn fail(&self, reason: String) -> NoRepair {
        NoRepair {
            reason,
            candidates: self.usable.len(),
        }
    }

    /// Candidate `a` goes before `b` on equal gain: earlier arrival, then lower
    /// cost, then candidate order.
    fn better(&self, a: u32, b: u32) -> bool {
        let p = self.problem;
        let (ta, tb) = (p.time_of(a as usize), p.time_of(b as usize));
        if ta != tb {
            return ta < tb;
        }
        let (ca, cb) = (p.cost_of(a as usize), p.cost_of(b as usize));
        if ca != cb {
            return ca < cb;
        }
        a < b
    }

    /// Candidate `c` with `gain` replaces `best` (candidate, gain): a higher
    /// gain, or an equal one (within 1e-12) and [`Repair::better`].
    fn replaces(&self, best: Option<(u32, f64)>, c: u32, gain: f64) -> bool {
        match best {
            Some((b, g)) => !(g > gain + 1e-12 || (g >= gain - 1e-12 && self.better(b, c))),
            None => true,
        }
    }

    /// Sorts candidates slowest first (ties: the higher index first).
    fn slowest_first(&self, added: &mut [u32]) {
        let p = self.problem;
        added.sort_by(|&a, &b| {
            p.time_of(b as usize)
                .total_cmp(&p.time_of(a as usize))
                .then(b.cmp(&a))
        });
    }

    /// The greedy cover (coverage `task`): the remaining members, then the
    /// candidates added in order until the coalition is feasible.
    fn cover(&self) -> Result<Vec<u32>, NoRepair> {
        let (problem, f) = (self.problem, self.f);
        let th = problem.thresholds;
        let mut members: Vec<u32> = (0..f).filter_map(|i| u32::try_from(i).ok()).collect();
        let mut in_set = vec![false; problem.len()];
        for &m in &members {
            in_set[m as usize] = true;
        }
        let mut sums = vec![0.0; problem.ext_width()];
        problem.add_rows(&members, &mut sums);
        let mut scratch = Scratch::default();
        loop {
            let mut sorted = members.clone();
            sorted.sort_unstable();
            let ev = problem.evaluate(&sorted, &mut scratch);
            if ev.feasible {
                return Ok(members);
            }
            if members.len() >= th.max_robots {
                return Err(self.fail(format!(
                    "covering the task again needs more than max_robots ({}) robots: {} remain and they do not cover it (sat_T {:.2}, sat_C {:.2})",
                    th.max_robots,
                    f,
                    ev.sat_t,
                    ev.sat_c
                )));
            }
            let best = match self.best_for_deficit(&sums, &in_set) {
                Some(best) => best,
                None => self.best_for_constraints(&sorted, ev.sat_c, &in_set, &mut scratch),
            };
            let Some(c) = best else {
                return Err(self.uncoverable(&members, &in_set, &mut scratch));
            };
            in_set[c as usize] = true;
            members.push(c);
            problem.add_rows(&[c], &mut sums);
        }
    }

    /// The unused candidate covering most of the extended sums' remaining
    /// shortfall, relative to each requirement: `None` when nothing is short
    /// (only `different` constraints are unmet), `Some(None)` when no candidate
    /// helps.
    fn best_for_deficit(&self, sums: &[f64], in_set: &[bool]) -> Option<Option<u32>> {
        let problem = self.problem;
        let req = problem.ext_requirement();
        let deficit: Vec<(usize, f64)> = problem
            .ext_positive()
            .iter()
            .filter(|&&k| sums[k] < req[k] - CAP_TOL)
            .map(|&k| (k, req[k] - sums[k]))
            .collect();
        if deficit.is_empty() {
            return None;
        }
        let mut best: Option<(u32, f64)> = None;
        for &c in self.usable.iter().filter(|&&c| !in_set[c as usize]) {
            let row = problem.ext_row(c as usize);
            let gain: f64 = deficit.iter().map(|&(k, d)| row[k].min(d) / req[k]).sum();
            if gain > 1e-12 && self.replaces(best, c, gain) {
                best = Some((c, gain));
            }
        }
        Some(best.map(|b| b.0))
    }

    /// The unused candidate whose addition to `sorted` (with `sat_c`) meets the
    /// most locational constraints, if any meets more.
    fn best_for_constraints(
        &self,
        sorted: &[u32],
        sat_c: f64,
        in_set: &[bool],
        scratch: &mut Scratch,
    ) -> Option<u32> {
        let mut best: Option<(u32, f64)> = None;
        for &c in self.usable.iter().filter(|&&c| !in_set[c as usize]) {
            let mut with = sorted.to_vec();
            with.push(c);
            with.sort_unstable();
            let (_, with_c) = self.problem.satisfaction(&with, scratch);
            if with_c > sat_c + 1e-12 && self.replaces(best, c, with_c) {
                best = Some((c, with_c));
            }
        }
        best.map(|b| b.0)
    }

    /// Why even every usable candidate added cannot cover the task.
    fn uncoverable(&self, members: &[u32], in_set: &[bool], scratch: &mut Scratch) -> NoRepair {
        let mut everyone: Vec<u32> = members.to_vec();
        everyone.extend(self.usable.iter().filter(|&&c| !in_set[c as usize]));
        everyone.sort_unstable();
        let (sat_t, sat_c) = self.problem.satisfaction(&everyone, scratch);
        self.fail(format!(
            "the {} remaining member(s) and all {} usable idle candidate(s) together meet {:.0}% of the capability requirements and {:.0}% of the locational constraints",
            self.f,
            self.usable.len(),
            sat_t * 100.0,
            sat_c * 100.0
        ))
    }

    /// Drops added members, slowest first, while the coalition stays feasible;
    /// the members sorted.
    fn trim(&self, mut members: Vec<u32>) -> Vec<u32> {
        let mut scratch = Scratch::default();
        let mut added: Vec<u32> = members[self.f..].to_vec();
        self.slowest_first(&mut added);
        for c in added {
            let without: Vec<u32> = members.iter().copied().filter(|&m| m != c).collect();
            let mut sorted = without.clone();
            sorted.sort_unstable();
            if self.problem.evaluate(&sorted, &mut scratch).feasible {
                members = without;
            }
        }
        members.sort_unstable();
        members
    }

    /// The greedy cover and trim team by team (coverage `subtasks`, see the
    /// module docs): the members (sorted) and their teams.
    fn cover_teams(
        &self,
        rules: &Teams,
        kept_teams: &[Option<usize>],
    ) -> Result<(Vec<u32>, Vec<u16>), NoRepair> {
        let problem = self.problem;
        let mut state = TeamState::default();
        rules.start_with(problem, &[], &[], &mut state);
        for m in 0..self.f as u32 {
            let row = problem.ext_row(m as usize);
            let t = match kept_teams.get(m as usize).copied().flatten() {
                Some(t) if t < rules.len() => t as u16,
                _ => rules.best_for(row, &state).0,
            };
            rules.add(m, t, row, &mut state);
        }
        let mut added = Vec::new();
        while !rules.all_covered(&state) {
            let (c, t) = self.next_for_teams(rules, &state)?;
            rules.add(c, t, problem.ext_row(c as usize), &mut state);
            added.push(c);
        }
        self.slowest_first(&mut added);
        for c in added {
            rules.remove_if_spare(c, problem.ext_row(c as usize), &mut state);
        }
        Ok(state.members.iter().copied().unzip())
    }

    /// The candidate (and its team) that helps the short teams most.
    fn next_for_teams(&self, rules: &Teams, state: &TeamState) -> Result<(u32, u16), NoRepair> {
        let max_robots = self.problem.thresholds.max_robots;
        if state.members.len() >= max_robots {
            return Err(self.fail(format!(
                "staffing every sub-task again needs more than max_robots ({}) robots: {}",
                max_robots,
                short_teams(rules, state)
            )));
        }
        let mut best: Option<(u32, u16, f64)> = None;
        for &c in &self.usable {
            if state.members.binary_search_by_key(&c, |x| x.0).is_ok() {
                continue;
            }
            let (t, gain) = rules.best_for(self.problem.ext_row(c as usize), state);
            if gain > 1e-12 && self.replaces(best.map(|(b, _, g)| (b, g)), c, gain) {
                best = Some((c, t, gain));
            }
        }
        best.map(|(c, t, _)| (c, t)).ok_or_else(|| {
            self.fail(format!(
                "the remaining members and all {} usable idle candidates cannot staff every sub-task: {}",
                self.usable.len(),
                short_teams(rules, state)
            ))
        })
    }
}

/// The sub-tasks whose teams are still short in `state`, named.
fn short_teams(rules: &Teams, state: &TeamState) -> String {
    let short: Vec<&str> = (0..rules.len())
        .filter(|&t| !rules.team_covered(t, state))
        .map(|t| rules.name(t))
        .collect();
    format!("sub-task {} not staffed", short.join(", "))
}

/// The repaired coalition from its members (sorted) and, in coverage `subtasks`,
/// their teams (else empty: the split is made as for a solve); checked against
/// the thresholds.
fn finish_repair(
    r: &Repair<'_>,
    task: &Task,
    (members, teams): (Vec<u32>, Vec<u16>),
    start: Instant,
) -> Result<Repaired, NoRepair> {
    let (problem, f) = (r.problem, r.f);
    let th = problem.thresholds;
    let point = problem.objectives(&members);
    if let Some(rule) = th.violated(&point) {
        let limit = match rule {
            "max_time" => th.max_time,
            "max_cost" => th.max_cost,
            _ => th.max_robots as f64,
        };
        return Err(r.fail(format!(
            "the best repair found ({} robots, time {:.1} s, cost {:.2}) breaks {rule} ({limit})",
            members.len(),
            point[0],
            point[1]
        )));
    }
    let id = |m: u32| problem.id(m as usize).to_string();
    let mut added: Vec<String> = members
        .iter()
        .filter(|&&m| m as usize >= f)
        .map(|&m| id(m))
        .collect();
    added.sort();
    let mut sorted_ids: Vec<String> = members.iter().map(|&m| id(m)).collect();
    sorted_ids.sort();
    let subtasks = if teams.is_empty() {
        split_subtasks(problem, task, &sorted_ids)
    } else {
        summary(problem, &members, point, &teams).subtasks
    };
    Ok(Repaired {
        members: sorted_ids,
        added,
        point,
        subtasks,
        candidates: r.usable.len(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{LocationalConstraint, Relation};

    fn robot(id: &str, s: [f64; 2], a: [f64; 1], x: f64) -> Robot {
        Robot {
            battery: 0.9,
            position: [x, 0.0, 0.0],
            ..Robot::for_tests(id, &s, &a)
        }
    }

    fn task(s: [f64; 2], a: [f64; 1]) -> Task {
        Task {
            max_robots: usize::MAX,
            max_time: f64::MAX,
            max_cost: f64::MAX,
            ..Task::for_tests(&[("s", &s, &a)])
        }
    }

    fn w() -> FeasibilityWeights {
        FeasibilityWeights::default()
    }

    #[test]
    fn replaces_the_lost_capability_with_the_nearest_fitting_robot() {
        let kept = [robot("k", [1.0, 0.0], [0.0], 1.0)];
        let idle = [
            robot("far", [0.0, 1.0], [1.0], 50.0),
            robot("near", [0.0, 1.0], [1.0], 5.0),
            robot("useless", [1.0, 0.0], [0.0], 0.0),
        ];
        let r = repair(&kept, &[], &idle, &task([1.0, 1.0], [1.0]), w()).unwrap();
        assert_eq!(r.members, vec!["k", "near"]);
        assert_eq!(r.added, vec!["near"]);
        assert_eq!(r.point, [5.0, 2.0, 2.0]);
        assert_eq!(r.candidates, 3);
        assert_eq!(r.subtasks.len(), 1);
        assert!(r.subtasks[0].covered);
    }

    #[test]
    fn remaining_members_that_still_cover_need_nobody() {
        let kept = [robot("a", [2.0, 2.0], [2.0], 1.0)];
        let idle = [robot("b", [1.0, 1.0], [1.0], 0.0)];
        let r = repair(&kept, &[], &idle, &task([1.0, 1.0], [1.0]), w()).unwrap();
        assert_eq!(r.members, vec!["a"]);
        assert!(r.added.is_empty());
    }

    #[test]
    fn greedy_then_trim_drops_redundant_additions() {
        // Equal gains: greedy takes x (fastest), then y, then z; trim (slowest
        // first) keeps z and y, and finds x redundant.
        let idle = [
            robot("x", [1.0, 1.0], [0.0], 1.0),
            robot("y", [2.0, 0.0], [0.0], 2.0),
            robot("z", [0.0, 2.0], [0.0], 3.0),
        ];
        let r = repair(&[], &[], &idle, &task([2.0, 2.0], [0.0]), w()).unwrap();
        assert_eq!(r.members, vec!["y", "z"]);
        assert_eq!(r.added, vec!["y", "z"]);
    }

    #[test]
    fn no_repair_says_why() {
        let kept = [robot("k", [1.0, 0.0], [0.0], 1.0)];
        let idle = [robot("x", [1.0, 0.0], [0.0], 1.0)];
        let e = repair(&kept, &[], &idle, &task([1.0, 1.0], [0.0]), w()).unwrap_err();
        assert!(e.reason.contains("50% of the capability"), "{}", e.reason);
        assert_eq!(e.candidates, 1);
        // max_robots: one remains, the limit is one, it does not cover
        let mut t = task([1.0, 1.0], [0.0]);
        t.max_robots = 1;
        let idle = [robot("y", [0.0, 1.0], [0.0], 1.0)];
        let e = repair(&kept, &[], &idle, &t, w()).unwrap_err();
        assert!(e.reason.contains("max_robots (1)"), "{}", e.reason);
        // max_time filters candidates that are too far
        let mut t = task([1.0, 1.0], [0.0]);
        t.max_time = 10.0;
        let idle = [robot("far", [0.0, 1.0], [0.0], 100.0)];
        let e = repair(&kept, &[], &idle, &t, w()).unwrap_err();
        assert_eq!(e.candidates, 0, "{}", e.reason);
        // nothing at all
        let e = repair(&[], &[], &[], &task([1.0, 0.0], [0.0]), w()).unwrap_err();
        assert!(e.reason.contains("0 remaining"), "{}", e.reason);
    }

    #[test]
    fn locational_constraints_are_restored() {
        // same(s0, a0): the carriers of both must supply S[0] and A[0].
        let mut t = task([1.0, 0.0], [1.0]);
        t.locational_constraints = vec![LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: Relation::Same,
        }];
        let kept = [robot("s-only", [1.0, 0.0], [0.0], 1.0)];
        let idle = [
            robot("a-only", [0.0, 0.0], [1.0], 0.5),
            robot("both", [1.0, 0.0], [1.0], 20.0),
        ];
        let r = repair(&kept, &[], &idle, &t, w()).unwrap();
        assert!(r.members.contains(&"both".to_string()), "{:?}", r.members);
        // different(s0, a0): two disjoint groups
        t.locational_constraints[0].relation = Relation::Different;
        let kept = [robot("both1", [1.0, 0.0], [1.0], 1.0)];
        let idle = [
            robot("nothing", [0.0, 1.0], [0.0], 0.0),
            robot("a2", [0.0, 0.0], [1.0], 3.0),
        ];
        let r = repair(&kept, &[], &idle, &t, w()).unwrap();
        assert_eq!(r.members, vec!["a2", "both1"]);
    }
}
