// Saving and loading policy checkpoints (common/proto/checkpoint.proto). A file whose format
// version, checksum, tensor set or shapes do not match is refused with a clear error: never
// garbage weights.
#pragma once

#include <memory>
#include <string>

#include "common/core/status.h"
#include "common/model/policy.h"
#include "common/model/tokenizer.h"

namespace atena {

inline constexpr uint32_t kCheckpointFormatVersion = 1;

struct CheckpointMeta {
  int visual_dim = 32;
  std::string task = "r2r";
  std::string notes;
};

struct LoadedPolicy {
  std::unique_ptr<model::Policy<float>> policy;
  Tokenizer tokenizer;
  CheckpointMeta meta;
};

// Written atomically (temp file, fsync, rename): a crash leaves the old file or the new one.
Status SaveCheckpoint(const std::string& path, const model::Policy<float>& policy, const Tokenizer& tokenizer,
                      const CheckpointMeta& meta);
Result<LoadedPolicy> LoadCheckpoint(const std::string& path);
// Loads into an existing policy, which must have the same configuration (CheckSameModel), e.g. to
// reset to the source weights. Changes nothing on error.
Status LoadCheckpointInto(const std::string& path, model::Policy<float>* policy);

// The checkpoint format as bytes (for files that embed a policy, such as the learner's state).
// `name` is what decoding errors call the bytes.
Result<std::string> EncodeCheckpoint(const model::Policy<float>& policy, const Tokenizer& tokenizer,
                                     const CheckpointMeta& meta);
Result<LoadedPolicy> DecodeCheckpoint(const std::string& bytes, const std::string& name);

// The one "same model?" check: every field of the model configuration. The error
// (FailedPrecondition) names the first field that differs and both values.
Status CheckSameModel(const model::PolicyConfig& a, const std::string& a_name, const model::PolicyConfig& b,
                      const std::string& b_name);

}  // namespace atena
