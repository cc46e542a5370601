//! The ROS 2 adapter: the only module that imports `ros2-client` or `rustdds`.
//!
//! - [`msgs`]: Rust mirrors of `coalition_msgs` (checked against `msg/msg/*.msg`),
//! - [`convert`]: those messages to and from the application layer's types,
//! - [`start_error`]: why the node cannot start,
//! - [`names`]: every topic name, node names and namespaces,
//! - [`qos`]: the QoS of every endpoint,
//! - [`args`]: the ROS command line and environment,
//! - [`param_values`]: the parameters' values as ROS parameter values,
//! - [`participant`]: the DDS participant (domain, localhost-only),
//! - [`backlog`]: the bounded queue of state transitions before the writer,
//! - [`param_descriptors`], [`param_services`]: what `ros2 param describe`
//!   shows, and the six parameter services,
//! - [`marker_msgs`], [`markers`]: the RViz markers and their messages,
//! - [`node`]: endpoints, the publishing thread, the solver pool and the
//!   event loop.
pub mod args;
pub mod backlog;
pub mod convert;
pub mod marker_msgs;
pub mod markers;
pub mod msgs;
pub mod names;
pub mod node;
pub mod param_descriptors;
pub mod param_services;
pub mod param_values;
pub mod participant;
pub mod qos;
pub mod start_error;
