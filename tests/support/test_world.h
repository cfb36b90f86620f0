// Generated worlds and untrained policies for the tests, of the sizes each test names. A test's
// sizes are part of what it checks (episode counts, update times, the bytes of its Weights), so
// they are spelled out at each use; the defaults are the process tests' small world and D=32
// policy (the service's behaviour does not depend on how well the policy navigates).
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/checkpoint/checkpoint.h"
#include "common/core/status.h"
#include "common/model/policy.h"
#include "common/model/tokenizer.h"
#include "common/nav/dataset.h"
#include "common/nav/observation.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"

namespace atena::testing {

// A generated world (seed 1, no meta/ directory).
struct WorldSize {
  int train_houses = 3;
  int unseen_houses = 3;
  world::EpisodeCounts r2r{4, 2, 8};
  world::EpisodeCounts reverie{2, 1, 2};
  // Every path gets 3 instructions: 72 in the default world, more than the 50 process tests stream.
  constexpr size_t r2r_unseen_episodes() const {
    return static_cast<size_t>(3 * unseen_houses * r2r.val_unseen);
  }
};

// An untrained policy; the fields PolicySize does not name keep PolicyConfig's defaults.
struct PolicySize {
  int dim = 32;
  int num_heads = 2;
  int ffn_dim = 64;
  uint64_t seed = 5;
};
// D=16 with PolicyConfig's default seed: in-process tests that navigate and update many episodes.
inline constexpr PolicySize kTinyPolicy{16, 2, 32, 1};
// PolicyConfig's default size, the deployment's: its Weights are the ~1.8 MB of a real run.
inline constexpr PolicySize kDeploymentPolicy{model::PolicyConfig{}.dim, model::PolicyConfig{}.num_heads,
                                              model::PolicyConfig{}.ffn_dim, 5};
// The visual feature width of the checkpoints written here (ObservationEncoder's default).
inline constexpr int kVisualDim = 32;

inline world::WorldOptions MakeWorldOptions(const WorldSize& s = {}) {
  world::WorldOptions o;
  o.train_houses = s.train_houses;
  o.unseen_houses = s.unseen_houses;
  o.r2r = s.r2r;
  o.reverie = s.reverie;
  o.write_meta = false;
  return o;
}

// Vocabulary and observation width come from what the policy will read.
inline model::PolicyConfig MakePolicyConfig(const PolicySize& s, const Tokenizer& tok,
                                            const ObservationEncoder& enc) {
  model::PolicyConfig c;
  c.dim = s.dim;
  c.num_heads = s.num_heads;
  c.ffn_dim = s.ffn_dim;
  c.vocab_size = tok.vocab_size();
  c.candidate_dim = enc.feature_dim();
  c.seed = s.seed;
  return c;
}

// The words of `split`'s instructions seen at least `min_count` times.
inline Tokenizer TokenizerOf(const EpisodeSet& split, int min_count = 2) {
  std::vector<std::string> texts;
  for (const auto& e : split.episodes) texts.push_back(e.instruction);
  return Tokenizer::Build(texts, min_count);
}

// Generates a world of size `s` into `dir` (replacing what is there).
inline Status WriteGeneratedWorld(const std::string& dir, const WorldSize& s = {}) {
  auto w = world::GenerateWorld(MakeWorldOptions(s));
  if (!w.ok()) return w.status();
  return world::WriteWorld(*w, dir, true);
}

// A generated world's val_unseen split in memory, the vocabulary of every word of its
// instructions and an untrained policy over 8-wide visual features: what the tests that run the
// roles inside one process navigate with. The roles keep pointers into it: it stays in place.
struct LoadedWorld {
  Dataset ds;
  Tokenizer tok;
  ObservationEncoder enc{nullptr, 8};
  std::unique_ptr<model::Policy<float>> policy;
  const EpisodeSet& unseen() const { return *ds.split("val_unseen"); }
};

// Writes a world of size `w` to `dir` and loads it into `out` with a policy of size `p`.
inline Status WriteAndLoadWorld(const std::string& dir, const WorldSize& w, const PolicySize& p,
                                LoadedWorld* out) {
  ATENA_RETURN_IF_ERROR(WriteGeneratedWorld(dir, w));
  auto ds = LoadDataset(WorldSpec(dir, Task::kR2R, {"val_unseen"}));
  if (!ds.ok()) return ds.status();
  out->ds = std::move(ds).value();
  out->tok = TokenizerOf(out->unseen(), 1);
  out->policy = std::make_unique<model::Policy<float>>(MakePolicyConfig(p, out->tok, out->enc));
  return Status::Ok();
}

// An untrained policy of size `p` whose vocabulary is that of `ds`'s train instructions, saved
// to `ckpt`; `memory`: one that reads the house memory block. REQUIRES: `ds` holds the train split.
inline void WriteCheckpoint(const Dataset& ds, const std::string& ckpt, const PolicySize& p = {},
                            bool memory = false) {
  const EpisodeSet* train = ds.split("train");
  ASSERT_NE(train, nullptr);
  const Tokenizer tok = TokenizerOf(*train);
  ObservationEncoder enc(ds.objects_or_null(), kVisualDim);
  if (memory) enc.set_memory_version(memory::kMemoryLayoutVersion);
  const model::Policy<float> policy(MakePolicyConfig(p, tok, enc));
  CheckpointMeta meta;
  meta.visual_dim = kVisualDim;
  meta.memory_version = enc.memory_layout().version;
  const Status saved = SaveCheckpoint(ckpt, policy, tok, meta);
  ASSERT_TRUE(saved.ok()) << saved.message();
}

// The same for the world written in `world_dir`.
inline void WriteCheckpoint(const std::string& world_dir, const std::string& ckpt, const PolicySize& p = {},
                            bool memory = false) {
  auto ds = LoadDataset(WorldSpec(world_dir, Task::kR2R, {"train"}));
  ASSERT_TRUE(ds.ok()) << ds.message();
  WriteCheckpoint(*ds, ckpt, p, memory);
}

// Writes a world of size `w` to `world_dir` and a policy of size `p` for it to `ckpt`; checks
// that the world's val_unseen split has the R2R episodes its size promises.
inline void MakeWorldAndCheckpoint(const std::string& world_dir, const std::string& ckpt,
                                   const WorldSize& w = {}, const PolicySize& p = {}) {
  const Status written = WriteGeneratedWorld(world_dir, w);
  ASSERT_TRUE(written.ok()) << written.message();
  auto ds = LoadDataset(WorldSpec(world_dir, Task::kR2R, {"train", "val_unseen"}));
  ASSERT_TRUE(ds.ok()) << ds.message();
  ASSERT_EQ(ds->split("val_unseen")->episodes.size(), w.r2r_unseen_episodes());
  WriteCheckpoint(*ds, ckpt, p);
}

}  // namespace atena::testing
