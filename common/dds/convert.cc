#include "common/dds/convert.h"

#include <cmath>
#include <utility>

#include "common/core/utf8.h"
#include "common/memory/memory_codec.h"

namespace atena::dds {

namespace {

// Caps that keep a hostile or corrupt sample from making the receiver allocate without bound.
constexpr size_t kMaxSteps = 1024;
constexpr size_t kMaxCandidates = 256;
constexpr size_t kMaxDim = 1 << 14;
constexpr size_t kMaxTokens = 4096;
constexpr size_t kMaxObjects = 4096;
constexpr size_t kMaxCounters = 1024;
// Ids, names and short texts; an instruction; a Status detail.
constexpr size_t kMaxId = 256;
constexpr size_t kMaxText = 16 << 10;
constexpr size_t kMaxDetail = 4 << 10;
// A house memory state: the sample's own decode limit (WireOf<HouseMemoryMsg>).
constexpr size_t kMaxMemoryState = WireOf<HouseMemoryMsg>::PubSub::kMaxSerializedBytes;

bool AllFinite(const std::vector<float>& v) {
  float acc = 0;
  for (float x : v) acc += x * 0.0f;  // NaN unless every x is finite
  return std::isfinite(acc);
}

// Names the first problem of a sample and, for the reader's counters, its kind.
class Refusal {
 public:
  Refusal(Reject* why, std::string who) : why_(why), who_(std::move(who)) {}
  Status operator()(Reject r, const std::string& what) const {
    if (why_ != nullptr) *why_ = r;
    return Status::Corruption(who_ + ": " + what);
  }
  // Empty when `s` is a well-formed string of at most `max` bytes (and not empty if `required`).
  Status Text(const std::string& s, const char* field, size_t max, bool required = false) const {
    if (required && s.empty()) return (*this)(Reject::kMissingField, std::string("empty ") + field);
    if (s.size() > max)
      return (*this)(Reject::kTooLarge, std::string(field) + " of " + std::to_string(s.size()) +
                                            " bytes (max " + std::to_string(max) + ")");
    if (!IsValidUtf8(s)) return (*this)(Reject::kBadUtf8, std::string(field) + " is not UTF-8");
    return Status::Ok();
  }
  Status Texts(const std::vector<std::string>& v, const char* field, size_t max_count) const {
    if (v.size() > max_count)
      return (*this)(Reject::kTooLarge,
                     std::to_string(v.size()) + " " + field + " (max " + std::to_string(max_count) + ")");
    for (const auto& s : v) ATENA_RETURN_IF_ERROR(Text(s, field, kMaxId));
    return Status::Ok();
  }

 private:
  Reject* why_;
  std::string who_;
};

Status CheckSchema(uint32_t v, const char* type, Reject* why) {
  if (v == kWireSchemaVersion) return Status::Ok();
  if (why != nullptr) *why = Reject::kSchemaVersion;
  return Status::FailedPrecondition(std::string(type) + ": unknown schema version " + std::to_string(v) +
                                    " (this build speaks " + std::to_string(kWireSchemaVersion) + ")");
}

// The id in a message's name, printable whatever its bytes are (the log line must stay valid).
std::string Printable(const std::string& s) {
  if (s.size() <= 64 && IsValidUtf8(s)) return s;
  std::string out;
  for (char c : s.substr(0, 64)) out += (static_cast<unsigned char>(c) < 0x80 && c >= 0x20) ? c : '?';
  return out + (s.size() > 64 ? "…" : "");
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
  out->memory_version(t.memory_version);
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

Result<TrajectoryMsg> FromWire(const wire::Trajectory& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Trajectory", why));
  const Refusal bad(
      why, "Trajectory from '" + Printable(w.agent_id()) + "' episode " + std::to_string(w.episode_uid()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.agent_id(), "agent_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.instr_id(), "instr_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.model_id(), "model_id", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.scan(), "scan", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.instruction(), "instruction", kMaxText));
  ATENA_RETURN_IF_ERROR(bad.Text(w.dataset(), "dataset", kMaxId));
  const Result<Task> dataset = ParseTask(w.dataset());
  if (!dataset.ok()) return bad(Reject::kBadValue, "dataset: " + dataset.message());
  if (w.steps().empty()) return bad(Reject::kMissingField, "no steps");
  if (w.steps().size() > kMaxSteps)
    return bad(Reject::kTooLarge, std::to_string(w.steps().size()) + " steps (max 1024)");
  if (w.tokens().empty()) return bad(Reject::kMissingField, "no tokens");
  if (w.tokens().size() > kMaxTokens)
    return bad(Reject::kTooLarge, std::to_string(w.tokens().size()) + " tokens");
  for (int32_t tok : w.tokens())
    if (tok < 0) return bad(Reject::kBadValue, "negative token id");
  if (w.path().empty()) return bad(Reject::kMissingField, "empty path");
  ATENA_RETURN_IF_ERROR(bad.Texts(w.path(), "path viewpoints", kMaxSteps + 1));
  if (!std::isfinite(w.start_heading())) return bad(Reject::kNonFinite, "non-finite start heading");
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
  t.memory_version = w.memory_version();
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
    if (k == 0) return bad(Reject::kMissingField, step + "no candidates");
    if (k > kMaxCandidates) return bad(Reject::kTooLarge, step + "candidate count " + std::to_string(k));
    if (f == 0) return bad(Reject::kMissingField, step + "feature dim 0");
    if (f > kMaxDim) return bad(Reject::kTooLarge, step + "feature dim " + std::to_string(f));
    if (ws.features().size() != k * f) return bad(Reject::kSizeMismatch, step + "features are not K×F");
    if (ws.probs().size() != k)
      return bad(Reject::kSizeMismatch,
                 step + "π has " + std::to_string(ws.probs().size()) + " entries, not K");
    if (!ws.candidate_ids().empty() && ws.candidate_ids().size() != k)
      return bad(Reject::kSizeMismatch, step + "candidate ids are not K");
    ATENA_RETURN_IF_ERROR(bad.Texts(ws.candidate_ids(), "candidate ids", kMaxCandidates));
    if (ws.action() < 0 || static_cast<size_t>(ws.action()) >= k)
      return bad(Reject::kBadValue, step + "action out of range");
    if (state_dim == 0) return bad(Reject::kMissingField, step + "empty state");
    if (state_dim > kMaxDim) return bad(Reject::kTooLarge, step + "state size " + std::to_string(state_dim));
    if (ws.state().size() != state_dim)
      return bad(Reject::kSizeMismatch, step + "state size differs from step 0");
    if (!AllFinite(ws.features()) || !AllFinite(ws.probs()) || !AllFinite(ws.state()) ||
        !std::isfinite(ws.entropy()))
      return bad(Reject::kNonFinite, step + "non-finite values");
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
  if (no > kMaxObjects || od > kMaxDim) return bad(Reject::kTooLarge, "object features");
  if (w.objects().size() != no * od) return bad(Reject::kSizeMismatch, "objects are not N×object_dim");
  if (!w.ground_probs().empty() && w.ground_probs().size() != no)
    return bad(Reject::kSizeMismatch, "grounding π is not N");
  if (!AllFinite(w.objects()) || !AllFinite(w.ground_probs()))
    return bad(Reject::kNonFinite, "object features");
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

Result<LabelRequestMsg> FromWire(const wire::LabelRequest& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "LabelRequest", why));
  const Refusal bad(
      why, "LabelRequest for '" + Printable(w.agent_id()) + "' episode " + std::to_string(w.episode_uid()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.agent_id(), "agent_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.learner_id(), "learner_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.closed_by(), "closed_by", kMaxId));
  LabelRequestMsg m;
  KeyFromWire(w, &m);
  m.agent_id = w.agent_id();
  m.episode_uid = w.episode_uid();
  m.open = w.open();
  m.closed_by = w.closed_by();
  m.learner_epoch = w.learner_epoch();
  if (!m.open) return m;  // a closing notice carries only the key and the episode
  ATENA_RETURN_IF_ERROR(bad.Text(w.instr_id(), "instr_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.scan(), "scan", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.instruction(), "instruction", kMaxText));
  if (w.path().empty()) return bad(Reject::kMissingField, "empty path");
  ATENA_RETURN_IF_ERROR(bad.Texts(w.path(), "path viewpoints", kMaxSteps + 1));
  if (w.step_confidence().size() > kMaxSteps) return bad(Reject::kTooLarge, "too many steps");
  if (!AllFinite(w.step_confidence()) || !std::isfinite(w.mean_entropy()) ||
      !std::isfinite(w.start_heading()))
    return bad(Reject::kNonFinite, "non-finite values");
  ATENA_RETURN_IF_ERROR(bad.Text(w.dataset(), "dataset", kMaxId));
  const Result<Task> dataset = ParseTask(w.dataset());
  if (!dataset.ok()) return bad(Reject::kBadValue, "dataset: " + dataset.message());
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

Result<LabelMsg> FromWire(const wire::Label& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Label", why));
  const Refusal bad(
      why, "Label from '" + Printable(w.labeler_id()) + "' for episode " + std::to_string(w.episode_uid()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.labeler_id(), "labeler_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.agent_id(), "agent_id", kMaxId, true));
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

Result<AckMsg> FromWire(const wire::EpisodeAck& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "EpisodeAck", why));
  const Refusal bad(
      why, "EpisodeAck for '" + Printable(w.agent_id()) + "' episode " + std::to_string(w.episode_uid()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.agent_id(), "agent_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.model_id(), "model_id", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.learner_id(), "learner_id", kMaxId));
  if (w.route() > 2) return bad(Reject::kBadValue, "unknown route " + std::to_string(w.route()));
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

Result<LabelAckMsg> FromWire(const wire::LabelAck& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "LabelAck", why));
  const Refusal bad(
      why, "LabelAck for '" + Printable(w.labeler_id()) + "' episode " + std::to_string(w.episode_uid()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.labeler_id(), "labeler_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.agent_id(), "agent_id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.learner_id(), "learner_id", kMaxId));
  if (w.outcome() > 3) return bad(Reject::kBadValue, "unknown outcome " + std::to_string(w.outcome()));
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

Result<StatusMsg> FromWire(const wire::Status& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "Status", why));
  const Refusal bad(why, "Status of '" + Printable(w.id()) + "'");
  ATENA_RETURN_IF_ERROR(bad.Text(w.id(), "id", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.role(), "role", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.health(), "health", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.model_id(), "model_id", kMaxId));
  ATENA_RETURN_IF_ERROR(bad.Text(w.detail(), "detail", kMaxDetail));
  if (w.counters().size() > kMaxCounters)
    return bad(Reject::kTooLarge, std::to_string(w.counters().size()) + " counters (max 1024)");
  for (const auto& c : w.counters()) {
    ATENA_RETURN_IF_ERROR(bad.Text(c.name(), "counter name", kMaxId));
    if (!std::isfinite(c.value())) return bad(Reject::kNonFinite, "counter " + Printable(c.name()));
  }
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

void ToWire(const HouseMemoryMsg& m, wire::HouseMemory* out) {
  out->schema_version(kWireSchemaVersion);
  out->scan(m.scan);
  out->writer_id(m.writer_id);
  out->version(m.version);
  out->state().assign(m.state.begin(), m.state.end());
}

Result<HouseMemoryMsg> FromWire(const wire::HouseMemory& w, Reject* why) {
  ATENA_RETURN_IF_ERROR(CheckSchema(w.schema_version(), "HouseMemory", why));
  const Refusal bad(why, "HouseMemory of '" + Printable(w.scan()) + "' from '" + Printable(w.writer_id()) +
                             "' version " + std::to_string(w.version()));
  ATENA_RETURN_IF_ERROR(bad.Text(w.scan(), "scan", kMaxId, true));
  ATENA_RETURN_IF_ERROR(bad.Text(w.writer_id(), "writer_id", kMaxId, true));
  if (w.state().empty()) return bad(Reject::kMissingField, "empty state");
  if (w.state().size() > kMaxMemoryState)
    return bad(Reject::kTooLarge, "state of " + std::to_string(w.state().size()) + " bytes (max " +
                                      std::to_string(kMaxMemoryState) + ")");
  const std::string_view bytes(reinterpret_cast<const char*>(w.state().data()), w.state().size());
  // The codec's refusals (truncated, a count over its bound, unsorted lists, non-finite positions,
  // trailing bytes, ...) are all "a state this build cannot take".
  const Result<memory::BuildingMemory> state = memory::DecodeBuildingMemory(bytes, memory::MemoryBounds{});
  if (!state.ok()) return bad(Reject::kBadValue, "state: " + state.message());
  if (state->scan() != w.scan())
    return bad(Reject::kBadValue, "state is of building '" + Printable(state->scan()) + "', not the key's");
  if (state->version() != w.version())
    return bad(Reject::kBadValue, "state has version " + std::to_string(state->version()) + ", the sample " +
                                      std::to_string(w.version()));
  HouseMemoryMsg m;
  KeyFromWire(w, &m);
  m.version = w.version();
  m.state.assign(bytes);
  return m;
}

std::optional<TrajectoryMsg> RejectedIdentity(const wire::Trajectory& w) {
  if (!CheckSchema(w.schema_version(), "Trajectory", nullptr).ok() || w.agent_id().empty() ||
      w.agent_id().size() > kMaxId || !IsValidUtf8(w.agent_id()) || w.model_id().size() > kMaxId ||
      !IsValidUtf8(w.model_id()) || w.instr_id().size() > kMaxId || !IsValidUtf8(w.instr_id()))
    return std::nullopt;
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
void KeyFromWire(const wire::HouseMemory& w, HouseMemoryMsg* m) {
  m->scan = w.scan();
  m->writer_id = w.writer_id();
}

}  // namespace atena::dds
