// Which episodes are shown to a human (the feedback sampling strategies of the paper's study):
//   uncertainty  mean action entropy > δ (ATENA's rule)
//   random       each episode with probability `fraction`, seeded per episode index
//   consecutive  the first round(fraction·total) episodes of the stream, then none
//   budget       a target share of episodes (`human_budget`): the threshold is the running
//                (1 − budget) quantile of the previous `budget_window` episodes' mean entropies,
//                so the share holds whatever the policy's calibration; δ until 10 are seen
//   all / none   every episode / no episode
// random and consecutive are meant to be matched to the fraction uncertainty sampling produced.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace atena::adapt {

enum class Sampling { kUncertainty, kRandom, kConsecutive, kAll, kNone, kBudget };
Result<Sampling> ParseSampling(const std::string& name);
const char* SamplingName(Sampling s);

struct SamplingConfig {
  Sampling kind = Sampling::kUncertainty;
  double delta = 0.1;      // uncertainty threshold on the mean entropy
  double fraction = 0.5;   // random / consecutive share of episodes
  int total_episodes = 0;  // consecutive: length of the stream
  uint64_t seed = 1;
  double human_budget = 0.3;  // budget: target share of episodes to people
  int budget_window = 200;    // budget: episodes the running quantile looks back on
};
Status ValidateSamplingConfig(const SamplingConfig& c);

class FeedbackSampler {
 public:
  explicit FeedbackSampler(const SamplingConfig& config) : cfg_(config) {}
  // `index`: position of the episode in the stream (0-based). Call once per episode, in stream
  // order: budget sampling remembers the entropies it has seen.
  bool AskHuman(int index, double mean_entropy);
  // The entropy threshold the next episode is compared with (δ for uncertainty sampling).
  double threshold() const;
  // Budget sampling's memory, oldest first (for a learner's snapshot), and its restoration.
  const std::vector<double>& history() const { return history_; }
  Status RestoreHistory(std::vector<double> history);

 private:
  SamplingConfig cfg_;
  std::vector<double> history_;  // ring of the last budget_window mean entropies, oldest first
};

}  // namespace atena::adapt
