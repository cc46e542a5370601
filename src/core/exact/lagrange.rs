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
//! In coverage `subtasks` each team `k` has its own needs and multipliers `y_k`,
//! and a candidate, which serves one team, has the reduced cost
//! `w_i - max_k y_k.a_ik`; the same argument holds. There the bound is weaker,
//! yet it still drops most candidates of the cheapest coalition.
//!
//! What it gives: at thousands of candidates the greedy cover is within a few
//! percent of the optimum and the cover built from the multipliers closer
//! still, and most candidates' reduced costs exceed that gap, so the cheapest
//! coalition's programs see a small share of the candidates. Unit weights (the
//! smallest coalition) leave most candidates. What it costs: two ascents of
//! [`ITERATIONS`] iterations and one greedy cover. An iteration passes over the
//! candidates that can have a negative reduced cost (a screen from the last
//! full pass, see [`ascend`]), and the cover rescores lazily.
//!
//! The local search of one team's cover (a member swapped for a lighter
//! candidate, or two members for one, among the candidates the first fixing
//! left, then the ascent again over those) lowers the known weight where the
//! multipliers' cover was off, and with it the candidates left; with the
//! optimum's own weight they would be fewer still, which is what the guessed
//! caps of [`super::single_objective`] exploit. The measurements are in
//! `results/exact.md`.
//!
//! # References
//!
//! - M. L. Fisher, "The Lagrangian relaxation method for solving integer
//!   programming problems", Management Science 27(1), 1981.
//! - J. E. Beasley, "A Lagrangian heuristic for set-covering problems", Naval
//!   Research Logistics 37(1), 1990 (subgradient steps, reduced-cost fixing).
use super::lazy::Lazy;
use crate::core::problem::{Problem, CAP_TOL};

/// Subgradient iterations.
const ITERATIONS: usize = 60;

/// The teams' needs side by side: team `k` owns `need[spans[k].0..spans[k].1]`,
/// and a candidate's row holds its capped values for every team in that layout.
struct Layout {
    need: Vec<f64>,
    spans: Vec<(usize, usize)>,
}

impl Layout {
    fn new(teams: &[(Vec<usize>, Vec<f64>)]) -> Self {
        let mut need = Vec::new();
        let mut spans = Vec::new();
        for (_, n) in teams {
            spans.push((need.len(), need.len() + n.len()));
            need.extend_from_slice(n);
        }
        Layout { need, spans }
    }

    fn width(&self) -> usize {
        self.need.len()
    }
}

/// The candidates of `pool` (in its order) that can be in a solution of weight
/// at most `upper`
/// in which every team `(columns, need)` of `teams` is covered by its own members
/// (one team: a plain cover), `weight(i)` the weight of candidate `i` (its cost,
/// or 1 for a count), by the Lagrangian bound (module docs; with several
/// teams a candidate's reduced cost is taken at its best team, since it serves
/// one). `upper` must be the weight of a solution the caller knows; a cover built
/// from the multipliers (the negative reduced costs first, each in its best team,
/// then the lightest per unit of a team's need, then redundant members out,
/// heaviest first) lowers it when `accept` takes it as a solution of the caller's
/// program (the caller keeps what it accepted: a cover is offered only when
/// lighter than the best so far, and the last one accepted is the lightest).
/// Without an `upper` that cover at zero multipliers (a greedy one) is the first
/// known solution; when `accept` refuses it too, nothing is fixed. With one
/// team the multipliers' cover is then improved by local search among the
/// candidates left ([`improve`]); when that gives a lighter cover the caller
/// accepts, the ascent is run again over those candidates alone (a solution
/// within the lighter weight uses none of the others) and fixes more. The
/// answer keeps, per candidate, its bound on the weight of any solution
/// holding it, so the caller can also ask which candidates fit a smaller
/// weight ([`Fixed::within`]).
pub(super) fn fix(
    problem: &Problem,
    pool: &[usize],
    teams: &[(Vec<usize>, Vec<f64>)],
    weight: impl Fn(usize) -> f64,
    upper: Option<f64>,
    mut accept: impl FnMut(&[usize]) -> bool,
) -> Fixed {
    let layout = Layout::new(teams);
    let rows = capped_rows(problem, pool, teams);
    let weights: Vec<f64> = pool.iter().map(|&i| weight(i)).collect();
    // `accept` of a cover given by pool positions.
    let mut accept_at = |picked: &[usize]| {
        let mut members: Vec<usize> = picked.iter().map(|&p| pool[p]).collect();
        members.sort_unstable();
        accept(&members)
    };
    // The weight of the multipliers' cover when it is lighter than `upper` and
    // accepted.
    let mut try_cover = |y: &[f64], upper: f64| {
        let (_, reduced) = evaluate(&rows, &weights, &layout, y);
        let (picked, wt) = cover(&rows, &weights, &layout, &reduced)?;
        (wt < upper && accept_at(&picked)).then_some(wt)
    };
    // Without a known solution, the cover at y = 0 (a greedy one, team by team)
    // is the first.
    let zero = vec![0.0; layout.width()];
    let Some(mut upper) = upper.or_else(|| try_cover(&zero, f64::INFINITY)) else {
        return Fixed {
            kept: pool.iter().map(|&i| (i, f64::NEG_INFINITY)).collect(),
            bound: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        };
    };
    let mut y = ascend(&rows, &weights, &layout, upper, &zero);
    if let Some(wt) = try_cover(&y, upper) {
        // Again for the lighter weight, from where the first ascent ended
        // (any multipliers give a valid bound; these are near the best).
        upper = wt;
        y = ascend(&rows, &weights, &layout, upper, &y);
    }
    let (bound, reduced) = evaluate(&rows, &weights, &layout, &y);
    let kept = within(bound, &reduced, upper)
        .into_iter()
        .map(|p| (p, bound + reduced[p].0.max(0.0)))
        .collect();
    let mut fixed = Fixed { kept, bound, upper };
    if layout.spans.len() == 1 {
        lighter(
            &rows, &weights, &layout, &y, &reduced, &mut fixed, accept_at,
        );
    }
    fixed.kept.iter_mut().for_each(|k| k.0 = pool[k.0]);
    fixed
}

/// One team: a lighter cover than the multipliers' (at `y`, of reduced costs
/// `reduced`) by swaps among the candidates `fixed` keeps ([`improve`]); when
/// `accept`ed, the fixing again over those alone with its weight. `fixed`
/// holds pool positions.
fn lighter(
    rows: &[f64],
    weights: &[f64],
    layout: &Layout,
    y: &[f64],
    reduced: &[(f64, usize)],
    fixed: &mut Fixed,
    mut accept: impl FnMut(&[usize]) -> bool,
) {
    let Some((picked, _)) = cover(rows, weights, layout, reduced) else {
        return;
    };
    let among: Vec<usize> = fixed.kept.iter().map(|k| k.0).collect();
    let (better, wt) = improve(rows, weights, &layout.need, picked, &among);
    let upper = fixed.upper;
    if !(wt < upper - 1e-9 * (1.0 + upper.abs()) && accept(&better)) {
        return;
    }
    let upper = wt;
    let w = layout.width();
    let sub: Vec<f64> = among
        .iter()
        .flat_map(|&p| rows[p * w..(p + 1) * w].iter().copied())
        .collect();
    let sub_weights: Vec<f64> = among.iter().map(|&p| weights[p]).collect();
    let y = ascend(&sub, &sub_weights, layout, upper, y);
    let (b, reduced) = evaluate(&sub, &sub_weights, layout, &y);
    // Both bounds hold: each candidate keeps the larger.
    fixed.upper = upper;
    fixed.bound = fixed.bound.max(b);
    fixed.kept = within(b, &reduced, upper)
        .into_iter()
        .map(|q| {
            let least = fixed.kept[q].1.max(b + reduced[q].0.max(0.0));
            (among[q], least)
        })
        .filter(|k| k.1 <= upper + 1e-9 * (1.0 + upper.abs()))
        .collect();
}

/// What the fixing leaves: the candidates that can be in a solution of weight
/// at most [`Fixed::upper`] (the lightest solution known), each with a lower
/// bound on the weight of any solution holding it.
#[derive(Debug, Clone)]
pub(super) struct Fixed {
    /// `(candidate, least weight of a solution holding it)`, in the pool's order.
    kept: Vec<(usize, f64)>,
    /// A lower bound on every solution's weight (minus infinity: none known).
    pub bound: f64,
    /// The weight of the lightest solution known (infinity: none known).
    pub upper: f64,
}

impl Fixed {
    /// The candidates that can be in a solution of weight at most `weight`
    /// (every one kept for `weight >= upper`).
    pub(super) fn within(&self, weight: f64) -> Vec<usize> {
        let tol = 1e-9 * (1.0 + weight.abs());
        self.kept
            .iter()
            .filter(|k| k.1 <= weight + tol)
            .map(|k| k.0)
            .collect()
    }

    /// Every candidate left.
    pub(super) fn all(&self) -> Vec<usize> {
        self.kept.iter().map(|k| k.0).collect()
    }
}

/// The positions whose reduced cost added to `bound` stays within `upper`.
fn within(bound: f64, reduced: &[(f64, usize)], upper: f64) -> Vec<usize> {
    let tol = 1e-9 * (1.0 + upper.abs());
    (0..reduced.len())
        .filter(|&p| bound + reduced[p].0.max(0.0) <= upper + tol)
        .collect()
}

/// Most improvements a local search makes.
const MOVES: usize = 64;

/// A lighter cover of `need` (one team) than `picked` by local search among
/// the positions `among`: a member swapped for a lighter candidate, or two
/// members for one lighter than both, whenever the cover stays whole, the
/// redundant members then dropped, heaviest first; the first such move each
/// time (members heaviest first, candidates lightest first), at most
/// [`MOVES`] moves. Gives the cover and its weight.
fn improve(
    rows: &[f64],
    weights: &[f64],
    need: &[f64],
    picked: Vec<usize>,
    among: &[usize],
) -> (Vec<usize>, f64) {
    let w = need.len();
    let mut order = among.to_vec();
    order.sort_by(|&a, &b| weights[a].total_cmp(&weights[b]).then(a.cmp(&b)));
    let mut sums = vec![0.0; w];
    for &p in &picked {
        sums.iter_mut()
            .zip(&rows[p * w..(p + 1) * w])
            .for_each(|(s, x)| *s += x);
    }
    let mut inside = vec![false; weights.len()];
    picked.iter().for_each(|&p| inside[p] = true);
    let mut local = Local {
        rows,
        weights,
        need,
        order,
        picked,
        sums,
        inside,
    };
    // Kept heaviest first throughout (the drop keeps the order).
    local.heaviest_first();
    let (mut base, mut pair) = (vec![0.0; w], vec![0.0; w]);
    for _ in 0..MOVES {
        let Some((out, j)) = local.first_move(&mut base, &mut pair) else {
            break;
        };
        local.swap(&out, j);
    }
    let wt = local.picked.iter().map(|&p| weights[p]).sum();
    (local.picked, wt)
}

/// One team's cover under the local search of [`improve`].
struct Local<'a> {
    rows: &'a [f64],
    weights: &'a [f64],
    need: &'a [f64],
    /// The positions the search may take, lightest first.
    order: Vec<usize>,
    /// The cover (heaviest first), its column sums, and who is in it.
    picked: Vec<usize>,
    sums: Vec<f64>,
    inside: Vec<bool>,
}

impl Local<'_> {
    fn row(&self, p: usize) -> &[f64] {
        let w = self.need.len();
        &self.rows[p * w..(p + 1) * w]
    }

    fn heaviest_first(&mut self) {
        let weights = self.weights;
        self.picked
            .sort_by(|&a, &b| weights[b].total_cmp(&weights[a]).then(a.cmp(&b)));
    }

    /// The first candidate outside lighter than `limit` that covers `base`
    /// up to the need.
    fn find(&self, base: &[f64], limit: f64) -> Option<usize> {
        self.order
            .iter()
            .copied()
            .take_while(|&j| self.weights[j] < limit - 1e-12)
            .find(|&j| {
                !self.inside[j]
                    && self
                        .row(j)
                        .iter()
                        .zip(base)
                        .zip(self.need)
                        .all(|((x, b), d)| b + x >= d - CAP_TOL)
            })
    }

    /// The first move (members heaviest first): the positions in `picked` of
    /// one or two members to take out, and the lighter candidate to put in.
    /// `base` and `pair` are work space.
    fn first_move(&self, base: &mut [f64], pair: &mut [f64]) -> Option<(Vec<usize>, usize)> {
        for (u, &m) in self.picked.iter().enumerate() {
            base.iter_mut()
                .zip(&self.sums)
                .zip(self.row(m))
                .for_each(|((b, s), x)| *b = s - x);
            if let Some(j) = self.find(base, self.weights[m]) {
                return Some((vec![u], j));
            }
            for (v, &m2) in self.picked.iter().enumerate().skip(u + 1) {
                pair.iter_mut()
                    .zip(&*base)
                    .zip(self.row(m2))
                    .for_each(|((p, b), x)| *p = b - x);
                if let Some(j) = self.find(pair, self.weights[m] + self.weights[m2]) {
                    return Some((vec![u, v], j));
                }
            }
        }
        None
    }

    /// The members at `out` (positions in `picked`) swapped for `j`, then the
    /// redundant members dropped, heaviest first.
    fn swap(&mut self, out: &[usize], j: usize) {
        let w = self.need.len();
        let rows = self.rows;
        let row = |p: usize| &rows[p * w..(p + 1) * w];
        for &u in out.iter().rev() {
            let m = self.picked.remove(u);
            self.inside[m] = false;
            self.sums.iter_mut().zip(row(m)).for_each(|(s, x)| *s -= x);
        }
        self.inside[j] = true;
        self.picked.push(j);
        self.sums.iter_mut().zip(row(j)).for_each(|(s, x)| *s += x);
        self.heaviest_first();
        let mut u = 0;
        while u < self.picked.len() {
            let r = row(self.picked[u]);
            if r.iter()
                .zip(&self.sums)
                .zip(self.need)
                .all(|((x, s), d)| s - x >= d - CAP_TOL)
            {
                self.sums.iter_mut().zip(r).for_each(|(s, x)| *s -= x);
                self.inside[self.picked[u]] = false;
                self.picked.remove(u);
            } else {
                u += 1;
            }
        }
    }
}

/// The rows of `pool`, each over every team's columns capped at its needs.
fn capped_rows(problem: &Problem, pool: &[usize], teams: &[(Vec<usize>, Vec<f64>)]) -> Vec<f64> {
    let width: usize = teams.iter().map(|t| t.1.len()).sum();
    let mut rows = Vec::with_capacity(pool.len() * width);
    for &i in pool {
        let row = problem.ext_row(i);
        for (columns, need) in teams {
            rows.extend(columns.iter().zip(need).map(|(&k, &d)| row[k].min(d)));
        }
    }
    rows
}

/// A candidate's reduced cost at its best team, and that team.
fn reduced_cost(row: &[f64], weight: f64, layout: &Layout, y: &[f64]) -> (f64, usize) {
    let mut best = (0.0, 0);
    for (k, &(a, b)) in layout.spans.iter().enumerate() {
        let v = dot(&row[a..b], &y[a..b]);
        if k == 0 || v > best.0 {
            best = (v, k);
        }
    }
    (weight - best.0, best.1)
}

/// `sum_c a_c b_c` in four interleaved partial sums (a single running sum
/// waits on every addition; the ascent's passes spend most of their time
/// here).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    for (x, m) in a4.zip(b4) {
        for l in 0..4 {
            s[l] += x[l] * m[l];
        }
    }
    for (l, (x, m)) in ra.iter().zip(rb).enumerate() {
        s[l] += x * m;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// `L(y)` and every candidate's reduced cost with its best team (module docs).
fn evaluate(rows: &[f64], weights: &[f64], layout: &Layout, y: &[f64]) -> (f64, Vec<(f64, usize)>) {
    let w = layout.width();
    let reduced: Vec<(f64, usize)> = weights
        .iter()
        .enumerate()
        .map(|(p, &c)| reduced_cost(&rows[p * w..(p + 1) * w], c, layout, y))
        .collect();
    let bound = y.iter().zip(&layout.need).map(|(a, b)| a * b).sum::<f64>()
        + reduced.iter().map(|r| r.0.min(0.0)).sum::<f64>();
    (bound, reduced)
}

/// Subgradient ascent on `L(y)` from `from`, step `lambda (upper - L) / |g|^2`
/// with `lambda` halved after every few iterations without a better bound; the
/// best `y` seen.
///
/// Only candidates of negative reduced cost shape `L(y)` and its subgradient,
/// and a reduced cost moves by at most `|y - y'|_1` times the candidate's
/// largest capped value. So a full pass over the candidates at `y'` keeps
/// those within [`SCREEN_STEPS`] recent steps' length of turning negative, and
/// the iterations that follow, while `y` stays that close to `y'`, pass over
/// those alone: the same bounds and steps as full passes (a candidate left
/// out has a reduced cost of at least [`SCREEN_MARGIN`] there), at a fraction
/// of the work (most of thousands of candidates are far from negative).
fn ascend(rows: &[f64], weights: &[f64], layout: &Layout, upper: f64, from: &[f64]) -> Vec<f64> {
    let w = layout.width();
    let n = weights.len();
    let largest: Vec<f64> = (0..n)
        .map(|p| {
            rows[p * w..(p + 1) * w]
                .iter()
                .fold(0.0f64, |a, &x| a.max(x))
        })
        .collect();
    let mut y = from.to_vec();
    let mut ascent = Ascent::new(&y);
    let mut g = vec![0.0; w];
    // The screen: `y` at the last full pass, the distance it is valid for,
    // and the candidates kept.
    let (mut at, mut reach, mut kept) = (y.clone(), -1.0, Vec::with_capacity(n));
    let (mut last_step, mut previous) = (0.0, y.clone());
    let mut reduced = vec![0.0; n];
    for _ in 0..ITERATIONS {
        let mut bound: f64 = y.iter().zip(&layout.need).map(|(a, b)| a * b).sum();
        g.copy_from_slice(&layout.need);
        let visit = |p: usize, g: &mut [f64], bound: &mut f64| {
            let row = &rows[p * w..(p + 1) * w];
            let (r, k) = reduced_cost(row, weights[p], layout, &y);
            if r < 0.0 {
                *bound += r;
                let (a, b) = layout.spans[k];
                g[a..b]
                    .iter_mut()
                    .zip(&row[a..b])
                    .for_each(|(gc, x)| *gc -= x);
            }
            r
        };
        let moved: f64 = y.iter().zip(&at).map(|(a, b)| (a - b).abs()).sum();
        // A new screen when `y` left the last one, or when the steps have
        // become much shorter than it allows for (a tighter one keeps fewer).
        if moved <= reach && reach <= RESCREEN * SCREEN_STEPS * last_step {
            for &p in &kept {
                visit(p, &mut g, &mut bound);
            }
        } else {
            for (p, r) in reduced.iter_mut().enumerate() {
                *r = visit(p, &mut g, &mut bound);
            }
            at.clone_from(&y);
            reach = SCREEN_STEPS * last_step;
            kept.clear();
            kept.extend((0..n).filter(|&p| reduced[p] < reach * largest[p] + SCREEN_MARGIN));
        }
        previous.copy_from_slice(&y);
        if !ascent.step(&mut y, &mut g, bound, upper) {
            break;
        }
        last_step = y.iter().zip(&previous).map(|(a, b)| (a - b).abs()).sum();
    }
    ascent.best()
}

/// A full pass of [`ascend`] keeps the candidates that this many steps of the
/// last one's length could turn negative.
const SCREEN_STEPS: f64 = 4.0;

/// [`ascend`] screens again when its steps have become this many times
/// shorter than the screen allows for.
const RESCREEN: f64 = 8.0;

/// The least reduced cost of a candidate [`ascend`] leaves out of a pass
/// (far above the rounding of a reduced cost, far below any weight).
const SCREEN_MARGIN: f64 = 1e-9;

/// The step rule of a subgradient ascent (here and in [`super::branch`]):
/// Polyak's step `lambda (upper - L) / |g|^2`, `lambda` halved after five
/// iterations without a better bound, the best multipliers kept.
pub(super) struct Ascent {
    lambda: f64,
    stale: usize,
    best: (f64, Vec<f64>),
}

impl Ascent {
    /// An ascent from `y`.
    pub(super) fn new(y: &[f64]) -> Self {
        Ascent {
            lambda: 2.0,
            stale: 0,
            best: (f64::NEG_INFINITY, y.to_vec()),
        }
    }

    /// Records the bound `bound` of `y` and moves `y` along the subgradient
    /// `g` (multipliers at zero with a negative component cannot move);
    /// false when the ascent is over (no gap to `upper`, or no direction).
    pub(super) fn step(&mut self, y: &mut [f64], g: &mut [f64], bound: f64, upper: f64) -> bool {
        if bound > self.best.0 {
            self.best = (bound, y.to_vec());
            self.stale = 0;
        } else {
            self.stale += 1;
            if self.stale >= 5 {
                self.lambda *= 0.5;
                self.stale = 0;
            }
        }
        for (gc, &yc) in g.iter_mut().zip(y.iter()) {
            if yc <= 0.0 && *gc < 0.0 {
                *gc = 0.0;
            }
        }
        let norm: f64 = g.iter().map(|x| x * x).sum();
        let gap = upper - bound;
        if norm <= 0.0 || gap <= 0.0 {
            return false;
        }
        let step = self.lambda * gap / norm;
        y.iter_mut()
            .zip(g.iter())
            .for_each(|(yc, gc)| *yc = (*yc + step * gc).max(0.0));
        true
    }

    /// The multipliers of the best bound seen.
    pub(super) fn best(self) -> Vec<f64> {
        self.best.1
    }
}

/// A cover from reduced costs (see [`fix`]): pool positions and weight, or
/// `None` when the pool cannot cover the needs.
fn cover(
    rows: &[f64],
    weights: &[f64],
    layout: &Layout,
    reduced: &[(f64, usize)],
) -> Option<(Vec<usize>, f64)> {
    let mut c = Picking {
        rows,
        weights,
        layout,
        sums: vec![0.0; layout.width()],
        taken: vec![false; weights.len()],
        picked: Vec::new(),
    };
    // Every candidate of negative reduced cost, at its best team.
    for (p, &(r, k)) in reduced.iter().enumerate() {
        if r < 0.0 {
            c.take(p, k);
        }
    }
    c.fill()?;
    let kept = c.drop_spare();
    let wt = kept.iter().map(|&p| weights[p]).sum();
    Some((kept, wt))
}

/// A cover being built by [`cover`].
struct Picking<'a> {
    rows: &'a [f64],
    weights: &'a [f64],
    layout: &'a Layout,
    /// Column sums of the picked members, in their teams.
    sums: Vec<f64>,
    taken: Vec<bool>,
    /// (position, team)
    picked: Vec<(usize, usize)>,
}

impl Picking<'_> {
    /// Candidate `p`'s capped row for team `k`.
    fn row(&self, p: usize, k: usize) -> &[f64] {
        let w = self.layout.width();
        let (a, b) = self.layout.spans[k];
        &self.rows[p * w + a..p * w + b]
    }

    fn take(&mut self, p: usize, k: usize) {
        let (a, b) = self.layout.spans[k];
        self.taken[p] = true;
        self.picked.push((p, k));
        let w = self.layout.width();
        self.sums[a..b]
            .iter_mut()
            .zip(&self.rows[p * w + a..p * w + b])
            .for_each(|(s, x)| *s += x);
    }

    fn short(&self) -> bool {
        let need = &self.layout.need;
        self.sums.iter().zip(need).any(|(s, d)| *s < d - CAP_TOL)
    }

    /// Candidate `p`'s cover of team `k`'s need still short, per unit of weight.
    fn score(&self, (p, k): (usize, usize)) -> f64 {
        let (a, b) = self.layout.spans[k];
        let gain: f64 = self
            .row(p, k)
            .iter()
            .zip(&self.sums[a..b])
            .zip(&self.layout.need[a..b])
            .map(|((x, s), d)| x.min((d - s).max(0.0)) / d)
            .sum();
        gain / self.weights[p].max(1e-12)
    }

    /// Then the lightest per unit of a team's need still short, each time
    /// (ties to the first candidate, then team), rescored lazily
    /// ([`super::lazy`]), until covered; `None` when the pool cannot.
    fn fill(&mut self) -> Option<()> {
        let teams = self.layout.spans.len();
        let keys = (0..self.weights.len())
            .filter(|&p| !self.taken[p])
            .flat_map(|p| (0..teams).map(move |k| (p, k)));
        let scored: Vec<_> = keys.map(|key| (key, self.score(key))).collect();
        let mut best = Lazy::new(scored);
        while self.short() {
            let (p, k) = best.pop(|key| (!self.taken[key.0]).then(|| self.score(key)))?;
            self.take(p, k);
        }
        Some(())
    }

    /// Redundant members out, heaviest first; the positions kept.
    fn drop_spare(mut self) -> Vec<usize> {
        let weights = self.weights;
        let mut picked = std::mem::take(&mut self.picked);
        picked.sort_by(|a, b| weights[b.0].total_cmp(&weights[a.0]).then(a.0.cmp(&b.0)));
        let mut kept = Vec::new();
        for (p, k) in picked {
            let (a, b) = self.layout.spans[k];
            let w = self.layout.width();
            let row = &self.rows[p * w + a..p * w + b];
            let spare = row
                .iter()
                .zip(&self.sums[a..b])
                .zip(&self.layout.need[a..b])
                .all(|((x, s), d)| s - x >= d - CAP_TOL);
            if spare {
                self.sums[a..b]
                    .iter_mut()
                    .zip(row)
                    .for_each(|(s, x)| *s -= x);
            } else {
                kept.push(p);
            }
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Brute force over every assignment of the candidates to no team or one of
    /// `teams` teams (rows[i][k]: candidate i's capped row for team k): the
    /// lightest solution's weight, and every candidate in a solution of weight
    /// at most `upper`.
    fn brute(
        rows: &[Vec<Vec<f64>>],
        weights: &[f64],
        need: &[Vec<f64>],
        upper: f64,
    ) -> (f64, Vec<bool>) {
        let (n, t) = (rows.len(), need.len());
        let mut best = f64::INFINITY;
        let mut usable = vec![false; n];
        let total = (t + 1).pow(n as u32);
        for code in 0..total {
            let mut c = code;
            let mut team = vec![0usize; n]; // 0: out, k + 1: team k
            for x in team.iter_mut() {
                *x = c % (t + 1);
                c /= t + 1;
            }
            let covers = (0..t).all(|k| {
                (0..need[k].len()).all(|col| {
                    (0..n)
                        .filter(|&i| team[i] == k + 1)
                        .map(|i| rows[i][k][col])
                        .sum::<f64>()
                        >= need[k][col] - 1e-9
                })
            });
            if !covers {
                continue;
            }
            let wt: f64 = (0..n).filter(|&i| team[i] > 0).map(|i| weights[i]).sum();
            best = best.min(wt);
            if wt <= upper + 1e-9 {
                (0..n)
                    .filter(|&i| team[i] > 0)
                    .for_each(|i| usable[i] = true);
            }
        }
        (best, usable)
    }

    /// Random cases with `teams` teams: the bound never exceeds the optimum and
    /// no candidate of a solution within the upper bound is dropped.
    fn check(teams: usize, cases: usize, seed: u64) -> (usize, usize) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut dropped = 0;
        let mut improved = 0;
        for _ in 0..cases {
            let n = rng.gen_range(3..if teams == 1 { 12 } else { 8 });
            let w = rng.gen_range(1..4);
            let need: Vec<Vec<f64>> = (0..teams)
                .map(|_| (0..w).map(|_| f64::from(rng.gen_range(1..6))).collect())
                .collect();
            let raw: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..w).map(|_| f64::from(rng.gen_range(0..4))).collect())
                .collect();
            let rows: Vec<Vec<Vec<f64>>> = raw
                .iter()
                .map(|r| {
                    need.iter()
                        .map(|nk| r.iter().zip(nk).map(|(a, d)| a.min(*d)).collect())
                        .collect()
                })
                .collect();
            let weights: Vec<f64> = (0..n).map(|_| rng.gen_range(1.0..5.0)).collect();
            let (opt, _) = brute(&rows, &weights, &need, f64::INFINITY);
            if !opt.is_finite() {
                continue;
            }
            let upper = opt * rng.gen_range(1.0..1.3);
            let (_, usable) = brute(&rows, &weights, &need, upper);
            let spec: Vec<(Vec<usize>, Vec<f64>)> = need
                .iter()
                .map(|nk| ((0..w).collect(), nk.clone()))
                .collect();
            let layout = Layout::new(&spec);
            let flat: Vec<f64> = rows
                .iter()
                .flat_map(|r| r.iter().flatten().copied())
                .collect();
            let y = ascend(&flat, &weights, &layout, upper, &vec![0.0; layout.width()]);
            let (bound, reduced) = evaluate(&flat, &weights, &layout, &y);
            assert!(bound <= opt + 1e-9, "bound {bound} above the optimum {opt}");
            let tol = 1e-9 * (1.0 + upper);
            for i in 0..n {
                let kept = bound + reduced[i].0.max(0.0) <= upper + tol;
                assert!(
                    kept || !usable[i],
                    "candidate {i} of a solution within {upper} dropped"
                );
                dropped += usize::from(!kept);
            }
            if let Some((picked, wt)) = cover(&flat, &weights, &layout, &reduced) {
                assert!(wt >= opt - 1e-9, "a cover lighter than the optimum");
                assert!(!picked.is_empty());
                if teams == 1 {
                    // The local search keeps a cover and never adds weight.
                    let among: Vec<usize> = (0..n).collect();
                    let (better, lighter) = improve(&flat, &weights, &layout.need, picked, &among);
                    assert!(lighter <= wt + 1e-9 && lighter >= opt - 1e-9);
                    let covered = (0..w).all(|c| {
                        better.iter().map(|&p| flat[p * w + c]).sum::<f64>()
                            >= layout.need[c] - 1e-9
                    });
                    assert!(covered, "the local search broke the cover");
                    improved += usize::from(lighter < wt - 1e-9);
                }
            }
        }
        (dropped, improved)
    }

    /// [`ascend`] with a full pass over every candidate each iteration.
    fn ascend_unscreened(
        rows: &[f64],
        weights: &[f64],
        layout: &Layout,
        upper: f64,
        from: &[f64],
    ) -> Vec<f64> {
        let w = layout.width();
        let mut y = from.to_vec();
        let mut ascent = Ascent::new(&y);
        let mut g = vec![0.0; w];
        for _ in 0..ITERATIONS {
            let mut bound: f64 = y.iter().zip(&layout.need).map(|(a, b)| a * b).sum();
            g.copy_from_slice(&layout.need);
            for (p, &c) in weights.iter().enumerate() {
                let row = &rows[p * w..(p + 1) * w];
                let (r, k) = reduced_cost(row, c, layout, &y);
                if r < 0.0 {
                    bound += r;
                    let (a, b) = layout.spans[k];
                    g[a..b]
                        .iter_mut()
                        .zip(&row[a..b])
                        .for_each(|(gc, x)| *gc -= x);
                }
            }
            if !ascent.step(&mut y, &mut g, bound, upper) {
                break;
            }
        }
        ascent.best()
    }

    /// The screened ascent takes the very steps of full passes: the same
    /// multipliers, bit for bit, on random cases of one and two teams with
    /// hundreds of candidates (where most are screened out).
    #[test]
    fn screened_ascent_is_the_full_one() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for case in 0..60 {
            let teams = 1 + case % 2;
            let (n, w) = (rng.gen_range(50..600), rng.gen_range(2..7));
            let spec: Vec<(Vec<usize>, Vec<f64>)> = (0..teams)
                .map(|_| {
                    let need = (0..w).map(|_| f64::from(rng.gen_range(2..20))).collect();
                    ((0..w).collect(), need)
                })
                .collect();
            let layout = Layout::new(&spec);
            let rows: Vec<f64> = (0..n)
                .flat_map(|_| {
                    let raw: Vec<f64> = (0..w).map(|_| f64::from(rng.gen_range(0..4))).collect();
                    spec.iter()
                        .flat_map(|(_, need)| {
                            raw.iter()
                                .zip(need)
                                .map(|(a, d)| a.min(*d))
                                .collect::<Vec<_>>()
                        })
                        .collect::<Vec<_>>()
                })
                .collect();
            let weights: Vec<f64> = (0..n).map(|_| rng.gen_range(0.5..3.0)).collect();
            let zero = vec![0.0; layout.width()];
            let upper = rng.gen_range(5.0..40.0);
            let screened = ascend(&rows, &weights, &layout, upper, &zero);
            let full = ascend_unscreened(&rows, &weights, &layout, upper, &zero);
            assert_eq!(screened, full, "case {case}");
        }
    }

    #[test]
    fn keeps_every_candidate_of_a_cover_within_the_upper_bound() {
        // Not vacuous: the fixing drops candidates on these cases.
        let (dropped, improved) = check(1, 200, 7);
        assert!(dropped > 50, "only {dropped} candidates dropped");
        assert!(improved > 0, "the local search never found a lighter cover");
    }

    #[test]
    fn keeps_every_candidate_of_a_team_solution_within_the_upper_bound() {
        let (dropped, _) = check(2, 150, 11);
        assert!(dropped > 20, "only {dropped} candidates dropped");
    }
}
