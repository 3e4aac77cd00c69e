<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS 0.10 config for tests, CI and benchmarks: loopback only. Binds to `lo`,
     multicast off, discovery by unicast to 127.0.0.1 (SPDP is sent to the ports of participant
     indices 0..MaxAutoParticipantIndex), so no DDS traffic leaves the machine. -->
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
    <Tracing>
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
