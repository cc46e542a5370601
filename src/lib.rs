//! Coalition formation for multi-robot task allocation (Mouradian et al.).
//!
//! Three layers, each using only the ones before it:
//! - [`core`]: the domain (problem model, fleet state, optimizers, ranking,
//!   metrics). It knows nothing of ROS and is tested and benchmarked alone.
//! - [`app`]: the node's application logic (queue, idempotence, solves and
//!   commits, repair, journal) on domain types, tested without DDS.
//! - [`ros`]: the ROS 2 adapter (messages, QoS, names, parameters, event loop). It is
//!   the only module that imports `ros2-client` or `rustdds`.
//!
//! [`eval`] and [`cli`] (the evaluation and the `coalition` command line) use
//! the core only.
pub mod app;
pub mod cli;
pub mod core;
pub mod eval;
pub mod ros;
