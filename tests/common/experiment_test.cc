// The in-process experiment and the scripted oracle on a small generated world: ground truth,
// label noise and latency, routing counts, and determinism of whole runs for a seed.
#include "common/nav/experiment.h"

#include <gtest/gtest.h>

#include "proto/config.pb.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

class ExperimentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const Status written = testing::WriteGeneratedWorld(dir_->path(), {3, 2, {4, 2, 6}, {4, 2, 6}});
    ASSERT_TRUE(written.ok()) << written.message();
  }
  static void TearDownTestSuite() { delete dir_; }

  static Dataset Load(Task task) {
    auto ds = LoadDataset(WorldSpec(dir_->path(), task, {"val_unseen"}));
    EXPECT_TRUE(ds.ok()) << ds.message();
    return std::move(ds).value();
  }
  static std::unique_ptr<model::Policy<float>> SmallPolicy(const ObservationEncoder& enc,
                                                           const Tokenizer& tok, bool grounding) {
    model::PolicyConfig c = testing::MakePolicyConfig(testing::kTinyPolicy, tok, enc);
    c.object_dim = grounding ? enc.object_feature_dim() : 0;
    return std::make_unique<model::Policy<float>>(c);
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ExperimentTest::dir_ = nullptr;

Trajectory PathOf(const NavGraph& g, const Episode& ep) {
  Trajectory t;
  t.instr_id = ep.instr_id;
  for (const auto& vp : ep.path) t.path.push_back(g.index_of(vp));
  return t;
}

TEST_F(ExperimentTest, OracleTruthNoiseAndLatency) {
  for (Task task : {Task::kR2R, Task::kReverie}) {
    Dataset ds = Load(task);
    const EpisodeSet& eps = *ds.split("val_unseen");
    ScriptedOracle exact(&ds.graphs, &eps, ds.objects_or_null(), {});
    OracleConfig noisy_cfg;
    noisy_cfg.flip_rate = 1.0;
    noisy_cfg.latency_mean_s = 2.0;
    ScriptedOracle noisy(&ds.graphs, &eps, ds.objects_or_null(), noisy_cfg);
    double latency = 0;
    for (const auto& ep : eps.episodes) {
      const NavGraph& g = *ds.graphs.find(ep.scan);
      Trajectory ref = PathOf(g, ep);
      EXPECT_TRUE(*exact.Truth(ref)) << ep.instr_id;  // the reference path succeeds
      Trajectory stay = ref;
      stay.path.resize(1);  // stopping at the start fails (goals are ≥ 4 hops away)
      if (task == Task::kR2R) {
        EXPECT_FALSE(*exact.Truth(stay)) << ep.instr_id;
      }
      auto a = noisy.Answer(ref);
      ASSERT_TRUE(a.ok());
      EXPECT_TRUE(a->truth);
      EXPECT_FALSE(a->success);  // flip rate 1: always the wrong label
      latency += a->latency_s;
    }
    EXPECT_NEAR(latency / eps.episodes.size(), 2.0, 1.0);
    Trajectory unknown;
    unknown.instr_id = "nope";
    unknown.path = {0};
    EXPECT_FALSE(exact.Truth(unknown).ok());
  }
  OracleConfig bad;
  bad.flip_rate = 2;
  EXPECT_FALSE(ValidateOracleConfig(bad).ok());
}

TEST_F(ExperimentTest, RunsAreDeterministicForASeedAndCountRoutes) {
  Dataset ds = Load(Task::kReverie);
  ObservationEncoder enc(ds.objects_or_null(), 8);
  std::vector<std::string> texts;
  for (const auto& e : ds.split("val_unseen")->episodes) texts.push_back(e.instruction);
  Tokenizer tok = Tokenizer::Build(texts, 1);
  auto policy = SmallPolicy(enc, tok, true);
  NavContext ctx{&enc, &tok};
  ExperimentConfig cfg;
  cfg.adapt.method = adapt::Method::kAtena;
  cfg.adapt.lr_human = 1e-3;
  cfg.adapt.lr_self = 1e-4;
  cfg.sampling.delta = 0.8;
  auto a = RunExperiment(*policy, ctx, ds, *ds.split("val_unseen"), cfg);
  auto b = RunExperiment(*policy, ctx, ds, *ds.split("val_unseen"), cfg);
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a->episodes, static_cast<int>(ds.split("val_unseen")->episodes.size()));
  EXPECT_EQ(a->human_episodes + a->self_episodes, a->episodes);  // atena labels every episode
  EXPECT_EQ(a->updated_episodes, a->episodes);
  EXPECT_EQ(a->self_all.total(), a->episodes);
  // The calibration record agrees with the confusion counts: one (σ, truth) per prediction,
  // σ > 0.5 exactly where the head predicted success.
  ASSERT_EQ(a->self_prob.size(), static_cast<size_t>(a->episodes));
  ASSERT_EQ(a->self_truth.size(), a->self_prob.size());
  int tp = 0, tn = 0;
  for (size_t i = 0; i < a->self_prob.size(); ++i) {
    EXPECT_GE(a->self_prob[i], 0.0);
    EXPECT_LE(a->self_prob[i], 1.0);
    tp += a->self_prob[i] > 0.5 && a->self_truth[i];
    tn += a->self_prob[i] <= 0.5 && !a->self_truth[i];
  }
  EXPECT_EQ(tp, a->self_all.tp);
  EXPECT_EQ(tn, a->self_all.tn);
  EXPECT_EQ(a->eval.mean.sr, b->eval.mean.sr);
  EXPECT_EQ(a->eval.mean.spl, b->eval.mean.spl);
  EXPECT_EQ(a->eval.mean.rgs, b->eval.mean.rgs);
  EXPECT_EQ(a->human_episodes, b->human_episodes);
  ASSERT_EQ(a->eval.episodes.size(), b->eval.episodes.size());
  for (size_t i = 0; i < a->eval.episodes.size(); ++i)
    EXPECT_EQ(a->eval.episodes[i].instr_id, b->eval.episodes[i].instr_id);

  ExperimentConfig other = cfg;
  other.order_seed = 2;
  auto c = RunExperiment(*policy, ctx, ds, *ds.split("val_unseen"), other);
  ASSERT_TRUE(c.ok());
  bool same_order = true;
  for (size_t i = 0; i < a->eval.episodes.size(); ++i)
    same_order &= a->eval.episodes[i].instr_id == c->eval.episodes[i].instr_id;
  EXPECT_FALSE(same_order);

  ExperimentConfig meo = cfg;
  meo.adapt.method = adapt::Method::kMeoAl;
  auto m = RunExperiment(*policy, ctx, ds, *ds.split("val_unseen"), meo);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->self_episodes, 0);
  EXPECT_EQ(m->updated_episodes, m->human_episodes);  // MEO*: only human-labeled episodes update

  ExperimentConfig base = cfg;
  base.adapt.method = adapt::Method::kBase;
  auto z = RunExperiment(*policy, ctx, ds, *ds.split("val_unseen"), base);
  ASSERT_TRUE(z.ok());
  EXPECT_EQ(z->human_episodes, 0);
  EXPECT_EQ(z->updated_episodes, 0);
}

// Long streams, the safeguards' counters and the human-time cost (the adaptation experiment's measures).
struct R2RRun {
  Dataset ds;
  std::unique_ptr<ObservationEncoder> enc;
  Tokenizer tok;
  std::unique_ptr<model::Policy<float>> policy;
  NavContext ctx() const { return {enc.get(), &tok}; }
  const EpisodeSet& split() const { return *ds.split("val_unseen"); }
};

class ExperimentStreamTest : public ExperimentTest {
 protected:
  static R2RRun MakeRun() {
    R2RRun r{Load(Task::kR2R), nullptr, {}, nullptr};
    r.enc = std::make_unique<ObservationEncoder>(r.ds.objects_or_null(), 8);
    std::vector<std::string> texts;
    for (const auto& e : r.split().episodes) texts.push_back(e.instruction);
    r.tok = Tokenizer::Build(texts, 1);
    r.policy = SmallPolicy(*r.enc, r.tok, false);
    return r;
  }
  static ExperimentConfig Atena() {
    ExperimentConfig cfg;
    cfg.adapt.method = adapt::Method::kAtena;
    cfg.adapt.lr_human = 1e-3;
    cfg.adapt.lr_self = 1e-4;
    cfg.sampling.delta = 0.8;
    return cfg;
  }
};

TEST_F(ExperimentStreamTest, PassOneOfALongStreamIsTheSinglePassRun) {
  R2RRun r = MakeRun();
  ExperimentConfig one = Atena(), two = Atena();
  two.passes = 2;
  auto a = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), one);
  auto b = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), two);
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(b.ok()) << b.message();
  const int n = static_cast<int>(r.split().episodes.size());
  ASSERT_EQ(a->passes.size(), 1u);
  ASSERT_EQ(b->passes.size(), 2u);
  EXPECT_EQ(b->episodes, 2 * n);
  EXPECT_EQ(b->eval.count, 2 * n);
  ASSERT_EQ(b->eval.episodes.size(), static_cast<size_t>(2 * n));
  ASSERT_EQ(b->success.size(), static_cast<size_t>(2 * n));
  // The first pass is exactly the one-pass run: same learner state, same episodes, same arithmetic.
  const PassResult& p1 = b->passes[0];
  EXPECT_EQ(p1.eval.mean.sr, a->eval.mean.sr);
  EXPECT_EQ(p1.eval.mean.spl, a->eval.mean.spl);
  EXPECT_EQ(p1.eval.mean.ne, a->eval.mean.ne);
  EXPECT_EQ(p1.eval.mean.tl, a->eval.mean.tl);
  EXPECT_EQ(p1.human_episodes, a->human_episodes);
  EXPECT_EQ(p1.steps, a->total_steps);
  EXPECT_EQ(p1.eval.mean.sr, a->passes[0].eval.mean.sr);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(b->eval.episodes[i].instr_id, a->eval.episodes[i].instr_id);
    EXPECT_EQ(b->eval.episodes[n + i].instr_id, a->eval.episodes[i].instr_id);  // the same order again
    EXPECT_EQ(b->success[i], a->success[i]);
  }
  // The whole-run figures are the passes'.
  EXPECT_EQ(b->human_episodes, b->passes[0].human_episodes + b->passes[1].human_episodes);
  EXPECT_EQ(b->total_steps, b->passes[0].steps + b->passes[1].steps);
  EXPECT_NEAR(b->eval.mean.sr, (b->passes[0].eval.mean.sr + b->passes[1].eval.mean.sr) / 2, 1e-9);
  int successes = 0;
  for (uint8_t s : b->success) successes += s;
  EXPECT_NEAR(100.0 * successes / (2 * n), b->eval.mean.sr, 1e-9);
  EXPECT_DOUBLE_EQ(b->steps_per_episode(), static_cast<double>(b->total_steps) / (2 * n));

  ExperimentConfig none = Atena();
  none.passes = 0;
  auto z = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), none);
  EXPECT_EQ(z.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(z.message().find("passes"), std::string::npos) << z.message();
  EXPECT_EQ(ExperimentConfig().passes, proto::Bench().passes());  // the schema's default is the struct's
}

TEST_F(ExperimentStreamTest, TheStreamIndexKeepsCountingAcrossPasses) {
  // Consecutive sampling asks people about the first half of the stream: with two passes that is
  // the whole first pass and nothing of the second (an index restarting at 0 would ask again).
  R2RRun r = MakeRun();
  ExperimentConfig cfg = Atena();
  cfg.passes = 2;
  cfg.sampling.kind = adapt::Sampling::kConsecutive;
  cfg.sampling.fraction = 0.5;
  auto res = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), cfg);
  ASSERT_TRUE(res.ok()) << res.message();
  const int n = static_cast<int>(r.split().episodes.size());
  EXPECT_EQ(res->passes[0].human_episodes, n);
  EXPECT_EQ(res->passes[1].human_episodes, 0);
}

TEST_F(ExperimentStreamTest, GatedSelfLabelsAreCountedAndLeftOutOfTheUsedSelfLabels) {
  R2RRun r = MakeRun();
  ExperimentConfig open = Atena(), shut = Atena();
  shut.adapt.self_margin = 0.5;  // |σ − 0.5| never reaches 0.5: every self-label is gated
  auto a = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), open);
  auto b = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), shut);
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(b.ok()) << b.message();
  ASSERT_GT(a->self_episodes, 0);
  EXPECT_EQ(a->gated_episodes, 0);
  EXPECT_EQ(a->self_routed.total(), a->self_episodes);  // the paper's ATENA uses every self-label
  ASSERT_GT(b->self_episodes, 0);
  EXPECT_EQ(b->gated_episodes, b->self_episodes);
  EXPECT_EQ(b->self_routed.total(), 0);
  EXPECT_EQ(b->self_all.total(), b->episodes);        // the head still predicts on every episode
  EXPECT_EQ(b->updated_episodes, b->human_episodes);  // only people's labels updated
}

TEST_F(ExperimentStreamTest, RollbacksFollowTheGuardsRule) {
  // Every episode to the oracle, half its answers flipped, a window of one label and a tiny z:
  // the reference is the first label, and when that is "success" every later "failure" label is
  // a rollback. The labels follow from the run's SR series and the oracle's flips (a flip shows
  // on the reference path, which always succeeds).
  R2RRun r = MakeRun();
  const int n = static_cast<int>(r.split().episodes.size());
  bool checked = false;
  for (uint64_t seed = 1; seed <= 20 && !checked; ++seed) {
    ExperimentConfig cfg = Atena();
    cfg.order_seed = seed;
    cfg.passes = 2;
    cfg.sampling.kind = adapt::Sampling::kAll;
    cfg.oracle.flip_rate = 0.5;
    cfg.adapt.guard_window = 1;
    cfg.adapt.guard_z = 1e-6;
    auto res = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), cfg);
    ASSERT_TRUE(res.ok()) << res.message();
    ScriptedOracle oracle(&r.ds.graphs, &r.split(), nullptr, cfg.oracle);
    const std::vector<int> order = EpisodeOrder(n, cfg.order_seed, 0);
    std::vector<bool> label;
    for (int i = 0; i < 2 * n; ++i) {
      const Episode& ep = r.split().episodes[order[i % n]];
      auto ref = oracle.Answer(PathOf(*r.ds.graphs.find(ep.scan), ep));
      ASSERT_TRUE(ref.ok());
      const bool flipped = !ref->success;
      label.push_back(flipped != (res->success[i] != 0));
    }
    int expected = 0;
    if (label[0])
      for (int i = 1; i < 2 * n; ++i) expected += label[i] ? 0 : 1;
    EXPECT_EQ(res->rollbacks, expected) << "seed " << seed;
    EXPECT_EQ(res->rollbacks, res->passes[0].rollbacks + res->passes[1].rollbacks);
    checked = expected > 0;
  }
  EXPECT_TRUE(checked) << "no seed gave a run with rollbacks";
  ExperimentConfig off = Atena();
  off.sampling.kind = adapt::Sampling::kAll;
  off.oracle.flip_rate = 0.5;
  auto res = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), off);
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res->rollbacks, 0);  // the guard is off by default
}

TEST_F(ExperimentStreamTest, HumanTimeIsTheSumOfTheOraclesLatencyDraws) {
  R2RRun r = MakeRun();
  ExperimentConfig cfg = Atena();
  cfg.passes = 2;
  cfg.sampling.kind = adapt::Sampling::kAll;
  cfg.oracle.latency_mean_s = 7.0;
  cfg.oracle.latency_max_s = 20.0;
  cfg.oracle.seed = 11;
  auto res = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), cfg);
  ASSERT_TRUE(res.ok()) << res.message();
  // The delay is drawn per (seed, instr_id, attempt), whatever the path: the distributed
  // oracle's draw for the same episodes.
  ScriptedOracle oracle(&r.ds.graphs, &r.split(), nullptr, cfg.oracle);
  double expected = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (int idx : EpisodeOrder(r.split().episodes.size(), cfg.order_seed, 0)) {
      const Episode& ep = r.split().episodes[idx];
      auto a = oracle.Answer(PathOf(*r.ds.graphs.find(ep.scan), ep));
      ASSERT_TRUE(a.ok());
      EXPECT_LE(a->latency_s, 20.0);
      expected += a->latency_s;
    }
  EXPECT_GT(expected, 0);
  EXPECT_NEAR(res->person_seconds, expected, 1e-9 * expected);
  EXPECT_NEAR(res->passes[0].person_seconds, expected / 2, 1e-9 * expected);
  EXPECT_DOUBLE_EQ(res->labels_per_person_hour(), 3600.0 * res->episodes / res->person_seconds);

  // Only the episodes people answer cost time.
  ExperimentConfig some = cfg;
  some.sampling.kind = adapt::Sampling::kUncertainty;
  auto part = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), some);
  ASSERT_TRUE(part.ok());
  ASSERT_GT(part->human_episodes, 0);
  ASSERT_LT(part->human_episodes, part->episodes);
  EXPECT_LT(part->person_seconds, expected);
  ExperimentConfig at_once = cfg;
  at_once.oracle.latency_mean_s = 0;
  auto zero = RunExperiment(*r.policy, r.ctx(), r.ds, r.split(), at_once);
  ASSERT_TRUE(zero.ok());
  EXPECT_EQ(zero->person_seconds, 0);
  EXPECT_EQ(zero->labels_per_person_hour(), 0);
}

}  // namespace
}  // namespace atena
