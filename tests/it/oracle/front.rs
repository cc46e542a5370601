//! The whole Pareto front (time, cost, count) by the epsilon-constraint
//! method, from the oracle's 0-1 program alone (no code of the solve, its
//! exact module or its staircases).
//!
//! For a count bound `k` and a time bound `t`, `c(k, t)` is the least cost of
//! a feasible coalition of at most `k` members all arriving by `t`: one 0-1
//! program of [`optimum`] (the task's `max_robots` set to `k`, its `max_time`
//! to `t`). The staircase of `k` starts with no time bound; each program's
//! coalition has a time `t'` (its last arrival), and the next bound is the
//! latest candidate arrival before `t'`, until no coalition is left. Every
//! coalition of at most `k` members arriving between two bounds costs at
//! least that step's cost, so the steps give `c(k, t) = min { c_i : t_i <= t }`
//! at every `t`.
//!
//! Why the steps hold the front. A Pareto-optimal vector `(T, C, K)` has
//! `C = c(K, T)`, so the staircase of `K` has a step of cost `C` and time at
//! most `T` and at most `K` members: that coalition weakly dominates the
//! vector, hence has it. Conversely a step no other step dominates is
//! Pareto-optimal: a coalition dominating it would have a step of its own
//! count weakly dominating it. So the front is the steps' non-dominated
//! vectors.
//!
//! Which counts. `c(k, t)` does not grow with `k` and is at least the
//! staircase of the task's own `max_robots` (computed first). Once a count's
//! staircase equals that one at every time, every larger count's does too, so
//! its steps only repeat costs with more members (dominated): the sweep stops
//! there.
//!
//! Each program is proven (microlp's branch and bound, or its bound rounded
//! to the cost's step; see [`optimum`]), its coalition passes
//! [`Model::check`] and its relaxation's bound is kept as a certificate.
use super::{arrival, optimum, Model, Objective};

/// Costs are sums of cents and times come from one robot's arrival:
/// tolerances far below either's resolution.
const COST_TOL: f64 = 1e-6;

/// One step: a coalition (its teams) and its objective vector.
#[derive(Clone, Debug)]
pub struct Step {
    pub time: f64,
    pub cost: f64,
    pub count: usize,
    pub teams: Vec<Vec<usize>>,
    /// The relaxation's bound of its program.
    pub lower_bound: f64,
}

impl Step {
    pub fn point(&self) -> [f64; 3] {
        [self.time, self.cost, self.count as f64]
    }
}

/// The oracle's front and what it took (counts, not times).
#[derive(Debug)]
pub struct Front {
    /// The non-dominated steps, one per vector, by time.
    pub points: Vec<Step>,
    /// Programs solved, the counts swept and branch and bound nodes.
    pub programs: usize,
    pub counts: usize,
    pub nodes: u64,
}

/// Whether `a` dominates `b` (no worse in each objective, better in one).
pub fn dominates(a: &[f64; 3], b: &[f64; 3]) -> bool {
    let tol = [1e-12 * b[0].abs(), COST_TOL, 0.0];
    let no_worse = (0..3).all(|q| a[q] <= b[q] + tol[q]);
    no_worse && (0..3).any(|q| a[q] < b[q] - tol[q])
}

/// Whether two vectors are equal (within [`dominates`]' tolerances).
pub fn same(a: &[f64; 3], b: &[f64; 3]) -> bool {
    (a[0] - b[0]).abs() <= 1e-12 * b[0].abs() && (a[1] - b[1]).abs() <= COST_TOL && a[2] == b[2]
}

/// The time and cost of a coalition given as teams, from the model.
pub fn vector(m: &Model, teams: &[Vec<usize>]) -> [f64; 3] {
    let all = teams.concat();
    let time = all
        .iter()
        .map(|&i| arrival(&m.robots[i], &m.task.target))
        .fold(0.0, f64::max);
    let cost = all.iter().map(|&i| m.robots[i].cost).sum();
    [time, cost, all.len() as f64]
}

#[derive(Default)]
struct Tally {
    programs: usize,
    nodes: u64,
}

/// The staircase of count bound `k` (module docs), latest step first.
fn staircase(m: &Model, k: usize, tally: &mut Tally) -> Vec<Step> {
    let mut arrivals: Vec<f64> = m
        .candidates()
        .iter()
        .map(|&i| arrival(&m.robots[i], &m.task.target))
        .collect();
    arrivals.sort_by(f64::total_cmp);
    let mut task = m.task.clone();
    task.max_robots = k;
    let mut steps = Vec::new();
    loop {
        let bounded = Model {
            robots: m.robots,
            task: &task,
            teams: m.teams.clone(),
            same: m.same.clone(),
        };
        tally.programs += 1;
        let Some(best) = optimum(&bounded, Objective::Cost) else {
            break;
        };
        tally.nodes += best.nodes;
        let [time, cost, count] = vector(m, &best.teams);
        assert!(
            (cost - best.value).abs() <= COST_TOL,
            "count {k}: the program's cost {} is not its coalition's {cost}",
            best.value
        );
        steps.push(Step {
            time,
            cost,
            count: count as usize,
            teams: best.teams,
            lower_bound: best.lower_bound,
        });
        // A positive bound: `max_time` 0 reads as none.
        match arrivals.iter().rev().find(|&&a| a < time) {
            Some(&next) if next > 0.0 => task.max_time = next,
            _ => break,
        }
    }
    steps
}

/// `c(t)` of a staircase: the least cost of a step arriving by `t`.
fn least_by(steps: &[Step], t: f64) -> f64 {
    steps
        .iter()
        .filter(|s| s.time <= t)
        .map(|s| s.cost)
        .fold(f64::INFINITY, f64::min)
}

/// Whether two staircases are the same function of the time bound (they
/// change only at their steps' times).
fn same_function(a: &[Step], b: &[Step]) -> bool {
    a.iter().chain(b).all(|s| {
        let (x, y) = (least_by(a, s.time), least_by(b, s.time));
        x == y || (x - y).abs() <= COST_TOL
    })
}

/// The non-dominated vectors of `steps`, one step each, by time.
fn non_dominated(mut steps: Vec<Step>) -> Vec<Step> {
    steps.sort_by(|a, b| a.time.total_cmp(&b.time).then(a.count.cmp(&b.count)));
    let mut kept: Vec<Step> = Vec::new();
    for (i, s) in steps.iter().enumerate() {
        let p = s.point();
        let beaten = steps.iter().any(|o| dominates(&o.point(), &p));
        let seen = steps[..i].iter().any(|o| same(&o.point(), &p));
        if !beaten && !seen {
            kept.push(s.clone());
        }
    }
    kept
}

/// The whole Pareto front of the model's task (module docs).
pub fn front(m: &Model) -> Front {
    let mut tally = Tally::default();
    let most = m.most();
    let top = staircase(m, most, &mut tally);
    let mut steps = top.clone();
    let mut counts = 1;
    for k in 1..most {
        let these = staircase(m, k, &mut tally);
        counts += 1;
        let done = same_function(&these, &top);
        steps.extend(these);
        if done {
            break;
        }
    }
    Front {
        points: non_dominated(steps),
        programs: tally.programs,
        counts,
        nodes: tally.nodes,
    }
}

/// The staircase of the task's own `max_robots` (count left free): the
/// least cost by each time, latest step first.
pub fn time_cost_staircase(m: &Model) -> Vec<Step> {
    staircase(m, m.most(), &mut Tally::default())
}
