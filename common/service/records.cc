#include "common/service/records.h"

#include <cmath>

#include "proto/records.pb.h"

namespace atena {

namespace {

template <typename Repeated>
bool AllFinite(const Repeated& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// Caps that keep a corrupt record from making the reader allocate without bound (as the wire's).
constexpr int kMaxCandidates = 256;
constexpr int kMaxDim = 1 << 14;

}  // namespace

std::string EncodeTrajectory(const TrajectoryMsg& m) {
  const Trajectory& t = m.traj;
  proto::TrajectoryRecord r;
  r.set_agent_id(m.agent_id);
  r.set_model_id(m.model_id);
  r.set_episode_uid(m.episode_uid);
  r.set_episode_index(m.episode_index);
  r.set_dataset(TaskName(m.dataset));
  r.set_instruction(m.instruction);
  for (const auto& id : m.path_ids) r.add_path_ids(id);
  r.set_instr_id(t.instr_id);
  r.set_policy_version(t.policy_version);
  r.set_memory_version(t.memory_version);
  r.set_scan(t.scan);
  r.mutable_tokens()->Add(t.tokens.begin(), t.tokens.end());
  for (size_t i = 0; i < t.steps.size(); ++i) {
    const StepRecord& s = t.steps[i];
    proto::StepRecord* p = r.add_steps();
    p->set_num_candidates(static_cast<int>(s.features.rows()));
    p->set_feature_dim(static_cast<int>(s.features.cols()));
    p->mutable_features()->Add(s.features.data(), s.features.data() + s.features.size());
    p->mutable_cand_vp()->Add(s.cand_vp.begin(), s.cand_vp.end());
    if (i < m.candidate_ids.size())
      for (const auto& id : m.candidate_ids[i]) p->add_candidate_ids(id);
    p->mutable_probs()->Add(s.probs.data(), s.probs.data() + s.probs.size());
    p->set_entropy(s.entropy);
    p->mutable_state()->Add(s.state.data(), s.state.data() + s.state.size());
    p->set_action(s.action);
  }
  r.mutable_path()->Add(t.path.begin(), t.path.end());
  r.set_stopped(t.stopped);
  r.mutable_obj_ids()->Add(t.obj_ids.begin(), t.obj_ids.end());
  r.set_object_rows(static_cast<int>(t.objects.rows()));
  r.set_object_cols(static_cast<int>(t.objects.cols()));
  r.mutable_objects()->Add(t.objects.data(), t.objects.data() + t.objects.size());
  r.mutable_ground_probs()->Add(t.ground_probs.data(), t.ground_probs.data() + t.ground_probs.size());
  r.set_pred_obj_id(t.pred_obj_id);
  r.set_start_heading(t.start_heading);
  r.set_sent_ns(m.sent_ns);
  return r.SerializeAsString();
}

Result<TrajectoryMsg> DecodeTrajectory(std::string_view bytes) {
  proto::TrajectoryRecord r;
  if (!r.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Status::Corruption("trajectory record: not a TrajectoryRecord (" + std::to_string(bytes.size()) +
                              " bytes)");
  const std::string who =
      "trajectory record of '" + r.agent_id() + "' episode " + std::to_string(r.episode_uid());
  auto bad = [&](const std::string& what) { return Status::Corruption(who + ": " + what); };
  if (r.agent_id().empty()) return bad("empty agent_id");
  if (r.instr_id().empty()) return bad("empty instr_id");
  const Result<Task> task = ParseTask(r.dataset());
  if (!task.ok()) return bad("dataset: " + task.message());
  TrajectoryMsg m;
  m.agent_id = r.agent_id();
  m.model_id = r.model_id();
  m.episode_uid = r.episode_uid();
  m.episode_index = r.episode_index();
  m.dataset = *task;
  m.instruction = r.instruction();
  m.path_ids.assign(r.path_ids().begin(), r.path_ids().end());
  m.sent_ns = r.sent_ns();
  Trajectory& t = m.traj;
  t.instr_id = r.instr_id();
  t.policy_version = r.policy_version();
  t.memory_version = r.memory_version();
  t.scan = r.scan();
  t.tokens.assign(r.tokens().begin(), r.tokens().end());
  t.steps.resize(static_cast<size_t>(r.steps_size()));
  m.candidate_ids.resize(t.steps.size());
  for (int i = 0; i < r.steps_size(); ++i) {
    const proto::StepRecord& p = r.steps(i);
    const int k = p.num_candidates(), f = p.feature_dim();
    const std::string step = "step " + std::to_string(i) + ": ";
    if (k < 1 || k > kMaxCandidates || f < 0 || f > kMaxDim)
      return bad(step + "bad candidate count or feature dim");
    if (p.features_size() != k * f) return bad(step + "features are not K×F");
    if (p.probs_size() != k || p.cand_vp_size() != k) return bad(step + "probs or candidates are not K long");
    if (p.candidate_ids_size() != 0 && p.candidate_ids_size() != k)
      return bad(step + "candidate ids are not K long");
    if (p.action() < 0 || p.action() >= k) return bad(step + "action outside the candidates");
    if (p.state_size() > kMaxDim) return bad(step + "state too long");
    if (!AllFinite(p.features()) || !AllFinite(p.probs()) || !AllFinite(p.state()) ||
        !std::isfinite(p.entropy()))
      return bad(step + "non-finite values");
    StepRecord& s = t.steps[static_cast<size_t>(i)];
    s.features = Eigen::Map<const RowMatrixXf>(p.features().data(), k, f);
    s.cand_vp.assign(p.cand_vp().begin(), p.cand_vp().end());
    s.probs = Eigen::Map<const Eigen::VectorXf>(p.probs().data(), k);
    s.entropy = p.entropy();
    s.state = Eigen::Map<const Eigen::VectorXf>(p.state().data(), p.state_size());
    s.action = p.action();
    m.candidate_ids[static_cast<size_t>(i)].assign(p.candidate_ids().begin(), p.candidate_ids().end());
  }
  t.path.assign(r.path().begin(), r.path().end());
  t.stopped = r.stopped();
  t.obj_ids.assign(r.obj_ids().begin(), r.obj_ids().end());
  const int orow = r.object_rows(), ocol = r.object_cols();
  if (orow < 0 || ocol < 0 || ocol > kMaxDim || static_cast<int64_t>(orow) * ocol != r.objects_size())
    return bad("objects are not rows×cols");
  if (r.ground_probs_size() != 0 && r.ground_probs_size() != orow)
    return bad("ground probs are not one per object");
  if (!AllFinite(r.objects()) || !AllFinite(r.ground_probs())) return bad("non-finite object values");
  t.objects = Eigen::Map<const RowMatrixXf>(r.objects().data(), orow, ocol);
  t.ground_probs = Eigen::Map<const Eigen::VectorXf>(r.ground_probs().data(), r.ground_probs_size());
  t.pred_obj_id = r.pred_obj_id();
  if (!std::isfinite(r.start_heading())) return bad("non-finite start heading");
  t.start_heading = r.start_heading();
  return m;
}

std::string EncodeLabel(const LabelMsg& m) {
  proto::LabelRecord r;
  r.set_agent_id(m.agent_id);
  r.set_episode_uid(m.episode_uid);
  r.set_success(m.success);
  r.set_labeler_id(m.labeler_id);
  r.set_decided_unix_ms(m.decided_unix_ms);
  return r.SerializeAsString();
}

Result<LabelMsg> DecodeLabel(std::string_view bytes) {
  proto::LabelRecord r;
  if (!r.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Status::Corruption("label record: not a LabelRecord (" + std::to_string(bytes.size()) + " bytes)");
  if (r.agent_id().empty()) return Status::Corruption("label record: empty agent_id");
  LabelMsg m;
  m.agent_id = r.agent_id();
  m.episode_uid = r.episode_uid();
  m.success = r.success();
  m.labeler_id = r.labeler_id();
  m.decided_unix_ms = r.decided_unix_ms();
  return m;
}

}  // namespace atena
