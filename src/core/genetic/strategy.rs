//! What a survival strategy is ([`Strategy`], [`MatingKey`]) and the
//! constraint-domination matrix both NSGA-II and SPEA-II rank with.
use crate::core::pareto::{Point, EQ_TOL};
use crate::core::problem::{compare, Cmp, Evaluation};

/// Key of an individual in mating tournaments, compared lexicographically; the
/// lower key wins.
pub type MatingKey = [f64; 2];

/// What distinguishes NSGA-II from SPEA-II: ranking and environmental survival.
pub trait Strategy: Send {
    /// Short name (`nsga2`, `spea2`).
    fn name(&self) -> &'static str;

    /// Ranks `evals` (parents then offspring) and chooses `keep` survivors: the
    /// first vector of `chosen` receives their indices into `evals`, the second
    /// (parallel) their mating keys. `keep` is at most `evals.len()`.
    fn survive(&mut self, evals: &[Evaluation], keep: usize, chosen: Chosen<'_>) {
        chosen.0.clear();
        chosen.1.clear();
        if keep > 0 {
            self.rank(evals, keep, chosen);
        }
    }

    /// [`Strategy::survive`] for `keep >= 1`, into empty vectors.
    fn rank(&mut self, evals: &[Evaluation], keep: usize, chosen: Chosen<'_>);
}

/// Where [`Strategy::survive`] writes: the survivors' indices and mating keys.
pub type Chosen<'a> = (&'a mut Vec<usize>, &'a mut Vec<MatingKey>);

/// Calls `f` with the index of every set bit of `row`.
#[inline]
pub(super) fn for_each_bit(row: &[u64], mut f: impl FnMut(usize)) {
    for (i, &w) in row.iter().enumerate() {
        let mut w = w;
        while w != 0 {
            f(i * 64 + w.trailing_zeros() as usize);
            w &= w - 1;
        }
    }
}

/// An objective vector with the equality tolerance of each value,
/// `EQ_TOL * max(|v|, 1)`.
#[derive(Debug, Clone, Copy, Default)]
struct TolPoint {
    v: Point,
    t: Point,
}

impl TolPoint {
    fn new(v: Point) -> Self {
        TolPoint {
            v,
            t: v.map(|x| EQ_TOL * x.abs().max(1.0)),
        }
    }
}

/// Pareto relation of two objective vectors in one branch-free pass:
/// `(a weakly dominates b, b weakly dominates a)`, exactly as
/// [`crate::core::pareto::weakly_dominates`] decides it: in every objective
/// `x <= y` or `|x - y| <= EQ_TOL * max(|x|, |y|, 1)`, the bound being
/// `max(t_x, t_y)` (rounding is monotone, so the two are equal).
#[inline]
fn weak_pair(a: &TolPoint, b: &TolPoint) -> (bool, bool) {
    let (mut ab, mut ba) = (true, true);
    for k in 0..3 {
        let (x, y) = (a.v[k], b.v[k]);
        let t = a.t[k].max(b.t[k]);
        ab &= (x <= y) | (x - y <= t);
        ba &= (y <= x) | (y - x <= t);
    }
    (ab, ba)
}

/// Constraint-domination relation of a set: row `i` has bit `j` set when `i`
/// dominates `j` under [`compare`].
#[derive(Debug, Clone, Default)]
pub(super) struct DomMatrix {
    pub(super) m: usize,
    words: usize,
    bits: Vec<u64>,
    feasible: Vec<usize>,
    /// Objective vectors of the feasible ones, in the order of `feasible`.
    fpoints: Vec<TolPoint>,
    infeasible: Vec<usize>,
    infeasible_mask: Vec<u64>,
}

impl DomMatrix {
    /// Builds the relation: every feasible row gets the infeasible ones as a
    /// word mask; only pairs of the same kind are compared one by one.
    pub(super) fn build(&mut self, evals: &[Evaluation]) {
        let m = evals.len();
        let w = m.div_ceil(64);
        self.m = m;
        self.words = w;
        self.bits.clear();
        self.bits.resize(m * w, 0);
        self.feasible.clear();
        self.infeasible.clear();
        self.infeasible_mask.clear();
        self.infeasible_mask.resize(w, 0);
        for (i, e) in evals.iter().enumerate() {
            if e.feasible {
                self.feasible.push(i);
            } else {
                self.infeasible.push(i);
                self.infeasible_mask[i / 64] |= 1u64 << (i % 64);
            }
        }
        let bits = &mut self.bits;
        // Feasible pairs, branch-free (the outcome is unpredictable).
        self.fpoints.clear();
        self.fpoints
            .extend(self.feasible.iter().map(|&i| TolPoint::new(evals[i].point)));
        for (x, (&i, p)) in self.feasible.iter().zip(&self.fpoints).enumerate() {
            for (&j, q) in self.feasible[x + 1..].iter().zip(&self.fpoints[x + 1..]) {
                let (ab, ba) = weak_pair(p, q);
                bits[i * w + j / 64] |= ((ab & !ba) as u64) << (j % 64);
                bits[j * w + i / 64] |= ((ba & !ab) as u64) << (i % 64);
            }
        }
        let mut set = |i: usize, j: usize| bits[i * w + j / 64] |= 1u64 << (j % 64);
        for (x, &i) in self.infeasible.iter().enumerate() {
            for &j in &self.infeasible[x + 1..] {
                match compare(&evals[i], &evals[j]) {
                    Cmp::First => set(i, j),
                    Cmp::Second => set(j, i),
                    Cmp::Neither => {}
                }
            }
        }
        if !self.infeasible.is_empty() {
            for &i in &self.feasible {
                for (r, &mk) in self.bits[i * w..(i + 1) * w]
                    .iter_mut()
                    .zip(&self.infeasible_mask)
                {
                    *r |= mk;
                }
            }
        }
    }

    pub(super) fn row(&self, i: usize) -> &[u64] {
        &self.bits[i * self.words..(i + 1) * self.words]
    }
}
