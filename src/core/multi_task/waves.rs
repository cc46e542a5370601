//! Generated multi-task scenarios: the fleet of [`generate`] for the seed, and
//! `tasks` tasks drawn by the same generator (task `k` from the seed
//! `seed * 1_000_003 + k + 1`, renamed `t{k}`), so the same arguments give the
//! same file. Priorities (optional) are uniform in `0..levels`, drawn from their
//! own seeded generator; the deadline (optional) is the same for every task.
use super::{MultiScenario, PlanTask};
use crate::core::generate::generate;
use crate::core::optimizer::rng_from_seed;
use rand::Rng;

/// What a generated multi-task scenario holds beyond the single-task generator's
/// arguments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiSpec {
    /// Number of tasks.
    pub tasks: usize,
    /// Priority levels (1: every task priority 0).
    pub levels: u32,
    /// The deadline of every task, seconds.
    pub deadline: Option<f64>,
}

/// A multi-task scenario of `robots` robots (see the module docs).
pub fn generate_multi(robots: usize, seed: u64, demand: u32, spec: MultiSpec) -> MultiScenario {
    let fleet = generate(robots, seed, demand).robots;
    let mut rng = rng_from_seed(seed ^ 0x9e37_79b9_7f4a_7c15);
    let tasks = (0..spec.tasks)
        .map(|k| {
            let task_seed = seed.wrapping_mul(1_000_003).wrapping_add(k as u64 + 1);
            let mut task = generate(0, task_seed, demand).task;
            task.id = format!("t{k}");
            PlanTask {
                task,
                priority: if spec.levels > 1 {
                    rng.gen_range(0..spec.levels)
                } else {
                    0
                },
                deadline: spec.deadline,
            }
        })
        .collect();
    MultiScenario {
        robots: fleet,
        tasks,
    }
}
