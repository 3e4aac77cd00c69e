<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS 0.10 config for the features-over-DDS benchmark: tests/dds/cyclonedds-loopback.xml
     (loopback only, no multicast, unicast discovery to 127.0.0.1) plus a larger socket receive
     buffer. A FeatureFrame of a few MB arrives as a burst of ~1300-byte fragments; with the
     kernel default buffer (rmem_default, 208 KiB) a burst overflows it, the reliable protocol
     repairs the loss only after the next heartbeat, and p99 grows to ~200 ms. `max` asks for up
     to 8 MiB and silently gets what net.core.rmem_max allows (`min` would fail the start). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" />
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1" />
      </Peers>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize max="8MiB" />
    </Internal>
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
