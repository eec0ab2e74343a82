<?xml version="1.0" encoding="UTF-8" ?>
<!--
  One-host profile: every process of the pipeline (and every test) on this
  machine. Nothing leaves the host:
  - shared memory carries the data between processes (segment 16 MiB: the
    default 512 KiB segment throttled 1.5 MB frames to ~280 MB/s and 12 ms,
    8-32 MiB gave 600-920 MB/s and 0.9 ms, see ../shared/STACK.md);
  - UDPv4 bound to 127.0.0.1 only (interfaceWhiteList) carries discovery
    and is the fallback; 4 MiB socket buffers (this machine's rmem_max);
  - the built-in transports are off, so no default UDP on every interface;
  - discovery goes to the initial peers on 127.0.0.1 (unicast), because
    multicast does not work on the loopback interface.

  Participant profile: "rgbd_one_host" (rgbd::dds::kProfileOneHost). The
  domain id in the profile is overridden by the one the process passes.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rgbd_one_host_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <!-- Messages a listening port holds; one more from a sender is
             dropped and left to reliable repair (default 512). A planner
             process starved of CPU for tens of ms while map/reply carries
             ~9000 messages/s (replies, gaps, heartbeats) gets near 512. -->
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>rgbd_one_host_udp_lo</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <!-- Discovery probes this many participant ports per initial peer:
             room for agent, server, map server, viewers and tools. -->
        <maxInitialPeersRange>16</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rgbd_one_host">
      <rtps>
        <name>rgbd_one_host</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>rgbd_one_host_shm</transport_id>
          <transport_id>rgbd_one_host_udp_lo</transport_id>
        </userTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
