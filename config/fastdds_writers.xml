<?xml version="1.0" encoding="UTF-8" ?>
<!-- amb_ros: the reliable writers' heartbeat every 0.1 s instead of Fast DDS's 3 s. A reader
     acknowledges what it got when a heartbeat asks, so a node that stops waits at most that
     long for its last messages to be acknowledged (nodes.base.flush), and a lost message is
     sent again that soon. amb-run points FASTRTPS_DEFAULT_PROFILES_FILE here when you chose
     the discovery range yourself but no profile; with no choice at all it uses
     config/fastdds_localhost.xml, which holds the same data_writer profile. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<profiles>
  <data_writer profile_name="amb_ros_writers" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
</dds>
