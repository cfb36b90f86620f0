// The in-process experiment (atena-bench's engine), in sync mode: the paper's protocol. One
// seeded shuffle of a split's episodes is streamed (once, or `passes` times in a row for a long
// stream); for each episode the agent navigates with the newest weights, the learner routes and
// updates, and the agent applies the new weights before the next episode. The model is never
// reset within a run, not even between passes. Deterministic for a seed.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/memory/memory_store.h"
#include "common/metrics/evaluator.h"
#include "common/nav/dataset.h"
#include "common/nav/oracle.h"
#include "common/nav/roles.h"

namespace atena {

// How the experiment gives a memory policy its house memory.
enum class ExperimentMemory {
  kOff,      // no memory (a policy without a memory block)
  kEpisode,  // the standard protocol: every episode starts from an empty memory
  kLocal,    // the persistent-environment protocol: each agent keeps its own memory per building
  kShared,   // the same, and the agents of a building share their memories
};
const char* ExperimentMemoryName(ExperimentMemory m);
std::optional<ExperimentMemory> ParseExperimentMemory(const std::string& s);

struct ExperimentConfig {
  adapt::AdaptConfig adapt;
  adapt::SamplingConfig sampling;
  OracleConfig oracle;
  uint64_t order_seed = 1;  // episode order
  int max_episodes = 0;     // 0 = the whole split
  int max_steps = kMaxEpisodeSteps;
  // The same shuffled stream this many times in a row through one learner and agent; the
  // stream index the sampler sees keeps counting across passes (>= 1).
  int passes = 1;
  // The checkpoint's trained self-prediction head for LearnerCore::Create (not owned; must
  // outlive the run), or null for the method's fresh head.
  const model::ParamSet<float>* pretrained_head = nullptr;
  ExperimentMemory memory = ExperimentMemory::kOff;
  memory::MemoryBounds memory_bounds;
  // Agents that stream disjoint parts of each building: the k-th episode of a building in the
  // stream goes to agent k mod memory_agents (one learner and one model for all, as in sync mode).
  // With kLocal each keeps its own memory; with kShared each merges every agent's. >= 1.
  int memory_agents = 1;
};

struct Confusion {
  int tp = 0, fp = 0, tn = 0, fn = 0;  // self-head prediction (positive = success) vs ground truth
  int total() const { return tp + fp + tn + fn; }
  double accuracy() const { return total() ? 100.0 * (tp + tn) / total() : 0.0; }
};

// One pass over the shuffled split.
struct PassResult {
  EvalResult eval;  // means and count only (the per-episode scores are in ExperimentResult::eval)
  int episodes = 0, human_episodes = 0, rollbacks = 0;
  long steps = 0;
  double person_seconds = 0;
  double steps_per_episode() const { return episodes ? static_cast<double>(steps) / episodes : 0.0; }
};

struct ExperimentResult {
  // Over every streamed episode. With one pass: exactly what Evaluate gives; with more, the
  // passes' per-episode scores in stream order and their mean (passes have equal length).
  EvalResult eval;
  std::vector<PassResult> passes;
  int episodes = 0;  // streamed, over all passes
  int human_episodes = 0, self_episodes = 0, updated_episodes = 0;
  int gated_episodes = 0;  // self-labeled but left without update (AdaptConfig::self_margin)
  int rollbacks = 0;       // collapse guard restorations (UpdateResult::rolled_back)
  long total_steps = 0, human_steps = 0;
  int human_label_errors = 0;  // flipped answers received
  Confusion self_all;          // head prediction on every episode
  Confusion self_routed;       // on the episodes it labeled and learned from (routed self, not gated)
  // σ(head) and the ground truth of every episode with a head prediction, in stream order: the
  // head's calibration on the stream as it adapts (adapt::EvaluateHeadPredictions reads these).
  std::vector<double> self_prob;
  std::vector<uint8_t> self_truth;
  // The oracle's answer delays (OracleConfig latency model) summed over the human-answered
  // episodes: the person time the run's labels cost. 0 when the oracle answers at once.
  double person_seconds = 0;
  std::vector<uint8_t> success;     // SR of each episode (0/1), in stream order over all passes
  // Per streamed episode: how many episodes of its building the stream had run before it (in its
  // pass: memory is reset between passes).
  std::vector<int> building_rank;
  // Memory size at the end of the last pass: viewpoint entries per building (mean, max) and the
  // encoded bytes of a building's state (mean), over the buildings streamed; 0 without memory.
  double memory_entries_mean = 0, memory_entries_max = 0, memory_bytes_mean = 0;
  double nav_ms = 0, adapt_ms = 0;  // means per episode
  double active_episodes_pct() const { return episodes ? 100.0 * human_episodes / episodes : 0.0; }
  double active_steps_pct() const { return total_steps ? 100.0 * human_steps / total_steps : 0.0; }
  double steps_per_episode() const { return episodes ? static_cast<double>(total_steps) / episodes : 0.0; }
  // Human labels per hour of a person's time; 0 when no time was spent (no latency model).
  double labels_per_person_hour() const {
    return person_seconds > 0 ? 3600.0 * human_episodes / person_seconds : 0.0;
  }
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

// The part of `order` (indices into `split`'s episodes) that agent `index` of `count` streams:
// of each building's episodes in that order, the k-th goes to agent k mod count. Agents sharing a
// house memory stream disjoint parts this way (atena-bench --memory-agents uses the same rule).
std::vector<int> BuildingPartition(const EpisodeSet& split, const std::vector<int>& order, int index,
                                   int count);

// `progress(done, total)` after each episode (total: over all passes). Errors: passes < 1, an
// empty split, bad oracle or learner options, an episode the agent cannot navigate.
Result<ExperimentResult> RunExperiment(const model::Policy<float>& base, const NavContext& ctx,
                                       const Dataset& ds, const EpisodeSet& split,
                                       const ExperimentConfig& cfg,
                                       const std::function<void(int, int)>& progress = {});

}  // namespace atena
