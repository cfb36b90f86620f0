// Checks a received trajectory against the receiver's model: what the wire decoder cannot know.
#pragma once

#include "common/core/status.h"
#include "common/model/policy.h"
#include "common/model/trajectory.h"
#include "common/service/reject.h"

namespace atena {

// Feature and state widths, token ids within the vocabulary, instruction length, object widths
// (REVERIE) and that π is a distribution. Errors name the step and the mismatch; `why`, when
// given, says its kind (kShape for widths, kBadValue for token ids, π and actions).
Status ValidateTrajectoryFor(const Trajectory& t, const model::PolicyConfig& cfg, Reject* why = nullptr);

}  // namespace atena
