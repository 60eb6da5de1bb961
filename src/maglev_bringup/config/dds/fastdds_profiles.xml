<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults for the node processes that maglev run starts (FASTRTPS_DEFAULT_PROFILES_FILE,
  unless the environment already names a profiles file).

  Reliable writers send a heartbeat every 100 ms instead of Fast DDS's default 3 s.  A reader
  acknowledges what it holds in answer to a heartbeat, so a node that waits at shutdown until its
  readers hold everything it published (Publisher.wait_for_all_acked) waited up to 3 s for the next
  one after its last message; with 100 ms the shutdown of a composed run takes ~0.1 s instead of
  ~2.4 s (BENCHMARKS.md), and the lockstep loop's speed is unchanged.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="maglev_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
