<?xml version="1.0" encoding="UTF-8" ?>
<!-- Loopback-only Fast DDS profile used by every process lidartune_ros starts.
     UDP is restricted to 127.0.0.1; large clouds go through a 64 MB shared-memory segment. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>lidartune_shm</transport_id>
      <type>SHM</type>
      <segment_size>67108864</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>lidartune_udp_loopback</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>8388608</sendBufferSize>
      <receiveBufferSize>8388608</receiveBufferSize>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="lidartune_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>lidartune_shm</transport_id>
        <transport_id>lidartune_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <!-- A participant announces itself every 250 ms instead of Fast DDS's 3 s: a node
           started after this one finds it within one period (a node's services answered
           3.5 s after its start with 3 s, 1.0-1.3 s with 250 ms; benchmarks/node_startup.py) -->
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
