// The Fast DDS channel: samples cross participants, disposals arrive as key-only notices, bad
// samples are rejected with a reason (and counted), and the node loads the project's QoS
// profiles. Each test uses its own domain id so that ctest can run suites in parallel.
#include "common/dds/dds_channel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "common/service/records.h"

namespace atena {
namespace {

constexpr int kDomainBase = 120;

std::unique_ptr<dds::Node> MakeNode(int domain, const std::string& name) {
  dds::NodeOptions o;
  o.domain_id = domain;
  o.profiles_file = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
  o.name = name;
  auto n = dds::Node::Create(o);
  EXPECT_TRUE(n.ok()) << n.message();
  return n.ok() ? std::move(n).value() : nullptr;
}

template <typename T>
std::vector<Received<T>> TakeFor(Reader<T>* r, size_t want, double seconds) {
  std::vector<Received<T>> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (got.size() < want && std::chrono::steady_clock::now() < deadline) {
    if (auto s = r->TryTake()) {
      if (s->ok()) got.push_back(std::move(s->value()));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return got;
}

template <typename W, typename R>
void AwaitMatch(W* w, R* r) {
  for (int i = 0; i < 500 && (w->matched() == 0 || r->matched() == 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GT(w->matched(), 0);
  ASSERT_GT(r->matched(), 0);
}

// Writes wire samples as they are (what a buggy or hostile peer could send).
template <typename T>
class RawWriter {
 public:
  using W = typename dds::WireOf<T>::Type;
  explicit RawWriter(dds::Node* node) : node_(node) {
    auto topic = node->GetTopic(dds::WireOf<T>::kTopic, std::make_unique<typename dds::WireOf<T>::PubSub>());
    EXPECT_TRUE(topic.ok()) << topic.message();
    if (topic.ok())
      writer_ = node->publisher()->create_datawriter_with_profile(
          *topic, std::string(dds::WireOf<T>::kProfile) + "_writer");
    EXPECT_NE(writer_, nullptr);
  }
  ~RawWriter() {
    if (writer_) node_->publisher()->delete_datawriter(writer_);
  }
  bool Write(W& w) {
    return writer_ != nullptr && writer_->write(&w, eprosima::fastrtps::rtps::InstanceHandle_t()) ==
                                     eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  int matched() const {
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    if (writer_) writer_->get_publication_matched_status(st);
    return st.current_count;
  }

 private:
  dds::Node* node_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

// The smallest trajectory FromWire accepts: one step, two candidates.
TrajectoryMsg SmallTrajectory(uint64_t uid, Task task) {
  TrajectoryMsg m;
  m.agent_id = "agent-a";
  m.model_id = kSharedModelId;
  m.episode_uid = uid;
  m.dataset = task;
  m.path_ids = {"v0", "v1"};
  m.candidate_ids = {{"v1", ""}};
  m.traj.instr_id = "e" + std::to_string(uid);
  m.traj.scan = "s";
  m.traj.tokens = {1, 2, 3};
  StepRecord st;
  st.features = RowMatrixXf::Constant(2, 3, 0.5f);
  st.probs = Eigen::VectorXf::Constant(2, 0.5f);
  st.entropy = 0.69f;
  st.state = Eigen::VectorXf::Zero(4);
  st.action = 0;
  m.traj.steps = {st};
  return m;
}

LabelRequestMsg Request(uint64_t uid) {
  LabelRequestMsg m;
  m.learner_id = "learner";
  m.slot = static_cast<uint32_t>(uid % 2);  // slots are reused: the test reuses slot 1
  m.agent_id = "agent-a";
  m.episode_uid = uid;
  m.instr_id = "e" + std::to_string(uid);
  m.scan = "s";
  m.path_ids = {"v0", "v1"};
  m.step_confidence = {0.5f};
  return m;
}

TEST(DdsChannel, LabelRequestsOpenAndCloseAcrossParticipants) {
  auto a = MakeNode(kDomainBase + 0, "writer");
  auto b = MakeNode(kDomainBase + 0, "reader");
  ASSERT_TRUE(a && b);
  auto w = dds::DdsWriter<LabelRequestMsg>::Create(a.get());
  auto r = dds::DdsReader<LabelRequestMsg>::Create(b.get());
  ASSERT_TRUE(w.ok()) << w.message();
  ASSERT_TRUE(r.ok()) << r.message();
  AwaitMatch(*w, *r);
  for (uint64_t uid = 1; uid <= 3; ++uid) {
    ASSERT_TRUE((*w)->Write(Request(uid)).ok());
    auto got = TakeFor<LabelRequestMsg>(*r, 1, 5.0);
    ASSERT_EQ(got.size(), 1u) << "request " << uid;
    EXPECT_FALSE(got[0].disposed);
    EXPECT_EQ(got[0].value.episode_uid, uid);
    EXPECT_EQ(got[0].value.path_ids, (std::vector<std::string>{"v0", "v1"}));
    LabelRequestMsg closed = Request(uid);
    closed.open = false;
    closed.closed_by = "console-b";
    ASSERT_TRUE((*w)->Write(closed).ok());
    auto gone = TakeFor<LabelRequestMsg>(*r, 1, 5.0);
    ASSERT_EQ(gone.size(), 1u) << "close " << uid;
    EXPECT_FALSE(gone[0].value.open);
    EXPECT_EQ(gone[0].value.closed_by, "console-b");
    EXPECT_EQ(gone[0].value.episode_uid, uid);
  }
}

// Fast DDS computes instance keys with the topic's one type object, from the writer's thread and
// from the receive thread at once; the generated getKey keeps its key buffer and MD5 state in that
// object. Two threads keying different instances on one shared type object must each get the
// handle a private type object gives.
template <typename PubSub>
int WrongKeysUnderConcurrency(int rounds) {
  PubSub shared, reference;
  wire::Status a, b;
  a.id("agent-with-a-long-identifier-a");
  b.id("learner-with-a-long-identifier-b");
  eprosima::fastrtps::rtps::InstanceHandle_t want_a, want_b;
  reference.getKey(&a, &want_a, true);
  reference.getKey(&b, &want_b, true);
  std::atomic<int> wrong{0};
  auto hammer = [&](wire::Status* s, const eprosima::fastrtps::rtps::InstanceHandle_t& want) {
    for (int i = 0; i < rounds; ++i) {
      eprosima::fastrtps::rtps::InstanceHandle_t got;
      shared.getKey(s, &got, true);
      if (!(got == want)) ++wrong;
    }
  };
  std::thread ta(hammer, &a, std::cref(want_a)), tb(hammer, &b, std::cref(want_b));
  ta.join();
  tb.join();
  return wrong.load();
}

TEST(DdsChannel, ConcurrentKeyingOnTheSharedTypeGivesEveryInstanceItsOwnHandle) {
  EXPECT_EQ(WrongKeysUnderConcurrency<dds::WireOf<StatusMsg>::PubSub>(100000), 0);
}

// The dataset is a Task in the domain structs and a name on the wire: both tasks survive the
// round trip, and a name that is neither is refused at decoding, counted like any bad sample.
TEST(DdsChannel, DatasetTravelsAsItsNameAndAnUnknownNameIsRejected) {
  auto a = MakeNode(kDomainBase + 1, "writer");
  auto b = MakeNode(kDomainBase + 1, "reader");
  ASSERT_TRUE(a && b);
  auto w = dds::DdsWriter<TrajectoryMsg>::Create(a.get());
  auto r = dds::DdsReader<TrajectoryMsg>::Create(b.get());
  ASSERT_TRUE(w.ok()) << w.message();
  ASSERT_TRUE(r.ok()) << r.message();
  RawWriter<TrajectoryMsg> raw(a.get());
  AwaitMatch(*w, *r);
  for (int i = 0; i < 500 && raw.matched() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GT(raw.matched(), 0);

  for (Task task : {Task::kR2R, Task::kReverie}) {
    ASSERT_TRUE((*w)->Write(SmallTrajectory(1, task)).ok());
    auto got = TakeFor<TrajectoryMsg>(*r, 1, 5.0);
    ASSERT_EQ(got.size(), 1u) << TaskName(task);
    EXPECT_EQ(got[0].value.dataset, task);
  }
  EXPECT_EQ((*r)->rejected(), 0);

  wire::Trajectory bad;
  dds::ToWire(SmallTrajectory(2, Task::kReverie), &bad);
  EXPECT_EQ(bad.dataset(), "reverie");
  bad.dataset("soon");
  ASSERT_TRUE(raw.Write(bad));
  std::optional<Result<Received<TrajectoryMsg>>> taken;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!(taken = (*r)->TryTake()) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(taken.has_value());
  // A trajectory's sender waits for an answer: the refusal comes with who sent which episode.
  ASSERT_TRUE(taken->ok()) << taken->message();
  const Received<TrajectoryMsg>& refused = taken->value();
  EXPECT_NE(refused.rejected.find("unknown task 'soon'"), std::string::npos) << refused.rejected;
  EXPECT_EQ(refused.value.agent_id, bad.agent_id());
  EXPECT_EQ(refused.value.episode_uid, bad.episode_uid());
  EXPECT_TRUE(refused.value.traj.steps.empty());
  EXPECT_EQ((*r)->rejected(), 1);

  // Another schema: nothing in it can be trusted, not even who sent it.
  bad.schema_version(kWireSchemaVersion + 1);
  ASSERT_TRUE(raw.Write(bad));
  taken.reset();
  const auto deadline2 = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!(taken = (*r)->TryTake()) && std::chrono::steady_clock::now() < deadline2)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(taken.has_value());
  EXPECT_FALSE(taken->ok());
  EXPECT_EQ((*r)->rejected(), 2);
}

// Label requests carry the dataset too (the console shows the object only for REVERIE); a closing
// notice carries only the key, so its dataset is not checked.
TEST(DdsChannel, LabelRequestWithAnUnknownDatasetIsRejected) {
  wire::LabelRequest w;
  LabelRequestMsg m = Request(7);
  m.dataset = Task::kReverie;
  dds::ToWire(m, &w);
  auto back = dds::FromWire(w);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->dataset, Task::kReverie);
  w.dataset("");
  auto bad = dds::FromWire(w);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("dataset"), std::string::npos) << bad.message();
  w.open(false);
  EXPECT_TRUE(dds::FromWire(w).ok());
}

// The start heading travels with the trajectory (wire and the learner's log) and on to the
// console in the label request: the console's account of the path starts from it.
TEST(DdsChannel, StartHeadingTravelsToTheConsoleAndMustBeFinite) {
  TrajectoryMsg t = SmallTrajectory(3, Task::kR2R);
  t.traj.start_heading = 1.25;
  wire::Trajectory wt;
  dds::ToWire(t, &wt);
  auto tb = dds::FromWire(wt);
  ASSERT_TRUE(tb.ok()) << tb.message();
  EXPECT_DOUBLE_EQ(tb->traj.start_heading, 1.25);
  auto rec = DecodeTrajectory(EncodeTrajectory(*tb));  // as the learner logs what it received
  ASSERT_TRUE(rec.ok()) << rec.message();
  EXPECT_DOUBLE_EQ(rec->traj.start_heading, 1.25);
  wt.start_heading(std::nan(""));
  EXPECT_FALSE(dds::FromWire(wt).ok());

  LabelRequestMsg m = Request(8);
  m.start_heading = 4.5;
  wire::LabelRequest w;
  dds::ToWire(m, &w);
  auto back = dds::FromWire(w);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_DOUBLE_EQ(back->start_heading, 4.5);
  w.start_heading(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(dds::FromWire(w).ok());
}

// A payload fastcdr refuses with an exception (not only a short one) is refused by the type
// support, as Fast DDS expects of deserialize: the generated code let BadParamException escape,
// which terminated the reading process (tests/fuzz/crashes/wire/).
TEST(DdsChannel, AMalformedPayloadIsRefusedInsteadOfThrown) {
  dds::WireOf<LabelMsg>::PubSub type;
  auto serialized = [&](bool success) {
    wire::Label w;
    dds::ToWire(LabelMsg{"agent-a", 7, success, "console-a", 1}, &w);
    auto p =
        std::make_unique<eprosima::fastrtps::rtps::SerializedPayload_t>(type.getSerializedSizeProvider(&w)());
    EXPECT_TRUE(type.serialize(&w, p.get()));
    return p;
  };
  auto yes = serialized(true), no = serialized(false);
  ASSERT_EQ(yes->length, no->length);
  uint32_t bool_at = 0;
  while (bool_at < yes->length && yes->data[bool_at] == no->data[bool_at]) ++bool_at;
  ASSERT_LT(bool_at, yes->length) << "the success flag changes no byte";
  wire::Label out;
  yes->data[bool_at] = 2;  // a CDR bool is 0 or 1
  bool ok = true;
  EXPECT_NO_THROW(ok = type.deserialize(yes.get(), &out));
  EXPECT_FALSE(ok);
  no->data[0] = 0x7f;  // the encapsulation header's first byte must be 0
  ok = true;
  EXPECT_NO_THROW(ok = type.deserialize(no.get(), &out));
  EXPECT_FALSE(ok);
  auto good = serialized(true);
  EXPECT_TRUE(type.deserialize(good.get(), &out));
  EXPECT_TRUE(out.success());
}

}  // namespace
}  // namespace atena

namespace atena {
namespace {

WeightsMsg BigWeights(uint64_t version) {
  WeightsMsg m;
  m.model_id = kSharedModelId;
  m.learner_id = "learner";
  m.epoch = 5;
  m.weights.version = version;
  // 1.8 MB, the deployed policy's Weights: several parts.
  for (auto [rows, cols] : {std::pair{2000, 128}, {1024, 192}}) {
    model::Mat<float> v(rows, cols);
    for (int k = 0; k < v.size(); ++k) v.data()[k] = static_cast<float>((k * 7 + version) % 1001) * 1e-3f;
    m.weights.names.push_back("w" + std::to_string(m.weights.names.size()));
    m.weights.values.push_back(std::move(v));
  }
  m.checksum = WeightsChecksum(m.weights);
  return m;
}

// Weights travel as parts and arrive whole; a reader that joins late gets the latest complete
// set from the writer's history (TRANSIENT_LOCAL, depth = the most parts a set may have).
TEST(DdsChannel, WeightsArriveWholeAndALateReaderGetsTheLatestSet) {
  ASSERT_GT(dds::PlanWeightsParts(BigWeights(1).weights).size(), 1u);
  auto a = MakeNode(kDomainBase + 2, "learner");
  auto b = MakeNode(kDomainBase + 2, "agent");
  ASSERT_TRUE(a && b);
  auto w = dds::DdsWriter<WeightsMsg>::Create(a.get());
  auto r = dds::DdsReader<WeightsMsg>::Create(b.get());
  ASSERT_TRUE(w.ok() && r.ok());
  AwaitMatch(*w, *r);
  for (uint64_t v : {1u, 2u}) {
    ASSERT_TRUE((*w)->Write(BigWeights(v)).ok());
    auto got = TakeFor<WeightsMsg>(*r, 1, 10.0);
    ASSERT_EQ(got.size(), 1u) << "v" << v;
    EXPECT_EQ(got[0].value.weights.version, v);
    EXPECT_EQ(got[0].value.checksum, BigWeights(v).checksum);
    EXPECT_EQ(got[0].value.weights.values[1], BigWeights(v).weights.values[1]);
  }
  EXPECT_EQ((*r)->rejected(), 0);
  auto c = MakeNode(kDomainBase + 2, "late agent");
  ASSERT_TRUE(c);
  auto late = dds::DdsReader<WeightsMsg>::Create(c.get());
  ASSERT_TRUE(late.ok());
  auto got = TakeFor<WeightsMsg>(*late, 1, 10.0);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].value.weights.version, 2u);
  EXPECT_EQ(got[0].value.checksum, BigWeights(2).checksum);
  EXPECT_TRUE(TakeFor<WeightsMsg>(*late, 1, 0.5).empty()) << "v1 must not follow";
}

}  // namespace
}  // namespace atena
