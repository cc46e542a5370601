//! The executor: owns the loop, the stopping rule, the repository and the
//! instrumentation; optimizers only implement one step (argmin's split).
use super::evaluator::{Evaluator, Timings};
use super::extreme_seeds::Seeded;
use super::pareto::Point;
use super::problem::{Archive, Evaluation, Problem};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use std::sync::atomic::{AtomicUsize, Ordering};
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
    run_seeded(
        problem,
        optimizer,
        stop,
        seed,
        observer,
        threads,
        Seeds::default(),
    )
}

/// Seeds that take longer to find than a few iterations (the exact extremes,
/// the staircases): their searches run beside the search's first `after`
/// iterations and their coalitions join the repository after iteration
/// `after` (0: after the initial population). They are searches of the
/// problem alone, so the front is the same for every number of threads; on
/// one thread they simply run at that point.
pub struct Late<'a> {
    /// Iterations run before the seeds join the repository.
    pub after: usize,
    /// Independent searches, each on a thread of the run's while the
    /// iterations go on; their seeds are offered in this order.
    pub jobs: Vec<super::extreme_seeds::Job<'a>>,
    /// Seeds found from the jobs' ones once they are all done (offered after
    /// them), on the calling thread.
    pub then: Option<Then<'a>>,
}

/// What [`Late::then`] runs: seeds from the late jobs' seeds.
pub type Then<'a> = Box<dyn FnOnce(&[Seeded]) -> Vec<Seeded> + Send + 'a>;

/// The coalitions a run offers to its repository besides its own.
#[derive(Default)]
pub struct Seeds<'a> {
    /// Offered before the first iteration.
    pub first: &'a [Seeded],
    /// Found beside the first iterations and offered after them.
    pub late: Option<Late<'a>>,
}

/// [`run_threads`] with feasible coalitions offered to the repository: those
/// of `seeds.first` before the first iteration (e.g.
/// [`super::extreme_seeds::quick`]), those of `seeds.late` when it says. Seeds are not counted as evaluations; the time of the
/// late searches is added to the timings' `extremes` (jobs) and `interior`
/// (`then`).
pub fn run_seeded(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
    threads: usize,
    seeds: Seeds<'_>,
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
    let mut run = Run {
        problem,
        optimizer,
        stop,
        observer,
        start: Instant::now(),
        ctx: Ctx::new(problem, seed),
        done: 0,
        started: false,
    };
    match &pool {
        // The whole run on a pool thread: a step's parallel chunks then start by
        // work stealing between the pool's threads, not by waking them from
        // outside at every step.
        Some(p) => p.install(|| {
            run.ctx.pool = Some(p);
            run.execute(seeds)
        }),
        None => run.execute(seeds),
    }
}

/// A run in progress: the executor's state between iterations.
struct Run<'a, 'o> {
    problem: &'a Problem,
    optimizer: &'o mut dyn Optimizer,
    stop: Stop,
    observer: &'o mut dyn Observer,
    start: Instant,
    ctx: Ctx<'a>,
    /// Iterations done after initialization.
    done: usize,
    /// The initial population is in.
    started: bool,
}

impl Run<'_, '_> {
    fn execute(mut self, seeds: Seeds<'_>) -> RunResult {
        self.offer(seeds.first);
        if let Some(late) = seeds.late {
            let after = late.after.min(self.stop.iterations);
            let found = self.beside(late.jobs, after);
            self.offer(&found);
            if let Some(then) = late.then {
                let t = Instant::now();
                let more = then(&found);
                self.ctx.evaluator.timings.interior += t.elapsed().as_secs_f64();
                self.offer(&more);
            }
        }
        self.iterate(self.stop.iterations);
        RunResult {
            evaluations: self.ctx.evaluator.evaluations,
            timings: self.ctx.evaluator.timings,
            archive: self.ctx.archive,
            iterations: self.done,
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// Runs `jobs` beside the iterations up to `after` (after them on one
    /// thread); their seeds in job order. While a job is left the iterations
    /// run on the calling thread alone: a pool thread waiting inside a step
    /// would otherwise take up a queued job and leave the step to the other
    /// threads for the whole job.
    fn beside(&mut self, jobs: Vec<super::extreme_seeds::Job<'_>>, after: usize) -> Vec<Seeded> {
        let mut found: Vec<(Vec<Seeded>, f64)> = Vec::new();
        found.resize_with(jobs.len(), Default::default);
        let run = |job: super::extreme_seeds::Job<'_>, slot: &mut (Vec<Seeded>, f64)| {
            let t = Instant::now();
            slot.0 = job();
            slot.1 = t.elapsed().as_secs_f64();
        };
        if let Some(pool) = self.ctx.pool {
            let left = AtomicUsize::new(jobs.len());
            rayon::in_place_scope(|scope| {
                for (job, slot) in jobs.into_iter().zip(found.iter_mut()) {
                    let left = &left;
                    scope.spawn(move |_| {
                        run(job, slot);
                        left.fetch_sub(1, Ordering::Release);
                    });
                }
                while self.done < after && !self.stopped() {
                    let alone = left.load(Ordering::Acquire) > 0;
                    self.ctx.pool = if alone { None } else { Some(pool) };
                    self.iterate(self.done + 1);
                }
                self.ctx.pool = Some(pool);
                // The initial population, when no iteration ran above.
                self.iterate(0);
            });
        } else {
            self.iterate(after);
            for (job, slot) in jobs.into_iter().zip(found.iter_mut()) {
                run(job, slot);
            }
        }
        let mut out = Vec::new();
        for (seeds, secs) in found {
            self.ctx.evaluator.timings.extremes += secs;
            out.extend(seeds);
        }
        out
    }

    /// Offers feasible coalitions to the repository (not counted as evaluations).
    fn offer(&mut self, seeds: &[Seeded]) {
        for s in seeds {
            let eval = Evaluation {
                point: self.problem.objectives(&s.members),
                sat_t: 1.0,
                sat_c: 1.0,
                p_feas: 1.0,
                feasible: true,
            };
            self.ctx
                .archive
                .offer_with_teams(&s.members, &eval, &s.teams);
        }
    }

    /// Initializes (once) and steps until `until` iterations are done or the
    /// stopping rule holds.
    fn iterate(&mut self, until: usize) {
        if self.problem.is_empty() {
            return;
        }
        if !self.started {
            self.started = true;
            self.optimizer.initialize(&mut self.ctx);
            self.observer
                .observe(0, self.ctx.evaluator.evaluations, &self.ctx.archive);
        }
        while self.done < until && !self.stopped() {
            self.done += 1;
            self.ctx.iteration = self.done;
            self.optimizer.step(&mut self.ctx);
            self.observer
                .observe(self.done, self.ctx.evaluator.evaluations, &self.ctx.archive);
        }
    }

    /// The stopping rule's evaluation count or wall time is reached.
    fn stopped(&self) -> bool {
        let stop = &self.stop;
        stop.max_evaluations
            .is_some_and(|m| self.ctx.evaluator.evaluations >= m)
            || stop.deadline.is_some_and(|d| self.start.elapsed() >= d)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::extreme_seeds::{fastest, Job};
    use crate::core::generate::generate;
    use crate::core::model::Coverage;
    use crate::core::problem::{filter_robots, FeasibilityWeights, Scratch};
    use crate::core::qmopso::{PsoParams, Qmopso, Variant};

    /// The least time on the front after each iteration.
    #[derive(Default)]
    struct Fastest(Vec<f64>);

    impl Observer for Fastest {
        fn observe(&mut self, _: usize, _: u64, archive: &Archive) {
            let t = archive
                .points()
                .iter()
                .map(|p| p[0])
                .fold(f64::INFINITY, f64::min);
            self.0.push(t);
        }
    }

    /// A late seed (here the exact fastest coalition, which the search does
    /// not find in these iterations) is in the repository from its iteration
    /// on and not before, and the run is the same on one, two and three
    /// threads.
    #[test]
    fn late_seeds_join_after_their_iteration_on_any_threads() {
        let mut s = generate(2000, 3, 4);
        s.task.coverage = Coverage::Task;
        let c = filter_robots(&s.robots, s.task.min_battery);
        let p = Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default());
        let f = fastest(&p, &mut Scratch::default()).expect("feasible");
        let t = p.objectives(&f.members)[0];
        let go = |threads| {
            let mut q = Qmopso::new(
                PsoParams::default(),
                Variant::Scaled(Default::default()),
                30,
                scaled_init(&p),
                [1.0, 1.0, 1.0],
            );
            let seed = f.clone();
            let job: Job<'_> = Box::new(move || vec![seed]);
            let late = Late {
                after: 7,
                jobs: vec![job],
                then: None,
            };
            let mut seen = Fastest::default();
            let r = run_seeded(
                &p,
                &mut q,
                Stop::iterations(12),
                5,
                &mut seen,
                threads,
                Seeds {
                    first: &[],
                    late: Some(late),
                },
            );
            (seen.0, r.archive.points())
        };
        let (seen, front) = go(1);
        assert_eq!(seen.len(), 13);
        assert!(seen[..8].iter().all(|&x| x > t), "{seen:?} vs {t}");
        assert!(seen[8..].iter().all(|&x| x == t), "{seen:?} vs {t}");
        for threads in [2, 3] {
            assert_eq!(
                go(threads),
                (seen.clone(), front.clone()),
                "{threads} threads"
            );
        }
    }
}
