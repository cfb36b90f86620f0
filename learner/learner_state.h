// The learner's resume state file: the adapted shared model, the Weights version it was
// published as, the feedback sampler's position and what the method learns besides the policy
// (ATENA's self-prediction head), as one typed protobuf message (learner/proto/learner_state.proto)
// with a format version and a checksum. Written atomically; a torn or foreign file is refused
// with a Corruption error, never half-loaded.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/adapt/adapter.h"
#include "common/checkpoint/checkpoint.h"
#include "common/core/status.h"
#include "common/nav/roles.h"

namespace atena {

inline constexpr uint32_t kLearnerStateFormatVersion = 1;

struct LearnerState {
  std::string learner_id;
  std::string method;  // adapt::MethodName
  std::string model_id;
  uint64_t weights_version = 0;
  long episodes_routed = 0;
  LoadedPolicy policy;
  std::vector<std::pair<std::string, model::Mat<float>>> method_state;
};

// Snapshot of `core` (the model `model_id`), with the base checkpoint's tokenizer and meta.
Status SaveLearnerState(const std::string& path, const LearnerCore& core, const Tokenizer& tokenizer,
                        const CheckpointMeta& meta, const std::string& learner_id,
                        const std::string& model_id, long episodes_routed);
// Errors: NotFound (no file), Corruption (torn, wrong format version, checksum, bad policy bytes).
Result<LearnerState> LoadLearnerState(const std::string& path);
// Whether `state` (read from `path`) can resume a learner of `method` started from `base`:
// the same model (every config field and the vocabulary) and the same method. FailedPrecondition
// naming what differs.
Status CheckStateFits(const LearnerState& state, const std::string& path, const LoadedPolicy& base,
                      const std::string& base_path, adapt::Method method);
// Copies `state.method_state` into `params` by name; all or nothing (unknown name or shape →
// FailedPrecondition). A state without method tensors leaves `params` as they are.
Status RestoreMethodState(const LearnerState& state, model::ParamSet<float>* params);

}  // namespace atena
