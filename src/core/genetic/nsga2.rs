//! **NSGA-II** ([`Nsga2`]): constrained non-dominated sorting (the feasible
//! Pareto fronts first, then the infeasible ones grouped by decreasing
//! `P_feas`), crowding distance inside each front, survival front by front and
//! by decreasing crowding distance in the front that does not fit. Mating key:
//! `(rank, -crowding)` (Deb's crowded comparison).
use super::strategy::{for_each_bit, Chosen, DomMatrix, Strategy};
use crate::core::problem::Evaluation;

/// NSGA-II's ranking: constrained non-dominated sorting and crowding distance.
#[derive(Debug, Clone, Default)]
pub struct Nsga2 {
    dom: DomMatrix,
    count: Vec<usize>,
    order: Vec<usize>,
    bounds: Vec<usize>,
    crowd: Vec<f64>,
    tmp: Vec<usize>,
}

/// Peels constrained non-dominated fronts off `dom` until at least `limit`
/// individuals are ranked (or all are): front `f` is
/// `order[bounds[f]..bounds[f + 1]]`, each front in increasing index order.
fn peel_fronts(
    dom: &DomMatrix,
    count: &mut Vec<usize>,
    order: &mut Vec<usize>,
    bounds: &mut Vec<usize>,
    limit: usize,
) {
    let m = dom.m;
    count.clear();
    count.resize(m, 0);
    for i in 0..m {
        for_each_bit(dom.row(i), |j| count[j] += 1);
    }
    order.clear();
    bounds.clear();
    bounds.push(0);
    order.extend((0..m).filter(|&j| count[j] == 0));
    let mut start = 0;
    loop {
        let end = order.len();
        if end == start {
            break;
        }
        bounds.push(end);
        if end >= limit || end == m {
            break;
        }
        for idx in start..end {
            let i = order[idx];
            for_each_bit(dom.row(i), |j| {
                count[j] -= 1;
                if count[j] == 0 {
                    order.push(j);
                }
            });
        }
        order[end..].sort_unstable();
        start = end;
    }
}

/// Crowding distance of the members of `front` (indices into `evals`), written to
/// `out` parallel to `front`. Per objective, the two boundary individuals get
/// infinity and the others the gap between their neighbours over the objective's
/// range; an objective whose range over the front is 0 contributes nothing.
/// Fronts of at most two individuals are all infinite.
fn crowding_into(evals: &[Evaluation], front: &[usize], out: &mut Vec<f64>, tmp: &mut Vec<usize>) {
    let l = front.len();
    out.clear();
    if l <= 2 {
        out.resize(l, f64::INFINITY);
        return;
    }
    out.resize(l, 0.0);
    for k in 0..3 {
        let v = |t: usize| evals[front[t]].point[k];
        tmp.clear();
        tmp.extend(0..l);
        tmp.sort_unstable_by(|&x, &y| v(x).total_cmp(&v(y)).then(x.cmp(&y)));
        let range = v(tmp[l - 1]) - v(tmp[0]);
        if range.is_nan() || range <= 0.0 || range.is_infinite() {
            continue;
        }
        out[tmp[0]] = f64::INFINITY;
        out[tmp[l - 1]] = f64::INFINITY;
        for t in 1..l - 1 {
            out[tmp[t]] += (v(tmp[t + 1]) - v(tmp[t - 1])) / range;
        }
    }
}

/// The constrained non-dominated fronts of `evals` (indices, each front in
/// increasing order): the feasible Pareto fronts first, then the infeasible
/// individuals grouped by decreasing `P_feas`, as
/// [`compare`](crate::core::problem::compare) orders them.
pub fn constrained_fronts(evals: &[Evaluation]) -> Vec<Vec<usize>> {
    let mut dom = DomMatrix::default();
    dom.build(evals);
    let (mut count, mut order, mut bounds) = (Vec::new(), Vec::new(), Vec::new());
    peel_fronts(&dom, &mut count, &mut order, &mut bounds, evals.len());
    bounds
        .windows(2)
        .map(|w| order[w[0]..w[1]].to_vec())
        .collect()
}

/// NSGA-II's crowding distance of the members of `front` (indices into `evals`),
/// parallel to `front`; boundary individuals of every objective with a positive
/// range are infinite.
pub fn crowding_distance(evals: &[Evaluation], front: &[usize]) -> Vec<f64> {
    let (mut out, mut tmp) = (Vec::new(), Vec::new());
    crowding_into(evals, front, &mut out, &mut tmp);
    out
}

impl Strategy for Nsga2 {
    fn name(&self) -> &'static str {
        "nsga2"
    }

    fn rank(&mut self, evals: &[Evaluation], keep: usize, (survivors, keys): Chosen<'_>) {
        self.dom.build(evals);
        peel_fronts(
            &self.dom,
            &mut self.count,
            &mut self.order,
            &mut self.bounds,
            keep,
        );
        for f in 0..self.bounds.len().saturating_sub(1) {
            let front = &self.order[self.bounds[f]..self.bounds[f + 1]];
            crowding_into(evals, front, &mut self.crowd, &mut self.tmp);
            let rank = f as f64;
            if survivors.len() + front.len() <= keep {
                for (t, &i) in front.iter().enumerate() {
                    survivors.push(i);
                    keys.push([rank, -self.crowd[t]]);
                }
            } else {
                let need = keep - survivors.len();
                let crowd = &self.crowd;
                self.tmp.clear();
                self.tmp.extend(0..front.len());
                self.tmp
                    .sort_unstable_by(|&x, &y| crowd[y].total_cmp(&crowd[x]).then(x.cmp(&y)));
                for &t in &self.tmp[..need] {
                    survivors.push(front[t]);
                    keys.push([rank, -crowd[t]]);
                }
            }
            if survivors.len() >= keep {
                break;
            }
        }
    }
}
