<?xml version="1.0" encoding="UTF-8" ?>
<!--
  ATENA Fast DDS profiles, loaded by every process at start (common/dds/node.cc): from
  the file given by - -dds-profiles, else $ATENA_DDS_PROFILES, else this file next to the sources.
  Measured with deploy/loss-test.sh (two network namespaces, netem-nfq loss and delay) and
  tests/system/dds_loss_test.cc (Fast DDS's lossy test transport).

  Participants
    atena_loopback (default)  UDPv4 bound to 127.0.0.1 only; builtin transports off, so no packet
                              leaves the machine (discovery included).
    atena_multihost           UDPv4 on every interface, discovery through a Fast DDS discovery
                              server (`fastdds discovery`); the server address comes from
                              - -discovery-server host:port.
  No shared memory. Fast DDS 2.9's shared-memory transport does not survive kill -9 of a peer: the
  dead process's port is left "not ok", the restarted process (same participant id, same port) is
  matched but never receives, and long runs stalled (the kill -9 soak, deploy/soak.sh; upstream
  eProsima/Fast-DDS#5469, #4728). Cost, measured with deploy/bench-service.sh 100 on an idle
  machine, shared memory → UDP only: see the README's Faults section. To trade that safety for
  speed, copy this file, add <transport_id>atena_shm</transport_id> (defined below) to the
  participant's userTransports, and pass it with - -dds-profiles.
    atena_discovery_server    for `fastdds discovery -i 0 -l IP -p PORT -x atena_discovery_server@FILE`
                              (deploy/multihost-netns.sh, deploy/loss-test.sh): the multi-host UDP
                              transport, so the server too sends no datagram its clients cannot take.

  Datagram size (maxMessageSize). Fast DDS 2.9 takes the smallest maxMessageSize of a participant's
  transports as the size of every RTPS message it sends (shared memory included), splits larger
  samples into DATA_FRAG fragments of that size and repairs each fragment on its own; a UDP
  socket's receive buffer is also that large (a longer datagram is cut).
    multi-host 1400 bytes: one datagram per Ethernet frame (1500 MTU - 20 IP - 8 UDP = 1472), with
      room for a tunnel or PPPoE header. With the UDP default (65500) a 1.8 MB Weights sample went
      out as ~64 KB datagrams that IP splits into ~45 fragments each; losing any fragment loses the
      datagram, so at 2-20 % loss almost nothing arrived (5 episodes in 300 s at 20 % + 50 ms).
      Measured at 20 % loss + 50 ms each way, 30 sync episodes: 1200 B 48.4 s, 1400 B 45.8 s,
      1472 B 42.8 s (0 IP fragments in each; heartbeats at 50 ms). With this file, 100 sync
      episodes: fault-free 8.6 s, 50 ms delay 21.7 s, 20 % loss + 50 ms 113.8 s, 2 % loss 17.8 s,
      all with predictions equal to the fault-free run's. A path with a smaller MTU (WireGuard
      1420 → 1392) needs a smaller value here.
    loopback 32768 bytes: lo has a 64 KiB MTU, so nothing is fragmented; the cost of small messages
      is per-message work, and the value also sizes shared-memory messages. Measured in one
      process (two participants, 1.8 MB Weights write→take median; 300 × 60 KB trajectories):
      1400 B 86 ms / 39 MB/s, 8192 B 12 ms / 150-250 MB/s, 16384-65000 B 3-6 ms / 260-580 MB/s
      (no difference above the noise of a loaded 2-core machine). 65000 B once let a full socket
      drop 21 whole 64 KB datagrams; 32 KB halves what each such drop costs to repair.
  UDP socket buffers 4 MiB (net.core.rmem_max/wmem_max cap them; 4 MiB on Debian 12): a 1.8 MB
  sample arrives as ~1,300 datagrams in a burst, far more than the 208 KiB default receive buffer
  holds while the receive thread catches up. Measured, 30 fault-free sync episodes between
  namespaces: default buffers 25,486 datagrams dropped by full sockets (111 MB sent), 4 MiB none
  (69 MB).
  Shared-memory segments (atena_shm, opt-in, see above) are 32 MiB: the largest sample is a Weights message of ~1.8 MB (the whole
  policy when ATENA adapts group "all"); with Fast DDS's default 512 KiB segments, throughput and
  latency collapse for samples that size (measured: 8-32 MiB segments move 64 KiB samples at
  ~226 MB/s, median 0.33 ms), and the warning about it is hidden at the default log level.

  Discovery. initialAnnouncements 10 at 50 ms (default 5 at 100 ms): a participant's first
  announcement lost on a lossy link is followed by another 50 ms later. leaseAnnouncement 500 ms
  (default 3 s): Fast DDS 2.9 sends its first announcement before its receivers are registered,
  and a peer that answers within a few milliseconds is not heard again until that peer's next
  periodic announcement; more initial announcements do not help, since a peer answers
  a participant it already knows with nothing (PDPListener in 2.9.1). Measured, 15 joins of a participant to a running
  one on loopback, time to match: default 130-2870 ms (6 of 15 over 1.6 s), 20 at 50 ms alike
  (65-3130 ms), leaseAnnouncement 500 ms 64-867 ms. Cost: ~69 KB/s of loopback traffic per idle
  participant instead of ~10 KB/s (its announcement goes to the 32 probed ports).

  Endpoints (one writer and one reader profile per topic; see idl/atena.idl)
    trajectory, label        RELIABLE + KEEP_ALL with explicit limits (64 instances = agents or
                             labelers; 256 trajectories / 1024 labels each, unacknowledged):
                             nothing is dropped while the writer lives; a full writer history
                             blocks write() up to 1 s, and the caller retries. Only the agent's
                             sender thread / the console writes these, never navigation.
    ack, label_ack           RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 256 per agent / labeler. Transient:
                             a reader that matches the learner's writer late (the learner restarted
                             and answered a resend at once; a partition outlived the lease) still
                             gets the recent answers — volatile ones written before the match were
                             simply never delivered (seen in kill_restart_test: a final ack lost
                             after a restart left a sync agent waiting out its timeout).
                             KEEP_LAST: the learner's one worker
                             must never wait for a reader. With KEEP_ALL every reader of the topic
                             (all agents read all acks) must acknowledge a sample before it leaves
                             the history, so one stopped agent or console (SIGSTOP, a hung
                             terminal) filled it and then blocked the learner 1 s per write, for
                             everyone, until its lease expired. An ack can now be replaced only
                             after 256 newer ones for the same agent/labeler went unacknowledged
                             by some reader; both are idempotent answers to resends (an agent
                             resends what stays unacknowledged, a console resends its label).
                             The depth is memory: KEEP_LAST keeps that many per instance even
                             when all are acknowledged. Measured (deploy/memory-soak.sh, 12,000
                             episodes, 4 agents, 2 labelers): depth 1024 took the learner from
                             33 to 46 MB of heap before it levelled off.
    weights                  RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 8 per model: a Weights set travels
                             as up to 8 parts of ~256 KiB (common/dds/weights_parts.h: Fast DDS 2.9
                             repairs at most 256 missing fragments of one sample per round trip),
                             and a late agent gets the last complete set. The reader keeps ALL (32
                             per model): a model's instance is shared with any writer that names it,
                             and a peer's parts replaced the learner's in a KEEP_LAST 8 reader before
                             the agent took them (a set lost, a sync agent waiting 120 s, in the
                             hostile-participant test, tests/system/hostile_process_test.cc).
                             Full, it refuses and the writer repairs; the agent's pump
                             (common/service/reader_pump.h) takes parts as they arrive.
    label_request            RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per (learner, slot): each slot's
                             latest state (open, or closed once answered or timed out), so a console
                             that starts late sees the pending queue. Slots are reused, so instances
                             are bounded by the peak number of requests open at once.
    status                   RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per process.
    house_memory             RELIABLE + TRANSIENT_LOCAL + KEEP_LAST 1 per (scan, writer): each writer's
                             whole state of each building, so an agent that joins late gets all of
                             them from the writers' histories. An agent's writer holds one instance
                             per building it has seen (MemoryBounds.max_buildings, 256 by default,
                             4096 here for room); a reader one per (building, writer) up to 4096,
                             beyond which the history refuses (rejected/house_memory/resource_limit)
                             and the writer sends it again. A state is at most 16 MiB (see
                             common/dds/convert.h; a real building's ~0.1-7 MB).
  Every writer heartbeats every 20 ms (default 3 s). A reader asks for what it misses only when a
  heartbeat comes, so at 3 s each lost datagram stalls its sample for seconds, and a KEEP_ALL
  history fills with samples delivered but not yet acknowledged. Fast DDS sends periodic
  heartbeats only while some sample is unacknowledged, so an idle writer sends none. Measured at
  20 % loss + 50 ms, 30 sync episodes: 50 ms 45.8 s and 136 MB, 20 ms 36.7-38.4 s and 172-174 MB,
  10 ms 35.6 s and 183 MB; nackSupressionDuration 50 ms and a zero heartbeatResponseDelay on the
  readers changed nothing but the bytes (+35 % for the latter), so the readers keep the defaults.
  Large samples on a lossy link. A reader asks for the fragments it misses with one NACK_FRAG per
  sample per heartbeat it answers, and a NACK_FRAG names at most 256 fragments counted from the
  lowest one missing (FragmentNumberSet_t). A 1.8 MB Weights sample is 1,498 fragments of 1,224
  bytes (1400-byte datagrams), so its repair walks through six 256-fragment windows, one per
  ~130-150 ms at 50 ms each way (NACK_FRAG bases 4, 263, 511, 798, 1061, 1384 in one sample), and
  each fragment lost in the current window is resent 6-11 times meanwhile (3,500 datagrams for
  1,498). Measured with deploy/netdiag (per-packet RTPS logs of the emulator), UDP only, 20 % loss +
  50 ms, 30 sync episodes, 37.5-41.2 s: per episode Weights 900 ms, trajectory (13 KB, 11
  fragments) 190-200 ms, learner 13 ms. No setting here moves the Weights time: heartbeat 10 ms
  38.2 s; nackSupressionDuration 50 ms 38.5 s; zero nackResponseDelay and heartbeatResponseDelay
  39.4 s with 1 GB sent and 83,553 datagrams dropped by full sockets; maxMessageSize 1472 37.7 s,
  2944 (two IP fragments per datagram) 14 episodes in 200 s; an asynchronous Weights writer paced
  at 40 MB/s (throughputController) 50.6 s against 41.2 s. The emulator dropped nothing beyond
  its 20 % (loss-test.sh qdrop 0, rcvbuf 0). Fewer fragments per sample do move it
  (deploy/netdiag/fragment-bench.sh, 1.8 MB write -> ack at 20 % + 50 ms, this QoS): one sample
  979 ms, six samples of <= 256 fragments 337-362 ms (one NACK_FRAG each, repaired in parallel),
  one 705 KB sample (what lossless compression would leave) 537 ms. So Weights should travel as
  samples of at most 256 fragments: 313 KB with this maxMessageSize.
  Samples have unbounded sequences, so nothing is preallocated (the generated types' nominal
  maximum would reserve megabytes per slot). Histories use DYNAMIC (DYNAMIC_RESERVE: a sample's
  buffer is freed once the sample leaves the history), not DYNAMIC_REUSABLE, which keeps every
  buffer it ever allocated, each grown to the largest sample it held: the pool is the peak
  number of samples ever queued at once times the largest sample, and it only grows. Measured
  (heaptrack attached to the learner after the 1,000-episode warm-up of deploy/memory-soak.sh,
  kill -9 at 11,000): of 8.5 MB live growth, 5.4 MB were trajectory payloads kept by the reader's
  reusable pool. Weights writers keep DYNAMIC_REUSABLE: their parts are 230 KB (mmap-sized, a
  fresh mapping per part would cost page faults on every update) and their count is capped by
  depth. Weights readers do not: any peer can send them a sample of any size (a 50 MB one stayed
  in the pool for good).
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
        <maxMessageSize>32768</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>atena_udp_any</transport_id>
        <type>UDPv4</type>
        <maxMessageSize>1400</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <!-- DDS-Security on several hosts (chosen by the node when - -security goes with atena_multihost):
           the authentication handshake carries the certificate and the signed permissions in one
           message that cannot be fragmented; at 1400 and 4096 bytes Fast DDS 2.9.1 logged "Cannot
           serialize ParticipantGenericMessage" and nothing matched, at 8192 the run completed
           (measured on loopback with - -peers 127.0.0.1). The price: 8 KB datagrams are IP-fragmented
           (6 fragments on a 1500-byte MTU), which a lossy link punishes (see above). -->
      <transport_descriptor>
        <transport_id>atena_udp_any_secured</transport_id>
        <type>UDPv4</type>
        <maxMessageSize>8192</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="atena_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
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
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>atena_udp_any</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="atena_multihost_secured">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>atena_udp_any_secured</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- The server's id and address come from its flags (-i, -l, -p), which override the profile. -->
    <participant profile_name="atena_discovery_server">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
          </discovery_config>
        </builtin>
        <userTransports>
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
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>

    <!-- label_ack: learner → consoles / scripted oracle (a label is durable) -->
    <data_writer profile_name="atena_label_ack_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos>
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
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>

    <!-- ack: learner → agents -->
    <data_writer profile_name="atena_ack_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos>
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
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>

    <!-- weights: learner → agents -->
    <data_writer profile_name="atena_weights_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>512</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_weights_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>2048</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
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
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>

    <!-- house_memory: agent → agents (one instance per building and writer) -->
    <data_writer profile_name="atena_house_memory_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="atena_house_memory_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>
  </profiles>
  <!-- Same-process endpoints go through the transports too, so in-process tests exercise the path
       the deployment uses. -->
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
</dds>
