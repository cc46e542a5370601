//! The pool of solver threads.
use log::debug;

use crate::app::{Done, Work};
use crate::ros::start_error::StartError;

/// Runs `work`, a panic caught as an error.
fn run(work: Work) -> Done {
    debug!("{}", work.describe());
    work.run()
}
/// The pool of solver threads, each started once (a thread per request cost
/// a millisecond or more of each answer's latency) and taking jobs from one
/// shared channel: as many run at once as there are threads, and the
/// application layer hands out at most `concurrent_solves` at a time. Results go
/// back on the event loop's channel in the order they end. The threads end
/// when the event loop drops its end of `jobs`.
pub(super) struct Solver {
    jobs: smol::channel::Sender<Work>,
    /// The workers' end of `jobs`, for the threads added later.
    queue: smol::channel::Receiver<Work>,
    /// The workers' end of `results`, and for work that cannot be handed over.
    done: smol::channel::Sender<Done>,
    /// The results, in the order the work ends.
    pub(super) results: smol::channel::Receiver<Done>,
    threads: std::cell::Cell<usize>,
}

impl Solver {
    pub(super) fn start(threads: usize) -> Result<Solver, StartError> {
        let (jobs, queue) = smol::channel::unbounded::<Work>();
        let (done, results) = smol::channel::unbounded::<Done>();
        let s = Solver {
            jobs,
            queue,
            done,
            results,
            threads: std::cell::Cell::new(0),
        };
        s.grow(threads)?;
        Ok(s)
    }

    /// Starts threads until there are `n` (`concurrent_solves` may grow at
    /// run time; extra threads then wait idle).
    pub(super) fn grow(&self, n: usize) -> Result<(), StartError> {
        while self.threads.get() < n {
            let k = self.threads.get();
            let (rx, tx) = (self.queue.clone(), self.done.clone());
            std::thread::Builder::new()
                .name(format!("solver-{k}"))
                .stack_size(64 << 20)
                .spawn(move || {
                    while let Ok(job) = rx.recv_blocking() {
                        // The receiver is gone only when the node shuts down.
                        if tx.send_blocking(run(job)).is_err() {
                            break;
                        }
                    }
                })
                .map_err(|source| StartError::Thread {
                    name: format!("solver thread {k}"),
                    source,
                })?;
            self.threads.set(k + 1);
        }
        Ok(())
    }

    /// Hands `work` to the pool (its result comes back as usual, a failure
    /// too).
    pub(super) fn solve(&self, work: Work) {
        if let Err(e) = self.jobs.try_send(work) {
            let work = e.into_inner();
            let _ = self
                .done
                .try_send(work.failed("the solver threads are gone"));
        }
    }
}
