// A small policy and a hand-made episode (3 steps, 3–4 candidates) for adaptation tests: fast
// enough to update hundreds of times, with the policy's own π recorded as an agent would.
#pragma once

#include <memory>

#include "common/adapt/entropy_methods.h"
#include "common/adapt/replay.h"
#include "common/model/policy.h"
#include "common/model/trajectory.h"

namespace atena::testing {

// The small model's shape, also what the fuzz harnesses validate trajectories against.
inline model::PolicyConfig SmallPolicyConfig() {
  model::PolicyConfig cfg;
  cfg.dim = 8;
  cfg.num_heads = 2;
  cfg.ffn_dim = 12;
  cfg.vocab_size = 16;
  cfg.max_tokens = 10;
  cfg.candidate_dim = 6;
  cfg.seed = 5;
  return cfg;
}

struct SmallPolicy {
  model::PolicyConfig cfg = SmallPolicyConfig();
  std::unique_ptr<model::Policy<float>> policy;
  Trajectory traj;
  SmallPolicy() {
    policy = std::make_unique<model::Policy<float>>(cfg);
    model::Rng rng(9);
    traj.instr_id = "1_0";
    traj.tokens = {2, 4, 6, 8};
    const int ks[] = {3, 4, 3};
    for (int k : ks) {
      StepRecord st;
      st.features.resize(k, cfg.candidate_dim);
      for (int i = 0; i < st.features.size(); ++i) st.features.data()[i] = static_cast<float>(rng.Normal());
      st.action = 0;
      traj.steps.push_back(st);
    }
    traj.steps.back().action = 2;  // STOP
    Refresh();
  }
  // Records the policy's own π/entropy into the trajectory, as the agent would.
  void Refresh() {
    model::Policy<float>::EpisodeCache ep;
    adapt::Replay(*policy, traj, &ep);
    for (int t = 0; t < ep.num_steps; ++t) {
      traj.steps[t].probs = ep.steps[t].softmax.probs;
      traj.steps[t].entropy = ep.steps[t].entropy;
    }
  }
  double MeanEntropy() const {
    model::Policy<float>::EpisodeCache ep;
    adapt::Replay(*policy, traj, &ep);
    return adapt::MeanReplayedEntropy(ep);
  }
};

}  // namespace atena::testing
