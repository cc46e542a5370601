//! The executor: owns the loop, the stopping rule, the repository and the
//! instrumentation; optimizers only implement one step (argmin's split).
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
        }
    }

    /// Evaluates a coalition (counted and timed).
    pub fn evaluate(&mut self, members: &[u32]) -> Evaluation {
        self.evaluator.evaluate(self.problem, members)
    }

    /// Offers an evaluated coalition to the repository (timed).
    pub fn offer(&mut self, members: &[u32], eval: &Evaluation) -> bool {
        let t = Instant::now();
        let added = self.archive.offer(members, eval);
        self.evaluator.timings.repository += t.elapsed().as_secs_f64();
        added
    }

    /// Adds `secs` to the ranking timing.
    pub fn add_ranking_time(&mut self, secs: f64) {
        self.evaluator.timings.ranking += secs;
    }
}

/// One optimizer: it initializes its population and then does one iteration at a
/// time; the executor calls it and decides when to stop.
pub trait Optimizer {
    /// Short name (`qmopso`, `nsga2`, `spea2`).
    fn name(&self) -> &'static str;
    /// Creates and evaluates the initial population (iteration 0).
    fn initialize(&mut self, ctx: &mut Ctx<'_>);
    /// One iteration: new positions, evaluation, memory and repository updates.
    fn step(&mut self, ctx: &mut Ctx<'_>);
}

/// Watches a run after every iteration (for convergence plots and progress).
pub trait Observer {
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

/// Runs an optimizer until the stopping rule holds.
pub fn run(
    problem: &Problem,
    optimizer: &mut dyn Optimizer,
    stop: Stop,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    let start = Instant::now();
    let mut ctx = Ctx::new(problem, seed);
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
