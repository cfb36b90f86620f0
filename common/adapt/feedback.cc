#include "common/adapt/feedback.h"

#include <algorithm>
#include <cmath>

#include "common/core/hash.h"

namespace atena::adapt {

Result<Sampling> ParseSampling(const std::string& name) {
  if (name == "uncertainty") return Sampling::kUncertainty;
  if (name == "random") return Sampling::kRandom;
  if (name == "consecutive") return Sampling::kConsecutive;
  if (name == "all") return Sampling::kAll;
  if (name == "none") return Sampling::kNone;
  if (name == "budget") return Sampling::kBudget;
  return Status::InvalidArgument("unknown sampling strategy '" + name +
                                 "' (expected uncertainty, random, consecutive, all, none or budget)");
}

const char* SamplingName(Sampling s) {
  switch (s) {
    case Sampling::kUncertainty:
      return "uncertainty";
    case Sampling::kRandom:
      return "random";
    case Sampling::kConsecutive:
      return "consecutive";
    case Sampling::kAll:
      return "all";
    case Sampling::kNone:
      return "none";
    case Sampling::kBudget:
      return "budget";
  }
  return "?";
}

Status ValidateSamplingConfig(const SamplingConfig& c) {
  if (!(c.fraction >= 0 && c.fraction <= 1))
    return Status::InvalidArgument("sampling fraction must be in [0, 1]");
  if (!std::isfinite(c.delta) || c.delta < 0)
    return Status::InvalidArgument("delta must be a finite number >= 0");
  if (c.kind == Sampling::kConsecutive && c.total_episodes <= 0)
    return Status::InvalidArgument("consecutive sampling needs the stream length");
  if (!(c.human_budget >= 0 && c.human_budget <= 1))
    return Status::InvalidArgument("human_budget must be in [0, 1]");
  if (c.budget_window < 1) return Status::InvalidArgument("budget_window must be >= 1");
  return Status::Ok();
}

namespace {
// Fewer previous episodes than this and the budget's quantile is noise: δ decides instead.
constexpr size_t kBudgetMinHistory = 10;
}  // namespace

double FeedbackSampler::threshold() const {
  if (cfg_.kind != Sampling::kBudget || history_.size() < kBudgetMinHistory) return cfg_.delta;
  // The (1 − budget) quantile, linearly interpolated between order statistics.
  std::vector<double> v = history_;
  std::sort(v.begin(), v.end());
  const double pos = (1.0 - cfg_.human_budget) * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

Status FeedbackSampler::RestoreHistory(std::vector<double> history) {
  if (history.size() > static_cast<size_t>(cfg_.budget_window))
    return Status::InvalidArgument("sampler history has " + std::to_string(history.size()) +
                                   " entries, more than budget_window " + std::to_string(cfg_.budget_window));
  for (double h : history)
    if (!std::isfinite(h) || h < 0) return Status::InvalidArgument("sampler history holds a bad entropy");
  history_ = std::move(history);
  return Status::Ok();
}

bool FeedbackSampler::AskHuman(int index, double mean_entropy) {
  switch (cfg_.kind) {
    case Sampling::kBudget: {
      // At budget 1 every episode goes (the quantile is the window's maximum, and ties count).
      const bool ask = cfg_.human_budget >= 1.0 || (cfg_.human_budget > 0.0 && mean_entropy > threshold());
      history_.push_back(mean_entropy);
      if (history_.size() > static_cast<size_t>(cfg_.budget_window)) history_.erase(history_.begin());
      return ask;
    }
    case Sampling::kUncertainty:
      return mean_entropy > cfg_.delta;
    case Sampling::kRandom: {
      const double u = UnitFromBits(SplitMix64(cfg_.seed * 0x100000001b3ULL + static_cast<uint64_t>(index)));
      return u < cfg_.fraction;
    }
    case Sampling::kConsecutive:
      return index < std::lround(cfg_.fraction * cfg_.total_episodes);
    case Sampling::kAll:
      return true;
    case Sampling::kNone:
      return false;
  }
  return false;
}

}  // namespace atena::adapt
