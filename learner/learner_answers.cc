// LearnerService's answers to agents and labelers: every trajectory is acknowledged (applied,
// pending, skipped, refused or a duplicate, from the episode ledger), every label confirmed or
// refused, label requests opened and closed; each retried while its KEEP_ALL writer is full, and
// answers go only to ids the ack writers may hold.
#include <spdlog/spdlog.h>

#include "common/service/retry.h"
#include "learner/learner_service.h"

namespace atena {

namespace {
// How long an ack or label request is retried while its KEEP_ALL writer is full (readers behind).
constexpr double kReliableWriteTimeoutS = 10;
}  // namespace

template <typename T>
Status LearnerService::WriteReliably(Writer<T>* w, const T& m, const std::string& what) {
  RetryOptions ro;
  ro.timeout_s = kReliableWriteTimeoutS;
  ro.stop = stop_;
  ro.what = options_.learner_id + ": " + what;
  return WriteWithRetry(w, m, ro);
}

void LearnerService::Acknowledge(const TrajectoryMsg& t, const std::string& model_id,
                                 uint64_t weights_version, bool updated, AckRoute route, bool pending,
                                 bool duplicate) {
  if (replaying_) return;
  (void)MayAnswer(&answered_agents_, t.agent_id, true);  // verified: always true (the id is recorded)
  AckMsg ack;
  ack.agent_id = t.agent_id;
  ack.episode_uid = t.episode_uid;
  ack.model_id = model_id;
  ack.weights_version = weights_version;
  ack.updated = updated;
  ack.route = route;
  ack.pending = pending;
  ack.duplicate = duplicate;
  ack.learner_id = options_.learner_id;
  ack.learner_epoch = stats_.epoch;
  Status st = WriteReliably(ports_.acks, ack, "ack of " + t.traj.instr_id + " for " + t.agent_id);
  if (st.ok()) return;
  spdlog::error("learner: ack for {} episode {} failed: {}", t.agent_id, t.traj.instr_id, st.message());
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.publish_errors;
}

bool LearnerService::AckIfKnown(const TrajectoryMsg& t) {
  const Key key{t.agent_id, t.episode_uid};
  bool known = false;
  // A self-routed gold episode is done (adapted on); its open request is not the agent's business.
  if (const Pending* p = requests_.Find(key); p != nullptr && !p->score_only) {
    Acknowledge(t, p->model_id, VersionOf(p->model_id), false, AckRoute::kHuman, true, true);
    known = true;
  } else if (const Done* d = ledger_.Find(key); d != nullptr) {
    Acknowledge(t, d->model_id, d->weights_version, d->updated, d->route, false, true);
    known = true;
  } else if (ledger_.Forgotten(key)) {
    const std::string model_id = ModelIdFor(t.agent_id);
    Acknowledge(t, model_id, VersionOf(model_id), false, AckRoute::kNone, false, true);
    known = true;
  }
  if (known) CountDuplicate('t');
  return known;
}

void LearnerService::AnswerRejected(const TrajectoryMsg& t) {
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.decode_rejected;
  }
  // An episode the learner already has keeps its answer: a garbled resend must not override it.
  if (AckIfKnown(t)) return;
  if (!MayAnswer(&answered_agents_, t.agent_id, false)) return;
  const std::string model_id = ModelIdFor(t.agent_id);
  // Not journaled, not remembered: a refused sample changes nothing, and the same bytes sent
  // again get the same answer.
  Acknowledge(t, model_id, VersionOf(model_id), false, AckRoute::kNone);
}

void LearnerService::RefuseTrajectory(const TrajectoryMsg& t, Reject why, const std::string& message) {
  trajectory_rejects_.Add(why);
  const long n = trajectory_rejects_.Get(why);
  if (RejectLogDue(n))
    spdlog::warn("learner: rejected trajectory from {} ({}, {} so far): {}", t.agent_id, RejectName(why), n,
                 message);
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.received;  // decoded, then refused
    ++stats_.rejected;
  }
  if (!MayAnswer(&answered_agents_, t.agent_id, false)) return;
  const std::string model_id = ModelIdFor(t.agent_id);
  Acknowledge(t, model_id, VersionOf(model_id), false, AckRoute::kNone);
}

bool LearnerService::MayAnswer(AnsweredIds* answered, const std::string& id, bool verified) {
  if (replaying_ || answered->MayAnswer(id, verified)) return true;
  if (!unanswered_logged_) {
    unanswered_logged_ = true;
    spdlog::warn("learner: {} ids answered already; refusals from new ids (now '{}') go unanswered",
                 answered->size(), id);
  }
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.unanswered;
  return false;
}

void LearnerService::SendLabelAck(const LabelMsg& l, LabelOutcome outcome, bool verified) {
  if (replaying_ || ports_.label_acks == nullptr) return;
  if (!MayAnswer(&answered_labelers_, l.labeler_id, verified)) return;
  LabelAckMsg a;
  a.labeler_id = l.labeler_id;
  a.agent_id = l.agent_id;
  a.episode_uid = l.episode_uid;
  a.outcome = outcome;
  a.learner_id = options_.learner_id;
  a.learner_epoch = stats_.epoch;
  Status st = WriteReliably(ports_.label_acks, a, "label ack for " + l.labeler_id);
  if (st.ok()) return;
  spdlog::warn("learner: label ack to {} failed: {} (the console resends its label)", l.labeler_id,
               st.message());
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.publish_errors;
}

void LearnerService::PublishRequest(const Pending& p) {
  LabelRequestMsg req = requests_.RequestMessage(p, stats_.epoch);
  Status st = WriteReliably(ports_.requests, req, "label request of " + req.instr_id);
  if (st.ok()) return;
  // The episode stays pending: its deadline still runs, and a restart publishes it again.
  spdlog::error("learner: label request for {} failed: {}", p.traj.traj.instr_id, st.message());
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.publish_errors;
}

void LearnerService::CloseRequest(const Pending& p, const std::string& by) {
  if (replaying_) return;
  const std::string& agent_id = p.traj.agent_id;
  const uint64_t uid = p.traj.episode_uid;
  Status st = WriteReliably(ports_.requests, requests_.CloseMessage(p.slot, agent_id, uid, by, stats_.epoch),
                            "closing the label request of " + agent_id);
  if (!st.ok()) {
    spdlog::warn("learner: closing the label request of {} episode {} failed: {}", agent_id, uid,
                 st.message());
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.publish_errors;
  }
}

}  // namespace atena
