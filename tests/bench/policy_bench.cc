// Policy speed at the default size (D = 128, 4 heads, FFN 256, one transformer layer), float, one
// thread: forward per step, and forward + backward of a 7-step episode with a 30-token instruction
// and 6 candidates per step. Counters report FLOPs per episode and the achieved GFLOP/s, so the
// fraction of this machine's matrix-multiply peak (see BM_Gemm128 in atena-layers-bench) follows.
#include <benchmark/benchmark.h>

#include "common/model/layers/rng.h"
#include "common/model/policy.h"

namespace atena::model {
namespace {

constexpr int kTokens = 30, kSteps = 7, kCands = 6, kFeat = 39;

PolicyConfig Config() {
  PolicyConfig c;
  c.vocab_size = 1000;
  c.candidate_dim = kFeat;
  c.object_dim = 33;
  return c;
}

struct Inputs {
  std::vector<int> tokens;
  std::vector<Mat<float>> feats;
  Inputs() {
    Rng rng(5);
    for (int i = 0; i < kTokens; ++i) tokens.push_back(3 + rng.UniformInt(900));
    for (int t = 0; t < kSteps; ++t) {
      Mat<float> f(kCands, kFeat);
      for (int i = 0; i < f.size(); ++i) f.data()[i] = static_cast<float>(rng.Normal());
      feats.push_back(f);
    }
  }
};

// Multiply-adds ×2 of the matrix products in one episode's forward pass (the backward costs ~2×).
double ForwardFlops(const PolicyConfig& c) {
  const double d = c.dim, l = kTokens, k = kCands;
  const double encoder = l * (4 * d * d + 2 * d * c.ffn_dim) + 2 * l * l * d;  // projections, FFN, scores
  const double memory = 2 * l * d * d + d * d;                                 // K/V for cross-attn, h0
  const double step = k * kFeat * d + 3 * d * 2 * d + 3 * d * d                // candidates, GRU
                      + 2 * d * d + 2 * l * d                                  // cross-attn query/out, scores
                      + 2 * d * d + d * d + k * d;                             // fuse, scorer
  return 2 * (encoder + memory + kSteps * step);
}

void BM_PolicyStepForward(benchmark::State& state) {
  Policy<float> p(Config());
  Inputs in;
  Policy<float>::EpisodeCache ep;
  p.Begin(in.tokens, &ep);
  int t = 0;
  for (auto _ : state) {
    if (t == kSteps) {
      state.PauseTiming();
      p.Begin(in.tokens, &ep);
      t = 0;
      state.ResumeTiming();
    }
    const auto& s = p.Step(in.feats[t], Mask(), &ep);
    benchmark::DoNotOptimize(s.entropy);
    p.SetAction(t % kCands, &ep);
    ++t;
  }
}
BENCHMARK(BM_PolicyStepForward);

void BM_EpisodeForward(benchmark::State& state) {
  Policy<float> p(Config());
  Inputs in;
  Policy<float>::EpisodeCache ep;
  for (auto _ : state) {
    p.Begin(in.tokens, &ep);
    for (int t = 0; t < kSteps; ++t) {
      benchmark::DoNotOptimize(p.Step(in.feats[t], Mask(), &ep).entropy);
      p.SetAction(t % kCands, &ep);
    }
  }
  state.counters["flops"] = ForwardFlops(p.config());
  state.counters["GFLOP/s"] =
      benchmark::Counter(ForwardFlops(p.config()) * state.iterations() / 1e9, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EpisodeForward)->Unit(benchmark::kMicrosecond);

void BM_EpisodeForwardBackward(benchmark::State& state) {
  Policy<float> p(Config());
  Inputs in;
  Policy<float>::EpisodeCache ep;
  Policy<float>::StepGrads g;
  g.dlogits.resize(kSteps);
  for (auto _ : state) {
    p.Begin(in.tokens, &ep);
    for (int t = 0; t < kSteps; ++t) {
      const auto& s = p.Step(in.feats[t], Mask(), &ep);
      MaskedCrossEntropy(s.softmax, t % kCands, &g.dlogits[t]);
      p.SetAction(t % kCands, &ep);
    }
    p.Backward(ep, g);
  }
  const double flops = 3 * ForwardFlops(p.config());
  state.counters["flops"] = flops;
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * state.iterations() / 1e9, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EpisodeForwardBackward)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace atena::model

BENCHMARK_MAIN();
