// The configuration's agent section → AgentOptions (defaults equal; tested).
#pragma once

#include "agent/agent_service.h"
#include "proto/config.pb.h"

namespace atena {

// `data`: the task the trajectories are tagged with.
AgentOptions ToAgentOptions(const proto::Agent& a, const proto::Data& data);

}  // namespace atena
