// The in-process experiment (atena-bench's engine), in sync mode: the paper's protocol. One
// seeded shuffle of a split's episodes is streamed once; for each episode the agent navigates
// with the newest weights, the learner routes and updates, and the agent applies the new weights
// before the next episode. The model is never reset within a run. Deterministic for a seed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "common/metrics/evaluator.h"
#include "common/nav/dataset.h"
#include "common/nav/oracle.h"
#include "common/nav/roles.h"

namespace atena {

struct ExperimentConfig {
  adapt::AdaptConfig adapt;
  adapt::SamplingConfig sampling;
  OracleConfig oracle;
  uint64_t order_seed = 1;  // episode order
  int max_episodes = 0;     // 0 = the whole split
  int max_steps = kMaxEpisodeSteps;
};

struct Confusion {
  int tp = 0, fp = 0, tn = 0, fn = 0;  // self-head prediction (positive = success) vs ground truth
  int total() const { return tp + fp + tn + fn; }
  double accuracy() const { return total() ? 100.0 * (tp + tn) / total() : 0.0; }
};

struct ExperimentResult {
  EvalResult eval;
  int episodes = 0;
  int human_episodes = 0, self_episodes = 0, updated_episodes = 0;
  long total_steps = 0, human_steps = 0;
  int human_label_errors = 0;       // flipped answers received
  Confusion self_all;               // head prediction on every episode
  Confusion self_routed;            // on the episodes it actually labeled
  double nav_ms = 0, adapt_ms = 0;  // means per episode
  double active_episodes_pct() const { return episodes ? 100.0 * human_episodes / episodes : 0.0; }
  double active_steps_pct() const { return total_steps ? 100.0 * human_steps / total_steps : 0.0; }
};

// The seeds one experiment seed S fixes, shared by atena-bench and the distributed processes so
// that both replay the same run: episode order S, oracle 7S+1, feedback sampling 13S+5.
struct ExperimentSeeds {
  uint64_t order, oracle, sampling;
};
inline ExperimentSeeds SeedsFor(uint64_t s) { return {s, s * 7 + 1, s * 13 + 5}; }

// The streamed episodes: a seeded Fisher–Yates shuffle of the split's indices, cut to
// `max_episodes` when > 0.
std::vector<int> EpisodeOrder(size_t num_episodes, uint64_t order_seed, int max_episodes);

// `progress(done, total)` after each episode.
Result<ExperimentResult> RunExperiment(const model::Policy<float>& base, const NavContext& ctx,
                                       const Dataset& ds, const EpisodeSet& split,
                                       const ExperimentConfig& cfg,
                                       const std::function<void(int, int)>& progress = {});

}  // namespace atena
