//! What evaluating a coalition gives ([`Evaluation`]), the feasibility weights and
//! selection thresholds it is judged by, and constraint domination ([`compare`]).
use crate::core::pareto::{dominates, Point};

/// Weights of the feasibility degree `P_feas = W_T sat_T + W_C sat_C` (eq. 26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityWeights {
    /// `W_T`, weight of the capability requirements.
    pub w_t: f64,
    /// `W_C`, weight of the locational constraints.
    pub w_c: f64,
}

impl Default for FeasibilityWeights {
    fn default() -> Self {
        FeasibilityWeights { w_t: 0.5, w_c: 0.5 }
    }
}

/// The selection thresholds of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Most members.
    pub max_robots: usize,
    /// Latest arrival, seconds.
    pub max_time: f64,
    /// Highest total cost.
    pub max_cost: f64,
}

impl Thresholds {
    /// Which threshold `p` breaks, if any (`"max_time"`, `"max_cost"`, `"max_robots"`).
    pub fn violated(&self, p: &Point) -> Option<&'static str> {
        if p[0] > self.max_time {
            Some("max_time")
        } else if p[1] > self.max_cost {
            Some("max_cost")
        } else if p[2] > self.max_robots as f64 {
            Some("max_robots")
        } else {
            None
        }
    }
}

/// Result of evaluating one coalition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// `[time, cost, robot_count]`.
    pub point: Point,
    /// Share of positive capability components met (eq. 24).
    pub sat_t: f64,
    /// Share of locational constraints met (eq. 25).
    pub sat_c: f64,
    /// Feasibility degree (eq. 26); 1 for a feasible coalition.
    pub p_feas: f64,
    /// `sat_T = 1` and `sat_C = 1` and not empty.
    pub feasible: bool,
}

impl Evaluation {
    /// An evaluation no coalition has (set before the first evaluation).
    pub const UNEVALUATED: Evaluation = Evaluation {
        point: [f64::INFINITY; 3],
        sat_t: 0.0,
        sat_c: 0.0,
        p_feas: 0.0,
        feasible: false,
    };
}

/// Outcome of comparing two coalitions under constraint domination.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmp {
    /// The first is better.
    First,
    /// The second is better.
    Second,
    /// Neither is better.
    Neither,
}

/// Constraint domination (spec "Comparing two coalitions"): both feasible, Pareto
/// dominance; one feasible, it wins; both infeasible, the higher `P_feas` wins.
pub fn compare(a: &Evaluation, b: &Evaluation) -> Cmp {
    match (a.feasible, b.feasible) {
        (true, true) => {
            if dominates(&a.point, &b.point) {
                Cmp::First
            } else if dominates(&b.point, &a.point) {
                Cmp::Second
            } else {
                Cmp::Neither
            }
        }
        (true, false) => Cmp::First,
        (false, true) => Cmp::Second,
        (false, false) => {
            if a.p_feas > b.p_feas + 1e-12 {
                Cmp::First
            } else if b.p_feas > a.p_feas + 1e-12 {
                Cmp::Second
            } else {
                Cmp::Neither
            }
        }
    }
}
