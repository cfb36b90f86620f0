#include "learner/learner_state.h"

#include <chrono>
#include <cmath>
#include <cstring>

#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "proto/learner_state.pb.h"

namespace atena {

namespace {

uint64_t StateChecksum(proto::LearnerState s) {
  s.set_checksum(0);
  std::string bytes;
  s.SerializeToString(&bytes);
  return Checksum64(bytes.data(), bytes.size());
}

}  // namespace

Status SaveLearnerState(const std::string& path, const LearnerCore& core, const Tokenizer& tokenizer,
                        const CheckpointMeta& meta, const std::string& learner_id,
                        const std::string& model_id, long episodes_routed) {
  ATENA_ASSIGN_OR_RETURN_WITH(auto policy, EncodeCheckpoint(core.policy(), tokenizer, meta), path);
  proto::LearnerState s;
  s.set_format_version(kLearnerStateFormatVersion);
  s.set_learner_id(learner_id);
  s.set_method(adapt::MethodName(core.method()));
  s.set_model_id(model_id);
  s.set_weights_version(core.version());
  s.set_episodes_routed(episodes_routed);
  s.set_policy(std::move(policy));
  if (const model::ParamSet<float>* mp = core.method_params()) {
    for (int i = 0; i < mp->size(); ++i) {
      const auto& p = mp->at(i);
      auto* t = s.add_method_state();
      t->set_name(p.name);
      t->set_rows(static_cast<int>(p.value.rows()));
      t->set_cols(static_cast<int>(p.value.cols()));
      t->mutable_data()->Add(p.value.data(), p.value.data() + p.value.size());
    }
  }
  s.set_saved_unix_ms(static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                std::chrono::system_clock::now().time_since_epoch())
                                                .count()));
  s.set_checksum(StateChecksum(s));
  std::string bytes;
  if (!s.SerializeToString(&bytes)) return Status::Internal(path + ": learner state serialization failed");
  return WriteFileAtomically(path, bytes);
}

Result<LearnerState> LoadLearnerState(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto bytes, ReadTextFile(path));
  proto::LearnerState s;
  if (!s.ParseFromString(bytes))
    return Status::Corruption(path + ": not a learner state file (protobuf parse failed; truncated?)");
  if (s.format_version() != kLearnerStateFormatVersion)
    return Status::Corruption(path + ": learner state format version " + std::to_string(s.format_version()) +
                              ", this build reads version " + std::to_string(kLearnerStateFormatVersion));
  if (StateChecksum(s) != s.checksum())
    return Status::Corruption(path + ": checksum mismatch (file corrupted)");
  ATENA_ASSIGN_OR_RETURN(auto policy, DecodeCheckpoint(s.policy(), path + ": policy"));
  LearnerState out;
  out.learner_id = s.learner_id();
  out.method = s.method();
  out.model_id = s.model_id();
  out.weights_version = s.weights_version();
  out.episodes_routed = s.episodes_routed();
  if (out.episodes_routed < 0) return Status::Corruption(path + ": negative episode count");
  out.policy = std::move(policy);
  for (const auto& t : s.method_state()) {
    if (t.rows() < 0 || t.cols() < 0 || static_cast<int64_t>(t.data_size()) != int64_t(t.rows()) * t.cols())
      return Status::Corruption(path + ": method tensor " + t.name() + " has " +
                                std::to_string(t.data_size()) + " values for shape " +
                                std::to_string(t.rows()) + "x" + std::to_string(t.cols()));
    model::Mat<float> m(t.rows(), t.cols());
    std::memcpy(m.data(), t.data().data(), sizeof(float) * t.data_size());
    if (!std::isfinite((m.array() * 0.0f).sum()))
      return Status::Corruption(path + ": method tensor " + t.name() + " holds a non-finite value");
    out.method_state.emplace_back(t.name(), std::move(m));
  }
  return out;
}

Status CheckStateFits(const LearnerState& state, const std::string& path, const LoadedPolicy& base,
                      const std::string& base_path, adapt::Method method) {
  ATENA_RETURN_IF_ERROR(CheckSameModel(state.policy.policy->config(), path, base.policy->config(),
                                       "--checkpoint " + base_path));
  if (state.policy.tokenizer.words() != base.tokenizer.words())
    return Status::FailedPrecondition(path + " holds a different model than --checkpoint " + base_path +
                                      ": the vocabularies differ");
  if (state.method != adapt::MethodName(method))
    return Status::FailedPrecondition(path + " was written by a learner running method " + state.method +
                                      ", this one runs " + adapt::MethodName(method));
  return Status::Ok();
}

Status RestoreMethodState(const LearnerState& state, model::ParamSet<float>* params) {
  if (state.method_state.empty()) return Status::Ok();
  if (params == nullptr || params->size() != static_cast<int>(state.method_state.size()))
    return Status::FailedPrecondition("learner state: holds " + std::to_string(state.method_state.size()) +
                                      " method tensors, the method has " +
                                      std::to_string(params ? params->size() : 0));
  for (const auto& [name, value] : state.method_state) {
    const auto* p = params->Find(name);
    if (p == nullptr) return Status::FailedPrecondition("learner state: unknown method tensor " + name);
    if (p->value.rows() != value.rows() || p->value.cols() != value.cols())
      return Status::FailedPrecondition("learner state: method tensor " + name + " has the wrong shape");
  }
  for (const auto& [name, value] : state.method_state) params->Find(name)->value = value;
  return Status::Ok();
}

}  // namespace atena
