// The configuration's learner section → LearnerOptions (defaults equal; tested).
#pragma once

#include "learner/learner_service.h"
#include "proto/config.pb.h"

namespace atena {

LearnerOptions ToLearnerOptions(const proto::Learner& l);

}  // namespace atena
