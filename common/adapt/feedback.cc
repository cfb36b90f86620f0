#include "common/adapt/feedback.h"

#include <cmath>

#include "common/core/hash.h"

namespace atena::adapt {

Result<Sampling> ParseSampling(const std::string& name) {
  if (name == "uncertainty") return Sampling::kUncertainty;
  if (name == "random") return Sampling::kRandom;
  if (name == "consecutive") return Sampling::kConsecutive;
  if (name == "all") return Sampling::kAll;
  if (name == "none") return Sampling::kNone;
  return Status::Error("unknown sampling strategy '" + name +
                       "' (expected uncertainty, random, consecutive, all or none)");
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
  return Status::Ok();
}

bool FeedbackSampler::AskHuman(int index, double mean_entropy) const {
  switch (cfg_.kind) {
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
