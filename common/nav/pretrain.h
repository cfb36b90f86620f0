// Imitation pre-training from the shortest-path teacher, mixing teacher forcing with student
// forcing (DAgger style: where the student's own action leads, the teacher is recomputed), with
// Adam, global gradient clipping and data-parallel workers. Seeded and deterministic for a given
// seed and thread count (each episode's randomness comes from (seed, epoch, index) and worker
// gradients are summed in a fixed order).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/graph/graph_set.h"
#include "common/memory/house_memory.h"
#include "common/model/optimizer.h"
#include "common/nav/rollout.h"

namespace atena {

struct PretrainOptions {
  int batch_size = 32;              // episodes per Adam step
  double lr = 1e-3;                 // peak learning rate (linear warm-up over the first 100 steps)
  double lr_final_fraction = 0.1;   // linear decay to lr·fraction by the last epoch
  double clip_norm = 5.0;           // global gradient-norm clip
  double teacher_prob_start = 1.0;  // probability of following the teacher, first epoch…
  double teacher_prob_end = 0.2;    // …and last epoch (linear in between)
  double ground_weight = 1.0;       // weight of the grounding cross-entropy (REVERIE)
  int max_steps = kMaxEpisodeSteps;
  int threads = 2;
  uint64_t seed = 1;
  // Train a policy that reads the house memory (its encoder must have the memory block). Each
  // epoch then streams one instruction per path (rotating through a path's instructions over the
  // epochs, so no episode meets a memory of its own path's other instructions) and every episode
  // navigates with the memory of its building built from the greedy rollouts of the episodes of
  // that building before it in the epoch's order — the policy's own paths, never the teacher's.
  // The memories start empty each epoch.
  bool memory = false;
  memory::MemoryBounds memory_bounds;
};

struct EpochStats {
  int epoch = 0;
  double loss = 0;  // mean imitation loss per episode
  double teacher_prob = 0;
  double seconds = 0;
  int episodes = 0;
};

class Pretrainer {
 public:
  // All pointers must outlive the trainer. `objects` may be null (no grounding loss).
  Pretrainer(model::Policy<float>* policy, const NavContext& ctx, const GraphSet* graphs,
             const EpisodeSet* train, const ObjectIndex* objects, const PretrainOptions& opt,
             int total_epochs);
  ~Pretrainer();

  // One pass over the training episodes in a seeded shuffled order. `progress(done, total)` is
  // called from the calling thread after each batch. Errors: a rollout's (the feature file), which
  // stops the epoch before that batch's update.
  Result<EpochStats> RunEpoch(int epoch, const std::function<void(int, int)>& progress = {});

 private:
  struct Worker;
  // `house`: the episode's building memory (memory training only; read-only during a batch).
  // `seen`: receives the greedy rollout's observations (memory training only).
  double TrainEpisode(Worker* w, int index, int epoch, double teacher_prob,
                      const memory::BuildingMemory* house, memory::EpisodeObservations* seen);
  // The episodes of epoch `epoch`: all of them, or with memory one instruction per path.
  std::vector<int> EpochEpisodes(int epoch) const;

  model::Policy<float>* policy_;
  NavContext ctx_;
  const GraphSet* graphs_;
  const EpisodeSet* train_;
  const ObjectIndex* objects_;
  PretrainOptions opt_;
  int total_epochs_;
  std::unique_ptr<model::Adam<float>> adam_;
  std::vector<std::unique_ptr<Worker>> workers_;
  long step_ = 0;
  long total_steps_ = 0;
};

}  // namespace atena
