#include "learner/learner_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <set>

#include "common/service/records.h"
#include "learner/learner_snapshot.h"
#include "learner/validate.h"

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

Result<std::unique_ptr<LearnerService>> LearnerService::Create(const model::Policy<float>& base,
                                                               const adapt::AdaptConfig& adapt,
                                                               const adapt::SamplingConfig& sampling,
                                                               const LearnerPorts& ports,
                                                               const LearnerOptions& options) {
  ATENA_RETURN_IF_ERROR(ValidateLearnerOptions(options));
  ATENA_RETURN_IF_ERROR(adapt::ValidateAdaptConfig(adapt));
  ATENA_RETURN_IF_ERROR(adapt::ValidateSamplingConfig(sampling));
  if (!ports.trajectories || !ports.labels || !ports.requests || !ports.weights || !ports.acks)
    return Status::InvalidArgument("learner: a required channel endpoint is missing");
  std::unique_ptr<LearnerService> s(new LearnerService(options, ports.status));
  s->base_ = ClonePolicy(base);
  s->adapt_ = adapt;
  s->sampling_ = sampling;
  s->ports_ = ports;
  s->snapshots_exact_ = SnapshotsExact(adapt);
  if (!options.model_per_agent) ATENA_RETURN_IF_ERROR(s->ModelFor("").status());
  uint64_t last_epoch = 0;
  if (!options.journal_dir.empty()) {
    s->fingerprint_ = LearnerFingerprint(base, adapt, sampling, options);
    JournalRecovery rec;
    ATENA_ASSIGN_OR_RETURN(s->journal_, LearnerJournal::Open(options.journal_dir, s->fingerprint_, &rec));
    for (const auto& n : rec.notes) spdlog::warn("learner: {}: {}", options.journal_dir, n);
    ATENA_RETURN_IF_ERROR(s->Recover(rec));
    last_epoch = rec.last_epoch;
  }
  s->stats_.epoch = std::max<uint64_t>(last_epoch + 1, UnixMs());
  if (s->journal_) {
    if (!s->Log(WalKind::kStart, EncodeStart(s->fingerprint_, s->stats_.epoch)) || !s->SyncLog())
      return Status::IoError("learner journal " + options.journal_dir + ": cannot record the start");
    if (s->stats_.replayed > 0 || !s->requests_.empty())
      spdlog::info(
          "learner: recovered from {}: {} log records replayed, weights v{}, {} episode(s) waiting for a "
          "label",
          options.journal_dir, s->stats_.replayed,
          s->models_.empty() ? 0 : s->models_.begin()->second.core->version(), s->requests_.size());
  }
  // Publish (the recovered or version-0 weights) so that late agents always find a current
  // instance, then the requests still open: consoles that lost them see them again.
  for (auto& [id, m] : s->models_) s->PublishWeights(&m, id);
  for (const auto& [k, p] : s->requests_.open()) s->PublishRequest(p);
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
    : options_(options), heartbeat_(options.learner_id, kRoleLearner, options.status_period_s, status) {}

double LearnerService::NowMs() const {
  return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
}

std::string LearnerService::ModelIdFor(const std::string& agent_id) const {
  return options_.model_per_agent ? agent_id : kSharedModelId;
}

uint64_t LearnerService::VersionOf(const std::string& model_id) const {
  auto m = models_.find(model_id);
  return m == models_.end() ? 0 : m->second.core->version();
}

Result<LearnerService::Model*> LearnerService::ModelFor(const std::string& agent_id) {
  const std::string id = ModelIdFor(agent_id);
  auto it = models_.find(id);
  if (it != models_.end()) return &it->second;
  ATENA_ASSIGN_OR_RETURN(auto core, LearnerCore::Create(*base_, adapt_, sampling_, options_.pretrained_head));
  Model& m = models_[id];
  m.core = std::move(core);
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

std::map<std::string, LabelerStats> LearnerService::labelers() const { return requests_.labelers(); }

LearnerStats LearnerService::stats() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return stats_;
}

void LearnerService::PublishWeights(Model* m, const std::string& model_id) {
  m->core->ExportWeights(&m->msg.weights);
  m->msg.model_id = model_id;
  m->msg.epoch = stats_.epoch;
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

void LearnerService::PublishChanged() {
  for (auto& [id, m] : models_)
    if (m.dirty) {
      m.dirty = false;
      PublishWeights(&m, id);
    }
}

void LearnerService::Finish(Model* m, const std::string& model_id, const TrajectoryMsg& t,
                            std::optional<bool> label, AckRoute route, double human_lr_scale) {
  const auto t0 = Clock::now();
  const adapt::UpdateResult r = m->core->Apply(t.traj, label, human_lr_scale);
  if ((r.updated || r.rolled_back) && !replaying_) m->dirty = true;  // published once per batch
  if (r.rolled_back && !replaying_) {
    const GuardState& g = m->core->guard();
    spdlog::warn(
        "learner: collapse guard: model {} restored the weights of v{} (rollback {}): human-labeled success "
        "fell below the first window's {:.2f}; published as v{}",
        model_id, g.good_version, g.rollbacks, g.reference, m->core->version());
  }
  ledger_.Remember(Key{t.agent_id, t.episode_uid},
                   Done{model_id, m->core->version(), r.updated, route, label.has_value()});
  Acknowledge(t, model_id, m->core->version(), r.updated, route);
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (r.updated) ++stats_.updates;
  if (r.rolled_back) ++stats_.rollbacks;
  if (r.gated) ++stats_.self_gated;
  stats_.adapt_ms_total += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  stats_.last_ms = NowMs();
}

void LearnerService::CountDuplicate(char what) {
  if (!replaying_) Log(WalKind::kDuplicate, std::string(1, what));
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++(what == 't'   ? stats_.duplicate_trajectories
     : what == 'l' ? stats_.duplicate_labels
                   : stats_.labels_unmatched);
}

void LearnerService::ProcessTrajectory(TrajectoryMsg&& t) {
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.received;
    if (stats_.first_ms < 0) stats_.first_ms = NowMs();
  }
  // Every model shares the base's configuration: validate before a model is made for a new agent.
  Status valid = ValidateTrajectoryFor(t.traj, base_->config());
  auto mr = valid.ok() ? ModelFor(t.agent_id) : Result<Model*>(valid);
  if (!mr.ok()) return RejectUnmodelled(t, mr.status());
  Model* m = *mr;
  const std::string model_id = ModelIdFor(t.agent_id);
  const int index = m->seen++;
  bool truth = false;
  const auto draw = requests_.DrawGold(t, &truth, replaying_);
  const bool gold = draw == LabelRequests::GoldDraw::kGold;
  if (draw == LabelRequests::GoldDraw::kUnknown) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.gold_unknown;
  }
  if (!m->core->WantsHuman(t.traj, index)) {
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.self_labeled;
      if (gold) ++stats_.gold_episodes, ++stats_.gold_requested;
    }
    Finish(m, model_id, t, std::nullopt, AckRoute::kSelf);
    if (!gold) return;
    // Also asked of people, exactly as a human-routed episode is: a console cannot tell.
    Pending& g = requests_.Open(std::move(t), model_id, true, truth, /*score_only=*/true);
    if (!replaying_) PublishRequest(g);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.human_requested;
    if (gold) ++stats_.gold_episodes;
  }
  Pending& p = requests_.Open(std::move(t), model_id, gold, truth, /*score_only=*/false);
  if (replaying_) return;
  Acknowledge(p.traj, model_id, m->core->version(), false, AckRoute::kHuman, true);
  PublishRequest(p);
}

void LearnerService::RejectUnmodelled(const TrajectoryMsg& t, const Status& why) {
  if (!replaying_) spdlog::warn("learner: rejected trajectory from {}: {}", t.agent_id, why.message());
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.rejected;
  }
  const std::string model_id = ModelIdFor(t.agent_id);
  const uint64_t v = VersionOf(model_id);
  ledger_.Remember(Key{t.agent_id, t.episode_uid}, Done{model_id, v, false, AckRoute::kNone, false});
  Acknowledge(t, model_id, v, false, AckRoute::kNone);
}

void LearnerService::ProcessLabel(const LabelMsg& l) {
  const Key key{l.agent_id, l.episode_uid};
  const LabelRequests::Verdict v = requests_.Judge(l, requests_.Find(key), replaying_);
  if (v.dropped_now) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.labels_dropped;
  }
  if (v.refused) {
    SendLabelAck(l, LabelOutcome::kRejected);
    return;
  }
  Pending p = requests_.Close(key);
  CloseRequest(p, l.labeler_id);  // consoles drop it from their queues
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++(p.score_only ? stats_.gold_answered : stats_.human_answered);
  }
  if (!replaying_)
    spdlog::info("learner: label {} for {} ({} episode {}) from {}", l.success ? "success" : "failure",
                 p.traj.traj.instr_id, l.agent_id, l.episode_uid, l.labeler_id);
  if (p.score_only) {  // adapted on already when it was routed: the answer was only scored
    // A later label is a duplicate, as for any labelled episode (kUnknown would tell it apart).
    if (Done* d = ledger_.FindMutable(key); d != nullptr) d->human = true;
    SendLabelAck(l, LabelOutcome::kApplied);
    return;
  }
  auto mr = ModelFor(p.traj.agent_id);
  if (mr.ok()) Finish(*mr, p.model_id, p.traj, l.success, AckRoute::kHuman, v.lr_scale);
  SendLabelAck(l, LabelOutcome::kApplied);
}

void LearnerService::ProcessTimeout(const Key& key) {
  if (requests_.Find(key) == nullptr) return;
  Pending p = requests_.Close(key);
  CloseRequest(p, "timeout");
  if (p.score_only) {  // nobody answered a gold check: nothing to score, the episode was done
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.gold_timeouts;
    return;
  }
  auto mr = ModelFor(p.traj.agent_id);
  if (!mr.ok()) return;
  if (!replaying_)
    spdlog::warn("learner: no label for {} (agent {}) within {} s; {}", p.traj.traj.instr_id, p.traj.agent_id,
                 options_.label_timeout_s, options_.timeout_to_self ? "using the self label" : "skipping it");
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++(options_.timeout_to_self ? stats_.timeouts_self : stats_.timeouts_skipped);
  }
  if (options_.timeout_to_self) {
    Finish(*mr, p.model_id, p.traj, std::nullopt, AckRoute::kSelf);
  } else {
    ledger_.Remember(key, Done{p.model_id, (*mr)->core->version(), false, AckRoute::kNone, false});
    Acknowledge(p.traj, p.model_id, (*mr)->core->version(), false, AckRoute::kNone);
    std::lock_guard<std::mutex> lock(stats_mu_);
    stats_.last_ms = NowMs();
  }
}

void LearnerService::ExpireHuman(Clock::time_point now) {
  const std::vector<Key> due = requests_.Due(now);
  if (due.empty()) return;
  for (const Key& k : due) {
    LabelMsg t;
    t.agent_id = k.first;
    t.episode_uid = k.second;
    t.labeler_id = "timeout";
    if (!Log(WalKind::kTimeout, EncodeLabel(t))) return;
  }
  if (!SyncLog()) return;
  for (const Key& k : due) ProcessTimeout(k);
  PublishChanged();
}

void LearnerService::TakeLabels() {
  std::vector<LabelMsg> incoming;
  while (incoming.size() < 64) {  // bounds the latency of the first one
    auto r = ports_.labels->TryTake();
    if (!r) break;
    if (!r->ok()) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.labels_rejected;
      continue;
    }
    if (!r->value().disposed) incoming.push_back(std::move(r->value().value));
  }
  // Rounds: a second answer for an episode waits until the first has been acted on, because the
  // first may be refused (a filtered labeler) and leave the episode open for it. Each round is
  // logged for episodes still pending, so a replay meets every label in a state where it applies.
  while (!incoming.empty()) {
    std::vector<LabelMsg> next;
    if (!TakeLabelRound(&incoming, &next)) return;
    incoming = std::move(next);
  }
  PublishChanged();
}

bool LearnerService::TakeLabelRound(std::vector<LabelMsg>* incoming, std::vector<LabelMsg>* next) {
  std::vector<LabelMsg> batch;
  std::set<Key> in_batch;
  for (auto& l : *incoming) {
    if (journal_failed_) return false;
    const Key key{l.agent_id, l.episode_uid};
    if (in_batch.count(key)) {
      next->push_back(std::move(l));
      continue;
    }
    if (requests_.Find(key) == nullptr) {
      const Done* d = ledger_.Find(key);
      const bool labelled = d != nullptr && d->human;
      CountDuplicate(labelled ? 'l' : 'u');
      // Logged as refusals are (the first ten, then every power of ten), so that a peer resending
      // labels cannot flood the log; every one is counted.
      long n = 0;
      if (labelled) {
        n = ++duplicate_labels_seen_;
      } else {
        label_rejects_.Add(Reject::kUnknownId);
        n = label_rejects_.Get(Reject::kUnknownId);
      }
      if (RejectLogDue(n))
        spdlog::info("learner: label from {} for {} episode {} {} ({} so far)", l.labeler_id, l.agent_id,
                     l.episode_uid,
                     labelled ? "is a duplicate (labelled already)" : "matches no pending request", n);
      SendLabelAck(l, labelled ? LabelOutcome::kDuplicate : LabelOutcome::kUnknown, labelled);
      continue;
    }
    if (!Log(WalKind::kLabel, EncodeLabel(l))) return false;
    in_batch.insert(key);
    batch.push_back(std::move(l));
  }
  // Durable before it has any effect (one sync for the round): the request closes, and the
  // console's decision is confirmed, only once a restart would apply this label too.
  if (!batch.empty()) {
    if (!SyncLog()) return false;
    for (const auto& l : batch) ProcessLabel(l);
  }
  return true;
}

void LearnerService::TakeTrajectories() {
  std::vector<TrajectoryMsg> batch;
  std::set<Key> in_batch;
  while (auto r = ports_.trajectories->TryTake()) {
    if (!r->ok()) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.decode_rejected;
      continue;
    }
    if (r->value().disposed) continue;
    TrajectoryMsg& t = r->value().value;
    if (!r->value().rejected.empty()) {
      AnswerRejected(t);
      continue;
    }
    if (AckIfKnown(t)) continue;
    Reject why = Reject::kShape;
    if (Status v = ValidateTrajectoryFor(t.traj, base_->config(), &why); !v.ok()) {
      RefuseTrajectory(t, why, v.message());
      continue;
    }
    if (!in_batch.insert(Key{t.agent_id, t.episode_uid}).second) {
      CountDuplicate('t');  // its ack follows the first copy's
      continue;
    }
    if (!Log(WalKind::kTrajectory, EncodeTrajectory(t))) return;
    batch.push_back(std::move(t));
    if (batch.size() >= 64) break;  // bounds the latency of the first one
  }
  // One sync for the whole batch (group commit), then act: nothing is acknowledged before.
  if (batch.empty() || !SyncLog()) return;
  for (auto& t : batch) ProcessTrajectory(std::move(t));
  PublishChanged();
}

void LearnerService::Poll() {
  // Labels first: an answer already here should not wait behind newer trajectories.
  TakeLabels();
  if (!journal_failed_) TakeTrajectories();
  if (ports_.peers) {
    while (auto r = ports_.peers->TryTake())
      if (r->ok() && !r->value().disposed) HandlePeer(r->value().value);
  }
  if (!journal_failed_) ExpireHuman(Clock::now());
  MaybeSnapshot(false);
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    stats_.pending_human = static_cast<long>(requests_.size());
  }
  PublishStatus(false);
}

void LearnerService::Run(const std::atomic<bool>& stop) {
  stop_ = &stop;
  PublishStatus(true);
  while (!stop.load()) {
    Poll();
    if (options_.exit_after > 0 && requests_.empty() && stats().finished() >= options_.exit_after) break;
    wake_.WaitUntil(requests_.NextDeadline(Clock::now() + std::chrono::milliseconds(200)));
  }
  if (journal_) {
    MaybeSnapshot(true);
    if (!requests_.empty())
      spdlog::info(
          "learner: stopping with {} episode(s) waiting for a label; they are in {} and resume at the next "
          "start",
          requests_.size(), journal_->dir());
  } else if (!requests_.empty()) {
    spdlog::warn("learner: stopping with {} episode(s) still waiting for a label (not durable: abandoned)",
                 requests_.size());
  }
  PublishStatus(true);
  stop_ = nullptr;
}

}  // namespace atena
