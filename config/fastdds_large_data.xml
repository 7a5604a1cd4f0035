<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS (2.14) profile for impetus_ros's big messages: a 1M-point PointCloud2 is 16 MB, a
     1M-pose PoseArray 56 MB. Selected by FASTRTPS_DEFAULT_PROFILES_FILE (the launch file sets it
     for sim_node); subscribers on the same machine should use it too.
     Same host: shared memory with a segment that holds several whole messages, so a sample never
     falls back to UDP fragments. Other hosts: UDPv4 with 64 KB datagrams and big socket buffers. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>impetus_shm</transport_id>
        <type>SHM</type>
        <segment_size>268435456</segment_size>  <!-- 256 MB: ~4 messages of 56 MB -->
        <port_queue_capacity>512</port_queue_capacity>
        <maxMessageSize>268435456</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>impetus_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>33554432</sendBufferSize>
        <receiveBufferSize>33554432</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="impetus_large_data" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>impetus_shm</transport_id>
          <transport_id>impetus_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
