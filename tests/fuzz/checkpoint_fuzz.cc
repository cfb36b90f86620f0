// Policy checkpoints (common/checkpoint/checkpoint.h: DecodeCheckpoint, what LoadCheckpoint runs
// on a file's bytes) and the learner's state file that embeds one (learner/learner_state.h:
// LoadLearnerState, from a file).
//
// Input: the first byte chooses; the rest is the file.
//   bit 0  give the bytes a valid checksum first (when they parse as the protobuf), so the
//          decoder's later checks are reached; for a state file, its embedded policy's too
//   bit 1  a learner state file (else a checkpoint)
// Invariant checked: a checkpoint that decodes encodes again into one that decodes.
#include <string>

#include "common/checkpoint/checkpoint.h"
#include "common/core/hash.h"
#include "learner/learner_state.h"
#include "proto/checkpoint.pb.h"
#include "proto/learner_state.pb.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;

std::string FixCheckpoint(const std::string& bytes) {
  atena::proto::Checkpoint c;
  if (!c.ParseFromString(bytes)) return bytes;
  c.set_format_version(atena::kCheckpointFormatVersion);
  c.set_checksum(atena::CheckpointChecksum(c));
  return c.SerializeAsString();
}

std::string FixState(const std::string& bytes) {
  atena::proto::LearnerState s;
  if (!s.ParseFromString(bytes)) return bytes;
  s.set_policy(FixCheckpoint(s.policy()));
  s.set_checksum(0);
  const std::string body = s.SerializeAsString();
  s.set_checksum(atena::Checksum64(body.data(), body.size()));
  return s.SerializeAsString();
}

void CheckReencodes(const atena::LoadedPolicy& p) {
  auto bytes = atena::EncodeCheckpoint(*p.policy, p.tokenizer, p.meta, p.self_head_params());
  if (!bytes.ok()) Fail("a decoded checkpoint does not encode: " + bytes.message());
  auto again = atena::DecodeCheckpoint(*bytes, "re-encoded");
  if (!again.ok()) Fail("a re-encoded checkpoint does not decode: " + again.message());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static atena::fuzz::ScratchDir scratch("checkpoint");
  if (size < 1) return 0;
  const bool fix = data[0] & 1, state = data[0] & 2;
  std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (!state) {
    auto p = atena::DecodeCheckpoint(fix ? FixCheckpoint(bytes) : bytes, "fuzz.ckpt");
    if (!p.ok()) {
      if (p.message().empty()) Fail("a refusal without a reason");
      return 0;
    }
    CheckReencodes(*p);
    return 0;
  }
  const std::string path = (scratch.Fresh() / "learner.state").string();
  atena::fuzz::WriteBytes(path, fix ? FixState(bytes) : bytes);
  auto s = atena::LoadLearnerState(path);
  if (!s.ok()) {
    if (s.message().empty()) Fail("a refusal without a reason");
    return 0;
  }
  CheckReencodes(s->policy);
  return 0;
}
