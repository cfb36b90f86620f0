// LearnerService's heartbeat: the counters a Status carries (the learner's, its labelers' and
// the refusals by topic and reason), and what it does with the agents' heartbeats.
#include <spdlog/spdlog.h>

#include "learner/learner_service.h"

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

StatusCounters LearnerService::rejected_counters() const {
  StatusCounters c;
  ports_.trajectories->AppendRejected(&c);
  ports_.labels->AppendRejected(&c);
  if (ports_.peers) ports_.peers->AppendRejected(&c);
  trajectory_rejects_.AppendTo(RejectPrefix("atena/trajectory"), &c);
  label_rejects_.AppendTo(RejectPrefix("atena/label"), &c);
  return c;
}

namespace {
StatusCounters Concat(StatusCounters a, const StatusCounters& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

StatusCounters LearnerService::StatusCountersNow(const LearnerStats& st, const ModelRef& model) const {
  StatusCounters c{
      {"received", static_cast<double>(st.received)},
      {"rejected", static_cast<double>(st.rejected + st.decode_rejected)},
      {"self_labeled", static_cast<double>(st.self_labeled)},
      {"human_requested", static_cast<double>(st.human_requested)},
      {"human_answered", static_cast<double>(st.human_answered)},
      {"pending_human", static_cast<double>(requests_.size())},
      {"timeouts", static_cast<double>(st.timeouts_self + st.timeouts_skipped)},
      {"updates", static_cast<double>(st.updates)},
      {"duplicate_trajectories", static_cast<double>(st.duplicate_trajectories)},
      {"duplicate_labels", static_cast<double>(st.duplicate_labels)},
      {"epoch", static_cast<double>(st.epoch)},
      {"human_share", st.human_share()},
      {"human_budget", sampling_.kind == adapt::Sampling::kBudget ? sampling_.human_budget : -1.0},
      {"route_threshold",
       model.id.empty() || models_.empty() ? -1.0 : models_.begin()->second.core->sampler().threshold()},
      {"rollbacks", static_cast<double>(st.rollbacks)},
      {"self_gated", static_cast<double>(st.self_gated)},
      {"models", static_cast<double>(models_.size())},
      {"gold_episodes", static_cast<double>(st.gold_episodes)},
      {"gold_requested", static_cast<double>(st.gold_requested)},
      {"labels_dropped", static_cast<double>(st.labels_dropped)},
      {"unanswered", static_cast<double>(st.unanswered)}};
  requests_.AppendLabelerCounters(&c);
  return Concat(std::move(c), rejected_counters());
}

void LearnerService::PublishStatus(bool force) {
  const auto now = Clock::now();
  if (!force && !heartbeat_.Due(now)) return;  // the counters below take the stats lock
  const LearnerStats st = stats();
  ModelRef model;  // none with a model per agent: each agent's heartbeat says which version it runs
  if (!options_.model_per_agent)
    model = {kSharedModelId, models_.empty() ? 0 : models_.begin()->second.core->version()};
  heartbeat_.Beat(now, journal_failed_ ? "degraded" : "ok",
                  std::string(adapt::MethodName(adapt_.method)) +
                      (options_.model_per_agent ? ", model per agent" : "") +
                      (journal_failed_ ? ", journal failed" : ""),
                  model, StatusCountersNow(st, model), true);
}

void LearnerService::HandlePeer(const StatusMsg& s) {
  if (s.role != kRoleAgent) return;
  auto it = models_.find(s.model_id);
  if (it == models_.end()) return;
  Model& m = it->second;
  if (s.model_version >= m.core->version()) return;
  if (Clock::now() - m.published < Seconds(options_.republish_after_s)) return;
  spdlog::info("learner: agent {} runs v{} of {}, current is v{}; publishing again", s.id, s.model_version,
               s.model_id, m.core->version());
  PublishWeights(&m, s.model_id);
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.weights_republished;
}

}  // namespace atena
