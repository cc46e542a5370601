<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for the Python scenario tests (loaded through
  FASTRTPS_DEFAULT_PROFILES_FILE by launch_scripts/netns_run.sh).
  - Writers send a heartbeat every 100 ms instead of every 3 s, so that a
    reliable reader (the Rust node) that missed the first samples is repaired
    at once and a late transient-local join is quick.
  - 4 MB socket buffers, so that large messages from the node are not lost.
  ROS QoS (reliability, durability, history) still comes from each endpoint.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="coalition_tests_participant" is_default_profile="true">
    <rtps>
      <sendSocketBufferSize>4194304</sendSocketBufferSize>
      <listenSocketBufferSize>4194304</listenSocketBufferSize>
    </rtps>
  </participant>
  <publisher profile_name="coalition_tests_publisher" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
