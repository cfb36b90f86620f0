// The safeguards atena+ is made of, each on its own: budget routing holds its share whatever the
// entropy scale, the self-label margin gates uncertain self-labels, the anchor bounds the drift
// from the pre-trained weights, failure updates can be scaled down or off, and the collapse guard
// restores the last good weights when human-labeled success falls clearly.
#include <gtest/gtest.h>

#include <cmath>

#include "common/adapt/adapter.h"
#include "common/adapt/feedback.h"
#include "common/config/convert.h"
#include "common/model/layers/rng.h"
#include "common/nav/roles.h"
#include "tests/support/small_policy.h"

namespace atena {
namespace {

using adapt::AdaptConfig;
using adapt::Method;
using adapt::Sampling;
using adapt::SamplingConfig;

TEST(BudgetSampling, HoldsTheShareWhenTheEntropyScaleShifts) {
  SamplingConfig c;
  c.kind = Sampling::kBudget;
  c.human_budget = 0.3;
  c.budget_window = 200;
  ASSERT_TRUE(adapt::ValidateSamplingConfig(c).ok());
  adapt::FeedbackSampler s(c);
  SamplingConfig fixed;
  fixed.delta = 0.5;
  adapt::FeedbackSampler by_delta(fixed);
  model::Rng rng(3);
  // Entropies uniform in [0, 1) for 2000 episodes, then 4× smaller (a better-calibrated policy).
  int asked[2] = {0, 0}, asked_delta[2] = {0, 0};
  for (int i = 0; i < 4000; ++i) {
    const double h = rng.Uniform() * (i < 2000 ? 1.0 : 0.25);
    asked[i / 2000] += s.AskHuman(i, h);
    asked_delta[i / 2000] += by_delta.AskHuman(i, h);
  }
  EXPECT_NEAR(asked[0] / 2000.0, 0.3, 0.04);
  EXPECT_NEAR(asked[1] / 2000.0, 0.3, 0.04);  // the threshold followed the new scale
  EXPECT_NEAR(asked_delta[0] / 2000.0, 0.5, 0.05);
  EXPECT_EQ(asked_delta[1], 0);  // a raw δ sends nobody once entropies shrink
  EXPECT_EQ(s.history().size(), 200u);
  EXPECT_LT(s.threshold(), 0.25);
}

TEST(BudgetSampling, EdgesAndRestoredHistory) {
  SamplingConfig c;
  c.kind = Sampling::kBudget;
  c.budget_window = 20;
  c.delta = 0.1;
  c.human_budget = 0.0;
  adapt::FeedbackSampler none(c);
  c.human_budget = 1.0;
  adapt::FeedbackSampler all(c);
  for (int i = 0; i < 50; ++i) {
    EXPECT_FALSE(none.AskHuman(i, 1.0));
    EXPECT_TRUE(all.AskHuman(i, 0.0));
  }
  // Below 10 seen episodes the budget has no quantile yet: δ decides.
  c.human_budget = 0.5;
  adapt::FeedbackSampler early(c);
  EXPECT_DOUBLE_EQ(early.threshold(), 0.1);
  EXPECT_TRUE(early.AskHuman(0, 0.2));
  EXPECT_FALSE(early.AskHuman(1, 0.05));
  // A restored history decides exactly as the original did.
  adapt::FeedbackSampler a(c), b(c);
  model::Rng rng(5);
  for (int i = 0; i < 30; ++i) a.AskHuman(i, rng.Uniform());
  ASSERT_TRUE(b.RestoreHistory(a.history()).ok());
  for (int i = 30; i < 60; ++i) {
    const double h = rng.Uniform();
    EXPECT_EQ(a.AskHuman(i, h), b.AskHuman(i, h)) << i;
  }
  EXPECT_FALSE(b.RestoreHistory(std::vector<double>(21, 0.5)).ok());  // longer than the window
  EXPECT_FALSE(b.RestoreHistory({0.5, std::nan("")}).ok());
  c.budget_window = 0;
  EXPECT_NE(adapt::ValidateSamplingConfig(c).message().find("budget_window"), std::string::npos);
  c.budget_window = 5;
  c.human_budget = 1.5;
  EXPECT_NE(adapt::ValidateSamplingConfig(c).message().find("human_budget"), std::string::npos);
}

std::unique_ptr<adapt::Adapter> Make(const AdaptConfig& c, model::Policy<float>* p) {
  auto a = adapt::MakeAdapter(c, p);
  EXPECT_TRUE(a.ok()) << a.message();
  return std::move(a).value();
}

AdaptConfig Atena(double lr = 1e-2) {
  AdaptConfig c;
  c.method = Method::kAtena;
  c.lr_human = c.lr_self = lr;
  return c;
}

TEST(SelfMargin, AnUnsureHeadLeavesTheEpisodeAlone) {
  testing::SmallPolicy s;
  AdaptConfig c = Atena();
  auto probe = Make(c, s.policy.get());
  const float p = probe->Update(s.traj, std::nullopt).self_prob;  // the fresh head's probability
  testing::SmallPolicy a, b;
  c.self_margin = std::abs(p - 0.5f) + 0.01;  // just wider than the head's confidence
  const auto before = a.policy->params().FlattenValues();
  auto gated = Make(c, a.policy.get());
  auto r = gated->Update(a.traj, std::nullopt);
  EXPECT_TRUE(r.gated);
  EXPECT_FALSE(r.updated);
  EXPECT_EQ(r.route, adapt::Route::kSelf);
  EXPECT_EQ(a.policy->params().FlattenValues(), before);
  EXPECT_TRUE(gated->Update(a.traj, true).updated);  // human labels are never gated
  c.self_margin = std::max(0.0f, std::abs(p - 0.5f) - 0.01f);
  auto open = Make(c, b.policy.get());
  EXPECT_TRUE(open->Update(b.traj, std::nullopt).updated);
}

TEST(Anchor, BoundsTheDriftFromThePretrainedWeights) {
  testing::SmallPolicy free_run, anchored;
  const auto start = free_run.policy->params().FlattenValues();
  AdaptConfig c = Atena(1e-2);
  auto f = Make(c, free_run.policy.get());
  c.anchor = 0.2;
  auto g = Make(c, anchored.policy.get());
  for (int i = 0; i < 200; ++i) {
    f->Update(free_run.traj, false);
    g->Update(anchored.traj, false);
  }
  const double drift_free = (free_run.policy->params().FlattenValues() - start).cwiseAbs().maxCoeff();
  const double drift_anchor = (anchored.policy->params().FlattenValues() - start).cwiseAbs().maxCoeff();
  // A sign-like step of lr per update, pulled back by 20 %: the drift settles below lr/anchor
  // (plus weight decay's share), while without the anchor it grows with every update.
  EXPECT_GT(drift_free, 0.3);  // measured 0.73
  EXPECT_LT(drift_anchor, 1e-2 / 0.2 + 1e-3);
}

TEST(FailureScale, ZeroTurnsFailureUpdatesOffAndHalfHalvesTheStep) {
  testing::SmallPolicy off, half, full;
  const auto start = off.policy->params().FlattenValues();
  AdaptConfig c = Atena(1e-3);
  c.weight_decay = 0;
  c.failure_lr_scale = 0;
  auto a = Make(c, off.policy.get());
  EXPECT_FALSE(a->Update(off.traj, false).updated);
  EXPECT_EQ(off.policy->params().FlattenValues(), start);
  EXPECT_TRUE(a->Update(off.traj, true).updated);  // successes still update
  c.failure_lr_scale = 0.5;
  auto b = Make(c, half.policy.get());
  c.failure_lr_scale = 1;
  auto d = Make(c, full.policy.get());
  b->Update(half.traj, false);
  d->Update(full.traj, false);
  const Eigen::VectorXf dh = half.policy->params().FlattenValues() - start;
  const Eigen::VectorXf df = full.policy->params().FlattenValues() - start;
  EXPECT_NEAR(dh.cwiseAbs().maxCoeff(), 0.5 * df.cwiseAbs().maxCoeff(), 1e-6);
}

TEST(CollapseGuard, RestoresTheLastGoodWeightsAsANewVersion) {
  testing::SmallPolicy s;
  AdaptConfig c = Atena(1e-2);
  c.guard_window = 5;
  auto core = LearnerCore::Create(*s.policy, c, SamplingConfig());
  ASSERT_TRUE(core.ok()) << core.message();
  LearnerCore& l = **core;
  // Window 1: all successes (the reference), window 2: 4 of 5 (within noise: good again).
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(l.Apply(s.traj, true).rolled_back);
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(l.Apply(s.traj, i != 2).rolled_back);
  EXPECT_EQ(l.guard().windows, 2);
  EXPECT_DOUBLE_EQ(l.guard().reference, 1.0);
  const auto good = l.policy().params().FlattenValues();
  const uint64_t good_version = l.version();
  // Window 3: all failures, far below: the fifth failure restores the weights of window 2's end.
  adapt::UpdateResult r;
  for (int i = 0; i < 5; ++i) r = l.Apply(s.traj, false);
  EXPECT_TRUE(r.rolled_back);
  EXPECT_EQ(l.guard().rollbacks, 1);
  EXPECT_EQ(l.policy().params().FlattenValues(), good);
  EXPECT_EQ(l.version(), good_version + 6);  // five updates and the rollback's own version
  // Self-labeled episodes never count: the guard judges people's labels only.
  for (int i = 0; i < 20; ++i) l.Apply(s.traj, std::nullopt);
  EXPECT_EQ(l.guard().windows, 3);
  // A snapshot's guard state must fit this core.
  GuardState bad = l.guard();
  bad.good.pop_back();
  EXPECT_FALSE(l.RestoreGuard(bad).ok());
  EXPECT_TRUE(l.RestoreGuard(l.guard()).ok());
}

TEST(AtenaPlus, TheRecipeFillsOnlyWhatTheConfigurationLeavesUnset) {
  proto::Learner l;
  l.mutable_adaptation()->set_method(proto::ATENA_PLUS);
  l.mutable_adaptation()->set_anchor(0.05);  // the user's own choice wins
  AdaptConfig a = config::ToAdaptConfig(l.adaptation());
  SamplingConfig s = config::ToSamplingConfig(l.sampling(), 1);
  config::ApplyRecipe(l, &a, &s);
  const adapt::Recipe r = adapt::AtenaPlusRecipe();
  EXPECT_EQ(a.method, Method::kAtenaPlus);
  EXPECT_EQ(a.anchor, 0.05);
  EXPECT_EQ(a.self_margin, r.self_margin);
  EXPECT_EQ(a.failure_lr_scale, r.failure_lr_scale);
  EXPECT_EQ(a.guard_window, r.guard_window);
  EXPECT_TRUE(a.use_pretrained_head);
  EXPECT_EQ(s.kind, Sampling::kBudget);
  EXPECT_EQ(s.human_budget, r.human_budget);
  EXPECT_TRUE(adapt::ValidateAdaptConfig(a).ok());
  // Plain atena keeps the paper's settings whatever the recipe says.
  l.mutable_adaptation()->set_method(proto::ATENA);
  AdaptConfig p = config::ToAdaptConfig(l.adaptation());
  SamplingConfig ps = config::ToSamplingConfig(l.sampling(), 1);
  config::ApplyRecipe(l, &p, &ps);
  EXPECT_EQ(p.self_margin, 0);
  EXPECT_EQ(ps.kind, Sampling::kUncertainty);
  testing::SmallPolicy sp;
  auto plus = adapt::MakeAdapter(a, sp.policy.get());
  ASSERT_TRUE(plus.ok());
  EXPECT_EQ((*plus)->method(), Method::kAtenaPlus);
  EXPECT_STREQ(adapt::MethodName(Method::kAtenaPlus), "atena+");
}

}  // namespace
}  // namespace atena
