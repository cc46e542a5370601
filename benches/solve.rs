//! Criterion benchmarks of the optimizer core (no ROS): a full `solve` (filter,
//! search, ranking) on generated scenarios, population 100, 100 iterations.
//!
//! `cargo bench --bench solve` runs all; `cargo bench --bench solve -- 10000` only
//! the 10,000-robot cases. Every case runs on one thread; the QMOPSO cases also
//! on the machine's cores (`-Nthreads`). Demand grows with the fleet as in the spec
//! (10: D 1, 100: D 2, 1000: D 4, 5000: D 10, 10000: D 20). Every case is in the
//! default coverage `subtasks` (every sub-task staffed by its own team) but
//! `qmopso-scaled-task`, the same solve in the paper's coverage `task`.
use coalition::core::generate::generate;
use coalition::core::model::{Coverage, Scenario};
use coalition::core::solve::{default_threads, solve, Algorithm, Profile, SolverConfig};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;

fn demand(n: usize) -> u32 {
    match n {
        0..=10 => 1,
        11..=100 => 2,
        101..=1000 => 4,
        1001..=5000 => 10,
        _ => 20,
    }
}

fn bench_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    for &n in &[10usize, 100, 1000, 5000, 10000] {
        let sc = generate(n, 1, demand(n));
        let mut task_mode: Scenario = sc.clone();
        task_mode.task.coverage = Coverage::Task;
        let cases = [
            ("qmopso-scaled", Algorithm::Qmopso, Profile::Scaled, true),
            (
                "qmopso-scaled-task",
                Algorithm::Qmopso,
                Profile::Scaled,
                true,
            ),
            (
                "qmopso-scaled-nofilter",
                Algorithm::Qmopso,
                Profile::Scaled,
                false,
            ),
            ("qmopso-paper", Algorithm::Qmopso, Profile::Paper, true),
            (
                "qmopso-paper-nofilter",
                Algorithm::Qmopso,
                Profile::Paper,
                false,
            ),
            ("nsga2-scaled", Algorithm::Nsga2, Profile::Scaled, true),
            ("spea2-scaled", Algorithm::Spea2, Profile::Scaled, true),
            ("nsga2-paper", Algorithm::Nsga2, Profile::Paper, true),
            ("spea2-paper", Algorithm::Spea2, Profile::Paper, true),
        ];
        for (name, algorithm, profile, filter) in cases {
            // Every case on one thread, and QMOPSO also on the machine's cores (its
            // particle updates run in parallel; the front is the same).
            let threads = if algorithm == Algorithm::Qmopso && filter {
                vec![1, default_threads()]
            } else {
                vec![1]
            };
            for t in threads {
                let cfg = SolverConfig {
                    algorithm,
                    profile,
                    filter,
                    threads: t,
                    ..SolverConfig::default()
                };
                let id = if t == 1 {
                    name.to_string()
                } else {
                    format!("{name}-{t}threads")
                };
                let sc = if name.ends_with("-task") {
                    &task_mode
                } else {
                    &sc
                };
                group.bench_with_input(BenchmarkId::new(id, n), sc, |b, sc| {
                    b.iter(|| solve(&sc.robots, &sc.task, &cfg))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench_solve);
criterion_main!(benches);
