// The learner's typed resume state: what SaveLearnerState writes, LoadLearnerState gives back
// exactly (policy, version, sampler position, ATENA's self-prediction head); a torn, flipped or
// foreign file is refused with the right code and never half-loaded; a state of another model
// or method does not fit.
#include "learner/learner_state.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/nav/dataset.h"
#include "common/nav/observation.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

class LearnerStateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::MakeWorldAndCheckpoint(dir_.file("world"), ckpt_);
    auto base = LoadCheckpoint(ckpt_);
    ASSERT_TRUE(base.ok()) << base.message();
    base_ = std::move(base).value();
    auto ds = LoadDataset(WorldSpec(dir_.file("world"), Task::kR2R, {"val_unseen"}));
    ASSERT_TRUE(ds.ok()) << ds.message();
    ds_ = std::move(ds).value();
    enc_ = std::make_unique<ObservationEncoder>(ds_.objects_or_null(), base_.meta.visual_dim);
  }

  // A learner core adapted on `n` episodes with alternating human labels.
  std::unique_ptr<LearnerCore> Adapted(adapt::Method method, int n) {
    adapt::AdaptConfig ac;
    ac.method = method;
    ac.lr_human = 1e-3;  // large enough that every update visibly moves the weights
    adapt::SamplingConfig sc;
    sc.kind = adapt::Sampling::kAll;
    auto core = LearnerCore::Create(*base_.policy, ac, sc);
    EXPECT_TRUE(core.ok()) << core.message();
    NavContext ctx{enc_.get(), &base_.tokenizer};
    AgentCore agent(*base_.policy, ctx, &ds_.graphs);
    const auto& eps = ds_.split("val_unseen")->episodes;
    for (int i = 0; i < n; ++i) {
      auto t = agent.Navigate(eps[i]);
      EXPECT_TRUE(t.ok()) << t.message();
      (*core)->Apply(*t, i % 2 == 0);
    }
    return std::move(core).value();
  }

  testing::TempDir dir_;
  std::string ckpt_ = dir_.file("policy.ckpt");
  LoadedPolicy base_;
  Dataset ds_;
  std::unique_ptr<ObservationEncoder> enc_;
};

TEST_F(LearnerStateTest, RoundTripsPolicyVersionSamplerPositionAndHead) {
  auto core = Adapted(adapt::Method::kAtena, 4);
  ASSERT_EQ(core->version(), 4u);
  const std::string path = dir_.file("learner.state");
  ASSERT_TRUE(SaveLearnerState(path, *core, base_.tokenizer, base_.meta, "learner-a", "shared", 7).ok());

  auto s = LoadLearnerState(path);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(s->learner_id, "learner-a");
  EXPECT_EQ(s->method, "atena");
  EXPECT_EQ(s->model_id, "shared");
  EXPECT_EQ(s->weights_version, 4u);
  EXPECT_EQ(s->episodes_routed, 7);
  const auto& want = core->policy().params();
  const auto& got = s->policy.policy->params();
  ASSERT_EQ(want.size(), got.size());
  bool moved = false;
  for (int i = 0; i < want.size(); ++i) {
    EXPECT_EQ(want.at(i).value, got.at(i).value) << want.at(i).name;
    moved |= want.at(i).value != base_.policy->params().at(i).value;
  }
  EXPECT_TRUE(moved) << "the adapted policy should differ from the base";
  ASSERT_NE(core->method_params(), nullptr);
  ASSERT_EQ(static_cast<int>(s->method_state.size()), core->method_params()->size());
  EXPECT_TRUE(CheckStateFits(*s, path, base_, ckpt_, adapt::Method::kAtena).ok());

  // Restoring the head into a fresh core reproduces the saved one.
  auto fresh = Adapted(adapt::Method::kAtena, 0);
  ASSERT_TRUE(RestoreMethodState(*s, fresh->method_params()).ok());
  for (int i = 0; i < fresh->method_params()->size(); ++i)
    EXPECT_EQ(fresh->method_params()->at(i).value, core->method_params()->at(i).value);
}

TEST_F(LearnerStateTest, TornFlippedAndForeignFilesAreCorruption) {
  auto core = Adapted(adapt::Method::kAtena, 2);
  const std::string path = dir_.file("learner.state");
  ASSERT_TRUE(SaveLearnerState(path, *core, base_.tokenizer, base_.meta, "l", "shared", 2).ok());
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  ASSERT_GT(bytes.size(), 1000u);
  auto write = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir_.file(name), std::ios::binary) << b;
    return dir_.file(name);
  };
  for (size_t cut : {bytes.size() / 2, bytes.size() - 1, size_t{10}}) {
    auto r = LoadLearnerState(write("torn", bytes.substr(0, cut)));
    ASSERT_FALSE(r.ok()) << "cut at " << cut;
    EXPECT_EQ(r.code(), StatusCode::kCorruption) << r.message();
  }
  int refused = 0, tried = 0;
  for (size_t at = 0; at < bytes.size(); at += bytes.size() / 37 + 1, ++tried) {
    std::string b = bytes;
    b[at] = static_cast<char>(b[at] ^ 0x20);
    auto r = LoadLearnerState(write("flipped", b));
    refused += !r.ok();
    if (!r.ok()) {
      EXPECT_EQ(r.code(), StatusCode::kCorruption) << r.message();
    }
  }
  EXPECT_EQ(refused, tried) << "every flipped byte must be caught by a checksum";
  auto ckpt_as_state = LoadLearnerState(ckpt_);
  EXPECT_FALSE(ckpt_as_state.ok());
  auto missing = LoadLearnerState(dir_.file("none"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
}

TEST_F(LearnerStateTest, StateOfAnotherModelOrMethodDoesNotFit) {
  auto core = Adapted(adapt::Method::kMeoAl, 1);
  const std::string path = dir_.file("learner.state");
  ASSERT_TRUE(SaveLearnerState(path, *core, base_.tokenizer, base_.meta, "l", "shared", 1).ok());
  auto s = LoadLearnerState(path);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(s->method_state.empty()) << "meo-al has no self-prediction head";
  Status other_method = CheckStateFits(*s, path, base_, ckpt_, adapt::Method::kAtena);
  EXPECT_EQ(other_method.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(other_method.message().find("meo-al"), std::string::npos) << other_method.message();

  model::PolicyConfig c = base_.policy->config();
  c.ffn_dim *= 2;  // one field differs: the check must name it
  LoadedPolicy other;
  other.policy = std::make_unique<model::Policy<float>>(c);
  other.tokenizer = base_.tokenizer;
  Status other_model = CheckStateFits(*s, path, other, "other.ckpt", adapt::Method::kMeoAl);
  EXPECT_EQ(other_model.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(other_model.message().find("ffn_dim"), std::string::npos) << other_model.message();
}

}  // namespace
}  // namespace atena
