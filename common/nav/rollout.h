// Runs the policy through one episode on a navigation graph: greedy (evaluation and deployment),
// sampled, or teacher-mixed for imitation learning (DAgger: the agent follows the teacher with
// probability `teacher_prob` and its own action otherwise, and the teacher is recomputed from
// wherever it ends up).
#pragma once

#include <cstdint>

#include "common/data/episodes.h"
#include "common/graph/nav_graph.h"
#include "common/model/layers/rng.h"
#include "common/model/policy.h"
#include "common/model/tokenizer.h"
#include "common/model/trajectory.h"
#include "common/nav/observation.h"

namespace atena {

enum class ActionMode { kGreedy, kSample, kTeacherMix };

struct RolloutOptions {
  int max_steps = kMaxEpisodeSteps;  // moves at most; the episode ends where it is after that
  ActionMode mode = ActionMode::kGreedy;
  double teacher_prob = 1.0;  // kTeacherMix only
  bool ground = true;         // run the grounding head at the end when the model has one
  // Keep per-step π, H(π), s_t and candidate features in the Trajectory (ATENA's bookkeeping).
  // false keeps only the path: what a non-adapting agent needs (used to measure the overhead).
  bool record = true;
  // The house memory of the episode's building as it was when the episode began, for a policy
  // that reads the memory block (ObservationEncoder::memory_layout). Not owned; null = nothing
  // remembered yet (the block then says so: every candidate unknown).
  const memory::EpisodeMemory* memory = nullptr;
};

// Immutable inputs shared by every rollout of a dataset (not owned).
struct NavContext {
  const ObservationEncoder* encoder = nullptr;
  const Tokenizer* tokenizer = nullptr;
};

// Teacher action at `vp` towards `goal`: index of the neighbour that is the next hop on a
// shortest path, or the STOP index when already there.
int TeacherAction(const NavGraph& g, const Observation& obs, int vp, int goal);

// Runs one episode. `teacher` (optional) receives the teacher action per step (for the
// imitation loss); `rng` is used by kSample and kTeacherMix. The policy's episode cache `ep` is
// left holding the forward pass so the caller can backpropagate. Errors: the encoder's (a viewpoint
// the feature file lacks or cannot read), with `out` holding the steps made before it.
Status Rollout(const model::Policy<float>& policy, const NavContext& ctx, const NavGraph& g,
               const Episode& episode, const RolloutOptions& opt, model::Rng* rng,
               model::Policy<float>::EpisodeCache* ep, Trajectory* out, std::vector<int>* teacher = nullptr);

}  // namespace atena
