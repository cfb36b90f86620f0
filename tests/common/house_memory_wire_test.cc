// The house memory on the wire (atena/house_memory, idl/atena.idl HouseMemory) and the memory
// version a trajectory carries: a HouseMemoryMsg survives ToWire/FromWire; FromWire refuses, naming
// it and counting it under its reason, a wrong schema, a missing / ill-formed / over-long key, a
// state the codec refuses, and a state of another building or version than the sample says;
// Trajectory.memory_version travels on the wire and through the records the outbox and the WAL
// keep (absent in an older record: 0). Over Fast DDS, an agent that joins late gets every
// writer's latest state of every building (TRANSIENT_LOCAL, KEEP_LAST 1 per instance).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <thread>

#include "common/core/utf8.h"
#include "common/dds/convert.h"
#include "common/dds/dds_channel.h"
#include "common/memory/memory_codec.h"
#include "common/service/records.h"
#include "proto/records.pb.h"

namespace atena {
namespace {

// A building as an agent feeds it: two episodes, objects, an image summary, a frontier.
memory::BuildingMemory Building(const std::string& scan, int episodes) {
  memory::BuildingMemory m(scan);
  for (int e = 0; e < episodes; ++e) {
    memory::EpisodeObservations ep;
    ep.episode_uid = EpisodeUid(3, static_cast<uint64_t>(e));
    ep.scan = scan;
    const std::string a = "vp" + std::to_string(e), b = "vp" + std::to_string(e + 1);
    ep.steps = {{a,
                 {1.0 * e, 0, 1.5},
                 {{b, {1.0 * e + 1, 0, 1.5}}, {"far", {0, 5, 1.5}}},
                 {{4, "chair", 0x3}, {9, "door", uint64_t{1} << 35}},
                 {0.5f, -0.25f, 1.0f},
                 b},
                {b, {1.0 * e + 1, 0, 1.5}, {{a, {1.0 * e, 0, 1.5}}}, {}, {}, ""}};
    EXPECT_TRUE(m.Feed(ep, memory::MemoryBounds{}));
  }
  return m;
}

HouseMemoryMsg Sample(const std::string& scan, const std::string& writer, int episodes = 2) {
  const memory::BuildingMemory m = Building(scan, episodes);
  HouseMemoryMsg s;
  s.scan = scan;
  s.writer_id = writer;
  s.version = m.version();
  s.state = memory::EncodeBuildingMemory(m);
  return s;
}

wire::HouseMemory Wire(const HouseMemoryMsg& m) {
  wire::HouseMemory w;
  dds::ToWire(m, &w);
  return w;
}

void SetState(wire::HouseMemory* w, const std::string& bytes) {
  w->state().assign(bytes.begin(), bytes.end());
}

TEST(HouseMemoryWire, ASampleRoundTrips) {
  const HouseMemoryMsg m = Sample("17DRP5sb8fy", "agent-1");
  ASSERT_EQ(m.version, 2u);
  const wire::HouseMemory w = Wire(m);
  EXPECT_EQ(w.schema_version(), kWireSchemaVersion);
  Reject why = Reject::kCount;
  auto back = dds::FromWire(w, &why);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(why, Reject::kCount) << "an accepted sample sets no reason";
  EXPECT_EQ(back->scan, m.scan);
  EXPECT_EQ(back->writer_id, m.writer_id);
  EXPECT_EQ(back->version, m.version);
  EXPECT_EQ(back->state, m.state);
  auto state = memory::DecodeBuildingMemory(back->state, memory::MemoryBounds{});
  ASSERT_TRUE(state.ok()) << state.message();
  EXPECT_EQ(*state, Building("17DRP5sb8fy", 2));

  HouseMemoryMsg keys;
  dds::KeyFromWire(w, &keys);
  EXPECT_EQ(keys.scan, m.scan);
  EXPECT_EQ(keys.writer_id, m.writer_id);
  EXPECT_TRUE(keys.state.empty());
  // A building with nothing in it yet is a state too.
  HouseMemoryMsg empty{"s", "agent-1", 0, memory::EncodeBuildingMemory(memory::BuildingMemory("s"))};
  EXPECT_TRUE(dds::FromWire(Wire(empty)).ok());
}

// Each refusal: its reason, and a message naming the sample and the problem.
struct Refused {
  const char* name;
  Reject reason;
  std::vector<std::string> says;  // each in the message
  std::function<void(wire::HouseMemory*)> spoil;
};

TEST(HouseMemoryWire, FromWireRefusesNamingTheFirstProblem) {
  const HouseMemoryMsg m = Sample("scan-a", "agent-1");
  memory::BuildingMemory too_wide = Building("scan-a", 1);
  (*too_wide.mutable_visited())["vp0"].image_summary.assign(5000, 0.5f);  // over max_image_dim 4096
  too_wide.set_version(m.version);
  memory::BuildingMemory unsorted = Building("scan-a", 2);
  auto& visits = (*unsorted.mutable_visited())["vp1"].visits;
  ASSERT_EQ(visits.size(), 2u);
  std::swap(visits[0], visits[1]);
  const std::vector<Refused> cases = {
      {"schema",
       Reject::kSchemaVersion,
       {"HouseMemory", "unknown schema version 3", "speaks 4"},
       [](wire::HouseMemory* w) { w->schema_version(3); }},
      {"empty scan",
       Reject::kMissingField,
       {"from 'agent-1'", "empty scan"},
       [](wire::HouseMemory* w) { w->scan(""); }},
      {"empty writer",
       Reject::kMissingField,
       {"HouseMemory of 'scan-a'", "empty writer_id"},
       [](wire::HouseMemory* w) { w->writer_id(""); }},
      {"scan not UTF-8",
       Reject::kBadUtf8,
       {"scan is not UTF-8"},
       [](wire::HouseMemory* w) { w->scan(std::string("caf\xc3\x28", 5)); }},
      {"writer not UTF-8",
       Reject::kBadUtf8,
       {"writer_id is not UTF-8"},
       [](wire::HouseMemory* w) { w->writer_id(std::string("\xff\xfe", 2)); }},
      {"long scan",
       Reject::kTooLarge,
       {"scan of 300 bytes (max 256)"},
       [](wire::HouseMemory* w) { w->scan(std::string(300, 's')); }},
      {"long writer",
       Reject::kTooLarge,
       {"writer_id of 257 bytes (max 256)"},
       [](wire::HouseMemory* w) { w->writer_id(std::string(257, 'w')); }},
      {"empty state",
       Reject::kMissingField,
       {"empty state"},
       [](wire::HouseMemory* w) { w->state().clear(); }},
      {"not a memory record",
       Reject::kBadValue,
       {"state: ", "bad magic"},
       [](wire::HouseMemory* w) { w->state()[0] = 'X'; }},
      {"truncated state",
       Reject::kBadValue,
       {"state: ", "truncated"},
       [](wire::HouseMemory* w) { w->state().pop_back(); }},
      {"trailing bytes",
       Reject::kBadValue,
       {"state: ", "1 bytes after the end"},
       [](wire::HouseMemory* w) { w->state().push_back(0); }},
      {"over the bounds",
       Reject::kBadValue,
       {"state: ", "image summary", "bound 4096"},
       [&](wire::HouseMemory* w) { SetState(w, memory::EncodeBuildingMemory(too_wide)); }},
      {"unsorted visits",
       Reject::kBadValue,
       {"state: ", "visits not sorted"},
       [&](wire::HouseMemory* w) { SetState(w, memory::EncodeBuildingMemory(unsorted)); }},
      {"episode observations",
       Reject::kBadValue,
       {"state: ", "record kind 'E'"},
       [](wire::HouseMemory* w) {
         memory::EpisodeObservations ep;
         ep.scan = "scan-a";
         SetState(w, memory::EncodeEpisodeObservations(ep));
       }},
      {"another building",
       Reject::kBadValue,
       {"state is of building 'scan-b', not the key's"},
       [](wire::HouseMemory* w) { SetState(w, Sample("scan-b", "agent-1").state); }},
      {"another version",
       Reject::kBadValue,
       {"version 3", "state has version 2, the sample 3"},
       [](wire::HouseMemory* w) { w->version(3); }},
  };
  for (const auto& c : cases) {
    wire::HouseMemory w = Wire(m);
    c.spoil(&w);
    Reject why = Reject::kCount;
    auto got = dds::FromWire(w, &why);
    ASSERT_FALSE(got.ok()) << c.name;
    EXPECT_EQ(RejectName(why), std::string(RejectName(c.reason))) << c.name << ": " << got.message();
    for (const auto& s : c.says)
      EXPECT_NE(got.message().find(s), std::string::npos) << c.name << ": " << got.message();
    EXPECT_TRUE(IsValidUtf8(got.message())) << c.name << ": the error must be printable";
  }
  // The first problem is named: a bad schema before anything else, the key before the state.
  wire::HouseMemory w = Wire(m);
  w.schema_version(1);
  w.scan("");
  w.state().clear();
  Reject why = Reject::kCount;
  EXPECT_FALSE(dds::FromWire(w, &why).ok());
  EXPECT_EQ(why, Reject::kSchemaVersion);
  w.schema_version(kWireSchemaVersion);
  EXPECT_NE(dds::FromWire(w, &why).message().find("empty scan"), std::string::npos);
  EXPECT_EQ(why, Reject::kMissingField);
}

// What a reader may be made to decode: a serialized sample above 16 MiB is refused by the type
// support before decoding; a real building's state is far below it.
TEST(HouseMemoryWire, TheDecodeLimitIsAboveARealBuildingAndBelowAHostileOne) {
  using PubSub = dds::WireOf<HouseMemoryMsg>::PubSub;
  EXPECT_EQ(PubSub::kMaxSerializedBytes, size_t{16} << 20);
  EXPECT_STREQ(dds::WireOf<HouseMemoryMsg>::kTopic, "atena/house_memory");
  EXPECT_STREQ(dds::WireOf<HouseMemoryMsg>::kProfile, "atena_house_memory");
  // The largest Matterport3D scan, every viewpoint visited: 348 viewpoints of 32-character ids,
  // 15 neighbours each, 61 objects (REVERIE's most at one viewpoint), 32 visits, a 4096-wide image
  // summary (max_image_dim).
  memory::BuildingMemory big("ULsKaCPVFJR");
  auto id = [](int i) {
    std::string s = std::to_string(i);
    return std::string(32 - s.size(), '0') + s;
  };
  for (int i = 0; i < 348; ++i) {
    memory::VisitedEntry v;
    v.pos = {1.0 * i, 2.0, 1.5};
    for (uint64_t u = 0; u < 32; ++u) v.visits.push_back(u);
    for (int o = 0; o < 61; ++o) v.objects.push_back({o, std::string(39, 'n'), 1});
    for (int n = 1; n <= 15; ++n) v.edges.push_back({id((i + n) % 348), 1.0f, false});
    std::sort(v.edges.begin(), v.edges.end(), [](const auto& a, const auto& b) { return a.to < b.to; });
    v.image_summary.assign(4096, 0.5f);
    (*big.mutable_visited())[id(i)] = std::move(v);
  }
  ASSERT_TRUE(big.ValidateStructure(memory::MemoryBounds{}).ok()) << big.ValidateStructure({}).message();
  HouseMemoryMsg m{big.scan(), "agent-1", 0, memory::EncodeBuildingMemory(big)};
  wire::HouseMemory w = Wire(m);
  PubSub type;
  const size_t bytes = type.getSerializedSizeProvider(&w)();
  EXPECT_LT(bytes, PubSub::kMaxSerializedBytes / 2) << bytes;
  EXPECT_GT(bytes, size_t{7000000}) << bytes;  // ~7.2 MB
  EXPECT_TRUE(dds::FromWire(w).ok());

  wire::HouseMemory huge = w;
  huge.state().assign(size_t{17} << 20, 0);
  EXPECT_GT(type.getSerializedSizeProvider(&huge)(), PubSub::kMaxSerializedBytes);
  Reject why = Reject::kCount;
  auto refused = dds::FromWire(huge, &why);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(why, Reject::kTooLarge) << refused.message();
}

TrajectoryMsg SmallTrajectory(uint64_t memory_version) {
  TrajectoryMsg m;
  m.agent_id = "agent-a";
  m.model_id = kSharedModelId;
  m.episode_uid = 5;
  m.dataset = Task::kR2R;
  m.path_ids = {"v0", "v1"};
  m.candidate_ids = {{"v1", ""}};
  m.traj.instr_id = "e5";
  m.traj.scan = "s";
  m.traj.tokens = {1, 2, 3};
  m.traj.policy_version = 9;
  m.traj.memory_version = memory_version;
  StepRecord st;
  st.features = RowMatrixXf::Constant(2, 3, 0.5f);
  st.cand_vp = {1, -1};
  st.probs = Eigen::VectorXf::Constant(2, 0.5f);
  st.entropy = 0.69f;
  st.state = Eigen::VectorXf::Zero(4);
  st.action = 0;
  m.traj.steps = {st};
  return m;
}

TEST(HouseMemoryWire, TrajectoryMemoryVersionTravelsOnTheWireAndInRecords) {
  for (uint64_t v : {uint64_t{0}, uint64_t{1}, uint64_t{41}, ~uint64_t{0}}) {
    wire::Trajectory w;
    dds::ToWire(SmallTrajectory(v), &w);
    EXPECT_EQ(w.memory_version(), v);
    auto back = dds::FromWire(w);
    ASSERT_TRUE(back.ok()) << back.message();
    EXPECT_EQ(back->traj.memory_version, v);
    EXPECT_EQ(back->traj.policy_version, 9u);
    // As the agent's outbox and the learner's WAL keep it.
    auto rec = DecodeTrajectory(EncodeTrajectory(*back));
    ASSERT_TRUE(rec.ok()) << rec.message();
    EXPECT_EQ(rec->traj.memory_version, v);
    EXPECT_EQ(rec->traj.policy_version, 9u);
  }
  // A record written before the field existed (no field 23) reads as 0 ...
  proto::TrajectoryRecord r;
  ASSERT_TRUE(r.ParseFromString(EncodeTrajectory(SmallTrajectory(41))));
  EXPECT_EQ(r.memory_version(), 41u);
  r.clear_memory_version();
  auto old = DecodeTrajectory(r.SerializeAsString());
  ASSERT_TRUE(old.ok()) << old.message();
  EXPECT_EQ(old->traj.memory_version, 0u);
  // ... and a trajectory without a memory is written as it was before (byte for byte).
  EXPECT_EQ(EncodeTrajectory(SmallTrajectory(0)), r.SerializeAsString());
}

// Over Fast DDS.
constexpr int kDomain = 125;

std::unique_ptr<dds::Node> MakeNode(const std::string& name) {
  dds::NodeOptions o;
  o.domain_id = kDomain;
  o.profiles_file = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
  o.name = name;
  auto n = dds::Node::Create(o);
  EXPECT_TRUE(n.ok()) << n.message();
  return n.ok() ? std::move(n).value() : nullptr;
}

// Takes until `want` distinct (scan, writer) instances arrived or the time is up; the latest
// sample per instance.
std::map<std::pair<std::string, std::string>, HouseMemoryMsg> TakeInstances(Reader<HouseMemoryMsg>* r,
                                                                            size_t want, double seconds) {
  std::map<std::pair<std::string, std::string>, HouseMemoryMsg> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (got.size() < want && std::chrono::steady_clock::now() < deadline) {
    if (auto s = r->TryTake()) {
      EXPECT_TRUE(s->ok()) << s->message();
      if (s->ok() && !(*s)->disposed) got[{(*s)->value.scan, (*s)->value.writer_id}] = (*s)->value;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return got;
}

TEST(HouseMemoryWire, ALateAgentGetsEveryWritersLatestStateOfEveryBuilding) {
  auto a = MakeNode("agent-a");
  auto b = MakeNode("agent-b");
  ASSERT_TRUE(a && b);
  auto wa = dds::DdsWriter<HouseMemoryMsg>::Create(a.get());
  auto wb = dds::DdsWriter<HouseMemoryMsg>::Create(b.get());
  ASSERT_TRUE(wa.ok()) << wa.message();
  ASSERT_TRUE(wb.ok()) << wb.message();
  // agent-a: building s1 at version 1, then 2 (only the latest stays); building s2. agent-b: s1.
  ASSERT_TRUE((*wa)->Write(Sample("s1", "agent-a", 1)).ok());
  ASSERT_TRUE((*wa)->Write(Sample("s1", "agent-a", 2)).ok());
  ASSERT_TRUE((*wa)->Write(Sample("s2", "agent-a", 1)).ok());
  ASSERT_TRUE((*wb)->Write(Sample("s1", "agent-b", 2)).ok());

  // Nobody was listening: an agent that starts now gets all three instances from the histories.
  auto c = MakeNode("agent-c");
  ASSERT_TRUE(c);
  auto r = dds::DdsReader<HouseMemoryMsg>::Create(c.get());
  ASSERT_TRUE(r.ok()) << r.message();
  auto got = TakeInstances(*r, 3, 15.0);
  ASSERT_EQ(got.size(), 3u);
  using Key = std::pair<std::string, std::string>;
  const HouseMemoryMsg& a1 = got[Key("s1", "agent-a")];
  EXPECT_EQ(a1.version, 2u) << "version 1 was replaced in the writer's history";
  EXPECT_EQ(a1.state, Sample("s1", "agent-a", 2).state);
  EXPECT_EQ(got[Key("s2", "agent-a")].version, 1u);
  EXPECT_EQ(got[Key("s1", "agent-b")].version, 2u);
  EXPECT_EQ(got[Key("s1", "agent-b")].state, Sample("s1", "agent-b", 2).state);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE((*r)->TryTake().has_value()) << "nothing else: version 1 of (s1, agent-a) must not follow";
  EXPECT_EQ((*r)->rejected(), 0);

  // A later state reaches the running reader too.
  ASSERT_TRUE((*wb)->Write(Sample("s1", "agent-b", 3)).ok());
  auto more = TakeInstances(*r, 1, 10.0);
  ASSERT_EQ(more.size(), 1u);
  EXPECT_EQ(more.begin()->second.version, 3u);
}

}  // namespace
}  // namespace atena
