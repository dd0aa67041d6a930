<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS template for a real robot network: copy to /etc/metaroom/cyclonedds.xml, set
     dds.config_file to it, and adapt the interface and peers. The robot and the site server must
     use the same domain id (dds.domain_id) and compatible settings. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <!-- The robot's network interface (e.g. eth0, wlan0, or an address like 192.168.1.10). -->
        <NetworkInterface name="eth0" multicast="default"/>
      </Interfaces>
      <!-- Wi-Fi multicast is often unreliable: "spdp" uses multicast only for discovery. -->
      <AllowMulticast>spdp</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <FragmentSize>64000B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <!-- Without multicast, list every peer (robot and server) explicitly:
      <Peers>
        <Peer address="192.168.1.10"/>
        <Peer address="192.168.1.20"/>
      </Peers>
      -->
    </Discovery>
    <Internal>
      <!-- Larger than 4 MiB needs net.core.rmem_max raised (sysctl) on that machine. -->
      <SocketReceiveBufferSize min="default" max="8MiB"/>
      <Watermarks>
        <WhcHigh>8MiB</WhcHigh>
      </Watermarks>
    </Internal>
    <!-- DDS Security (authentication, access control, encryption) is shipped with Cyclone DDS:
         add a <Security> section with the governance/permissions documents for a shared network. -->
  </Domain>
</CycloneDDS>
