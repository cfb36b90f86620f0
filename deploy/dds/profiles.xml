<?xml version="1.0" encoding="UTF-8" ?>
<!--
  ATENA Fast DDS profiles, loaded by every process at start (common/dds/node.cc): from
  the file given by - -dds-profiles, else $ATENA_DDS_PROFILES, else this file next to the sources.

  Participants
    atena_loopback (default)  shared memory + UDPv4 bound to 127.0.0.1 only; builtin transports off,
                              so no packet leaves the machine (discovery included).
    atena_multihost           UDPv4 on every interface + shared memory between local processes,
                              discovery through a Fast DDS discovery server (`fastdds discovery`);
                              the server address comes from - -discovery-server host:port.

  Shared-memory segments are 32 MiB: the largest sample is a Weights message of ~1.8 MB (the whole
  policy when ATENA adapts group "all"); with Fast DDS's default 512 KiB segments, throughput and
  latency collapse for samples that size (measured: 8-32 MiB segments move 64 KiB samples at
  ~226 MB/s, median 0.33 ms), and the warning about it is hidden at the default log level.

  Endpoints (one writer and one reader profile per topic; see idl/atena.idl)
    trajectory, label, ack, label_ack
                             RELIABLE + KEEP_ALL with explicit limits (64 instances = agents or
                             labelers; 256 trajectories / 1024 labels or acks each, unacknowledged):
                             nothing is dropped while the writer lives; a full writer history
                             blocks write() up to 1 s, and the caller retries. Heartbeats every
                             50 ms so that acknowledgements free the histories quickly.
    weights                  RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per model: a late agent gets
                             the current weights.
    label_request            RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per (learner, slot): each slot's
                             latest state (open, or closed once answered or timed out), so a console
                             that starts late sees the pending queue. Slots are reused, so instances
                             are bounded by the peak number of requests open at once.
    status                   RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per process.
  Samples have unbounded sequences, so histories use DYNAMIC_REUSABLE memory (preallocating the
  generated types' nominal maximum would reserve megabytes per slot).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>atena_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>atena_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- lo has no multicast: discovery probes these many participant ports on 127.0.0.1 -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>atena_udp_any</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="atena_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>atena_shm</transport_id>
          <transport_id>atena_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="atena_multihost">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>atena_shm</transport_id>
          <transport_id>atena_udp_any</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- trajectory: agent → learner -->
    <data_writer profile_name="atena_trajectory_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <!-- Readers acknowledge on heartbeats: at Fast DDS's default 3 s a KEEP_ALL history fills
             with samples already delivered but not yet acknowledged, and write() blocks. -->
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_trajectory_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>256</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- label: consoles / scripted oracle → learner -->
    <data_writer profile_name="atena_label_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <!-- Readers acknowledge on heartbeats: at Fast DDS's default 3 s a KEEP_ALL history fills
             with samples already delivered but not yet acknowledged, and write() blocks. -->
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_label_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- label_ack: learner → consoles / scripted oracle (a label is durable) -->
    <data_writer profile_name="atena_label_ack_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <!-- Readers acknowledge on heartbeats: at Fast DDS's default 3 s a KEEP_ALL history fills
             with samples already delivered but not yet acknowledged, and write() blocks. -->
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_label_ack_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- ack: learner → agents -->
    <data_writer profile_name="atena_ack_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <!-- Readers acknowledge on heartbeats: at Fast DDS's default 3 s a KEEP_ALL history fills
             with samples already delivered but not yet acknowledged, and write() blocks. -->
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_ack_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- weights: learner → agents -->
    <data_writer profile_name="atena_weights_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>64</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <!-- A lost fragment of a Weights sample is repaired on the next heartbeat. -->
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_weights_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>64</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- label_request: learner → consoles / scripted oracle -->
    <data_writer profile_name="atena_label_request_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_label_request_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>0</max_samples>
          <max_instances>0</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- status: every process -->
    <data_writer profile_name="atena_status_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_status_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>256</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
  </profiles>
  <!-- Same-process endpoints go through the transports too, so in-process tests exercise the path
       the deployment uses. -->
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
</dds>
