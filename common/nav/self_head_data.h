// Outcome-labelled episodes for training the self-prediction head before deployment: greedy
// rollouts of a trained policy, run as a deployed agent runs them, each reduced to the s_avg the
// adapter will feed the head (adapt::MeanState of the episode's forward pass) and labelled with
// the scripted oracle's ground truth, i.e. exactly what a person asked about it would answer
// (R2R: the final viewpoint within 3 m of the goal; REVERIE: the target object visible from it).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "common/adapt/self_head_train.h"
#include "common/core/status.h"
#include "common/data/objects.h"
#include "common/graph/graph_set.h"
#include "common/metrics/evaluator.h"
#include "common/nav/rollout.h"

namespace atena {

struct HeadRolloutOptions {
  int max_steps = kMaxEpisodeSteps;
  int threads = 1;       // rollouts in parallel (each thread its own episode cache)
  int max_episodes = 0;  // 0 = all; otherwise the first N
  // kGreedy: as a deployed agent navigates. kSample draws each action from π (seeded per
  // episode by (seed, index)): more varied, more often failed episodes of the same policy.
  ActionMode mode = ActionMode::kGreedy;
  uint64_t seed = 1;
};

struct HeadRollouts {
  adapt::HeadData data;  // one row per episode, in the episode set's order
  std::vector<std::string> instr_ids;
  std::vector<int> path_index;  // Episode::path_index: the instructions of one path share it
  // The benchmarks' evaluator over the same rollouts; its per-episode SR equals `data.success`
  // (checked), so 100 × the base rate is the policy's SR on the set.
  EvalResult eval;
};

// Errors: no episodes, an episode whose scan or path is not in `graphs`, REVERIE without
// `objects`, and Internal if the oracle and the evaluator ever disagree about an outcome.
// `progress(done, total)` is called from the calling thread.
Result<HeadRollouts> CollectHeadRollouts(const model::Policy<float>& policy, const NavContext& ctx,
                                         const GraphSet& graphs, const EpisodeSet& episodes,
                                         const ObjectIndex* objects, const HeadRolloutOptions& opt,
                                         const std::function<void(int, int)>& progress = {});

}  // namespace atena
