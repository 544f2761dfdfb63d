<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on loopback without multicast (notes/dds.md, "Fix B"):
     RustDDS probes 127.0.0.1 on the well-known unicast ports 7410+2i, so
     Cyclone must listen there (ParticipantIndex auto) and send its own SPDP
     by unicast to 127.0.0.1 (Peers). Nothing leaves loopback. -->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
