// Greedy evaluation of a policy on an episode set: rollouts → submission-format predictions →
// the DUET evaluator. Shared by pre-training (validation), atena-pretrain and the benchmarks.
#pragma once

#include <vector>

#include "common/core/status.h"
#include "common/data/objects.h"
#include "common/graph/graph_set.h"
#include "common/metrics/evaluator.h"
#include "common/nav/rollout.h"

namespace atena {

struct PolicyEvalOptions {
  int max_steps = kMaxEpisodeSteps;
  int threads = 1;       // rollouts in parallel (each thread its own episode cache)
  int max_episodes = 0;  // 0 = all; otherwise the first N (a fixed subset for quick validation)
  // For a policy with a memory block: each building's episodes run in file order with the
  // building's memory carried from one to the next (the persistent-environment protocol; threads
  // take whole buildings). false: every episode starts with an empty memory.
  bool persistent_memory = false;
};

// The graph of each of the first `n` episodes, checked before any rollout: an unknown scan or a
// path viewpoint outside it is an error naming the episode.
Result<std::vector<const NavGraph*>> EpisodeGraphs(const GraphSet& graphs, const EpisodeSet& episodes, int n);

// Also returns the predictions through `preds` when non-null.
Result<EvalResult> EvaluatePolicy(const model::Policy<float>& policy, const NavContext& ctx,
                                  const GraphSet& graphs, const EpisodeSet& episodes,
                                  const ObjectIndex* objects, const PolicyEvalOptions& opt,
                                  std::vector<Prediction>* preds = nullptr);

}  // namespace atena
