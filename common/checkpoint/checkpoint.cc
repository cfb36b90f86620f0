#include "common/checkpoint/checkpoint.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <set>

#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "common/memory/memory_features.h"
#include "proto/checkpoint.pb.h"

namespace atena {

namespace {

// FNV-1a 64 over the fields in a fixed order (the format's checksum: changing it breaks every
// checkpoint already written).
struct Fnv {
  uint64_t h = 1469598103934665603ULL;
  void Bytes(const void* p, size_t n) { h = Fnv1a64(std::string_view(static_cast<const char*>(p), n), h); }
  void Str(const std::string& s) {
    const uint64_t n = s.size();
    Bytes(&n, sizeof n);
    Bytes(s.data(), s.size());
  }
  void Int(int64_t v) { Bytes(&v, sizeof v); }
};

void AddTensor(Fnv* f, const proto::Tensor& t) {
  f->Str(t.name());
  f->Str(t.group());
  f->Int(t.rows());
  f->Int(t.cols());
  f->Bytes(t.data().data(), sizeof(float) * t.data_size());
}

uint64_t Checksum(const proto::Checkpoint& c) {
  Fnv f;
  const auto& m = c.config();
  for (int64_t v : {int64_t(m.dim()), int64_t(m.num_heads()), int64_t(m.ffn_dim()), int64_t(m.num_layers()),
                    int64_t(m.vocab_size()), int64_t(m.max_tokens()), int64_t(m.candidate_dim()),
                    int64_t(m.object_dim()), int64_t(m.visual_dim()), int64_t(m.seed())})
    f.Int(v);
  // Only when not object bags: an objects checkpoint keeps the checksum it had before.
  if (!m.input().empty()) {
    f.Str(m.input());
    f.Int(m.image_dim());
  }
  // Likewise only with a memory block: files without one keep their checksums.
  if (m.memory_version() != 0) {
    f.Str("memory");
    f.Int(m.memory_version());
  }
  for (const auto& w : c.vocabulary()) f.Str(w);
  for (const auto& t : c.tensors()) AddTensor(&f, t);
  f.Str(c.task());
  // Only when present: a head-less file keeps the checksum it had before heads existed.
  if (c.self_head_size() > 0) {
    f.Str("self_head");
    f.Int(c.self_head_size());
    for (const auto& t : c.self_head()) AddTensor(&f, t);
  }
  return f.h;
}

std::string Shape(int64_t rows, int64_t cols) { return std::to_string(rows) + "x" + std::to_string(cols); }

// A head tensor as a file or a ParamSet holds it, so that one check serves saving and loading.
struct StoredTensor {
  std::string name;
  int64_t rows = 0, cols = 0, size = 0;
  const float* data = nullptr;
};
// A stored head must hold exactly the tensors of a SelfHead<float> at the policy's width (the
// names MeoAdapter::LoadHead copies by). Each error names the tensor.
Status CheckHeadTensors(const std::vector<StoredTensor>& stored, int dim, const std::string& where,
                        StatusCode code) {
  const adapt::SelfHead<float> expected(dim, 0);
  const auto& want = expected.params();
  std::set<std::string> seen;
  for (const auto& t : stored) {
    const auto* p = want.Find(t.name);
    if (p == nullptr)
      return Status(code, where + ": self head tensor " + t.name + " is not a tensor of a self head");
    if (!seen.insert(t.name).second)
      return Status(code, where + ": self head tensor " + t.name + " appears twice");
    if (p->value.rows() != t.rows || p->value.cols() != t.cols || t.size != t.rows * t.cols)
      return Status(code,
                    where + ": self head tensor " + t.name + " has shape " + Shape(t.rows, t.cols) +
                        (t.size != t.rows * t.cols ? " but " + std::to_string(t.size) + " values" : "") +
                        ", a head for this policy (dim " + std::to_string(dim) + ") needs " +
                        Shape(p->value.rows(), p->value.cols()));
    for (int64_t i = 0; i < t.size; ++i)
      if (!std::isfinite(t.data[i]))
        return Status(code, where + ": self head tensor " + t.name + " holds a non-finite value");
  }
  for (int i = 0; i < want.size(); ++i)
    if (seen.count(want.at(i).name) == 0)
      return Status(code, where + ": self head has no tensor " + want.at(i).name);
  return Status::Ok();
}

std::vector<StoredTensor> Stored(const google::protobuf::RepeatedPtrField<proto::Tensor>& ts) {
  std::vector<StoredTensor> out;
  for (const auto& t : ts) out.push_back({t.name(), t.rows(), t.cols(), t.data_size(), t.data().data()});
  return out;
}

std::vector<StoredTensor> Stored(const model::ParamSet<float>& ps) {
  std::vector<StoredTensor> out;
  for (int i = 0; i < ps.size(); ++i) {
    const auto& p = ps.at(i);
    out.push_back({p.name, p.value.rows(), p.value.cols(), p.value.size(), p.value.data()});
  }
  return out;
}

model::PolicyConfig FromProto(const proto::ModelConfig& m) {
  model::PolicyConfig c;
  c.dim = m.dim();
  c.num_heads = m.num_heads();
  c.ffn_dim = m.ffn_dim();
  c.num_layers = m.num_layers();
  c.vocab_size = m.vocab_size();
  c.max_tokens = m.max_tokens();
  c.candidate_dim = m.candidate_dim();
  c.object_dim = m.object_dim();
  c.seed = m.seed();
  return c;
}

Status ValidateConfig(const proto::ModelConfig& m, const std::string& path) {
  auto bad = [&](const std::string& what) {
    return Status::Corruption(path + ": invalid model config: " + what);
  };
  if (m.dim() <= 0 || m.dim() > 4096) return bad("dim " + std::to_string(m.dim()));
  if (m.num_heads() <= 0 || m.dim() % m.num_heads() != 0) return bad("num_heads must divide dim");
  if (m.ffn_dim() <= 0 || m.num_layers() < 0 || m.num_layers() > 32) return bad("ffn_dim/num_layers");
  if (m.vocab_size() < 3 || m.max_tokens() < 2) return bad("vocab_size/max_tokens");
  if (m.candidate_dim() <= 0 || m.object_dim() < 0 || m.visual_dim() <= 0) return bad("feature widths");
  const auto input =
      m.input().empty() ? std::optional(CandidateInput::kObjects) : ParseCandidateInput(m.input());
  if (!input || m.input() == "objects")
    return bad("input '" + m.input() + "' (expected \"\", \"image\" or \"image+objects\")");
  if (UsesImage(*input) != (m.image_dim() > 0) || m.image_dim() < 0 || m.image_dim() > (1 << 20))
    return bad("image_dim " + std::to_string(m.image_dim()) + " with input '" + m.input() + "'");
  if (m.memory_version() > memory::kMemoryLayoutVersion)
    return bad("memory_version " + std::to_string(m.memory_version()) + " (this build reads up to " +
               std::to_string(memory::kMemoryLayoutVersion) + ")");
  // The candidate row is [objects | image | 7 geometry columns | memory block]
  // (common/nav/observation.h). Not checked for object bags without memory: files from before
  // these fields did not have to agree.
  if (m.input().empty() && m.memory_version() == 0) return Status::Ok();
  const int64_t object_cols = UsesObjects(*input) ? int64_t{m.visual_dim()} : 0;
  const int64_t memory_cols =
      m.memory_version() == 0 ? 0 : memory::kMemoryScalarCols + object_cols + m.image_dim();
  const int64_t want = object_cols + m.image_dim() + 7 + memory_cols;
  if (m.candidate_dim() != want)
    return bad("candidate_dim " + std::to_string(m.candidate_dim()) + " is not " + std::to_string(want) +
               " (input '" + (m.input().empty() ? "objects" : m.input()) + "', visual_dim " +
               std::to_string(m.visual_dim()) + ", image_dim " + std::to_string(m.image_dim()) +
               ", 7 geometry, " + std::to_string(memory_cols) + " memory)");
  return Status::Ok();
}

// Copies tensors into `policy` after checking every name and shape; all-or-nothing.
Status ApplyTensors(const proto::Checkpoint& c, model::Policy<float>* policy, const std::string& path) {
  auto& params = policy->params();
  if (c.tensors_size() != params.size())
    return Status::InvalidArgument(path + ": holds " + std::to_string(c.tensors_size()) +
                                   " tensors, the model has " + std::to_string(params.size()));
  for (const auto& t : c.tensors()) {
    const auto* p = params.Find(t.name());
    if (p == nullptr)
      return Status::InvalidArgument(path + ": tensor " + t.name() + " is not a parameter of this model");
    if (p->value.rows() != t.rows() || p->value.cols() != t.cols() ||
        static_cast<int64_t>(t.data_size()) != int64_t(t.rows()) * t.cols())
      return Status::InvalidArgument(path + ": tensor " + t.name() + " has shape " +
                                     std::to_string(t.rows()) + "x" + std::to_string(t.cols()) +
                                     ", the model expects " + std::to_string(p->value.rows()) + "x" +
                                     std::to_string(p->value.cols()));
    for (float v : t.data())
      if (!std::isfinite(v))
        return Status::Corruption(path + ": tensor " + t.name() + " holds a non-finite value");
  }
  for (const auto& t : c.tensors()) {
    auto* p = params.Find(t.name());
    std::memcpy(p->value.data(), t.data().data(), sizeof(float) * t.data_size());
  }
  return Status::Ok();
}

// `name` is what errors call the bytes (a path, or "<state file>: policy").
Result<proto::Checkpoint> ParseProto(const std::string& bytes, const std::string& name) {
  proto::Checkpoint c;
  if (!c.ParseFromString(bytes))
    return Status::Corruption(name + ": not a checkpoint (protobuf parse failed; truncated?)");
  if (c.format_version() != kCheckpointFormatVersion)
    return Status::Corruption(name + ": checkpoint format version " + std::to_string(c.format_version()) +
                              ", this build reads version " + std::to_string(kCheckpointFormatVersion));
  if (Checksum(c) != c.checksum()) return Status::Corruption(name + ": checksum mismatch (file corrupted)");
  ATENA_RETURN_IF_ERROR(ValidateConfig(c.config(), name));
  if (c.vocabulary_size() != c.config().vocab_size())
    return Status::Corruption(name + ": vocabulary has " + std::to_string(c.vocabulary_size()) +
                              " words, config says " + std::to_string(c.config().vocab_size()));
  return c;
}

Result<proto::Checkpoint> ReadProto(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto bytes, ReadTextFile(path));
  return ParseProto(bytes, path);
}

Result<LoadedPolicy> FromCheckpointProto(const proto::Checkpoint& c, const std::string& name) {
  LoadedPolicy out;
  out.policy = std::make_unique<model::Policy<float>>(FromProto(c.config()));
  ATENA_RETURN_IF_ERROR(ApplyTensors(c, out.policy.get(), name));
  out.tokenizer =
      Tokenizer::FromWords({c.vocabulary().begin(), c.vocabulary().end()}, c.config().max_tokens());
  out.meta.visual_dim = c.config().visual_dim();
  out.meta.input =
      c.config().input().empty() ? CandidateInput::kObjects : *ParseCandidateInput(c.config().input());
  out.meta.image_dim = c.config().image_dim();
  out.meta.memory_version = c.config().memory_version();
  out.meta.task = c.task();
  out.meta.notes = c.notes();
  if (c.self_head_size() > 0) {
    const int dim = c.config().dim();
    ATENA_RETURN_IF_ERROR(CheckHeadTensors(Stored(c.self_head()), dim, name, StatusCode::kCorruption));
    out.self_head = std::make_unique<adapt::SelfHead<float>>(dim, 0);
    auto& head = out.self_head->params();
    for (const auto& t : c.self_head())
      std::memcpy(head.Find(t.name())->value.data(), t.data().data(), sizeof(float) * t.data_size());
  }
  return out;
}

void AddTensorProto(const model::Param<float>& p, proto::Tensor* t) {
  t->set_name(p.name);
  t->set_group(p.group);
  t->set_rows(static_cast<int>(p.value.rows()));
  t->set_cols(static_cast<int>(p.value.cols()));
  t->mutable_data()->Add(p.value.data(), p.value.data() + p.value.size());
}

}  // namespace

Status CheckSameModel(const model::PolicyConfig& a, const std::string& a_name, const model::PolicyConfig& b,
                      const std::string& b_name) {
  // Every field of PolicyConfig: a new field must be added here (the static_assert keeps count).
  static_assert(sizeof(model::PolicyConfig) == 8 * sizeof(int) + sizeof(uint64_t),
                "PolicyConfig changed: compare the new field in CheckSameModel");
  const std::pair<const char*, std::pair<int64_t, int64_t>> fields[] = {
      {"dim", {a.dim, b.dim}},
      {"num_heads", {a.num_heads, b.num_heads}},
      {"ffn_dim", {a.ffn_dim, b.ffn_dim}},
      {"num_layers", {a.num_layers, b.num_layers}},
      {"vocab_size", {a.vocab_size, b.vocab_size}},
      {"max_tokens", {a.max_tokens, b.max_tokens}},
      {"candidate_dim", {a.candidate_dim, b.candidate_dim}},
      {"object_dim", {a.object_dim, b.object_dim}},
      {"seed", {static_cast<int64_t>(a.seed), static_cast<int64_t>(b.seed)}},
  };
  for (const auto& [field, v] : fields)
    if (v.first != v.second)
      return Status::FailedPrecondition(a_name + " holds a different model than " + b_name + ": " + field +
                                        " " + std::to_string(v.first) + " vs " + std::to_string(v.second));
  return Status::Ok();
}

uint64_t CheckpointChecksum(const proto::Checkpoint& c) { return Checksum(c); }

Result<std::string> EncodeCheckpoint(const model::Policy<float>& policy, const Tokenizer& tokenizer,
                                     const CheckpointMeta& meta, const model::ParamSet<float>* self_head) {
  const auto& cfg = policy.config();
  if (tokenizer.vocab_size() != cfg.vocab_size)
    return Status::InvalidArgument("checkpoint: tokenizer vocabulary does not match the model");
  if (self_head != nullptr)
    ATENA_RETURN_IF_ERROR(
        CheckHeadTensors(Stored(*self_head), cfg.dim, "checkpoint", StatusCode::kInvalidArgument));
  proto::Checkpoint c;
  c.set_format_version(kCheckpointFormatVersion);
  auto* m = c.mutable_config();
  m->set_dim(cfg.dim);
  m->set_num_heads(cfg.num_heads);
  m->set_ffn_dim(cfg.ffn_dim);
  m->set_num_layers(cfg.num_layers);
  m->set_vocab_size(cfg.vocab_size);
  m->set_max_tokens(cfg.max_tokens);
  m->set_candidate_dim(cfg.candidate_dim);
  m->set_object_dim(cfg.object_dim);
  m->set_visual_dim(meta.visual_dim);
  m->set_seed(cfg.seed);
  if (meta.input != CandidateInput::kObjects) {
    m->set_input(CandidateInputName(meta.input));
    m->set_image_dim(meta.image_dim);
  }
  m->set_memory_version(meta.memory_version);
  if (meta.input != CandidateInput::kObjects || meta.memory_version != 0)
    if (Status st = ValidateConfig(*m, "checkpoint"); !st.ok()) return Status::InvalidArgument(st.message());
  for (const auto& w : tokenizer.words()) c.add_vocabulary(w);
  const auto& params = policy.params();
  for (int i = 0; i < params.size(); ++i) AddTensorProto(params.at(i), c.add_tensors());
  c.set_task(meta.task);
  c.set_notes(meta.notes);
  if (self_head != nullptr)
    for (int i = 0; i < self_head->size(); ++i) AddTensorProto(self_head->at(i), c.add_self_head());
  c.set_checksum(Checksum(c));
  std::string bytes;
  if (!c.SerializeToString(&bytes)) return Status::Internal("checkpoint: serialization failed");
  return bytes;
}

Result<LoadedPolicy> DecodeCheckpoint(const std::string& bytes, const std::string& name) {
  ATENA_ASSIGN_OR_RETURN(auto c, ParseProto(bytes, name));
  return FromCheckpointProto(c, name);
}

Status SaveCheckpoint(const std::string& path, const model::Policy<float>& policy, const Tokenizer& tokenizer,
                      const CheckpointMeta& meta, const model::ParamSet<float>* self_head) {
  ATENA_ASSIGN_OR_RETURN_WITH(auto bytes, EncodeCheckpoint(policy, tokenizer, meta, self_head), path);
  return WriteFileAtomically(path, bytes);
}

Result<LoadedPolicy> LoadCheckpoint(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto c, ReadProto(path));
  return FromCheckpointProto(c, path);
}

Status LoadCheckpointInto(const std::string& path, model::Policy<float>* policy) {
  ATENA_ASSIGN_OR_RETURN(auto c, ReadProto(path));
  ATENA_RETURN_IF_ERROR(CheckSameModel(FromProto(c.config()), path, policy->config(), "this model"));
  return ApplyTensors(c, policy, path);
}

}  // namespace atena
