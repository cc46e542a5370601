//! A dedicated branch and bound for the programs with one cover and nobody
//! forced (coverage `task`, and one team of coverage `subtasks` alone): the
//! lightest set of candidates whose capped rows cover the needs, with at most a
//! given number of members and an optional weight cap.
//!
//! These programs have few members (2-20) and, after the exact pruning, tens
//! to hundreds of candidates; a general solver spends most of its time on
//! simplex pivots there, and a program whose optimum is a tie it must close
//! took it seconds. This search needs none.
//!
//! # Method
//!
//! Depth first, from the better of the caller's start and a greedy cover (the
//! candidate of least weight per unit of what is still short, repeatedly).
//! Two lower bounds on the weight still to add cut a node:
//!
//! - per column still short, covering that shortfall alone, fractionally, by
//!   the available candidates in order of weight per unit of the column (a
//!   fractional knapsack); the largest over the columns. A node where some
//!   column cannot be covered by the largest values of as many candidates as
//!   may still join is cut too;
//! - the Lagrangian bound of [`super::lagrange`] with the count constraint
//!   kept: `sum_c y_c s_c` plus the `room` most negative reduced costs
//!   `w_i - sum_c y_c min(a_ic, s_c)` (`s` the shortfalls, `room` the members
//!   that may still join). The multipliers come from a subgradient ascent at
//!   the root, and again (from the parent's) at nodes of fewer than
//!   [`REASCEND_ABOVE`] members, for their own shortfalls.
//!
//! A node whose weight plus bound does not beat the best by more than a
//! relative 1e-9, or exceeds the cap, is cut. Branching is on the column of the
//! largest knapsack bound: its contributors in order of weight per unit, the
//! `j`-th branch taking contributor `j` and excluding contributors `0..j`
//! (every cover holds a first contributor in that order, so the branches
//! partition the covers). A cover found is the new best (it is never
//! extended: more members only weigh more).
//!
//! The search counts its nodes; past [`NODE_LIMIT`] it stops and says so, and
//! the caller hands the program (the best cover found as a warm start) to the
//! general solver. With more than [`MOST`] members the bounds are too weak
//! and the general solver goes first (both measured in `results/extremes.md`).
//!
//! # References
//!
//! - A. H. Land, A. G. Doig, "An automatic method of solving discrete programming
//!   problems", Econometrica 28(3), 1960 (branch and bound).
//! - N. Christofides, J. Paixão, "Algorithms for large scale set covering
//!   problems", Annals of Operations Research 43, 1993 (branching on the
//!   contributors of one uncovered row, the earlier ones excluded).
//! - G. B. Dantzig, "Discrete-variable extremum problems", Operations Research
//!   5(2), 1957 (the fractional knapsack bound).
//! - J. E. Beasley, "A Lagrangian heuristic for set-covering problems", Naval
//!   Research Logistics 37(1), 1990 (the Lagrangian bound, subgradient steps).
use super::lagrange::Ascent;
use crate::core::problem::CAP_TOL;

/// What the search found.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Found {
    /// The lightest cover (positions into the candidates given), proven.
    Optimal(Vec<usize>),
    /// No cover meets the constraints (proven).
    Infeasible,
    /// The node limit stopped the search; the best cover found so far, if any.
    Stopped(Option<Vec<usize>>),
}

/// A single-cover program: `rows` holds every candidate's row over the needed
/// columns, capped at the needs, `columns` wide.
pub(super) struct Cover<'a> {
    pub rows: &'a [f64],
    pub weights: &'a [f64],
    pub need: &'a [f64],
    /// At most this many members.
    pub most: usize,
    /// Total weight at most this (with a relative 1e-9 of slack).
    pub cap: Option<f64>,
}

/// Subgradient iterations at the root.
const ASCENT: usize = 100;

/// Nodes with fewer members than this re-optimize the multipliers for their
/// own shortfalls (in [`NODE_ASCENT`] iterations from their parent's).
const REASCEND_ABOVE: usize = 3;

/// Subgradient iterations at a node that re-optimizes its multipliers.
const NODE_ASCENT: usize = 30;

/// Programs of at most this many members go to the search first. With more
/// the bound is too weak: it needs tens of thousands of nodes or stops at the
/// limit where the general solver takes milliseconds (`results/extremes.md`).
pub(super) const MOST: usize = 12;

/// Nodes a search may visit before it stops.
pub(super) const NODE_LIMIT: u64 = 200_000;

/// The search's state.
struct Search<'a> {
    p: &'a Cover<'a>,
    m: usize,
    /// Per column: the contributors by weight per unit of the column.
    by_ratio: Vec<Vec<u32>>,
    /// Per column: the contributors by decreasing value in the column.
    by_value: Vec<Vec<u32>>,
    available: Vec<bool>,
    chosen: Vec<usize>,
    short: Vec<f64>,
    best: Option<(f64, Vec<usize>)>,
    nodes: u64,
    limit: u64,
    /// The root's multipliers (per column) for the Lagrangian bound.
    y: Vec<f64>,
    /// Scratch: the reduced costs of a node's negative candidates.
    negative: Vec<f64>,
}

/// The lightest cover (see the module docs), starting from `start` (positions
/// of a cover, used as the first best when it covers within the limits).
pub(super) fn lightest(p: &Cover, start: Option<&[usize]>, limit: u64) -> Found {
    lightest_from(p, start, limit, None)
}

/// [`lightest`] with the root's ascent started from `y` (the multipliers of
/// a search over more candidates) and [`NODE_ASCENT`] iterations, when given.
fn lightest_from(p: &Cover, start: Option<&[usize]>, limit: u64, y: Option<Vec<f64>>) -> Found {
    let n = p.weights.len();
    let mut s = Search::new(p, limit);
    let iterations = match y {
        Some(y) => {
            s.y = y;
            NODE_ASCENT
        }
        None => ASCENT,
    };
    let greedy = s.greedy();
    for start in start.into_iter().chain(greedy.as_deref()) {
        let weight: f64 = start.iter().map(|&i| p.weights[i]).sum();
        if start.len() <= p.most && s.worth(weight) && s.covers(start) {
            s.best = Some((weight, start.to_vec()));
        }
    }
    let upper = s.best.as_ref().map(|b| b.0).or(p.cap);
    if let Some(upper) = upper.filter(|u| u.is_finite()) {
        s.y = s.ascend(upper, iterations);
        let kept = s.fixed(upper);
        if kept.len() * 4 < n * 3 {
            return on_kept(p, &kept, s.best.map(|b| b.1), limit, s.y);
        }
    }
    let complete = s.node(0.0);
    match (complete, s.best) {
        (true, Some((_, b))) => Found::Optimal(sorted(b)),
        (true, None) => Found::Infeasible,
        (false, b) => Found::Stopped(b.map(|(_, b)| sorted(b))),
    }
}

/// [`lightest`] over the candidates `kept` alone (positions into `p`'s), from
/// `best` (positions into `p`'s, all of them kept) and the multipliers `y`;
/// the answer in `p`'s positions.
fn on_kept(p: &Cover, kept: &[usize], best: Option<Vec<usize>>, limit: u64, y: Vec<f64>) -> Found {
    let m = p.need.len();
    let rows: Vec<f64> = kept
        .iter()
        .flat_map(|&i| p.rows[i * m..(i + 1) * m].iter().copied())
        .collect();
    let weights: Vec<f64> = kept.iter().map(|&i| p.weights[i]).collect();
    let sub = Cover {
        rows: &rows,
        weights: &weights,
        need: p.need,
        most: p.most,
        cap: p.cap,
    };
    let start: Option<Vec<usize>> = best.and_then(|b| {
        b.iter()
            .map(|&i| kept.iter().position(|&k| k == i))
            .collect()
    });
    let back = |v: Vec<usize>| sorted(v.into_iter().map(|j| kept[j]).collect());
    match lightest_from(&sub, start.as_deref(), limit, Some(y)) {
        Found::Optimal(v) => Found::Optimal(back(v)),
        Found::Infeasible => Found::Infeasible,
        Found::Stopped(v) => Found::Stopped(v.map(back)),
    }
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

impl<'a> Search<'a> {
    /// The search's start: every candidate available, nothing chosen, no
    /// multipliers; per column the contributors by weight per unit, and by
    /// value.
    fn new(p: &'a Cover<'a>, limit: u64) -> Self {
        let m = p.need.len();
        let n = p.weights.len();
        let row = |i: usize| &p.rows[i * m..(i + 1) * m];
        let mut by_ratio = Vec::with_capacity(m);
        let mut by_value = Vec::with_capacity(m);
        for c in 0..m {
            let mut of: Vec<u32> = (0..n as u32)
                .filter(|&i| row(i as usize)[c] > 0.0)
                .collect();
            let ratio = |i: u32| p.weights[i as usize] / row(i as usize)[c];
            of.sort_by(|&a, &b| ratio(a).total_cmp(&ratio(b)).then(a.cmp(&b)));
            by_ratio.push(of.clone());
            of.sort_by(|&a, &b| {
                row(b as usize)[c]
                    .total_cmp(&row(a as usize)[c])
                    .then(a.cmp(&b))
            });
            by_value.push(of);
        }
        Search {
            p,
            m,
            by_ratio,
            by_value,
            available: vec![true; n],
            chosen: Vec::new(),
            short: p.need.to_vec(),
            best: None,
            nodes: 0,
            limit,
            y: vec![0.0; m],
            negative: Vec::new(),
        }
    }
}

impl Search<'_> {
    fn row(&self, i: usize) -> &[f64] {
        &self.p.rows[i * self.m..(i + 1) * self.m]
    }

    fn within_cap(&self, weight: f64) -> bool {
        self.p
            .cap
            .is_none_or(|cap| weight <= cap + 1e-9 * (1.0 + cap.abs()))
    }

    fn covers(&self, members: &[usize]) -> bool {
        (0..self.m).all(|c| {
            let sum: f64 = members.iter().map(|&i| self.row(i)[c]).sum();
            sum >= self.p.need[c] - CAP_TOL
        })
    }

    /// Explores the node of the current members (`weight` their total);
    /// false when the node limit stopped it.
    fn node(&mut self, weight: f64) -> bool {
        self.nodes += 1;
        if self.nodes > self.limit {
            return false;
        }
        let Some((bound, column)) = self.bound() else {
            return true; // some column cannot be covered any more
        };
        let Some(column) = column else {
            // Covered: a better cover (the bound kept only better ones).
            self.best = Some((weight, self.chosen.clone()));
            return true;
        };
        if !self.worth(weight + bound) {
            return true;
        }
        let mut lagrangian = self.lagrangian();
        let parent_y = (self.chosen.len() < REASCEND_ABOVE).then(|| self.y.clone());
        if parent_y.is_some() && self.worth(weight + lagrangian) {
            if let Some(upper) = self.best.as_ref().map(|b| b.0).or(self.p.cap) {
                self.y = self.ascend(upper - weight, NODE_ASCENT);
                lagrangian = self.lagrangian();
            }
        }
        let done = self.branch(weight, lagrangian, column);
        if let Some(y) = parent_y {
            self.y = y;
        }
        done
    }

    /// The children of a node whose members weigh `weight` with the Lagrangian
    /// bound `lagrangian`, branching on `column`.
    fn branch(&mut self, weight: f64, lagrangian: f64, column: usize) -> bool {
        if !self.worth(weight + lagrangian) {
            return true;
        }
        if self.chosen.len() >= self.p.most {
            return true;
        }
        let mut excluded = Vec::new();
        let mut complete = true;
        for k in 0..self.by_ratio[column].len() {
            let j = self.by_ratio[column][k] as usize;
            if !self.available[j] {
                continue;
            }
            let w = weight + self.p.weights[j];
            if self.worth(w) {
                self.take(j, true);
                let done = self.node(w);
                self.take(j, false);
                if !done {
                    complete = false;
                    break;
                }
            }
            self.available[j] = false;
            excluded.push(j);
        }
        for j in excluded {
            self.available[j] = true;
        }
        complete
    }

    /// Whether a total weight of `w` may still beat the best and keep the cap.
    fn worth(&self, w: f64) -> bool {
        self.within_cap(w)
            && self
                .best
                .as_ref()
                .is_none_or(|(b, _)| w < b - 1e-9 * (1.0 + b.abs()))
    }

    fn take(&mut self, j: usize, on: bool) {
        let sign = if on { -1.0 } else { 1.0 };
        for c in 0..self.m {
            self.short[c] += sign * self.p.rows[j * self.m + c];
        }
        self.available[j] = !on;
        if on {
            self.chosen.push(j);
        } else {
            self.chosen.pop();
        }
    }

    /// The Lagrangian bound on the weight still to add at the node, with the
    /// root's multipliers `y`: `sum_c y_c s_c` plus the `room` most negative
    /// reduced costs `w_i - sum_c y_c min(a_ic, s_c)` of the available
    /// candidates (`s` the shortfalls; see [`super::lagrange`]: any cover of
    /// at most `room` candidates weighs at least that).
    fn lagrangian(&mut self) -> f64 {
        let room = self.p.most.saturating_sub(self.chosen.len());
        let mut bound = 0.0;
        for c in 0..self.m {
            let s = self.short[c] - CAP_TOL;
            if s > 0.0 {
                bound += self.y[c] * s;
            }
        }
        self.negative.clear();
        for (i, &w) in self.p.weights.iter().enumerate() {
            if !self.available[i] {
                continue;
            }
            let row = &self.p.rows[i * self.m..(i + 1) * self.m];
            let mut r = w;
            for ((&a, &s), &y) in row.iter().zip(&self.short).zip(&self.y) {
                if s > CAP_TOL {
                    r -= y * a.min(s);
                }
            }
            if r < 0.0 {
                self.negative.push(r);
            }
        }
        if self.negative.len() > room {
            if room == 0 {
                return bound;
            }
            self.negative
                .select_nth_unstable_by(room - 1, |a, b| a.total_cmp(b));
            self.negative.truncate(room);
        }
        bound + self.negative.iter().sum::<f64>()
    }

    /// The candidates that can be in a cover of weight at most `upper` by
    /// the root's Lagrangian bound with the count kept: with `T` the `most`
    /// most negative reduced costs (`L` the bound), a cover holding `j` outside
    /// `T` weighs at least `L + r_j - r_last`, `r_last` the largest in `T`
    /// (`L + max(0, r_j)` when `T` has fewer than `most`); the best cover
    /// found so far is always kept.
    fn fixed(&self, upper: f64) -> Vec<usize> {
        let n = self.p.weights.len();
        let most = self.p.most;
        let reduced: Vec<f64> = (0..n)
            .map(|i| {
                let row = self.row(i);
                let taken: f64 = (0..self.m).map(|c| self.y[c] * row[c]).sum();
                self.p.weights[i] - taken
            })
            .collect();
        let mut negative: Vec<f64> = reduced.iter().copied().filter(|&r| r < 0.0).collect();
        negative.sort_by(f64::total_cmp);
        negative.truncate(most);
        let base: f64 = (0..self.m).map(|c| self.y[c] * self.p.need[c]).sum::<f64>()
            + negative.iter().sum::<f64>();
        let last = match negative.len() == most {
            true => negative.last().copied().unwrap_or(0.0),
            false => 0.0,
        };
        let tol = 1e-9 * (1.0 + upper.abs());
        let best = self.best.as_ref().map(|b| b.1.as_slice()).unwrap_or(&[]);
        (0..n)
            .filter(|&i| {
                let least = base + (reduced[i] - last).max(0.0);
                least <= upper + tol || best.contains(&i)
            })
            .collect()
    }

    /// Multipliers for [`Search::lagrangian`] at the root by subgradient ascent
    /// towards `upper` (Polyak's step, halved after five iterations without
    /// a better bound): the subproblem takes the `most` most negative reduced
    /// costs, so the bound is that of the relaxation with the count constraint.
    fn ascend(&mut self, upper: f64, iterations: usize) -> Vec<f64> {
        let m = self.m;
        let room = self.p.most.saturating_sub(self.chosen.len());
        let mut y = self.y.clone();
        let mut ascent = Ascent::new(&y);
        let mut g = vec![0.0; m];
        let mut reduced: Vec<(f64, usize)> = Vec::with_capacity(self.p.weights.len());
        let short: Vec<f64> = self.short.iter().map(|&x| (x - CAP_TOL).max(0.0)).collect();
        for _ in 0..iterations {
            reduced.clear();
            for (i, &w) in self.p.weights.iter().enumerate() {
                if !self.available[i] {
                    continue;
                }
                let row = self.row(i);
                let r = w - (0..m).map(|c| y[c] * row[c].min(short[c])).sum::<f64>();
                if r < 0.0 {
                    reduced.push((r, i));
                }
            }
            if reduced.len() > room {
                if room == 0 {
                    reduced.clear();
                } else {
                    reduced.select_nth_unstable_by(room - 1, |a, b| a.0.total_cmp(&b.0));
                    reduced.truncate(room);
                }
            }
            let mut bound: f64 = (0..m).map(|c| y[c] * short[c]).sum();
            g.copy_from_slice(&short);
            for &(r, i) in &reduced {
                bound += r;
                let row = self.row(i);
                for c in 0..m {
                    g[c] -= row[c].min(short[c]);
                }
            }
            if !ascent.step(&mut y, &mut g, bound, upper) {
                break;
            }
        }
        ascent.best()
    }

    /// A greedy cover (the candidate of the least weight per unit of what is
    /// still short, repeatedly), if one exists.
    fn greedy(&self) -> Option<Vec<usize>> {
        let mut short = self.p.need.to_vec();
        let mut taken = vec![false; self.p.weights.len()];
        let mut chosen = Vec::new();
        while short.iter().any(|&x| x > CAP_TOL) {
            let mut pick: Option<(f64, usize)> = None;
            for (i, &w) in self.p.weights.iter().enumerate() {
                if taken[i] {
                    continue;
                }
                let row = self.row(i);
                let gain: f64 = (0..self.m)
                    .filter(|&c| short[c] > CAP_TOL)
                    .map(|c| row[c].min(short[c]) / self.p.need[c])
                    .sum();
                if gain > 0.0 && pick.is_none_or(|(r, _)| w / gain < r) {
                    pick = Some((w / gain, i));
                }
            }
            let (_, i) = pick?;
            taken[i] = true;
            chosen.push(i);
            for (s, a) in short.iter_mut().zip(self.row(i)) {
                *s -= a;
            }
        }
        Some(chosen)
    }

    /// The node's bound on the weight still to add and the column it comes
    /// from (`None` when every column is covered); `None` overall when some
    /// column cannot be covered by the members that may still join.
    fn bound(&self) -> Option<(f64, Option<usize>)> {
        let room = self.p.most.saturating_sub(self.chosen.len());
        let mut best: (f64, Option<usize>) = (0.0, None);
        for c in 0..self.m {
            let short = self.short[c];
            if short <= CAP_TOL {
                continue;
            }
            // Fewest members: the largest values first.
            let (mut got, mut used) = (0.0, 0);
            for &i in &self.by_value[c] {
                if used == room || got >= short - CAP_TOL {
                    break;
                }
                if self.available[i as usize] {
                    got += self.row(i as usize)[c];
                    used += 1;
                }
            }
            if got < short - CAP_TOL {
                return None;
            }
            // Least weight, fractionally.
            let (mut left, mut weight) = (short - CAP_TOL, 0.0);
            for &i in &self.by_ratio[c] {
                let i = i as usize;
                if !self.available[i] {
                    continue;
                }
                let a = self.row(i)[c];
                if a >= left {
                    weight += self.p.weights[i] * left / a;
                    left = 0.0;
                    break;
                }
                weight += self.p.weights[i];
                left -= a;
            }
            if left > 0.0 {
                return None;
            }
            if best.1.is_none() || weight > best.0 {
                best = (weight, Some(c));
            }
        }
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The lightest cover by trying every subset.
    fn brute(p: &Cover) -> Option<f64> {
        let n = p.weights.len();
        let m = p.need.len();
        let mut best: Option<f64> = None;
        for mask in 0u32..(1 << n) {
            let members: Vec<usize> = (0..n).filter(|&i| mask >> i & 1 == 1).collect();
            if members.len() > p.most {
                continue;
            }
            let covers = (0..m).all(|c| {
                members.iter().map(|&i| p.rows[i * m + c]).sum::<f64>() >= p.need[c] - CAP_TOL
            });
            let w: f64 = members.iter().map(|&i| p.weights[i]).sum();
            if covers && p.cap.is_none_or(|cap| w <= cap + 1e-9) && best.is_none_or(|b| w < b) {
                best = Some(w);
            }
        }
        best
    }

    #[test]
    fn lightest_cover_matches_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut found = 0;
        for case in 0..400 {
            let n = rng.gen_range(1..=12);
            let m = rng.gen_range(1..=4);
            let need: Vec<f64> = (0..m).map(|_| f64::from(rng.gen_range(1..=5u8))).collect();
            let mut rows = Vec::new();
            for _ in 0..n {
                for &d in &need {
                    let v = if rng.gen_bool(0.5) {
                        f64::from(rng.gen_range(0..=4u8))
                    } else {
                        0.0
                    };
                    rows.push(v.min(d));
                }
            }
            let weights: Vec<f64> = (0..n)
                .map(|_| {
                    if case % 3 == 0 {
                        1.0
                    } else {
                        f64::from(rng.gen_range(1..=20u8)) / 4.0
                    }
                })
                .collect();
            let most = rng.gen_range(1..=n);
            let cap = (case % 4 == 0).then(|| f64::from(rng.gen_range(1..=30u8)) / 2.0);
            let p = Cover {
                rows: &rows,
                weights: &weights,
                need: &need,
                most,
                cap,
            };
            let want = brute(&p);
            match lightest(&p, None, NODE_LIMIT) {
                Found::Optimal(chosen) => {
                    let w: f64 = chosen.iter().map(|&i| weights[i]).sum();
                    let Some(b) = want else {
                        panic!("case {case}: found {chosen:?}, none exists")
                    };
                    assert!((w - b).abs() < 1e-9, "case {case}: {w} against {b}");
                    assert!(chosen.len() <= most);
                    found += 1;
                }
                Found::Infeasible => assert_eq!(want, None, "case {case}"),
                Found::Stopped(_) => panic!("case {case}: stopped"),
            }
        }
        assert!(found > 100, "only {found} cases had a cover");
    }

    #[test]
    fn a_node_limit_stops_with_the_best_cover_found() {
        // A triangle: three columns, every candidate covers two. The
        // relaxation's 1.5 is below the optimum 2, so the root cannot settle
        // it; one node is not enough, the full search proves 2.
        let rows = vec![1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0];
        let weights = vec![1.0; 3];
        let need = vec![1.0; 3];
        let p = Cover {
            rows: &rows,
            weights: &weights,
            need: &need,
            most: 3,
            cap: None,
        };
        match lightest(&p, None, 1) {
            Found::Stopped(Some(best)) => assert_eq!(best.len(), 2),
            other => panic!("expected a stop with a cover, got {other:?}"),
        }
        assert!(matches!(lightest(&p, None, NODE_LIMIT), Found::Optimal(b) if b.len() == 2));
        // At most one member: no cover.
        let one = Cover { most: 1, ..p };
        assert_eq!(lightest(&one, None, NODE_LIMIT), Found::Infeasible);
    }
}
