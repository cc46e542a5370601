//! NSGA-II and SPEA-II, the paper's baselines, as one genetic loop that differs
//! only in the mating key and in environmental survival (the design of `moors`
//! and `pymoo`): [`Genetic<S>`] owns the loop and the operators, a [`Strategy`]
//! ([`Nsga2`] or [`Spea2`]) ranks the individuals and chooses the survivors.
//!
//! # One generation (population `N`)
//!
//! 1. **Mating pool**: `max(1, N / 2)` parents, each the winner of a tournament of
//!    `tournament` (2) distinct survivors drawn uniformly; the lower
//!    [`MatingKey`] wins (ties: the first drawn).
//! 2. **Variation**: `N` offspring from `ceil(N / 2)` pairs, each pair two
//!    distinct pool positions drawn uniformly (the same individual may fill both
//!    when the pool holds it twice). With probability `crossover_prob` (0.9) the
//!    pair undergoes uniform crossover and gives two complementary children,
//!    otherwise the children are copies of the parents. Each child is then mutated
//!    with probability `mutation_prob` (0.1). A child identical to one of its
//!    parents is always mutated, so no evaluation is spent on a copy of an
//!    individual that was already evaluated. With odd `N` the last pair gives one
//!    child.
//! 3. **Evaluation**: the `N` offspring are evaluated and every one is offered to
//!    the repository (`ctx.offer_batch`), which is the spec's "archive of everything
//!    evaluated". `evaluations = N * (iterations + 1)` exactly.
//! 4. **Survival**: parents and offspring (`2N`) are ranked by the strategy and
//!    `N` survive; they are the next generation's parents.
//!
//! Both strategies use the spec's constraint domination ([`compare`]: feasible
//! beats infeasible, two infeasible by higher `P_feas`, two feasible by Pareto
//! dominance) wherever the textbook algorithms use plain dominance. This is Deb's
//! constrained domination with `1 - P_feas` as the constraint violation.
//!
//! - **NSGA-II** ([`Nsga2`]): constrained non-dominated sorting (the feasible
//!   Pareto fronts first, then the infeasible ones grouped by decreasing
//!   `P_feas`), crowding distance inside each front, survival front by front and
//!   by decreasing crowding distance in the front that does not fit. Mating key:
//!   `(rank, -crowding)` (Deb's crowded comparison).
//! - **SPEA-II** ([`Spea2`]): strength `S(i)` = how many individuals `i`
//!   constraint-dominates, raw fitness `R(i)` = the sum of the strengths of those
//!   that dominate `i`, density `D(i) = 1 / (sigma_k + 2)` with `sigma_k` the
//!   distance to the k-th nearest neighbour, `k = floor(sqrt(pop + archive))`,
//!   fitness `F = R + D`. The archive has the population's size: all
//!   non-dominated individuals (`R = 0`), filled up with the best dominated ones
//!   by `F`, or truncated by iteratively removing the one whose sorted list of
//!   distances to the others is lexicographically smallest. Mating key: `(F, 0)`.
//!   The archive is the parent population, so SPEA-II's `P + A` is exactly the
//!   loop's parents plus offspring. Distances are Euclidean in objective space
//!   with each objective scaled by its range over the ranked set (an objective of
//!   range 0 is ignored), since time (seconds), cost and robot count have
//!   unrelated units.
//!
//! # Table I on a binary decision
//!
//! Table I gives the parameters of a real-coded GA (they are the defaults of the
//! widely used MATLAB NSGA-II of A. Seshadri, which the paper's Matlab
//! implementation most likely used: pool `round(pop / 2)`, tournament 2, 90%
//! crossover, 10% mutation, SBX and polynomial mutation with distribution indices
//! 20). The coalition is a bit vector, so:
//!
//! - *Tournament size 2* and *pool of population / 2*: used as given.
//! - *Crossover probability 90%*: the probability that a pair is recombined.
//!   SBX becomes **uniform crossover**, the binary operator that, like SBX, acts
//!   on every variable independently and keeps what both parents share (here:
//!   robots both parents contain stay, robots only one contains go to one child
//!   or the other with probability 1/2). It also lets the coalition size drift
//!   between the parents' sizes, which two-point crossover does badly on a
//!   vector whose index order means nothing.
//! - *Mutation probability 10%*: the probability that a child is mutated. It
//!   cannot be a per-bit rate: at n = 10,000 candidates a 10% rate flips about
//!   1,000 bits, turning a 30-member coalition into a 1,000-member one, so every
//!   mutated child would be destroyed. A mutation is **bit-flip mutation** with
//!   the standard per-bit rate `1/n` (Deb's recommendation for polynomial
//!   mutation's per-variable probability, pymoo's default for bit flips), drawn
//!   by geometric skipping in O(flips), and at least one bit (a uniform one when
//!   the draw gave none): about two flips, i.e. adding or removing one or two
//!   robots.
//! - *Distribution indices 20* (SBX and polynomial mutation): they shape the
//!   spread of a real-valued child around its parents and have no binary
//!   analogue; they are not used.
//!
//! # Representation and cost
//!
//! Every individual is a dense bitset (`ceil(n / 64)` words) for crossover and a
//! sorted member list (`Vec<u32>`) for evaluation. Crossover works on words (one
//! random word only where the parents differ, so sparse coalitions cost almost
//! nothing), mutation in O(flips), and the member list is rebuilt from the words
//! by trailing-zero scans. The `2N` slots (parents and offspring), their buffers
//! and the strategies' scratch are allocated once; a generation allocates
//! nothing once the member lists have reached their working size. Survival is
//! `O(N^2)` constraint comparisons on `2N` individuals.
//!
//! The initial population is drawn by [`draw_initial`] with the [`Init`] given to
//! the constructor (the same options as QMOPSO, so comparisons are fair). A run
//! is deterministic for a seed.
use super::optimizer::{draw_initial, Ctx, Init, Optimizer, Rng};
use super::pareto::{Point, EQ_TOL};
use super::problem::{compare, Cmp, Evaluation};
use rand::{Rng as _, RngCore};

/// Operator parameters of the genetic loop (Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneticParams {
    /// Probability that a pair of parents is recombined (uniform crossover).
    pub crossover_prob: f64,
    /// Probability that a child is mutated (bit flips at rate `1/n`, at least one).
    pub mutation_prob: f64,
    /// Competitors per tournament.
    pub tournament: usize,
}

impl Default for GeneticParams {
    /// Table I: crossover 90%, mutation 10%, binary tournament.
    fn default() -> Self {
        GeneticParams {
            crossover_prob: 0.9,
            mutation_prob: 0.1,
            tournament: 2,
        }
    }
}

/// Key of an individual in mating tournaments, compared lexicographically; the
/// lower key wins.
pub type MatingKey = [f64; 2];

/// What distinguishes NSGA-II from SPEA-II: ranking and environmental survival.
pub trait Strategy: Send {
    /// Short name (`nsga2`, `spea2`).
    fn name(&self) -> &'static str;

    /// Ranks `evals` (parents then offspring) and chooses `keep` survivors:
    /// `survivors` receives their indices into `evals` and `keys` (parallel) their
    /// mating keys. `keep` is at most `evals.len()`.
    fn survive(
        &mut self,
        evals: &[Evaluation],
        keep: usize,
        survivors: &mut Vec<usize>,
        keys: &mut Vec<MatingKey>,
    );
}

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

/// The genetic loop; `S` decides mating keys and survival.
#[derive(Debug, Clone)]
pub struct Genetic<S: Strategy> {
    strategy: S,
    population: usize,
    init: Init,
    params: GeneticParams,
    n: usize,
    words: usize,
    /// `ln(1 - 1/n)`, for geometric skipping in mutation.
    ln_q: f64,
    /// `2N` slots of `words` words each.
    bits: Vec<u64>,
    members: Vec<Vec<u32>>,
    evals: Vec<Evaluation>,
    /// Slots of the current parents (survivors).
    parents: Vec<usize>,
    /// Mating keys, parallel to `parents`.
    keys: Vec<MatingKey>,
    /// Slots not holding a parent (offspring are written there).
    free: Vec<usize>,
    pool: Vec<usize>,
    competitors: Vec<usize>,
    combined: Vec<usize>,
    combined_evals: Vec<Evaluation>,
    survivors: Vec<usize>,
    is_parent: Vec<bool>,
    velocity: Vec<f64>,
    batch: Vec<Evaluation>,
}

impl Genetic<Nsga2> {
    /// NSGA-II with `population` individuals, Table I operators and `init`.
    pub fn nsga2(population: usize, init: Init) -> Self {
        Genetic::new(Nsga2::default(), population, init)
    }
}

impl Genetic<Spea2> {
    /// SPEA-II with population and archive of `population` individuals, Table I
    /// operators and `init`.
    pub fn spea2(population: usize, init: Init) -> Self {
        Genetic::new(Spea2::default(), population, init)
    }
}

impl<S: Strategy> Genetic<S> {
    /// Evaluates the coalitions of `slots` (their `members` are up to date), offers
    /// them to REP in order and stores their evaluations; one timed batch each.
    fn evaluate_and_offer(
        &mut self,
        ctx: &mut Ctx<'_>,
        slots: impl Iterator<Item = usize> + Clone,
    ) {
        let members = &self.members;
        let mut batch = std::mem::take(&mut self.batch);
        ctx.evaluate_batch(slots.clone().map(|o| members[o].as_slice()), &mut batch);
        ctx.offer_batch(
            slots
                .clone()
                .map(|o| members[o].as_slice())
                .zip(&batch)
                .map(|(m, e)| (m, e, &[][..])),
        );
        for (o, e) in slots.zip(&batch) {
            self.evals[o] = *e;
        }
        self.batch = batch;
    }

    /// The loop with a given strategy, Table I operators and `init`.
    pub fn new(strategy: S, population: usize, init: Init) -> Self {
        Genetic {
            strategy,
            population,
            init,
            params: GeneticParams::default(),
            n: 0,
            words: 0,
            ln_q: 0.0,
            bits: Vec::new(),
            members: Vec::new(),
            evals: Vec::new(),
            parents: Vec::new(),
            keys: Vec::new(),
            free: Vec::new(),
            pool: Vec::new(),
            competitors: Vec::new(),
            combined: Vec::new(),
            combined_evals: Vec::new(),
            survivors: Vec::new(),
            is_parent: Vec::new(),
            velocity: Vec::new(),
            batch: Vec::new(),
        }
    }

    /// Replaces the operator parameters.
    pub fn with_params(mut self, params: GeneticParams) -> Self {
        self.params = params;
        self
    }

    /// The operator parameters.
    pub fn params(&self) -> &GeneticParams {
        &self.params
    }

    /// The population size.
    pub fn population(&self) -> usize {
        self.population
    }

    /// The current parents (survivors of the last generation) as sorted member
    /// lists with their evaluations.
    pub fn parents(&self) -> impl Iterator<Item = (&[u32], &Evaluation)> + '_ {
        self.parents
            .iter()
            .map(move |&s| (self.members[s].as_slice(), &self.evals[s]))
    }

    fn slot_bits(&self, slot: usize) -> &[u64] {
        &self.bits[slot * self.words..(slot + 1) * self.words]
    }

    /// Ranks the slots in `self.combined` and keeps `population` of them.
    fn select(&mut self) {
        self.combined_evals.clear();
        for &s in &self.combined {
            self.combined_evals.push(self.evals[s]);
        }
        let keep = self.population.min(self.combined.len());
        self.strategy.survive(
            &self.combined_evals,
            keep,
            &mut self.survivors,
            &mut self.keys,
        );
        self.parents.clear();
        for &c in &self.survivors {
            self.parents.push(self.combined[c]);
        }
        self.is_parent.clear();
        self.is_parent.resize(2 * self.population, false);
        for &s in &self.parents {
            self.is_parent[s] = true;
        }
        self.free.clear();
        for (s, &p) in self.is_parent.iter().enumerate() {
            if !p {
                self.free.push(s);
            }
        }
    }

    /// One tournament among the parents; returns a position in `self.parents`.
    fn tournament(&mut self, rng: &mut Rng) -> usize {
        let len = self.keys.len();
        let k = self.params.tournament.max(1);
        let distinct = k <= len;
        self.competitors.clear();
        let mut best = rng.gen_range(0..len);
        self.competitors.push(best);
        for _ in 1..k {
            let mut c = rng.gen_range(0..len);
            while distinct && self.competitors.contains(&c) {
                c = rng.gen_range(0..len);
            }
            self.competitors.push(c);
            if key_less(&self.keys[c], &self.keys[best]) {
                best = c;
            }
        }
        best
    }
}

/// `a` beats `b` in a tournament.
#[inline]
fn key_less(a: &MatingKey, b: &MatingKey) -> bool {
    a[0] < b[0] || (a[0] == b[0] && a[1] < b[1])
}

impl<S: Strategy> Optimizer for Genetic<S> {
    fn name(&self) -> &'static str {
        self.strategy.name()
    }

    fn initialize(&mut self, ctx: &mut Ctx<'_>) {
        let n = ctx.problem.len();
        let pop = self.population;
        self.n = n;
        self.words = n.div_ceil(64);
        self.ln_q = if n > 1 {
            (1.0 - 1.0 / n as f64).ln()
        } else {
            0.0
        };
        self.bits = vec![0; 2 * pop * self.words];
        self.members = vec![Vec::new(); 2 * pop];
        self.evals = vec![
            Evaluation {
                point: [f64::INFINITY; 3],
                sat_t: 0.0,
                sat_c: 0.0,
                p_feas: 0.0,
                feasible: false,
            };
            2 * pop
        ];
        self.parents.clear();
        self.keys.clear();
        self.free.clear();
        if n == 0 || pop == 0 {
            return;
        }
        for s in 0..pop {
            let m = draw_initial(n, self.init, &mut ctx.rng, &mut self.velocity);
            let row = &mut self.bits[s * self.words..(s + 1) * self.words];
            for &j in &m {
                row[j as usize / 64] |= 1u64 << (j % 64);
            }
            self.members[s] = m;
        }
        self.evaluate_and_offer(ctx, 0..pop);
        self.combined.clear();
        self.combined.extend(0..pop);
        self.select();
    }

    fn step(&mut self, ctx: &mut Ctx<'_>) {
        let pop = self.population;
        if self.parents.is_empty() || self.free.len() < pop {
            return;
        }
        let words = self.words;
        // Mating pool by tournament (positions in `self.parents`).
        let pool_size = (pop / 2).max(1);
        self.pool.clear();
        for _ in 0..pool_size {
            let w = self.tournament(&mut ctx.rng);
            self.pool.push(w);
        }
        // Offspring into the free slots.
        let mut made = 0;
        while made < pop {
            let pa = rng_index(&mut ctx.rng, pool_size);
            let pb = if pool_size > 1 {
                let b = rng_index(&mut ctx.rng, pool_size - 1);
                if b >= pa {
                    b + 1
                } else {
                    b
                }
            } else {
                pa
            };
            let (sa, sb) = (self.parents[self.pool[pa]], self.parents[self.pool[pb]]);
            let o1 = self.free[made];
            let o2 = if made + 1 < pop {
                Some(self.free[made + 1])
            } else {
                None
            };
            let clone = if ctx.rng.gen::<f64>() < self.params.crossover_prob {
                uniform_crossover(&mut self.bits, words, sa, sb, o1, o2, &mut ctx.rng)
            } else {
                self.bits
                    .copy_within(sa * words..(sa + 1) * words, o1 * words);
                if let Some(o2) = o2 {
                    self.bits
                        .copy_within(sb * words..(sb + 1) * words, o2 * words);
                }
                true
            };
            for o in [Some(o1), o2].into_iter().flatten() {
                if ctx.rng.gen::<f64>() < self.params.mutation_prob || clone {
                    let row = &mut self.bits[o * words..(o + 1) * words];
                    mutate(row, self.n, self.ln_q, &mut ctx.rng);
                }
            }
            made += if o2.is_some() { 2 } else { 1 };
        }
        // Evaluate and offer every child.
        self.combined.clear();
        self.combined.extend_from_slice(&self.parents);
        for k in 0..pop {
            let o = self.free[k];
            let mut m = std::mem::take(&mut self.members[o]);
            bits_to_members(self.slot_bits(o), &mut m);
            self.members[o] = m;
            self.combined.push(o);
        }
        let free = std::mem::take(&mut self.free);
        self.evaluate_and_offer(ctx, free[..pop].iter().copied());
        self.free = free;
        self.select();
    }
}

/// A uniform index in `0..len` (`len > 0`).
#[inline]
fn rng_index(rng: &mut Rng, len: usize) -> usize {
    rng.gen_range(0..len)
}

/// Uniform crossover of slots `a` and `b` into `o1` and (if given) `o2`, the two
/// children complementary. Draws one random word only where the parents differ.
/// Returns true when the children are copies of the parents (every differing bit
/// went the same way, or the parents are equal).
fn uniform_crossover(
    bits: &mut [u64],
    words: usize,
    a: usize,
    b: usize,
    o1: usize,
    o2: Option<usize>,
    rng: &mut Rng,
) -> bool {
    let (mut took, mut left) = (0u64, 0u64);
    for i in 0..words {
        let x = bits[a * words + i];
        let y = bits[b * words + i];
        let d = x ^ y;
        let swap = if d == 0 { 0 } else { d & rng.next_u64() };
        took |= swap;
        left |= d & !swap;
        bits[o1 * words + i] = x ^ swap;
        if let Some(o2) = o2 {
            bits[o2 * words + i] = y ^ swap;
        }
    }
    took == 0 || left == 0
}

/// Bit-flip mutation: each of the `n` bits flips with probability `1/n` (geometric
/// skipping, `ln_q = ln(1 - 1/n)`), and at least one bit flips.
fn mutate(row: &mut [u64], n: usize, ln_q: f64, rng: &mut Rng) {
    let flip = |row: &mut [u64], j: usize| row[j / 64] ^= 1u64 << (j % 64);
    if n <= 1 {
        if n == 1 {
            flip(row, 0);
        }
        return;
    }
    let mut flipped = false;
    super::optimizer::for_each_geometric(n, ln_q, rng, |j| {
        flip(row, j);
        flipped = true;
    });
    if !flipped {
        let j = rng.gen_range(0..n);
        flip(row, j);
    }
}

/// The `k`-th smallest (1-based) of `row` without position `skip` (a selection in
/// the reused buffer `buf`). Requires `1 <= k < row.len()`.
fn kth_smallest(row: &[f64], skip: usize, k: usize, buf: &mut Vec<f64>) -> f64 {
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

/// The sorted member list of a bitset.
fn bits_to_members(bits: &[u64], out: &mut Vec<u32>) {
    out.clear();
    for (i, &w) in bits.iter().enumerate() {
        let mut w = w;
        while w != 0 {
            out.push((i * 64) as u32 + w.trailing_zeros());
            w &= w - 1;
        }
    }
}

/// Calls `f` with the index of every set bit of `row`.
#[inline]
fn for_each_bit(row: &[u64], mut f: impl FnMut(usize)) {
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
struct DomMatrix {
    m: usize,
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
    fn build(&mut self, evals: &[Evaluation]) {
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

    fn row(&self, i: usize) -> &[u64] {
        &self.bits[i * self.words..(i + 1) * self.words]
    }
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
/// individuals grouped by decreasing `P_feas`, as [`compare`] orders them.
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

    fn survive(
        &mut self,
        evals: &[Evaluation],
        keep: usize,
        survivors: &mut Vec<usize>,
        keys: &mut Vec<MatingKey>,
    ) {
        survivors.clear();
        keys.clear();
        if keep == 0 {
            return;
        }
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

    fn survive(
        &mut self,
        evals: &[Evaluation],
        keep: usize,
        survivors: &mut Vec<usize>,
        keys: &mut Vec<MatingKey>,
    ) {
        survivors.clear();
        keys.clear();
        if keep == 0 {
            return;
        }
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
struct Truncation {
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
    fn run(&mut self, dist: &[f64], m: usize, cand: &[usize], keep: usize, out: &mut Vec<usize>) {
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
        let c = self.alive.len();
        // Second-nearest distance.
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
        if self.tied.len() == 1 {
            return self.tied[0];
        }
        // Full sorted lists.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{
        CriteriaWeights, LocationalConstraint, Relation, Robot, SubTask, Task,
    };
    use crate::core::optimizer::{run, NoObserver, Stop};
    use crate::core::pareto::{dominates, nondominated, same_point, weakly_dominates, Point};
    use crate::core::problem::{FeasibilityWeights, Problem, Scratch};
    use rand::SeedableRng;

    fn ev(point: Point, feasible: bool, p_feas: f64) -> Evaluation {
        Evaluation {
            point,
            sat_t: if feasible { 1.0 } else { p_feas },
            sat_c: 1.0,
            p_feas: if feasible { 1.0 } else { p_feas },
            feasible,
        }
    }

    fn feas(point: Point) -> Evaluation {
        ev(point, true, 1.0)
    }

    /// A random problem in the spec generator's style (3 + 3 kinds, 3 sub-tasks,
    /// `same` constraints s_k = a_k).
    fn random_problem(n: usize, demand: u32, max_robots: usize, seed: u64) -> Problem {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let caps =
            |rng: &mut rand_pcg::Pcg64| (0..3).map(|_| rng.gen_range(0..=3) as f64).collect();
        let robots: Vec<Robot> = (0..n)
            .map(|i| Robot {
                id: format!("r{i}"),
                sensing: caps(&mut rng),
                actuating: caps(&mut rng),
                battery: 1.0,
                speed: rng.gen_range(0.5..2.0),
                cost: rng.gen_range(1.0..10.0),
                position: [rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0), 0.0],
            })
            .collect();
        let subtasks = (0..3)
            .map(|k| SubTask {
                name: format!("s{k}"),
                sensing: (0..3).map(|_| rng.gen_range(1..=demand) as f64).collect(),
                actuating: (0..3).map(|_| rng.gen_range(1..=demand) as f64).collect(),
            })
            .collect();
        let task = Task {
            id: "t".into(),
            target: [rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0), 0.0],
            subtasks,
            locational_constraints: (0..3)
                .map(|k| LocationalConstraint {
                    sensor: k,
                    actuator: k,
                    relation: Relation::Same,
                })
                .collect(),
            max_robots,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
            coverage: crate::core::model::Coverage::Task,
        };
        let idx: Vec<usize> = (0..n).collect();
        Problem::new(&robots, &idx, &task, FeasibilityWeights::default())
    }

    /// The true front of a small problem by enumerating all subsets.
    fn brute_front(p: &Problem) -> Vec<Point> {
        let n = p.len();
        let mut sc = Scratch::default();
        let mut pts = Vec::new();
        let mut members = Vec::new();
        for mask in 1u32..(1 << n) {
            members.clear();
            members.extend((0..n as u32).filter(|&j| mask & (1 << j) != 0));
            let e = p.evaluate(&members, &mut sc);
            if e.feasible {
                pts.push(e.point);
            }
        }
        nondominated(&pts)
    }

    #[test]
    fn constrained_fronts_by_hand() {
        let evals = [
            feas([1.0, 1.0, 1.0]),           // 0: front 0
            ev([0.0, 0.0, 0.0], false, 0.8), // 1: infeasible, best P_feas
            feas([2.0, 2.0, 2.0]),           // 2: dominated by 0
            feas([0.0, 3.0, 1.0]),           // 3: front 0
            ev([0.0, 0.0, 0.0], false, 0.5), // 4: worst
            ev([9.0, 9.0, 9.0], false, 0.8), // 5: ties with 1
            feas([3.0, 3.0, 3.0]),           // 6: dominated by 2
        ];
        let fronts = constrained_fronts(&evals);
        assert_eq!(
            fronts,
            vec![vec![0, 3], vec![2], vec![6], vec![1, 5], vec![4]]
        );
    }

    #[test]
    fn constrained_fronts_match_definition() {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for _ in 0..200 {
            let m = rng.gen_range(1..25);
            let evals: Vec<Evaluation> = (0..m)
                .map(|_| {
                    let p = [
                        rng.gen_range(0..4) as f64,
                        rng.gen_range(0..4) as f64,
                        rng.gen_range(0..4) as f64,
                    ];
                    if rng.gen_bool(0.6) {
                        feas(p)
                    } else {
                        ev(p, false, rng.gen_range(0..4) as f64 / 4.0)
                    }
                })
                .collect();
            let fronts = constrained_fronts(&evals);
            let mut rank = vec![usize::MAX; m];
            for (f, fr) in fronts.iter().enumerate() {
                for &i in fr {
                    assert_eq!(rank[i], usize::MAX);
                    rank[i] = f;
                }
            }
            // Each individual: not dominated within its own or later fronts, and
            // (rank > 0) dominated by someone of the previous front.
            for i in 0..m {
                assert_ne!(rank[i], usize::MAX);
                for j in 0..m {
                    if compare(&evals[j], &evals[i]) == Cmp::First {
                        assert!(rank[j] < rank[i]);
                    }
                }
                if rank[i] > 0 {
                    assert!(fronts[rank[i] - 1]
                        .iter()
                        .any(|&j| compare(&evals[j], &evals[i]) == Cmp::First));
                }
            }
        }
    }

    #[test]
    fn dominance_matrix_equals_compare() {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        // Values within the equality tolerance of each other on purpose.
        let vals = [
            0.0,
            1.0,
            1.0 + 1e-12,
            2.0,
            1e6,
            1e6 * (1.0 + 1e-12),
            1e6 + 1.0,
        ];
        let mut dom = DomMatrix::default();
        for _ in 0..300 {
            let m = rng.gen_range(1..90);
            let evals: Vec<Evaluation> = (0..m)
                .map(|_| {
                    let p = [
                        vals[rng.gen_range(0..vals.len())],
                        vals[rng.gen_range(0..vals.len())],
                        vals[rng.gen_range(0..vals.len())],
                    ];
                    if rng.gen_bool(0.5) {
                        feas(p)
                    } else {
                        ev(p, false, rng.gen_range(0..3) as f64 / 3.0)
                    }
                })
                .collect();
            dom.build(&evals);
            for i in 0..m {
                for j in 0..m {
                    let bit = dom.row(i)[j / 64] >> (j % 64) & 1 == 1;
                    let want = i != j && compare(&evals[i], &evals[j]) == Cmp::First;
                    assert_eq!(bit, want, "{:?} {:?}", evals[i], evals[j]);
                }
            }
        }
    }

    #[test]
    fn kth_smallest_matches_sort() {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
        let mut buf = Vec::new();
        for _ in 0..500 {
            let len = rng.gen_range(2..60);
            let row: Vec<f64> = (0..len).map(|_| rng.gen_range(0..10) as f64).collect();
            let skip = rng.gen_range(0..len);
            let k = rng.gen_range(1..len);
            let mut others: Vec<f64> = (0..len).filter(|&j| j != skip).map(|j| row[j]).collect();
            others.sort_by(f64::total_cmp);
            assert_eq!(kth_smallest(&row, skip, k, &mut buf), others[k - 1]);
        }
    }

    #[test]
    fn crowding_by_hand() {
        // Third objective constant: contributes nothing, no infinite boundary.
        let evals = [
            feas([0.0, 4.0, 1.0]),
            feas([1.0, 2.0, 1.0]),
            feas([3.0, 1.0, 1.0]),
            feas([4.0, 0.0, 1.0]),
        ];
        let cd = crowding_distance(&evals, &[0, 1, 2, 3]);
        assert_eq!(cd[0], f64::INFINITY);
        assert_eq!(cd[3], f64::INFINITY);
        // p1: time (3 - 0) / 4 + cost (4 - 1) / 4; p2: (4 - 1) / 4 + (2 - 0) / 4.
        assert!((cd[1] - 1.5).abs() < 1e-12, "{cd:?}");
        assert!((cd[2] - 1.25).abs() < 1e-12, "{cd:?}");
        // Sub-front (indices 1 and 3 only): two individuals, both infinite.
        assert_eq!(crowding_distance(&evals, &[1, 3]), vec![f64::INFINITY; 2]);
    }

    #[test]
    fn nsga2_survival_keeps_best_front_then_crowding() {
        let evals = [
            feas([0.0, 4.0, 1.0]),
            feas([1.0, 2.0, 1.0]),
            feas([3.0, 1.0, 1.0]),
            feas([4.0, 0.0, 1.0]),
            feas([5.0, 5.0, 5.0]),
            ev([0.0, 0.0, 0.0], false, 0.9),
        ];
        let (mut s, mut k) = (Vec::new(), Vec::new());
        let mut n = Nsga2::default();
        n.survive(&evals, 3, &mut s, &mut k);
        // Front 0 = {0, 1, 2, 3}; the two boundaries and p1 (1.5 > 1.25).
        assert_eq!(s, vec![0, 3, 1]);
        assert_eq!(k[0], [0.0, f64::NEG_INFINITY]);
        assert!((k[2][1] + 1.5).abs() < 1e-12);
        n.survive(&evals, 6, &mut s, &mut k);
        assert_eq!(s, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(k[4][0], 1.0);
        assert_eq!(k[5][0], 2.0, "infeasible after every feasible front");
    }

    #[test]
    fn spea2_strength_and_raw_by_hand() {
        // a, e mutually non-dominated; b dominated by both; d infeasible.
        let evals = [
            feas([1.0, 2.0, 1.0]),
            feas([2.0, 1.0, 1.0]),
            feas([3.0, 3.0, 1.0]),
            ev([0.0, 0.0, 0.0], false, 0.5),
        ];
        let f = spea2_fitness(&evals);
        assert_eq!(f.strength, vec![2, 2, 1, 0]);
        assert_eq!(f.raw, vec![0, 0, 4, 5]);
        for i in 0..4 {
            let d = f.fitness[i] - f.raw[i] as f64;
            assert!(d > 0.0 && d <= 0.5);
        }
    }

    #[test]
    fn spea2_fitness_by_hand() {
        // A chain a > b > c (feasible) and d infeasible at the origin. Each
        // objective has range 3; scaled, the points are (1/3, 2/3, 1, 0) * (1,1,1).
        let evals = [
            feas([1.0, 1.0, 1.0]),
            feas([2.0, 2.0, 2.0]),
            feas([3.0, 3.0, 3.0]),
            ev([0.0, 0.0, 0.0], false, 0.5),
        ];
        let f = spea2_fitness(&evals);
        assert_eq!(f.strength, vec![3, 2, 1, 0]);
        assert_eq!(f.raw, vec![0, 3, 5, 6]);
        // k = 2. Distances are multiples of s = sqrt(3)/3: a: (1, 1, 2) s,
        // b: (1, 1, 2) s, c: (1, 2, 3) s, d: (1, 2, 3) s.
        let s = 3f64.sqrt() / 3.0;
        let want = [
            1.0 / (s + 2.0),
            3.0 + 1.0 / (s + 2.0),
            5.0 + 1.0 / (2.0 * s + 2.0),
            6.0 + 1.0 / (2.0 * s + 2.0),
        ];
        for (got, want) in f.fitness.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{:?}", f.fitness);
        }
    }

    #[test]
    fn spea2_truncation_keeps_extremes() {
        // Non-dominated points on a line: x = 0, 1, 2, 2.1, 3.
        let xs = [0.0, 1.0, 2.0, 2.1, 3.0];
        let evals: Vec<Evaluation> = xs.iter().map(|&x| feas([x, 3.0 - x, 1.0])).collect();
        let (mut s, mut k) = (Vec::new(), Vec::new());
        let mut sp = Spea2::default();
        // 2 and 2.1 tie on the nearest distance; 2.1's second nearest (0.9 to 3)
        // is smaller than 2's (1 to 1), so 2.1 goes.
        sp.survive(&evals, 4, &mut s, &mut k);
        assert_eq!(s, vec![0, 1, 2, 4]);
        sp.survive(&evals, 2, &mut s, &mut k);
        assert_eq!(s, vec![0, 4], "extremes kept");
        // Fewer non-dominated than the archive: filled by fitness.
        let mut evals2 = evals.clone();
        evals2.push(feas([5.0, 5.0, 5.0]));
        evals2.push(ev([0.0, 0.0, 0.0], false, 0.1));
        sp.survive(&evals2, 6, &mut s, &mut k);
        assert_eq!(s, vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(k.len(), 6);
    }

    #[test]
    fn spea2_survival_matches_definition() {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        let mut sp = Spea2::default();
        let (mut s, mut k) = (Vec::new(), Vec::new());
        for _ in 0..300 {
            let m = rng.gen_range(1..40);
            let evals: Vec<Evaluation> = (0..m)
                .map(|_| {
                    let p = [
                        rng.gen_range(0..6) as f64,
                        rng.gen_range(0..6) as f64,
                        rng.gen_range(0..3) as f64,
                    ];
                    if rng.gen_bool(0.7) {
                        feas(p)
                    } else {
                        ev(p, false, rng.gen_range(0..3) as f64 / 3.0)
                    }
                })
                .collect();
            let keep = rng.gen_range(1..=m);
            let f = spea2_fitness(&evals);
            let nd: Vec<usize> = (0..m).filter(|&i| f.raw[i] == 0).collect();
            sp.survive(&evals, keep, &mut s, &mut k);
            assert_eq!(s.len(), keep);
            for (&i, key) in s.iter().zip(&k) {
                assert_eq!(key[0], f.fitness[i]);
            }
            if nd.len() <= keep {
                let mut order: Vec<usize> = (0..m).collect();
                order.sort_by(|&x, &y| f.fitness[x].total_cmp(&f.fitness[y]).then(x.cmp(&y)));
                let mut want = order[..keep].to_vec();
                want.sort_unstable();
                let mut got = s.clone();
                got.sort_unstable();
                assert_eq!(got, want);
            } else {
                assert!(s.iter().all(|i| nd.contains(i)));
            }
        }
    }

    #[test]
    fn truncation_matches_naive_lexicographic_rule() {
        use rand::Rng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for _ in 0..100 {
            let c = rng.gen_range(2..20);
            // Integer coordinates give plenty of exact ties.
            let pts: Vec<[f64; 2]> = (0..c)
                .map(|_| [rng.gen_range(0..5) as f64, rng.gen_range(0..5) as f64])
                .collect();
            let dist: Vec<f64> = (0..c * c)
                .map(|x| {
                    let (a, b) = (x / c, x % c);
                    (pts[a][0] - pts[b][0]).powi(2) + (pts[a][1] - pts[b][1]).powi(2)
                })
                .collect();
            let keep = rng.gen_range(1..=c);
            let cand: Vec<usize> = (0..c).collect();
            let mut out = Vec::new();
            Truncation::default().run(&dist, c, &cand, keep, &mut out);
            // Naive: recompute every sorted list every time.
            let mut alive: Vec<usize> = (0..c).collect();
            while alive.len() > keep {
                let lists: Vec<Vec<f64>> = alive
                    .iter()
                    .map(|&a| {
                        let mut l: Vec<f64> = alive
                            .iter()
                            .filter(|&&b| b != a)
                            .map(|&b| dist[a * c + b])
                            .collect();
                        l.sort_by(f64::total_cmp);
                        l
                    })
                    .collect();
                let mut best = 0;
                for t in 1..alive.len() {
                    if lists[t] < lists[best] {
                        best = t;
                    }
                }
                alive.remove(best);
            }
            assert_eq!(out, alive);
        }
    }

    #[test]
    fn operators() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let words = 3;
        let mut bits = vec![0u64; 4 * words];
        bits[0] = 0b1011;
        bits[2] = 1 << 40;
        bits[words] = 0b0110;
        bits[words + 1] = u64::MAX;
        let clone = uniform_crossover(&mut bits, words, 0, 1, 2, Some(3), &mut rng);
        for i in 0..words {
            let (x, y, c1, c2) = (
                bits[i],
                bits[words + i],
                bits[2 * words + i],
                bits[3 * words + i],
            );
            assert_eq!(c1 | c2, x | y);
            assert_eq!(c1 & c2, x & y);
            assert_eq!(c1 ^ c2, x ^ y);
        }
        assert!(!clone, "66 differing bits all going one way is unlikely");
        let same = bits[..words].to_vec();
        bits[words..2 * words].copy_from_slice(&same);
        assert!(uniform_crossover(&mut bits, words, 0, 1, 2, None, &mut rng));
        // Mutation always changes something and stays within n bits.
        let n = 150;
        let ln_q = (1.0 - 1.0 / n as f64).ln();
        for _ in 0..200 {
            let mut row = vec![0u64; words];
            mutate(&mut row, n, ln_q, &mut rng);
            let ones: u32 = row.iter().map(|w| w.count_ones()).sum();
            assert!(ones >= 1);
            assert_eq!(row[2] >> (n - 128), 0);
        }
        let mut m = Vec::new();
        bits_to_members(&[0b101, 0, 1 << 63], &mut m);
        assert_eq!(m, vec![0, 2, 191]);
    }

    fn archive_of(
        p: &Problem,
        opt: &mut dyn Optimizer,
        iters: usize,
        seed: u64,
    ) -> Vec<(Vec<u32>, Point)> {
        let r = run(p, opt, Stop::iterations(iters), seed, &mut NoObserver);
        r.archive
            .entries()
            .iter()
            .map(|e| (e.members.clone(), e.eval.point))
            .collect()
    }

    #[test]
    fn names_and_constructors() {
        let g = Genetic::nsga2(10, Init::Uniform);
        assert_eq!(g.name(), "nsga2");
        assert_eq!(g.params(), &GeneticParams::default());
        let s = Genetic::spea2(10, Init::Uniform).with_params(GeneticParams {
            crossover_prob: 0.5,
            mutation_prob: 0.2,
            tournament: 3,
        });
        assert_eq!(s.name(), "spea2");
        assert_eq!(s.params().tournament, 3);
        assert_eq!(s.population(), 10);
    }

    #[test]
    fn same_seed_same_archive() {
        let p = random_problem(40, 1, 40, 9);
        for sparse in [false, true] {
            let init = if sparse {
                Init::Sparse { density: 0.2 }
            } else {
                Init::Uniform
            };
            let a = archive_of(&p, &mut Genetic::nsga2(20, init), 15, 4);
            let b = archive_of(&p, &mut Genetic::nsga2(20, init), 15, 4);
            assert!(!a.is_empty());
            assert_eq!(a, b);
            let a = archive_of(&p, &mut Genetic::spea2(20, init), 15, 4);
            let b = archive_of(&p, &mut Genetic::spea2(20, init), 15, 4);
            assert!(!a.is_empty());
            assert_eq!(a, b);
            let c = archive_of(&p, &mut Genetic::spea2(20, init), 15, 5);
            assert_ne!(a, c, "another seed, another run");
        }
    }

    #[test]
    fn evaluation_budget_is_exact() {
        let p = random_problem(30, 1, 30, 2);
        for (pop, iters) in [(10, 7), (7, 5), (1, 3), (2, 4)] {
            for spea in [false, true] {
                let mut opt: Box<dyn Optimizer> = if spea {
                    Box::new(Genetic::spea2(pop, Init::Sparse { density: 0.3 }))
                } else {
                    Box::new(Genetic::nsga2(pop, Init::Uniform))
                };
                let r = run(
                    &p,
                    opt.as_mut(),
                    Stop::iterations(iters),
                    1,
                    &mut NoObserver,
                );
                assert_eq!(
                    r.evaluations,
                    (pop * (iters + 1)) as u64,
                    "{pop} {iters} {spea}"
                );
                assert_eq!(r.iterations, iters);
            }
        }
        // Zero population: nothing evaluated, no panic.
        let r = run(
            &p,
            &mut Genetic::nsga2(0, Init::Uniform),
            Stop::iterations(3),
            1,
            &mut NoObserver,
        );
        assert_eq!(r.evaluations, 0);
    }

    #[test]
    fn parents_are_the_survivors() {
        let p = random_problem(30, 1, 30, 2);
        let mut g = Genetic::spea2(12, Init::Uniform);
        run(&p, &mut g, Stop::iterations(5), 3, &mut NoObserver);
        let mut sc = Scratch::default();
        let mut count = 0;
        for (m, e) in g.parents() {
            assert!(m.windows(2).all(|w| w[0] < w[1]));
            assert_eq!(&p.evaluate(m, &mut sc), e);
            count += 1;
        }
        assert_eq!(count, 12);
    }

    #[test]
    fn finds_feasible_fronts_on_small_problems() {
        // Per algorithm (NSGA-II, SPEA-II): archive points, points on the true
        // front, runs with at least one true-front point.
        let (mut total, mut on, mut hit) = ([0usize; 2], [0usize; 2], [0usize; 2]);
        let mut checked = 0;
        for seed in 0..20u64 {
            let p = random_problem(12, 1, 12, seed);
            let truth = brute_front(&p);
            if truth.is_empty() {
                continue;
            }
            checked += 1;
            let mut sc = Scratch::default();
            for spea in [false, true] {
                let mut opt: Box<dyn Optimizer> = if spea {
                    Box::new(Genetic::spea2(20, Init::Uniform))
                } else {
                    Box::new(Genetic::nsga2(20, Init::Uniform))
                };
                let r = run(
                    &p,
                    opt.as_mut(),
                    Stop::iterations(30),
                    seed,
                    &mut NoObserver,
                );
                let entries = r.archive.entries();
                assert!(
                    !entries.is_empty(),
                    "seed {seed} spea {spea}: nothing feasible found"
                );
                for e in entries {
                    let again = p.evaluate(&e.members, &mut sc);
                    assert!(again.feasible);
                    assert_eq!(again.point, e.eval.point);
                    assert!(truth.iter().any(|t| weakly_dominates(t, &e.eval.point)));
                    for f in entries {
                        assert!(!dominates(&f.eval.point, &e.eval.point));
                    }
                }
                let on_front = entries
                    .iter()
                    .filter(|e| truth.iter().any(|t| same_point(t, &e.eval.point)))
                    .count();
                let k = usize::from(spea);
                total[k] += entries.len();
                on[k] += on_front;
                hit[k] += usize::from(on_front > 0);
            }
        }
        assert!(checked >= 10, "only {checked} feasible instances");
        for k in 0..2 {
            // Error ratio at most 20%, and the true front reached in 90% of runs.
            assert!(on[k] as f64 >= 0.8 * total[k] as f64, "{on:?} of {total:?}");
            assert!(
                hit[k] as f64 >= 0.9 * checked as f64,
                "{hit:?} of {checked}"
            );
        }
    }
}
