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
  o.snapshot_every = l.snapshot_every();  // journal_dir: the main resolves it against the state dir
  return o;
}

}  // namespace atena
