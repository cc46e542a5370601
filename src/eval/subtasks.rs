//! The quality benchmark in coverage `subtasks`: the six configurations on
//! scenarios whose feasibility includes staffing every sub-task with its own
//! team, with hypervolume and error ratio against the union of the six fronts
//! and, where the exact method finishes within its limit (tried up to the
//! exact experiment's sizes), against the exact front.
use super::experiment_plan::Plan;
use super::experiments::{generate_in, problem_of, proven_front, union_fronts, Case, Progress};
use super::raw::RawData;
use crate::core::model::Coverage;

/// The experiment name of the subtasks-mode quality runs and metrics.
pub const EXPERIMENT: &str = "quality-subtasks";

/// Runs the benchmark over `plan.subtasks_sizes` and the plan's seeds.
pub fn quality(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    let exact_up_to = plan.exact.sizes.iter().map(|s| s.robots).max().unwrap_or(0);
    for &size in &plan.subtasks_sizes {
        for &seed in &plan.seeds {
            let scenario = generate_in(Coverage::Subtasks, size.robots, seed, size.demand);
            let case = Case {
                experiment: EXPERIMENT,
                size,
                seed,
            };
            let fronts = union_fronts(plan, raw, progress, case, &scenario);
            // The exact reference only up to the exact experiment's sizes: in
            // this mode the programs carry a variable per robot and sub-task,
            // and larger fleets would only run into the limit.
            if size.robots > exact_up_to {
                continue;
            }
            let problem = problem_of(&scenario);
            if let Ok(f) = proven_front(&problem, plan.exact.limit_seconds) {
                fronts.metrics(raw, case, "exact", Some(&f.points()), false);
            }
        }
    }
}
