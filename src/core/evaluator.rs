//! The evaluator of a run: evaluates coalitions in batches, counts them, and
//! times the evaluation and its feasibility check (the paper's measured parts).
use super::problem::{Evaluation, Problem, Scratch};
use std::time::Instant;

/// Seconds spent in the paper's measured parts of a run.
#[derive(Debug, Default, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Filtering the robots (Algorithm 1 line 3).
    pub filter: f64,
    /// Evaluating coalitions (objectives and feasibility).
    pub evaluate: f64,
    /// The feasibility check inside the evaluation.
    pub feasibility: f64,
    /// Repository / archive updates.
    pub repository: f64,
    /// PROMETHEE II ranking (final selection and global-best selection).
    pub ranking: f64,
    /// Repair and trim steps of the scaled QMOPSO profile (0 elsewhere): the
    /// single-member feasibility checks they make are not counted as evaluations.
    #[serde(default)]
    pub repair: f64,
    /// The single-objective extremes the scaled profile starts from
    /// ([`super::extreme_seeds`]).
    #[serde(default)]
    pub extremes: f64,
    /// The exact count staircases among the scaled profile's seeds
    /// ([`super::interior`]).
    #[serde(default)]
    pub interior: f64,
}

/// Evaluates coalitions, counts them and times the evaluation and the feasibility
/// check inside it. Timing costs three clock reads per batch (a step's
/// coalitions), cheap enough to leave on.
#[derive(Debug, Default, Clone)]
pub struct Evaluator {
    scratch: Scratch,
    /// Coalitions evaluated so far.
    pub evaluations: u64,
    /// Accumulated timings.
    pub timings: Timings,
}

impl Evaluator {
    /// Evaluates a batch of coalitions into `out` (cleared first), in order,
    /// counting each and timing the whole batch with three clock reads: the
    /// objectives of all, then the feasibility of all. Results are those of
    /// [`Problem::evaluate`] one by one.
    pub fn evaluate_batch<'m, I>(&mut self, problem: &Problem, batch: I, out: &mut Vec<Evaluation>)
    where
        I: Iterator<Item = &'m [u32]> + Clone,
    {
        self.evaluate_batch_with(problem, batch.map(|m| (m, false)), out)
    }

    /// [`Evaluator::evaluate_batch`] where a coalition flagged `true` is known to be
    /// feasible (an optimizer built it with a witness, e.g. its sub-task teams):
    /// its feasibility is not checked again.
    pub fn evaluate_batch_with<'m, I>(
        &mut self,
        problem: &Problem,
        batch: I,
        out: &mut Vec<Evaluation>,
    ) where
        I: Iterator<Item = (&'m [u32], bool)> + Clone,
    {
        out.clear();
        let t0 = Instant::now();
        out.extend(batch.clone().map(|(m, _)| Evaluation {
            point: problem.objectives(m),
            sat_t: 0.0,
            sat_c: 0.0,
            p_feas: 0.0,
            feasible: false,
        }));
        let t1 = Instant::now();
        for (e, (m, known)) in out.iter_mut().zip(batch) {
            let (sat_t, sat_c) = if known {
                (1.0, 1.0)
            } else {
                problem.satisfaction(m, &mut self.scratch)
            };
            *e = problem.finish(e.point, sat_t, sat_c, m.is_empty());
            self.evaluations += 1;
        }
        let t2 = Instant::now();
        self.timings.feasibility += (t2 - t1).as_secs_f64();
        self.timings.evaluate += (t2 - t0).as_secs_f64();
    }

    /// Adds evaluations made elsewhere (an optimizer's worker threads) and their
    /// timings.
    pub fn add_counted(&mut self, evaluations: u64, timings: &Timings) {
        self.evaluations += evaluations;
        let t = &mut self.timings;
        t.filter += timings.filter;
        t.evaluate += timings.evaluate;
        t.feasibility += timings.feasibility;
        t.repository += timings.repository;
        t.ranking += timings.ranking;
        t.repair += timings.repair;
        t.extremes += timings.extremes;
    }

    /// Its scratch space, for keeping across evaluators.
    pub fn into_scratch(self) -> Scratch {
        self.scratch
    }

    /// Evaluates without counting or timing (for repair steps that report their own
    /// work separately).
    pub fn scratch(&mut self) -> &mut Scratch {
        &mut self.scratch
    }
}
