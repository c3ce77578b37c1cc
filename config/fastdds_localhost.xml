<?xml version="1.0" encoding="UTF-8" ?>
<!-- amb_ros: Fast DDS on this machine only. amb-run points FASTRTPS_DEFAULT_PROFILES_FILE here
     unless you set a profile or a discovery range yourself: UDP bound to 127.0.0.1 plus shared
     memory, so no socket listens on a public interface; and the writers' heartbeat of
     config/fastdds_writers.xml (the same data_writer profile). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<profiles>
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>amb_ros_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>amb_ros_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="amb_ros_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>amb_ros_loopback</transport_id>
        <transport_id>amb_ros_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="amb_ros_writers" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
</dds>
