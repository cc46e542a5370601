//! An oracle for the single-objective extremes and a model check, written from
//! the model's definition (docs/model.md) and sharing no code with the solve:
//! neither `Problem`, nor the teams' search, nor the exact module's type
//! programs.
//!
//! - The model check: a coalition (its sub-task teams in coverage `subtasks`,
//!   one team with the task's summed requirement in coverage `task`) is feasible
//!   when every member passes the battery rule and arrives within `max_time`,
//!   the thresholds hold, and every team's members supply its requirement, its
//!   `same` constraints' carriers (members with both kinds) by themselves.
//! - The pool: the candidates, less every robot that at least `max_robots`
//!   others dominate (every capability at least as large, cost at most as
//!   large; ties broken by index). It is sufficient: a coalition using a pruned
//!   robot leaves one of its dominators unused (at most `max_robots - 1` are
//!   members), the swap keeps every team's sums and carriers and costs no more,
//!   and swaps climb a strict order, so they end in the pool.
//! - The program: one 0-1 variable per pool robot and team, solved by
//!   microlp's branch and bound (`is_optimal` required), with its linear
//!   relaxation as a certificate: a lower bound every coalition meets.
//! - The whole Pareto front ([`front`]): the program's cheapest coalition by
//!   each count and time bound (the epsilon-constraint method).
use coalition::core::model::{Coverage, Relation, Robot, Task};
use microlp::{ComparisonOp, OptimizationDirection, Problem as Program};

pub mod front;

/// Tolerance of the sums, as the model's.
const TOL: f64 = 1e-9;

/// What is minimized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Objective {
    Cost,
    Count,
}

/// The task as needs: each team's requirement (sensing, then actuating) and
/// the `same` pairs (sensing index, actuating index in the joined vector).
pub struct Model<'a> {
    pub robots: &'a [Robot],
    pub task: &'a Task,
    pub teams: Vec<Vec<f64>>,
    pub same: Vec<(usize, usize)>,
}

fn caps(r: &Robot) -> Vec<f64> {
    r.sensing.iter().chain(&r.actuating).copied().collect()
}

fn arrival(r: &Robot, target: &[f64; 3]) -> f64 {
    let d2: f64 = (0..3).map(|k| (r.position[k] - target[k]).powi(2)).sum();
    d2.sqrt() / r.speed
}

fn limit(x: f64) -> f64 {
    if x > 0.0 {
        x
    } else {
        f64::INFINITY
    }
}

impl<'a> Model<'a> {
    pub fn new(robots: &'a [Robot], task: &'a Task) -> Self {
        let joined: Vec<Vec<f64>> = task
            .subtasks
            .iter()
            .map(|s| s.sensing.iter().chain(&s.actuating).copied().collect())
            .collect();
        let teams = match task.coverage {
            Coverage::Subtasks => joined,
            Coverage::Task => {
                let mut sum = vec![0.0; joined[0].len()];
                for need in &joined {
                    sum.iter_mut().zip(need).for_each(|(s, n)| *s += n);
                }
                vec![sum]
            }
        };
        let r = task.subtasks[0].sensing.len();
        let same = task
            .locational_constraints
            .iter()
            .map(|lc| {
                assert_eq!(lc.relation, Relation::Same, "the oracle models `same` only");
                (lc.sensor, r + lc.actuator)
            })
            .collect();
        Model {
            robots,
            task,
            teams,
            same,
        }
    }

    /// Sub-task `t`'s team alone, as a task of its own: in coverage
    /// `subtasks` the teams are disjoint, so the sum of every team's own
    /// optimum is a lower bound on the coalition's.
    pub fn alone(&self, t: usize) -> Model<'a> {
        Model {
            robots: self.robots,
            task: self.task,
            teams: vec![self.teams[t].clone()],
            same: self.same.clone(),
        }
    }

    fn most(&self) -> usize {
        match self.task.max_robots {
            0 => self.robots.len(),
            m => m,
        }
    }

    /// Robots that pass the battery rule and arrive within `max_time`.
    pub fn candidates(&self) -> Vec<usize> {
        let t = self.task;
        (0..self.robots.len())
            .filter(|&i| {
                let r = &self.robots[i];
                r.battery >= t.min_battery && arrival(r, &t.target) <= limit(t.max_time)
            })
            .collect()
    }

    /// The candidates fewer than `max_robots` others dominate (module docs).
    pub fn pool(&self) -> Vec<usize> {
        let cands = self.candidates();
        let rows: Vec<(Vec<f64>, f64)> = cands
            .iter()
            .map(|&i| (caps(&self.robots[i]), self.robots[i].cost))
            .collect();
        let most = self.most();
        let dominates = |j: usize, i: usize| {
            let ((cj, kj), (ci, ki)) = (&rows[j], &rows[i]);
            let weakly = kj <= ki && cj.iter().zip(ci).all(|(a, b)| a >= b);
            weakly && (j < i || kj < ki || cj.iter().zip(ci).any(|(a, b)| a > b))
        };
        (0..cands.len())
            .filter(|&i| {
                (0..cands.len())
                    .filter(|&j| j != i && dominates(j, i))
                    .take(most)
                    .count()
                    < most
            })
            .map(|i| cands[i])
            .collect()
    }

    /// Whether one team's members supply `need` and its `same` carriers.
    fn team_covers(&self, members: &[usize], need: &[f64]) -> bool {
        let rows: Vec<Vec<f64>> = members.iter().map(|&i| caps(&self.robots[i])).collect();
        let sums = (0..need.len()).all(|q| rows.iter().map(|c| c[q]).sum::<f64>() >= need[q] - TOL);
        let carried = self.same.iter().all(|&(s, a)| {
            let carriers: Vec<&Vec<f64>> =
                rows.iter().filter(|c| c[s] > 0.0 && c[a] > 0.0).collect();
            carriers.iter().map(|c| c[s]).sum::<f64>() >= need[s] - TOL
                && carriers.iter().map(|c| c[a]).sum::<f64>() >= need[a] - TOL
        });
        sums && carried
    }

    /// The model check of a coalition given as teams of robot indices (one
    /// team in coverage `task`): [`Model::covers`] and the thresholds.
    pub fn check(&self, teams: &[Vec<usize>]) -> Result<(), String> {
        self.covers(teams)?;
        let all = teams.concat();
        if all.len() > self.most() {
            return Err(format!(
                "{} members over max_robots {}",
                all.len(),
                self.task.max_robots
            ));
        }
        let cands = self.candidates();
        if let Some(i) = all.iter().find(|i| !cands.contains(i)) {
            return Err(format!("{} arrives after max_time", self.robots[*i].id));
        }
        let cost: f64 = all.iter().map(|&i| self.robots[i].cost).sum();
        if cost > limit(self.task.max_cost) {
            return Err(format!("cost {cost} over max_cost"));
        }
        Ok(())
    }

    /// Whether the teams cover the needs (the optimizers' feasibility, before
    /// the thresholds): members in one team each, every one passing the
    /// battery rule, every team supplying its requirement and its carriers.
    pub fn covers(&self, teams: &[Vec<usize>]) -> Result<(), String> {
        if teams.len() != self.teams.len() {
            return Err(format!(
                "{} teams for {} needs",
                teams.len(),
                self.teams.len()
            ));
        }
        let mut all: Vec<usize> = teams.concat();
        all.sort_unstable();
        let n = all.len();
        all.dedup();
        if all.len() != n {
            return Err("a member in two teams".into());
        }
        if n == 0 {
            return Err("no member".into());
        }
        if let Some(&i) = all
            .iter()
            .find(|&&i| self.robots[i].battery < self.task.min_battery)
        {
            return Err(format!("{} fails the battery rule", self.robots[i].id));
        }
        match (0..teams.len()).find(|&t| !self.team_covers(&teams[t], &self.teams[t])) {
            Some(t) => Err(format!("team {t} does not cover its requirement")),
            None => Ok(()),
        }
    }

    /// Robot indices by id.
    pub fn index(&self, ids: &[String]) -> Vec<usize> {
        ids.iter()
            .map(|id| {
                self.robots
                    .iter()
                    .position(|r| &r.id == id)
                    .unwrap_or_else(|| panic!("{id} is not a robot of the scenario"))
            })
            .collect()
    }
}

/// The 0-1 program over `pool` and its variables, `x[team][k]` for `pool[k]`.
fn program(
    m: &Model,
    pool: &[usize],
    objective: Objective,
    integer: bool,
) -> (Program, Vec<Vec<microlp::Variable>>) {
    let mut p = Program::new(OptimizationDirection::Minimize);
    let weight = |i: usize| match objective {
        Objective::Cost => m.robots[i].cost,
        Objective::Count => 1.0,
    };
    let x: Vec<Vec<microlp::Variable>> = m
        .teams
        .iter()
        .map(|_| {
            pool.iter()
                .map(|&i| {
                    if integer {
                        p.add_binary_var(weight(i))
                    } else {
                        p.add_var(weight(i), (0.0, 1.0))
                    }
                })
                .collect()
        })
        .collect();
    let rows: Vec<Vec<f64>> = pool.iter().map(|&i| caps(&m.robots[i])).collect();
    for (t, need) in m.teams.iter().enumerate() {
        for (q, &n) in need.iter().enumerate() {
            let terms: Vec<_> = (0..pool.len()).map(|k| (x[t][k], rows[k][q])).collect();
            p.add_constraint(terms.as_slice(), ComparisonOp::Ge, n);
        }
        for &(s, a) in &m.same {
            let carriers: Vec<usize> = (0..pool.len())
                .filter(|&k| rows[k][s] > 0.0 && rows[k][a] > 0.0)
                .collect();
            for q in [s, a] {
                let terms: Vec<_> = carriers.iter().map(|&k| (x[t][k], rows[k][q])).collect();
                p.add_constraint(terms.as_slice(), ComparisonOp::Ge, need[q]);
            }
        }
    }
    if m.teams.len() > 1 {
        for k in 0..pool.len() {
            let terms: Vec<_> = x.iter().map(|team| (team[k], 1.0)).collect();
            p.add_constraint(terms.as_slice(), ComparisonOp::Le, 1.0);
        }
    }
    let all = |w: &dyn Fn(usize) -> f64| -> Vec<(microlp::Variable, f64)> {
        (0..m.teams.len())
            .flat_map(|t| (0..pool.len()).map(move |k| (t, k)))
            .map(|(t, k)| (x[t][k], w(pool[k])))
            .collect()
    };
    p.add_constraint(all(&|_| 1.0).as_slice(), ComparisonOp::Le, m.most() as f64);
    if m.task.max_cost > 0.0 {
        let cost = all(&|i| m.robots[i].cost);
        p.add_constraint(cost.as_slice(), ComparisonOp::Le, m.task.max_cost);
    }
    (p, x)
}

/// Branch and bound nodes between two checks of the proof, and the most
/// nodes the oracle spends (a count, not a time: the same on any machine).
const NODES: u64 = 2_000;
const MOST_NODES: u64 = 200_000;

/// The step every objective value is a multiple of: 1 for the count, and
/// for the cost 0.01 when every pool robot's cost is a whole number of
/// cents (the generator's rounding), else 0 (no step known).
fn grid(m: &Model, pool: &[usize], objective: Objective) -> f64 {
    let cents = |c: f64| ((c * 100.0).round() - c * 100.0).abs() < 1e-6;
    match objective {
        Objective::Count => 1.0,
        Objective::Cost if pool.iter().all(|&i| cents(m.robots[i].cost)) => 0.01,
        Objective::Cost => 0.0,
    }
}

/// Whether the search proved its incumbent optimal: by the branch and bound
/// itself, or because the best bound rounded up to the objective's step
/// reaches the incumbent (no value strictly between them exists).
fn proven(out: &microlp::SolveOutcome, step: f64) -> bool {
    let (Some(sol), Some(bound)) = (out.solution(), out.stats().best_bound) else {
        return false;
    };
    out.is_optimal()
        || (step > 0.0 && ((bound / step) - 1e-6).ceil() * step >= sol.objective() - 1e-9)
}

/// What the oracle found: the optimum, the relaxation's bound, a coalition
/// attaining it (its teams, one in coverage `task`; it passed
/// [`Model::check`]) and the branch and bound nodes spent.
#[derive(Debug)]
pub struct Optimum {
    pub value: f64,
    pub lower_bound: f64,
    pub teams: Vec<Vec<usize>>,
    pub nodes: u64,
}

/// The least cost or count of a feasible coalition, `None` when there is none.
pub fn optimum(m: &Model, objective: Objective) -> Option<Optimum> {
    let pool = m.pool();
    let lower_bound = match program(m, &pool, objective, false).0.solve() {
        Ok(out) => out
            .solution()
            .expect("the relaxation is solved")
            .objective(),
        Err(microlp::Error::Infeasible) => return None,
        Err(e) => panic!("relaxation: {e}"),
    };
    let (p, x) = program(m, &pool, objective, true);
    let mut options = microlp::SolveOptions::default();
    options.node_limit = Some(NODES);
    let mut out = match p.solve_with(options) {
        Ok(out) => out,
        Err(microlp::Error::Infeasible) => return None,
        Err(e) => panic!("0-1 program: {e}"),
    };
    while !proven(&out, grid(m, &pool, objective)) {
        let nodes = out.stats().nodes_solved;
        assert!(nodes < MOST_NODES, "the oracle gave up after {nodes} nodes");
        out = match out.resume() {
            Ok(out) => out,
            Err(microlp::Error::Infeasible) => return None,
            Err(e) => panic!("0-1 program: {e}"),
        };
    }
    let sol = out.solution().expect("a solution");
    let teams: Vec<Vec<usize>> = x
        .iter()
        .map(|vars| {
            (0..pool.len())
                .filter(|&k| sol.var_value(vars[k]) > 0.5)
                .map(|k| pool[k])
                .collect()
        })
        .collect();
    if let Err(e) = m.check(&teams) {
        panic!("the oracle's own coalition fails the model: {e}");
    }
    Some(Optimum {
        value: sol.objective(),
        lower_bound,
        teams,
        nodes: out.stats().nodes_solved,
    })
}
