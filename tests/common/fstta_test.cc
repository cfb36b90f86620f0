// FSTTA (fast-slow test-time adaptation): which parameters move, the direction of the entropy
// trend for fstta and fstta-al, the slow phase against a naive SVD reference and its reset to the
// slow weights, the fast step against a naive P×P covariance reference, determinism, degenerate
// episodes, and the cost of one Update at the deployed model size.
#include "common/adapt/fstta.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <optional>
#include <tuple>

#include "common/adapt/entropy_methods.h"
#include "common/adapt/replay.h"
#include "common/model/layers/rng.h"

namespace atena::adapt {
namespace {

using VecD = Eigen::VectorXd;
using MatD = Eigen::MatrixXd;

model::PolicyConfig SmallConfig() {
  model::PolicyConfig c;
  c.dim = 8;
  c.num_heads = 2;
  c.ffn_dim = 12;
  c.num_layers = 1;
  c.vocab_size = 16;
  c.max_tokens = 10;
  c.candidate_dim = 6;
  c.object_dim = 0;
  c.seed = 7;
  return c;
}

// A hand-made episode: `steps` steps with `k` candidates each (random features, random actions).
Trajectory MakeEpisode(uint64_t seed, int steps, int k, const model::PolicyConfig& pc) {
  model::Rng rng(seed);
  Trajectory t;
  t.instr_id = "ep" + std::to_string(seed);
  const int n_tok = std::min(pc.max_tokens, 6);
  for (int i = 0; i < n_tok; ++i) t.tokens.push_back(1 + rng.UniformInt(pc.vocab_size - 1));
  for (int s = 0; s < steps; ++s) {
    StepRecord st;
    st.features.resize(k, pc.candidate_dim);
    for (int i = 0; i < st.features.size(); ++i) st.features.data()[i] = static_cast<float>(rng.Normal());
    st.action = rng.UniformInt(k);
    t.steps.push_back(std::move(st));
  }
  return t;
}

AdaptConfig FsttaConfig(bool active, double lr) {
  AdaptConfig c;
  c.method = active ? Method::kFsttaAl : Method::kFstta;
  c.tent_lr = lr;
  return c;
}

VecD Values(const model::Policy<float>& p, std::string_view group) {
  return p.params().FlattenValues(group).cast<double>();
}

double ReplayedEntropy(const model::Policy<float>& p, const Trajectory& t) {
  model::Policy<float>::EpisodeCache ep;
  Replay(p, t, &ep);
  return MeanReplayedEntropy(ep);
}

bool BitIdentical(const model::Policy<float>& a, const model::Policy<float>& b) {
  const auto va = a.params().FlattenValues(model::kGroupAll);
  const auto vb = b.params().FlattenValues(model::kGroupAll);
  return va.size() == vb.size() && std::memcmp(va.data(), vb.data(), sizeof(float) * va.size()) == 0;
}

TEST(Fstta, ChangesOnlyNormParamsAndNamesThem) {
  const auto pc = SmallConfig();
  model::Policy<float> policy(pc);
  FsttaAdapter a(FsttaConfig(false, 1e-2), &policy, false);
  EXPECT_EQ(a.method(), Method::kFstta);
  const auto names = a.AdaptedParams();
  ASSERT_FALSE(names.empty());
  for (const auto& n : names) EXPECT_EQ(policy.params().Find(n)->group, std::string(model::kGroupNorm)) << n;
  EXPECT_EQ(names.size(), policy.params().Group(model::kGroupNorm).size());

  std::vector<model::Mat<float>> before;
  for (int i = 0; i < policy.params().size(); ++i) before.push_back(policy.params().at(i).value);
  const Trajectory ep = MakeEpisode(3, 7, 4, pc);
  const UpdateResult r = a.Update(ep, std::nullopt);
  EXPECT_TRUE(r.updated);
  EXPECT_EQ(r.route, Route::kNone);
  EXPECT_GT(r.mean_entropy, 0.0);
  EXPECT_DOUBLE_EQ(r.loss, r.mean_entropy);
  bool norm_moved = false;
  for (int i = 0; i < policy.params().size(); ++i) {
    const auto& p = policy.params().at(i);
    const bool same = (p.value.array() == before[i].array()).all();
    if (p.group == model::kGroupNorm) {
      norm_moved |= !same;
    } else {
      EXPECT_TRUE(same) << p.name << " is not in the norm group but changed";
    }
  }
  EXPECT_TRUE(norm_moved);
}

TEST(Fstta, RepeatedUpdatesLowerTheEntropyOfTheEpisode) {
  const auto pc = SmallConfig();
  const Trajectory ep = MakeEpisode(11, 7, 5, pc);
  // Fast phase alone (no slow update within the run) and the default fast-slow schedule.
  for (int slow_episodes : {1000, 4}) {
    model::Policy<float> policy(pc);
    AdaptConfig cfg = FsttaConfig(false, 1e-2);
    cfg.fstta_slow_episodes = slow_episodes;
    FsttaAdapter a(cfg, &policy, false);
    const double h0 = ReplayedEntropy(policy, ep);
    double first_reported = -1;
    for (int i = 0; i < 30; ++i) {
      const UpdateResult r = a.Update(ep, std::nullopt);
      if (i == 0) first_reported = r.mean_entropy;
    }
    EXPECT_NEAR(first_reported, h0, 1e-6) << "mean_entropy is the replay before the update";
    const double h1 = ReplayedEntropy(policy, ep);
    EXPECT_LT(h1, 0.9 * h0) << "N=" << slow_episodes << " h0=" << h0 << " h1=" << h1;
  }
}

TEST(FsttaAl, IgnoresUnlabeledEpisodesEntirely) {
  const auto pc = SmallConfig();
  model::Policy<float> policy(pc);
  AdaptConfig cfg = FsttaConfig(true, 1e-2);
  cfg.fstta_slow_episodes = 2;
  cfg.fstta_slow_lr = 0.0;  // each slow phase resets the policy to the initial weights
  FsttaAdapter a(cfg, &policy, true);
  EXPECT_EQ(a.method(), Method::kFsttaAl);
  const VecD init = Values(policy, model::kGroupAll);
  const Trajectory ep = MakeEpisode(5, 6, 4, pc);

  UpdateResult r = a.Update(ep, std::nullopt);
  EXPECT_FALSE(r.updated);
  EXPECT_EQ(r.route, Route::kNone);
  EXPECT_EQ(Values(policy, model::kGroupAll), init);

  r = a.Update(ep, true);  // labeled episode 1 of the slow window
  EXPECT_TRUE(r.updated);
  EXPECT_EQ(r.route, Route::kHuman);
  EXPECT_TRUE(r.label);
  const VecD after_one = Values(policy, model::kGroupAll);
  EXPECT_NE(after_one, init);
  // Unlabeled episodes neither change the weights nor count towards the slow window: if they did,
  // one of them would be the window's second episode and reset the weights.
  for (int i = 0; i < 5; ++i) {
    EXPECT_FALSE(a.Update(MakeEpisode(100 + i, 5, 3, pc), std::nullopt).updated);
    EXPECT_EQ(Values(policy, model::kGroupAll), after_one);
  }
  EXPECT_TRUE(a.Update(ep, true).updated);  // labeled episode 2: slow phase, θ_s did not move
  EXPECT_EQ(Values(policy, model::kGroupAll), init);
}

TEST(FsttaAl, FailureLabelRaisesEntropyAndSuccessLowersIt) {
  const auto pc = SmallConfig();
  const Trajectory ep = MakeEpisode(21, 7, 5, pc);
  for (bool success : {false, true}) {
    model::Policy<float> policy(pc);
    FsttaAdapter a(FsttaConfig(true, 1e-2), &policy, true);
    const double h0 = ReplayedEntropy(policy, ep);
    for (int i = 0; i < 20; ++i) {
      const UpdateResult r = a.Update(ep, success);
      EXPECT_EQ(r.route, Route::kHuman);
      EXPECT_EQ(r.label, success);
      EXPECT_DOUBLE_EQ(r.loss, (success ? 1.0 : -1.0) * r.mean_entropy);
    }
    const double h1 = ReplayedEntropy(policy, ep);
    if (success) {
      EXPECT_LT(h1, 0.95 * h0) << h0 << " -> " << h1;
    } else {
      EXPECT_GT(h1, h0 + 0.05 * (std::log(5.0) - h0)) << h0 << " -> " << h1;
    }
  }
}

TEST(FsttaSlow, EveryNEpisodesThePolicyReturnsToTheSlowWeights) {
  // slow_lr = 0 keeps θ_s at the initial weights, so each slow phase must restore them exactly,
  // and only on episodes N, 2N, …
  const auto pc = SmallConfig();
  model::Policy<float> policy(pc);
  AdaptConfig cfg = FsttaConfig(false, 1e-2);
  cfg.fstta_slow_episodes = 3;
  cfg.fstta_slow_lr = 0.0;
  FsttaAdapter a(cfg, &policy, false);
  const VecD init = Values(policy, model::kGroupAll);
  for (int e = 1; e <= 9; ++e) {
    EXPECT_TRUE(a.Update(MakeEpisode(40 + e, 5, 4, pc), std::nullopt).updated);
    if (e % 3 == 0) {
      EXPECT_EQ(Values(policy, model::kGroupAll), init) << "episode " << e;
    } else {
      EXPECT_NE(Values(policy, model::kGroupAll), init) << "episode " << e;
    }
  }
}

TEST(FsttaSlow, SingleEpisodeWindowMovesTheSlowWeightsByTheirFraction) {
  // N = 1: the only principal direction is θ_1 − θ_s and ‖h‖ = ‖θ_1 − θ_s‖, so the slow phase
  // lands at θ_s + slow_lr·(θ_1 − θ_s). θ_1 comes from a twin run whose slow phase is far away.
  const auto pc = SmallConfig();
  model::Policy<float> pa(pc), pb(pc);
  AdaptConfig ca = FsttaConfig(false, 1e-2), cb = ca;
  ca.fstta_slow_episodes = 1;
  ca.fstta_slow_lr = 0.3;
  cb.fstta_slow_episodes = 1000;
  FsttaAdapter a(ca, &pa, false), b(cb, &pb, false);
  const VecD theta0 = Values(pa, model::kGroupNorm);
  const Trajectory ep = MakeEpisode(8, 7, 4, pc);
  a.Update(ep, std::nullopt);
  b.Update(ep, std::nullopt);
  const VecD theta1 = Values(pb, model::kGroupNorm);
  const VecD expect = theta0 + 0.3 * (theta1 - theta0);
  ASSERT_GT((theta1 - theta0).norm(), 1e-3);
  EXPECT_LT((Values(pa, model::kGroupNorm) - expect).lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(FsttaSlow, MatchesNaiveSvdOfTheParameterTrajectory) {
  // Reference: a direct SVD of D = [θ_n − θ_s] (not the Gram-matrix route), the exponentially
  // weighted reference h, sign alignment and the ‖h‖·Σ (s_k²/‖s²‖) sign_k v_k accumulation.
  const auto pc = SmallConfig();
  constexpr int kN = 3;
  constexpr double kEma = 0.6, kSlowLr = 0.7;
  model::Policy<float> pa(pc), pb(pc);
  AdaptConfig ca = FsttaConfig(false, 1e-2), cb = ca;
  ca.fstta_slow_episodes = kN;
  ca.fstta_slow_lr = kSlowLr;
  ca.fstta_ema = kEma;
  cb.fstta_slow_episodes = 1000;
  FsttaAdapter a(ca, &pa, false), b(cb, &pb, false);
  const VecD theta_s = Values(pa, model::kGroupNorm);
  MatD d(kN, theta_s.size());
  for (int e = 0; e < kN; ++e) {
    const Trajectory ep = MakeEpisode(60 + e, 4 + e, 3 + e, pc);
    a.Update(ep, std::nullopt);
    b.Update(ep, std::nullopt);
    d.row(e) = (Values(pb, model::kGroupNorm) - theta_s).transpose();
    if (e + 1 < kN) {
      ASSERT_EQ(Values(pa, model::kGroupNorm), Values(pb, model::kGroupNorm));
    }
  }
  VecD h = VecD::Zero(theta_s.size());
  double wsum = 0;
  for (int e = 0; e < kN; ++e) {
    const double w = std::pow(kEma, kN - 1 - e);
    h += w * d.row(e).transpose();
    wsum += w;
  }
  h /= wsum;
  Eigen::JacobiSVD<MatD> svd(d, Eigen::ComputeThinV);
  const VecD s2 = svd.singularValues().array().square();
  ASSERT_GT(s2.minCoeff(), 1e-8 * s2.maxCoeff()) << "episodes must span three directions";
  VecD dir = VecD::Zero(theta_s.size());
  for (int k = 0; k < kN; ++k) {
    const VecD v = svd.matrixV().col(k);
    dir += (s2[k] / s2.norm()) * (v.dot(h) >= 0 ? 1.0 : -1.0) * v;
  }
  const VecD expect = theta_s + kSlowLr * h.norm() * dir;
  EXPECT_LT((Values(pa, model::kGroupNorm) - expect).lpNorm<Eigen::Infinity>(), 1e-6);
  // The move has the reference's length and points towards the fast weights.
  EXPECT_NEAR((expect - theta_s).norm(), kSlowLr * h.norm(), 1e-9);
  EXPECT_GT((expect - theta_s).dot(h), 0.0);
}

// Per-step entropy gradients of the norm group by full-length BPTT (the adapter truncates it).
MatD PerStepGrads(model::Policy<float>* p, const Trajectory& ep, int begin, int end) {
  model::Policy<float>::EpisodeCache cache;
  Replay(*p, ep, &cache);
  const int steps = static_cast<int>(ep.steps.size());
  MatD g(end - begin, p->params().NumElements(model::kGroupNorm));
  for (int t = begin; t < end; ++t) {
    model::Policy<float>::StepGrads sg;
    sg.dlogits.assign(steps, model::Vec<float>::Zero(0));
    model::MaskedEntropyBackward<float>(cache.steps[t].softmax, 1.0f, &sg.dlogits[t]);
    p->params().ZeroGrad();
    p->Backward(cache, sg);
    g.row(t - begin) = p->params().FlattenGrads(model::kGroupNorm).cast<double>().transpose();
  }
  p->params().ZeroGrad();
  return g;
}

// The concordant direction by a full P×P covariance eigendecomposition: every eigen-direction
// keeps weight c²/(c² + λ/m) (≈ 1 on the null space), then the result gets ‖ḡ‖.
VecD NaiveConcordant(const MatD& g) {
  const int m = static_cast<int>(g.rows());
  const VecD mean = g.colwise().mean().transpose();
  const MatD c = g.rowwise() - mean.transpose();
  const MatD cov = c.transpose() * c / (m - 1);
  Eigen::SelfAdjointEigenSolver<MatD> es(cov);
  VecD d = VecD::Zero(mean.size());
  for (int k = 0; k < cov.rows(); ++k) {
    const VecD u = es.eigenvectors().col(k);
    const double proj = mean.dot(u);
    const double lam = std::max(0.0, es.eigenvalues()(k));
    if (proj == 0) continue;
    d += proj * proj / (proj * proj + lam / m) * proj * u;
  }
  return d * (mean.norm() / d.norm());
}

TEST(FsttaFast, FirstStepFollowsTheNaiveCovarianceReference) {
  // One chunk (M = T) on a fresh adapter: Adam's first step is −lr·mult·ĝ/(|ĝ| + eps) with the
  // multiplier 1 + τ = 1.5 clamped into [lo, hi].
  const auto pc = SmallConfig();
  const Trajectory ep = MakeEpisode(77, 5, 4, pc);
  constexpr double kLr = 1e-2;
  for (auto [lo, hi, mult] : {std::tuple{0.5, 2.0, 1.5}, std::tuple{0.25, 0.25, 0.25}}) {
    model::Policy<float> policy(pc), probe(pc);
    AdaptConfig cfg = FsttaConfig(false, kLr);
    cfg.fstta_fast_steps = 5;
    cfg.fstta_slow_episodes = 1000;
    cfg.fstta_lr_clamp_lo = lo;
    cfg.fstta_lr_clamp_hi = hi;
    FsttaAdapter a(cfg, &policy, false);
    const MatD g = PerStepGrads(&probe, ep, 0, 5);
    const VecD ghat = NaiveConcordant(g);
    // The shaped direction really differs from the plain mean (otherwise this test shows little).
    const VecD mean = g.colwise().mean().transpose();
    ASSERT_GT((ghat - mean).norm(), 1e-3 * mean.norm());

    const VecD before = Values(policy, model::kGroupNorm);
    a.Update(ep, std::nullopt);
    const VecD step = Values(policy, model::kGroupNorm) - before;
    const double gmax = ghat.lpNorm<Eigen::Infinity>();
    int checked = 0;
    for (int i = 0; i < ghat.size(); ++i) {
      EXPECT_LE(std::abs(step[i]), kLr * mult * (1 + 1e-4) + 1e-7) << i;
      if (std::abs(ghat[i]) < 1e-4 * gmax) continue;  // sign of a near-zero entry is noise
      const double expect = -kLr * mult * ghat[i] / (std::abs(ghat[i]) + 1e-8);
      EXPECT_NEAR(step[i], expect, 1e-5) << "coordinate " << i << " ĝ=" << ghat[i];
      ++checked;
    }
    EXPECT_GT(checked, ghat.size() / 2);
  }
}

TEST(FsttaFast, TwoChunksFollowTheReferenceWithReplayAndVarianceScaledSteps) {
  // T = 4, M = 2: chunk 2's gradients are taken after re-replaying with chunk 1's weights, its
  // multiplier is clamp(1 + τ − |σ₂ − σ₁|/σ₁) with σ = tr(cov), and Adam's second step mixes
  // both shaped directions (so magnitudes, not only signs, must match).
  const auto pc = SmallConfig();
  const Trajectory ep = MakeEpisode(91, 4, 4, pc);
  constexpr double kLr = 1e-2, kB1 = 0.9, kB2 = 0.999, kEps = 1e-8;
  model::Policy<float> policy(pc), probe(pc);
  AdaptConfig cfg = FsttaConfig(false, kLr);
  cfg.fstta_fast_steps = 2;
  cfg.fstta_slow_episodes = 1000;
  cfg.fstta_lr_clamp_lo = 0.1;
  cfg.fstta_lr_clamp_hi = 3.0;
  FsttaAdapter a(cfg, &policy, false);
  auto trace_cov = [](const MatD& g) {
    const MatD c = g.rowwise() - g.colwise().mean();
    return c.squaredNorm() / (g.rows() - 1);
  };

  const VecD theta0 = Values(probe, model::kGroupNorm);
  const MatD g1 = PerStepGrads(&probe, ep, 0, 2);
  const VecD d1 = NaiveConcordant(g1);
  const double lr1 = kLr * 1.5;
  const VecD m1 = (1 - kB1) * d1, v1 = (1 - kB2) * d1.array().square().matrix();
  const VecD theta1 =
      theta0 - (lr1 / (1 - kB1) * m1.array() / (v1.array().sqrt() / std::sqrt(1 - kB2) + kEps)).matrix();
  probe.params().UnflattenValues(model::kGroupNorm, theta1.cast<float>());
  const MatD g2 = PerStepGrads(&probe, ep, 2, 4);
  const VecD d2 = NaiveConcordant(g2);
  const double s1 = trace_cov(g1), s2 = trace_cov(g2);
  const double lr2 = kLr * std::clamp(1.5 - std::abs(s2 - s1) / s1, 0.1, 3.0);
  const VecD m2 = kB1 * m1 + (1 - kB1) * d2;
  const VecD v2 = kB2 * v1 + (1 - kB2) * d2.array().square().matrix();
  const VecD theta2 =
      theta1 -
      (lr2 / (1 - kB1 * kB1) * m2.array() / (v2.array().sqrt() / std::sqrt(1 - kB2 * kB2) + kEps)).matrix();
  a.Update(ep, std::nullopt);
  const VecD got = Values(policy, model::kGroupNorm);
  ASSERT_GT((theta2 - theta1).lpNorm<Eigen::Infinity>(), 1e-3);
  EXPECT_LT((got - theta2).lpNorm<Eigen::Infinity>(), 2e-5) << "σ1=" << s1 << " σ2=" << s2;
}

TEST(FsttaFast, AnyChunkSizeStaysFiniteAndAdapts) {
  // M = 1 (every chunk one step), partial trailing chunks of 1 and 2 steps, and M > T.
  const auto pc = SmallConfig();
  const Trajectory ep = MakeEpisode(31, 7, 4, pc);
  for (int m : {1, 2, 3, 5, 7, 20}) {
    model::Policy<float> policy(pc);
    AdaptConfig cfg = FsttaConfig(false, 1e-2);
    cfg.fstta_fast_steps = m;
    FsttaAdapter a(cfg, &policy, false);
    const double h0 = ReplayedEntropy(policy, ep);
    for (int i = 0; i < 10; ++i) EXPECT_TRUE(a.Update(ep, std::nullopt).updated);
    EXPECT_TRUE(Values(policy, model::kGroupAll).allFinite()) << "M=" << m;
    EXPECT_LT(ReplayedEntropy(policy, ep), h0) << "M=" << m;
  }
}

TEST(Fstta, TwoRunsOnIdenticalPoliciesAreBitIdentical) {
  const auto pc = SmallConfig();
  model::Policy<float> pa(pc), pb(pc);
  for (bool active : {false, true}) {
    AdaptConfig cfg = FsttaConfig(active, 1e-2);
    FsttaAdapter a(cfg, &pa, active), b(cfg, &pb, active);
    for (int e = 0; e < 10; ++e) {  // crosses two slow phases (N = 4)
      const Trajectory ep = MakeEpisode(200 + e, 3 + e % 5, 2 + e % 4, pc);
      const std::optional<bool> label =
          active && e % 3 != 2 ? std::optional<bool>(e % 2 == 0) : std::optional<bool>();
      const UpdateResult ra = a.Update(ep, label), rb = b.Update(ep, label);
      EXPECT_EQ(ra.updated, rb.updated);
      EXPECT_EQ(ra.route, rb.route);
      EXPECT_EQ(ra.loss, rb.loss);
      EXPECT_EQ(ra.mean_entropy, rb.mean_entropy);
      ASSERT_TRUE(BitIdentical(pa, pb)) << "episode " << e << (active ? " (fstta-al)" : "");
    }
  }
}

TEST(Fstta, DegenerateEpisodesStayFiniteAndChangeNothing) {
  // One candidate per step: π ≡ 1, H ≡ 0, every per-step gradient is zero.
  const auto pc = SmallConfig();
  model::Policy<float> policy(pc);
  FsttaAdapter plain(FsttaConfig(false, 1e-2), &policy, false);
  FsttaAdapter al(FsttaConfig(true, 1e-2), &policy, true);
  const VecD init = Values(policy, model::kGroupAll);
  const Trajectory ep = MakeEpisode(9, 6, 1, pc);
  for (int i = 0; i < 3; ++i) {
    const UpdateResult r = plain.Update(ep, std::nullopt);
    EXPECT_FALSE(r.updated);
    EXPECT_EQ(r.mean_entropy, 0.0);
    EXPECT_EQ(r.loss, 0.0);
    const UpdateResult q = al.Update(ep, false);
    EXPECT_FALSE(q.updated);
    EXPECT_TRUE(std::isfinite(q.loss));
  }
  EXPECT_EQ(Values(policy, model::kGroupAll), init);
  // An empty trajectory is a no-op too.
  EXPECT_FALSE(plain.Update(Trajectory(), std::nullopt).updated);

  // Mixed: some single-candidate steps inside a normal episode.
  Trajectory mixed = MakeEpisode(10, 7, 4, pc);
  for (int t : {1, 4}) {
    mixed.steps[t].features.conservativeResize(1, pc.candidate_dim);
    mixed.steps[t].action = 0;
  }
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(plain.Update(mixed, std::nullopt).updated);
  EXPECT_TRUE(Values(policy, model::kGroupAll).allFinite());
  EXPECT_NE(Values(policy, model::kGroupAll), init);
}

TEST(Fstta, CostPerUpdateAtDeployedSize) {
  model::PolicyConfig pc;
  pc.dim = 128;
  pc.num_heads = 4;
  pc.ffn_dim = 256;
  pc.num_layers = 1;
  pc.vocab_size = 1000;
  pc.max_tokens = 80;
  pc.candidate_dim = 39;
  pc.seed = 3;
  model::Rng rng(5);
  Trajectory ep = MakeEpisode(1, 7, 8, pc);
  ep.tokens.clear();
  for (int i = 0; i < 40; ++i) ep.tokens.push_back(1 + rng.UniformInt(pc.vocab_size - 1));

  // Best of several batches: the machine may be shared, and the minimum is the cost itself.
  auto time_ms = [&](Adapter* a, int reps) {
    a->Update(ep, true);
    double best = 1e300;
    for (int batch = 0; batch < 5; ++batch) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < reps; ++i) a->Update(ep, true);
      const auto t1 = std::chrono::steady_clock::now();
      best = std::min(best, std::chrono::duration<double, std::milli>(t1 - t0).count() / reps);
    }
    return best;
  };
  model::Policy<float> p1(pc), p2(pc);
  AdaptConfig cfg = FsttaConfig(false, 1e-4);
  FsttaAdapter fstta(cfg, &p1, false);
  TentAdapter tent(cfg, &p2, false);
  const double ms_fstta = time_ms(&fstta, 10), ms_tent = time_ms(&tent, 10);
  std::cout << "[ cost ] D=128, 7 steps, 8 candidates, 40 tokens: fstta " << ms_fstta << " ms/update, tent "
            << ms_tent << " ms/update\n";
  RecordProperty("fstta_ms_per_update", std::to_string(ms_fstta));
  EXPECT_TRUE(Values(p1, model::kGroupAll).allFinite());
}

}  // namespace
}  // namespace atena::adapt
