#include "common/dds/convert.h"

#include <cmath>

namespace atena::dds {

namespace {

// Caps that keep a hostile or corrupt sample from making the receiver allocate without bound.
constexpr size_t kMaxSteps = 1024;
constexpr size_t kMaxCandidates = 256;
constexpr size_t kMaxDim = 1 << 14;
constexpr size_t kMaxTokens = 4096;
constexpr size_t kMaxTensors = 4096;

bool AllFinite(const std::vector<float>& v) {
  float acc = 0;
  for (float x : v) acc += x * 0.0f;  // NaN unless every x is finite
  return std::isfinite(acc);
}

Status CheckSchema(uint32_t v, const char* type) {
  if (v == kWireSchemaVersion) return Status::Ok();
  return Status::Error(std::string(type) + ": unknown schema version " + std::to_string(v) +
                       " (this build speaks " + std::to_string(kWireSchemaVersion) + ")");
}

}  // namespace

void ToWire(const TrajectoryMsg& m, wire::Trajectory* out) {
  const Trajectory& t = m.traj;
  out->schema_version(kWireSchemaVersion);
  out->agent_id(m.agent_id);
  out->model_id(m.model_id);
  out->episode_uid(m.episode_uid);
  out->episode_index(m.episode_index);
  out->dataset(TaskName(m.dataset));
  out->instr_id(t.instr_id);
  out->scan(t.scan);
  out->instruction(m.instruction);
  out->policy_version(t.policy_version);
  out->tokens().assign(t.tokens.begin(), t.tokens.end());
  out->steps().resize(t.steps.size());
  for (size_t i = 0; i < t.steps.size(); ++i) {
    const StepRecord& s = t.steps[i];
    wire::Step& w = out->steps()[i];
    w.num_candidates(static_cast<uint32_t>(s.features.rows()));
    w.feature_dim(static_cast<uint32_t>(s.features.cols()));
    w.features().assign(s.features.data(), s.features.data() + s.features.size());
    if (i < m.candidate_ids.size())
      w.candidate_ids() = m.candidate_ids[i];
    else
      w.candidate_ids().clear();
    w.probs().assign(s.probs.data(), s.probs.data() + s.probs.size());
    w.entropy(s.entropy);
    w.state().assign(s.state.data(), s.state.data() + s.state.size());
    w.action(s.action);
  }
  out->path() = m.path_ids;
  out->start_heading(t.start_heading);
  out->stopped(t.stopped);
  out->object_dim(static_cast<uint32_t>(t.objects.cols()));
  out->obj_ids().assign(t.obj_ids.begin(), t.obj_ids.end());
  out->objects().assign(t.objects.data(), t.objects.data() + t.objects.size());
  out->ground_probs().assign(t.ground_probs.data(), t.ground_probs.data() + t.ground_probs.size());
  out->pred_obj_id(t.pred_obj_id);
  out->sent_ns(m.sent_ns);
}

Result<TrajectoryMsg> FromWire(const wire::Trajectory& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Trajectory"));
  const std::string who = "Trajectory from '" + w.agent_id() + "' episode " + std::to_string(w.episode_uid());
  auto bad = [&](const std::string& what) { return Status::Error(who + ": " + what); };
  if (w.agent_id().empty()) return bad("empty agent_id");
  if (w.instr_id().empty()) return bad("empty instr_id");
  const Result<Task> dataset = ParseTask(w.dataset());
  if (!dataset.ok()) return bad("dataset: " + dataset.message());
  if (w.steps().empty()) return bad("no steps");
  if (w.steps().size() > kMaxSteps) return bad(std::to_string(w.steps().size()) + " steps (max 1024)");
  if (w.tokens().empty() || w.tokens().size() > kMaxTokens) return bad("bad token count");
  for (int32_t tok : w.tokens())
    if (tok < 0) return bad("negative token id");
  if (w.path().empty()) return bad("empty path");
  if (!std::isfinite(w.start_heading())) return bad("non-finite start heading");
  TrajectoryMsg m;
  m.agent_id = w.agent_id();
  m.model_id = w.model_id();
  m.episode_uid = w.episode_uid();
  m.episode_index = w.episode_index();
  m.dataset = *dataset;
  m.instruction = w.instruction();
  m.path_ids = w.path();
  m.sent_ns = w.sent_ns();
  Trajectory& t = m.traj;
  t.instr_id = w.instr_id();
  t.scan = w.scan();
  t.policy_version = w.policy_version();
  t.tokens.assign(w.tokens().begin(), w.tokens().end());
  t.stopped = w.stopped();
  t.start_heading = w.start_heading();
  t.steps.resize(w.steps().size());
  m.candidate_ids.resize(w.steps().size());
  size_t state_dim = w.steps()[0].state().size();
  for (size_t i = 0; i < w.steps().size(); ++i) {
    const wire::Step& ws = w.steps()[i];
    const std::string step = "step " + std::to_string(i) + ": ";
    const size_t k = ws.num_candidates(), f = ws.feature_dim();
    if (k == 0 || k > kMaxCandidates) return bad(step + "candidate count " + std::to_string(k));
    if (f == 0 || f > kMaxDim) return bad(step + "feature dim " + std::to_string(f));
    if (ws.features().size() != k * f) return bad(step + "features are not K×F");
    if (ws.probs().size() != k)
      return bad(step + "π has " + std::to_string(ws.probs().size()) + " entries, not K");
    if (!ws.candidate_ids().empty() && ws.candidate_ids().size() != k)
      return bad(step + "candidate ids are not K");
    if (ws.action() < 0 || static_cast<size_t>(ws.action()) >= k) return bad(step + "action out of range");
    if (ws.state().size() != state_dim || state_dim == 0 || state_dim > kMaxDim)
      return bad(step + "state size");
    if (!AllFinite(ws.features()) || !AllFinite(ws.probs()) || !AllFinite(ws.state()) ||
        !std::isfinite(ws.entropy()))
      return bad(step + "non-finite values");
    StepRecord& s = t.steps[i];
    s.features = Eigen::Map<const RowMatrixXf>(ws.features().data(), static_cast<Eigen::Index>(k),
                                               static_cast<Eigen::Index>(f));
    s.probs = Eigen::Map<const Eigen::VectorXf>(ws.probs().data(), static_cast<Eigen::Index>(k));
    s.state = Eigen::Map<const Eigen::VectorXf>(ws.state().data(), static_cast<Eigen::Index>(state_dim));
    s.entropy = ws.entropy();
    s.action = ws.action();
    s.cand_vp.assign(k, -1);  // graph indices are local to the agent; ids travel instead
    m.candidate_ids[i] = ws.candidate_ids();
  }
  const size_t od = w.object_dim(), no = w.obj_ids().size();
  if (w.objects().size() != no * od) return bad("objects are not N×object_dim");
  if (!w.ground_probs().empty() && w.ground_probs().size() != no) return bad("grounding π is not N");
  if (od > kMaxDim || !AllFinite(w.objects()) || !AllFinite(w.ground_probs()))
    return bad("bad object features");
  t.obj_ids.assign(w.obj_ids().begin(), w.obj_ids().end());
  t.objects = Eigen::Map<const RowMatrixXf>(w.objects().data(), static_cast<Eigen::Index>(no),
                                            static_cast<Eigen::Index>(od));
  t.ground_probs = Eigen::Map<const Eigen::VectorXf>(w.ground_probs().data(),
                                                     static_cast<Eigen::Index>(w.ground_probs().size()));
  t.pred_obj_id = w.pred_obj_id();
  t.path.assign(w.path().size(), -1);
  return m;
}

void ToWire(const LabelRequestMsg& m, wire::LabelRequest* out) {
  out->schema_version(kWireSchemaVersion);
  out->learner_id(m.learner_id);
  out->slot(m.slot);
  out->agent_id(m.agent_id);
  out->episode_uid(m.episode_uid);
  out->open(m.open);
  out->closed_by(m.closed_by);
  out->learner_epoch(m.learner_epoch);
  out->dataset(TaskName(m.dataset));
  out->instr_id(m.instr_id);
  out->scan(m.scan);
  out->instruction(m.instruction);
  out->path() = m.path_ids;
  out->start_heading(m.start_heading);
  out->step_confidence() = m.step_confidence;
  out->mean_entropy(m.mean_entropy);
  out->pred_obj_id(m.pred_obj_id);
  out->policy_version(m.policy_version);
  out->requested_unix_ms(m.requested_unix_ms);
}

Result<LabelRequestMsg> FromWire(const wire::LabelRequest& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "LabelRequest"));
  const std::string who =
      "LabelRequest for '" + w.agent_id() + "' episode " + std::to_string(w.episode_uid());
  if (w.agent_id().empty()) return Status::Error(who + ": empty agent_id");
  if (w.learner_id().empty()) return Status::Error(who + ": empty learner_id");
  LabelRequestMsg m;
  KeyFromWire(w, &m);
  m.agent_id = w.agent_id();
  m.episode_uid = w.episode_uid();
  m.open = w.open();
  m.closed_by = w.closed_by();
  m.learner_epoch = w.learner_epoch();
  if (!m.open) return m;  // a closing notice carries only the key and the episode
  if (w.instr_id().empty()) return Status::Error(who + ": empty instr_id");
  if (w.path().empty()) return Status::Error(who + ": empty path");
  if (w.path().size() > kMaxSteps + 1 || w.step_confidence().size() > kMaxSteps)
    return Status::Error(who + ": too many steps");
  if (!AllFinite(w.step_confidence()) || !std::isfinite(w.mean_entropy()) ||
      !std::isfinite(w.start_heading()))
    return Status::Error(who + ": non-finite values");
  const Result<Task> dataset = ParseTask(w.dataset());
  if (!dataset.ok()) return Status::Error(who + ": dataset: " + dataset.message());
  m.dataset = *dataset;
  m.instr_id = w.instr_id();
  m.scan = w.scan();
  m.instruction = w.instruction();
  m.path_ids = w.path();
  m.start_heading = w.start_heading();
  m.step_confidence = w.step_confidence();
  m.mean_entropy = w.mean_entropy();
  m.pred_obj_id = w.pred_obj_id();
  m.policy_version = w.policy_version();
  m.requested_unix_ms = w.requested_unix_ms();
  return m;
}

void ToWire(const LabelMsg& m, wire::Label* out) {
  out->schema_version(kWireSchemaVersion);
  out->labeler_id(m.labeler_id);
  out->agent_id(m.agent_id);
  out->episode_uid(m.episode_uid);
  out->success(m.success);
  out->decided_unix_ms(m.decided_unix_ms);
}

Result<LabelMsg> FromWire(const wire::Label& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Label"));
  if (w.agent_id().empty() || w.labeler_id().empty())
    return Status::Error("Label for episode " + std::to_string(w.episode_uid()) +
                         ": empty agent_id or labeler_id");
  LabelMsg m;
  KeyFromWire(w, &m);
  m.agent_id = w.agent_id();
  m.episode_uid = w.episode_uid();
  m.success = w.success();
  m.decided_unix_ms = w.decided_unix_ms();
  return m;
}

void ToWire(const AckMsg& m, wire::EpisodeAck* out) {
  out->schema_version(kWireSchemaVersion);
  out->agent_id(m.agent_id);
  out->episode_uid(m.episode_uid);
  out->model_id(m.model_id);
  out->weights_version(m.weights_version);
  out->updated(m.updated);
  out->route(static_cast<uint8_t>(m.route));
  out->pending(m.pending);
  out->duplicate(m.duplicate);
  out->learner_id(m.learner_id);
  out->learner_epoch(m.learner_epoch);
}

Result<AckMsg> FromWire(const wire::EpisodeAck& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "EpisodeAck"));
  if (w.route() > 2) return Status::Error("EpisodeAck: unknown route " + std::to_string(w.route()));
  AckMsg m;
  KeyFromWire(w, &m);
  m.episode_uid = w.episode_uid();
  m.model_id = w.model_id();
  m.weights_version = w.weights_version();
  m.updated = w.updated();
  m.route = static_cast<AckRoute>(w.route());
  m.pending = w.pending();
  m.duplicate = w.duplicate();
  m.learner_id = w.learner_id();
  m.learner_epoch = w.learner_epoch();
  return m;
}

void ToWire(const LabelAckMsg& m, wire::LabelAck* out) {
  out->schema_version(kWireSchemaVersion);
  out->labeler_id(m.labeler_id);
  out->agent_id(m.agent_id);
  out->episode_uid(m.episode_uid);
  out->outcome(static_cast<uint8_t>(m.outcome));
  out->learner_id(m.learner_id);
  out->learner_epoch(m.learner_epoch);
}

Result<LabelAckMsg> FromWire(const wire::LabelAck& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "LabelAck"));
  if (w.labeler_id().empty() || w.agent_id().empty())
    return Status::Error("LabelAck for episode " + std::to_string(w.episode_uid()) +
                         ": empty labeler_id or agent_id");
  if (w.outcome() > 3) return Status::Error("LabelAck: unknown outcome " + std::to_string(w.outcome()));
  LabelAckMsg m;
  KeyFromWire(w, &m);
  m.agent_id = w.agent_id();
  m.episode_uid = w.episode_uid();
  m.outcome = static_cast<LabelOutcome>(w.outcome());
  m.learner_id = w.learner_id();
  m.learner_epoch = w.learner_epoch();
  return m;
}

void ToWire(const StatusMsg& m, wire::Status* out) {
  out->schema_version(kWireSchemaVersion);
  out->id(m.id);
  out->instance(m.instance);
  out->role(m.role);
  out->health(m.health);
  out->detail(m.detail);
  out->model_id(m.model_id);
  out->model_version(m.model_version);
  out->counters().resize(m.counters.size());
  for (size_t i = 0; i < m.counters.size(); ++i) {
    out->counters()[i].name(m.counters[i].first);
    out->counters()[i].value(m.counters[i].second);
  }
  out->unix_ms(m.unix_ms);
}

Result<StatusMsg> FromWire(const wire::Status& w) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Status"));
  if (w.id().empty()) return Status::Error("Status: empty id");
  StatusMsg m;
  KeyFromWire(w, &m);
  m.instance = w.instance();
  m.role = w.role();
  m.health = w.health();
  m.detail = w.detail();
  m.model_id = w.model_id();
  m.model_version = w.model_version();
  for (const auto& c : w.counters()) m.counters.emplace_back(c.name(), c.value());
  m.unix_ms = w.unix_ms();
  return m;
}

std::optional<TrajectoryMsg> RejectedIdentity(const wire::Trajectory& w) {
  if (!CheckSchema(w.schema_version(), "Trajectory").ok() || w.agent_id().empty()) return std::nullopt;
  TrajectoryMsg m;
  m.agent_id = w.agent_id();
  m.model_id = w.model_id();
  m.episode_uid = w.episode_uid();
  m.episode_index = w.episode_index();
  m.traj.instr_id = w.instr_id();
  return m;
}

void KeyFromWire(const wire::Trajectory& w, TrajectoryMsg* m) { m->agent_id = w.agent_id(); }
void KeyFromWire(const wire::LabelRequest& w, LabelRequestMsg* m) {
  m->learner_id = w.learner_id();
  m->slot = w.slot();
}
void KeyFromWire(const wire::Label& w, LabelMsg* m) { m->labeler_id = w.labeler_id(); }
void KeyFromWire(const wire::Weights& w, WeightsMsg* m) { m->model_id = w.model_id(); }
void KeyFromWire(const wire::EpisodeAck& w, AckMsg* m) { m->agent_id = w.agent_id(); }
void KeyFromWire(const wire::Status& w, StatusMsg* m) { m->id = w.id(); }
void KeyFromWire(const wire::LabelAck& w, LabelAckMsg* m) { m->labeler_id = w.labeler_id(); }

}  // namespace atena::dds
