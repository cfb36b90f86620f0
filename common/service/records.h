// Trajectories and labels as bytes for what roles keep on disk (common/proto/records.proto): the
// agent's outbox and the learner's write-ahead log. Decoding checks what the bytes alone can
// prove (sizes that must agree, an action inside its candidates, finite numbers, a known
// dataset) and names the first problem; the learner still validates against its model.
#pragma once

#include <string>
#include <string_view>

#include "common/core/status.h"
#include "common/service/messages.h"

namespace atena {

std::string EncodeTrajectory(const TrajectoryMsg& m);
Result<TrajectoryMsg> DecodeTrajectory(std::string_view bytes);

std::string EncodeLabel(const LabelMsg& m);
Result<LabelMsg> DecodeLabel(std::string_view bytes);

}  // namespace atena
