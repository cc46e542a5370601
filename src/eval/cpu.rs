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

    /// The clock counts the calling thread's own work only: a thread blocked
    /// while another does the work uses less CPU than the worker, whatever
    /// the machine's load (a blocked thread runs no code).
    #[test]
    fn counts_work_and_not_waiting() {
        let (worked, waited) = timed(|| {
            std::thread::spawn(|| {
                timed(|| {
                    (0..20_000_000u64)
                        .fold(0u64, |a, x| a.wrapping_add(std::hint::black_box(x) * x))
                })
            })
            .join()
            .expect("worker")
        });
        let (sum, busy) = worked;
        assert!(sum > 0);
        let (busy, waited) = (busy.expect("thread clock"), waited.expect("thread clock"));
        assert!(busy > 0.0, "the busy loop took {busy} s of CPU");
        assert!(
            waited < busy,
            "waiting took {waited} s of CPU, the work {busy} s"
        );
    }
}
