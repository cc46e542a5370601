//! The DDS participant and the ros2-client context, built from the ROS
//! environment (ros2-client alone would use domain 0 and every interface).
use std::net::{IpAddr, Ipv4Addr};

use ros2_client::Context;
use rustdds::DomainParticipantBuilder;

use super::args::RosEnv;
use super::start_error::StartError;

/// Builds the participant on `ROS_DOMAIN_ID`; when the environment asks for
/// localhost only, discovery and data use the loopback interface alone.
pub fn context(env: &RosEnv) -> Result<Context, StartError> {
    let mut builder = DomainParticipantBuilder::new(env.domain_id);
    if env.localhost_only() {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let doing = format!("create the DDS participant on domain {}", env.domain_id);
    let participant = builder
        .build()
        .map_err(|e| StartError::middleware(doing)(&format!("{e:?}")))?;
    Context::from_domain_participant(participant)
        .map_err(|e| StartError::middleware("create the ROS context")(&format!("{e:?}")))
}
