// MEO, SAL, TENT and the feedback strategies: loss values and gradients against closed forms and
// finite differences, routing, sampling counts, and determinism of whole adaptation streams.
#include <gtest/gtest.h>

#include <cmath>

#include "common/adapt/adapter.h"
#include "common/adapt/entropy_methods.h"
#include "common/adapt/feedback.h"
#include "common/adapt/objectives.h"
#include "common/adapt/replay.h"
#include "common/adapt/self_head.h"
#include "tests/support/small_policy.h"

namespace atena::adapt {
namespace {

using model::Mask;
using model::Vec;

model::SoftmaxCache<double> Softmax(const Vec<double>& logits, Mask mask = Mask()) {
  model::SoftmaxCache<double> c;
  model::MaskedSoftmax<double>(logits, mask, &c);
  return c;
}

double H(const Vec<double>& p) {
  double h = 0;
  for (int i = 0; i < p.size(); ++i)
    if (p[i] > 0) h -= p[i] * std::log(p[i]);
  return h;
}

TEST(MixtureEntropy, ClosedFormsAtLambdaZeroOneAndMiddle) {
  Vec<double> z(4);
  z << 0.3, -1.2, 2.0, 0.1;
  auto s = Softmax(z);
  const int a = ArgmaxValid(s);
  EXPECT_EQ(a, 2);
  Vec<double> g0, g1, gh;
  // λ = 0: plain entropy, same gradient as the softmax-entropy layer.
  EXPECT_NEAR(MixtureEntropy(s, a, 0.0, &g0), model::MaskedEntropy(s), 1e-12);
  model::MaskedEntropyBackward(s, 1.0, &gh);
  EXPECT_LT((g0 - gh).norm(), 1e-12);
  // λ = 1: q is one-hot, H = 0, no gradient.
  EXPECT_NEAR(MixtureEntropy(s, a, 1.0, &g1), 0.0, 1e-12);
  EXPECT_LT(g1.norm(), 1e-12);
  // λ = 0.5: direct evaluation of H(0.5·onehot + 0.5·π).
  Vec<double> q = 0.5 * s.probs;
  q[a] += 0.5;
  Vec<double> g;
  EXPECT_NEAR(MixtureEntropy(s, a, 0.5, &g), H(q), 1e-12);
}

TEST(MixtureEntropy, GradientMatchesFiniteDifferencesWithMask) {
  Vec<double> z(5);
  z << 0.5, 1.5, -0.3, 0.9, 2.2;
  Mask m(5);
  m << true, true, false, true, true;
  for (double lambda : {0.0, 0.25, 0.75}) {
    auto s = Softmax(z, m);
    const int a = ArgmaxValid(s);
    Vec<double> g;
    MixtureEntropy(s, a, lambda, &g);
    EXPECT_EQ(g[2], 0.0);  // masked candidate: no gradient
    for (int j = 0; j < 5; ++j) {
      if (!m[j]) continue;
      Vec<double> zp = z, zm = z;
      zp[j] += 1e-6;
      zm[j] -= 1e-6;
      Vec<double> dummy;
      const double num = (MixtureEntropy(Softmax(zp, m), a, lambda, &dummy) -
                          MixtureEntropy(Softmax(zm, m), a, lambda, &dummy)) /
                         2e-6;
      EXPECT_NEAR(g[j], num, 1e-7) << "lambda " << lambda << " j " << j;
    }
  }
}

TEST(SelfHead, GradientMatchesFiniteDifferences) {
  SelfHead<double> head(8, 3);
  model::Mat<double> s(1, 8);
  for (int i = 0; i < 8; ++i) s(0, i) = std::sin(1.7 * i) * 2;
  SelfHead<double>::Cache c;
  const double z = head.Forward(s, &c);
  double dz = 0;
  model::BceWithLogits<double>(z, 1.0, &dz);
  model::Mat<double> ds;
  head.params().ZeroGrad();
  head.Backward(c, dz, &ds);
  auto loss = [&](const model::Mat<double>& x) {
    SelfHead<double>::Cache cc;
    double unused;
    return model::BceWithLogits<double>(head.Forward(x, &cc), 1.0, &unused);
  };
  for (int i = 0; i < 8; ++i) {
    model::Mat<double> p = s, m = s;
    p(0, i) += 1e-6;
    m(0, i) -= 1e-6;
    EXPECT_NEAR(ds(0, i), (loss(p) - loss(m)) / 2e-6, 1e-7);
  }
  for (int k = 0; k < head.params().size(); ++k) {
    auto& prm = head.params().at(k);
    for (int e = 0; e < prm.value.size(); e += 3) {
      const double orig = prm.value.data()[e];
      prm.value.data()[e] = orig + 1e-6;
      const double lp = loss(s);
      prm.value.data()[e] = orig - 1e-6;
      const double lm = loss(s);
      prm.value.data()[e] = orig;
      EXPECT_NEAR(prm.grad.data()[e], (lp - lm) / 2e-6, 1e-7) << prm.name;
    }
  }
  SelfHead<double> again(8, 3);
  SelfHead<double>::Cache c2;
  EXPECT_EQ(again.Forward(s, &c2), z);  // reproducible initialisation
}

// A small policy and a hand-made episode (3 steps, 3–4 candidates).
using Small = testing::SmallPolicy;

std::unique_ptr<Adapter> Make(Method m, model::Policy<float>* p, double lr = 1e-2) {
  AdaptConfig c;
  c.method = m;
  c.lr_human = lr;
  c.lr_self = lr;
  c.tent_lr = lr;
  auto a = MakeAdapter(c, p);
  EXPECT_TRUE(a.ok()) << a.message();
  return std::move(a).value();
}

TEST(Atena, SuccessLowersAndFailureRaisesMixtureEntropy) {
  for (bool success : {true, false}) {
    Small s;
    const double before = s.MeanEntropy();
    auto a = Make(Method::kMeoAl, s.policy.get());
    for (int i = 0; i < 5; ++i) {
      auto r = a->Update(s.traj, success);
      EXPECT_TRUE(r.updated);
      EXPECT_EQ(r.route, Route::kHuman);
    }
    const double after = s.MeanEntropy();
    if (success)
      EXPECT_LT(after, before);
    else
      EXPECT_GT(after, before);
  }
}

TEST(Atena, RoutesUnlabeledEpisodesToTheSelfHeadAndMeoAlSkipsThem) {
  Small s;
  auto atena = Make(Method::kAtena, s.policy.get());
  auto r = atena->Update(s.traj, std::nullopt);
  EXPECT_EQ(r.route, Route::kSelf);
  EXPECT_TRUE(r.updated);
  EXPECT_TRUE(r.has_self_prediction);
  EXPECT_EQ(r.label, r.self_prediction);
  EXPECT_EQ(r.self_prediction, r.self_prob > 0.5f);

  Small t;
  const auto before = t.policy->params().FlattenValues();
  auto meo = Make(Method::kMeoAl, t.policy.get());
  auto r2 = meo->Update(t.traj, std::nullopt);
  EXPECT_EQ(r2.route, Route::kNone);
  EXPECT_FALSE(r2.updated);
  EXPECT_EQ(t.policy->params().FlattenValues(), before);
}

TEST(Atena, FreshAdamWFirstStepMatchesPersistentOptimizer) {
  // A new AdamW per episode moves each parameter by lr·g/(|g|+eps) after decay: the closed form
  // FreshAdamWStep uses must equal one step of the stateful optimizer.
  Small a, b;
  AdaptConfig c;
  c.method = Method::kMeoAl;
  c.lr_human = 1e-3;
  auto fresh = MakeAdapter(c, a.policy.get());
  c.persistent_optimizer = true;
  auto pers = MakeAdapter(c, b.policy.get());
  (*fresh)->Update(a.traj, true);
  (*pers)->Update(b.traj, true);
  const auto va = a.policy->params().FlattenValues(), vb = b.policy->params().FlattenValues();
  EXPECT_LT((va - vb).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Tent, UpdatesOnlyNormParametersAndLowersEntropy) {
  Small s;
  const auto body_before = s.policy->params().FlattenValues(model::kGroupBody);
  const auto norm_before = s.policy->params().FlattenValues(model::kGroupNorm);
  const double before = s.MeanEntropy();
  auto a = Make(Method::kTent, s.policy.get());
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(a->Update(s.traj, std::nullopt).updated);
  EXPECT_EQ(s.policy->params().FlattenValues(model::kGroupBody), body_before);
  EXPECT_NE(s.policy->params().FlattenValues(model::kGroupNorm), norm_before);
  EXPECT_LT(s.MeanEntropy(), before);

  Small t;
  auto al = Make(Method::kTentAl, t.policy.get());
  EXPECT_FALSE(al->Update(t.traj, std::nullopt).updated);  // tent-al: no label, no update
  const double t_before = t.MeanEntropy();
  for (int i = 0; i < 10; ++i) al->Update(t.traj, false);
  EXPECT_GT(t.MeanEntropy(), t_before);
}

TEST(Adapters, DeterministicStreams) {
  for (Method m : {Method::kAtena, Method::kTent, Method::kMeoAl}) {
    Small a, b;
    auto x = Make(m, a.policy.get(), 1e-3), y = Make(m, b.policy.get(), 1e-3);
    for (int i = 0; i < 4; ++i) {
      x->Update(a.traj, i % 2 ? std::optional<bool>(true) : std::nullopt);
      y->Update(b.traj, i % 2 ? std::optional<bool>(true) : std::nullopt);
    }
    EXPECT_EQ(a.policy->params().FlattenValues(), b.policy->params().FlattenValues()) << MethodName(m);
  }
}

TEST(Adapters, ConfigValidationNamesTheField) {
  AdaptConfig c;
  c.lambda = 1.5;
  EXPECT_NE(ValidateAdaptConfig(c).message().find("lambda"), std::string::npos);
  c = AdaptConfig();
  c.group = "weights";
  EXPECT_NE(ValidateAdaptConfig(c).message().find("group"), std::string::npos);
  c = AdaptConfig();
  c.lr_human = std::nan("");
  EXPECT_FALSE(ValidateAdaptConfig(c).ok());
  EXPECT_FALSE(ParseMethod("tent2").ok());
  EXPECT_TRUE(UsesFeedback(Method::kAtena));
  EXPECT_FALSE(UsesFeedback(Method::kTent));
}

TEST(FeedbackSampler, CountsOfEveryStrategy) {
  const int n = 1000;
  auto count = [&](SamplingConfig c, const std::function<double(int)>& entropy) {
    c.total_episodes = n;
    EXPECT_TRUE(ValidateSamplingConfig(c).ok());
    FeedbackSampler s(c);
    int k = 0;
    for (int i = 0; i < n; ++i) k += s.AskHuman(i, entropy(i));
    return k;
  };
  auto ramp = [&](int i) { return i / static_cast<double>(n); };  // mean entropy 0 … 1
  SamplingConfig c;
  c.delta = 0.25;
  EXPECT_EQ(count(c, ramp), 749);  // entropies 0.251 … 0.999 exceed δ
  c.kind = Sampling::kRandom;
  c.fraction = 0.3;
  const int r = count(c, ramp);
  EXPECT_NEAR(r, 300, 45);  // binomial(1000, 0.3): sd ≈ 14.5
  c.kind = Sampling::kConsecutive;
  EXPECT_EQ(count(c, ramp), 300);
  FeedbackSampler consec({Sampling::kConsecutive, 0, 0.3, n, 1});
  EXPECT_TRUE(consec.AskHuman(299, 0));
  EXPECT_FALSE(consec.AskHuman(300, 0));
  c.kind = Sampling::kAll;
  EXPECT_EQ(count(c, ramp), n);
  c.kind = Sampling::kNone;
  EXPECT_EQ(count(c, ramp), 0);
  EXPECT_FALSE(ValidateSamplingConfig({Sampling::kRandom, 0.1, 1.5, 10, 1}).ok());
  EXPECT_FALSE(ParseSampling("smart").ok());
}

}  // namespace
}  // namespace atena::adapt
