#include "learner/learner_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstring>
#include <set>

#include "common/core/hash.h"
#include "common/service/records.h"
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

// What the learner's results depend on besides its inputs: a journal made under other settings
// must not be replayed under these.
uint64_t Fingerprint(const model::Policy<float>& base, const adapt::AdaptConfig& a,
                     const adapt::SamplingConfig& s, const LearnerOptions& o) {
  std::string k = std::string(adapt::MethodName(a.method));
  for (double v : {a.lambda, a.gamma, a.lr_human, a.lr_self, a.weight_decay, a.tent_lr, a.fstta_slow_lr,
                   a.fstta_ema, a.fstta_lr_clamp_lo, a.fstta_lr_clamp_hi, s.delta, s.fraction})
    k += "|" + std::to_string(v);
  // The safeguards: only when one is on, so that journals of the paper's settings stay valid.
  if (a.self_margin != 0 || a.anchor != 0 || a.failure_lr_scale != 1 || a.guard_window != 0 ||
      s.kind == adapt::Sampling::kBudget)
    for (double v :
         {a.self_margin, a.anchor, a.failure_lr_scale, a.guard_z, static_cast<double>(a.guard_window),
          s.human_budget, static_cast<double>(s.budget_window)})
      k += "|" + std::to_string(v);
  k += "|" + a.group + "|" + std::to_string(a.persistent_optimizer) + std::to_string(a.detach_state) + "|" +
       std::to_string(a.head_seed) + "|" + std::to_string(a.fstta_fast_steps) + "|" +
       std::to_string(a.fstta_slow_episodes) + "|" + adapt::SamplingName(s.kind) + "|" +
       std::to_string(s.total_episodes) + "|" + std::to_string(s.seed) + "|" +
       std::to_string(o.model_per_agent) + "|" + std::to_string(o.timeout_to_self);
  // Gold checks and the labeler filter decide what a replayed label does: only when on, so that
  // journals made without them stay valid.
  if (o.gold_rate != 0 || o.labeler_filter != LabelerFilter::kOff)
    k += "|gold " + std::to_string(o.gold_rate) + "|" + std::to_string(o.gold_seed) + "|" +
         std::to_string(static_cast<int>(o.labeler_filter)) + "|" +
         std::to_string(o.labeler_min_gold_accuracy) + "|" + std::to_string(o.labeler_min_gold_checks) + "|" +
         std::to_string(o.labeler_gold_hysteresis);
  uint64_t h = Checksum64(k.data(), k.size());
  auto add = [&h](const model::ParamSet<float>& ps) {
    for (int i = 0; i < ps.size(); ++i) {
      const auto& p = ps.at(i);
      h = Checksum64(p.name.data(), p.name.size(), h);
      h = Checksum64(p.value.data(), sizeof(float) * static_cast<size_t>(p.value.size()), h);
    }
  };
  add(base.params());
  if (o.pretrained_head != nullptr) add(*o.pretrained_head);
  return h;
}

// Whether a snapshot holds all the method's state (policy + MethodParams): the fresh-AdamW
// methods keep no optimiser state between episodes; TENT/FSTTA and a persistent optimiser do.
bool SnapshotsExact(const adapt::AdaptConfig& a) {
  switch (a.method) {
    case adapt::Method::kBase:
      return true;
    case adapt::Method::kAtena:
    case adapt::Method::kAtenaPlus:
    case adapt::Method::kMeoAl:
      return !a.persistent_optimizer;
    default:
      return false;
  }
}

void ToTensor(const model::Param<float>& p, proto::NamedTensor* t) {
  t->set_name(p.name);
  t->set_rows(static_cast<int>(p.value.rows()));
  t->set_cols(static_cast<int>(p.value.cols()));
  t->mutable_data()->Add(p.value.data(), p.value.data() + p.value.size());
}

Status FromTensors(const google::protobuf::RepeatedPtrField<proto::NamedTensor>& ts,
                   model::ParamSet<float>* ps, const std::string& what) {
  if (ts.empty()) return Status::Ok();
  if (ps == nullptr || ps->size() != ts.size())
    return Status::Corruption(what + ": holds " + std::to_string(ts.size()) + " tensors, the model has " +
                              std::to_string(ps ? ps->size() : 0));
  for (const auto& t : ts) {
    auto* p = ps->Find(t.name());
    if (p == nullptr) return Status::Corruption(what + ": unknown tensor " + t.name());
    if (p->value.rows() != t.rows() || p->value.cols() != t.cols() || t.data_size() != p->value.size())
      return Status::Corruption(what + ": tensor " + t.name() + " has the wrong shape");
  }
  for (const auto& t : ts)
    std::memcpy(ps->Find(t.name())->value.data(), t.data().data(), sizeof(float) * t.data_size());
  return Status::Ok();
}

uint32_t RunOf(uint64_t uid) { return static_cast<uint32_t>(uid >> 32); }
uint64_t IndexOf(uint64_t uid) { return uid & 0xffffffffu; }

}  // namespace

Status ValidateLearnerOptions(const LearnerOptions& o) {
  if (o.learner_id.empty()) return Status::InvalidArgument("learner id must not be empty");
  if (!(o.label_timeout_s > 0)) return Status::InvalidArgument("label timeout must be > 0 seconds");
  if (!(o.status_period_s > 0)) return Status::InvalidArgument("status period must be > 0 seconds");
  if (!(o.republish_after_s > 0)) return Status::InvalidArgument("republish delay must be > 0 seconds");
  if (o.exit_after < 0) return Status::InvalidArgument("exit-after must be >= 0");
  if (o.snapshot_every < 1) return Status::InvalidArgument("snapshot interval must be >= 1 record");
  if (o.remember_episodes < 1) return Status::InvalidArgument("remembered episodes must be >= 1");
  if (!(o.gold_rate >= 0 && o.gold_rate <= 1)) return Status::InvalidArgument("gold rate must be in [0, 1]");
  if (o.gold_rate > 0 && !o.gold_truth)
    return Status::InvalidArgument("gold rate > 0 needs the dataset's ground truth (--world or real data)");
  if (!(o.labeler_min_gold_accuracy >= 0 && o.labeler_min_gold_accuracy <= 1))
    return Status::InvalidArgument("labeler minimum gold accuracy must be in [0, 1]");
  if (!(o.labeler_gold_hysteresis >= 0 && o.labeler_gold_hysteresis <= 1))
    return Status::InvalidArgument("labeler gold hysteresis must be in [0, 1]");
  if (o.labeler_min_gold_checks < 1)
    return Status::InvalidArgument("labeler minimum gold checks must be >= 1");
  if (o.labelers_listed < 0) return Status::InvalidArgument("labelers listed must be >= 0");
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
  s->snapshots_exact_ = SnapshotsExact(adapt);
  if (!options.model_per_agent) {
    auto m = s->ModelFor("");
    if (!m.ok()) return m.status();
  }
  uint64_t last_epoch = 0;
  if (!options.journal_dir.empty()) {
    s->fingerprint_ = Fingerprint(base, adapt, sampling, options);
    JournalRecovery rec;
    auto j = LearnerJournal::Open(options.journal_dir, s->fingerprint_, &rec);
    if (!j.ok()) return j.status();
    s->journal_ = std::move(j).value();
    for (const auto& n : rec.notes) spdlog::warn("learner: {}: {}", options.journal_dir, n);
    ATENA_RETURN_IF_ERROR(s->Recover(rec));
    last_epoch = rec.last_epoch;
  }
  s->stats_.epoch = std::max<uint64_t>(last_epoch + 1, UnixMs());
  if (s->journal_) {
    if (!s->Log(WalKind::kStart, EncodeStart(s->fingerprint_, s->stats_.epoch)) || !s->SyncLog())
      return Status::IoError("learner journal " + options.journal_dir + ": cannot record the start");
    if (s->stats_.replayed > 0 || !s->pending_.empty())
      spdlog::info(
          "learner: recovered from {}: {} log records replayed, weights v{}, {} episode(s) waiting for a "
          "label",
          options.journal_dir, s->stats_.replayed,
          s->models_.empty() ? 0 : s->models_.begin()->second.core->version(), s->pending_.size());
  }
  // Publish (the recovered or version-0 weights) so that late agents always find a current
  // instance, then the requests still open: consoles that lost them see them again.
  for (auto& [id, m] : s->models_) s->PublishWeights(&m, id);
  for (const auto& [k, p] : s->pending_) s->PublishRequest(p);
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
  auto core = LearnerCore::Create(*base_, adapt_, sampling_, options_.pretrained_head);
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

std::map<std::string, LabelerStats> LearnerService::labelers() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return labelers_;
}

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
  Remember(Key{t.agent_id, t.episode_uid},
           Done{model_id, m->core->version(), r.updated, route, label.has_value()});
  Acknowledge(t, model_id, m->core->version(), r.updated, route);
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (r.updated) ++stats_.updates;
  if (r.rolled_back) ++stats_.rollbacks;
  if (r.gated) ++stats_.self_gated;
  stats_.adapt_ms_total += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  stats_.last_ms = NowMs();
}

void LearnerService::Acknowledge(const TrajectoryMsg& t, const std::string& model_id,
                                 uint64_t weights_version, bool updated, AckRoute route, bool pending,
                                 bool duplicate) {
  if (replaying_) return;
  MayAnswer(&answered_agents_, t.agent_id, true);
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

void LearnerService::Remember(const Key& key, Done d) {
  auto [it, fresh] = done_.insert_or_assign(key, std::move(d));
  if (fresh) done_order_.push_back(key);
  while (static_cast<long>(done_order_.size()) > options_.remember_episodes) {
    const Key old = done_order_.front();
    done_order_.pop_front();
    done_.erase(old);
    uint64_t& below = forgotten_below_[{old.first, RunOf(old.second)}];
    below = std::max(below, IndexOf(old.second) + 1);
  }
}

bool LearnerService::AckIfKnown(const TrajectoryMsg& t) {
  const Key key{t.agent_id, t.episode_uid};
  bool known = false;
  // A self-routed gold episode is done (adapted on); its open request is not the agent's business.
  if (auto p = pending_.find(key); p != pending_.end() && !p->second.score_only) {
    auto m = models_.find(p->second.model_id);
    Acknowledge(t, p->second.model_id, m == models_.end() ? 0 : m->second.core->version(), false,
                AckRoute::kHuman, true, true);
    known = true;
  } else if (auto d = done_.find(key); d != done_.end()) {
    Acknowledge(t, d->second.model_id, d->second.weights_version, d->second.updated, d->second.route, false,
                true);
    known = true;
  } else if (auto f = forgotten_below_.find({t.agent_id, RunOf(t.episode_uid)});
             f != forgotten_below_.end() && IndexOf(t.episode_uid) < f->second) {
    const std::string model_id = ModelIdFor(t.agent_id);
    auto m = models_.find(model_id);
    Acknowledge(t, model_id, m == models_.end() ? 0 : m->second.core->version(), false, AckRoute::kNone,
                false, true);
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
  auto m = models_.find(model_id);
  // Not journaled, not remembered: a refused sample changes nothing, and the same bytes sent
  // again get the same answer.
  Acknowledge(t, model_id, m == models_.end() ? 0 : m->second.core->version(), false, AckRoute::kNone);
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
  auto m = models_.find(model_id);
  Acknowledge(t, model_id, m == models_.end() ? 0 : m->second.core->version(), false, AckRoute::kNone);
}

bool LearnerService::MayAnswer(std::set<std::string>* answered, const std::string& id, bool verified) {
  constexpr size_t kMaxUnverifiedAnswered = 32;
  if (replaying_ || answered->count(id)) return true;
  if (verified || answered->size() < kMaxUnverifiedAnswered) {
    answered->insert(id);
    return true;
  }
  if (!unanswered_logged_) {
    unanswered_logged_ = true;
    spdlog::warn("learner: {} ids answered already; refusals from new ids (now '{}') go unanswered",
                 answered->size(), id);
  }
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.unanswered;
  return false;
}

StatusCounters LearnerService::rejected_counters() const {
  StatusCounters c;
  ports_.trajectories->AppendRejected(&c);
  ports_.labels->AppendRejected(&c);
  if (ports_.peers) ports_.peers->AppendRejected(&c);
  trajectory_rejects_.AppendTo(RejectPrefix("atena/trajectory"), &c);
  label_rejects_.AppendTo(RejectPrefix("atena/label"), &c);
  return c;
}

void LearnerService::CountDuplicate(char what) {
  if (!replaying_) Log(WalKind::kDuplicate, std::string(1, what));
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++(what == 't'   ? stats_.duplicate_trajectories
     : what == 'l' ? stats_.duplicate_labels
                   : stats_.labels_unmatched);
}

bool LearnerService::Log(WalKind kind, const std::string& body) {
  if (!journal_ || replaying_) return true;
  auto r = journal_->Append(kind, body);
  if (r.ok()) return true;
  spdlog::error("learner: journal append failed: {}; acknowledging nothing more", r.message());
  journal_failed_ = true;
  return false;
}

bool LearnerService::SyncLog() {
  if (!journal_ || replaying_ || !options_.sync_journal) return !journal_failed_;
  Status st = journal_->Sync();
  if (st.ok()) return !journal_failed_;
  spdlog::error("learner: journal sync failed: {}; acknowledging nothing more", st.message());
  journal_failed_ = true;
  return false;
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
  if (!mr.ok()) valid = mr.status();
  if (!valid.ok()) {  // only in a journal written before trajectories were checked first
    if (!replaying_) spdlog::warn("learner: rejected trajectory from {}: {}", t.agent_id, valid.message());
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.rejected;
    }
    const std::string model_id = ModelIdFor(t.agent_id);
    auto known = models_.find(model_id);
    const uint64_t v = known == models_.end() ? 0 : known->second.core->version();
    Remember(Key{t.agent_id, t.episode_uid}, Done{model_id, v, false, AckRoute::kNone, false});
    Acknowledge(t, model_id, v, false, AckRoute::kNone);
    return;
  }
  Model* m = *mr;
  const std::string model_id = ModelIdFor(t.agent_id);
  const int index = m->seen++;
  bool truth = false;
  const bool gold = DrawGold(t, &truth);
  if (!m->core->WantsHuman(t.traj, index)) {
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++stats_.self_labeled;
      if (gold) ++stats_.gold_episodes, ++stats_.gold_requested;
    }
    Finish(m, model_id, t, std::nullopt, AckRoute::kSelf);
    if (!gold) return;
    // Also asked of people, exactly as a human-routed episode is: a console cannot tell.
    Pending& g = pending_[Key{t.agent_id, t.episode_uid}];
    g.slot = AcquireSlot();
    g.model_id = model_id;
    g.deadline = Clock::now() + Seconds(options_.label_timeout_s);
    g.gold = true;
    g.truth = truth;
    g.score_only = true;
    g.traj = std::move(t);
    if (!replaying_) PublishRequest(g);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.human_requested;
    if (gold) ++stats_.gold_episodes;
  }
  Key key{t.agent_id, t.episode_uid};
  Pending& p = pending_[key];
  p.gold = gold;
  p.truth = truth;
  p.slot = AcquireSlot();
  p.model_id = model_id;
  p.deadline = Clock::now() + Seconds(options_.label_timeout_s);
  p.traj = std::move(t);
  if (replaying_) return;
  Acknowledge(p.traj, model_id, m->core->version(), false, AckRoute::kHuman, true);
  PublishRequest(p);
}

bool LearnerService::DrawGold(const TrajectoryMsg& t, bool* truth) {
  if (options_.gold_rate <= 0) return false;
  const uint64_t h =
      SplitMix64(options_.gold_seed ^ Fnv1a64(t.agent_id) ^ SplitMix64(t.episode_uid + 0x9e37));
  if (UnitFromBits(h) >= options_.gold_rate) return false;
  Result<bool> r = options_.gold_truth(t);
  if (!r.ok()) {
    if (!replaying_ && !gold_unknown_logged_) {
      gold_unknown_logged_ = true;
      spdlog::debug("learner: episode {} cannot be a gold check: {} (further ones are only counted)",
                    t.traj.instr_id, r.message());
    }
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.gold_unknown;
    return false;
  }
  *truth = *r;
  return true;
}

bool LearnerService::Filtered(const LabelerStats& ls) const {
  return options_.labeler_filter != LabelerFilter::kOff && ls.below;
}

double LearnerService::HumanLrScale(const LabelerStats& ls) const {
  if (options_.labeler_filter != LabelerFilter::kWeight || !ls.below) return 1.0;
  return std::clamp((ls.gold_accuracy() - 0.5) / 0.5, 0.0, 1.0);
}

void LearnerService::ScoreGold(LabelerStats* ls, const std::string& labeler_id, bool success, bool truth) {
  ++ls->gold_checked;
  if (success == truth) ++ls->gold_correct;
  // Filtered below the threshold, let back only above it plus the hysteresis.
  const double bar =
      options_.labeler_min_gold_accuracy + (ls->below ? options_.labeler_gold_hysteresis : 0.0);
  const bool below = ls->gold_checked >= options_.labeler_min_gold_checks && ls->gold_accuracy() < bar;
  if (below == ls->below) return;
  ls->below = below;
  if (replaying_) return;
  const char* action = options_.labeler_filter == LabelerFilter::kOff ? "filter off: labels still applied"
                       : options_.labeler_filter == LabelerFilter::kWeight ? "its labels are weighted down"
                                                                           : "its labels are dropped";
  if (below)
    spdlog::warn("learner: labeler {} gold accuracy {:.3f} after {} checks is below {:.2f}: {}", labeler_id,
                 ls->gold_accuracy(), ls->gold_checked, options_.labeler_min_gold_accuracy, action);
  else
    spdlog::info(
        "learner: labeler {} gold accuracy {:.3f} after {} checks is back at or above {:.2f} ({:.2f} + "
        "{:.2f})",
        labeler_id, ls->gold_accuracy(), ls->gold_checked, bar, options_.labeler_min_gold_accuracy,
        options_.labeler_gold_hysteresis);
}

void LearnerService::PublishRequest(const Pending& p) {
  const TrajectoryMsg& t = p.traj;
  LabelRequestMsg req;
  req.learner_id = options_.learner_id;
  req.slot = p.slot;
  req.learner_epoch = stats_.epoch;
  req.agent_id = t.agent_id;
  req.episode_uid = t.episode_uid;
  req.dataset = t.dataset;
  req.instr_id = t.traj.instr_id;
  req.scan = t.traj.scan;
  req.instruction = t.instruction;
  req.path_ids = t.path_ids;
  req.start_heading = t.traj.start_heading;
  for (const auto& s : t.traj.steps) req.step_confidence.push_back(s.probs[s.action]);
  req.mean_entropy = t.traj.mean_entropy();
  req.pred_obj_id = t.traj.pred_obj_id;
  req.policy_version = t.traj.policy_version;
  req.requested_unix_ms = UnixMs();
  Status st = WriteReliably(ports_.requests, req, "label request of " + req.instr_id);
  if (st.ok()) return;
  // The episode stays pending: its deadline still runs, and a restart publishes it again.
  spdlog::error("learner: label request for {} failed: {}", t.traj.instr_id, st.message());
  std::lock_guard<std::mutex> lock(stats_mu_);
  ++stats_.publish_errors;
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

void LearnerService::ProcessLabel(const LabelMsg& l) {
  auto it = pending_.find(Key{l.agent_id, l.episode_uid});
  if (it->second.refused.count(l.labeler_id)) {  // its resend: answered the same, counted nothing
    SendLabelAck(l, LabelOutcome::kRejected);
    return;
  }
  double lr_scale = 1.0;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    LabelerStats& ls = labelers_[l.labeler_id];
    ++ls.received;
    ls.last_active = ++labeler_clock_;
    // Judged on its record before this label: the truth of this episode decides nothing about it.
    const bool drop = options_.labeler_filter == LabelerFilter::kDrop && ls.below && !it->second.score_only;
    lr_scale = HumanLrScale(ls);
    if (it->second.gold) ScoreGold(&ls, l.labeler_id, l.success, it->second.truth);
    if (drop) {
      ++ls.dropped;
      ++stats_.labels_dropped;
      it->second.refused.insert(l.labeler_id);
    } else if (!it->second.score_only) {
      ++ls.applied;
    }
    if (drop) {
      if (!replaying_)
        spdlog::info(
            "learner: label from {} for {} episode {} dropped (gold accuracy {:.3f} below {:.2f}); "
            "the episode waits for another labeler",
            l.labeler_id, l.agent_id, l.episode_uid, ls.gold_accuracy(), options_.labeler_min_gold_accuracy);
    }
  }
  if (it->second.refused.count(l.labeler_id)) {
    SendLabelAck(l, LabelOutcome::kRejected);
    return;
  }
  Pending p = std::move(it->second);
  pending_.erase(it);
  CloseRequest(p.slot, l.agent_id, l.episode_uid, l.labeler_id);  // consoles drop it from their queues
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++(p.score_only ? stats_.gold_answered : stats_.human_answered);
  }
  if (!replaying_)
    spdlog::info("learner: label {} for {} ({} episode {}) from {}", l.success ? "success" : "failure",
                 p.traj.traj.instr_id, l.agent_id, l.episode_uid, l.labeler_id);
  if (p.score_only) {  // adapted on already when it was routed: the answer was only scored
    // A later label is a duplicate, as for any labelled episode (kUnknown would tell it apart).
    if (auto d = done_.find(Key{l.agent_id, l.episode_uid}); d != done_.end()) d->second.human = true;
    SendLabelAck(l, LabelOutcome::kApplied);
    return;
  }
  auto mr = ModelFor(p.traj.agent_id);
  if (mr.ok()) Finish(*mr, p.model_id, p.traj, l.success, AckRoute::kHuman, lr_scale);
  SendLabelAck(l, LabelOutcome::kApplied);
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
  if (replaying_) return;
  LabelRequestMsg closed;
  closed.slot = slot;
  closed.agent_id = agent_id;
  closed.episode_uid = uid;
  closed.open = false;
  closed.closed_by = by;
  closed.learner_id = options_.learner_id;
  closed.learner_epoch = stats_.epoch;
  Status st = WriteReliably(ports_.requests, closed, "closing the label request of " + agent_id);
  if (!st.ok()) {
    spdlog::warn("learner: closing the label request of {} episode {} failed: {}", agent_id, uid,
                 st.message());
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++stats_.publish_errors;
  }
}

void LearnerService::ProcessTimeout(const Key& key) {
  auto it = pending_.find(key);
  if (it == pending_.end()) return;
  Pending p = std::move(it->second);
  pending_.erase(it);
  CloseRequest(p.slot, p.traj.agent_id, p.traj.episode_uid, "timeout");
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
    Remember(key, Done{p.model_id, (*mr)->core->version(), false, AckRoute::kNone, false});
    Acknowledge(p.traj, p.model_id, (*mr)->core->version(), false, AckRoute::kNone);
    std::lock_guard<std::mutex> lock(stats_mu_);
    stats_.last_ms = NowMs();
  }
}

void LearnerService::ExpireHuman(Clock::time_point now) {
  std::vector<Key> due;
  for (const auto& [k, p] : pending_)
    if (p.deadline <= now) due.push_back(k);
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

namespace {
// The most recently active labelers' gold record (labeler/<id>/...), bounded so that a Status
// stays small however many people have labelled. gold_accuracy only once there is a check.
StatusCounters WithLabelers(StatusCounters c, const std::map<std::string, LabelerStats>& labelers, int listed,
                            bool filter_on) {
  std::vector<std::pair<uint64_t, const std::string*>> recent;
  for (const auto& [id, ls] : labelers) recent.emplace_back(ls.last_active, &id);
  std::sort(recent.begin(), recent.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (static_cast<int>(recent.size()) > listed) recent.resize(listed);
  for (const auto& [unused, id] : recent) {
    const LabelerStats& ls = labelers.at(*id);
    const std::string k = "labeler/" + *id + "/";
    c.emplace_back(k + "gold_checked", static_cast<double>(ls.gold_checked));
    if (ls.gold_checked > 0) c.emplace_back(k + "gold_accuracy", ls.gold_accuracy());
    c.emplace_back(k + "filtered", filter_on && ls.below ? 1.0 : 0.0);
  }
  return c;
}

StatusCounters Concat(StatusCounters a, const StatusCounters& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

void LearnerService::PublishStatus(bool force) {
  const auto now = Clock::now();
  if (!force && !heartbeat_.Due(now)) return;  // the counters below take the stats lock
  const LearnerStats st = stats();
  const auto labelers = this->labelers();
  ModelRef model;  // none with a model per agent: each agent's heartbeat says which version it runs
  if (!options_.model_per_agent)
    model = {kSharedModelId, models_.empty() ? 0 : models_.begin()->second.core->version()};
  heartbeat_.Beat(
      now, journal_failed_ ? "degraded" : "ok",
      std::string(adapt::MethodName(adapt_.method)) + (options_.model_per_agent ? ", model per agent" : "") +
          (journal_failed_ ? ", journal failed" : ""),
      model,
      Concat(WithLabelers({{"received", static_cast<double>(st.received)},
                           {"rejected", static_cast<double>(st.rejected + st.decode_rejected)},
                           {"self_labeled", static_cast<double>(st.self_labeled)},
                           {"human_requested", static_cast<double>(st.human_requested)},
                           {"human_answered", static_cast<double>(st.human_answered)},
                           {"pending_human", static_cast<double>(pending_.size())},
                           {"timeouts", static_cast<double>(st.timeouts_self + st.timeouts_skipped)},
                           {"updates", static_cast<double>(st.updates)},
                           {"duplicate_trajectories", static_cast<double>(st.duplicate_trajectories)},
                           {"duplicate_labels", static_cast<double>(st.duplicate_labels)},
                           {"epoch", static_cast<double>(st.epoch)},
                           {"human_share", st.human_share()},
                           {"human_budget",
                            sampling_.kind == adapt::Sampling::kBudget ? sampling_.human_budget : -1.0},
                           {"route_threshold", model.id.empty() || models_.empty()
                                                   ? -1.0
                                                   : models_.begin()->second.core->sampler().threshold()},
                           {"rollbacks", static_cast<double>(st.rollbacks)},
                           {"self_gated", static_cast<double>(st.self_gated)},
                           {"models", static_cast<double>(models_.size())},
                           {"gold_episodes", static_cast<double>(st.gold_episodes)},
                           {"gold_requested", static_cast<double>(st.gold_requested)},
                           {"labels_dropped", static_cast<double>(st.labels_dropped)},
                           {"unanswered", static_cast<double>(st.unanswered)}},
                          labelers, options_.labelers_listed, options_.labeler_filter != LabelerFilter::kOff),
             rejected_counters()),
      true);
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
    std::vector<LabelMsg> batch, next;
    std::set<Key> in_batch;
    for (auto& l : incoming) {
      if (journal_failed_) return;
      const Key key{l.agent_id, l.episode_uid};
      if (in_batch.count(key)) {
        next.push_back(std::move(l));
        continue;
      }
      if (pending_.count(key) == 0) {
        auto d = done_.find(key);
        const bool labelled = d != done_.end() && d->second.human;
        CountDuplicate(labelled ? 'l' : 'u');
        if (!labelled) label_rejects_.Add(Reject::kUnknownId);
        if (labelled || RejectLogDue(label_rejects_.Get(Reject::kUnknownId)))
          spdlog::info("learner: label from {} for {} episode {} {}", l.labeler_id, l.agent_id, l.episode_uid,
                       labelled ? "is a duplicate (labelled already)" : "matches no pending request");
        SendLabelAck(l, labelled ? LabelOutcome::kDuplicate : LabelOutcome::kUnknown, labelled);
        continue;
      }
      if (!Log(WalKind::kLabel, EncodeLabel(l))) return;
      in_batch.insert(key);
      batch.push_back(std::move(l));
    }
    // Durable before it has any effect (one sync for the round): the request closes, and the
    // console's decision is confirmed, only once a restart would apply this label too.
    if (!batch.empty()) {
      if (!SyncLog()) return;
      for (const auto& l : batch) ProcessLabel(l);
    }
    incoming = std::move(next);
  }
  PublishChanged();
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
  if (journal_) {
    MaybeSnapshot(true);
    if (!pending_.empty())
      spdlog::info(
          "learner: stopping with {} episode(s) waiting for a label; they are in {} and resume at the next "
          "start",
          pending_.size(), journal_->dir());
  } else if (!pending_.empty()) {
    spdlog::warn("learner: stopping with {} episode(s) still waiting for a label (not durable: abandoned)",
                 pending_.size());
  }
  PublishStatus(true);
  stop_ = nullptr;
}

// ---- durability -------------------------------------------------------------------------------

proto::LearnerSnapshot LearnerService::MakeSnapshot() const {
  proto::LearnerSnapshot s;
  s.set_learner_id(options_.learner_id);
  s.set_epoch(stats_.epoch);
  for (const auto& [id, m] : models_) {
    proto::ModelSnapshot* ms = s.add_models();
    ms->set_model_id(id);
    ms->set_weights_version(m.core->version());
    ms->set_episodes_routed(m.seen);
    const auto& ps = m.core->policy().params();
    for (int i = 0; i < ps.size(); ++i) ToTensor(ps.at(i), ms->add_policy());
    if (const auto* mp = m.core->method_params())
      for (int i = 0; i < mp->size(); ++i) ToTensor(mp->at(i), ms->add_method_state());
    for (double h : m.core->sampler().history()) ms->add_sampler_history(h);
    const GuardState& g = m.core->guard();
    proto::GuardSnapshot* gs = ms->mutable_guard();
    gs->set_labels(g.labels);
    gs->set_successes(g.successes);
    gs->set_reference(g.reference);
    gs->set_windows(g.windows);
    gs->set_rollbacks(g.rollbacks);
    gs->set_good_version(g.good_version);
    for (const auto& t : g.good) {
      proto::NamedTensor* nt = gs->add_good();
      nt->set_rows(static_cast<int>(t.rows()));
      nt->set_cols(static_cast<int>(t.cols()));
      nt->mutable_data()->Add(t.data(), t.data() + t.size());
    }
  }
  for (const auto& [k, p] : pending_) {
    proto::PendingEpisode* pe = s.add_pending();
    pe->set_trajectory(EncodeTrajectory(p.traj));
    pe->set_model_id(p.model_id);
    pe->set_slot(p.slot);
    pe->set_gold(p.gold);
    pe->set_truth(p.truth);
    pe->set_score_only(p.score_only);
    for (const auto& r : p.refused) pe->add_refused(r);
  }
  for (const Key& k : done_order_) {
    const Done& d = done_.at(k);
    proto::DoneEpisode* de = s.add_done();
    de->set_agent_id(k.first);
    de->set_episode_uid(k.second);
    de->set_model_id(d.model_id);
    de->set_weights_version(d.weights_version);
    de->set_updated(d.updated);
    de->set_route(static_cast<uint32_t>(d.route));
    de->set_human(d.human);
  }
  for (const auto& [k, below] : forgotten_below_) {
    proto::ForgottenBelow* f = s.add_forgotten();
    f->set_agent_id(k.first);
    f->set_run_id(k.second);
    f->set_below(below);
  }
  const LearnerStats st = stats();
  proto::LearnerCounters* c = s.mutable_counters();
  c->set_received(st.received);
  c->set_rejected(st.rejected);
  c->set_self_labeled(st.self_labeled);
  c->set_human_requested(st.human_requested);
  c->set_human_answered(st.human_answered);
  c->set_timeouts_self(st.timeouts_self);
  c->set_timeouts_skipped(st.timeouts_skipped);
  c->set_updates(st.updates);
  c->set_duplicate_trajectories(st.duplicate_trajectories);
  c->set_duplicate_labels(st.duplicate_labels);
  c->set_labels_unmatched(st.labels_unmatched);
  c->set_rollbacks(st.rollbacks);
  c->set_self_gated(st.self_gated);
  c->set_gold_episodes(st.gold_episodes);
  c->set_gold_requested(st.gold_requested);
  c->set_gold_unknown(st.gold_unknown);
  c->set_gold_answered(st.gold_answered);
  c->set_gold_timeouts(st.gold_timeouts);
  c->set_labels_dropped(st.labels_dropped);
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    for (const auto& [id, ls] : labelers_) {
      proto::LabelerRecord* r = s.add_labelers();
      r->set_labeler_id(id);
      r->set_gold_checked(ls.gold_checked);
      r->set_gold_correct(ls.gold_correct);
      r->set_received(ls.received);
      r->set_applied(ls.applied);
      r->set_dropped(ls.dropped);
      r->set_last_active(ls.last_active);
      r->set_below(ls.below);
    }
    s.set_labeler_clock(labeler_clock_);
  }
  return s;
}

void LearnerService::MaybeSnapshot(bool force) {
  if (!journal_ || journal_failed_ || !snapshots_exact_) return;
  if (journal_->records_since_snapshot() == 0) return;
  if (!force && journal_->records_since_snapshot() < options_.snapshot_every) return;
  proto::LearnerSnapshot s = MakeSnapshot();
  Status st = journal_->WriteSnapshot(&s);
  if (!st.ok())
    spdlog::warn("learner: snapshot failed (the log keeps growing, nothing lost): {}", st.message());
}

Status LearnerService::RestoreSnapshot(const proto::LearnerSnapshot& s) {
  const std::string what = journal_->dir() + "/snapshot.pb";
  for (const auto& ms : s.models()) {
    auto mr = ModelFor(options_.model_per_agent ? ms.model_id() : "");
    if (!mr.ok()) return mr.status();
    Model* m = *mr;
    model::Policy<float>* policy = m->core->mutable_policy();
    ATENA_RETURN_IF_ERROR(FromTensors(ms.policy(), &policy->params(), what + " model " + ms.model_id()));
    ATENA_RETURN_IF_ERROR(FromTensors(ms.method_state(), m->core->method_params(), what + " method state"));
    m->core->ResumeAt(ms.weights_version());
    m->seen = static_cast<int>(ms.episodes_routed());
    Status hs = m->core->mutable_sampler()->RestoreHistory(
        {ms.sampler_history().begin(), ms.sampler_history().end()});
    if (!hs.ok()) return Status::Corruption(what + ": " + hs.message());
    GuardState g;
    const proto::GuardSnapshot& gs = ms.guard();
    g.labels = gs.labels();
    g.successes = gs.successes();
    g.reference = ms.has_guard() ? gs.reference() : -1.0;
    g.windows = gs.windows();
    g.rollbacks = gs.rollbacks();
    g.good_version = gs.good_version();
    for (const auto& nt : gs.good()) {
      if (nt.rows() < 0 || nt.cols() < 0 || static_cast<long>(nt.rows()) * nt.cols() != nt.data_size())
        return Status::Corruption(what + ": a guard tensor's size does not match its shape");
      g.good.emplace_back(Eigen::Map<const model::Mat<float>>(nt.data().data(), nt.rows(), nt.cols()));
    }
    if (Status gst = m->core->RestoreGuard(std::move(g)); !gst.ok())
      return Status::Corruption(what + ": " + gst.message());
  }
  for (const auto& pe : s.pending()) {
    auto t = DecodeTrajectory(pe.trajectory());
    if (!t.ok()) return t.status().WithContext(what);
    Pending& p = pending_[Key{t->agent_id, t->episode_uid}];
    p.model_id = pe.model_id();
    p.slot = pe.slot();
    p.gold = pe.gold();
    p.truth = pe.truth();
    p.score_only = pe.score_only();
    p.refused = {pe.refused().begin(), pe.refused().end()};
    if (p.slot >= slots_.size()) slots_.resize(p.slot + 1, false);
    slots_[p.slot] = true;
    p.deadline = Clock::now() + Seconds(options_.label_timeout_s);
    p.traj = std::move(t).value();
  }
  for (const auto& de : s.done()) {
    if (de.route() > 2) return Status::Corruption(what + ": unknown route");
    Remember(Key{de.agent_id(), de.episode_uid()}, Done{de.model_id(), de.weights_version(), de.updated(),
                                                        static_cast<AckRoute>(de.route()), de.human()});
  }
  for (const auto& f : s.forgotten()) forgotten_below_[{f.agent_id(), f.run_id()}] = f.below();
  const auto& c = s.counters();
  std::lock_guard<std::mutex> lock(stats_mu_);
  stats_.received = c.received();
  stats_.rejected = c.rejected();
  stats_.self_labeled = c.self_labeled();
  stats_.human_requested = c.human_requested();
  stats_.human_answered = c.human_answered();
  stats_.timeouts_self = c.timeouts_self();
  stats_.timeouts_skipped = c.timeouts_skipped();
  stats_.updates = c.updates();
  stats_.duplicate_trajectories = c.duplicate_trajectories();
  stats_.duplicate_labels = c.duplicate_labels();
  stats_.rollbacks = c.rollbacks();
  stats_.self_gated = c.self_gated();
  stats_.labels_unmatched = c.labels_unmatched();
  stats_.gold_episodes = c.gold_episodes();
  stats_.gold_requested = c.gold_requested();
  stats_.gold_unknown = c.gold_unknown();
  stats_.gold_answered = c.gold_answered();
  stats_.gold_timeouts = c.gold_timeouts();
  stats_.labels_dropped = c.labels_dropped();
  for (const auto& r : s.labelers()) {
    LabelerStats& ls = labelers_[r.labeler_id()];
    ls.gold_checked = r.gold_checked();
    ls.gold_correct = r.gold_correct();
    ls.received = r.received();
    ls.applied = r.applied();
    ls.dropped = r.dropped();
    ls.last_active = r.last_active();
    ls.below = r.below();
  }
  labeler_clock_ = s.labeler_clock();
  return Status::Ok();
}

Status LearnerService::Recover(const JournalRecovery& rec) {
  replaying_ = true;
  Status st = Status::Ok();
  if (rec.snapshot) st = RestoreSnapshot(*rec.snapshot);
  long replayed = 0;
  for (size_t i = 0; st.ok() && i < rec.entries.size(); ++i) {
    const WalEntry& e = rec.entries[i];
    const std::string where = journal_->dir() + "/wal.log record " + std::to_string(e.seq);
    switch (e.kind) {
      case WalKind::kStart:
        break;
      case WalKind::kTrajectory: {
        auto t = DecodeTrajectory(e.body);
        if (!t.ok()) {
          st = t.status().WithContext(where);
          break;
        }
        ProcessTrajectory(std::move(t).value());
        break;
      }
      case WalKind::kLabel: {
        auto l = DecodeLabel(e.body);
        if (!l.ok()) {
          st = l.status().WithContext(where);
          break;
        }
        if (pending_.count(Key{l->agent_id, l->episode_uid}) == 0) {
          st = Status::Corruption(where + ": a label for an episode that is not pending");
          break;
        }
        ProcessLabel(*l);
        break;
      }
      case WalKind::kDuplicate:
        if (e.body.size() != 1 || (e.body[0] != 't' && e.body[0] != 'l' && e.body[0] != 'u')) {
          st = Status::Corruption(where + ": a duplicate record of unknown kind");
          break;
        }
        CountDuplicate(e.body[0]);
        break;
      case WalKind::kTimeout: {
        auto l = DecodeLabel(e.body);
        if (!l.ok()) {
          st = l.status().WithContext(where);
          break;
        }
        ProcessTimeout(Key{l->agent_id, l->episode_uid});
        break;
      }
    }
    ++replayed;
  }
  replaying_ = false;
  std::lock_guard<std::mutex> lock(stats_mu_);
  stats_.replayed = replayed;
  stats_.first_ms = -1;
  return st;
}

}  // namespace atena
