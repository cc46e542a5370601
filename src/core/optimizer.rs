//! The executor: owns the loop, the stopping rule, the repository and the
//! instrumentation; optimizers only implement one step (argmin's split).
use super::extremes::Seeded;
use super::pareto::Point;
use super::problem::{Archive, Evaluation, Evaluator, Problem, Timings};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use std::time::{Duration, Instant};

/// The random number generator every optimizer uses (seeded, reproducible).
pub type Rng = Pcg64;

/// Builds the generator for a seed.
pub fn rng_from_seed(seed: u64) -> Rng {
    Pcg64::seed_from_u64(seed)
}

/// When a run stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stop {
    /// Iterations (generations) after the initial population.
    pub iterations: usize,
    /// Stop once this many coalitions were evaluated (checked between iterations).
    pub max_evaluations: Option<u64>,
    /// Stop once this much wall time has passed (checked between iterations).
    pub deadline: Option<Duration>,
}

impl Stop {
    /// Stop after `iterations` iterations only.
    pub fn iterations(iterations: usize) -> Self {
        Stop {
            iterations,
            max_evaluations: None,
            deadline: None,
        }
    }
}

/// Everything a step may touch.
pub struct Ctx<'a> {
    /// The problem.
    pub problem: &'a Problem,
    /// The seeded generator.
    pub rng: Rng,
    /// Instrumented evaluation.
    pub evaluator: Evaluator,
    /// The repository of non-dominated feasible coalitions.
    pub archive: Archive,
    /// Iteration about to run (0 = initialization).
    pub iteration: usize,
    /// The run's worker threads (`None`: everything on the calling thread).
    pool: Option<&'a rayon::ThreadPool>,
}

impl<'a> Ctx<'a> {
    /// A fresh context.
    pub fn new(problem: &'a Problem, seed: u64) -> Self {
        Ctx {
            problem,
            rng: rng_from_seed(seed),
            evaluator: Evaluator::default(),
            archive: Archive::new(),
            iteration: 0,
            pool: None,
        }
    }

    /// Number of threads a step may use.
    pub fn threads(&self) -> usize {
        self.pool.map_or(1, |p| p.current_num_threads().max(1))
    }

    /// Runs `f(worker, chunk)` on `items` cut into `workers.len()` contiguous chunks
    /// (fewer when there are fewer items), one per worker: in parallel on the run's
    /// threads when it has them, else one after the other. `f` must treat each
    /// item on its own (its own seed, no shared mutable state), so that the result
    /// does not depend on the number of threads.
    pub fn for_chunks<T: Send, W: Send>(
        &self,
        items: &mut [T],
        workers: &mut [W],
        f: impl Fn(&mut W, &mut [T]) + Sync,
    ) {
        let k = workers.len().min(items.len());
        if k == 0 {
            return;
        }
        let size = items.len().div_ceil(k);
        match self.pool {
            Some(pool) if k > 1 => pool.install(|| {
                use rayon::prelude::*;
                items
                    .par_chunks_mut(size)
                    .zip(workers.par_iter_mut())
                    .for_each(|(chunk, w)| f(w, chunk));
            }),
            _ => {
                for (chunk, w) in items.chunks_mut(size).zip(workers.iter_mut()) {
                    f(w, chunk);
                }
            }
        }
    }

    /// Evaluates a batch of coalitions into `out` (counted, timed once for the
    /// batch; see [`Evaluator::evaluate_batch`]).
    pub fn evaluate_batch<'m, I>(&mut self, batch: I, out: &mut Vec<Evaluation>)
    where
        I: Iterator<Item = &'m [u32]> + Clone,
    {
        self.evaluator.evaluate_batch(self.problem, batch, out);
    }

    /// Offers evaluated coalitions to the repository in order (timed once for the
    /// batch); the same as offering them one by one. Each comes with its sub-task
    /// teams when the optimizer built them (see [`super::problem::Entry::teams`]),
    /// else an empty slice.
    pub fn offer_batch<'m>(
        &mut self,
        batch: impl Iterator<Item = (&'m [u32], &'m Evaluation, &'m [u16])>,
    ) {
        let t = Instant::now();
        for (members, eval, teams) in batch {
            self.archive.offer_with_teams(members, eval, teams);
        }
        self.evaluator.timings.repository += t.elapsed().as_secs_f64();
    }

    /// Adds `secs` to the ranking timing.
    pub fn add_ranking_time(&mut self, secs: f64) {
        self.evaluator.timings.ranking += secs;
    }
}

/// One optimizer: it initializes its population and then does one iteration at a
/// time; the executor calls it and decides when to stop.
pub trait Optimizer: Send {
    /// Short name (`qmopso`, `nsga2`, `spea2`).
    fn name(&self) -> &'static str;
    /// Creates and evaluates the initial population (iteration 0).
    fn initialize(&mut self, ctx: &mut Ctx<'_>);
    /// One iteration: new positions, evaluation, memory and repository updates.
    fn step(&mut self, ctx: &mut Ctx<'_>);
}

/// Watches a run after every iteration (for convergence plots and progress).
pub trait Observer: Send {
    /// Called after initialization (iteration 0) and after every iteration.
    fn observe(&mut self, iteration: usize, evaluations: u64, archive: &Archive);
}

/// An observer that does nothing.
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: usize, _: u64, _: &Archive) {}
}

/// Records the front's objective vectors after chosen iterations.
#[derive(Debug, Default, Clone)]
pub struct Snapshots {
    /// Iterations to record (0 = after initialization).
    pub at: Vec<usize>,
    /// `(iteration, evaluations, front)` as recorded.
    pub taken: Vec<(usize, u64, Vec<Point>)>,
    /// Record every iteration when true.
    pub every: bool,
}

impl Observer for Snapshots {
    fn observe(&mut self, iteration: usize, evaluations: u64, archive: &Archive) {
        if self.every || self.at.contains(&iteration) {
            self.taken.push((iteration, evaluations, archive.points()));
        }
    }
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The repository at the end.
    pub archive: Archive,
    /// Coalitions evaluated.
    pub evaluations: u64,
    /// Iterations done after initialization.
    pub iterations: usize,
    /// Measured parts.
    pub timings: Timings,
    /// Wall time of the search (initialization and iterations).
    pub seconds: f64,
}

/// Runs an optimizer until the stopping rule holds, on the calling thread.
pub fn run(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    run_threads(problem, optimizer, stop, seed, observer, 1)
}

/// Runs an optimizer until the stopping rule holds, letting its steps use
/// `threads` threads (a pool made for the run; 1 or a pool that cannot be made:
/// the calling thread alone). The front is the same for every `threads`; the
/// phase timings are then summed over the threads.
pub fn run_threads(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
    threads: usize,
) -> RunResult {
    run_seeded(problem, optimizer, stop, seed, observer, threads, &[])
}

/// [`run_threads`] with feasible coalitions offered to the repository before the
/// first iteration (e.g. [`super::extremes`]); they are not counted as
/// evaluations.
pub fn run_seeded(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
    threads: usize,
    seeds: &[Seeded],
) -> RunResult {
    let pool = if threads > 1 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("solver-{i}"))
            .build()
            .ok()
    } else {
        None
    };
    match &pool {
        // The whole run on a pool thread: a step's parallel chunks then start by
        // work stealing between the pool's threads, not by waking them from
        // outside at every step.
        Some(p) => p.install(|| execute(problem, optimizer, stop, seed, observer, Some(p), seeds)),
        None => execute(problem, optimizer, stop, seed, observer, None, seeds),
    }
}

fn execute(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
    pool: Option<&rayon::ThreadPool>,
    seeds: &[Seeded],
) -> RunResult {
    let start = Instant::now();
    let mut ctx = Ctx::new(problem, seed);
    ctx.pool = pool;
    for s in seeds {
        let eval = Evaluation {
            point: problem.objectives(&s.members),
            sat_t: 1.0,
            sat_c: 1.0,
            p_feas: 1.0,
            feasible: true,
        };
        ctx.archive.offer_with_teams(&s.members, &eval, &s.teams);
    }
    let mut done = 0;
    if !problem.is_empty() {
        optimizer.initialize(&mut ctx);
        observer.observe(0, ctx.evaluator.evaluations, &ctx.archive);
        while done < stop.iterations {
            if stop
                .max_evaluations
                .is_some_and(|m| ctx.evaluator.evaluations >= m)
                || stop.deadline.is_some_and(|d| start.elapsed() >= d)
            {
                break;
            }
            done += 1;
            ctx.iteration = done;
            optimizer.step(&mut ctx);
            observer.observe(done, ctx.evaluator.evaluations, &ctx.archive);
        }
    }
    RunResult {
        evaluations: ctx.evaluator.evaluations,
        timings: ctx.evaluator.timings,
        archive: ctx.archive,
        iterations: done,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// How the initial population is drawn; shared by every optimizer so that
/// comparisons are fair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Init {
    /// The paper's eqs. 17-20: `v ~ U[0, 1]`, bit = 1 when `rand > v`, so each bit
    /// is 1 with probability 1/2 on average.
    Uniform,
    /// Each bit is 1 with probability `density` (expected size `density * n`), drawn
    /// by geometric skipping in O(expected size), not O(n).
    Sparse {
        /// Probability of a bit being 1.
        density: f64,
    },
}

/// Draws one initial coalition (sorted candidate indices) and, for [`Init::Uniform`],
/// fills `velocity` with the drawn `v` values (left empty for sparse).
pub fn draw_initial(n: usize, init: Init, rng: &mut Rng, velocity: &mut Vec<f64>) -> Vec<u32> {
    use rand::Rng as _;
    velocity.clear();
    match init {
        Init::Uniform => {
            let mut members = Vec::with_capacity(n / 2 + 1);
            for j in 0..n {
                let v: f64 = rng.gen();
                velocity.push(v);
                if rng.gen::<f64>() > v {
                    members.push(j as u32);
                }
            }
            members
        }
        Init::Sparse { density } => sample_bernoulli_sparse(n, density, rng),
    }
}

/// Indices in `0..n` each included independently with probability `p`, in
/// increasing order, by geometric skipping (O(n p) draws).
pub fn sample_bernoulli_sparse<R: rand::Rng + ?Sized>(n: usize, p: f64, rng: &mut R) -> Vec<u32> {
    let mut out = Vec::new();
    if p <= 0.0 || n == 0 {
        return out;
    }
    if p >= 1.0 {
        return (0..n as u32).collect();
    }
    for_each_geometric(n, (1.0 - p).ln(), rng, |j| out.push(j as u32));
    out
}

/// Calls `f` on the indices in `0..n` that come out 1 when each is 1 with
/// probability `p`, in increasing order, by geometric skipping; `ln_q` is
/// `ln(1 - p)` (0 < p < 1). Shared by the sparse initialization and the genetic
/// loop's bit-flip mutation.
pub fn for_each_geometric<R: rand::Rng + ?Sized>(
    n: usize,
    ln_q: f64,
    rng: &mut R,
    mut f: impl FnMut(usize),
) {
    let mut j: f64 = -1.0;
    loop {
        let u: f64 = rng.gen::<f64>().max(f64::MIN_POSITIVE);
        j += (u.ln() / ln_q).floor() + 1.0;
        if j >= n as f64 {
            break;
        }
        f(j as usize);
    }
}

/// Estimated number of members a feasible coalition needs: for every positive
/// requirement component, the requirement over the mean contribution of a
/// candidate (for the two sides of a `same` constraint, only carriers of both
/// contribute); the largest such ratio, at least 1 and at most `max_robots` and n.
pub fn estimated_coalition_size(problem: &Problem) -> f64 {
    use super::model::Relation;
    let n = problem.len();
    if n == 0 {
        return 1.0;
    }
    let dims = problem.dims();
    let mut mean = vec![0.0; dims];
    for i in 0..n {
        for (m, c) in mean.iter_mut().zip(problem.caps(i)) {
            *m += c;
        }
    }
    let req = problem.requirement();
    let mut need: f64 = 1.0;
    for &k in problem.positive_components() {
        let m = mean[k] / n as f64;
        need = need.max(if m > 0.0 { req[k] / m } else { n as f64 });
    }
    for (s, a, rel) in problem.constraints() {
        if rel != Relation::Same {
            continue;
        }
        let (mut ms, mut ma) = (0.0, 0.0);
        for i in 0..n {
            let c = problem.caps(i);
            if c[s] > 0.0 && c[a] > 0.0 {
                ms += c[s];
                ma += c[a];
            }
        }
        for (r, m) in [(req[s], ms), (req[a], ma)] {
            if r > 0.0 {
                let m = m / n as f64;
                need = need.max(if m > 0.0 { r / m } else { n as f64 });
            }
        }
    }
    need.min(problem.thresholds.max_robots as f64)
        .min(n as f64)
        .max(1.0)
}

/// The scaled profile's initialization: sparse, with an expected size of about 1.5
/// times the estimated coalition size (so that a good share of the first
/// population can already be feasible, without the O(n) cost of dense particles).
pub fn scaled_init(problem: &Problem) -> Init {
    let n = problem.len().max(1) as f64;
    let k = (1.5 * estimated_coalition_size(problem)).min(n);
    Init::Sparse {
        density: (k / n).clamp(0.0, 1.0),
    }
}
