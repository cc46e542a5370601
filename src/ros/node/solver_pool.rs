//! The pool of solver threads.
use log::debug;

use crate::app::Job;
use crate::core::solve::{solve, Outcome};
use crate::ros::start_error::StartError;

/// The message of a panic payload.
fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "solver panicked".to_string()
    }
}

/// A solve's result: the job's ticket and task id, and the outcome.
pub(super) type Solved = (u64, String, Result<Outcome, String>);

/// Solves `job`, catching a panic as an error.
fn run_job(job: Job) -> Solved {
    let Job {
        ticket,
        task_id,
        attempt,
        robots,
        task,
        cfg,
    } = job;
    debug!(
        "task {task_id:?}: solve {} over {} candidates ({} population {} iterations {}, {} thread(s))",
        attempt + 1,
        robots.len(),
        cfg.algorithm,
        cfg.population,
        cfg.iterations,
        cfg.threads
    );
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| solve(&robots, &task, &cfg)))
        .map_err(panic_message);
    (ticket, task_id, r)
}

/// The pool of solver threads, each started once (a thread per request cost
/// a millisecond or more of each answer's latency) and taking jobs from one
/// shared channel: as many run at once as there are threads, and the
/// application layer hands out at most `concurrent_solves` at a time. Results go
/// back on the event loop's channel in the order they end. The threads end
/// when the event loop drops its end of `jobs`.
pub(super) struct Solver {
    jobs: smol::channel::Sender<Job>,
    /// The workers' end of `jobs`, for the threads added later.
    queue: smol::channel::Receiver<Job>,
    /// The workers' end of `results`, and for a job that cannot be handed over.
    done: smol::channel::Sender<Solved>,
    /// The results, in the order the solves end.
    pub(super) results: smol::channel::Receiver<Solved>,
    threads: std::cell::Cell<usize>,
}

impl Solver {
    pub(super) fn start(threads: usize) -> Result<Solver, StartError> {
        let (jobs, queue) = smol::channel::unbounded::<Job>();
        let (done, results) = smol::channel::unbounded::<Solved>();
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
                        if tx.send_blocking(run_job(job)).is_err() {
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

    /// Hands `job` to the pool (its result comes back as usual, a failure
    /// too).
    pub(super) fn solve(&self, job: Job) {
        if let Err(e) = self.jobs.try_send(job) {
            let job = e.into_inner();
            let _ = self.done.try_send((
                job.ticket,
                job.task_id,
                Err("the solver threads are gone".to_string()),
            ));
        }
    }
}
