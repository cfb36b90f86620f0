// The role logic shared by the in-process experiment runner and the distributed processes:
//   AgentCore    navigates episodes greedily with its own copy of the weights and applies new
//                weights between episodes (never inside one);
//   LearnerCore  owns the adaptation engine: routes each finished trajectory (human or not, by the
//                feedback sampler), applies the method's update, and exports the adapted weights.
// Transport (in-process or Fast DDS) is the caller's business.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/adapt/adapter.h"
#include "common/adapt/feedback.h"
#include "common/graph/graph_set.h"
#include "common/memory/house_memory.h"
#include "common/model/policy.h"
#include "common/nav/rollout.h"
#include "common/service/messages.h"  // WeightsUpdate

namespace atena {

class AgentCore {
 public:
  AgentCore(const model::Policy<float>& initial, const NavContext& ctx, const GraphSet* graphs,
            int max_steps = kMaxEpisodeSteps);
  // Navigates one episode with the current weights. Errors: unknown scan or start viewpoint.
  // `memory`: the building's house memory as it is now (null: nothing remembered), read when the
  // policy has a memory block.
  Result<Trajectory> Navigate(const Episode& episode, const memory::BuildingMemory* memory = nullptr);
  // What the agent observed on a navigated episode, for the house memory.
  Result<memory::EpisodeObservations> Observe(const Trajectory& traj, uint64_t episode_uid) const;
  bool uses_memory() const { return ctx_.encoder->memory_layout().cols() > 0; }
  // Applies every tensor or none (unknown name / wrong shape → error, nothing changed).
  Status ApplyWeights(const WeightsUpdate& w);
  uint64_t version() const { return version_; }
  const model::Policy<float>& policy() const { return *policy_; }

 private:
  std::unique_ptr<model::Policy<float>> policy_;
  NavContext ctx_;
  const GraphSet* graphs_;
  int max_steps_;
  uint64_t version_ = 0;
  model::Policy<float>::EpisodeCache cache_;
};

// The collapse guard's memory (AdaptConfig::guard_window): what a learner snapshot keeps.
struct GuardState {
  int labels = 0, successes = 0;  // human labels of the current window
  double reference = -1;          // the first window's success rate (< 0: not yet known)
  int windows = 0, rollbacks = 0;
  uint64_t good_version = 0;            // the version the saved weights had
  std::vector<model::Mat<float>> good;  // the last good adapted tensors, then the head's
};

class LearnerCore {
 public:
  // `pretrained_head`: see adapt::MakeAdapter.
  static Result<std::unique_ptr<LearnerCore>> Create(const model::Policy<float>& initial,
                                                     const adapt::AdaptConfig& adapt,
                                                     const adapt::SamplingConfig& sampling,
                                                     const model::ParamSet<float>* pretrained_head = nullptr);
  // Whether this trajectory (the index-th the learner has seen) goes to a human. Call once per
  // trajectory, in stream order (budget sampling remembers what it saw).
  bool WantsHuman(const Trajectory& traj, int index);
  // Applies the method's update; bumps the version when the weights changed. With the collapse
  // guard on, a human label that closes a window far below the first one restores the last
  // good weights (a new version; result.rolled_back).
  // `human_lr_scale` multiplies lr_human for this update only (Adapter::set_human_lr_scale).
  adapt::UpdateResult Apply(const Trajectory& traj, std::optional<bool> human_label,
                            double human_lr_scale = 1.0);
  const adapt::FeedbackSampler& sampler() const { return *sampler_; }
  adapt::FeedbackSampler* mutable_sampler() { return sampler_.get(); }
  const GuardState& guard() const { return guard_; }
  // Restores a snapshot's guard state (tensor count and shapes must match this core's).
  Status RestoreGuard(GuardState g);
  WeightsUpdate ExportWeights() const;
  // Same, reusing `out`'s buffers (no allocation once shapes are known: the hot path).
  void ExportWeights(WeightsUpdate* out) const;
  uint64_t version() const { return version_; }
  // Continues a previous learner's version numbering (its weights were the `initial` policy).
  void ResumeAt(uint64_t version) { version_ = version; }
  const model::Policy<float>& policy() const { return *policy_; }
  // For restoring a snapshot of this core's own earlier state (the adapter holds no copy).
  model::Policy<float>* mutable_policy() { return policy_.get(); }
  adapt::Method method() const { return adapter_->method(); }
  // What the method learns besides the policy (see Adapter::MethodParams), or null.
  model::ParamSet<float>* method_params() { return adapter_->MethodParams(); }
  const model::ParamSet<float>* method_params() const { return adapter_->MethodParams(); }

 private:
  LearnerCore() = default;
  std::unique_ptr<model::Policy<float>> policy_;
  std::unique_ptr<adapt::Adapter> adapter_;
  std::unique_ptr<adapt::FeedbackSampler> sampler_;
  std::vector<std::string> adapted_;
  mutable std::vector<const model::Param<float>*> adapted_params_;
  uint64_t version_ = 0;
  adapt::AdaptConfig adapt_;
  GuardState guard_;
  // The tensors the guard saves and restores: the adapted policy tensors, then the method's own.
  std::vector<model::Param<float>*> GuardedParams();
  void CloseGuardWindow(adapt::UpdateResult* r);
};

// A fresh policy with the same configuration and values.
std::unique_ptr<model::Policy<float>> ClonePolicy(const model::Policy<float>& p);

}  // namespace atena
