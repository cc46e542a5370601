//! Exact reduced-cost fixing for the covering programs of the extremes, from a
//! Lagrangian bound.
//!
//! For a program `min sum_i w_i x_i` s.t. `sum_i a_ic x_i >= N_c` (capped rows
//! `a_ic = min(e_ic, N_c)`, any further constraints aside), every multiplier
//! vector `y >= 0` gives the bound
//!
//! ```text
//! L(y) = sum_c y_c N_c + sum_i min(0, r_i),    r_i = w_i - sum_c y_c a_ic,
//! ```
//!
//! and more: any feasible `x` with `x_j = 1` has `w.x >= L(y) + max(0, r_j)`
//! (since `w.x = sum_i x_i r_i + y.(A x) >= sum_i x_i r_i + y.N`). So when a
//! feasible solution of weight `U` is known, no candidate with
//! `L(y) + r_j > U` is in any solution of weight at most `U`: dropping them keeps
//! every optimal solution, ties included. Dropping more candidates needs only a
//! better `y`, found by subgradient ascent with Polyak's step towards `U`.
//!
//! What it gives: at 5,000-10,000 candidates the greedy cover is within a few
//! percent of the optimum and the cover built from the multipliers closer still
//! (cost 1.6%, 4.9% and 0% above the optimum on 10,000-robot scenarios, seeds
//! 1-3), and most candidates' reduced costs exceed that gap: the cheapest
//! coalition's programs see 20-500 of about 6,000 candidates. Unit weights (the
//! smallest coalition) leave most candidates. What it costs: two ascents of
//! [`ITERATIONS`] passes over the pool's capped rows and one greedy cover, about
//! 10 ms at 6,000 candidates and 20 columns on this machine.
//!
//! # References
//!
//! - M. L. Fisher, "The Lagrangian relaxation method for solving integer
//!   programming problems", Management Science 27(1), 1981.
//! - J. E. Beasley, "A Lagrangian heuristic for set-covering problems", Naval
//!   Research Logistics 37(1), 1990 (subgradient steps, reduced-cost fixing).
use crate::core::problem::{Problem, CAP_TOL};

/// Subgradient iterations.
pub(super) const ITERATIONS: usize = 60;

/// What the fixing kept.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Fixed {
    /// The candidates of the pool that may be in a solution of weight at most
    /// the upper bound used, in the pool's order.
    pub kept: Vec<usize>,
    /// The best Lagrangian bound found (a proven lower bound on the weight).
    pub bound: f64,
    /// A cover built from the multipliers that `accept` took and that is lighter
    /// than the given upper bound (sorted candidates, weight), if one was found:
    /// the fixing then used its weight.
    pub cover: Option<(Vec<usize>, f64)>,
}

/// The candidates of `pool` that can be in a cover of `need` on `columns` of
/// weight at most `upper` (`weight(i)` the weight of candidate `i`: its cost, or
/// 1 for a count), and the Lagrangian lower bound (module docs). `upper` must be
/// the weight of a solution the caller knows; a cover built from the multipliers
/// (the negative reduced costs first, then the lightest per unit of need, then
/// redundant members out, heaviest first) lowers it when `accept` takes it as a
/// solution of the caller's program.
pub(super) fn fix(
    problem: &Problem,
    pool: &[usize],
    columns: &[usize],
    need: &[f64],
    weight: impl Fn(usize) -> f64,
    upper: f64,
    mut accept: impl FnMut(&[usize]) -> bool,
) -> Fixed {
    let rows = capped_rows(problem, pool, columns, need);
    let weights: Vec<f64> = pool.iter().map(|&i| weight(i)).collect();
    let mut upper = upper;
    let mut y = ascend(&rows, &weights, need, upper);
    let (_, reduced) = evaluate(&rows, &weights, need, &y);
    let mut found = None;
    if let Some((picked, wt)) = cover(&rows, &weights, need, &reduced) {
        let mut members: Vec<usize> = picked.iter().map(|&p| pool[p]).collect();
        members.sort_unstable();
        if wt < upper && accept(&members) {
            upper = wt;
            found = Some((members, wt));
            y = ascend(&rows, &weights, need, upper);
        }
    }
    let (bound, reduced) = evaluate(&rows, &weights, need, &y);
    let tol = 1e-9 * (1.0 + upper.abs());
    let kept = pool
        .iter()
        .zip(&reduced)
        .filter(|(_, &r)| bound + r.max(0.0) <= upper + tol)
        .map(|(&i, _)| i)
        .collect();
    Fixed {
        kept,
        bound,
        cover: found,
    }
}

/// A cover from reduced costs (see [`fix`]): pool positions and weight, or
/// `None` when the pool cannot cover the need.
fn cover(
    rows: &[f64],
    weights: &[f64],
    need: &[f64],
    reduced: &[f64],
) -> Option<(Vec<usize>, f64)> {
    let w = need.len();
    let row = |p: usize| &rows[p * w..(p + 1) * w];
    let mut sums = vec![0.0; w];
    let mut taken = vec![false; weights.len()];
    let mut picked = Vec::new();
    let take = |p: usize, sums: &mut [f64], picked: &mut Vec<usize>, taken: &mut [bool]| {
        taken[p] = true;
        picked.push(p);
        sums.iter_mut().zip(row(p)).for_each(|(s, a)| *s += a);
    };
    for p in (0..weights.len()).filter(|&p| reduced[p] < 0.0) {
        take(p, &mut sums, &mut picked, &mut taken);
    }
    let short = |sums: &[f64]| sums.iter().zip(need).any(|(s, d)| *s < d - CAP_TOL);
    while short(&sums) {
        let mut best: Option<(usize, f64)> = None;
        for p in (0..weights.len()).filter(|&p| !taken[p]) {
            let gain: f64 = row(p)
                .iter()
                .zip(&sums)
                .zip(need)
                .map(|((a, s), d)| a.min((d - s).max(0.0)) / d)
                .sum();
            if gain > 0.0 {
                let score = gain / weights[p].max(1e-12);
                if best.is_none_or(|b| score > b.1) {
                    best = Some((p, score));
                }
            }
        }
        let (p, _) = best?;
        take(p, &mut sums, &mut picked, &mut taken);
    }
    // Redundant members out, heaviest first.
    picked.sort_by(|&a, &b| weights[b].total_cmp(&weights[a]).then(a.cmp(&b)));
    let mut kept = Vec::new();
    for p in picked {
        let spare = row(p)
            .iter()
            .zip(&sums)
            .zip(need)
            .all(|((a, s), d)| s - a >= d - CAP_TOL);
        if spare {
            sums.iter_mut().zip(row(p)).for_each(|(s, a)| *s -= a);
        } else {
            kept.push(p);
        }
    }
    let wt = kept.iter().map(|&p| weights[p]).sum();
    Some((kept, wt))
}

/// The rows of `pool` over `columns`, capped at `need`, one after another.
fn capped_rows(problem: &Problem, pool: &[usize], columns: &[usize], need: &[f64]) -> Vec<f64> {
    let mut rows = Vec::with_capacity(pool.len() * columns.len());
    for &i in pool {
        let row = problem.ext_row(i);
        rows.extend(columns.iter().zip(need).map(|(&k, &d)| row[k].min(d)));
    }
    rows
}

/// `L(y)` and the reduced costs `r_i` (module docs).
fn evaluate(rows: &[f64], weights: &[f64], need: &[f64], y: &[f64]) -> (f64, Vec<f64>) {
    let w = need.len();
    let mut bound: f64 = y.iter().zip(need).map(|(a, b)| a * b).sum();
    let reduced: Vec<f64> = weights
        .iter()
        .enumerate()
        .map(|(p, &c)| {
            let row = &rows[p * w..(p + 1) * w];
            c - row.iter().zip(y).map(|(a, b)| a * b).sum::<f64>()
        })
        .collect();
    bound += reduced.iter().filter(|&&r| r < 0.0).sum::<f64>();
    (bound, reduced)
}

/// Subgradient ascent on `L(y)` from `y = 0`, step `lambda (upper - L) / |g|^2`
/// with `lambda` halved after every few iterations without a better bound; the
/// best `y` seen.
fn ascend(rows: &[f64], weights: &[f64], need: &[f64], upper: f64) -> Vec<f64> {
    let w = need.len();
    let mut y = vec![0.0; w];
    let mut best = (f64::NEG_INFINITY, y.clone());
    let mut lambda = 2.0;
    let mut stale = 0;
    let mut g = vec![0.0; w];
    for _ in 0..ITERATIONS {
        let mut bound: f64 = y.iter().zip(need).map(|(a, b)| a * b).sum();
        g.copy_from_slice(need);
        for (p, &c) in weights.iter().enumerate() {
            let row = &rows[p * w..(p + 1) * w];
            let r = c - row.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
            if r < 0.0 {
                bound += r;
                g.iter_mut().zip(row).for_each(|(gc, a)| *gc -= a);
            }
        }
        if bound > best.0 {
            best = (bound, y.clone());
            stale = 0;
        } else {
            stale += 1;
            if stale >= 5 {
                lambda *= 0.5;
                stale = 0;
            }
        }
        // Multipliers at zero with a negative subgradient cannot move.
        for (gc, &yc) in g.iter_mut().zip(&y) {
            if yc <= 0.0 && *gc < 0.0 {
                *gc = 0.0;
            }
        }
        let norm: f64 = g.iter().map(|x| x * x).sum();
        let gap = upper - bound;
        if norm <= 0.0 || gap <= 0.0 {
            break;
        }
        let step = lambda * gap / norm;
        y.iter_mut()
            .zip(&g)
            .for_each(|(yc, gc)| *yc = (*yc + step * gc).max(0.0));
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over every subset of a small weighted cover: the lightest
    /// cover's weight, and every candidate in some cover of weight <= upper.
    fn brute(rows: &[Vec<f64>], weights: &[f64], need: &[f64], upper: f64) -> (f64, Vec<bool>) {
        let n = rows.len();
        let mut best = f64::INFINITY;
        let mut usable = vec![false; n];
        for mask in 0u32..(1 << n) {
            let covers = (0..need.len()).all(|c| {
                (0..n)
                    .filter(|i| mask >> i & 1 == 1)
                    .map(|i| rows[i][c].min(need[c]))
                    .sum::<f64>()
                    >= need[c] - 1e-9
            });
            if !covers {
                continue;
            }
            let wt: f64 = (0..n)
                .filter(|i| mask >> i & 1 == 1)
                .map(|i| weights[i])
                .sum();
            best = best.min(wt);
            if wt <= upper + 1e-9 {
                (0..n)
                    .filter(|i| mask >> i & 1 == 1)
                    .for_each(|i| usable[i] = true);
            }
        }
        (best, usable)
    }

    #[test]
    fn keeps_every_candidate_of_a_cover_within_the_upper_bound() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut pruned_some = 0;
        for _ in 0..200 {
            let n = rng.gen_range(3..12);
            let w = rng.gen_range(1..4);
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..w).map(|_| f64::from(rng.gen_range(0..4))).collect())
                .collect();
            let weights: Vec<f64> = (0..n).map(|_| rng.gen_range(1.0..5.0)).collect();
            let need: Vec<f64> = (0..w).map(|_| f64::from(rng.gen_range(1..6))).collect();
            let (opt, _) = brute(&rows, &weights, &need, f64::INFINITY);
            if !opt.is_finite() {
                continue;
            }
            let upper = opt * rng.gen_range(1.0..1.3);
            let (_, usable) = brute(&rows, &weights, &need, upper);
            let flat: Vec<f64> = rows
                .iter()
                .flat_map(|r| r.iter().zip(&need).map(|(a, d)| a.min(*d)))
                .collect();
            let y = ascend(&flat, &weights, &need, upper);
            let (bound, reduced) = evaluate(&flat, &weights, &need, &y);
            assert!(bound <= opt + 1e-9, "bound {bound} above the optimum {opt}");
            let tol = 1e-9 * (1.0 + upper);
            for i in 0..n {
                let kept = bound + reduced[i].max(0.0) <= upper + tol;
                assert!(
                    kept || !usable[i],
                    "candidate {i} of a cover within {upper} dropped"
                );
                pruned_some += usize::from(!kept);
            }
        }
        // The test is not vacuous: the fixing drops candidates on these cases.
        assert!(pruned_some > 50, "only {pruned_some} candidates dropped");
    }
}
