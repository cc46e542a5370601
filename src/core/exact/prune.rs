//! Exact pruning of candidates that enough others dominate.
//!
//! Within one subproblem every member shares the level's arrival time, so a
//! candidate `j` is at least as good as `i` when its extended row, capped at the
//! task's requirement, is componentwise `>=` that of `i` (on the columns with a
//! positive requirement) and it costs no more. With ties broken by index (`j`
//! before `i` when rows and costs are equal) this relation is acyclic.
//!
//! If `i` has at least `m` such dominators among the level's candidates, a
//! solution with at most `m` members besides the last one that holds `i` leaves
//! at least one dominator `j` out; swapping `i` for `j` keeps it feasible (capped
//! rows only grow, and capping at the requirement never changes whether a sum
//! reaches it) and costs no more. Repeating the swap ends (the relation is
//! acyclic) with an optimal solution free of pruned candidates, so dropping every
//! candidate with `>= m` dominators keeps the subproblem's optimum.
use crate::core::problem::Problem;

/// Dominator counts over a growing prefix of candidates.
#[derive(Debug, Clone)]
pub(super) struct Dominance {
    /// Capped rows of the candidates added so far, `width` wide, in insertion order.
    rows: Vec<f64>,
    costs: Vec<f64>,
    ids: Vec<usize>,
    width: usize,
    /// Dominators of each added candidate among the added ones.
    counts: Vec<u32>,
    /// Position of a candidate in the insertion order (`usize::MAX` until added).
    slot: Vec<usize>,
}

impl Dominance {
    /// An empty prefix of `problem`'s candidates.
    pub(super) fn new(problem: &Problem, columns: &[usize]) -> Self {
        Dominance {
            rows: Vec::new(),
            costs: Vec::new(),
            ids: Vec::new(),
            width: columns.len(),
            counts: Vec::new(),
            slot: vec![usize::MAX; problem.len()],
        }
    }

    /// Adds candidate `i` (capped row over `columns`) to the prefix.
    pub(super) fn add(&mut self, problem: &Problem, columns: &[usize], i: usize) {
        let req = problem.ext_requirement();
        let row = problem.ext_row(i);
        let capped: Vec<f64> = columns.iter().map(|&k| row[k].min(req[k])).collect();
        let cost = problem.cost_of(i);
        let mut mine = 0u32;
        for s in 0..self.ids.len() {
            let other = &self.rows[s * self.width..(s + 1) * self.width];
            let (oc, oi) = (self.costs[s], self.ids[s]);
            if beats(other, oc, oi, &capped, cost, i) {
                mine += 1;
            } else if beats(&capped, cost, i, other, oc, oi) {
                self.counts[s] += 1;
            }
        }
        self.slot[i] = self.ids.len();
        self.rows.extend_from_slice(&capped);
        self.costs.push(cost);
        self.ids.push(i);
        self.counts.push(mine);
    }

    /// Dominators of candidate `i` in the prefix (0 when not added).
    pub(super) fn count(&self, i: usize) -> u32 {
        match self.slot.get(i) {
            Some(&s) if s != usize::MAX => self.counts[s],
            _ => 0,
        }
    }
}

/// Whether `(a, ca, ia)` dominates `(b, cb, ib)` in the sense of the module docs
/// (times aside).
fn beats(a: &[f64], ca: f64, ia: usize, b: &[f64], cb: f64, ib: usize) -> bool {
    if ca > cb {
        return false;
    }
    let mut equal = true;
    for (x, y) in a.iter().zip(b) {
        if x < y {
            return false;
        }
        equal &= x == y;
    }
    !equal || ca < cb || ia < ib
}

/// The candidates of `pool` that fewer than `m` others of `pool` dominate, for one
/// program with the needs `need` on `columns` (rows capped there). With `by_time`
/// a dominator must also arrive no later (for programs whose time is not fixed).
///
/// Candidates are taken in an order that extends the dominance relation (cost,
/// then time, then capped row sum descending, then index), and each is compared
/// with the survivors so far only, stopping at `m`: a candidate with `m` or more
/// dominators has at least `m` surviving ones (the first `m` of its dominators in
/// that order have fewer than `m` dominators each, all among its own), so the
/// answer is the same as counting every dominator.
pub(crate) fn survivors(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    m: usize,
    by_time: bool,
) -> Vec<usize> {
    let w = columns.len();
    let mut capped = vec![0.0; pool.len() * w];
    let mut order: Vec<(usize, usize, f64)> = Vec::with_capacity(pool.len());
    for (at, &i) in pool.iter().enumerate() {
        let row = problem.ext_row(i);
        let out = &mut capped[at * w..(at + 1) * w];
        for ((o, &k), &d) in out.iter_mut().zip(columns).zip(need) {
            *o = row[k].min(d);
        }
        let sum: f64 = out.iter().sum();
        if sum > 0.0 {
            order.push((i, at, sum));
        }
    }
    let time = |i: usize| if by_time { problem.time_of(i) } else { 0.0 };
    order.sort_by(|a, b| {
        problem
            .cost_of(a.0)
            .total_cmp(&problem.cost_of(b.0))
            .then(time(a.0).total_cmp(&time(b.0)))
            .then(b.2.total_cmp(&a.2))
            .then(a.0.cmp(&b.0))
    });
    let mut kept: Vec<usize> = Vec::new();
    // The survivors' capped rows and row sums (a dominator's sum is no less).
    let mut rows: Vec<f64> = Vec::new();
    let mut sums: Vec<f64> = Vec::new();
    for (i, at, sum) in order {
        let row = &capped[at * w..(at + 1) * w];
        let (ci, ti) = (problem.cost_of(i), time(i));
        let mut dominators = 0;
        for (s, &j) in kept.iter().enumerate() {
            if sums[s] >= sum
                && time(j) <= ti
                && beats(&rows[s * w..(s + 1) * w], problem.cost_of(j), j, row, ci, i)
            {
                dominators += 1;
                if dominators >= m {
                    break;
                }
            }
        }
        if dominators < m {
            kept.push(i);
            rows.extend_from_slice(row);
            sums.push(sum);
        }
    }
    kept
}
