// The in-process experiment and the scripted oracle on a small generated world: ground truth,
// label noise and latency, routing counts, and determinism of whole runs for a seed.
#include "common/nav/experiment.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace atena
