//! The front's interior from exact programs, added to the scaled profile's
//! seeds next to the extremes: in coverage `task` the count-by-count
//! staircases of [`super::exact::stairs`], in coverage `subtasks` the
//! time-cost staircase found team by team ([`team_staircase_seeds`]).
//!
//! The search alone leaves most of the exact front out, while each step of a
//! staircase is one exact program of about a millisecond. So where those programs are small enough, the seeds
//! hold the steps the [`STAIRS_PROGRAMS`] budget reaches, count by count from
//! the smallest coalition's, and the search runs from them.
//!
//! What it gives up: beyond [`STAIRS_UP_TO`] candidates, above
//! [`STAIRS_MOST`] members, in coverage `subtasks` and with `different`
//! constraints it does not run (the programs are too large for the solve or
//! not the single cover it solves); within the budget the passes of larger
//! counts (the faster coalitions) are the ones cut; and a pass that adds no
//! point ends the sweep, so points with still more members can be missed.
//!
//! In coverage `subtasks` a program over every robot and sub-task is too
//! large for a solve, but the cheapest coalition arriving before a time bound
//! is the team-by-team search of [`super::exact::teamwise`] over the
//! candidates arriving before it (milliseconds at 300-2,000 robots). From no
//! bound down, each step's bound the last arrival of the step before, those
//! coalitions are the steps of the front's time-cost staircase (the count
//! left free: a step is the cheapest of its time, not the smallest). A team's
//! cover found for one bound is kept for the next while its members still
//! arrive in time ([`super::exact::teamwise::TeamCovers`]), so most steps
//! re-solve one team. What it gives and costs against the exact front is
//! measured in `results/interior.md`. What it gives up: the points between
//! the staircase and the smallest coalitions are left to the search; above
//! [`TEAM_STAIRS_UP_TO`] candidates and with `different` constraints it does
//! not run; [`TEAM_STAIRS_PROGRAMS`] cuts the fastest steps first.
//!
//! # References
//!
//! - M. Laumanns, L. Thiele, E. Zitzler, "An efficient, adaptive parameter
//!   variation scheme for metaheuristics based on the epsilon-constraint method",
//!   European Journal of Operational Research 169(3), 2006.
use super::exact::{stairs::stairs, teamwise, ExactLimits};
use super::extreme_seeds::Seeded;
use super::problem::Problem;
use std::time::{Duration, Instant};

/// Programs the staircases may solve in one solve (deterministic).
pub const STAIRS_PROGRAMS: u64 = 80;

/// The staircases run up to this many candidates.
pub const STAIRS_UP_TO: usize = 2_500;

/// Passes of at most this many members (the range of the dedicated branch
/// and bound); none when the smallest seeded coalition is larger.
pub const STAIRS_MOST: usize = 12;

/// The staircases' coalitions as seeds (empty where they do not run; see
/// the module docs): passes from the count of the smallest coalition among
/// `seeds` through that of the fastest and on while they add points, up to
/// [`STAIRS_MOST`] members, within `budget` (wall time) and
/// [`STAIRS_PROGRAMS`].
pub fn staircase_seeds(
    problem: &Problem,
    seeds: &[Seeded],
    budget: Option<Duration>,
) -> Vec<Seeded> {
    let fewest = seeds.iter().map(|s| s.members.len()).min();
    let Some(fewest) = fewest.filter(|k| (1..=STAIRS_MOST).contains(k)) else {
        return Vec::new();
    };
    if problem.len() > STAIRS_UP_TO || problem.team_rules().is_some() {
        return Vec::new();
    }
    let limits = ExactLimits {
        time: budget,
        programs: Some(STAIRS_PROGRAMS),
        ..ExactLimits::default()
    };
    let fastest = seeds
        .iter()
        .find(|s| s.what == "fastest")
        .map_or(0, |s| s.members.len());
    let Ok(found) = stairs(problem, fewest..=STAIRS_MOST, fastest, &limits) else {
        return Vec::new();
    };
    found
        .archive
        .entries()
        .iter()
        .map(|e| Seeded {
            members: e.members.clone(),
            teams: Vec::new(),
            what: "staircase",
            proven: false,
        })
        .collect()
}

/// Programs the time staircase of coverage `subtasks` may solve in one solve
/// (deterministic).
pub const TEAM_STAIRS_PROGRAMS: u64 = 400;

/// The time staircase of coverage `subtasks` runs up to this many candidates.
pub const TEAM_STAIRS_UP_TO: usize = 2_500;

/// Coverage `subtasks`: the cheapest coalition arriving before each time
/// bound, found team by team ([`teamwise::min_cost_by_teams_before`]), from no
/// bound down, each step's bound the last arrival of the one before: the
/// steps of the front's time-cost staircase (the count left free), within
/// [`TEAM_STAIRS_PROGRAMS`] and `budget`. Empty in coverage `task`, with
/// `different` constraints or above [`TEAM_STAIRS_UP_TO`] candidates.
pub fn team_staircase_seeds(problem: &Problem, budget: Option<Duration>) -> Vec<Seeded> {
    let Some(rules) = problem.team_rules() else {
        return Vec::new();
    };
    if rules.has_different_constraints() || problem.len() > TEAM_STAIRS_UP_TO {
        return Vec::new();
    }
    let start = Instant::now();
    let mut programs = 0;
    let mut before = f64::INFINITY;
    let mut out = Vec::new();
    let mut covers = teamwise::TeamCovers::default();
    let whole = ExactLimits {
        time: budget,
        programs: Some(TEAM_STAIRS_PROGRAMS),
        ..ExactLimits::default()
    };
    while programs < TEAM_STAIRS_PROGRAMS {
        let Some(limits) = whole.left(start, programs) else {
            break;
        };
        let Some(Ok(r)) = teamwise::min_cost_by_teams_within(problem, &limits, before, &mut covers)
        else {
            break;
        };
        programs += r.programs.max(1);
        let Some(best) = r.best.filter(|b| b.eval.feasible) else {
            break;
        };
        before = best.eval.point[0];
        out.push(Seeded {
            members: best.members,
            teams: best.teams,
            what: "staircase",
            proven: false,
        });
    }
    out
}

/// What the staircases give against an oracle sharing no code with them
/// (the whole front, the seeds point by point, the time staircase step by
/// step) is tested in `tests/it/interior.rs`; these tests are where they do
/// not run.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::generate::generate;
    use crate::core::model::Coverage;
    use crate::core::problem::{filter_robots, FeasibilityWeights};

    fn problem(robots: usize, seed: u64, coverage: Coverage) -> Problem {
        let mut s = generate(robots, seed, 3);
        s.task.coverage = coverage;
        let c = filter_robots(&s.robots, s.task.min_battery);
        Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default())
    }

    #[test]
    fn the_team_staircase_runs_only_in_subtasks_with_a_budget_left() {
        let teams = problem(300, 1, Coverage::Subtasks);
        assert!(!team_staircase_seeds(&teams, None).is_empty());
        // A spent budget, and coverage task: none.
        assert!(team_staircase_seeds(&teams, Some(Duration::ZERO)).is_empty());
        assert!(team_staircase_seeds(&problem(300, 1, Coverage::Task), None).is_empty());
    }

    #[test]
    fn seeds_come_only_where_the_staircases_run() {
        let p = problem(400, 1, Coverage::Task);
        // Only the seeds' sizes and the fastest's label count.
        let seed = |n: usize, what| Seeded {
            members: (0..n as u32).collect(),
            teams: Vec::new(),
            what,
            proven: false,
        };
        let small = [seed(4, "smallest"), seed(6, "fastest")];
        assert!(!staircase_seeds(&p, &small, None).is_empty());
        // Smallest coalition beyond the branch and bound's range: none.
        assert!(staircase_seeds(&p, &[seed(STAIRS_MOST + 1, "smallest")], None).is_empty());
        // Coverage subtasks: none.
        let teams = problem(400, 1, Coverage::Subtasks);
        assert!(staircase_seeds(&teams, &small, None).is_empty());
        // A spent budget: none.
        assert!(staircase_seeds(&p, &small, Some(Duration::ZERO)).is_empty());
    }
}
