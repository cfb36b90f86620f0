// The deployment's QoS over a lossy link, in one process: two participants whose UDP transport is
// Fast DDS's test transport, dropping 20 % of the datagrams each sends (any kind: data, fragments,
// heartbeats, acknowledgements, discovery), with the multi-host profile's datagram limit and
// socket buffers and the project's writer/reader profiles. Weights-sized samples (~1.8 MB, one at
// a time, as a sync agent waits for each) and a stream of trajectory-sized samples (~60 KB) must
// all arrive intact, in order, within a bound. What one process cannot show is IP fragmentation
// (the test transport drops whole datagrams and lo's MTU is 64 KiB): that multi-host datagrams fit
// one Ethernet frame is asserted on the profile, and deploy/loss-test.sh measures the service
// between network namespaces.
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "common/dds/key_locked_type.h"
#include "idl/atena.h"
#include "idl/atenaPubSubTypes.h"

namespace atena {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastdds::rtps;
using eprosima::fastrtps::types::ReturnCode_t;
using Clock = std::chrono::steady_clock;

// Each test its own domain: ctest runs them side by side in separate processes, and on one domain
// their participants found each other (one lossy stream then stalled past its bound, or a reader
// took another test's trajectories).
constexpr int kDomain = 190;
int TestDomain() {
  const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  if (name.rfind("Weights", 0) == 0) return kDomain + 1;
  if (name.rfind("Trajectory", 0) == 0) return kDomain + 2;
  if (name.rfind("ImageFeature", 0) == 0) return kDomain + 3;
  return kDomain;
}
constexpr double kDropRate = 0.20;
constexpr size_t kWeightsFloats = 458000;         // ~1.83 MB: the whole R2R policy (learner summary)
constexpr size_t kTrajectoryFloats = 15000;       // ~60 KB
constexpr size_t kImageTrajectoryFloats = 57500;  // ~230 KB

const std::string& ProfilesFile() {
  static const std::string f = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
  return f;
}

bool LoadProfiles() {
  static const bool ok = fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(
                             ProfilesFile()) == ReturnCode_t::RETCODE_OK;
  return ok;
}

// The multi-host profile's UDP descriptor (its datagram limit and socket buffers).
std::shared_ptr<frtps::UDPv4TransportDescriptor> MultihostUdp() {
  fdds::DomainParticipantQos qos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(
          "atena_multihost", qos) != ReturnCode_t::RETCODE_OK)
    return nullptr;
  for (const auto& t : qos.transport().user_transports)
    if (auto udp = std::dynamic_pointer_cast<frtps::UDPv4TransportDescriptor>(t)) return udp;
  return nullptr;
}

// Drops each datagram with probability kDropRate (seeded, so a failure reproduces), counting.
struct Dropper {
  std::mutex mu;
  std::mt19937_64 rng{20240611};
  std::atomic<long> sent{0}, dropped{0};
  bool Drop() {
    std::lock_guard<std::mutex> lock(mu);
    ++sent;
    if (std::uniform_real_distribution<double>(0, 1)(rng) >= kDropRate) return false;
    ++dropped;
    return true;
  }
};

// A participant of the multi-host profile, but with simple discovery on 127.0.0.1 and the lossy
// test transport in place of shared memory + UDP.
class LossyParticipant {
 public:
  LossyParticipant(const std::string& name, const std::shared_ptr<Dropper>& dropper) {
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos qos;
    if (factory->get_participant_qos_from_profile("atena_multihost", qos) != ReturnCode_t::RETCODE_OK) return;
    const auto udp = MultihostUdp();
    if (udp == nullptr) return;
    auto lossy = std::make_shared<frtps::test_UDPv4TransportDescriptor>();
    lossy->maxMessageSize = udp->maxMessageSize;
    lossy->sendBufferSize = udp->sendBufferSize;
    lossy->receiveBufferSize = udp->receiveBufferSize;
    lossy->interfaceWhiteList = {"127.0.0.1"};
    lossy->maxInitialPeersRange = 8;
    lossy->messages_filter_ = [dropper](eprosima::fastrtps::rtps::CDRMessage_t&) { return dropper->Drop(); };
    qos.transport().user_transports = {lossy};
    qos.transport().use_builtin_transports = false;
    auto& builtin = qos.wire_protocol().builtin;
    builtin.discovery_config.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE;
    eprosima::fastrtps::rtps::Locator_t peer;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
    builtin.initialPeersList.clear();
    builtin.initialPeersList.push_back(peer);
    qos.name(name);
    participant_ = factory->create_participant(TestDomain(), qos);
    if (participant_ == nullptr) return;
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~LossyParticipant() {
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  bool ok() const { return publisher_ != nullptr && subscriber_ != nullptr; }
  fdds::Publisher* publisher() const { return publisher_; }

  template <typename PubSub>
  fdds::Topic* Topic(const std::string& name) {
    fdds::TypeSupport ts(new dds::KeyLocked<PubSub>());
    if (ts.register_type(participant_) != ReturnCode_t::RETCODE_OK) return nullptr;
    return participant_->create_topic(name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }
  fdds::DataWriter* Writer(fdds::Topic* t, const std::string& profile) {
    return publisher_->create_datawriter_with_profile(t, profile);
  }
  fdds::DataReader* Reader(fdds::Topic* t, const std::string& profile) {
    return subscriber_->create_datareader_with_profile(t, profile);
  }

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

bool WaitMatched(fdds::DataWriter* w, fdds::DataReader* r, double seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  fdds::PublicationMatchedStatus pm;
  fdds::SubscriptionMatchedStatus sm;
  while (Clock::now() < deadline) {
    w->get_publication_matched_status(pm);
    r->get_subscription_matched_status(sm);
    if (pm.current_count > 0 && sm.current_count > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

float Pattern(uint64_t tag, size_t i) {
  return static_cast<float>((tag * 2654435761u + i * 40503u) % 1000003u);
}

double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

class DdsLossTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(LoadProfiles()) << ProfilesFile() << " did not load (Fast DDS logged why)";
    const auto udp = MultihostUdp();
    ASSERT_NE(udp, nullptr) << "atena_multihost has no UDPv4 transport";
    // One Ethernet frame per datagram: 1500 bytes of MTU less 20 of IPv4 and 8 of UDP headers.
    ASSERT_LE(udp->maxMessageSize, 1472u) << "multi-host datagrams would be split into IP fragments";
    a_ = std::make_unique<LossyParticipant>("lossy_a", dropper_);
    b_ = std::make_unique<LossyParticipant>("lossy_b", dropper_);
    ASSERT_TRUE(a_->ok() && b_->ok()) << "could not create the lossy participants";
  }
  void StreamTrajectories(size_t floats, double bound_s, const std::string& topic);
  std::shared_ptr<Dropper> dropper_ = std::make_shared<Dropper>();
  std::unique_ptr<LossyParticipant> a_, b_;
};

TEST_F(DdsLossTest, WeightsSizedSamplesArriveIntactThroughTwentyPercentLoss) {
  fdds::Topic* ta = a_->Topic<wire::WeightsPubSubType>("atena/weights");
  fdds::Topic* tb = b_->Topic<wire::WeightsPubSubType>("atena/weights");
  ASSERT_TRUE(ta != nullptr && tb != nullptr);
  fdds::DataWriter* w = a_->Writer(ta, "atena_weights_writer");
  fdds::DataReader* r = b_->Reader(tb, "atena_weights_reader");
  ASSERT_TRUE(w != nullptr && r != nullptr) << "the weights profiles did not create endpoints";
  ASSERT_TRUE(WaitMatched(w, r, 15)) << "no match within 15 s at 20 % loss";

  wire::Weights out;
  out.model_id("shared");
  out.tensors().resize(1);
  out.tensors()[0].name("policy");
  out.tensors()[0].rows(1);
  out.tensors()[0].cols(static_cast<uint32_t>(kWeightsFloats));
  out.tensors()[0].values().resize(kWeightsFloats);
  const long dropped_before = dropper_->dropped.load();
  const auto t0 = Clock::now();
  constexpr uint64_t kVersions = 4;
  for (uint64_t v = 1; v <= kVersions; ++v) {
    out.version(v);
    for (size_t i = 0; i < kWeightsFloats; ++i) out.tensors()[0].values()[i] = Pattern(v, i);
    ASSERT_EQ(w->write(&out, fdds::HANDLE_NIL), ReturnCode_t::RETCODE_OK);
    // A sync learner waits for nothing, but its agent waits for this version before going on.
    const auto tv = Clock::now();
    bool got = false;
    while (!got && SecondsSince(tv) < 10) {
      wire::Weights in;
      fdds::SampleInfo info;
      if (r->take_next_sample(&in, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        ASSERT_EQ(in.version(), v) << "an older version arrived after a newer one was written";
        ASSERT_EQ(in.tensors().size(), 1u);
        const auto& vals = in.tensors()[0].values();
        ASSERT_EQ(vals.size(), kWeightsFloats);
        size_t bad = 0;
        for (size_t i = 0; i < vals.size(); ++i) bad += vals[i] != Pattern(v, i);
        ASSERT_EQ(bad, 0u) << "version " << v << " arrived with wrong values";
        got = true;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    // Measured: ~0.5 s per version with the profile; none arrives in 10 s with 3 s heartbeats.
    ASSERT_TRUE(got) << "weights version " << v << " did not arrive within 10 s";
  }
  const double s = SecondsSince(t0);
  EXPECT_GT(dropper_->dropped.load() - dropped_before, 200)
      << "the loss was not applied: the test proves nothing";
  std::printf("[ weights ] %lu x %.2f MB in %.2f s; datagrams sent %ld, dropped %ld\n",
              static_cast<unsigned long>(kVersions), kWeightsFloats * 4 / 1e6, s, dropper_->sent.load(),
              dropper_->dropped.load());
  EXPECT_LT(s, 20.0);
}

// `floats` values per trajectory; each stream must arrive within `bound_s`.
void DdsLossTest::StreamTrajectories(size_t floats, double bound_s, const std::string& topic) {
  fdds::Topic* ta = a_->Topic<wire::TrajectoryPubSubType>(topic);
  fdds::Topic* tb = b_->Topic<wire::TrajectoryPubSubType>(topic);
  ASSERT_TRUE(ta != nullptr && tb != nullptr);
  fdds::DataWriter* w = a_->Writer(ta, "atena_trajectory_writer");
  fdds::DataReader* r = b_->Reader(tb, "atena_trajectory_reader");
  ASSERT_TRUE(w != nullptr && r != nullptr) << "the trajectory profiles did not create endpoints";
  ASSERT_TRUE(WaitMatched(w, r, 15)) << "no match within 15 s at 20 % loss";

  constexpr uint64_t kCount = 60;
  const double kBoundS = bound_s;
  const long dropped_before = dropper_->dropped.load();
  const auto t0 = Clock::now();
  std::thread writer([&] {  // an async agent: writes as fast as the history lets it
    wire::Trajectory t;
    t.agent_id("agent-1");
    t.objects().resize(floats);
    for (uint64_t k = 0; k < kCount; ++k) {
      t.episode_uid(k);
      for (size_t i = 0; i < floats; ++i) t.objects()[i] = Pattern(k + 1000, i);
      while (w->write(&t, fdds::HANDLE_NIL) != ReturnCode_t::RETCODE_OK && SecondsSince(t0) < kBoundS) {
      }
    }
  });
  uint64_t next = 0;
  size_t bad = 0;
  while (next < kCount && SecondsSince(t0) < kBoundS) {
    wire::Trajectory in;
    fdds::SampleInfo info;
    if (r->take_next_sample(&in, &info) != ReturnCode_t::RETCODE_OK) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    if (!info.valid_data) continue;
    ASSERT_EQ(in.episode_uid(), next) << "a trajectory was lost or reordered";
    ASSERT_EQ(in.objects().size(), floats);
    for (size_t i = 0; i < floats; ++i) bad += in.objects()[i] != Pattern(next + 1000, i);
    ++next;
  }
  writer.join();
  const double s = SecondsSince(t0);
  EXPECT_EQ(next, kCount) << "only " << next << " of " << kCount << " trajectories arrived within " << kBoundS
                          << " s";
  EXPECT_EQ(bad, 0u) << "trajectory values changed on the way";
  EXPECT_GT(dropper_->dropped.load() - dropped_before, 100)
      << "the loss was not applied: the test proves nothing";
  std::printf("[ trajectories ] %lu x %.0f KB in %.2f s; datagrams sent %ld, dropped %ld\n",
              static_cast<unsigned long>(kCount), floats * 4 / 1e3, s, dropper_->sent.load(),
              dropper_->dropped.load());
}

TEST_F(DdsLossTest, TrajectoryStreamArrivesWholeAndInOrderThroughTwentyPercentLoss) {
  // Measured: ~0.4 s with the profile's heartbeats, ~18 s with Fast DDS's default 3 s ones.
  StreamTrajectories(kTrajectoryFloats, 10, "atena/trajectory");
}

// The largest trajectory of an image-feature agent at D = 768 (ViT-B/16): 223 KB measured by
// atena-wire-bench (BM_TrajectorySend/1, max bytes/msg), 82 KB on average.
TEST_F(DdsLossTest, ImageFeatureTrajectoriesArriveWholeAndInOrderThroughTwentyPercentLoss) {
  StreamTrajectories(kImageTrajectoryFloats, 20, "atena/trajectory");
}

// Every reliable writer profile repairs within a tenth of a second: at Fast DDS's default 3 s
// heartbeat, one lost datagram stalls a sync agent for seconds.
TEST(DdsProfiles, EveryWriterHasAFastHeartbeat) {
  ASSERT_TRUE(LoadProfiles());
  LossyParticipant p("profiles", std::make_shared<Dropper>());
  ASSERT_TRUE(p.ok());
  for (const char* topic :
       {"weights", "label_request", "status", "ack", "label", "label_ack", "trajectory"}) {
    const std::string profile = std::string("atena_") + topic + "_writer";
    fdds::DataWriterQos wq;
    ASSERT_EQ(p.publisher()->get_datawriter_qos_from_profile(profile, wq), ReturnCode_t::RETCODE_OK)
        << profile;
    EXPECT_EQ(wq.reliability().kind, fdds::RELIABLE_RELIABILITY_QOS) << profile;
    const auto& hb = wq.reliable_writer_qos().times.heartbeatPeriod;
    EXPECT_LE(hb.seconds * 1e3 + hb.nanosec / 1e6, 100.0) << profile << " heartbeat";
  }
}

TEST(DdsProfiles, DiscoveryAnnouncesOftenEnough) {
  ASSERT_TRUE(LoadProfiles());
  for (const char* profile : {"atena_loopback", "atena_multihost"}) {
    fdds::DomainParticipantQos qos;
    ASSERT_EQ(fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(profile, qos),
              ReturnCode_t::RETCODE_OK);
    const auto& ia = qos.wire_protocol().builtin.discovery_config.initial_announcements;
    // Fast DDS's default is 5 at 100 ms; the profile must say more, sooner.
    EXPECT_GT(ia.count, 5u) << profile;
    EXPECT_LT(ia.period.seconds * 1e3 + ia.period.nanosec / 1e6, 100.0) << profile;
    // A peer's answer missed at start is heard again only at the peer's next periodic
    // announcement (default 3 s).
    const auto& la = qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod;
    EXPECT_LE(la.seconds * 1e3 + la.nanosec / 1e6, 1000.0) << profile;
  }
}

}  // namespace
}  // namespace atena
