//! Coalition formation for multi-robot task allocation (Mouradian et al.).
//!
//! Two layers:
//! - [`core`]: the domain (problem model, optimizers, ranking, metrics). It knows
//!   nothing of ROS and is tested and benchmarked alone.
//! - [`ros`]: the ROS 2 adapter (messages, QoS, names, parameters, event loop). It is
//!   the only module that imports `ros2-client` or `rustdds`.
pub mod app;
pub mod cli;
pub mod core;
pub mod eval;
pub mod ros;
