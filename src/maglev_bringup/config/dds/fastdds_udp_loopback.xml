<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The node processes' Fast DDS defaults (fastdds_profiles.xml) with DDS over UDP on the loopback
  interface only: no shared-memory transport.  maglev_bringup.run.launcher.udp_only() names this file
  with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (with LOCALHOST rmw_fastrtps chooses the
  transports itself, shared memory among them).  The fault campaign runs so: a process killed while
  it creates a shared-memory port leaves the port's semaphore taken, and every later process of the
  host that opens the port waits for it for ever.

  Discovery as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST has it: unicast to the participants of this
  host (initial peers 127.0.0.1, up to 32 participants), nothing sent off the host.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="maglev_udp_loopback_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="maglev_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
