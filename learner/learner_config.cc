#include "learner/learner_config.h"

namespace atena {

LearnerOptions ToLearnerOptions(const proto::Learner& l) {
  LearnerOptions o;
  o.learner_id = l.id();
  o.model_per_agent = l.model_per_agent();
  o.label_timeout_s = l.label_timeout_s();
  o.timeout_to_self = l.on_timeout() == proto::Learner::SELF;
  o.status_period_s = l.status_period_s();
  o.republish_after_s = l.republish_after_s();
  o.exit_after = l.exit_after();
  o.gold_rate = l.gold_rate();  // gold_truth and gold_seed: the main, from the data and the seed
  o.labeler_filter = l.labeler_filter() == proto::Learner::WEIGHT ? LabelerFilter::kWeight
                     : l.labeler_filter() == proto::Learner::DROP ? LabelerFilter::kDrop
                                                                  : LabelerFilter::kOff;
  o.labeler_min_gold_accuracy = l.labeler_min_gold_accuracy();
  o.labeler_min_gold_checks = l.labeler_min_gold_checks();
  o.labeler_gold_hysteresis = l.labeler_gold_hysteresis();
  o.snapshot_every = l.snapshot_every();  // journal_dir: the main resolves it against the state dir
  return o;
}

}  // namespace atena
