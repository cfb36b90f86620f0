#include "learner/learner_options.h"

namespace atena {

Status ValidateLearnerOptions(const LearnerOptions& o) {
  if (o.learner_id.empty()) return Status::InvalidArgument("learner id must not be empty");
  if (!(o.label_timeout_s > 0)) return Status::InvalidArgument("label timeout must be > 0 seconds");
  if (!(o.status_period_s > 0)) return Status::InvalidArgument("status period must be > 0 seconds");
  if (!(o.republish_after_s > 0)) return Status::InvalidArgument("republish delay must be > 0 seconds");
  if (o.exit_after < 0) return Status::InvalidArgument("exit-after must be >= 0");
  if (o.snapshot_every < 1) return Status::InvalidArgument("snapshot interval must be >= 1 record");
  if (o.remember_episodes < 1) return Status::InvalidArgument("remembered episodes must be >= 1");
  if (!(o.gold_rate >= 0 && o.gold_rate <= 1)) return Status::InvalidArgument("gold rate must be in [0, 1]");
  if (o.gold_rate > 0 && !o.gold_truth)
    return Status::InvalidArgument("gold rate > 0 needs the dataset's ground truth (--world or real data)");
  if (!(o.labeler_min_gold_accuracy >= 0 && o.labeler_min_gold_accuracy <= 1))
    return Status::InvalidArgument("labeler minimum gold accuracy must be in [0, 1]");
  if (!(o.labeler_gold_hysteresis >= 0 && o.labeler_gold_hysteresis <= 1))
    return Status::InvalidArgument("labeler gold hysteresis must be in [0, 1]");
  if (o.labeler_min_gold_checks < 1)
    return Status::InvalidArgument("labeler minimum gold checks must be >= 1");
  if (o.labelers_listed < 0) return Status::InvalidArgument("labelers listed must be >= 0");
  return Status::Ok();
}

}  // namespace atena
