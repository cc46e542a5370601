//! Exhaustive enumeration of the true feasible Pareto front for small problems (at
//! most [`MAX_CANDIDATES`] candidates, i.e. 2^22 ~ 4.2 million subsets).
//!
//! The result is exact: every non-empty subset of the candidates is considered and
//! feasibility is decided by [`Problem`] itself. The enumeration only avoids work
//! that cannot change the front:
//!
//! - Candidates are ordered by arrival time, so a subset's time is the time of its
//!   last member in that order (`h`), and subsets fall into groups `(h, k)` with
//!   `k` members that share the objectives time and robot count. Within a group only
//!   the cheapest feasible subset can be on the front (any other is dominated by it
//!   or has the same objective vector, which the front keeps once). So a subset
//!   whose cost is not below the cheapest feasible one known for its group is not
//!   checked at all.
//! - The remaining subsets first pass a conservative capability-sum test (a
//!   necessary condition of `sat_T = 1`, with a slack well above rounding), then
//!   [`Problem::evaluate`] decides.
//!
//! Costs and capability sums of a subset come from two half tables (low and high
//! halves of the bit mask), so each subset costs a few additions before any check.
//! At the end the winner of each group is re-evaluated by [`Problem::evaluate`] (its
//! objectives are exactly those the optimizers would report) and offered to an
//! [`Archive`], which keeps the non-dominated ones, each objective vector once. Among
//! subsets with the same objective vector the first in mask order (bit `p` = the
//! `p`-th fastest candidate) is kept.
use super::problem::{Archive, Problem, Scratch, CAP_TOL};
use std::time::Instant;

/// Most candidates [`true_front`] accepts.
pub const MAX_CANDIDATES: usize = 22;

/// Why the front could not be enumerated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnumerateError {
    /// More candidates than [`MAX_CANDIDATES`].
    #[error(
        "{candidates} candidates: exhaustive enumeration handles at most {max} \
         (2^{max} subsets); filter the fleet or use an optimizer"
    )]
    TooManyCandidates {
        /// Number of candidates of the problem.
        candidates: usize,
        /// The limit ([`MAX_CANDIDATES`]).
        max: usize,
    },
}

/// The result of [`true_front`].
#[derive(Debug, Clone)]
pub struct Enumeration {
    /// The true front: every non-dominated feasible objective vector once, with one
    /// coalition (sorted candidate indices) that attains it.
    pub archive: Archive,
    /// Non-empty subsets considered: `2^n - 1`.
    pub subsets: u64,
    /// Subsets whose feasibility [`Problem::evaluate`] decided (the others were
    /// settled by the cost bound or the capability-sum test).
    pub feasibility_checks: u64,
    /// Wall time of the enumeration, seconds.
    pub seconds: f64,
}

/// Sums of `values` (rows of `width`) over every subset of `items`, indexed by the
/// subset's bit mask over `items`.
fn subset_sums(items: &[usize], width: usize, value: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    let size = 1usize << items.len();
    let mut out = vec![0.0; size * width];
    for mask in 1..size {
        let low = mask.trailing_zeros() as usize;
        let rest = mask & (mask - 1);
        for w in 0..width {
            out[mask * width + w] = out[rest * width + w] + value(items[low], w);
        }
    }
    out
}

/// The candidates in two halves by arrival (bit `p` of a mask is the `p`-th
/// fastest candidate, ties by index) with the cost and the positive capability
/// sums of every subset of each half.
struct Halves {
    order: Vec<usize>,
    lo_bits: usize,
    lo_cost: Vec<f64>,
    hi_cost: Vec<f64>,
    lo_caps: Vec<f64>,
    hi_caps: Vec<f64>,
    /// Per positive component, the least sum that may still be accepted.
    bound: Vec<f64>,
}

impl Halves {
    fn new(problem: &Problem) -> Halves {
        let order = problem.by_arrival();
        let positive: Vec<usize> = problem.positive_components().to_vec();
        let req: Vec<f64> = positive.iter().map(|&k| problem.requirement()[k]).collect();
        // Conservative: reject only sums clearly below what Problem would accept.
        let bound: Vec<f64> = req
            .iter()
            .map(|&r| r - CAP_TOL - 1e-7 * r.abs().max(1.0))
            .collect();
        let width = positive.len();
        let lo_bits = problem.len() / 2;
        let (lo_items, hi_items) = order.split_at(lo_bits);
        let caps = |items: &[usize]| subset_sums(items, width, |i, w| problem.caps(i)[positive[w]]);
        Halves {
            lo_cost: subset_sums(lo_items, 1, |i, _| problem.cost_of(i)),
            hi_cost: subset_sums(hi_items, 1, |i, _| problem.cost_of(i)),
            lo_caps: caps(lo_items),
            hi_caps: caps(hi_items),
            lo_bits,
            bound,
            order,
        }
    }

    fn split(&self, mask: usize) -> (usize, usize) {
        (mask & ((1usize << self.lo_bits) - 1), mask >> self.lo_bits)
    }

    /// The subset's total cost.
    fn cost(&self, mask: usize) -> f64 {
        let (lo, hi) = self.split(mask);
        self.lo_cost[lo] + self.hi_cost[hi]
    }

    /// Every positive capability sum of the subset reaches its bound.
    fn may_cover(&self, mask: usize) -> bool {
        let (lo, hi) = self.split(mask);
        let width = self.bound.len();
        (0..width)
            .all(|w| self.lo_caps[lo * width + w] + self.hi_caps[hi * width + w] >= self.bound[w])
    }

    /// The subset's members (candidate indices, fastest first) into `out`.
    fn members(&self, mask: usize, out: &mut Vec<u32>) {
        out.clear();
        let mut rest = mask;
        while rest != 0 {
            out.push(self.order[rest.trailing_zeros() as usize] as u32);
            rest &= rest - 1;
        }
    }
}

/// Enumerates the true feasible Pareto front of `problem` (see the module docs).
///
/// Errors: [`EnumerateError::TooManyCandidates`] above [`MAX_CANDIDATES`].
pub fn true_front(problem: &Problem) -> Result<Enumeration, EnumerateError> {
    let start = Instant::now();
    let n = problem.len();
    if n > MAX_CANDIDATES {
        return Err(EnumerateError::TooManyCandidates {
            candidates: n,
            max: MAX_CANDIDATES,
        });
    }
    let halves = Halves::new(problem);
    // best[h * (n + 1) + k] = (cost, mask) of the cheapest feasible subset found
    // whose last member is h and which has k members.
    let mut best: Vec<Option<(f64, usize)>> = vec![None; n * (n + 1)];
    let mut scratch = Scratch::default();
    let mut members: Vec<u32> = Vec::with_capacity(n);
    let mut checks = 0u64;
    let total = 1usize << n;
    for mask in 1..total {
        let h = (usize::BITS - 1 - mask.leading_zeros()) as usize;
        let slot = h * (n + 1) + mask.count_ones() as usize;
        let cost = halves.cost(mask);
        if best[slot].is_some_and(|(c, _)| cost >= c) || !halves.may_cover(mask) {
            continue;
        }
        halves.members(mask, &mut members);
        checks += 1;
        if problem.evaluate(&members, &mut scratch).feasible {
            best[slot] = Some((cost, mask));
        }
    }
    let mut archive = Archive::new();
    for &(_, mask) in best.iter().flatten() {
        halves.members(mask, &mut members);
        members.sort_unstable();
        let eval = problem.evaluate(&members, &mut scratch);
        archive.offer(&members, &eval);
    }
    Ok(Enumeration {
        archive,
        subsets: total as u64 - 1,
        feasibility_checks: checks,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{
        CriteriaWeights, LocationalConstraint, Relation, Robot, SubTask, Task,
    };
    use crate::core::problem::FeasibilityWeights;
    use rand::{Rng, SeedableRng};

    const TOL: f64 = 1e-9;

    fn random_case(rng: &mut rand_pcg::Pcg64, n: usize) -> (Vec<Robot>, Task) {
        let (r, d) = (rng.gen_range(1..=3), rng.gen_range(1..=3));
        let integral = rng.gen_bool(0.7);
        let cap = |rng: &mut rand_pcg::Pcg64| -> f64 {
            if rng.gen_bool(0.4) {
                0.0
            } else if integral {
                f64::from(rng.gen_range(1..=3))
            } else {
                (rng.gen_range(0.1..3.0f64) * 10.0).round() / 10.0
            }
        };
        let robots = (0..n)
            .map(|i| Robot {
                id: format!("r{i}"),
                sensing: (0..r).map(|_| cap(rng)).collect(),
                actuating: (0..d).map(|_| cap(rng)).collect(),
                battery: 1.0,
                speed: rng.gen_range(0.5..2.0),
                // Few distinct costs and times so that equal vectors occur.
                cost: f64::from(rng.gen_range(1..=4)) * 0.7,
                position: [f64::from(rng.gen_range(0..4)) * 50.0, 0.0, 0.0],
            })
            .collect();
        let need = |rng: &mut rand_pcg::Pcg64| -> f64 {
            if rng.gen_bool(0.3) {
                0.0
            } else {
                f64::from(rng.gen_range(1..=4))
            }
        };
        let mut sensing: Vec<f64> = (0..r).map(|_| need(rng)).collect();
        let actuating: Vec<f64> = (0..d).map(|_| need(rng)).collect();
        if sensing.iter().chain(&actuating).all(|&x| x == 0.0) {
            sensing[0] = 1.0;
        }
        let constraints = (0..rng.gen_range(0..=2))
            .map(|_| LocationalConstraint {
                sensor: rng.gen_range(0..r),
                actuator: rng.gen_range(0..d),
                relation: if rng.gen_bool(0.5) {
                    Relation::Same
                } else {
                    Relation::Different
                },
            })
            .collect();
        let task = Task {
            id: "t".into(),
            target: [0.0, 100.0, 0.0],
            subtasks: vec![SubTask {
                name: "all".into(),
                sensing,
                actuating,
            }],
            locational_constraints: constraints,
            max_robots: 50,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
            coverage: crate::core::model::Coverage::Task,
        };
        (robots, task)
    }

    /// Independent, deliberately simple feasibility and objectives of a subset.
    fn naive(robots: &[Robot], task: &Task, subset: &[usize]) -> Option<[f64; 3]> {
        if subset.is_empty() {
            return None;
        }
        let (s_req, a_req) = task.requirement();
        let r = s_req.len();
        let get = |i: usize, k: usize| -> f64 {
            if k < r {
                robots[i].sensing[k]
            } else {
                robots[i].actuating[k - r]
            }
        };
        let req: Vec<f64> = s_req.iter().chain(&a_req).copied().collect();
        for (k, &q) in req.iter().enumerate() {
            let sum: f64 = subset.iter().map(|&i| get(i, k)).sum();
            if q > 0.0 && sum < q - TOL {
                return None;
            }
        }
        for c in &task.locational_constraints {
            let (j, l) = (c.sensor, r + c.actuator);
            let ok = match c.relation {
                Relation::Same => {
                    let carriers: Vec<usize> = subset
                        .iter()
                        .copied()
                        .filter(|&i| get(i, j) > 0.0 && get(i, l) > 0.0)
                        .collect();
                    let s: f64 = carriers.iter().map(|&i| get(i, j)).sum();
                    let a: f64 = carriers.iter().map(|&i| get(i, l)).sum();
                    s >= req[j] - TOL && a >= req[l] - TOL
                }
                Relation::Different => {
                    // Try every assignment of every member to the sensing side or
                    // the actuating side.
                    (0u32..(1 << subset.len())).any(|side| {
                        let (mut s, mut a) = (0.0, 0.0);
                        for (b, &i) in subset.iter().enumerate() {
                            if side & (1 << b) != 0 {
                                s += get(i, j);
                            } else {
                                a += get(i, l);
                            }
                        }
                        s >= req[j] - TOL && a >= req[l] - TOL
                    })
                }
            };
            if !ok {
                return None;
            }
        }
        let time = subset
            .iter()
            .map(|&i| robots[i].travel_time(task.target))
            .fold(0.0, f64::max);
        let cost = subset.iter().map(|&i| robots[i].cost).sum();
        Some([time, cost, subset.len() as f64])
    }

    fn eq(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    fn same(a: &[f64; 3], b: &[f64; 3]) -> bool {
        (0..3).all(|k| eq(a[k], b[k]))
    }

    fn dominated_by(p: &[f64; 3], q: &[f64; 3]) -> bool {
        (0..3).all(|k| q[k] <= p[k] || eq(q[k], p[k])) && !same(p, q)
    }

    /// The naive front: all feasible vectors, O(k^2) non-dominance filter, each
    /// vector once.
    fn naive_front(robots: &[Robot], task: &Task) -> Vec<[f64; 3]> {
        let n = robots.len();
        let feasible: Vec<[f64; 3]> = (1u32..(1 << n))
            .filter_map(|mask| {
                let subset: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
                naive(robots, task, &subset)
            })
            .collect();
        let mut front: Vec<[f64; 3]> = Vec::new();
        for p in &feasible {
            if feasible.iter().any(|q| dominated_by(p, q)) {
                continue;
            }
            if !front.iter().any(|q| same(p, q)) {
                front.push(*p);
            }
        }
        front
    }

    #[test]
    fn matches_naive_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2024);
        let mut nonempty = 0;
        for case in 0..150 {
            let n = rng.gen_range(0..=10);
            let (robots, task) = random_case(&mut rng, n);
            let idx: Vec<usize> = (0..n).collect();
            let problem = Problem::new(&robots, &idx, &task, FeasibilityWeights::default());
            let got = true_front(&problem).unwrap();
            assert_eq!(got.subsets, (1u64 << n) - 1);
            let want = naive_front(&robots, &task);
            let pts = got.archive.points();
            assert_eq!(pts.len(), want.len(), "case {case}: {pts:?} vs {want:?}");
            for p in &want {
                assert!(pts.iter().any(|q| same(p, q)), "case {case}: missing {p:?}");
            }
            // Every reported coalition really attains its vector and is feasible.
            for e in got.archive.entries() {
                let subset: Vec<usize> = e.members.iter().map(|&m| m as usize).collect();
                assert!(subset.windows(2).all(|w| w[0] < w[1]), "sorted");
                let p = naive(&robots, &task, &subset).expect("feasible");
                assert!(same(&p, &e.eval.point), "case {case}");
                assert!(e.eval.feasible);
            }
            nonempty += usize::from(!want.is_empty());
        }
        assert!(
            nonempty > 40,
            "only {nonempty} cases had a feasible coalition"
        );
    }

    #[test]
    fn rejects_too_many_candidates() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let (robots, task) = random_case(&mut rng, MAX_CANDIDATES + 1);
        let idx: Vec<usize> = (0..robots.len()).collect();
        let problem = Problem::new(&robots, &idx, &task, FeasibilityWeights::default());
        let err = true_front(&problem).unwrap_err();
        assert_eq!(
            err,
            EnumerateError::TooManyCandidates {
                candidates: 23,
                max: 22
            }
        );
        assert!(err.to_string().contains("23 candidates"));
    }

    #[test]
    fn no_candidates_no_front() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let (robots, task) = random_case(&mut rng, 0);
        let problem = Problem::new(&robots, &[], &task, FeasibilityWeights::default());
        let got = true_front(&problem).unwrap();
        assert!(got.archive.is_empty());
        assert_eq!(got.subsets, 0);
    }
}
