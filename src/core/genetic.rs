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
//! Both strategies use the spec's constraint domination
//! ([`compare`](crate::core::problem::compare): feasible beats infeasible, two
//! infeasible by higher `P_feas`, two feasible by Pareto dominance) wherever the
//! textbook algorithms use plain dominance. This is Deb's constrained domination
//! with `1 - P_feas` as the constraint violation.
//!
//! - **NSGA-II** ([`Nsga2`], `nsga2.rs`) ranks by constrained non-dominated sorting
//!   and crowding distance;
//! - **SPEA-II** ([`Spea2`], `spea2.rs`) by strength, raw fitness and density, with
//!   archive truncation.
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
//!
//! # References
//!
//! - K. Deb, A. Pratap, S. Agarwal, T. Meyarivan, "A fast and elitist multiobjective
//!   genetic algorithm: NSGA-II", IEEE Trans. Evolutionary Computation 6(2), 2002.
//! - E. Zitzler, M. Laumanns, L. Thiele, "SPEA2: Improving the strength Pareto
//!   evolutionary algorithm", TIK-Report 103, ETH Zurich, 2001.
//! - `moors` and `pymoo`: the loop/strategy split.
mod nsga2;
mod spea2;
mod strategy;
#[cfg(test)]
mod tests;

pub use nsga2::{constrained_fronts, crowding_distance, Nsga2};
pub use spea2::{spea2_fitness, Spea2, Spea2Fitness};
pub use strategy::{Chosen, MatingKey, Strategy};

use super::optimizer::{draw_initial, Ctx, Init, Optimizer, Rng};
use super::problem::Evaluation;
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
        let chosen = (&mut self.survivors, &mut self.keys);
        self.strategy.survive(&self.combined_evals, keep, chosen);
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

    /// Fills the mating pool by `max(1, N / 2)` tournaments (positions in
    /// `self.parents`).
    fn mating_pool(&mut self, rng: &mut Rng) {
        self.pool.clear();
        for _ in 0..(self.population / 2).max(1) {
            let w = self.tournament(rng);
            self.pool.push(w);
        }
    }

    /// Two distinct pool positions drawn uniformly (the same one when the pool
    /// has a single entry), as the parents' slots.
    fn draw_pair(&self, rng: &mut Rng) -> (usize, usize) {
        let pool_size = self.pool.len();
        let pa = rng_index(rng, pool_size);
        let pb = if pool_size > 1 {
            let b = rng_index(rng, pool_size - 1);
            if b >= pa {
                b + 1
            } else {
                b
            }
        } else {
            pa
        };
        (self.parents[self.pool[pa]], self.parents[self.pool[pb]])
    }

    /// Writes the children of one drawn pair into the free slots from `made` on
    /// (crossover or copies, then mutation); returns how many (2, or 1 for the
    /// last child of an odd population).
    fn breed(&mut self, made: usize, rng: &mut Rng) -> usize {
        let words = self.words;
        let (sa, sb) = self.draw_pair(rng);
        let o1 = self.free[made];
        let o2 = (made + 1 < self.population).then(|| self.free[made + 1]);
        let clone = if rng.gen::<f64>() < self.params.crossover_prob {
            uniform_crossover(&mut self.bits, words, sa, sb, o1, o2, rng)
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
            if rng.gen::<f64>() < self.params.mutation_prob || clone {
                let row = &mut self.bits[o * words..(o + 1) * words];
                mutate(row, self.n, self.ln_q, rng);
            }
        }
        if o2.is_some() {
            2
        } else {
            1
        }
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
        self.evals = vec![Evaluation::UNEVALUATED; 2 * pop];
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
        self.mating_pool(&mut ctx.rng);
        let mut made = 0;
        while made < pop {
            made += self.breed(made, &mut ctx.rng);
        }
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
