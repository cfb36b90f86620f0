// The agent's side of the shared house memory: its own state going out once its episode is
// durable, and the peers' states coming in, checked against this agent's graphs before they are
// merged (AgentService's memory members; the navigation loop calls DrainMemory between episodes).
#include <spdlog/spdlog.h>

#include "agent/agent_service.h"
#include "common/memory/memory_codec.h"

namespace atena {

void AgentService::PublishMemoryFor(uint64_t uid) {
  HouseMemoryMsg m;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = memory_pending_.find(uid);
    if (it == memory_pending_.end()) return;
    m = std::move(it->second);
    memory_pending_.erase(it);
  }
  if (ports_.memory_out == nullptr) return;
  // KEEP_LAST 1 per (building, writer): a write replaces the instance's previous state and never
  // waits for a slow reader.
  if (Status st = ports_.memory_out->Write(m); st.ok()) {
    stats_published_memory_.fetch_add(1, std::memory_order_relaxed);
    published_memory_bytes_.fetch_add(static_cast<long>(m.state.size()), std::memory_order_relaxed);
  } else
    spdlog::warn("{}: house memory of {} v{} not published: {}", options_.agent_id, m.scan, m.version,
                 st.message());
}

void AgentService::DrainMemory() {
  if (memory_ == nullptr || ports_.memory_in == nullptr) return;
  auto refuse = [&](Reject why, const HouseMemoryMsg& m, const std::string& what) {
    memory_rejects_.Add(why);
    ++stats_.memory_refused;
    if (RejectLogDue(memory_rejects_.Get(why)))
      spdlog::warn("{}: refused the house memory of {} from {}: {}", options_.agent_id, m.scan, m.writer_id,
                   what);
  };
  while (auto r = ports_.memory_in->TryTake()) {
    if (!r->ok()) {  // the reader counted its reason
      ++stats_.memory_refused;
      continue;
    }
    if (r->value().disposed) continue;
    const HouseMemoryMsg& m = r->value().value;
    if (m.writer_id == options_.agent_id) continue;  // this agent's own samples come back to it
    if (memory_ignored_.count(m.writer_id) > 0) {
      ++stats_.memory_ignored;
      continue;
    }
    const NavGraph* g = graphs_->find(m.scan);
    if (g == nullptr) {
      refuse(Reject::kUnknownId, m, "a building this agent's data does not have");
      continue;
    }
    auto state = memory::DecodeBuildingMemory(m.state, options_.memory_bounds);
    if (!state.ok()) {
      refuse(Reject::kUndecodable, m, state.message());
      continue;
    }
    if (state->scan() != m.scan || state->version() != m.version) {
      refuse(Reject::kBadValue, m, "its state is of another building or version than its key");
      continue;
    }
    if (Status st = state->Validate(options_.memory_bounds,
                                    [g](const std::string& vp) { return g->index_of(vp) >= 0; });
        !st.ok()) {
      refuse(Reject::kUnknownId, m, st.message());
      continue;
    }
    if (memory_->PutPeer(m.writer_id, std::move(state).value())) ++stats_.memory_peer_states;
  }
}

}  // namespace atena
