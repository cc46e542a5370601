pub use crate::ros::params::Params;
