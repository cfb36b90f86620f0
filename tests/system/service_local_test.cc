// The agent, learner and oracle services wired over the in-process channel (LocalTopic), each
// role on its own thread as in a deployment but with no transport in between:
//   - a sync run reproduces RunExperiment for the same seed exactly;
//   - with a model per agent, every agent is adapted only by its own episodes;
//   - unanswered label requests time out into a skip or a self label;
//   - a trajectory that does not fit the model is rejected and acked, never applied.
#include <gtest/gtest.h>

#include <thread>

#include "agent/agent_service.h"
#include "common/nav/dataset.h"
#include "common/nav/experiment.h"
#include "common/service/local_channel.h"
#include "learner/learner_service.h"
#include "oracle_console/oracle_service.h"
#include "tests/support/reader_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

// One topic per message type; every role takes its own readers, since a topic fans out.
struct Bus {
  LocalTopic<TrajectoryMsg> traj;
  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<LabelMsg> labels;
  LocalTopic<WeightsMsg> weights;
  LocalTopic<AckMsg> acks;
  LocalTopic<StatusMsg> status;
  LocalTopic<LabelAckMsg> label_acks;
  AgentPorts Agent() {
    return {traj.NewWriter(), weights.NewReader(), acks.NewReader(), status.NewWriter(), status.NewReader()};
  }
  LearnerPorts Learner() {
    return {traj.NewReader(), labels.NewReader(),     requests.NewWriter(), weights.NewWriter(),
            acks.NewWriter(), label_acks.NewWriter(), status.NewWriter(),   status.NewReader()};
  }
  OraclePorts Oracle() { return {requests.NewReader(), labels.NewWriter(), status.NewWriter()}; }
};

using testing::TakeAll;

// Background role loops, stopped and joined on scope exit so that a failed ASSERT cannot leave a
// thread running on a destroyed service.
struct Background {
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  ~Background() { Join(); }
  void Join() {
    stop = true;
    for (auto& t : threads)
      if (t.joinable()) t.join();
  }
};

class ServiceLocalTest : public ::testing::Test {
 protected:
  // One world and base policy for the whole suite: safe to share, as every role clones the policy.
  struct Shared : testing::LoadedWorld {
    testing::TempDir dir;
  };
  static void SetUpTestSuite() {
    s_ = new Shared();
    // 2 houses × 6 paths × 3 instructions = 36 val_unseen episodes
    const Status loaded =
        testing::WriteAndLoadWorld(s_->dir.path(), {2, 2, {2, 1, 6}, {1, 1, 1}}, testing::kTinyPolicy, s_);
    ASSERT_TRUE(loaded.ok()) << loaded.message();
  }
  static void TearDownTestSuite() { delete s_; }
  static const EpisodeSet& Split() { return s_->unseen(); }
  static const GraphSet* Graphs() { return &s_->ds.graphs; }
  static const model::Policy<float>& Base() { return *s_->policy; }
  static NavContext Ctx() { return {&s_->enc, &s_->tok}; }
  static std::vector<const Episode*> Stream(uint64_t seed, int n) {
    std::vector<const Episode*> eps;
    for (int i : EpisodeOrder(Split().episodes.size(), SeedsFor(seed).order, n))
      eps.push_back(&Split().episodes[i]);
    return eps;
  }
  // ATENA with δ at the median mean entropy of the base policy on the stream, so that both routes
  // are taken, and learning rates high enough that adaptation moves the paths (with the defaults,
  // 5e-6 / 1e-7, no path changes within 30 episodes and stale weights would go unnoticed).
  static ExperimentConfig Config(uint64_t seed, int n) {
    ExperimentConfig cfg;
    cfg.adapt.method = adapt::Method::kAtena;
    cfg.adapt.lambda = 0.75;
    cfg.adapt.lr_human = 1e-3;
    cfg.adapt.lr_self = 1e-4;
    AgentCore probe(Base(), Ctx(), Graphs());
    std::vector<float> h;
    for (const Episode* ep : Stream(seed, n)) h.push_back(probe.Navigate(*ep)->mean_entropy());
    std::nth_element(h.begin(), h.begin() + n / 2, h.end());
    cfg.sampling.delta = h[n / 2];
    const ExperimentSeeds s = SeedsFor(seed);
    cfg.order_seed = s.order;
    cfg.oracle.seed = s.oracle;
    cfg.sampling.seed = s.sampling;
    cfg.sampling.total_episodes = n;
    cfg.max_episodes = n;
    return cfg;
  }

  static Shared* s_;
};
ServiceLocalTest::Shared* ServiceLocalTest::s_ = nullptr;

const std::atomic<bool> kNever{false};

TEST_F(ServiceLocalTest, SyncRunEqualsTheInProcessExperiment) {
  const uint64_t seed = 3;
  const int n = 30;
  const ExperimentConfig cfg = Config(seed, n);
  auto ref = RunExperiment(Base(), Ctx(), s_->ds, Split(), cfg);
  ASSERT_TRUE(ref.ok()) << ref.message();
  ASSERT_GT(ref->human_episodes, 0);
  ASSERT_GT(ref->self_episodes, 0);
  // Only a comparison in which the weights change the paths can catch stale weights.
  ExperimentConfig frozen = cfg;
  frozen.adapt.method = adapt::Method::kBase;
  auto base = RunExperiment(Base(), Ctx(), s_->ds, Split(), frozen);
  ASSERT_TRUE(base.ok()) << base.message();
  int moved = 0;
  for (size_t i = 0; i < base->eval.episodes.size(); ++i)
    moved += base->eval.episodes[i].scores.tl != ref->eval.episodes[i].scores.tl;
  ASSERT_GT(moved, 0);

  Bus bus;
  const AgentPorts ap = bus.Agent();
  auto learner = LearnerService::Create(Base(), cfg.adapt, cfg.sampling, bus.Learner(), {});
  ASSERT_TRUE(learner.ok()) << learner.message();
  ScriptedOracle scripted(Graphs(), &Split(), nullptr, cfg.oracle);
  auto created = OracleService::Create(&scripted, Graphs(), bus.Oracle(), {});
  ASSERT_TRUE(created.ok()) << created.message();
  OracleService& oracle = **created;
  AgentCore core(Base(), Ctx(), Graphs(), cfg.max_steps);
  auto outbox = AgentOutbox::Open("", "agent-1", 0, 0, OutboxStart::kFresh);
  ASSERT_TRUE(outbox.ok());
  AgentService agent(&core, Graphs(), ap, {}, outbox->get());
  Background bg;
  bg.threads.emplace_back([&] { (*learner)->Run(bg.stop); });
  bg.threads.emplace_back([&] { oracle.Run(bg.stop); });
  auto preds = agent.Run(Stream(seed, n), kNever);
  bg.Join();  // the learner counts an update only after its ack is out
  ASSERT_TRUE(preds.ok()) << preds.message();
  ASSERT_EQ(preds->size(), static_cast<size_t>(n));

  auto eval = Evaluate(*Graphs(), Split(), *preds, s_->ds.objects_or_null());
  ASSERT_TRUE(eval.ok()) << eval.message();
  ASSERT_EQ(eval->episodes.size(), ref->eval.episodes.size());
  for (size_t i = 0; i < eval->episodes.size(); ++i) {
    const auto &got = eval->episodes[i], &want = ref->eval.episodes[i];
    EXPECT_EQ(got.instr_id, want.instr_id) << i;
    EXPECT_EQ(got.scores.tl, want.scores.tl) << got.instr_id;  // same path ⇒ same length, bit for bit
    EXPECT_EQ(got.scores.ne, want.scores.ne) << got.instr_id;
  }
  EXPECT_EQ(eval->mean.sr, ref->eval.mean.sr);
  EXPECT_EQ(eval->mean.spl, ref->eval.mean.spl);
  EXPECT_EQ(eval->mean.ne, ref->eval.mean.ne);
  EXPECT_EQ(eval->mean.tl, ref->eval.mean.tl);

  const LearnerStats ls = (*learner)->stats();
  EXPECT_EQ(ls.updates, ref->updated_episodes);
  EXPECT_EQ(ls.human_requested, ref->human_episodes);
  EXPECT_EQ(ls.self_labeled, ref->self_episodes);
  EXPECT_EQ(ls.human_answered, ls.human_requested);
  EXPECT_EQ(agent.stats().sync_timeouts, 0);
  EXPECT_EQ(agent.stats().version, static_cast<uint64_t>(ls.updates));
  EXPECT_EQ(oracle.stats().answered, ref->human_episodes);
}

TEST_F(ServiceLocalTest, ModelPerAgentAdaptsEachAgentOnlyWithItsOwnEpisodes) {
  const uint64_t seed = 4;
  const int n = 10;
  const ExperimentConfig cfg = Config(seed, n);
  Bus bus;
  const AgentPorts pa = bus.Agent(), pb = bus.Agent();
  Reader<AckMsg>* ack_tap = bus.acks.NewReader();
  LearnerOptions lo;
  lo.model_per_agent = true;
  auto learner = LearnerService::Create(Base(), cfg.adapt, cfg.sampling, bus.Learner(), lo);
  ASSERT_TRUE(learner.ok()) << learner.message();
  ScriptedOracle scripted(Graphs(), &Split(), nullptr, cfg.oracle);
  auto created = OracleService::Create(&scripted, Graphs(), bus.Oracle(), {});
  ASSERT_TRUE(created.ok()) << created.message();
  OracleService& oracle = **created;
  AgentCore ca(Base(), Ctx(), Graphs()), cb(Base(), Ctx(), Graphs());
  AgentOptions oa, ob;
  oa.agent_id = "a";
  ob.agent_id = "b";
  auto xa = AgentOutbox::Open("", oa.agent_id, 0, 0, OutboxStart::kFresh);
  auto xb = AgentOutbox::Open("", ob.agent_id, 0, 0, OutboxStart::kFresh);
  ASSERT_TRUE(xa.ok() && xb.ok());
  AgentService a(&ca, Graphs(), pa, oa, xa->get()), b(&cb, Graphs(), pb, ob, xb->get());
  Background bg;
  bg.threads.emplace_back([&] { (*learner)->Run(bg.stop); });
  bg.threads.emplace_back([&] { oracle.Run(bg.stop); });
  auto preds_a = a.Run(Stream(seed, n), kNever);
  auto preds_b = b.Run(Stream(seed, n), kNever);
  bg.Join();
  ASSERT_TRUE(preds_a.ok()) << preds_a.message();
  ASSERT_TRUE(preds_b.ok()) << preds_b.message();

  EXPECT_EQ(a.model_id(), "a");
  EXPECT_EQ(b.model_id(), "b");
  int acks_a = 0, acks_b = 0;
  for (const AckMsg& m : TakeAll(ack_tap)) {
    EXPECT_EQ(m.model_id, m.agent_id);
    if (!m.pending) (m.agent_id == "a" ? acks_a : acks_b)++;  // a human-routed episode is acked twice
  }
  EXPECT_EQ(acks_a, n);
  EXPECT_EQ(acks_b, n);
  ASSERT_NE((*learner)->model("a"), nullptr);
  ASSERT_NE((*learner)->model("b"), nullptr);
  EXPECT_EQ((*learner)->model(kSharedModelId), nullptr);

  const LearnerStats ls = (*learner)->stats();
  const uint64_t va = a.stats().version, vb = b.stats().version;
  EXPECT_GT(va, 0u);
  EXPECT_EQ(va, (*learner)->model("a")->version());
  EXPECT_EQ(vb, (*learner)->model("b")->version());
  EXPECT_EQ(b.stats().initial_version, 0u);
  EXPECT_EQ(vb, static_cast<uint64_t>(ls.updates) - va);  // b's own updates, not a's + b's
  // b starts from the base policy and sees the same stream as a, so with isolated models it
  // must retrace a's run exactly.
  ASSERT_EQ(preds_b->size(), preds_a->size());
  for (size_t i = 0; i < preds_a->size(); ++i)
    EXPECT_EQ((*preds_b)[i].trajectory, (*preds_a)[i].trajectory) << (*preds_a)[i].instr_id;
}

TEST_F(ServiceLocalTest, UnansweredLabelRequestsTimeOutIntoSkipOrSelfLabel) {
  const int n = 5;
  for (bool to_self : {false, true}) {
    SCOPED_TRACE(to_self ? "timeout → self" : "timeout → skip");
    Bus bus;  // no oracle: nobody answers the label requests
    const AgentPorts ap = bus.Agent();
    Reader<LabelRequestMsg>* req_tap = bus.requests.NewReader();
    adapt::AdaptConfig ac;  // ATENA, default settings
    adapt::SamplingConfig sc;
    sc.kind = adapt::Sampling::kAll;
    LearnerOptions lo;
    lo.label_timeout_s = 0.2;
    lo.timeout_to_self = to_self;
    auto learner = LearnerService::Create(Base(), ac, sc, bus.Learner(), lo);
    ASSERT_TRUE(learner.ok()) << learner.message();
    AgentCore core(Base(), Ctx(), Graphs());
    AgentOptions ao;
    ao.sync_timeout_s = 60;  // far above the label timeout: the learner's ack must end each wait
    auto outbox = AgentOutbox::Open("", ao.agent_id, 0, 0, OutboxStart::kFresh);
    ASSERT_TRUE(outbox.ok());
    AgentService agent(&core, Graphs(), ap, ao, outbox->get());
    Background bg;
    bg.threads.emplace_back([&] { (*learner)->Run(bg.stop); });
    auto preds = agent.Run(Stream(5, n), kNever);
    bg.Join();
    ASSERT_TRUE(preds.ok()) << preds.message();
    EXPECT_EQ(preds->size(), static_cast<size_t>(n));
    EXPECT_EQ(agent.stats().sync_timeouts, 0);

    const LearnerStats ls = (*learner)->stats();
    EXPECT_EQ(ls.human_requested, n);
    EXPECT_EQ(ls.human_answered, 0);
    EXPECT_EQ(ls.pending_human, 0);
    int opened = 0, closed_by_timeout = 0;
    for (const LabelRequestMsg& r : TakeAll(req_tap)) (r.open ? opened : closed_by_timeout) += 1;
    EXPECT_EQ(opened, n);
    EXPECT_EQ(closed_by_timeout, n);
    if (!to_self) {
      EXPECT_EQ(ls.timeouts_skipped, n);
      EXPECT_EQ(ls.timeouts_self, 0);
      EXPECT_EQ(ls.updates, 0);
      EXPECT_EQ(agent.stats().version, 0u);
    } else {
      EXPECT_EQ(ls.timeouts_self, n);
      EXPECT_EQ(ls.timeouts_skipped, 0);
      EXPECT_GT(ls.updates, 0);
      EXPECT_EQ(agent.stats().version, static_cast<uint64_t>(ls.updates));
    }
  }
}

TEST_F(ServiceLocalTest, TrajectoryOfTheWrongFeatureWidthIsRejectedAndAckedNotApplied) {
  Bus bus;
  Writer<TrajectoryMsg>* inject = bus.traj.NewWriter();
  Reader<AckMsg>* ack_tap = bus.acks.NewReader();
  Reader<WeightsMsg>* weights_tap = bus.weights.NewReader();
  adapt::AdaptConfig ac;
  adapt::SamplingConfig sc;
  sc.kind = adapt::Sampling::kNone;  // a valid trajectory is self-labeled and updates at once
  auto learner = LearnerService::Create(Base(), ac, sc, bus.Learner(), {});
  ASSERT_TRUE(learner.ok()) << learner.message();
  ASSERT_EQ(TakeAll(weights_tap).size(), 1u);  // the initial v0

  AgentCore core(Base(), Ctx(), Graphs());
  auto traj = core.Navigate(Split().episodes[0]);
  ASSERT_TRUE(traj.ok()) << traj.message();
  TrajectoryMsg bad;
  bad.agent_id = "rogue";
  bad.episode_uid = 1;
  bad.traj = *traj;
  for (auto& s : bad.traj.steps) {
    s.features.conservativeResize(Eigen::NoChange, s.features.cols() + 1);
    s.features.col(s.features.cols() - 1).setZero();
  }
  ASSERT_TRUE(inject->Write(bad).ok());
  (*learner)->Poll();

  LearnerStats ls = (*learner)->stats();
  EXPECT_EQ(ls.received, 1);
  EXPECT_EQ(ls.rejected, 1);
  EXPECT_EQ(ls.updates, 0);
  EXPECT_EQ(ls.self_labeled + ls.human_requested, 0);  // never routed
  EXPECT_EQ((*learner)->model(kSharedModelId)->version(), 0u);
  EXPECT_TRUE(TakeAll(weights_tap).empty());
  auto acks = TakeAll(ack_tap);  // a sync agent must not wait for an update that never comes
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].agent_id + "/" + std::to_string(acks[0].episode_uid), "rogue/1");
  EXPECT_FALSE(acks[0].updated);
  EXPECT_EQ(acks[0].weights_version, 0u);

  // The same episode with the right width is applied: the rejection above was the width's doing.
  TrajectoryMsg good = bad;
  good.episode_uid = 2;
  good.traj = *traj;
  ASSERT_TRUE(inject->Write(good).ok());
  (*learner)->Poll();
  ls = (*learner)->stats();
  EXPECT_EQ(ls.rejected, 1);
  EXPECT_EQ(ls.updates, 1);
  EXPECT_EQ((*learner)->model(kSharedModelId)->version(), 1u);
  acks = TakeAll(ack_tap);
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_TRUE(acks[0].updated);
  EXPECT_EQ(acks[0].weights_version, 1u);
  EXPECT_EQ(TakeAll(weights_tap).size(), 1u);
}

}  // namespace
}  // namespace atena

namespace atena {
namespace {

// A second agent started with an id that is live would cross the first one's acks: refused.
TEST_F(ServiceLocalTest, AnAgentWhoseIdIsLiveIsRefused) {
  Bus bus;
  const AgentPorts ap = bus.Agent();
  Writer<StatusMsg>* other = bus.status.NewWriter();
  StatusMsg beat;
  beat.id = "agent-1";
  beat.instance = 7;
  beat.role = kRoleAgent;
  beat.health = "ok";
  beat.unix_ms = UnixMs();
  ASSERT_TRUE(other->Write(beat).ok());
  AgentCore core(Base(), Ctx(), Graphs());
  auto outbox = AgentOutbox::Open("", "agent-1", 0, 0, OutboxStart::kFresh);
  ASSERT_TRUE(outbox.ok());
  AgentOptions ao;
  ao.unique_check_s = 0.3;
  AgentService agent(&core, Graphs(), ap, ao, outbox->get());
  auto r = agent.Run(Stream(3, 2), kNever);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.message().find("another agent with id 'agent-1'"), std::string::npos) << r.message();
  EXPECT_EQ(agent.stats().episodes, 0);
}

}  // namespace
}  // namespace atena
