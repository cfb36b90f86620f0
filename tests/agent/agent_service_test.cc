// The agent role's navigation thread in async mode never waits for the disk: with every outbox
// fdatasync taking 150 ms, no gap between two navigations comes near it, while every trajectory
// a reader receives was already durable, and the run ends with all of them durable. An ack that
// never arrives (volatile, written before a reader matched) is asked for again by resending.
#include "agent/agent_service.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <thread>

#include "common/nav/dataset.h"
#include "common/nav/experiment.h"
#include "common/nav/observation.h"
#include "common/service/channel.h"
#include "common/service/local_channel.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

// The learner's side of the trajectory topic: notes whether each sample was durable when written.
struct PublishedCheck final : Writer<TrajectoryMsg> {
  explicit PublishedCheck(const AgentOutbox* o) : outbox(o) {}
  Status Write(const TrajectoryMsg& m) override {
    ++written;
    if (outbox->FindDurable(m.episode_uid) == nullptr) ++not_durable;
    return Status::Ok();
  }
  int matched() const override { return 1; }
  Status Flush(double) override { return Status::Ok(); }
  const AgentOutbox* outbox;
  std::atomic<int> written{0}, not_durable{0};
};

// A generated world, a small untrained policy and the first `episodes` episodes of val_unseen.
struct SmallRun : testing::LoadedWorld {
  testing::TempDir dir;
  std::unique_ptr<AgentCore> core;
  std::vector<const Episode*> stream;
  explicit SmallRun(size_t episodes) {
    const Status loaded = testing::WriteAndLoadWorld(dir.file("world"), {1, 2, {2, 1, 6}, {1, 1, 1}},
                                                     testing::kTinyPolicy, this);
    EXPECT_TRUE(loaded.ok()) << loaded.message();
    if (!loaded.ok()) return;  // stream stays empty
    core = std::make_unique<AgentCore>(*policy, NavContext{&enc, &tok}, &ds.graphs);
    const EpisodeSet& split = unseen();
    for (size_t i = 0; i < episodes && i < split.episodes.size(); ++i) stream.push_back(&split.episodes[i]);
  }
  // A fresh outbox of agent-1 for the whole stream.
  Result<std::unique_ptr<AgentOutbox>> OpenOutbox() const {
    return AgentOutbox::Open(dir.file("agent-1"), "agent-1", 1, static_cast<long>(stream.size()),
                             OutboxStart::kFresh);
  }
};

// The learner's other topics, inside the process; the test gives the trajectories' reader.
struct LearnerTopics {
  LocalTopic<WeightsMsg> weights;
  LocalTopic<AckMsg> acks;
  AgentPorts Ports(Writer<TrajectoryMsg>* trajectories) {
    return {trajectories, weights.NewReader(), acks.NewReader(), nullptr, nullptr};
  }
};

// An async agent that starts at once (no heartbeats here to listen to for another live agent-1).
AgentOptions AsyncOptions() {
  AgentOptions ao;
  ao.sync = false;
  ao.unique_check_s = 0;
  return ao;
}

TEST(AgentService, AsyncNavigationDoesNotWaitForTheOutboxSync) {
  SmallRun run(12);
  const auto& stream = run.stream;
  ASSERT_GE(stream.size(), 10u);

  auto outbox = run.OpenOutbox();
  ASSERT_TRUE(outbox.ok()) << outbox.message();
  AgentOutbox* o = outbox->get();
  std::atomic<int> syncs{0};
  o->SetBeforeSyncHookForTest([&] {
    ++syncs;
    std::this_thread::sleep_for(std::chrono::milliseconds(150));  // a slow disk
  });
  PublishedCheck published(o);
  LearnerTopics topics;
  const AgentPorts ports = topics.Ports(&published);

  AgentOptions ao = AsyncOptions();
  ao.drain_timeout_s = 0;  // no learner acknowledges: the trajectories stay in the outbox
  std::atomic<bool> stop{false};
  std::vector<Prediction> preds;
  {
    AgentService agent(run.core.get(), &run.ds.graphs, ports, ao, o);
    auto r = agent.Run(stream, stop);
    ASSERT_TRUE(r.ok()) << r.message();
    preds = *r;
    const AgentStats& s = agent.stats();
    ASSERT_EQ(s.stall_ms.size(), stream.size());
    const double longest = *std::max_element(s.stall_ms.begin(), s.stall_ms.end());
    EXPECT_LT(longest, 100.0) << "the navigation thread waited for a 150 ms fdatasync";
    EXPECT_EQ(s.max_stall_ms, longest);
    EXPECT_LT(*std::max_element(s.handoff_ms.begin(), s.handoff_ms.end()), 50.0);
    EXPECT_TRUE(s.backlog_ms.empty());
    if (!s.blocked_ms.empty()) {  // Linux: the thread could run all along
      EXPECT_LT(*std::max_element(s.blocked_ms.begin(), s.blocked_ms.end()), 100.0);
    }
  }
  EXPECT_GE(syncs.load(), 1);
  EXPECT_EQ(preds.size(), stream.size());
  // Run returned only once everything was durable: all of it is publishable now.
  EXPECT_EQ(o->Unacked().size(), stream.size());
  EXPECT_EQ(published.not_durable.load(), 0) << "a trajectory was published before its sync";
  EXPECT_GT(published.written.load(), 0);
}

// The learner's side for the resend test: acknowledges every trajectory at once, except that the
// first ack of one episode is lost.
struct AckingLearner final : Writer<TrajectoryMsg> {
  Status Write(const TrajectoryMsg& m) override {
    std::lock_guard<std::mutex> lock(mu);
    const int n = ++writes[m.episode_uid];
    if (m.episode_uid == lose_first && n == 1) return Status::Ok();
    if (holding) {
      held.push_back(m);
      return Status::Ok();
    }
    return Ack(m, n);
  }
  // A learner that answers late: everything held so far, then everything at once.
  void Release() {
    std::lock_guard<std::mutex> lock(mu);
    holding = false;
    for (const auto& m : held) EXPECT_TRUE(Ack(m, 1).ok());
    held.clear();
  }
  Status Ack(const TrajectoryMsg& m, int n) {
    AckMsg a;
    a.agent_id = m.agent_id;
    a.episode_uid = m.episode_uid;
    a.model_id = kSharedModelId;
    a.duplicate = n > 1;
    a.learner_id = "learner";
    a.learner_epoch = 1;
    return acks->Write(a);
  }
  int matched() const override { return 1; }
  Status Flush(double) override { return Status::Ok(); }
  Writer<AckMsg>* acks = nullptr;
  uint64_t lose_first = 0;
  bool holding = false;
  std::vector<TrajectoryMsg> held;
  std::mutex mu;
  std::map<uint64_t, int> writes;
};

// A learner that takes longer than the resend interval's tick to send its first ack is not
// probed: quiet is counted from the start, not from the steady clock's epoch.
TEST(AgentService, ALateFirstAckIsNotMistakenForALostOne) {
  SmallRun run(6);
  ASSERT_EQ(run.stream.size(), 6u);
  auto outbox = run.OpenOutbox();
  ASSERT_TRUE(outbox.ok()) << outbox.message();
  LearnerTopics topics;
  AckingLearner learner;
  learner.acks = topics.acks.NewWriter();
  learner.holding = true;
  const AgentPorts ports = topics.Ports(&learner);
  AgentOptions ao = AsyncOptions();
  ao.resend_s = 5;
  ao.drain_timeout_s = 20;
  std::atomic<bool> stop{false};
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    learner.Release();
  });
  AgentService agent(run.core.get(), &run.ds.graphs, ports, ao, outbox->get());
  auto r = agent.Run(run.stream, stop);
  late.join();
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(agent.stats().backlog_left, 0);
  EXPECT_EQ(agent.stats().resent, 0);
  for (const auto& [uid, n] : learner.writes) EXPECT_EQ(n, 1) << "episode " << (uid & 0xffffffffu);
}

TEST(AgentService, ALostAckIsAskedForAgainByResending) {
  SmallRun run(6);
  const auto& stream = run.stream;
  ASSERT_EQ(stream.size(), 6u);

  auto outbox = run.OpenOutbox();
  ASSERT_TRUE(outbox.ok()) << outbox.message();
  LearnerTopics topics;
  AckingLearner learner;
  learner.acks = topics.acks.NewWriter();
  learner.lose_first = EpisodeUid((*outbox)->run_id(), 3);
  const AgentPorts ports = topics.Ports(&learner);
  AgentOptions ao = AsyncOptions();
  ao.resend_s = 0.5;
  ao.drain_timeout_s = 20;
  std::atomic<bool> stop{false};
  const auto t0 = std::chrono::steady_clock::now();
  AgentService agent(run.core.get(), &run.ds.graphs, ports, ao, outbox->get());
  auto r = agent.Run(stream, stop);
  ASSERT_TRUE(r.ok()) << r.message();
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(agent.stats().backlog_left, 0) << "the episode whose ack was lost is still unacknowledged";
  EXPECT_LT(took, 10.0) << "waited for the drain timeout instead of resending";
  EXPECT_EQ(learner.writes.at(learner.lose_first), 2);
  for (const auto& [uid, n] : learner.writes) {
    if (uid == learner.lose_first) continue;
    EXPECT_EQ(n, 1) << "episode " << (uid & 0xffffffffu) << " was resent needlessly";
  }
  EXPECT_EQ(agent.stats().resent, 1);
}

}  // namespace
}  // namespace atena
