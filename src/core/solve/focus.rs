//! Which front a solve builds ([`FrontMode`]), and what a solve that only
//! answers spends its work on ([`Focus`]).
//!
//! The node's answer is one coalition, PROMETHEE II's pick from the front.
//! With the V-shape preference and the range as `p` the net flow is, up to a
//! constant, `-sum_c w_c x_c / range_c` (see [`super::super::promethee`]), so
//! the pick depends on the front through its ranges and its points of good
//! weighted value only:
//!
//! - **one positive weight**: the pick is that criterion's least, ties to the
//!   lower time, cost and count. The solve computes that extreme exactly (the
//!   exact search of that criterion alone) and, in coverage `task` for time,
//!   the cheapest coalition of that least time ([`cheapest_of_the_fastest`]:
//!   one exact search over the candidates arriving by it); the moves on the
//!   front start from the one coalition of the pick only (they lower its cost
//!   at the same time, count no higher: the tie-break); the other extremes,
//!   the staircases of the front's interior and the moves on the rest of the
//!   front do not run.
//! - **mixed weights**: everything runs as for the full front (the extremes
//!   fix the ranges, the staircases and the moves the points the pick lies
//!   among). Moves from only the 6 or 16 coalitions of highest net flow
//!   missed the exact front's pick on 3 of 20 cases at 1,000 and 2,000
//!   robots (weights time 0.5, cost 0.5) where the full moves miss 1
//!   (`results/size_bench.md`), so they are not restricted.
//!
//! The search runs as configured in both modes (its cost does not grow with
//! the fleet), so the front an answer reports (`front_size`) is the
//! non-dominated coalitions this work found: the search's, the extremes and
//! what the moves gave, a subset of what the full mode would find.
//!
//! # References
//! - J.-P. Brans, B. Mareschal, "PROMETHEE methods", in Multiple Criteria
//!   Decision Analysis: State of the Art Surveys, Springer 2005 (the net
//!   flow).
//! - M. Ehrgott, "Multicriteria Optimization", Springer 2005 (lexicographic
//!   optima of one criterion, weighted sums).
use crate::core::exact::single_objective::{min_in_prefix, Objective};
use crate::core::exact::ExactLimits;
use crate::core::extreme_seeds::{Seeded, EXACT_EXTREME_PROGRAMS};
use crate::core::model::CriteriaWeights;
use crate::core::problem::Problem;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::time::Duration;

/// Which front a solve builds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrontMode {
    /// The whole front: every extreme, the staircases and the moves on every
    /// coalition (`coalition solve` and the evaluation).
    #[default]
    Full,
    /// The work the selected coalition needs (the node; see the module docs).
    Answer,
}

/// An unknown front mode name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown front mode {0:?} (expected full or answer)")]
pub struct UnknownFrontMode(String);

impl FromStr for FrontMode {
    type Err = UnknownFrontMode;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "full" => Ok(FrontMode::Full),
            "answer" => Ok(FrontMode::Answer),
            _ => Err(UnknownFrontMode(s.to_string())),
        }
    }
}

impl fmt::Display for FrontMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FrontMode::Full => "full",
            FrontMode::Answer => "answer",
        })
    }
}

/// One criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// Arrival of the last member.
    Time,
    /// Total cost.
    Cost,
    /// Member count.
    Count,
}

/// What a solve's work serves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Focus {
    /// The whole front.
    Full,
    /// The least of one criterion (the only positive weight).
    One(Criterion),
    /// PROMETHEE II's pick under these weights (two or more positive).
    Mixed([f64; 3]),
}

impl Focus {
    /// The focus of `mode` under the task's `weights`.
    pub fn of(mode: FrontMode, weights: &CriteriaWeights) -> Focus {
        if mode == FrontMode::Full {
            return Focus::Full;
        }
        let w = weights.as_array();
        let positive: Vec<usize> = (0..3).filter(|&c| w[c] > 0.0).collect();
        match positive.as_slice() {
            [0] => Focus::One(Criterion::Time),
            [1] => Focus::One(Criterion::Cost),
            [2] => Focus::One(Criterion::Count),
            _ => Focus::Mixed(w),
        }
    }

    /// Whether the staircases of the front's interior run.
    pub fn stairs(&self) -> bool {
        !matches!(self, Focus::One(_))
    }
}

/// Coverage `task` (one team): the cheapest coalition of the least time among
/// `seeds`' fastest, the cheapest of the candidates arriving by that time
/// with its last member kept (one exact search within
/// [`EXACT_EXTREME_PROGRAMS`], its ties settled). `None` with sub-task teams
/// (there the same search team by team often runs out of programs at the
/// least time, where the teams share most candidates: the moves on the
/// fastest coalition lower its cost instead), when there is no fastest seed,
/// or when the program refuses the problem (`different` constraints) or finds
/// nothing within its limits.
pub fn cheapest_of_the_fastest(
    problem: &Problem,
    seeds: &[Seeded],
    time: Option<Duration>,
) -> Option<Seeded> {
    let time_of = |s: &Seeded| problem.objectives(&s.members)[0];
    let fastest = seeds
        .iter()
        .filter(|s| s.what == "fastest")
        .min_by(|a, b| time_of(a).total_cmp(&time_of(b)))?;
    let t = time_of(fastest);
    let last = *fastest
        .members
        .iter()
        .find(|&&m| problem.time_of(m as usize) == t)? as usize;
    if problem.team_rules().is_some() {
        return None;
    }
    let limits = ExactLimits {
        time,
        programs: Some(EXACT_EXTREME_PROGRAMS),
        ..ExactLimits::default()
    };
    let prefix: Vec<usize> = (0..problem.len())
        .filter(|&i| problem.time_of(i) <= t)
        .collect();
    let most = problem.thresholds.max_robots;
    let found = min_in_prefix(problem, &prefix, last, most, Objective::Cost, &limits).ok()?;
    let best = found.best.filter(|b| b.eval.feasible)?;
    Some(Seeded {
        members: best.members,
        teams: Vec::new(),
        what: "fastest",
        proven: fastest.proven && found.proven,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::exact::{exact_front, ExactLimits};
    use crate::core::generate::generate;
    use crate::core::model::Coverage;
    use crate::core::problem::{filter_robots, FeasibilityWeights};

    #[test]
    fn focus_follows_the_weights_in_answer_mode_only() {
        let w = |time, cost, robots| CriteriaWeights { time, cost, robots };
        let full = Focus::of(FrontMode::Full, &w(1.0, 0.0, 0.0));
        assert_eq!(full, Focus::Full);
        let one = Focus::of(FrontMode::Answer, &w(0.0, 2.0, 0.0));
        assert_eq!(one, Focus::One(Criterion::Cost));
        assert!(!one.stairs());
        let mixed = Focus::of(FrontMode::Answer, &w(0.5, 0.5, 0.0));
        assert!(matches!(mixed, Focus::Mixed(_)) && mixed.stairs());
        assert_eq!("answer".parse::<FrontMode>(), Ok(FrontMode::Answer));
        assert_eq!(FrontMode::Full.to_string(), "full");
        assert!("some".parse::<FrontMode>().is_err());
    }

    /// The cheapest coalition of the least time is the exact front's point of
    /// that time (the front holds the cheapest of every time it reaches).
    #[test]
    fn the_cheapest_of_the_fastest_is_the_exact_fronts_fastest_point() {
        for (coverage, seed) in [(Coverage::Task, 1), (Coverage::Task, 2)] {
            let mut s = generate(300, seed, 3);
            s.task.coverage = coverage;
            let c = filter_robots(&s.robots, s.task.min_battery);
            let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
            let fastest = crate::core::extreme_seeds::fastest(&p, &mut Default::default());
            let seeds: Vec<Seeded> = fastest.into_iter().collect();
            let got = cheapest_of_the_fastest(&p, &seeds, None).expect("found");
            let exact = exact_front(&p, &ExactLimits::none())
                .expect("exact")
                .points();
            let least = exact
                .iter()
                .min_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])))
                .expect("a point");
            let point = p.objectives(&got.members);
            assert_eq!(point[0], least[0], "{coverage:?}");
            assert!((point[1] - least[1]).abs() < 1e-9, "{coverage:?}");
            assert!(p.evaluate(&got.members, &mut Default::default()).feasible);
        }
    }
}
