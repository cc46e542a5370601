//! The front count by count, by jumps along the arrival order (coverage `task`).
//!
//! For a count bound `k` let `C_k(T)` be the least cost of a feasible coalition
//! of at most `k` members all arriving before `T`. It does not increase with `T`,
//! and the front's points with `k` members are among its steps. The steps are
//! found from the latest time down, one program each: the cheapest coalition of
//! at most `k` members among the candidates arriving before `T` (first: within
//! `max_time`) has some last arrival `t`; every coalition of that bound arriving
//! in `[t, T)` costs at least as much and is weakly dominated by it, so the next
//! program takes the candidates arriving before `t`, until none is feasible.
//! Each program is the single-cover program of [`super::program`] (the
//! dedicated branch and bound first), its candidates pruned exactly for `k`
//! members ([`super::prune::survivors`], times aside: every candidate of the
//! program meets the time bound).
//!
//! A pass for `k` costs one program per step plus one; the passes for the counts
//! from the fewest feasible members up to the largest count on the front make
//! the whole front (a point with `k` members is a step of `C_k`: a cheaper
//! coalition of at most `k` members arriving no later would dominate it).
//!
//! From the second pass on, each program is capped just below the step of the
//! pass before at its bound: a point with `k` members is new only when it costs
//! less than every coalition of fewer members arriving no later. When nothing
//! is that cheap, the step of the pass before is this pass's too, and the pass
//! jumps to it. Which counts to pass is the caller's choice ([`stairs`]): after
//! a given count a pass that adds no point ends the sweep, which is where it
//! gives up exactness (a count with no new point can be followed by one with
//! a new point; passing every count up to `max_robots` is exact).
//!
//! # References
//!
//! - Y. Haimes, L. Lasdon, D. Wismer, "On a bicriterion formulation of the problems
//!   of integrated system identification and system optimization", IEEE Trans.
//!   Systems, Man, and Cybernetics 1(3), 1971 (the epsilon-constraint method).
//! - M. Laumanns, L. Thiele, E. Zitzler, "An efficient, adaptive parameter
//!   variation scheme for metaheuristics based on the epsilon-constraint method",
//!   European Journal of Operational Research 169(3), 2006 (constraint bounds
//!   moved to the last solution's objective value).
use super::program::{Answer, Cover, Program};
use super::prune::survivors;
use super::{ExactError, ExactLimits};
use crate::core::problem::{Archive, Problem, Scratch, CAP_TOL};
use std::time::Instant;

/// Branch-and-bound nodes one program may take (the dedicated search's and
/// then the general solver's): a bound on a step's work that the measured
/// programs stay far below (500-2,500 nodes at 1,000-2,000 robots); a program
/// that reaches it ends the sweep, not proven.
pub const STEP_NODES: u64 = 50_000;

/// What [`stairs`] found.
#[derive(Debug, Clone)]
pub struct Stairs {
    /// Every step found (feasible, within the thresholds), non-dominated.
    pub archive: Archive,
    /// Programs solved.
    pub programs: u64,
    /// Passes completed (counts whose steps are all found, proven).
    pub passes: usize,
    /// True when every pass asked for completed with proven programs.
    pub proven: bool,
}

/// The steps of `C_k` for the counts `k` of `counts` (at most `max_robots`):
/// every one through `through`, the larger ones until a pass adds no point
/// (module docs), within `limits` (a limit stops between programs; the steps
/// found so far are kept). Coverage `task` only: other problems get an empty
/// result, not proven.
pub fn stairs(
    problem: &Problem,
    counts: std::ops::RangeInclusive<usize>,
    through: usize,
    limits: &ExactLimits,
) -> Result<Stairs, ExactError> {
    super::check_model(problem)?;
    let mut sweep = Sweep::new(problem, limits);
    if !sweep.out.proven {
        return Ok(sweep.out);
    }
    let most = problem.thresholds.max_robots.min(problem.len());
    let mut previous: Steps = Vec::new();
    for k in counts.filter(|&k| k >= 1 && k <= most) {
        let Some((steps, new_points)) = sweep.pass(k, &previous)? else {
            sweep.out.proven = false;
            break;
        };
        sweep.out.passes += 1;
        if new_points == 0 && k >= through && !previous.is_empty() {
            break;
        }
        previous = steps;
    }
    Ok(sweep.out)
}

/// A pass's steps, latest first: (last arrival, cost).
type Steps = Vec<(f64, f64)>;

/// One sweep's fixed parts and its results so far.
struct Sweep<'a> {
    problem: &'a Problem,
    limits: &'a ExactLimits,
    start: Instant,
    /// The task's positive columns and their requirements.
    columns: Vec<usize>,
    need: Vec<f64>,
    cover: Cover,
    /// The candidates within `max_time` by arrival, and each one's place there.
    order: Vec<usize>,
    rank: Vec<usize>,
    scratch: Scratch,
    out: Stairs,
}

/// What one program of a pass gave.
enum Step {
    /// A new point: its members' last arrival and cost.
    Found(Vec<u32>, f64, f64),
    /// Nothing within the cap.
    Infeasible,
    /// A limit stopped it.
    Halted,
}

impl<'a> Sweep<'a> {
    fn new(problem: &'a Problem, limits: &'a ExactLimits) -> Self {
        let req = problem.ext_requirement();
        let (columns, need): (Vec<usize>, Vec<f64>) = problem
            .ext_positive()
            .iter()
            .filter(|&&c| req[c] > CAP_TOL)
            .map(|&c| (c, req[c]))
            .unzip();
        let order: Vec<usize> = problem
            .by_arrival()
            .into_iter()
            .filter(|&i| problem.time_of(i) <= problem.thresholds.max_time)
            .collect();
        let mut rank = vec![usize::MAX; problem.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i] = r;
        }
        Sweep {
            problem,
            limits,
            start: Instant::now(),
            cover: Cover::single(columns.clone(), need.clone()),
            columns,
            need,
            order,
            rank,
            scratch: Scratch::default(),
            out: Stairs {
                archive: Archive::new(),
                programs: 0,
                passes: 0,
                proven: problem.team_rules().is_none(),
            },
        }
    }

    /// The candidates arriving before `t`: how many of `order`.
    fn before(&self, t: f64) -> usize {
        self.order.partition_point(|&i| self.problem.time_of(i) < t)
    }

    /// The pass of count `k` below the steps `previous` of the pass before:
    /// its steps (latest first) and how many of them are new points; `None`
    /// when a limit stopped it.
    fn pass(
        &mut self,
        k: usize,
        previous: &[(f64, f64)],
    ) -> Result<Option<(Steps, usize)>, ExactError> {
        let p = self.problem;
        // Pruned once for the pass: a candidate that `k` others arriving no
        // later dominate has them in every prefix that holds it. Each
        // program prunes the rest within its own prefix.
        let mut pool = survivors(p, &self.order, &self.columns, &self.need, k, true);
        pool.sort_unstable_by_key(|&i| self.rank[i]);
        let (mut end, mut before) = (self.order.len(), f64::INFINITY);
        let (mut steps, mut new_points) = (Vec::new(), 0);
        let mut last: Option<Vec<u32>> = None;
        while end > 0 {
            // The step of the pass before at this bound: a new point must cost
            // less (it then has exactly k members).
            let known = previous.iter().copied().find(|s| s.0 < before);
            let max_cost = p.thresholds.max_cost;
            let cap = known.map_or(max_cost, |(_, c)| max_cost.min(c - 2e-9 * (1.0 + c.abs())));
            let within = pool.partition_point(|&i| self.rank[i] < end);
            match self.step(k, &pool[..within], before, cap, last.as_deref())? {
                Step::Halted => return Ok(None),
                Step::Infeasible => match known {
                    Some(step) => {
                        steps.push(step);
                        before = step.0;
                    }
                    None => break,
                },
                Step::Found(members, time, cost) => {
                    new_points += 1;
                    last = Some(members);
                    before = time;
                    steps.push((time, cost));
                }
            }
            end = self.before(before);
        }
        Ok(Some((steps, new_points)))
    }

    /// The cheapest coalition of at most `k` members of `pool` (candidates
    /// arriving before `before`) within `cap`, offered to the archive;
    /// `last`, the pass's previous step, gives a start.
    fn step(
        &mut self,
        k: usize,
        pool: &[usize],
        before: f64,
        cap: f64,
        last: Option<&[u32]>,
    ) -> Result<Step, ExactError> {
        let (p, limits) = (self.problem, self.limits);
        if !limits.allow(self.start, self.out.programs) {
            return Ok(Step::Halted);
        }
        let vars = survivors(p, pool, &self.columns, &self.need, k, false);
        let warm = super::cheapest_start(&self.out.archive, k, |m| p.time_of(m) < before)
            .or_else(|| last.and_then(|l| swap_last(p, l, &vars, &self.columns)));
        let program = Program {
            problem: p,
            vars: &vars,
            cover: &self.cover,
            most: k,
            cost_cap: Some(cap),
            by_count: false,
            branch_first: true,
            nodes: Some(STEP_NODES),
        };
        self.out.programs += 1;
        let chosen = match program.solve(warm.as_deref(), limits.remaining(self.start))? {
            Answer::Infeasible => return Ok(Step::Infeasible),
            Answer::Stopped => return Ok(Step::Halted),
            Answer::Found(found) => {
                self.out.proven &= found.proven;
                found.chosen
            }
        };
        let pairs = chosen.iter().map(|&m| (m, 0)).collect();
        let (members, _, eval) = super::checked(p, pairs, &mut self.scratch)?;
        if p.thresholds.violated(&eval.point).is_none() {
            self.out.archive.offer(&members, &eval);
        }
        Ok(Step::Found(members, eval.point[0], eval.point[1]))
    }
}

/// The members of `last` but its last arrival, with the cheapest candidate
/// of `vars` that makes them cover the task again (a start for the next step
/// of a pass), if any.
fn swap_last(
    problem: &Problem,
    last: &[u32],
    vars: &[usize],
    columns: &[usize],
) -> Option<Vec<(u32, u16)>> {
    let time = |m: u32| problem.time_of(m as usize);
    let latest = last
        .iter()
        .copied()
        .max_by(|&a, &b| time(a).total_cmp(&time(b)))?;
    let req = problem.ext_requirement();
    let mut sums = vec![0.0; problem.ext_width()];
    let kept: Vec<u32> = last.iter().copied().filter(|&m| m != latest).collect();
    problem.add_rows(&kept, &mut sums);
    let covers = |j: usize| {
        let row = problem.ext_row(j);
        columns
            .iter()
            .all(|&c| sums[c] + row[c] >= req[c] - CAP_TOL)
    };
    let join = vars
        .iter()
        .copied()
        .filter(|&j| !kept.contains(&(j as u32)) && covers(j))
        .min_by(|&a, &b| problem.cost_of(a).total_cmp(&problem.cost_of(b)))?;
    Some(kept.iter().chain(&[join as u32]).map(|&m| (m, 0)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::exact::cases::{
        self, assert_same_front, front_within_thresholds, generated_problem,
    };
    use crate::core::exact::exact_front;
    use crate::core::generate::generate;
    use crate::core::pareto::same_point;
    use crate::core::problem::{filter_robots, FeasibilityWeights};
    use rand::SeedableRng;

    #[test]
    fn every_count_gives_the_enumerated_front() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(99);
        let mut nonempty = 0;
        for case in 0..80 {
            let p = cases::random_task_problem(&mut rng, case);
            let want = front_within_thresholds(&p);
            let got = stairs(&p, 1..=50, 50, &ExactLimits::none()).unwrap();
            assert!(got.proven, "case {case}");
            for e in got.archive.entries() {
                assert!(e.eval.feasible, "case {case}");
                assert!(same_point(&e.eval.point, &p.objectives(&e.members)));
            }
            assert_same_front(&got.archive.points(), &want, &format!("case {case}"));
            // Stopping at the first pass that adds nothing keeps only front
            // points.
            let cut = stairs(&p, 1..=50, 0, &ExactLimits::none()).unwrap();
            for q in cut.archive.points() {
                assert!(want.iter().any(|w| same_point(w, &q)), "case {case}: {q:?}");
            }
            nonempty += usize::from(!want.is_empty());
        }
        assert!(nonempty >= 30, "only {nonempty} cases had a front");
    }

    #[test]
    fn generated_scenarios_give_the_exact_front() {
        for seed in 1..=3 {
            let p = generated_problem(300, seed, 3);
            let want = exact_front(&p, &ExactLimits::none()).unwrap().points();
            let got = stairs(&p, 1..=50, 0, &ExactLimits::none()).unwrap();
            assert!(want.len() >= 5, "seed {seed}: front of {}", want.len());
            assert_same_front(&got.archive.points(), &want, &format!("seed {seed}"));
        }
    }

    #[test]
    fn a_program_limit_keeps_the_steps_found() {
        let p = generated_problem(300, 1, 3);
        let whole = stairs(&p, 1..=50, 0, &ExactLimits::none()).unwrap();
        let limits = ExactLimits {
            programs: Some(whole.programs / 2),
            ..ExactLimits::default()
        };
        let part = stairs(&p, 1..=50, 0, &limits).unwrap();
        assert!(!part.proven);
        assert_eq!(part.programs, whole.programs / 2);
        assert!(!part.archive.is_empty() && part.archive.len() < whole.archive.len());
        // Every step found is a point of the whole front.
        let front = whole.archive.points();
        for q in part.archive.points() {
            assert!(front.iter().any(|f| same_point(f, &q)), "{q:?}");
        }
    }

    #[test]
    fn coverage_subtasks_is_not_swept() {
        let s = generate(100, 1, 2);
        let c = filter_robots(&s.robots, s.task.min_battery);
        let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
        assert!(p.team_rules().is_some());
        let got = stairs(&p, 1..=50, 0, &ExactLimits::none()).unwrap();
        assert!(!got.proven && got.archive.is_empty() && got.programs == 0);
    }
}
