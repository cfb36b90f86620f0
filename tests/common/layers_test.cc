// Gradient checks for every layer and loss of common/model/layers, plus the ParamSet contract and a
// small recurrent chain (embedding → transformer → GRU + cross-attention over 3 steps → scorer → CE
// and entropy) that proves the caches compose for backpropagation through time.
//
// Finite-difference criterion, per tensor (every parameter and every input with a gradient), in
// double precision with central differences of step kFdStep:
//   ‖g_analytic − g_fd‖₂ ≤ kFdRelTol · max(‖g_analytic‖₂, ‖g_fd‖₂) + kFdAbsTol · sqrt(size)
// kFdRelTol = 1e-6. The absolute floor kFdAbsTol = 1e-8 per entry covers the roundoff of the
// difference quotient itself (≈ 1e-16 · |loss| / kFdStep ≈ 1e-9 for the O(1–10) losses used here),
// which otherwise dominates for tensors whose true gradient is tiny or zero. Unless a tensor is
// marked may_be_zero, its FD gradient must also be nonzero, so a forward pass that ignores a
// parameter cannot pass vacuously.
#include "common/model/layers/layers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace atena::model {
namespace {

constexpr double kFdStep = 1e-6;
constexpr double kFdRelTol = 1e-6;
constexpr double kFdAbsTol = 1e-8;

double g_worst_rel_error = 0.0;  // largest ‖a − n‖ / max(‖a‖, ‖n‖) seen, reported at exit
std::string g_worst_name;

class ReportWorstError : public ::testing::Environment {
 public:
  void TearDown() override {
    std::printf("[ FD check ] worst relative gradient error %.3g (%s); tolerance %.0e + %.0e·sqrt(n)\n",
                g_worst_rel_error, g_worst_name.c_str(), kFdRelTol, kFdAbsTol);
  }
};
const auto* const kReportEnv = ::testing::AddGlobalTestEnvironment(new ReportWorstError);

using MatD = Mat<double>;
using VecD = Vec<double>;

MatD RandomMat(Rng* rng, Eigen::Index rows, Eigen::Index cols, double scale = 1.0) {
  MatD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng->Uniform(-1.0, 1.0);
  return m;
}

VecD RandomVec(Rng* rng, Eigen::Index n, double scale = 1.0) {
  VecD v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = scale * rng->Uniform(-1.0, 1.0);
  return v;
}

Mask MakeMask(std::initializer_list<bool> bits) {
  Mask m(static_cast<Eigen::Index>(bits.size()));
  Eigen::Index i = 0;
  for (bool b : bits) m(i++) = b;
  return m;
}

// Replaces initial values (zero biases, unit LayerNorm scales) by random ones so every term of
// every gradient is exercised.
void RandomizeValues(ParamSet<double>* ps, Rng* rng, double scale = 0.5) {
  for (int i = 0; i < ps->size(); ++i) {
    MatD& v = ps->at(i).value;
    v = RandomMat(rng, v.rows(), v.cols(), scale);
  }
}

// A tensor whose gradient is checked: value is perturbed in place; grad() reads the analytic
// gradient after backward() (lazily, because backward() may (re)size the buffer).
struct Checked {
  std::string name;
  double* value;
  Eigen::Index size;
  std::function<VecD()> grad;
  bool may_be_zero = false;
};

template <typename M>
Checked Input(std::string name, M* value, const M* grad, bool may_be_zero = false) {
  return {std::move(name), value->data(), value->size(),
          [grad] { return VecD(Eigen::Map<const VecD>(grad->data(), grad->size())); }, may_be_zero};
}

VecD NumericGrad(const std::function<double()>& loss, double* x, Eigen::Index n) {
  VecD g(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double old = x[i];
    const double xp = old + kFdStep;
    const double xm = old - kFdStep;
    x[i] = xp;
    const double fp = loss();
    x[i] = xm;
    const double fm = loss();
    x[i] = old;
    g(i) = (fp - fm) / (xp - xm);  // the representable step, not the nominal one
  }
  return g;
}

void ExpectGradClose(const std::string& name, const VecD& analytic, const VecD& numeric, bool may_be_zero) {
  ASSERT_EQ(analytic.size(), numeric.size()) << name;
  ASSERT_TRUE(analytic.allFinite()) << name;
  const double diff = (analytic - numeric).norm();
  const double scale = std::max(analytic.norm(), numeric.norm());
  const double bound = kFdRelTol * scale + kFdAbsTol * std::sqrt(static_cast<double>(analytic.size()));
  EXPECT_LE(diff, bound) << name << ": |analytic| = " << analytic.norm() << ", |fd| = " << numeric.norm();
  if (!may_be_zero) {
    EXPECT_GT(numeric.norm(), 1e-6) << name << " does not affect the loss";
  }
  if (scale > 1e-3 && diff / scale > g_worst_rel_error) {
    g_worst_rel_error = diff / scale;
    g_worst_name = name;
  }
}

// Runs the full protocol for one layer:
//  1. ZeroGrad + backward(); compares every parameter of `ps` and every `inputs` entry with FD of
//     loss();
//  2. backward() again without ZeroGrad: parameter grads must double (they accumulate) while
//     input grads must be unchanged (they are overwritten).
// `loss` runs the forward pass only; `backward` runs forward + backward.
void CheckGradients(ParamSet<double>* ps, const std::function<double()>& loss,
                    const std::function<void()>& backward, const std::vector<Checked>& inputs,
                    const std::set<std::string>& params_may_be_zero = {}) {
  ps->ZeroGrad();
  backward();
  const VecD grads_once = ps->FlattenGrads();
  std::vector<VecD> input_grads;
  for (const Checked& in : inputs) input_grads.push_back(in.grad());

  for (int i = 0; i < ps->size(); ++i) {
    Param<double>& p = ps->at(i);
    const VecD analytic = Eigen::Map<const VecD>(p.grad.data(), p.grad.size());
    ExpectGradClose(p.name, analytic, NumericGrad(loss, p.value.data(), p.value.size()),
                    params_may_be_zero.count(p.name) > 0);
  }
  for (size_t k = 0; k < inputs.size(); ++k) {
    ExpectGradClose("input " + inputs[k].name, input_grads[k],
                    NumericGrad(loss, inputs[k].value, inputs[k].size), inputs[k].may_be_zero);
  }

  backward();
  const VecD grads_twice = ps->FlattenGrads();
  EXPECT_LE((grads_twice - 2.0 * grads_once).norm(), 1e-12 * std::max(1.0, grads_once.norm()))
      << "parameter grads must accumulate across Backward calls";
  for (size_t k = 0; k < inputs.size(); ++k) {
    EXPECT_LE((inputs[k].grad() - input_grads[k]).norm(), 1e-12 * std::max(1.0, input_grads[k].norm()))
        << "input grad " << inputs[k].name << " must be overwritten, not accumulated";
  }
}

// Σ R ⊙ Y: a random linear read-out, so dL/dY = R.
double Project(const MatD& r, const MatD& y) { return (r.array() * y.array()).sum(); }

// ---------------------------------------------------------------------------------------------
// Rng and ParamSet

TEST(RngTest, DeterministicAndRoughlyDistributed) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 10; ++i) {
    const uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    EXPECT_NE(x, c.NextU64());
  }
  // splitmix64 reference value for seed 0 (first output).
  EXPECT_EQ(Rng(0).NextU64(), 0xE220A8397B1DCDAFULL);
  Rng r(7);
  double sum = 0, sum_sq = 0;
  constexpr int kN = 200000;
  for (int i = 0; i < kN; ++i) {
    const double z = r.Normal();
    sum += z;
    sum_sq += z * z;
  }
  EXPECT_NEAR(sum / kN, 0.0, 0.01);
  EXPECT_NEAR(sum_sq / kN, 1.0, 0.01);
}

// A model exercising every registering layer, templated so it exists in float and double.
template <typename T>
struct ToyModel {
  explicit ToyModel(uint64_t seed)
      : ps(seed),
        emb(&ps, "emb", 11, 8, 6),
        enc(&ps, "enc", {.dim = 8, .num_heads = 2, .ffn_dim = 16}),
        gru(&ps, "gru", 8, 8),
        cross(&ps, "cross", 8, 2),
        head_norm(&ps, "head.norm", 8),
        scorer(&ps, "head.scorer", 8, 8) {
    ps.SetGroup("head.", kGroupHead);
  }
  ParamSet<T> ps;
  Embedding<T> emb;
  TransformerEncoderLayer<T> enc;
  GRUCell<T> gru;
  MultiHeadAttention<T> cross;
  LayerNorm<T> head_norm;
  DotScorer<T> scorer;
};

std::vector<std::string> Names(const std::vector<Param<double>*>& ps) {
  std::vector<std::string> out;
  for (const auto* p : ps) out.push_back(p->name);
  return out;
}

TEST(ParamSetTest, GroupsHoldExactlyTheirParameters) {
  ToyModel<double> m(1);
  ASSERT_TRUE(m.ps.ok()) << m.ps.error();
  EXPECT_EQ(Names(m.ps.Group(kGroupNorm)),
            (std::vector<std::string>{"enc.norm1.weight", "enc.norm1.bias", "enc.norm2.weight",
                                      "enc.norm2.bias", "head.norm.weight", "head.norm.bias"}));
  // SetGroup moved the scorer but left the LayerNorm under "head." in "norm".
  EXPECT_EQ(Names(m.ps.Group(kGroupHead)), (std::vector<std::string>{"head.scorer.proj.weight"}));
  EXPECT_EQ(static_cast<int>(m.ps.Group(kGroupAll).size()), m.ps.size());
  EXPECT_EQ(m.ps.Group(kGroupNorm).size() + m.ps.Group(kGroupHead).size() + m.ps.Group(kGroupBody).size(),
            m.ps.Group(kGroupAll).size());
  ASSERT_NE(m.ps.Find("enc.self_attn.in_proj_weight"), nullptr);
  EXPECT_EQ(m.ps.Find("enc.self_attn.in_proj_weight")->value.rows(), 24);
  EXPECT_EQ(m.ps.Find("no.such"), nullptr);
  // Initial LayerNorm parameters are the identity transform.
  EXPECT_TRUE(m.ps.Find("enc.norm1.weight")->value.isOnes());
  EXPECT_TRUE(m.ps.Find("enc.norm1.bias")->value.isZero());
}

TEST(ParamSetTest, ZeroGradTouchesOnlyItsGroup) {
  ToyModel<double> m(1);
  for (int i = 0; i < m.ps.size(); ++i) m.ps.at(i).grad.setOnes();
  m.ps.ZeroGrad(kGroupNorm);
  for (int i = 0; i < m.ps.size(); ++i) {
    const Param<double>& p = m.ps.at(i);
    EXPECT_EQ(p.grad.isZero(), p.group == kGroupNorm) << p.name;
  }
  m.ps.ZeroGrad();
  EXPECT_TRUE(m.ps.FlattenGrads().isZero());
}

TEST(ParamSetTest, DuplicateNameIsReported) {
  ParamSet<float> ps;
  Linear<float> a(&ps, "fc", 3, 4);
  EXPECT_TRUE(ps.ok());
  Linear<float> b(&ps, "fc", 3, 4);
  EXPECT_FALSE(ps.ok());
  EXPECT_NE(ps.error().find("fc.weight"), std::string::npos);
}

TEST(ParamSetTest, InitialisationIsDeterministicPerSeedAndName) {
  ToyModel<double> a(5), b(5), c(6);
  EXPECT_EQ(a.ps.FlattenValues(), b.ps.FlattenValues());
  EXPECT_NE(a.ps.FlattenValues(), c.ps.FlattenValues());
  // Values depend on (seed, name), not on registration order.
  ParamSet<double> fwd(9), rev(9);
  Linear<double> f1(&fwd, "a", 4, 5), f2(&fwd, "b", 5, 6);
  Linear<double> r2(&rev, "b", 5, 6), r1(&rev, "a", 4, 5);
  EXPECT_EQ(fwd.Find("a.weight")->value, rev.Find("a.weight")->value);
  EXPECT_EQ(fwd.Find("b.weight")->value, rev.Find("b.weight")->value);
  // Re-initialising reproduces construction with that seed and zeroes grads.
  c.ps.at(0).grad.setOnes();
  c.ps.Initialize(5);
  EXPECT_EQ(c.ps.FlattenValues(), a.ps.FlattenValues());
  EXPECT_TRUE(c.ps.FlattenGrads().isZero());
  // Xavier bound for in_proj (24×8): sqrt(6 / 32).
  const MatD& w = a.ps.Find("enc.self_attn.in_proj_weight")->value;
  EXPECT_LE(w.cwiseAbs().maxCoeff(), std::sqrt(6.0 / 32.0));
  EXPECT_GT(w.cwiseAbs().maxCoeff(), 0.8 * std::sqrt(6.0 / 32.0));
  const MatD& e = a.ps.Find("emb.word_embeddings.weight")->value;
  EXPECT_NEAR(std::sqrt(e.squaredNorm() / static_cast<double>(e.size())), 0.02, 0.006);
}

TEST(ParamSetTest, FloatDoubleConversion) {
  ToyModel<float> f(3);
  ParamSet<double> d = f.ps.Cast<double>();
  ASSERT_EQ(d.size(), f.ps.size());
  for (int i = 0; i < d.size(); ++i) {
    EXPECT_EQ(d.at(i).name, f.ps.at(i).name);
    EXPECT_EQ(d.at(i).group, f.ps.at(i).group);
    EXPECT_EQ(d.at(i).value, f.ps.at(i).value.cast<double>());
  }
  ParamSet<float> back = d.Cast<float>();
  EXPECT_EQ(back.FlattenValues(), f.ps.FlattenValues());

  // CopyValuesFrom matches by name into an independently built model.
  ToyModel<double> target(99);
  ASSERT_TRUE(target.ps.CopyValuesFrom(f.ps));
  EXPECT_EQ(target.ps.FlattenValues(), f.ps.FlattenValues().cast<double>());
  // A source lacking a parameter is rejected without changing anything.
  ParamSet<float> partial;
  Linear<float> only(&partial, "gru", 2, 2);
  const VecD before = target.ps.FlattenValues();
  EXPECT_FALSE(target.ps.CopyValuesFrom(partial));
  EXPECT_EQ(target.ps.FlattenValues(), before);
}

TEST(ParamSetTest, FlattenUnflattenRoundTrip) {
  ToyModel<double> m(4);
  Rng rng(1);
  for (std::string_view group : {kGroupAll, kGroupNorm, kGroupHead, kGroupBody}) {
    const Eigen::Index n = m.ps.NumElements(group);
    ASSERT_GT(n, 0);
    const VecD v = m.ps.FlattenValues(group);
    ASSERT_EQ(v.size(), n);
    const VecD w = RandomVec(&rng, n);
    const VecD all_before = m.ps.FlattenValues();
    std::vector<MatD> before;
    for (int i = 0; i < m.ps.size(); ++i) before.push_back(m.ps.at(i).value);
    ASSERT_TRUE(m.ps.UnflattenValues(group, w));
    EXPECT_EQ(m.ps.FlattenValues(group), w);
    for (int i = 0; i < m.ps.size(); ++i) {
      if (group != kGroupAll && m.ps.at(i).group != group) {
        EXPECT_EQ(m.ps.at(i).value, before[i]) << "outside the group: " << m.ps.at(i).name;
      }
    }
    ASSERT_TRUE(m.ps.UnflattenValues(group, v));
    EXPECT_EQ(m.ps.FlattenValues(), all_before);
    EXPECT_FALSE(m.ps.UnflattenValues(group, VecD::Zero(n + 1)));
    EXPECT_EQ(m.ps.FlattenValues(), all_before);
  }
  // Layout: registration order, each tensor row-major.
  const VecD flat = m.ps.FlattenValues(kGroupNorm);
  const MatD& g = m.ps.Find("enc.norm1.weight")->value;
  EXPECT_EQ(flat.head(8), Eigen::Map<const VecD>(g.data(), 8));
  // Grads flatten the same way.
  const VecD gw = RandomVec(&rng, m.ps.NumElements(kGroupHead));
  ASSERT_TRUE(m.ps.UnflattenGrads(kGroupHead, gw));
  EXPECT_EQ(m.ps.FlattenGrads(kGroupHead), gw);
  EXPECT_TRUE(m.ps.FlattenGrads(kGroupNorm).isZero());
}

// ---------------------------------------------------------------------------------------------
// Layers

TEST(LinearTest, Gradients) {
  for (bool bias : {true, false}) {
    for (int rows : {1, 4}) {
      SCOPED_TRACE("bias=" + std::to_string(bias) + " rows=" + std::to_string(rows));
      ParamSet<double> ps(1);
      Linear<double> lin(&ps, "fc", 5, 3, bias);
      Rng rng(2);
      RandomizeValues(&ps, &rng);
      MatD x = RandomMat(&rng, rows, 5);
      const MatD r = RandomMat(&rng, rows, 3);
      Linear<double>::Cache cache;
      MatD dx;
      // Closed form.
      MatD y = x * lin.weight()->value.transpose();
      if (bias) y.rowwise() += lin.bias()->value.row(0);
      EXPECT_LE((lin.Forward(x, &cache) - y).norm(), 1e-14);
      CheckGradients(
          &ps, [&] { return Project(r, lin.Forward(x, &cache)); },
          [&] {
            lin.Forward(x, &cache);
            lin.Backward(cache, r, &dx);
          },
          {Input("x", &x, &dx)});
    }
  }
}

TEST(LayerNormTest, NormalisesAndGradients) {
  ParamSet<double> ps(1);
  LayerNorm<double> ln(&ps, "ln", 6);
  Rng rng(3);
  MatD x = RandomMat(&rng, 4, 6, 2.0);
  x.row(1).array() += 1000.0;  // large offset: the two-pass variance must keep precision
  LayerNorm<double>::Cache cache;
  const MatD& y = ln.Forward(x, &cache);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(y.row(i).mean(), 0.0, 1e-12);
    const double var = (y.row(i).array() - y.row(i).mean()).square().mean();
    const double xvar = (x.row(i).array() - x.row(i).mean()).square().mean();
    EXPECT_NEAR(var, xvar / (xvar + 1e-5), 1e-10);
  }
  RandomizeValues(&ps, &rng);
  const MatD r = RandomMat(&rng, 4, 6);
  MatD dx;
  CheckGradients(
      &ps, [&] { return Project(r, ln.Forward(x, &cache)); },
      [&] {
        ln.Forward(x, &cache);
        ln.Backward(cache, r, &dx);
      },
      {Input("x", &x, &dx)});
}

TEST(ActivationTest, ValuesAndGradients) {
  const std::vector<std::pair<ActivationKind, std::string>> kinds = {{ActivationKind::kIdentity, "identity"},
                                                                     {ActivationKind::kRelu, "relu"},
                                                                     {ActivationKind::kGelu, "gelu"},
                                                                     {ActivationKind::kTanh, "tanh"},
                                                                     {ActivationKind::kSigmoid, "sigmoid"}};
  for (const auto& [kind, label] : kinds) {
    SCOPED_TRACE(label);
    Rng rng(4);
    MatD x = RandomMat(&rng, 3, 7, 3.0);
    // Keep ReLU's inputs away from its kink, where central differences are meaningless.
    x = x.unaryExpr([](double v) { return v >= 0 ? v + 0.1 : v - 0.1; });
    Activation<double> act(kind);
    Activation<double>::Cache cache;
    const MatD& y = act.Forward(x, &cache);
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double v = x.data()[i];
      double want = v;
      switch (kind) {
        case ActivationKind::kIdentity:
          break;
        case ActivationKind::kRelu:
          want = std::max(v, 0.0);
          break;
        case ActivationKind::kGelu:
          want = 0.5 * v * (1 + std::tanh(std::sqrt(2 / M_PI) * (v + 0.044715 * v * v * v)));
          break;
        case ActivationKind::kTanh:
          want = std::tanh(v);
          break;
        case ActivationKind::kSigmoid:
          want = 1 / (1 + std::exp(-v));
          break;
      }
      EXPECT_NEAR(y.data()[i], want, 1e-14);
    }
    ParamSet<double> none;
    const MatD r = RandomMat(&rng, 3, 7);
    MatD dx;
    CheckGradients(
        &none, [&] { return Project(r, act.Forward(x, &cache)); },
        [&] {
          act.Forward(x, &cache);
          act.Backward(cache, r, &dx);
        },
        {Input("x", &x, &dx)});
  }
}

TEST(EmbeddingTest, ValuesAndGradients) {
  for (int max_pos : {6, 0}) {
    SCOPED_TRACE("max_positions=" + std::to_string(max_pos));
    ParamSet<double> ps(1);
    Embedding<double> emb(&ps, "emb", 7, 4, max_pos);
    Rng rng(5);
    RandomizeValues(&ps, &rng);
    const std::vector<int> ids = {3, 1, 3, 0, 5};  // repeated id: its gradient rows must add up
    Embedding<double>::Cache cache;
    const MatD& out = emb.Forward(ids, &cache);
    for (int i = 0; i < 5; ++i) {
      MatD want = emb.tokens()->value.row(ids[i]);
      if (max_pos > 0) want += emb.positions()->value.row(i);
      EXPECT_EQ(out.row(i), want);
    }
    const MatD r = RandomMat(&rng, 5, 4);
    CheckGradients(
        &ps, [&] { return Project(r, emb.Forward(ids, &cache)); },
        [&] {
          emb.Forward(ids, &cache);
          emb.Backward(cache, r);
        },
        {});
    // Rows of unused ids (2, 4, 6) get nothing.
    for (int id : {2, 4, 6}) EXPECT_TRUE(emb.tokens()->grad.row(id).isZero());
  }
}

// Direct per-head evaluation of the attention formula from the parameter tensors.
MatD ReferenceAttention(const ParamSet<double>& ps, const std::string& name, int heads, const MatD& query,
                        const MatD& kv, const Mask& mask) {
  const MatD& w = ps.Find(name + ".in_proj_weight")->value;
  const MatD& b = ps.Find(name + ".in_proj_bias")->value;
  const Eigen::Index d = query.cols();
  const Eigen::Index dh = d / heads;
  MatD q = query * w.topRows(d).transpose();
  q.rowwise() += b.leftCols(d).row(0);
  MatD k = kv * w.middleRows(d, d).transpose();
  k.rowwise() += b.middleCols(d, d).row(0);
  MatD v = kv * w.bottomRows(d).transpose();
  v.rowwise() += b.rightCols(d).row(0);
  MatD ctx = MatD::Zero(query.rows(), d);
  for (int h = 0; h < heads; ++h) {
    for (Eigen::Index i = 0; i < query.rows(); ++i) {
      std::vector<double> s(kv.rows(), 0.0);
      double mx = -1e300, z = 0;
      for (Eigen::Index j = 0; j < kv.rows(); ++j) {
        if (mask.size() && !mask(j)) continue;
        s[j] = q.row(i).segment(h * dh, dh).dot(k.row(j).segment(h * dh, dh)) / std::sqrt(double(dh));
        mx = std::max(mx, s[j]);
      }
      for (Eigen::Index j = 0; j < kv.rows(); ++j) {
        if (mask.size() && !mask(j)) continue;
        z += std::exp(s[j] - mx);
      }
      for (Eigen::Index j = 0; j < kv.rows(); ++j) {
        if (mask.size() && !mask(j)) continue;
        ctx.row(i).segment(h * dh, dh) += std::exp(s[j] - mx) / z * v.row(j).segment(h * dh, dh);
      }
    }
  }
  MatD out = ctx * ps.Find(name + ".out_proj.weight")->value.transpose();
  out.rowwise() += ps.Find(name + ".out_proj.bias")->value.row(0);
  return out;
}

TEST(MultiHeadAttentionTest, MatchesReferenceAndGradients) {
  struct Case {
    std::string label;
    int m, n;
    Mask mask;
  };
  const std::vector<Case> cases = {
      {"cross m=3 masked", 3, 5, MakeMask({true, false, true, true, false})},
      {"cross m=1 masked", 1, 6, MakeMask({true, true, false, true, true, false})},
      {"cross m=1 unmasked", 1, 4, Mask()},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.label);
    ParamSet<double> ps(1);
    MultiHeadAttention<double> attn(&ps, "attn", 8, 2);
    Rng rng(6);
    RandomizeValues(&ps, &rng);
    MatD q = RandomMat(&rng, c.m, 8);
    MatD kv = RandomMat(&rng, c.n, 8);
    MultiHeadAttention<double>::Cache cache;
    EXPECT_LE((attn.Forward(q, kv, c.mask, &cache) - ReferenceAttention(ps, "attn", 2, q, kv, c.mask)).norm(),
              1e-12);
    const MatD r = RandomMat(&rng, c.m, 8);
    MatD dq, dkv;
    CheckGradients(
        &ps, [&] { return Project(r, attn.Forward(q, kv, c.mask, &cache)); },
        [&] {
          attn.Forward(q, kv, c.mask, &cache);
          attn.Backward(cache, r, &dq, &dkv);
        },
        {Input("query", &q, &dq), Input("kv", &kv, &dkv)});
    for (Eigen::Index j = 0; j < c.mask.size(); ++j) {
      if (!c.mask(j)) {
        EXPECT_TRUE(dkv.row(j).isZero()) << "masked key " << j << " received gradient";
      }
    }
  }
}

TEST(MultiHeadAttentionTest, SelfAttentionGradients) {
  ParamSet<double> ps(1);
  MultiHeadAttention<double> attn(&ps, "attn", 8, 4);
  Rng rng(7);
  RandomizeValues(&ps, &rng);
  MatD x = RandomMat(&rng, 5, 8);
  const Mask mask = MakeMask({true, true, true, false, true});
  MultiHeadAttention<double>::Cache cache;
  EXPECT_LE((attn.Forward(x, x, mask, &cache) - ReferenceAttention(ps, "attn", 4, x, x, mask)).norm(), 1e-12);
  const MatD r = RandomMat(&rng, 5, 8);
  MatD dq, dkv, dx;
  CheckGradients(
      &ps, [&] { return Project(r, attn.Forward(x, x, mask, &cache)); },
      [&] {
        attn.Forward(x, x, mask, &cache);
        attn.Backward(cache, r, &dq, &dkv);
        dx = dq + dkv;
      },
      {Input("x", &x, &dx)});
}

TEST(MultiHeadAttentionTest, AllKeysMaskedGivesBiasAndNoGradient) {
  ParamSet<double> ps(1);
  MultiHeadAttention<double> attn(&ps, "attn", 4, 2);
  Rng rng(8);
  RandomizeValues(&ps, &rng);
  const MatD q = RandomMat(&rng, 1, 4), kv = RandomMat(&rng, 3, 4);
  MultiHeadAttention<double>::Cache cache;
  const MatD& out = attn.Forward(q, kv, MakeMask({false, false, false}), &cache);
  ASSERT_TRUE(out.allFinite());
  EXPECT_EQ(out, ps.Find("attn.out_proj.bias")->value);
  MatD dq, dkv;
  ps.ZeroGrad();
  attn.Backward(cache, MatD::Ones(1, 4), &dq, &dkv);
  EXPECT_TRUE(dq.isZero());
  EXPECT_TRUE(dkv.isZero());
  EXPECT_TRUE(ps.Find("attn.in_proj_weight")->grad.isZero());
}

// Encode once + Attend for several query sets must give the same outputs and gradients as separate
// Forward calls — the split is what the policy uses to attend the instruction at every step.
TEST(MultiHeadAttentionTest, SharedMemoryMatchesSeparateCalls) {
  ParamSet<double> ps(1);
  MultiHeadAttention<double> attn(&ps, "attn", 8, 2);
  Rng rng(9);
  RandomizeValues(&ps, &rng);
  const MatD kv = RandomMat(&rng, 6, 8);
  const Mask mask = MakeMask({true, true, false, true, true, true});
  std::vector<MatD> qs, rs;
  for (int t = 0; t < 3; ++t) {
    qs.push_back(RandomMat(&rng, 1, 8));
    rs.push_back(RandomMat(&rng, 1, 8));
  }
  // Separate.
  ps.ZeroGrad();
  MatD dkv_sum = MatD::Zero(6, 8), dq, dkv;
  std::vector<MatD> outs, dqs;
  for (int t = 0; t < 3; ++t) {
    MultiHeadAttention<double>::Cache c;
    outs.push_back(attn.Forward(qs[t], kv, mask, &c));
    attn.Backward(c, rs[t], &dq, &dkv);
    dqs.push_back(dq);
    dkv_sum += dkv;
  }
  const VecD grads_separate = ps.FlattenGrads();
  // Shared.
  ps.ZeroGrad();
  MultiHeadAttention<double>::Memory memory;
  attn.Encode(kv, mask, &memory);
  std::vector<MultiHeadAttention<double>::AttendCache> caches(3);
  for (int t = 0; t < 3; ++t) EXPECT_LE((attn.Attend(qs[t], memory, &caches[t]) - outs[t]).norm(), 1e-13);
  MultiHeadAttention<double>::MemoryGrad mg;
  mg.Reset(memory);
  for (int t = 2; t >= 0; --t) {
    attn.BackwardAttend(caches[t], memory, rs[t], &dq, &mg);
    EXPECT_LE((dq - dqs[t]).norm(), 1e-13);
  }
  attn.BackwardEncode(memory, mg, &dkv);
  EXPECT_LE((dkv - dkv_sum).norm(), 1e-12);
  EXPECT_LE((ps.FlattenGrads() - grads_separate).norm(), 1e-12);
}

TEST(TransformerEncoderLayerTest, Gradients) {
  for (bool norm_first : {false, true}) {
    for (ActivationKind act : {ActivationKind::kRelu, ActivationKind::kGelu}) {
      SCOPED_TRACE(std::string(norm_first ? "pre-LN" : "post-LN") +
                   (act == ActivationKind::kRelu ? " relu" : " gelu"));
      ParamSet<double> ps(1);
      TransformerEncoderLayer<double> layer(
          &ps, "enc", {.dim = 8, .num_heads = 2, .ffn_dim = 12, .activation = act, .norm_first = norm_first});
      Rng rng(10);
      RandomizeValues(&ps, &rng);
      MatD x = RandomMat(&rng, 5, 8);
      const Mask mask = MakeMask({true, true, true, true, false});
      const MatD r = RandomMat(&rng, 5, 8);
      TransformerEncoderLayer<double>::Cache cache;
      MatD dx;
      CheckGradients(
          &ps, [&] { return Project(r, layer.Forward(x, mask, &cache)); },
          [&] {
            layer.Forward(x, mask, &cache);
            layer.Backward(cache, r, &dx);
          },
          {Input("x", &x, &dx)});
    }
  }
}

TEST(TransformerEncoderLayerTest, PostLnMatchesComposition) {
  ParamSet<double> ps(1);
  TransformerEncoderLayer<double> layer(&ps, "enc", {.dim = 8, .num_heads = 2, .ffn_dim = 12});
  Rng rng(11);
  RandomizeValues(&ps, &rng);
  const MatD x = RandomMat(&rng, 4, 8);
  TransformerEncoderLayer<double>::Cache cache;
  const MatD y = layer.Forward(x, Mask(), &cache);
  // Rebuild from the documented formula with the same tensors.
  auto ln = [&](const MatD& v, const std::string& n) {
    MatD out(v.rows(), v.cols());
    for (Eigen::Index i = 0; i < v.rows(); ++i) {
      const double mu = v.row(i).mean();
      const double var = (v.row(i).array() - mu).square().mean();
      out.row(i) =
          ((v.row(i).array() - mu) / std::sqrt(var + 1e-5) * ps.Find(n + ".weight")->value.row(0).array() +
           ps.Find(n + ".bias")->value.row(0).array())
              .matrix();
    }
    return out;
  };
  auto lin = [&](const MatD& v, const std::string& n) {
    MatD out = v * ps.Find(n + ".weight")->value.transpose();
    out.rowwise() += ps.Find(n + ".bias")->value.row(0);
    return out;
  };
  const MatD h = ln(x + ReferenceAttention(ps, "enc.self_attn", 2, x, x, Mask()), "enc.norm1");
  const MatD want = ln(h + lin(lin(h, "enc.linear1").cwiseMax(0.0), "enc.linear2"), "enc.norm2");
  EXPECT_LE((y - want).norm(), 1e-12);
}

TEST(GRUCellTest, MatchesPyTorchEquationsAndGradients) {
  ParamSet<double> ps(1);
  GRUCell<double> gru(&ps, "gru", 5, 4);
  Rng rng(12);
  RandomizeValues(&ps, &rng);
  MatD x = RandomMat(&rng, 2, 5);
  MatD h = RandomMat(&rng, 2, 4);
  GRUCell<double>::Cache cache;
  const MatD& out = gru.Forward(x, h, &cache);
  const MatD& wih = ps.Find("gru.weight_ih")->value;
  const MatD& whh = ps.Find("gru.weight_hh")->value;
  const MatD& bih = ps.Find("gru.bias_ih")->value;
  const MatD& bhh = ps.Find("gru.bias_hh")->value;
  auto sig = [](double v) { return 1 / (1 + std::exp(-v)); };
  for (int b = 0; b < 2; ++b) {
    for (int j = 0; j < 4; ++j) {
      auto gate = [&](int g, const MatD& w, const MatD& bias, const MatD& in) {
        return w.row(g * 4 + j).dot(in.row(b)) + bias(0, g * 4 + j);
      };
      const double r = sig(gate(0, wih, bih, x) + gate(0, whh, bhh, h));
      const double z = sig(gate(1, wih, bih, x) + gate(1, whh, bhh, h));
      const double n = std::tanh(gate(2, wih, bih, x) + r * gate(2, whh, bhh, h));
      EXPECT_NEAR(out(b, j), (1 - z) * n + z * h(b, j), 1e-14);
    }
  }
  const MatD r = RandomMat(&rng, 2, 4);
  MatD dx, dh;
  CheckGradients(
      &ps, [&] { return Project(r, gru.Forward(x, h, &cache)); },
      [&] {
        gru.Forward(x, h, &cache);
        gru.Backward(cache, r, &dx, &dh);
      },
      {Input("x", &x, &dx), Input("h_prev", &h, &dh)});
}

TEST(DotScorerTest, ClosedFormAndGradients) {
  for (bool bias : {false, true}) {
    SCOPED_TRACE(bias ? "bias" : "no bias");
    ParamSet<double> ps(1);
    DotScorer<double> scorer(&ps, "scorer", 6, 4, bias);
    Rng rng(13);
    RandomizeValues(&ps, &rng);
    MatD s = RandomMat(&rng, 1, 6);
    MatD e = RandomMat(&rng, 5, 4);
    DotScorer<double>::Cache cache;
    const VecD& logits = scorer.Forward(s, e, &cache);
    MatD u = s * ps.Find("scorer.proj.weight")->value.transpose();
    if (bias) u += ps.Find("scorer.proj.bias")->value;
    for (int j = 0; j < 5; ++j) EXPECT_NEAR(logits(j), e.row(j).dot(u.row(0)) / 2.0, 1e-14);
    const VecD r = RandomVec(&rng, 5);
    MatD ds, de;
    CheckGradients(
        &ps, [&] { return r.dot(scorer.Forward(s, e, &cache)); },
        [&] {
          scorer.Forward(s, e, &cache);
          scorer.Backward(cache, r, &ds, &de);
        },
        {Input("state", &s, &ds), Input("candidates", &e, &de)});
  }
}

// ---------------------------------------------------------------------------------------------
// Softmax, entropy and losses

TEST(SoftmaxTest, MaskedEntriesAreExcluded) {
  const double inf = std::numeric_limits<double>::infinity();
  VecD logits(5);
  logits << 1.0, inf, -0.5, std::nan(""), 2.0;
  const Mask mask = MakeMask({true, false, true, false, true});
  SoftmaxCache<double> c;
  const VecD& p = MaskedSoftmax<double>(logits, mask, &c);
  ASSERT_TRUE(p.allFinite());
  EXPECT_EQ(p(1), 0.0);
  EXPECT_EQ(p(3), 0.0);
  const double z = std::exp(1.0) + std::exp(-0.5) + std::exp(2.0);
  EXPECT_NEAR(p(0), std::exp(1.0) / z, 1e-15);
  EXPECT_NEAR(p(4), std::exp(2.0) / z, 1e-15);
  EXPECT_NEAR(p.sum(), 1.0, 1e-15);
  // Same distribution as the softmax of the valid entries alone.
  VecD valid(3);
  valid << 1.0, -0.5, 2.0;
  SoftmaxCache<double> cv;
  const VecD pv = MaskedSoftmax<double>(valid, Mask(), &cv);
  EXPECT_NEAR(MaskedEntropy(c), MaskedEntropy(cv), 1e-15);
  VecD dl;
  MaskedEntropyBackward(c, 1.0, &dl);
  ASSERT_TRUE(dl.allFinite());
  EXPECT_EQ(dl(1), 0.0);
  EXPECT_EQ(dl(3), 0.0);
  MaskedSoftmaxBackward<double>(c, VecD::Ones(5), &dl);
  EXPECT_EQ(dl(1), 0.0);
  EXPECT_EQ(dl(3), 0.0);
  // Nothing valid: all-zero distribution with zero entropy, no NaN.
  SoftmaxCache<double> none;
  EXPECT_TRUE(MaskedSoftmax<double>(logits, Mask::Constant(5, false), &none).isZero());
  EXPECT_EQ(MaskedEntropy(none), 0.0);
}

TEST(SoftmaxTest, EntropyOfUniformIsLogK) {
  for (int k : {1, 2, 5, 8}) {
    VecD logits = VecD::Constant(k + 3, 0.7);
    logits.tail(3) << 100.0, -100.0, 5.0;  // masked away
    Mask mask = Mask::Constant(k + 3, true);
    mask.tail(3).setConstant(false);
    SoftmaxCache<double> c;
    MaskedSoftmax<double>(logits, mask, &c);
    EXPECT_NEAR(MaskedEntropy(c), std::log(static_cast<double>(k)), 1e-14) << "k = " << k;
    VecD dl;
    MaskedEntropyBackward(c, 1.0, &dl);
    EXPECT_LE(dl.norm(), 1e-14) << "uniform is a stationary point of the entropy";
  }
  // Large logits do not overflow.
  VecD big(3);
  big << 1000.0, 1000.0, -1000.0;
  SoftmaxCache<double> c;
  MaskedSoftmax<double>(big, Mask(), &c);
  EXPECT_NEAR(MaskedEntropy(c), std::log(2.0), 1e-14);
}

TEST(SoftmaxTest, Gradients) {
  Rng rng(14);
  VecD logits = RandomVec(&rng, 6, 2.0);
  const Mask mask = MakeMask({true, true, false, true, false, true});
  const VecD r = RandomVec(&rng, 6);
  ParamSet<double> none;
  SoftmaxCache<double> c;
  VecD dl;
  // Softmax through a linear read-out.
  CheckGradients(
      &none, [&] { return r.dot(MaskedSoftmax<double>(logits, mask, &c)); },
      [&] {
        MaskedSoftmax<double>(logits, mask, &c);
        MaskedSoftmaxBackward<double>(c, r, &dl);
      },
      {Input("logits", &logits, &dl)});
  // Entropy, scaled by a non-unit upstream gradient.
  CheckGradients(
      &none,
      [&] {
        MaskedSoftmax<double>(logits, mask, &c);
        return -0.7 * MaskedEntropy(c);
      },
      [&] {
        MaskedSoftmax<double>(logits, mask, &c);
        MaskedEntropyBackward(c, -0.7, &dl);
      },
      {Input("logits", &logits, &dl)});
}

TEST(LossTest, CrossEntropyClosedFormAndGradient) {
  Rng rng(15);
  VecD logits = RandomVec(&rng, 7, 3.0);
  const Mask mask = MakeMask({true, false, true, true, true, false, true});
  const int target = 3;
  VecD d;
  const double loss = MaskedCrossEntropy<double>(logits, mask, target, &d);
  double z = 0;
  for (int j = 0; j < 7; ++j) z += mask(j) ? std::exp(logits(j)) : 0.0;
  EXPECT_NEAR(loss, std::log(z) - logits(target), 1e-14);
  for (int j = 0; j < 7; ++j) {
    const double want = mask(j) ? std::exp(logits(j)) / z - (j == target ? 1.0 : 0.0) : 0.0;
    EXPECT_NEAR(d(j), want, 1e-15);
  }
  ParamSet<double> none;
  CheckGradients(
      &none, [&] { return MaskedCrossEntropy<double>(logits, mask, target, nullptr); },
      [&] { MaskedCrossEntropy<double>(logits, mask, target, &d); }, {Input("logits", &logits, &d)});
  // Overload on an existing softmax agrees.
  SoftmaxCache<double> c;
  MaskedSoftmax<double>(logits, mask, &c);
  VecD d2;
  EXPECT_EQ(MaskedCrossEntropy<double>(c, target, &d2), loss);
  EXPECT_EQ(d2, d);
}

TEST(LossTest, BceWithLogitsClosedFormStableAndGradient) {
  for (double x : {-3.0, -0.2, 0.0, 0.5, 4.0}) {
    for (double y : {0.0, 0.3, 1.0}) {
      double g;
      const double loss = BceWithLogits(x, y, &g);
      const double s = 1 / (1 + std::exp(-x));
      EXPECT_NEAR(loss, -(y * std::log(s) + (1 - y) * std::log(1 - s)), 1e-14);
      EXPECT_NEAR(g, s - y, 1e-15);
    }
  }
  // Extreme logits: the naive form would give inf or NaN.
  double g;
  EXPECT_NEAR(BceWithLogits(100.0, 0.0, &g), 100.0, 1e-12);
  EXPECT_NEAR(g, 1.0, 1e-15);
  EXPECT_NEAR(BceWithLogits(-100.0, 0.0, &g), 0.0, 1e-40);
  EXPECT_NEAR(g, 0.0, 1e-40);
  EXPECT_NEAR(BceWithLogits(-800.0, 1.0, &g), 800.0, 1e-12);
  EXPECT_NEAR(g, -1.0, 1e-15);
  EXPECT_TRUE(std::isfinite(BceWithLogits(800.0f, 0.0f, static_cast<float*>(nullptr))));

  Rng rng(16);
  VecD logits = RandomVec(&rng, 6, 3.0);
  VecD targets(6);
  targets << 0, 1, 0.5, 1, 0, 0.25;
  const Mask mask = MakeMask({true, true, true, false, true, true});
  VecD d;
  ParamSet<double> none;
  CheckGradients(
      &none, [&] { return BceWithLogits<double>(logits, targets, mask, nullptr); },
      [&] { BceWithLogits<double>(logits, targets, mask, &d); }, {Input("logits", &logits, &d)});
  EXPECT_EQ(d(3), 0.0);
  double sum = 0;
  for (int i = 0; i < 6; ++i) sum += mask(i) ? BceWithLogits(logits(i), targets(i), &g) : 0.0;
  EXPECT_NEAR(BceWithLogits<double>(logits, targets, mask, nullptr), sum, 1e-14);
}

// ---------------------------------------------------------------------------------------------
// Whole chain: BPTT over 3 steps through every layer kind.

constexpr int kSteps = 3;
constexpr int kDim = 8;

template <typename T>
struct ChainModel {
  explicit ChainModel(uint64_t seed)
      : ps(seed),
        emb(&ps, "emb", 13, kDim, 8),
        enc(&ps, "enc", {.dim = kDim, .num_heads = 2, .ffn_dim = 16, .activation = ActivationKind::kGelu}),
        gru(&ps, "gru", kDim, kDim),
        cross(&ps, "cross", kDim, 2),
        scorer(&ps, "head.scorer", kDim, kDim) {
    ps.SetGroup("head.", kGroupHead);
  }
  ParamSet<T> ps;
  Embedding<T> emb;
  TransformerEncoderLayer<T> enc;
  GRUCell<T> gru;
  MultiHeadAttention<T> cross;
  DotScorer<T> scorer;
};

template <typename T>
struct ChainData {
  std::vector<int> ids = {2, 7, 1, 12, 5, 0, 0};
  Mask instr_mask = MakeMask({true, true, true, true, true, false, false});
  Mat<T> h0, x0;
  std::vector<Mat<T>> cands;
  std::vector<Mask> cand_masks = {MakeMask({true, true, true, false}),
                                  MakeMask({true, true, true, true, true}), MakeMask({false, true, true})};
  std::vector<int> targets = {2, 0, 1};
  double entropy_weight = 0.3;

  template <typename U>
  ChainData<U> Cast() const {
    ChainData<U> out;
    out.h0 = h0.template cast<U>();
    out.x0 = x0.template cast<U>();
    for (const auto& c : cands) out.cands.push_back(c.template cast<U>());
    return out;
  }
};

ChainData<double> MakeChainData() {
  Rng rng(17);
  ChainData<double> d;
  d.h0 = RandomMat(&rng, 1, kDim);
  d.x0 = RandomMat(&rng, 1, kDim);
  for (int n : {4, 5, 3}) d.cands.push_back(RandomMat(&rng, n, kDim));
  return d;
}

template <typename T>
struct ChainCaches {
  typename Embedding<T>::Cache emb;
  typename TransformerEncoderLayer<T>::Cache enc;
  typename MultiHeadAttention<T>::Memory memory;
  typename GRUCell<T>::Cache gru[kSteps];
  typename MultiHeadAttention<T>::AttendCache attend[kSteps];
  typename DotScorer<T>::Cache scorer[kSteps];
  SoftmaxCache<T> softmax[kSteps];
  Mat<T> x[kSteps], h[kSteps], s[kSteps];
};

template <typename T>
struct ChainGrads {
  Mat<T> h0, x0;
  std::vector<Mat<T>> cands;
};

// Per step t: x_t = (t = 0 ? x0 : cand_{t−1}[target_{t−1}] + ctx_{t−1}), h_t = GRU(x_t, h_{t−1}),
// ctx_t = CrossAttn(h_t → instruction), logits_t = Scorer(ctx_t + h_t, cands_t),
// loss += CE(logits_t, target_t) − w · H(softmax(logits_t)).
template <typename T>
T ChainForward(const ChainModel<T>& m, const ChainData<T>& d, ChainCaches<T>* c) {
  const Mat<T>& e = m.emb.Forward(d.ids, &c->emb);
  const Mat<T>& instr = m.enc.Forward(e, d.instr_mask, &c->enc);
  m.cross.Encode(instr, d.instr_mask, &c->memory);
  T loss = 0;
  for (int t = 0; t < kSteps; ++t) {
    if (t == 0) {
      c->x[t] = d.x0;
    } else {
      c->x[t] = d.cands[t - 1].row(d.targets[t - 1]) + c->attend[t - 1].out;
    }
    c->h[t] = m.gru.Forward(c->x[t], t == 0 ? d.h0 : c->h[t - 1], &c->gru[t]);
    c->s[t] = m.cross.Attend(c->h[t], c->memory, &c->attend[t]) + c->h[t];
    const Vec<T>& logits = m.scorer.Forward(c->s[t], d.cands[t], &c->scorer[t]);
    MaskedSoftmax<T>(logits, d.cand_masks[t], &c->softmax[t]);
    loss += MaskedCrossEntropy<T>(c->softmax[t], d.targets[t], nullptr) -
            static_cast<T>(d.entropy_weight) * MaskedEntropy(c->softmax[t]);
  }
  return loss;
}

template <typename T>
void ChainBackward(ChainModel<T>* m, const ChainData<T>& d, const ChainCaches<T>& c, ChainGrads<T>* g) {
  typename MultiHeadAttention<T>::MemoryGrad dmem;
  dmem.Reset(c.memory);
  g->cands.resize(d.cands.size());  // reused across calls: the gradient checker holds pointers
  for (size_t t = 0; t < d.cands.size(); ++t) g->cands[t].setZero(d.cands[t].rows(), d.cands[t].cols());
  Mat<T> dh_next = Mat<T>::Zero(1, kDim), dctx_next = Mat<T>::Zero(1, kDim);
  Mat<T> ds, dcand, dq, dx, dh_prev, dh;
  Vec<T> dlogits, dent;
  for (int t = kSteps - 1; t >= 0; --t) {
    MaskedCrossEntropy<T>(c.softmax[t], d.targets[t], &dlogits);
    MaskedEntropyBackward<T>(c.softmax[t], -static_cast<T>(d.entropy_weight), &dent);
    dlogits += dent;
    m->scorer.Backward(c.scorer[t], dlogits, &ds, &dcand);
    g->cands[t] += dcand;
    m->cross.BackwardAttend(c.attend[t], c.memory, ds + dctx_next, &dq, &dmem);
    dh = ds + dh_next + dq;
    m->gru.Backward(c.gru[t], dh, &dx, &dh_prev);
    dh_next = dh_prev;
    if (t > 0) {
      dctx_next = dx;
      g->cands[t - 1].row(d.targets[t - 1]) += dx;
    } else {
      g->x0 = dx;
    }
  }
  g->h0 = dh_next;
  Mat<T> dinstr, demb;
  m->cross.BackwardEncode(c.memory, dmem, &dinstr);
  m->enc.Backward(c.enc, dinstr, &demb);
  m->emb.Backward(c.emb, demb);
}

TEST(ChainTest, BackpropagationThroughTimeMatchesFiniteDifferences) {
  ChainModel<double> m(21);
  ASSERT_TRUE(m.ps.ok()) << m.ps.error();
  Rng rng(22);
  RandomizeValues(&m.ps, &rng, 0.4);
  ChainData<double> d = MakeChainData();
  ChainCaches<double> c;
  ChainGrads<double> g;
  // Sizes g.cands once, so the gradient checker can keep pointers to its entries.
  ChainForward(m, d, &c);
  ChainBackward(&m, d, c, &g);
  std::vector<Checked> inputs = {Input("h0", &d.h0, &g.h0), Input("x0", &d.x0, &g.x0)};
  for (int t = 0; t < kSteps; ++t)
    inputs.push_back(Input("cands" + std::to_string(t), &d.cands[t], &g.cands[t]));
  // The padded instruction positions 5 and 6 are attended by nothing that reaches the loss, so
  // their embedding rows get no gradient; every tensor still has nonzero entries elsewhere.
  CheckGradients(
      &m.ps, [&] { return ChainForward(m, d, &c); },
      [&] {
        ChainForward(m, d, &c);
        ChainBackward(&m, d, c, &g);
      },
      inputs);
}

// A float model's gradients checked against the same model in double, as the lead will do for the
// assembled policy: build both, copy values, run, compare.
TEST(ChainTest, FloatModelAgreesWithDoubleModel) {
  ChainModel<double> md(21);
  Rng rng(23);
  RandomizeValues(&md.ps, &rng, 0.4);
  ChainModel<float> mf(0);
  ASSERT_TRUE(mf.ps.CopyValuesFrom(md.ps));
  const ChainData<double> dd = MakeChainData();
  const ChainData<float> df = dd.Cast<float>();
  ChainCaches<double> cd;
  ChainCaches<float> cf;
  ChainGrads<double> gd;
  ChainGrads<float> gf;
  md.ps.ZeroGrad();
  mf.ps.ZeroGrad();
  const double ld = ChainForward(md, dd, &cd);
  const float lf = ChainForward(mf, df, &cf);
  ChainBackward(&md, dd, cd, &gd);
  ChainBackward(&mf, df, cf, &gf);
  EXPECT_NEAR(lf, ld, 1e-5 * std::abs(ld));
  const ParamSet<double> as_double = mf.ps.Cast<double>();
  for (int i = 0; i < md.ps.size(); ++i) {
    const MatD& want = md.ps.at(i).grad;
    const MatD& got = as_double.at(i).grad;
    EXPECT_LE((got - want).norm(), 1e-4 * want.norm() + 1e-6) << md.ps.at(i).name;
  }
}

}  // namespace
}  // namespace atena::model
