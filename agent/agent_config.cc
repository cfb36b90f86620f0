#include "agent/agent_config.h"

#include "common/config/convert.h"

namespace atena {

AgentOptions ToAgentOptions(const proto::Agent& a, const proto::Data& data) {
  AgentOptions o;
  o.agent_id = a.id();
  o.model_id = a.model();
  o.dataset = config::ToTask(data.task());
  o.sync = a.mode() == proto::Agent::SYNC;
  o.sync_timeout_s = a.sync_timeout_s();
  o.status_period_s = a.status_period_s();
  o.publish_timeout_s = a.publish_timeout_s();
  o.max_backlog = a.max_backlog();
  o.drain_timeout_s = a.drain_timeout_s();
  o.resend_s = a.resend_s();
  o.memory = config::ToMemoryMode(a.memory());
  o.memory_bounds = config::ToMemoryBounds(a.memory_bounds());
  o.max_peer_writers = a.memory_bounds().max_peer_writers();
  o.memory_ignore_writers.assign(a.memory_ignore_writers().begin(), a.memory_ignore_writers().end());
  return o;
}

}  // namespace atena
