// Per-layer forward/backward timings in float at the policy's width D = 128, a 128³ GEMM to read
// off this machine's single-core Eigen peak, and a policy-shaped episode (30-token instruction
// through one transformer layer, 7 steps of GRU + cross-attention + scorer over 8 candidates) to
// check the budget: forward ≤ 100 µs per step, forward + backward of an episode ≤ 2 ms.
#include <benchmark/benchmark.h>

#include <vector>

#include "common/model/layers/layers.h"

namespace atena::model {
namespace {

using F = float;
using MatF = Mat<F>;
using VecF = Vec<F>;

constexpr int kDim = 128;
constexpr int kHeads = 4;
constexpr int kTokens = 30;
constexpr int kCandidates = 8;
constexpr int kSteps = 7;

MatF RandomMat(Rng* rng, int rows, int cols) {
  MatF m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<F>(rng->Uniform(-1.0, 1.0));
  return m;
}

void SetFlops(benchmark::State& state, double flops_per_iteration) {
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops_per_iteration * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Gemm128(benchmark::State& state) {
  Rng rng(1);
  const MatF a = RandomMat(&rng, 128, 128), b = RandomMat(&rng, 128, 128);
  MatF c(128, 128);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  SetFlops(state, 2.0 * 128 * 128 * 128);
}
BENCHMARK(BM_Gemm128);

// The shape the transformer's FFN runs: 30 tokens × 128 → 512.
void BM_Gemm30x128x512(benchmark::State& state) {
  Rng rng(1);
  const MatF x = RandomMat(&rng, kTokens, kDim), w = RandomMat(&rng, 512, kDim);
  MatF y(kTokens, 512);
  for (auto _ : state) {
    y.noalias() = x * w.transpose();
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  SetFlops(state, 2.0 * kTokens * kDim * 512);
}
BENCHMARK(BM_Gemm30x128x512);

double TransformerFlops(int ffn) {
  const double l = kTokens, d = kDim;
  return 2 * l * d * 3 * d + 2 * 2 * l * l * d + 2 * l * d * d + 2 * 2 * l * d * ffn;
}

void BM_TransformerForward(benchmark::State& state) {
  const int ffn = static_cast<int>(state.range(0));
  ParamSet<F> ps(1);
  TransformerEncoderLayer<F> layer(&ps, "enc", {.dim = kDim, .num_heads = kHeads, .ffn_dim = ffn});
  Rng rng(2);
  const MatF x = RandomMat(&rng, kTokens, kDim);
  TransformerEncoderLayer<F>::Cache cache;
  for (auto _ : state) benchmark::DoNotOptimize(layer.Forward(x, Mask(), &cache).data());
  SetFlops(state, TransformerFlops(ffn));
}
BENCHMARK(BM_TransformerForward)->Arg(256)->Arg(512)->Unit(benchmark::kMicrosecond);

void BM_TransformerBackward(benchmark::State& state) {
  const int ffn = static_cast<int>(state.range(0));
  ParamSet<F> ps(1);
  TransformerEncoderLayer<F> layer(&ps, "enc", {.dim = kDim, .num_heads = kHeads, .ffn_dim = ffn});
  Rng rng(2);
  const MatF x = RandomMat(&rng, kTokens, kDim), dy = RandomMat(&rng, kTokens, kDim);
  TransformerEncoderLayer<F>::Cache cache;
  layer.Forward(x, Mask(), &cache);
  MatF dx;
  for (auto _ : state) {
    layer.Backward(cache, dy, &dx);
    benchmark::DoNotOptimize(dx.data());
  }
  SetFlops(state, 2 * TransformerFlops(ffn));
}
BENCHMARK(BM_TransformerBackward)->Arg(256)->Arg(512)->Unit(benchmark::kMicrosecond);

void BM_GruStepForward(benchmark::State& state) {
  ParamSet<F> ps(1);
  GRUCell<F> gru(&ps, "gru", kDim, kDim);
  Rng rng(3);
  const MatF x = RandomMat(&rng, 1, kDim), h = RandomMat(&rng, 1, kDim);
  GRUCell<F>::Cache cache;
  for (auto _ : state) benchmark::DoNotOptimize(gru.Forward(x, h, &cache).data());
}
BENCHMARK(BM_GruStepForward);

void BM_GruStepBackward(benchmark::State& state) {
  ParamSet<F> ps(1);
  GRUCell<F> gru(&ps, "gru", kDim, kDim);
  Rng rng(3);
  const MatF x = RandomMat(&rng, 1, kDim), h = RandomMat(&rng, 1, kDim), dh = RandomMat(&rng, 1, kDim);
  GRUCell<F>::Cache cache;
  gru.Forward(x, h, &cache);
  MatF dx, dh_prev;
  for (auto _ : state) {
    gru.Backward(cache, dh, &dx, &dh_prev);
    benchmark::DoNotOptimize(dh_prev.data());
  }
}
BENCHMARK(BM_GruStepBackward);

// Full Forward: projects the 30 keys/values every call.
void BM_CrossAttentionForward(benchmark::State& state) {
  ParamSet<F> ps(1);
  MultiHeadAttention<F> attn(&ps, "cross", kDim, kHeads);
  Rng rng(4);
  const MatF q = RandomMat(&rng, 1, kDim), kv = RandomMat(&rng, kTokens, kDim);
  MultiHeadAttention<F>::Cache cache;
  for (auto _ : state) benchmark::DoNotOptimize(attn.Forward(q, kv, Mask(), &cache).data());
}
BENCHMARK(BM_CrossAttentionForward);

// Attend against a memory encoded once (the per-step cost in the policy).
void BM_CrossAttentionAttend(benchmark::State& state) {
  ParamSet<F> ps(1);
  MultiHeadAttention<F> attn(&ps, "cross", kDim, kHeads);
  Rng rng(4);
  const MatF q = RandomMat(&rng, 1, kDim), kv = RandomMat(&rng, kTokens, kDim);
  MultiHeadAttention<F>::Memory memory;
  attn.Encode(kv, Mask(), &memory);
  MultiHeadAttention<F>::AttendCache cache;
  for (auto _ : state) benchmark::DoNotOptimize(attn.Attend(q, memory, &cache).data());
}
BENCHMARK(BM_CrossAttentionAttend);

void BM_CrossAttentionBackwardAttend(benchmark::State& state) {
  ParamSet<F> ps(1);
  MultiHeadAttention<F> attn(&ps, "cross", kDim, kHeads);
  Rng rng(4);
  const MatF q = RandomMat(&rng, 1, kDim), kv = RandomMat(&rng, kTokens, kDim), dy = RandomMat(&rng, 1, kDim);
  MultiHeadAttention<F>::Memory memory;
  attn.Encode(kv, Mask(), &memory);
  MultiHeadAttention<F>::AttendCache cache;
  attn.Attend(q, memory, &cache);
  MultiHeadAttention<F>::MemoryGrad mg;
  mg.Reset(memory);
  MatF dq;
  for (auto _ : state) {
    attn.BackwardAttend(cache, memory, dy, &dq, &mg);
    benchmark::DoNotOptimize(dq.data());
  }
}
BENCHMARK(BM_CrossAttentionBackwardAttend);

void BM_CrossAttentionBackward(benchmark::State& state) {
  ParamSet<F> ps(1);
  MultiHeadAttention<F> attn(&ps, "cross", kDim, kHeads);
  Rng rng(4);
  const MatF q = RandomMat(&rng, 1, kDim), kv = RandomMat(&rng, kTokens, kDim), dy = RandomMat(&rng, 1, kDim);
  MultiHeadAttention<F>::Cache cache;
  attn.Forward(q, kv, Mask(), &cache);
  MatF dq, dkv;
  for (auto _ : state) {
    attn.Backward(cache, dy, &dq, &dkv);
    benchmark::DoNotOptimize(dkv.data());
  }
}
BENCHMARK(BM_CrossAttentionBackward);

void BM_ScorerForward(benchmark::State& state) {
  ParamSet<F> ps(1);
  DotScorer<F> scorer(&ps, "scorer", kDim, kDim);
  Rng rng(5);
  const MatF s = RandomMat(&rng, 1, kDim), e = RandomMat(&rng, kCandidates, kDim);
  DotScorer<F>::Cache cache;
  for (auto _ : state) benchmark::DoNotOptimize(scorer.Forward(s, e, &cache).data());
}
BENCHMARK(BM_ScorerForward);

void BM_ScorerBackward(benchmark::State& state) {
  ParamSet<F> ps(1);
  DotScorer<F> scorer(&ps, "scorer", kDim, kDim);
  Rng rng(5);
  const MatF s = RandomMat(&rng, 1, kDim), e = RandomMat(&rng, kCandidates, kDim);
  DotScorer<F>::Cache cache;
  scorer.Forward(s, e, &cache);
  const VecF dl = VecF::Ones(kCandidates);
  MatF ds, de;
  for (auto _ : state) {
    scorer.Backward(cache, dl, &ds, &de);
    benchmark::DoNotOptimize(ds.data());
  }
}
BENCHMARK(BM_ScorerBackward);

void BM_SoftmaxEntropyCe(benchmark::State& state) {
  Rng rng(6);
  VecF logits(kCandidates);
  for (int i = 0; i < kCandidates; ++i) logits(i) = static_cast<F>(rng.Uniform(-2, 2));
  Mask mask = Mask::Constant(kCandidates, true);
  mask(kCandidates - 1) = false;
  SoftmaxCache<F> cache;
  VecF d_ce, d_ent;
  for (auto _ : state) {
    MaskedSoftmax<F>(logits, mask, &cache);
    F loss = MaskedCrossEntropy<F>(cache, 2, &d_ce) + MaskedEntropy(cache);
    MaskedEntropyBackward<F>(cache, 1, &d_ent);
    benchmark::DoNotOptimize(loss);
    benchmark::DoNotOptimize(d_ent.data());
  }
}
BENCHMARK(BM_SoftmaxEntropyCe);

// A policy-shaped model: instruction encoder run once per episode, then per step
// h_t = GRU(x_t, h_{t−1}), ctx_t = Attend(h_t → instruction), logits = Scorer(ctx_t + h_t, cands_t),
// loss = CE + entropy; the next input is the chosen candidate's feature plus ctx_t.
struct Policy {
  explicit Policy(int ffn)
      : ps(1),
        emb(&ps, "emb", 1000, kDim, 80),
        enc(&ps, "enc", {.dim = kDim, .num_heads = kHeads, .ffn_dim = ffn}),
        gru(&ps, "gru", kDim, kDim),
        cross(&ps, "cross", kDim, kHeads),
        scorer(&ps, "head.scorer", kDim, kDim) {
    ps.SetGroup("head.", kGroupHead);
    Rng rng(7);
    for (int i = 0; i < kTokens; ++i) ids.push_back(rng.UniformInt(1000));
    for (int t = 0; t < kSteps; ++t) {
      cands.push_back(RandomMat(&rng, kCandidates, kDim));
      targets.push_back(rng.UniformInt(kCandidates));
    }
    h0 = MatF::Zero(1, kDim);
    x0 = RandomMat(&rng, 1, kDim);
    instr_mask = Mask::Constant(kTokens, true);
    instr_mask.tail(3).setConstant(false);  // padding
  }

  F Forward() {
    const MatF& instr = enc.Forward(emb.Forward(ids, &emb_cache), instr_mask, &enc_cache);
    cross.Encode(instr, instr_mask, &memory);
    F loss = 0;
    for (int t = 0; t < kSteps; ++t) loss += ForwardStep(t);
    return loss;
  }

  F ForwardStep(int t) {
    if (t == 0) {
      x[t] = x0;
    } else {
      x[t] = cands[t - 1].row(targets[t - 1]) + attend[t - 1].out;
    }
    const MatF& h = gru.Forward(x[t], t == 0 ? h0 : gru_cache[t - 1].h, &gru_cache[t]);
    s[t] = cross.Attend(h, memory, &attend[t]) + h;
    MaskedSoftmax<F>(scorer.Forward(s[t], cands[t], &scorer_cache[t]), Mask(), &softmax[t]);
    return MaskedCrossEntropy<F>(softmax[t], targets[t], nullptr) + F(0.1) * MaskedEntropy(softmax[t]);
  }

  void Backward() {
    ps.ZeroGrad();
    dmemory.Reset(memory);
    dh_next.setZero(1, kDim);
    dctx_next.setZero(1, kDim);
    for (int t = kSteps - 1; t >= 0; --t) {
      MaskedCrossEntropy<F>(softmax[t], targets[t], &dlogits);
      MaskedEntropyBackward<F>(softmax[t], F(0.1), &dent);
      dlogits += dent;
      scorer.Backward(scorer_cache[t], dlogits, &ds, nullptr);
      dctx = ds + dctx_next;
      cross.BackwardAttend(attend[t], memory, dctx, &dq, &dmemory);
      dh = ds + dh_next + dq;
      gru.Backward(gru_cache[t], dh, &dx, &dh_next);
      dctx_next = dx;
    }
    cross.BackwardEncode(memory, dmemory, &dinstr);
    enc.Backward(enc_cache, dinstr, &demb);
    emb.Backward(emb_cache, demb);
  }

  ParamSet<F> ps;
  Embedding<F> emb;
  TransformerEncoderLayer<F> enc;
  GRUCell<F> gru;
  MultiHeadAttention<F> cross;
  DotScorer<F> scorer;

  std::vector<int> ids, targets;
  std::vector<MatF> cands;
  MatF h0, x0;
  Mask instr_mask;

  Embedding<F>::Cache emb_cache;
  TransformerEncoderLayer<F>::Cache enc_cache;
  MultiHeadAttention<F>::Memory memory;
  GRUCell<F>::Cache gru_cache[kSteps];
  MultiHeadAttention<F>::AttendCache attend[kSteps];
  DotScorer<F>::Cache scorer_cache[kSteps];
  SoftmaxCache<F> softmax[kSteps];
  MatF x[kSteps], s[kSteps];

  MultiHeadAttention<F>::MemoryGrad dmemory;
  VecF dlogits, dent;
  MatF ds, dctx, dq, dh, dx, dh_next, dctx_next, dinstr, demb;
};

// One recurrent step (GRU + cross-attention + scorer + softmax/losses), memory already encoded.
void BM_PolicyStepForward(benchmark::State& state) {
  Policy p(512);
  p.Forward();
  for (auto _ : state) benchmark::DoNotOptimize(p.ForwardStep(kSteps - 1));
}
BENCHMARK(BM_PolicyStepForward)->Unit(benchmark::kMicrosecond);

// Whole episode: encoder + 7 steps forward.
void BM_PolicyEpisodeForward(benchmark::State& state) {
  Policy p(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(p.Forward());
}
BENCHMARK(BM_PolicyEpisodeForward)->Arg(256)->Arg(512)->Unit(benchmark::kMicrosecond);

// Whole episode forward + BPTT backward (the per-update cost of test-time adaptation).
void BM_PolicyEpisodeForwardBackward(benchmark::State& state) {
  Policy p(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.Forward());
    p.Backward();
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PolicyEpisodeForwardBackward)->Arg(256)->Arg(512)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace atena::model

BENCHMARK_MAIN();
