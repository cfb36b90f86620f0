// Whole-model gradient check: the policy's hand-written backward pass over a multi-step episode
// (BPTT through the GRU, the shared instruction memory, the previous-action input and the
// grounding head) against central finite differences, in double precision.
#include "common/model/policy.h"

#include <gtest/gtest.h>

#include <cmath>

namespace atena::model {
namespace {

struct Fixture {
  PolicyConfig cfg;
  std::vector<int> tokens = {2, 5, 7, 3, 9, 11};
  std::vector<Mat<double>> feats;
  std::vector<int> actions = {1, 0, 2, 3};
  std::vector<int> targets = {1, 2, 0, 3};
  Mat<double> objects;
  Mat<double> state_weight;  // loss term ⟨w, mean_t s_t⟩ exercises dstate

  Fixture() {
    cfg.dim = 8;
    cfg.num_heads = 2;
    cfg.ffn_dim = 12;
    cfg.num_layers = 2;
    cfg.vocab_size = 16;
    cfg.max_tokens = 10;
    cfg.candidate_dim = 6;
    cfg.object_dim = 5;
    cfg.seed = 7;
    Rng rng(123);
    const int ks[] = {3, 4, 3, 5};
    for (int k : ks) {
      Mat<double> f(k, cfg.candidate_dim);
      for (int i = 0; i < f.size(); ++i) f.data()[i] = rng.Normal();
      feats.push_back(f);
    }
    objects.resize(3, cfg.object_dim);
    for (int i = 0; i < objects.size(); ++i) objects.data()[i] = rng.Normal();
    state_weight.resize(1, cfg.dim);
    for (int i = 0; i < cfg.dim; ++i) state_weight(0, i) = rng.Normal();
  }

  // Loss = Σ CE(step t, target) + 0.3·Σ H(π_t) + CE(grounding, obj 1) + ⟨w, mean s_t⟩.
  double Loss(Policy<double>& p, typename Policy<double>::StepGrads* grads) const {
    typename Policy<double>::EpisodeCache ep;
    p.Begin(tokens, &ep);
    double loss = 0;
    const int n = static_cast<int>(feats.size());
    if (grads) {
      grads->dlogits.assign(n, {});
      grads->dstate.assign(n, {});
    }
    for (int t = 0; t < n; ++t) {
      const auto& s = p.Step(feats[t], Mask(), &ep);
      Vec<double> dce, dent;
      loss += MaskedCrossEntropy(s.softmax, targets[t], &dce);
      loss += 0.3 * s.entropy;
      MaskedEntropyBackward(s.softmax, 0.3, &dent);
      loss += (state_weight * s.state_ln.y.transpose())(0, 0) / n;
      if (grads) {
        grads->dlogits[t] = dce + dent;
        grads->dstate[t] = state_weight / n;
      }
      p.SetAction(actions[t], &ep);
    }
    const Vec<double>& g = p.Ground(objects, &ep);
    Vec<double> dg;
    loss += MaskedCrossEntropy<double>(g, Mask(), 1, &dg);
    if (grads) {
      grads->dground = dg;
      p.params().ZeroGrad();
      p.Backward(ep, *grads);
    }
    return loss;
  }
};

TEST(Policy, WholeEpisodeGradientMatchesFiniteDifferences) {
  Fixture fx;
  Policy<double> policy(fx.cfg);
  typename Policy<double>::StepGrads grads;
  fx.Loss(policy, &grads);
  // Central differences at eps 1e-6 in double; every parameter entry is checked. Tolerance:
  // |analytic − numeric| <= 1e-6 + 1e-5·|numeric|.
  const double eps = 1e-6;
  int checked = 0;
  double worst = 0;
  for (int i = 0; i < policy.params().size(); ++i) {
    Param<double>& prm = policy.params().at(i);
    const Mat<double> analytic = prm.grad;
    for (int e = 0; e < prm.value.size(); ++e) {
      const double orig = prm.value.data()[e];
      prm.value.data()[e] = orig + eps;
      const double lp = fx.Loss(policy, nullptr);
      prm.value.data()[e] = orig - eps;
      const double lm = fx.Loss(policy, nullptr);
      prm.value.data()[e] = orig;
      const double num = (lp - lm) / (2 * eps);
      const double err = std::abs(analytic.data()[e] - num);
      worst = std::max(worst, err / (1e-6 + 1e-5 * std::abs(num)));
      ASSERT_LE(err, 1e-6 + 1e-5 * std::abs(num))
          << prm.name << "[" << e << "] analytic " << analytic.data()[e] << " numeric " << num;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  RecordProperty("worst_ratio", std::to_string(worst));
}

TEST(Policy, GroupsCoverNormAndHead) {
  Fixture fx;
  Policy<float> p(fx.cfg);
  const auto norm = p.params().Group(kGroupNorm);
  const auto head = p.params().Group(kGroupHead);
  EXPECT_FALSE(norm.empty());
  for (auto* prm : norm) EXPECT_NE(prm->name.find("norm"), std::string::npos) << prm->name;
  bool has_action_head = false;
  for (auto* prm : head) has_action_head |= prm->name.rfind("action_head", 0) == 0;
  EXPECT_TRUE(has_action_head);
  EXPECT_EQ(p.params().NumElements(kGroupAll), p.params().NumElements(kGroupNorm) +
                                                   p.params().NumElements(kGroupHead) +
                                                   p.params().NumElements(kGroupBody));
}

TEST(Policy, DeterministicForSeedAndFloatMatchesDouble) {
  Fixture fx;
  Policy<double> a(fx.cfg), b(fx.cfg);
  typename Policy<double>::EpisodeCache ea, eb;
  a.Begin(fx.tokens, &ea);
  b.Begin(fx.tokens, &eb);
  const auto& sa = a.Step(fx.feats[0], Mask(), &ea);
  const auto& sb = b.Step(fx.feats[0], Mask(), &eb);
  EXPECT_EQ(sa.softmax.probs, sb.softmax.probs);
  Policy<float> f(fx.cfg);
  ASSERT_TRUE(f.params().CopyValuesFrom(a.params()));
  typename Policy<float>::EpisodeCache ef;
  f.Begin(fx.tokens, &ef);
  const auto& sf = f.Step(fx.feats[0].cast<float>(), Mask(), &ef);
  for (int j = 0; j < sa.softmax.probs.size(); ++j)
    EXPECT_NEAR(sf.softmax.probs[j], sa.softmax.probs[j], 1e-5);
  EXPECT_NEAR(sf.entropy, sa.entropy, 1e-5);
}

}  // namespace
}  // namespace atena::model
