//! The quality benchmark in coverage `subtasks`: the six configurations on
//! scenarios whose feasibility includes staffing every sub-task with its own
//! team, with hypervolume and error ratio against the union of the six fronts
//! and, where the exact method gives a finished front in this mode, against it.
use super::experiments::{generate_in, problem_of, run_all, Progress};
use super::plan::Plan;
use super::raw::RawData;
use crate::core::exact::{exact_front, ExactLimits};
use crate::core::model::Coverage;
use std::time::Duration;

/// The experiment name of the subtasks-mode quality runs and metrics.
pub const EXPERIMENT: &str = "quality-subtasks";

/// Runs the benchmark over `plan.subtasks_sizes` and the plan's seeds.
pub fn quality(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    for &size in &plan.subtasks_sizes {
        for &seed in &plan.seeds {
            let scenario = generate_in(Coverage::Subtasks, size.robots, seed, size.demand);
            let fronts = run_all(
                raw,
                progress,
                EXPERIMENT,
                &scenario,
                size,
                seed,
                plan.population,
                plan.iterations,
                None,
            );
            fronts.metrics(raw, EXPERIMENT, size, seed, "union", None, false);
            let problem = problem_of(&scenario);
            let limits = ExactLimits::time(Duration::from_secs_f64(plan.exact.limit_seconds));
            // The exact programs model coverage `task` only today: they refuse
            // this mode, and then the union is the only reference.
            if let Ok(f) = exact_front(&problem, &limits) {
                if f.optimal {
                    let pts = f.points();
                    fronts.metrics(raw, EXPERIMENT, size, seed, "exact", Some(&pts), false);
                }
            }
        }
    }
}
