//! Criterion benchmarks of the fleet state at 10,000 robots (no ROS): one round of
//! battery and pose updates for every robot (20,000 messages), and the candidate
//! list the application layer builds before each solve.
//!
//! `cargo bench --bench fleet`.
use coalition::core::fleet::{Capabilities, Fleet};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

const ROBOTS: usize = 10_000;

/// `ROBOTS` fully known robots `r0..`, battery 0.9, heard at t = 0.
fn fleet() -> Fleet {
    let mut f = Fleet::new(5.0);
    for i in 0..ROBOTS {
        let id = format!("r{i}");
        let caps = Capabilities {
            robot_id: id.clone(),
            sensing: vec![1.0, 0.0, 2.0],
            actuating: vec![0.0, 1.0, 1.0],
            speed: 1.5,
            cost: 3.0,
        };
        f.update_capabilities(caps, 0.0)
            .expect("valid capabilities");
        f.update_battery(id.clone(), 0.9, 0.0)
            .expect("valid battery");
        f.update_pose(id, [i as f64, 0.0, 0.0], 0.0)
            .expect("valid pose");
    }
    f
}

fn bench_fleet(c: &mut Criterion) {
    let mut group = c.benchmark_group("fleet");
    group.sample_size(20);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    let ids: Vec<String> = (0..ROBOTS).map(|i| format!("r{i}")).collect();
    let mut f = fleet();
    let mut t = 1.0;
    group.bench_function("battery_and_pose_updates/10000", |b| {
        b.iter(|| {
            t += 0.001;
            for id in &ids {
                f.update_battery(id.clone(), 0.8, t).expect("valid battery");
                f.update_pose(id.clone(), [1.0, 2.0, 0.0], t)
                    .expect("valid pose");
            }
        })
    });
    let mut f = fleet();
    group.bench_function("candidates/10000", |b| {
        b.iter(|| black_box(f.candidates(0.4, 1.0)))
    });
    group.finish();
}

criterion_group!(benches, bench_fleet);
criterion_main!(benches);
