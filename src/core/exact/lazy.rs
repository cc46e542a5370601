//! Lazy evaluation for the greedy covers of the exact searches: the candidate
//! of best score, rescoring only the candidates that reach the top.
//!
//! A greedy cover's score of a candidate (what it adds to the needs still
//! short, per unit of weight) can only fall as members are added, since the
//! shortfalls only shrink. So a score computed earlier is an upper bound on the
//! current one, and the candidate on top of a heap of such bounds whose fresh
//! score still equals its bound is the best one (Minoux's accelerated greedy).
//! Ties go to the lowest key, as a scan in key order that keeps the first
//! strictly better score would have it; the picks are those of that scan, at
//! a fraction of its work (`results/exact.md`).
//!
//! # References
//!
//! - M. Minoux, "Accelerated greedy algorithms for maximizing submodular set
//!   functions", Optimization Techniques, LNCS 7, Springer 1978.
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// A score bound with its key: greater scores first, then lower keys.
#[derive(Debug, Clone, Copy)]
struct Entry<K> {
    score: f64,
    key: K,
}

impl<K: Ord> PartialEq for Entry<K> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl<K: Ord> Eq for Entry<K> {}

impl<K: Ord> PartialOrd for Entry<K> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<K: Ord> Ord for Entry<K> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.score
            .total_cmp(&other.score)
            .then_with(|| Reverse(&self.key).cmp(&Reverse(&other.key)))
    }
}

/// Candidates (by key) with bounds on their scores.
#[derive(Debug)]
pub(super) struct Lazy<K> {
    heap: BinaryHeap<Entry<K>>,
}

impl<K: Ord + Copy> Lazy<K> {
    /// The candidates `(key, score)` of positive score.
    pub(super) fn new(scored: impl IntoIterator<Item = (K, f64)>) -> Self {
        let heap = scored
            .into_iter()
            .filter(|&(_, s)| s > 0.0)
            .map(|(key, score)| Entry { score, key })
            .collect();
        Lazy { heap }
    }

    /// The candidate of best current score (`score(key)`, `None` for one that
    /// can no longer be picked), ties to the lowest key; it leaves the heap.
    /// `None` when no candidate has a positive score. Scores must never rise
    /// between calls.
    pub(super) fn pop(&mut self, mut score: impl FnMut(K) -> Option<f64>) -> Option<K> {
        while let Some(top) = self.heap.pop() {
            let Some(now) = score(top.key).filter(|&s| s > 0.0) else {
                continue;
            };
            if now >= top.score {
                return Some(top.key);
            }
            self.heap.push(Entry {
                score: now,
                key: top.key,
            });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Greedy covers of random integer needs, picked by a full scan in key
    /// order (first strictly better score) and lazily: the same picks.
    #[test]
    fn picks_what_a_full_scan_picks() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let mut picks = 0;
        for _ in 0..300 {
            let (n, w) = (rng.gen_range(1..60), rng.gen_range(1..5));
            let need: Vec<f64> = (0..w).map(|_| f64::from(rng.gen_range(1..12))).collect();
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..w).map(|_| f64::from(rng.gen_range(0..4))).collect())
                .collect();
            // Few distinct weights, so that ties happen.
            let weights: Vec<f64> = (0..n).map(|_| f64::from(rng.gen_range(1..4))).collect();
            let score = |p: usize, left: &[f64]| {
                let gain: f64 = rows[p]
                    .iter()
                    .zip(left)
                    .zip(&need)
                    .filter(|(_, &d)| d > 0.0)
                    .map(|((x, d), n)| x.min(*d) / n)
                    .sum();
                gain / weights[p]
            };
            let run = |lazy: bool| {
                let mut left = need.clone();
                let mut taken = vec![false; n];
                let mut heap = Lazy::new((0..n).map(|p| (p, score(p, &left))));
                let mut out = Vec::new();
                while left.iter().any(|&d| d > 0.0) {
                    let pick = if lazy {
                        heap.pop(|p| Some(score(p, &left)))
                    } else {
                        let mut best: Option<(usize, f64)> = None;
                        for p in (0..n).filter(|&p| !taken[p]) {
                            let s = score(p, &left);
                            if s > 0.0 && best.is_none_or(|b| s > b.1) {
                                best = Some((p, s));
                            }
                        }
                        best.map(|b| b.0)
                    };
                    let Some(p) = pick else { break };
                    taken[p] = true;
                    left.iter_mut().zip(&rows[p]).for_each(|(d, x)| *d -= x);
                    out.push(p);
                }
                out
            };
            let (full, lazy) = (run(false), run(true));
            assert_eq!(full, lazy);
            picks += full.len();
        }
        assert!(picks > 500, "only {picks} picks");
    }
}
