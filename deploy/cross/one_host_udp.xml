<?xml version="1.0" encoding="UTF-8" ?>
<!--
  One-host profile without shared memory, for an emulated arm64 process
  (qemu-aarch64) talking to native ones: ../dds/one_host.xml with its SHM
  transport left out. Fast DDS's shared-memory segments hold in-memory
  structures laid out by each process's own ABI: with one_host.xml the
  emulated arm64 agent aborts at start in a Boost.Interprocess alignment
  assertion on the native server's segments. Everything goes over UDPv4 on
  127.0.0.1 instead. Nothing leaves the host. See README.md here.

  Participant profile: "rgbd_one_host_udp".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rgbd_one_host_udp_lo_only</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>16</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rgbd_one_host_udp">
      <rtps>
        <name>rgbd_one_host_udp</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>rgbd_one_host_udp_lo_only</transport_id>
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
