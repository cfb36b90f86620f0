// A small generated world and an untrained policy checkpoint for the end-to-end process tests
// (the service's behaviour does not depend on how well the policy navigates).
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "common/checkpoint/checkpoint.h"
#include "common/nav/dataset.h"
#include "common/nav/observation.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"

namespace atena::testing {

// Writes <dir>/world and <dir>/policy.ckpt; the world's val_unseen split has >= 50 episodes.
inline void MakeWorldAndCheckpoint(const std::string& world_dir, const std::string& ckpt) {
  world::WorldOptions o;
  o.train_houses = 3;
  o.unseen_houses = 3;
  o.r2r = {4, 2, 8};
  o.reverie = {2, 1, 2};
  o.write_meta = false;
  auto w = world::GenerateWorld(o);
  ASSERT_TRUE(w.ok()) << w.message();
  ASSERT_TRUE(world::WriteWorld(*w, world_dir, true).ok());
  auto ds = LoadDataset(WorldSpec(world_dir, Task::kR2R, {"train", "val_unseen"}));
  ASSERT_TRUE(ds.ok()) << ds.message();
  ASSERT_GE(ds->split("val_unseen")->episodes.size(), 50u);
  std::vector<std::string> texts;
  for (const auto& e : ds->split("train")->episodes) texts.push_back(e.instruction);
  Tokenizer tok = Tokenizer::Build(texts);
  ObservationEncoder enc(ds->objects_or_null(), 32);
  model::PolicyConfig c;
  c.dim = 32;
  c.num_heads = 2;
  c.ffn_dim = 64;
  c.vocab_size = tok.vocab_size();
  c.candidate_dim = enc.feature_dim();
  c.seed = 5;
  model::Policy<float> policy(c);
  CheckpointMeta meta;
  meta.visual_dim = 32;
  ASSERT_TRUE(SaveCheckpoint(ckpt, policy, tok, meta).ok());
}

}  // namespace atena::testing
