// Saving and loading policy checkpoints (common/proto/checkpoint.proto). A file whose format
// version, checksum, tensor set or shapes do not match is refused with a clear error: never
// garbage weights. A checkpoint may also carry a trained self-prediction head (atena-train-head);
// one without it is the same file, byte for byte, as before heads could be stored.
#pragma once

#include <memory>
#include <string>

#include "common/adapt/self_head.h"
#include "common/core/status.h"
#include "common/data/candidate_input.h"
#include "common/model/policy.h"
#include "common/model/tokenizer.h"

namespace atena {

namespace proto {
class Checkpoint;
}

inline constexpr uint32_t kCheckpointFormatVersion = 1;

struct CheckpointMeta {
  int visual_dim = 32;
  std::string task = "r2r";
  std::string notes;
  CandidateInput input = CandidateInput::kObjects;
  int image_dim = 0;  // the feature file's D when `input` uses images
  // The house-memory layout its rows end with (0: none): it must be run with a memory, and a
  // policy without one must not be.
  uint32_t memory_version = 0;
};

struct LoadedPolicy {
  std::unique_ptr<model::Policy<float>> policy;
  Tokenizer tokenizer;
  CheckpointMeta meta;
  // The stored self-prediction head at the policy's width, or null when the file has none.
  std::unique_ptr<adapt::SelfHead<float>> self_head;
  // What adapt::MakeAdapter and LearnerCore::Create take: the head's tensors, or null.
  const model::ParamSet<float>* self_head_params() const {
    return self_head ? &self_head->params() : nullptr;
  }
};

// Written atomically (temp file, fsync, rename): a crash leaves the old file or the new one.
// `self_head`: stored beside the policy when given; it must hold exactly the tensors of a
// SelfHead<float> of the policy's width (InvalidArgument naming the first one that does not).
Status SaveCheckpoint(const std::string& path, const model::Policy<float>& policy, const Tokenizer& tokenizer,
                      const CheckpointMeta& meta, const model::ParamSet<float>* self_head = nullptr);
// Errors besides the policy's: a stored self head whose tensors are not those of a SelfHead<float>
// of the policy's width (a missing, extra or duplicate tensor, a wrong shape, a non-finite value)
// is Corruption naming the tensor.
Result<LoadedPolicy> LoadCheckpoint(const std::string& path);
// Loads into an existing policy, which must have the same configuration (CheckSameModel), e.g. to
// reset to the source weights. Changes nothing on error. A stored self head is not read.
Status LoadCheckpointInto(const std::string& path, model::Policy<float>* policy);

// The checkpoint format as bytes (for files that embed a policy, such as the learner's state).
// `name` is what decoding errors call the bytes.
Result<std::string> EncodeCheckpoint(const model::Policy<float>& policy, const Tokenizer& tokenizer,
                                     const CheckpointMeta& meta,
                                     const model::ParamSet<float>* self_head = nullptr);
Result<LoadedPolicy> DecodeCheckpoint(const std::string& bytes, const std::string& name);

// The format's checksum over a parsed file (what its `checksum` field must hold): for tests and
// tools that edit a file's fields and must keep it loadable.
uint64_t CheckpointChecksum(const proto::Checkpoint& c);

// The one "same model?" check: every field of the model configuration. The error
// (FailedPrecondition) names the first field that differs and both values.
Status CheckSameModel(const model::PolicyConfig& a, const std::string& a_name, const model::PolicyConfig& b,
                      const std::string& b_name);

}  // namespace atena
