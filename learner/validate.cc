#include "learner/validate.h"

#include <cmath>
#include <string>

namespace atena {

Status ValidateTrajectoryFor(const Trajectory& t, const model::PolicyConfig& cfg, Reject* why) {
  const std::string who = "episode " + t.instr_id + ": ";
  auto fail = [&](Reject r, const std::string& what) {
    if (why != nullptr) *why = r;
    return Status::InvalidArgument(who + what);
  };
  if (t.tokens.empty() || static_cast<int>(t.tokens.size()) > cfg.max_tokens)
    return fail(Reject::kShape, std::to_string(t.tokens.size()) + " tokens (model allows 1.." +
                                    std::to_string(cfg.max_tokens) + ")");
  for (int tok : t.tokens)
    if (tok < 0 || tok >= cfg.vocab_size)
      return fail(Reject::kBadValue, "token id " + std::to_string(tok) + " outside the vocabulary (" +
                                         std::to_string(cfg.vocab_size) + ")");
  if (t.steps.empty()) return fail(Reject::kMissingField, "no steps");
  for (size_t i = 0; i < t.steps.size(); ++i) {
    const StepRecord& s = t.steps[i];
    const std::string step = "step " + std::to_string(i) + ": ";
    if (s.features.cols() != cfg.candidate_dim)
      return fail(Reject::kShape, step + "feature width " + std::to_string(s.features.cols()) +
                                      ", model expects " + std::to_string(cfg.candidate_dim));
    if (s.state.size() != cfg.dim)
      return fail(Reject::kShape, step + "state width " + std::to_string(s.state.size()) +
                                      ", model expects " + std::to_string(cfg.dim));
    if (s.probs.size() != s.features.rows())
      return fail(Reject::kSizeMismatch, step + "π is not over the candidates");
    if (s.action < 0 || s.action >= s.features.rows())
      return fail(Reject::kBadValue, step + "action out of range");
    if ((s.probs.array() < 0).any() || std::abs(s.probs.sum() - 1.0f) > 1e-3f)
      return fail(Reject::kBadValue, step + "π is not a probability distribution");
  }
  if (t.objects.rows() > 0 && t.objects.cols() != cfg.object_dim)
    return fail(Reject::kShape, "object width " + std::to_string(t.objects.cols()) + ", model expects " +
                                    std::to_string(cfg.object_dim));
  return Status::Ok();
}

}  // namespace atena
