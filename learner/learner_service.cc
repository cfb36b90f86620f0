#include "learner/learner_service.h"

#include <spdlog/spdlog.h>

#include "common/service/retry.h"
#include "learner/validate.h"

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
// How long an ack or label request is retried while its KEEP_ALL writer is full (readers behind).
constexpr double kReliableWriteTimeoutS = 10;
}  // namespace

Status ValidateLearnerOptions(const LearnerOptions& o) {
  if (o.learner_id.empty()) return Status::InvalidArgument("learner id must not be empty");
  if (!(o.label_timeout_s > 0)) return Status::InvalidArgument("label timeout must be > 0 seconds");
  if (!(o.status_period_s > 0)) return Status::InvalidArgument("status period must be > 0 seconds");
  if (!(o.republish_after_s > 0)) return Status::InvalidArgument("republish delay must be > 0 seconds");
  if (o.exit_after < 0) return Status::InvalidArgument("exit-after must be >= 0");
  return Status::Ok();
}

Result<std::unique_ptr<LearnerService>> LearnerService::Create(const model::Policy<float>& base,
                                                               const adapt::AdaptConfig& adapt,
                                                               const adapt::SamplingConfig& sampling,
                                                               const LearnerPorts& ports,
                                                               const LearnerOptions& options) {
  ATENA_RETURN_IF_ERROR(ValidateLearnerOptions(options));
  ATENA_RETURN_IF_ERROR(adapt::ValidateAdaptConfig(adapt));
  ATENA_RETURN_IF_ERROR(adapt::ValidateSamplingConfig(sampling));
  if (!ports.trajectories || !ports.labels || !ports.requests || !ports.weights || !ports.acks)
    return Status::Error("learner: a required channel endpoint is missing");
  std::unique_ptr<LearnerService> s(new LearnerService(options, ports.status));
  s->base_ = ClonePolicy(base);
  s->adapt_ = adapt;
  s->sampling_ = sampling;
  s->ports_ = ports;
  s->options_ = options;
  if (!options.model_per_agent) {
    auto m = s->ModelFor("");
    if (!m.ok()) return m.status();
    // Publish version 0 so that agents started with another base notice the difference only by
    // name/shape errors, and late agents always find a current instance.
    s->PublishWeights(*m, kSharedModelId);
  }
  auto poke = [p = s.get()] { p->wake_.Poke(); };
  s->ports_.trajectories->SetNotify(poke);
  s->ports_.labels->SetNotify(poke);
  if (s->ports_.peers) s->ports_.peers->SetNotify(poke);
  return s;
}

LearnerService::~LearnerService() {
  // The readers outlive the service: stop them from poking a destroyed Wakeup.
  if (ports_.trajectories) ports_.trajectories->SetNotify({});
  if (ports_.labels) ports_.labels->SetNotify({});
  if (ports_.peers) ports_.peers->SetNotify({});
}

LearnerService::LearnerService(const LearnerOptions& options, Writer<StatusMsg>* status)
    : heartbeat_(options.learner_id, kRoleLearner, options.status_period_s, status) {}

template <typename T>
Status LearnerService::WriteReliably(Writer<T>* w, const T& m, const std::string& what) {
  RetryOptions ro;
  ro.timeout_s = kReliableWriteTimeoutS;
  ro.stop = stop_;
  ro.what = options_.learner_id + ": " + what;
  return WriteWithRetry(w, m, ro);
}

double LearnerService::NowMs() const {
  return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
}

std::string LearnerService::ModelIdFor(const std::string& agent_id) const {
  return options_.model_per_agent ? agent_id : kSharedModelId;
}

Result<LearnerService::Model*> LearnerService::ModelFor(const std::string& agent_id) {
  const std::string id = ModelIdFor(agent_id);
  auto it = models_.find(id);
  if (it != models_.end()) return &it->second;
  auto core = LearnerCore::Create(*base_, adapt_, sampling_);
  if (!core.ok()) return core.status();
  Model& m = models_[id];
  m.core = std::move(core).value();
  m.msg.model_id = id;
  m.msg.learner_id = options_.learner_id;
  return &m;
}

Status LearnerService::ResumeShared(const LearnerState& state) {
  if (options_.model_per_agent)
    return Status::InvalidArgument("resuming is supported for the shared model only");
  Model& m = models_.at(kSharedModelId);
  ATENA_RETURN_IF_ERROR(RestoreMethodState(state, m.core->method_params()));
  m.core->ResumeAt(state.weights_version);
  m.seen = static_cast<int>(state.episodes_routed);
  PublishWeights(&m, kSharedModelId);
  return Status::Ok();
}

long LearnerService::episodes_routed(const std::string& model_id) const {
  auto it = models_.find(model_id);
  return it == models_.end() ? 0 : it->second.seen;
}

const LearnerCore* LearnerService::model(const std::string& model_id) const {
  auto it = models_.find(model_id);
  return it == models_.end() ? nullptr : it->second.core.get();
}

LearnerStats LearnerService::stats() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return stats_;
}

void LearnerService::PublishWeights(Model* m, const std::string& model_id) {
  m->core->ExportWeights(&m->msg.weights);
  m->msg.model_id = model_id;
  m->msg.checksum = WeightsChecksum(m->msg.weights);
  double bytes = 0;
  for (const auto& v : m->msg.weights.values) bytes += 4.0 * static_cast<double>(v.size());
  Status st = ports_.weights->Write(m->msg);
  m->published = Clock::now();
  std::lock_guard<std::mutex> lock(stats_mu_);
  stats_.weights_bytes = bytes;
  if (st.ok()) {
    ++stats_.weights_published;
  } else {
    ++stats_.publish_errors;
    spdlog::error("learner: publishing weights v{} of {} failed: {}", m->msg.weights.version, model_id,
                  st.message());
  }
}

void LearnerService::Finish(Model* m, const std::string& model_id, const TrajectoryMsg& t,
                            std::optional<bool> label, AckRoute route) {
  const auto t0 = Clock::now();
  const adapt::UpdateResult r = m->core->Apply(t.traj, label);
  if (r.updated) PublishWeights(m, model_id);
  Acknowledge(t, model_id, m->core->version(), r.updated, route);
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (r.updated) ++stats_.updates;
  stats_.adapt_ms_total += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  stats_.last_ms = NowMs();
}

void LearnerService::Acknowledge(const TrajectoryMsg& t, const std::string& model_id,
                                 uint64_t weights_version, bool updated, AckRoute route) {
  AckMsg ack;
  ack.agent_id = t.agent_id;
  ack.episode_uid = t.episode_uid;
  ack.model_id = model_id;
  ack.weights_version = weights_version;
  ack.updated = updated;
  ack.route = route;
  Status st = WriteReliably(ports_.acks, ack, "ack of " + t.traj.instr_id + " for " + t.agent_id);
  if (st.ok()) return;
  spdlog::error("learner: ack for {} episode {} failed: {}", t.agent_id, t.traj.instr_id, st.message());
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.publish_errors;
}

void LearnerService::HandleTrajectory(TrajectoryMsg&& t) {
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.received;
    if (stats_.first_ms < 0) stats_.first_ms = NowMs();
  }
  // Every model shares the base's configuration: validate before a model is made for a new agent.
  Status valid = ValidateTrajectoryFor(t.traj, base_->config());
  auto mr = valid.ok() ? ModelFor(t.agent_id) : Result<Model*>(valid);
  if (!mr.ok()) valid = mr.status();
  if (!valid.ok()) {
    spdlog::warn("learner: rejected trajectory from {}: {}", t.agent_id, valid.message());
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.rejected;
    }
    const std::string model_id = ModelIdFor(t.agent_id);
    auto known = models_.find(model_id);
    Acknowledge(t, model_id, known == models_.end() ? 0 : known->second.core->version(), false,
                AckRoute::kNone);
    return;
  }
  Model* m = *mr;
  const std::string model_id = ModelIdFor(t.agent_id);
  const int index = m->seen++;
  if (!m->core->WantsHuman(t.traj, index)) {
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.self_labeled;
    }
    Finish(m, model_id, t, std::nullopt, AckRoute::kSelf);
    return;
  }
  LabelRequestMsg req;
  req.slot = AcquireSlot();
  req.agent_id = t.agent_id;
  req.episode_uid = t.episode_uid;
  req.learner_id = options_.learner_id;
  req.dataset = t.dataset;
  req.instr_id = t.traj.instr_id;
  req.scan = t.traj.scan;
  req.instruction = t.instruction;
  req.path_ids = t.path_ids;
  for (const auto& s : t.traj.steps) req.step_confidence.push_back(s.probs[s.action]);
  req.mean_entropy = t.traj.mean_entropy();
  req.pred_obj_id = t.traj.pred_obj_id;
  req.policy_version = t.traj.policy_version;
  req.requested_unix_ms = UnixMs();
  Status st = WriteReliably(ports_.requests, req, "label request of " + req.instr_id);
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.human_requested;
    if (!st.ok()) ++stats_.publish_errors;
  }
  if (!st.ok()) {
    spdlog::error("learner: label request for {} failed ({}); treating it as timed out", t.traj.instr_id,
                  st.message());
  }
  Key key{t.agent_id, t.episode_uid};
  Pending& p = pending_[key];
  p.slot = req.slot;
  p.model_id = model_id;
  p.deadline = st.ok() ? Clock::now() + Seconds(options_.label_timeout_s) : Clock::now();
  p.traj = std::move(t);
}

void LearnerService::HandleLabel(const LabelMsg& l) {
  auto it = pending_.find(Key{l.agent_id, l.episode_uid});
  if (it == pending_.end()) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.labels_unmatched;  // answered already (another console), timed out, or unknown
    spdlog::info("learner: label from {} for {} episode {} matches no pending request", l.labeler_id,
                 l.agent_id, l.episode_uid);
    return;
  }
  Pending p = std::move(it->second);
  pending_.erase(it);
  CloseRequest(p.slot, l.agent_id, l.episode_uid, l.labeler_id);  // consoles drop it from their queues
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.human_answered;
  }
  spdlog::info("learner: label {} for {} ({} episode {}) from {}", l.success ? "success" : "failure",
               p.traj.traj.instr_id, l.agent_id, l.episode_uid, l.labeler_id);
  auto mr = ModelFor(p.traj.agent_id);
  if (mr.ok()) Finish(*mr, p.model_id, p.traj, l.success, AckRoute::kHuman);
}

uint32_t LearnerService::AcquireSlot() {
  for (uint32_t i = 0; i < slots_.size(); ++i)
    if (!slots_[i]) {
      slots_[i] = true;
      return i;
    }
  slots_.push_back(true);
  return static_cast<uint32_t>(slots_.size() - 1);
}

void LearnerService::CloseRequest(uint32_t slot, const std::string& agent_id, uint64_t uid,
                                  const std::string& by) {
  if (slot < slots_.size()) slots_[slot] = false;
  LabelRequestMsg closed;
  closed.slot = slot;
  closed.agent_id = agent_id;
  closed.episode_uid = uid;
  closed.open = false;
  closed.closed_by = by;
  closed.learner_id = options_.learner_id;
  Status st = WriteReliably(ports_.requests, closed, "closing the label request of " + agent_id);
  if (!st.ok()) {
    spdlog::warn("learner: closing the label request of {} episode {} failed: {}", agent_id, uid,
                 st.message());
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.publish_errors;
  }
}

void LearnerService::ExpireHuman(Clock::time_point now) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->second.deadline > now) {
      ++it;
      continue;
    }
    Pending p = std::move(it->second);
    it = pending_.erase(it);
    CloseRequest(p.slot, p.traj.agent_id, p.traj.episode_uid, "timeout");
    auto mr = ModelFor(p.traj.agent_id);
    if (!mr.ok()) continue;
    spdlog::warn("learner: no label for {} (agent {}) within {} s; {}", p.traj.traj.instr_id, p.traj.agent_id,
                 options_.label_timeout_s, options_.timeout_to_self ? "using the self label" : "skipping it");
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++(options_.timeout_to_self ? stats_.timeouts_self : stats_.timeouts_skipped);
    }
    if (options_.timeout_to_self) {
      Finish(*mr, p.model_id, p.traj, std::nullopt, AckRoute::kSelf);
    } else {
      Acknowledge(p.traj, p.model_id, (*mr)->core->version(), false, AckRoute::kNone);
      std::lock_guard<std::mutex> lock(stats_mu_);
      stats_.last_ms = NowMs();
    }
  }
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

void LearnerService::PublishStatus(bool force) {
  const auto now = Clock::now();
  if (!force && !heartbeat_.Due(now)) return;  // the counters below take the stats lock
  const LearnerStats st = stats();
  ModelRef model;  // none with a model per agent: each agent's heartbeat says which version it runs
  if (!options_.model_per_agent)
    model = {kSharedModelId, models_.empty() ? 0 : models_.begin()->second.core->version()};
  heartbeat_.Beat(
      now, "ok",
      std::string(adapt::MethodName(adapt_.method)) + (options_.model_per_agent ? ", model per agent" : ""),
      model,
      {{"received", static_cast<double>(st.received)},
       {"rejected", static_cast<double>(st.rejected + st.decode_rejected)},
       {"self_labeled", static_cast<double>(st.self_labeled)},
       {"human_requested", static_cast<double>(st.human_requested)},
       {"human_answered", static_cast<double>(st.human_answered)},
       {"pending_human", static_cast<double>(pending_.size())},
       {"timeouts", static_cast<double>(st.timeouts_self + st.timeouts_skipped)},
       {"updates", static_cast<double>(st.updates)},
       {"human_share", st.human_share()},
       {"models", static_cast<double>(models_.size())}},
      true);
}

void LearnerService::Poll() {
  // Labels first: an answer already here should not wait behind newer trajectories.
  while (auto r = ports_.labels->TryTake()) {
    if (!r->ok()) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.labels_rejected;
      continue;
    }
    if (!r->value().disposed) HandleLabel(r->value().value);
  }
  while (auto r = ports_.trajectories->TryTake()) {
    if (!r->ok()) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.decode_rejected;
      continue;
    }
    if (!r->value().disposed) HandleTrajectory(std::move(r->value().value));
  }
  if (ports_.peers) {
    while (auto r = ports_.peers->TryTake())
      if (r->ok() && !r->value().disposed) HandlePeer(r->value().value);
  }
  ExpireHuman(Clock::now());
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    stats_.pending_human = static_cast<long>(pending_.size());
  }
  PublishStatus(false);
}

void LearnerService::Run(const std::atomic<bool>& stop) {
  stop_ = &stop;
  PublishStatus(true);
  while (!stop.load()) {
    Poll();
    if (options_.exit_after > 0 && pending_.empty() && stats().finished() >= options_.exit_after) break;
    auto deadline = Clock::now() + std::chrono::milliseconds(200);
    for (const auto& [k, p] : pending_) deadline = std::min(deadline, p.deadline);
    wake_.WaitUntil(deadline);
  }
  if (!pending_.empty())
    spdlog::warn("learner: stopping with {} episode(s) still waiting for a label", pending_.size());
  PublishStatus(true);
  stop_ = nullptr;
}

}  // namespace atena
