//! The node's application layer: what the node does and how it is configured, without ROS.
pub mod params;
