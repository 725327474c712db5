<?xml version="1.0" encoding="UTF-8" ?>
<!-- The tuner's own process when you name no Fast DDS profile: Fast DDS's built-in transports
     (UDPv4 on every interface, shared memory) with a 64 MB shared-memory segment, so the
     clouds it replays into a node on this host go through shared memory. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>lidartune_shm</transport_id>
      <type>SHM</type>
      <segment_size>67108864</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>lidartune_udp</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>8388608</sendBufferSize>
      <receiveBufferSize>8388608</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="lidartune_shm" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>lidartune_shm</transport_id>
        <transport_id>lidartune_udp</transport_id>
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
