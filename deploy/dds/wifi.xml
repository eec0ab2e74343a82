<?xml version="1.0" encoding="UTF-8" ?>
<!--
  WiFi profiles: the robot's small computer talks to the laptop over a
  wireless link, where multicast is slow, lossy or filtered by the access
  point. Two variants; both UDPv4 only with 4 MiB socket buffers:

  "rgbd_wifi" (rgbd::dds::kProfileWifi): simple discovery by unicast only.
      Put the addresses of the other hosts in initialPeersList (ROBOT_IP and
      LAPTOP_IP below are placeholders: edit them per deployment), and
      leave the multicast discovery locator out.

  "rgbd_wifi_ds_client" (rgbd::dds::kProfileWifiDiscoveryServer): a client
      of a Fast DDS Discovery Server on the laptop, started with
          fast-discovery-server -i 0 -l LAPTOP_IP -p 11811
      Every process points at that server; discovery traffic then grows
      with the number of participants, not with its square. The prefix
      below is the one `-i 0` gives the server.

  Secured (the way to run over WiFi): deploy/security/make_security.sh
  OUTDIR --robot-ip IP --laptop-ip IP writes OUTDIR/secure_wifi.xml with this
  file's "rgbd_wifi" transports and the profiles rgbd_secure_{agent,
  slam_server,map_server,viewer,planner} (authentication, access control,
  encryption); see deploy/security/README.md.

  Not used by the tests (they must not leave the host).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rgbd_wifi_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rgbd_wifi">
      <rtps>
        <name>rgbd_wifi</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>rgbd_wifi_udp</transport_id>
        </userTransports>
        <builtin>
          <!-- Unicast-only discovery: an empty multicast list. -->
          <metatrafficMulticastLocatorList/>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>ROBOT_IP</address>
              </udpv4>
            </locator>
            <locator>
              <udpv4>
                <address>LAPTOP_IP</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <participant profile_name="rgbd_wifi_ds_client">
      <rtps>
        <name>rgbd_wifi_ds_client</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>rgbd_wifi_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>LAPTOP_IP</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
