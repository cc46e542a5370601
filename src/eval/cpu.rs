//! CPU time of the calling thread, for the timing experiments.
//!
//! The evaluation runs every algorithm on one thread, so the CPU time that
//! thread spends in a solve is the solve's whole work, without the time it waited
//! while another process held its core. It does not remove the spread of a
//! shared machine whose cores themselves slow down for stretches of runs
//! (`results/README.md`); the claims' paired comparisons ([`super::claims`]) cope
//! with that.

/// CPU seconds the calling thread has used so far (`CLOCK_THREAD_CPUTIME_ID`),
/// or `None` where the clock cannot be read.
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a pointer to a live,
    // properly aligned local and keeps no reference to it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// Runs `f` and returns its result with the CPU seconds the calling thread spent
/// in it (`None` where the clock cannot be read).
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, Option<f64>) {
    let before = thread_cpu_seconds();
    let out = f();
    let spent = before
        .zip(thread_cpu_seconds())
        .map(|(a, b)| (b - a).max(0.0));
    (out, spent)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_work_and_not_sleep() {
        let (_, slept) = timed(|| std::thread::sleep(std::time::Duration::from_millis(50)));
        let (sum, busy) = timed(|| {
            (0..20_000_000u64).fold(0u64, |a, x| a.wrapping_add(std::hint::black_box(x) * x))
        });
        assert!(sum > 0);
        let (slept, busy) = (slept.expect("thread clock"), busy.expect("thread clock"));
        // A sleeping thread uses (almost) no CPU; a busy one uses some.
        assert!(busy > 0.0, "busy loop took {busy} s of CPU");
        assert!(slept < 0.025, "a 50 ms sleep took {slept} s of CPU");
    }
}
