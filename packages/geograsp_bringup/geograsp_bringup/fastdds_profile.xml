<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile of geograsp's processes: the runner and every node it starts load it
  (FASTRTPS_DEFAULT_PROFILES_FILE), unless the user has named a profile of their own. Everything
  not set here is Fast DDS's default, and rmw_fastrtps still applies each topic's ROS QoS and the
  run's discovery range and peers on top.

  - Participant announcements every 0.25 s (default 3 s). Discovery kept to this machine or to
    named peers has no multicast, and a process that starts after another is often first seen at
    that one's next periodic announcement: the graph connected 3.8 s after start, now about 2 s.
  - Reliable writers' heartbeats every 0.1 s (default 3 s). A stopping node waits up to 0.5 s for
    its subscribers to acknowledge its last messages; a subscriber acknowledges when a heartbeat
    asks, so with the default the wait often ran out, three times over in the cell's process.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="geograsp_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="geograsp_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
