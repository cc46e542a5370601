//! The domain core: problem model, fleet state, optimizers, ranking and metrics.
//!
//! Nothing here knows about ROS. The layout follows argmin's split:
//! - the *problem* ([`problem::Problem`]) evaluates coalitions,
//! - a *solver* ([`optimizer::Optimizer`]) does one iteration at a time,
//! - the *executor* ([`optimizer::run`]) owns the loop, the stopping rule, the
//!   repository and the instrumentation.
pub mod archive;
pub mod enumerate;
pub mod evaluator;
pub mod exact;
pub mod extreme_seeds;
pub mod fleet;
pub mod generate;
pub mod genetic;
pub mod interior;
pub mod metrics;
pub mod model;
pub mod multi_task;
pub mod optimizer;
pub mod pareto;
pub mod polish;
pub mod problem;
pub mod promethee;
pub mod qmopso;
pub mod repair;
pub mod solve;
pub mod teams;
