//! The joint 0-1 program of one stage (see [`super`] for the formulation): its
//! variables over the tasks' candidates, its constraints, a warm start from a
//! known plan, and the solution read back as per-task members and teams.
use super::{JointError, TaskData};
use microlp::{ComparisonOp, OptimizationDirection, SolveOptions, Variable};
use std::time::Duration;

/// What a stage minimizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Objective {
    /// Minus the tasks staffed at this priority level.
    Staff(u32),
    /// The summed arrival time.
    Time,
    /// The summed cost.
    Cost,
}

/// The side constraints a stage adds to the base program.
#[derive(Debug, Clone, Default)]
pub(super) struct Fixed {
    /// `(level, n)`: at least `n` tasks of that level staffed.
    pub levels: Vec<(u32, usize)>,
    /// The summed arrival time at most this.
    pub time: Option<f64>,
}

/// One task's variables: `x[(rank, team)]` for its candidates by arrival
/// (`ranks[r]` the candidate index of rank `r`), `y` staffed, `u[r]` the chain
/// whose weighted sum is the arrival time.
struct TaskVars {
    y: Variable,
    x: Vec<(usize, u16, Variable)>,
    u: Vec<Variable>,
}

/// A built program.
pub(super) struct Program {
    lp: microlp::Problem,
    vars: Vec<TaskVars>,
}

/// A task's selection: `(candidate, team)` pairs.
pub(super) type Selection = Vec<(u32, u16)>;

/// What a solve of one program gave.
pub(super) struct Solved {
    /// The best selection found (none: interrupted before any).
    pub best: Option<Vec<Option<Selection>>>,
    /// The best found's objective.
    pub value: f64,
    /// The proven bound on the objective (minimization).
    pub bound: f64,
    /// Whether the best found is proven optimal.
    pub proven: bool,
}

impl Program {
    /// The base program over `tasks` (candidates of rank `< cut[t]` only), with
    /// `objective` and the stage's `fixed` constraints.
    pub fn build(
        tasks: &[&TaskData],
        fleet: usize,
        cut: &[usize],
        objective: Objective,
        fixed: &Fixed,
    ) -> Program {
        let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
        let mut by_robot: Vec<Vec<(Variable, f64)>> = vec![Vec::new(); fleet];
        let mut vars = Vec::with_capacity(tasks.len());
        for (t, data) in tasks.iter().enumerate() {
            let v = task_vars(&mut lp, data, cut[t], objective);
            for &(r, _, var) in &v.x {
                by_robot[data.problem.source_index(data.ranks[r])].push((var, 1.0));
            }
            task_constraints(&mut lp, data, &v);
            vars.push(v);
        }
        for terms in by_robot.iter().filter(|t| t.len() > 1) {
            lp.add_constraint(terms.as_slice(), ComparisonOp::Le, 1.0);
        }
        let mut p = Program { lp, vars };
        p.fix(tasks, fixed);
        p
    }

    fn fix(&mut self, tasks: &[&TaskData], fixed: &Fixed) {
        for &(level, n) in &fixed.levels {
            let terms: Vec<(Variable, f64)> = tasks
                .iter()
                .zip(&self.vars)
                .filter(|(d, _)| d.priority == level)
                .map(|(_, v)| (v.y, 1.0))
                .collect();
            self.lp.add_constraint(terms, ComparisonOp::Ge, n as f64);
        }
        if let Some(limit) = fixed.time {
            let terms: Vec<(Variable, f64)> = tasks
                .iter()
                .zip(&self.vars)
                .flat_map(|(d, v)| v.u.iter().enumerate().map(|(r, &u)| (u, d.delta(r))))
                .collect();
            self.lp.add_constraint(terms, ComparisonOp::Le, limit);
        }
    }

    /// The warm start of `known` (per task: candidate and team pairs).
    fn hint(&self, tasks: &[&TaskData], known: &[Option<Selection>]) -> Vec<(Variable, f64)> {
        let mut out = Vec::new();
        for ((v, data), sel) in self.vars.iter().zip(tasks).zip(known) {
            let chosen: Vec<(usize, u16)> = sel
                .iter()
                .flatten()
                .map(|&(c, k)| (data.rank_of[c as usize], k))
                .collect();
            out.push((v.y, if sel.is_some() { 1.0 } else { 0.0 }));
            for &(r, k, x) in &v.x {
                out.push((x, f64::from(u8::from(chosen.contains(&(r, k))))));
            }
            let last = chosen.iter().map(|c| c.0 + 1).max().unwrap_or(0);
            for (r, &u) in v.u.iter().enumerate() {
                out.push((u, f64::from(u8::from(r < last))));
            }
        }
        out
    }

    /// Solves within `nodes` branch-and-bound nodes and `time` (the safety cap).
    pub fn solve(
        &self,
        tasks: &[&TaskData],
        known: Option<&[Option<Selection>]>,
        nodes: u64,
        time: Duration,
    ) -> Result<Option<Solved>, JointError> {
        let mut opts = SolveOptions::default();
        opts.node_limit = Some(nodes);
        opts.time_limit = Some(time);
        opts.warm_start = known.map(|k| self.hint(tasks, k));
        let outcome = match self.lp.solve_with(opts) {
            Ok(o) => o,
            Err(microlp::Error::Infeasible) => return Ok(None),
            Err(e) => return Err(JointError::Solver(e.to_string())),
        };
        let bound = outcome.stats().best_bound.unwrap_or(f64::NEG_INFINITY);
        let proven = outcome.is_optimal();
        Ok(Some(match outcome.solution() {
            Some(s) => Solved {
                best: Some(self.read(s)),
                value: s.objective(),
                bound: if proven { s.objective() } else { bound },
                proven,
            },
            None => Solved {
                best: None,
                value: f64::INFINITY,
                bound,
                proven: false,
            },
        }))
    }

    fn read(&self, s: &microlp::Solution) -> Vec<Option<Selection>> {
        self.vars
            .iter()
            .map(|v| {
                (s.var_value_raw(v.y) > 0.5).then(|| {
                    v.x.iter()
                        .filter(|&&(_, _, x)| s.var_value_raw(x) > 0.5)
                        .map(|&(r, k, _)| (r as u32, k))
                        .collect()
                })
            })
            .collect()
    }

    /// Maps the ranks of a read solution back to candidate indices.
    pub fn candidates(tasks: &[&TaskData], sel: Vec<Option<Selection>>) -> Vec<Option<Selection>> {
        sel.into_iter()
            .zip(tasks)
            .map(|(s, d)| {
                s.map(|s| {
                    let mut s: Selection = s
                        .into_iter()
                        .map(|(r, k)| (d.ranks[r as usize] as u32, k))
                        .collect();
                    s.sort_unstable();
                    s
                })
            })
            .collect()
    }
}

/// Task `data`'s variables over its first `cut` candidates by arrival.
fn task_vars(lp: &mut microlp::Problem, data: &TaskData, cut: usize, obj: Objective) -> TaskVars {
    let staff = match obj {
        Objective::Staff(level) if data.priority == level => -1.0,
        _ => 0.0,
    };
    let y = lp.add_binary_var(staff);
    let mut x = Vec::new();
    let mut u = Vec::with_capacity(cut);
    for r in 0..cut {
        let c = data.ranks[r];
        let row = data.problem.ext_row(c);
        for k in 0..data.problem.teams() {
            let need = data.problem.team_requirement(k);
            if need.iter().zip(row).any(|(&n, &e)| n > 0.0 && e > 0.0) {
                let cost = if obj == Objective::Cost {
                    data.problem.cost_of(c)
                } else {
                    0.0
                };
                x.push((r, k as u16, lp.add_binary_var(cost)));
            }
        }
        let time = if obj == Objective::Time {
            data.delta(r)
        } else {
            0.0
        };
        u.push(lp.add_var(time, (0.0, 1.0)));
    }
    TaskVars { y, x, u }
}

/// Coverage of every team, members only when staffed, the arrival chain, and
/// the task's thresholds.
fn task_constraints(lp: &mut microlp::Problem, data: &TaskData, v: &TaskVars) {
    let p = &data.problem;
    for k in 0..p.teams() {
        let need = p.team_requirement(k);
        for (col, &n) in need.iter().enumerate().filter(|(_, &n)| n > 0.0) {
            let mut terms: Vec<(Variable, f64)> =
                v.x.iter()
                    .filter(|&&(_, team, _)| team as usize == k)
                    .map(|&(r, _, var)| (var, p.ext_row(data.ranks[r])[col].min(n)))
                    .filter(|&(_, e)| e > 0.0)
                    .collect();
            terms.push((v.y, -n));
            lp.add_constraint(terms, ComparisonOp::Ge, 0.0);
        }
    }
    let mut start = 0;
    while start < v.x.len() {
        let r = v.x[start].0;
        let end = start + v.x[start..].iter().take_while(|e| e.0 == r).count();
        let mut terms: Vec<(Variable, f64)> = v.x[start..end].iter().map(|e| (e.2, 1.0)).collect();
        terms.push((v.u[r], -1.0));
        lp.add_constraint(terms.as_slice(), ComparisonOp::Le, 0.0);
        terms.pop();
        terms.push((v.y, -1.0));
        lp.add_constraint(terms, ComparisonOp::Le, 0.0);
        start = end;
    }
    for w in v.u.windows(2) {
        lp.add_constraint([(w[1], 1.0), (w[0], -1.0)], ComparisonOp::Le, 0.0);
    }
    // No coalition arrives before the task's lower bound: the chain is full up
    // to the lower bound's rank whenever the task is staffed.
    if let Some(&u) = data.lower_rank.and_then(|r| v.u.get(r)) {
        lp.add_constraint([(v.y, 1.0), (u, -1.0)], ComparisonOp::Le, 0.0);
    }
    thresholds(lp, data, v);
}

/// `max_robots` and `max_cost`, where they can bind.
fn thresholds(lp: &mut microlp::Problem, data: &TaskData, v: &TaskVars) {
    let th = &data.problem.thresholds;
    let members = |w: &dyn Fn(usize) -> f64| -> Vec<(Variable, f64)> {
        v.x.iter().map(|&(r, _, x)| (x, w(data.ranks[r]))).collect()
    };
    if th.max_robots < v.u.len() {
        lp.add_constraint(members(&|_| 1.0), ComparisonOp::Le, th.max_robots as f64);
    }
    let all: f64 = (0..v.u.len())
        .map(|r| data.problem.cost_of(data.ranks[r]))
        .sum();
    if all > th.max_cost {
        let cost = members(&|c| data.problem.cost_of(c));
        lp.add_constraint(cost, ComparisonOp::Le, th.max_cost);
    }
}
