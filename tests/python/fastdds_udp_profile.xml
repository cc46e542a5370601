<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the rclpy processes of the multi-host tests (each host a
  network namespace of its own, tests/python/harness/hosts.py; loaded through
  FASTRTPS_DEFAULT_PROFILES_FILE by Hosts.env(rclpy=True)).
  The settings of fastdds_profile.xml, and one UDPv4 transport only
  (useBuiltinTransports false): Fast DDS's built-in transports include shared
  memory, which works across network namespaces on one machine, so two hosts
  would still talk with their link cut and the test would prove nothing.
  - Writers send a heartbeat every 100 ms instead of every 3 s.
  - 4 MB socket buffers, so that large messages from the node are not lost.
  ROS QoS (reliability, durability, history) still comes from each endpoint.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>coalition_udpv4</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="coalition_hosts_participant" is_default_profile="true">
    <rtps>
      <sendSocketBufferSize>4194304</sendSocketBufferSize>
      <listenSocketBufferSize>4194304</listenSocketBufferSize>
      <userTransports>
        <transport_id>coalition_udpv4</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <publisher profile_name="coalition_hosts_publisher" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </publisher>
</profiles>
