// The agent's house memory: journaled with each episode in the outbox, so a stopped and resumed
// run navigates with exactly the memory the uninterrupted one had and ends with the same; kept
// through compaction; shared between agents over the memory topic, where a state naming a
// building or viewpoints the agent's graphs do not have, or bytes that do not decode, are refused
// and counted, and an operator can drop a writer.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "agent/agent_service.h"
#include "common/memory/memory_codec.h"
#include "common/nav/experiment.h"
#include "common/service/local_channel.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

// Acknowledges nothing: the trajectories stay in the outbox (async runs, drain 0).
struct NoLearner final : Writer<TrajectoryMsg> {
  Status Write(const TrajectoryMsg&) override { return Status::Ok(); }
  int matched() const override { return 1; }
  Status Flush(double) override { return Status::Ok(); }
};

struct MemoryRun {
  testing::TempDir dir;
  Dataset ds;
  Tokenizer tok;
  std::unique_ptr<ObservationEncoder> enc;
  std::unique_ptr<model::Policy<float>> policy;
  std::vector<const Episode*> stream;
  LocalTopic<WeightsMsg> weights;
  LocalTopic<AckMsg> acks;
  LocalTopic<HouseMemoryMsg> memory_topic;
  NoLearner learner;
  explicit MemoryRun(int repeat = 1) {
    testing::WorldSize size{1, 2, {2, 1, 6}, {1, 1, 1}};
    EXPECT_TRUE(testing::WriteGeneratedWorld(dir.file("world"), size).ok());
    auto loaded = LoadDataset(WorldSpec(dir.file("world"), Task::kR2R, {"val_unseen"}));
    EXPECT_TRUE(loaded.ok()) << loaded.message();
    ds = std::move(loaded).value();
    tok = testing::TokenizerOf(*ds.split("val_unseen"), 1);
    enc = std::make_unique<ObservationEncoder>(ds.objects_or_null(), 8);
    enc->set_memory_version(memory::kMemoryLayoutVersion);
    policy = std::make_unique<model::Policy<float>>(MakePolicyConfig(testing::kTinyPolicy, tok, *enc));
    const auto& eps = ds.split("val_unseen")->episodes;
    for (int r = 0; r < repeat; ++r)
      for (int i : EpisodeOrder(eps.size(), 4 + r, 0)) stream.push_back(&eps[i]);
  }
  AgentOptions Options(const std::string& id, memory::MemoryMode mode) const {
    AgentOptions ao;
    ao.agent_id = id;
    ao.sync = false;
    ao.unique_check_s = 0;
    ao.drain_timeout_s = 0;
    ao.memory = mode;
    return ao;
  }
  AgentPorts Ports(bool shared) {
    AgentPorts p{&learner, weights.NewReader(), acks.NewReader(), nullptr, nullptr};
    if (shared) {
      p.memory_out = memory_topic.NewWriter();
      p.memory_in = memory_topic.NewReader();
    }
    return p;
  }
  Result<std::unique_ptr<AgentOutbox>> Outbox(const std::string& id, OutboxStart start,
                                              const memory::MemoryBounds* bounds) const {
    return AgentOutbox::Open(dir.file(id), id, 7, static_cast<long>(stream.size()), start, bounds);
  }
};

// The memory with each visit's episode uid cut to its episode index: two runs of one stream have
// different run ids (the uid's upper half) but visit the same episodes.
std::map<std::string, memory::BuildingMemory> ByIndex(std::map<std::string, memory::BuildingMemory> own) {
  for (auto& [scan, m] : own)
    for (auto& [id, v] : *m.mutable_visited())
      for (auto& u : v.visits) u &= 0xffffffffu;
  return own;
}

// Runs `run.stream` as agent `id` from its outbox, stopping after `stop_after` episodes (0: all).
struct Outcome {
  std::vector<Prediction> preds;
  std::map<std::string, memory::BuildingMemory> own;
  AgentStats stats;
};
Outcome RunAgent(MemoryRun* run, const std::string& id, OutboxStart start, int stop_after = 0) {
  Outcome out;
  const memory::MemoryBounds bounds;
  auto outbox = run->Outbox(id, start, &bounds);
  EXPECT_TRUE(outbox.ok()) << outbox.message();
  if (!outbox.ok()) return out;
  AgentCore core(*run->policy, NavContext{run->enc.get(), &run->tok}, &run->ds.graphs);
  AgentService agent(&core, &run->ds.graphs, run->Ports(false), run->Options(id, memory::MemoryMode::kLocal),
                     outbox->get());
  std::atomic<bool> stop{false};
  auto r = agent.Run(run->stream, stop, [&](int done, int) {
    if (stop_after > 0 && done >= stop_after) stop = true;
  });
  EXPECT_TRUE(r.ok()) << r.message();
  if (r.ok()) out.preds = *r;
  out.own = agent.memory()->own_all();
  out.stats = agent.stats();
  return out;
}

TEST(AgentMemory, AResumedRunNavigatesWithTheMemoryTheUninterruptedOneHad) {
  MemoryRun run;
  ASSERT_GE(run.stream.size(), 30u);
  const Outcome whole = RunAgent(&run, "whole", OutboxStart::kFresh);
  ASSERT_EQ(whole.preds.size(), run.stream.size());
  ASSERT_FALSE(whole.own.empty());

  const Outcome first = RunAgent(&run, "split", OutboxStart::kFresh, 13);
  ASSERT_EQ(first.preds.size(), 13u);
  {
    // What the state directory holds is exactly what the stopped agent remembered.
    const memory::MemoryBounds bounds;
    auto reopened = run.Outbox("split", OutboxStart::kResume, &bounds);
    ASSERT_TRUE(reopened.ok()) << reopened.message();
    EXPECT_EQ((*reopened)->recovered_memory(), first.own);
    // A run that kept a memory cannot be resumed without one.
    reopened->reset();
    auto without = run.Outbox("split", OutboxStart::kResume, nullptr);
    ASSERT_FALSE(without.ok());
    EXPECT_NE(without.message().find("house memory"), std::string::npos) << without.message();
  }
  const Outcome rest = RunAgent(&run, "split", OutboxStart::kResume);
  ASSERT_EQ(rest.preds.size(), run.stream.size());
  for (size_t i = 0; i < whole.preds.size(); ++i) {
    EXPECT_EQ(rest.preds[i].trajectory, whole.preds[i].trajectory) << "episode " << i;
  }
  EXPECT_EQ(ByIndex(rest.own), ByIndex(whole.own));
  EXPECT_EQ(rest.stats.resumed_at, 13);
}

// A kill between an episode's observations and its trajectory (two appends under one sync) leaves
// observations of an episode the outbox does not have: the resumed run navigates it again, so the
// memory it starts from must not hold them, and it still ends as the uninterrupted run did.
TEST(AgentMemory, ObservationsWithoutTheirTrajectoryAreNotRemembered) {
  MemoryRun run;
  const Outcome whole = RunAgent(&run, "whole", OutboxStart::kFresh);
  const Outcome first = RunAgent(&run, "torn", OutboxStart::kFresh, 13);
  ASSERT_EQ(first.preds.size(), 13u);
  const memory::MemoryBounds bounds;
  uint32_t run_id = 0;
  {
    auto o = run.Outbox("torn", OutboxStart::kResume, &bounds);
    ASSERT_TRUE(o.ok()) << o.message();
    run_id = (*o)->run_id();
  }
  {
    // What episode 13 would have observed, appended without its trajectory.
    const Episode& ep = *run.stream[13];
    memory::EpisodeObservations e;
    e.scan = ep.scan;
    e.episode_uid = EpisodeUid(run_id, 13);
    memory::ViewpointObservation v;
    v.vp = ep.path.back();
    e.steps.push_back(v);
    std::vector<LogRecord> records;
    auto log = RecordLog::Open(run.dir.file("torn") + "/outbox.log", &records);
    ASSERT_TRUE(log.ok()) << log.message();
    ASSERT_TRUE((*log)->Append(3, memory::EncodeEpisodeObservations(e)).ok());
    ASSERT_TRUE((*log)->Sync().ok());
  }
  {
    auto o = run.Outbox("torn", OutboxStart::kResume, &bounds);
    ASSERT_TRUE(o.ok()) << o.message();
    EXPECT_EQ((*o)->recovered_memory(), first.own);
  }
  const Outcome rest = RunAgent(&run, "torn", OutboxStart::kResume);
  ASSERT_EQ(rest.preds.size(), whole.preds.size());
  for (size_t i = 0; i < whole.preds.size(); ++i)
    EXPECT_EQ(rest.preds[i].trajectory, whole.preds[i].trajectory) << "episode " << i;
  EXPECT_EQ(ByIndex(rest.own), ByIndex(whole.own));
}

// A damaged memory record in the state directory (whole, so the log's checksum holds, but not a
// memory the codec takes) stops the resume with the file and the reason, rather than navigating
// with a memory that is not the one the run had.
TEST(AgentMemory, ADamagedMemoryRecordIsRefusedNamingTheFileAndTheReason) {
  MemoryRun run;
  const Outcome first = RunAgent(&run, "damaged", OutboxStart::kFresh, 5);
  ASSERT_EQ(first.preds.size(), 5u);
  for (uint8_t type : {uint8_t{3}, uint8_t{4}}) {
    const std::string dir = run.dir.file("damaged-" + std::to_string(type));
    std::filesystem::copy(run.dir.file("damaged"), dir, std::filesystem::copy_options::recursive);
    {
      std::vector<LogRecord> records;
      auto log = RecordLog::Open(dir + "/outbox.log", &records);
      ASSERT_TRUE(log.ok()) << log.message();
      ASSERT_TRUE((*log)->Append(type, "AHM not a memory").ok());
      ASSERT_TRUE((*log)->Sync().ok());
    }
    const memory::MemoryBounds bounds;
    auto o = AgentOutbox::Open(dir, "damaged", 7, static_cast<long>(run.stream.size()), OutboxStart::kResume,
                               &bounds);
    ASSERT_FALSE(o.ok()) << "type " << int(type);
    EXPECT_NE(o.message().find("outbox.log"), std::string::npos) << o.message();
    EXPECT_NE(o.message().find("house memory: record kind"), std::string::npos) << o.message();  // and why
  }
}

TEST(AgentMemory, CompactionKeepsTheMemoryAsStates) {
  MemoryRun run(35);  // about 1,260 episodes: past the compaction threshold of observations
  ASSERT_GT(run.stream.size(), 1100u);
  const Outcome whole = RunAgent(&run, "long", OutboxStart::kFresh);
  ASSERT_EQ(whole.preds.size(), run.stream.size());
  const memory::MemoryBounds bounds;
  auto reopened = run.Outbox("long", OutboxStart::kResume, &bounds);
  ASSERT_TRUE(reopened.ok()) << reopened.message();
  EXPECT_EQ((*reopened)->recovered_memory(), whole.own);
  // Compacted: the log holds states and the observations since, not 1,200 observations.
  std::vector<LogRecord> records;
  {
    reopened->reset();
    auto log = RecordLog::Open(run.dir.file("long") + "/outbox.log", &records);
    ASSERT_TRUE(log.ok()) << log.message();
  }
  long states = 0, observations = 0;
  for (const auto& r : records) {
    states += r.type == 4;
    observations += r.type == 3;
  }
  EXPECT_EQ(states, static_cast<long>(whole.own.size()));
  EXPECT_LT(observations, 1024);
}

// A peer's state, as a hostile or broken one could send it.
HouseMemoryMsg PeerState(const std::string& writer, const std::string& scan, const std::string& vp) {
  memory::BuildingMemory m(scan);
  memory::EpisodeObservations e;
  e.scan = scan;
  e.episode_uid = 1;
  memory::ViewpointObservation o;
  o.vp = vp;
  e.steps.push_back(o);
  m.Feed(e, {});
  return HouseMemoryMsg{scan, writer, m.version(), memory::EncodeBuildingMemory(m)};
}

TEST(AgentMemory, SharedAgentsMergeEachOthersMemoryAndRefuseWhatTheGraphsDoNotHave) {
  MemoryRun run;
  const auto& eps = *run.ds.split("val_unseen");
  const std::string scan = eps.episodes.front().scan;
  const NavGraph* g = run.ds.graphs.find(scan);
  ASSERT_NE(g, nullptr);
  // Disjoint parts of each building: agent a streams part 0, agent b part 1.
  std::vector<int> order;
  for (size_t i = 0; i < eps.episodes.size(); ++i) order.push_back(static_cast<int>(i));
  std::vector<const Episode*> part_a, part_b;
  for (int i : BuildingPartition(eps, order, 0, 2)) part_a.push_back(&eps.episodes[i]);
  for (int i : BuildingPartition(eps, order, 1, 2)) part_b.push_back(&eps.episodes[i]);
  ASSERT_FALSE(part_a.empty());
  ASSERT_EQ(part_a.size() + part_b.size(), eps.episodes.size());

  AgentCore core_a(*run.policy, NavContext{run.enc.get(), &run.tok}, &run.ds.graphs);
  AgentCore core_b(*run.policy, NavContext{run.enc.get(), &run.tok}, &run.ds.graphs);
  auto box_a = AgentOutbox::Open("", "a", 1, 0, OutboxStart::kFresh, nullptr);
  auto box_b = AgentOutbox::Open("", "b", 1, 0, OutboxStart::kFresh, nullptr);
  ASSERT_TRUE(box_a.ok() && box_b.ok());
  AgentOptions oa = run.Options("a", memory::MemoryMode::kShared);
  AgentOptions ob = run.Options("b", memory::MemoryMode::kShared);
  ob.memory_ignore_writers = {"retracted"};
  AgentService a(&core_a, &run.ds.graphs, run.Ports(true), oa, box_a->get());
  AgentService b(&core_b, &run.ds.graphs, run.Ports(true), ob, box_b->get());
  std::atomic<bool> stop{false};
  ASSERT_TRUE(a.Run(part_a, stop).ok());
  // Published once durable, from a's sender thread.
  for (int i = 0; i < 200 && a.stats().memory_published < 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GT(a.stats().memory_published, 0);

  Writer<HouseMemoryMsg>* hostile = run.memory_topic.NewWriter();
  ASSERT_TRUE(hostile->Write(PeerState("liar", scan, "no-such-viewpoint")).ok());
  ASSERT_TRUE(hostile->Write(PeerState("liar", "no-such-building", "x")).ok());
  ASSERT_TRUE(hostile->Write(HouseMemoryMsg{scan, "garbage", 3, "not a memory"}).ok());
  ASSERT_TRUE(hostile->Write(PeerState("retracted", scan, g->id(0))).ok());

  ASSERT_TRUE(b.Run(part_b, stop).ok());
  const AgentStats sb = b.stats();
  EXPECT_GT(sb.memory_peer_states, 0);
  EXPECT_EQ(sb.memory_refused, 3);
  EXPECT_EQ(sb.memory_ignored, 1);
  double unknown = 0, undecodable = 0;
  for (const auto& [name, n] : b.rejected_counters()) {
    if (name == "rejected/house_memory/unknown_id") unknown = n;
    if (name == "rejected/house_memory/undecodable") undecodable = n;
  }
  EXPECT_EQ(unknown, 2);
  EXPECT_EQ(undecodable, 1);
  // b's view of the building holds a's observations too: more than b saw itself.
  const memory::MemoryStore* mb = b.memory();
  ASSERT_NE(mb->own(scan), nullptr);
  EXPECT_EQ(mb->peer_writers(), 1u);  // a only: the liar's states were refused, "retracted" ignored
}

}  // namespace
}  // namespace atena
