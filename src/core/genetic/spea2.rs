//! **SPEA-II** ([`Spea2`]): strength `S(i)` = how many individuals `i`
//! constraint-dominates, raw fitness `R(i)` = the sum of the strengths of those
//! that dominate `i`, density `D(i) = 1 / (sigma_k + 2)` with `sigma_k` the
//! distance to the k-th nearest neighbour, `k = floor(sqrt(pop + archive))`,
//! fitness `F = R + D`. The archive has the population's size: all
//! non-dominated individuals (`R = 0`), filled up with the best dominated ones
//! by `F`, or truncated by iteratively removing the one whose sorted list of
//! distances to the others is lexicographically smallest. Mating key: `(F, 0)`.
//! The archive is the parent population, so SPEA-II's `P + A` is exactly the
//! loop's parents plus offspring. Distances are Euclidean in objective space
//! with each objective scaled by its range over the ranked set (an objective of
//! range 0 is ignored), since time (seconds), cost and robot count have
//! unrelated units.
use super::strategy::{for_each_bit, Chosen, DomMatrix, Strategy};
use crate::core::problem::Evaluation;

/// SPEA-II's ranking: strength, raw fitness, k-th nearest neighbour density and
/// truncation of the fixed-size archive.
#[derive(Debug, Clone, Default)]
pub struct Spea2 {
    dom: DomMatrix,
    strength: Vec<usize>,
    raw: Vec<usize>,
    fitness: Vec<f64>,
    /// Objective vectors scaled by the ranges.
    scaled: Vec<[f64; 3]>,
    /// Squared scaled distances, `m x m`.
    dist: Vec<f64>,
    row: Vec<f64>,
    nd: Vec<usize>,
    rest: Vec<usize>,
    trunc: Truncation,
}

/// SPEA-II's fitness components of a set.
#[derive(Debug, Clone, PartialEq)]
pub struct Spea2Fitness {
    /// `S(i)`: how many individuals `i` constraint-dominates.
    pub strength: Vec<usize>,
    /// `R(i)`: sum of the strengths of the individuals dominating `i` (0: not
    /// dominated).
    pub raw: Vec<usize>,
    /// `F(i) = R(i) + 1 / (sigma_k + 2)`.
    pub fitness: Vec<f64>,
}

/// SPEA-II's strength, raw fitness and fitness of `evals` under constraint
/// domination, with `k = floor(sqrt(len))`.
pub fn spea2_fitness(evals: &[Evaluation]) -> Spea2Fitness {
    let mut s = Spea2::default();
    s.assign(evals);
    Spea2Fitness {
        strength: s.strength,
        raw: s.raw,
        fitness: s.fitness,
    }
}

impl Spea2 {
    /// Strength, raw fitness and distances of `evals`; fitness is left to
    /// [`Spea2::fitness_of`] (marked unknown).
    fn assign_raw(&mut self, evals: &[Evaluation]) {
        let m = evals.len();
        self.dom.build(evals);
        self.strength.clear();
        self.strength.extend((0..m).map(|i| {
            self.dom
                .row(i)
                .iter()
                .map(|w| w.count_ones() as usize)
                .sum::<usize>()
        }));
        self.raw.clear();
        self.raw.resize(m, 0);
        for i in 0..m {
            let s = self.strength[i];
            let raw = &mut self.raw;
            for_each_bit(self.dom.row(i), |j| raw[j] += s);
        }
        // Squared distances between the range-scaled objective vectors.
        let mut scale = [0.0f64; 3];
        for (k, sc) in scale.iter_mut().enumerate() {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for e in evals {
                lo = lo.min(e.point[k]);
                hi = hi.max(e.point[k]);
            }
            let r = hi - lo;
            *sc = if r > 0.0 && r.is_finite() {
                1.0 / r
            } else {
                0.0
            };
        }
        self.scaled.clear();
        for e in evals {
            let mut q = [0.0; 3];
            for k in 0..3 {
                let x = e.point[k] * scale[k];
                q[k] = if x.is_finite() { x } else { 0.0 };
            }
            self.scaled.push(q);
        }
        self.dist.clear();
        self.dist.resize(m * m, 0.0);
        for i in 0..m {
            let p = self.scaled[i];
            for j in i + 1..m {
                let q = &self.scaled[j];
                let (a, b, c) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                let d = a * a + b * b + c * c;
                self.dist[i * m + j] = d;
                self.dist[j * m + i] = d;
            }
        }
        self.fitness.clear();
        self.fitness.resize(m, f64::NAN);
    }

    /// `F(i) = R(i) + 1 / (sigma_k + 2)`, `k = floor(sqrt(m))`, computed on first
    /// use (survival needs it only for the survivors and for the dominated
    /// individuals that tie on `R` at the archive's boundary).
    fn fitness_of(&mut self, i: usize) -> f64 {
        if self.fitness[i].is_nan() {
            let m = self.raw.len();
            let density = if m < 2 {
                0.0
            } else {
                let k = ((m as f64).sqrt().floor() as usize).clamp(1, m - 1);
                let kth = kth_smallest(&self.dist[i * m..(i + 1) * m], i, k, &mut self.row);
                1.0 / (kth.sqrt() + 2.0)
            };
            self.fitness[i] = self.raw[i] as f64 + density;
        }
        self.fitness[i]
    }

    /// Strength, raw fitness, distances and every fitness of `evals`.
    fn assign(&mut self, evals: &[Evaluation]) {
        self.assign_raw(evals);
        for i in 0..evals.len() {
            self.fitness_of(i);
        }
    }
}

impl Strategy for Spea2 {
    fn name(&self) -> &'static str {
        "spea2"
    }

    fn rank(&mut self, evals: &[Evaluation], keep: usize, (survivors, keys): Chosen<'_>) {
        self.assign_raw(evals);
        let m = evals.len();
        self.nd.clear();
        self.rest.clear();
        for i in 0..m {
            if self.raw[i] == 0 {
                self.nd.push(i);
            } else {
                self.rest.push(i);
            }
        }
        if self.nd.len() <= keep {
            // Fill with the best dominated by F: by R, and inside the R group at
            // the boundary by F (D < 1, so this is the order of F).
            survivors.extend_from_slice(&self.nd);
            let need = keep - survivors.len();
            let raw = &self.raw;
            self.rest
                .sort_unstable_by(|&x, &y| raw[x].cmp(&raw[y]).then(x.cmp(&y)));
            if need > 0 {
                let edge = raw[self.rest[need - 1]];
                let lo = self.rest.partition_point(|&i| raw[i] < edge);
                let hi = self.rest.partition_point(|&i| raw[i] <= edge);
                for t in lo..hi {
                    let i = self.rest[t];
                    self.fitness_of(i);
                }
                let fit = &self.fitness;
                self.rest[lo..hi]
                    .sort_unstable_by(|&x, &y| fit[x].total_cmp(&fit[y]).then(x.cmp(&y)));
                survivors.extend_from_slice(&self.rest[..need]);
            }
        } else {
            self.trunc.run(&self.dist, m, &self.nd, keep, survivors);
        }
        for &i in survivors.iter() {
            let f = self.fitness_of(i);
            keys.push([f, 0.0]);
        }
    }
}

/// SPEA-II's archive truncation: repeatedly removes the individual whose sorted
/// distances to the remaining ones are lexicographically smallest (ties: the
/// lowest position). Keeps each one's nearest remaining neighbour and settles
/// ties by the second nearest, sorting full distance lists only when that too
/// ties, so a removal usually costs O(m).
#[derive(Debug, Clone, Default)]
pub(super) struct Truncation {
    alive: Vec<bool>,
    nn_d: Vec<f64>,
    nn_i: Vec<usize>,
    tied: Vec<usize>,
    second: Vec<f64>,
    lists: Vec<f64>,
}

impl Truncation {
    /// Keeps `keep` of `cand` (indices into the `m x m` matrix `dist`), pushed
    /// to `out` in the order of `cand`.
    pub(super) fn run(
        &mut self,
        dist: &[f64],
        m: usize,
        cand: &[usize],
        keep: usize,
        out: &mut Vec<usize>,
    ) {
        let c = cand.len();
        let d = |a: usize, b: usize| dist[cand[a] * m + cand[b]];
        self.alive.clear();
        self.alive.resize(c, true);
        self.nn_d.clear();
        self.nn_d.resize(c, f64::INFINITY);
        self.nn_i.clear();
        self.nn_i.resize(c, usize::MAX);
        for a in 0..c {
            self.nearest(a, &d);
        }
        let mut left = c;
        while left > keep && left > 1 {
            let mut mn = f64::INFINITY;
            for a in 0..c {
                if self.alive[a] && self.nn_d[a] < mn {
                    mn = self.nn_d[a];
                }
            }
            self.tied.clear();
            for a in 0..c {
                if self.alive[a] && self.nn_d[a] == mn {
                    self.tied.push(a);
                }
            }
            let victim = if self.tied.len() == 1 {
                self.tied[0]
            } else {
                self.tie_break(&d)
            };
            self.alive[victim] = false;
            left -= 1;
            for a in 0..c {
                if self.alive[a] && self.nn_i[a] == victim {
                    self.nearest(a, &d);
                }
            }
        }
        for (&i, &alive) in cand.iter().zip(&self.alive) {
            if alive {
                out.push(i);
            }
        }
    }

    fn nearest(&mut self, a: usize, d: &impl Fn(usize, usize) -> f64) {
        let (mut best, mut bi) = (f64::INFINITY, usize::MAX);
        for b in 0..self.alive.len() {
            if b != a && self.alive[b] {
                let x = d(a, b);
                if x < best || bi == usize::MAX {
                    best = x;
                    bi = b;
                }
            }
        }
        self.nn_d[a] = best;
        self.nn_i[a] = bi;
    }

    /// Among `self.tied` (equal nearest distance), the lexicographically smallest
    /// sorted distance list.
    fn tie_break(&mut self, d: &impl Fn(usize, usize) -> f64) -> usize {
        self.keep_second_nearest_ties(d);
        if self.tied.len() == 1 {
            return self.tied[0];
        }
        self.smallest_list(d)
    }

    /// Keeps those of `self.tied` whose second-nearest distance is the smallest.
    fn keep_second_nearest_ties(&mut self, d: &impl Fn(usize, usize) -> f64) {
        let c = self.alive.len();
        self.second.clear();
        for &a in &self.tied {
            let (mut d1, mut d2) = (f64::INFINITY, f64::INFINITY);
            for b in 0..c {
                if b != a && self.alive[b] {
                    let x = d(a, b);
                    if x < d1 {
                        d2 = d1;
                        d1 = x;
                    } else if x < d2 {
                        d2 = x;
                    }
                }
            }
            self.second.push(d2);
        }
        let mn = self.second.iter().copied().fold(f64::INFINITY, f64::min);
        let mut w = 0;
        for t in 0..self.tied.len() {
            if self.second[t] == mn {
                self.tied[w] = self.tied[t];
                w += 1;
            }
        }
        self.tied.truncate(w);
    }

    /// Among `self.tied`, the one with the lexicographically smallest sorted
    /// list of distances to the others alive (ties: the first).
    fn smallest_list(&mut self, d: &impl Fn(usize, usize) -> f64) -> usize {
        let c = self.alive.len();
        let alive_n = self.alive.iter().filter(|&&x| x).count();
        let len = alive_n - 1;
        self.lists.clear();
        for &a in &self.tied {
            let start = self.lists.len();
            for b in 0..c {
                if b != a && self.alive[b] {
                    self.lists.push(d(a, b));
                }
            }
            self.lists[start..].sort_unstable_by(f64::total_cmp);
        }
        let mut best = 0;
        for t in 1..self.tied.len() {
            let (x, y) = (
                &self.lists[t * len..(t + 1) * len],
                &self.lists[best * len..(best + 1) * len],
            );
            if x.iter()
                .zip(y)
                .map(|(p, q)| p.total_cmp(q))
                .find(|o| o.is_ne())
                .is_some_and(|o| o.is_lt())
            {
                best = t;
            }
        }
        self.tied[best]
    }
}

/// The `k`-th smallest (1-based) of `row` without position `skip` (a selection in
/// the reused buffer `buf`). Requires `1 <= k < row.len()`.
pub(super) fn kth_smallest(row: &[f64], skip: usize, k: usize, buf: &mut Vec<f64>) -> f64 {
    buf.clear();
    buf.extend(
        row.iter()
            .enumerate()
            .filter(|&(j, _)| j != skip)
            .map(|(_, &x)| x),
    );
    if k == 0 || k > buf.len() {
        return f64::INFINITY;
    }
    *buf.select_nth_unstable_by(k - 1, f64::total_cmp).1
}
