// The entropy-based adapters: MEO (meo-al, and atena with SAL) and TENT (tent, tent-al).
// FSTTA lives in fstta.h.
#pragma once

#include <memory>

#include "common/adapt/adapter.h"
#include "common/adapt/self_head.h"
#include "common/model/optimizer.h"

namespace atena::adapt {

// One update on the policy's `params` from grads already accumulated, the way a freshly created
// AdamW's first step moves them: m̂ = g, v̂ = g², so θ ← θ·(1 − lr·wd) − lr·g/(|g| + eps). Needs no
// optimizer state, which is why a new AdamW per episode costs nothing here.
void FreshAdamWStep(const std::vector<model::Param<float>*>& params, double lr, double weight_decay,
                    double eps = 1e-8);

class MeoAdapter : public Adapter {
 public:
  // with_sal: atena (self head labels the certain episodes); without: meo-al.
  MeoAdapter(const AdaptConfig& config, model::Policy<float>* policy, bool with_sal);
  Method method() const override { return with_sal_ ? cfg_.method : Method::kMeoAl; }
  UpdateResult Update(const Trajectory& traj, std::optional<bool> human_label) override;
  std::vector<std::string> AdaptedParams() const override;
  model::ParamSet<float>* MethodParams() override { return with_sal_ ? &head_.params() : nullptr; }
  // Replaces the fresh head's values by a pre-trained head's (same tensor names and shapes).
  Status LoadHead(const model::ParamSet<float>& head);

 private:
  // anchor > 0: θ ← θ₀ + (1 − anchor)·(θ − θ₀) on the adapted policy tensors.
  void PullTowardsAnchor();
  AdaptConfig cfg_;
  model::Policy<float>* policy_;
  bool with_sal_;
  SelfHead<float> head_;
  std::vector<model::Param<float>*> trainable_;  // policy group + head
  std::vector<model::Param<float>*> adapted_;    // the policy group alone
  std::vector<model::Mat<float>> anchor_;        // their pre-trained values (anchor > 0)
  std::unique_ptr<model::Adam<float>> persistent_;
  model::Policy<float>::EpisodeCache ep_;
  model::Policy<float>::StepGrads grads_;
  SelfHead<float>::Cache head_cache_;
};

class TentAdapter : public Adapter {
 public:
  // active: tent-al (±entropy on human-labeled episodes only); otherwise plain tent.
  TentAdapter(const AdaptConfig& config, model::Policy<float>* policy, bool active);
  Method method() const override { return active_ ? Method::kTentAl : Method::kTent; }
  UpdateResult Update(const Trajectory& traj, std::optional<bool> human_label) override;
  std::vector<std::string> AdaptedParams() const override;

 private:
  AdaptConfig cfg_;
  model::Policy<float>* policy_;
  bool active_;
  model::Adam<float> adam_;
  model::Policy<float>::EpisodeCache ep_;
  model::Policy<float>::StepGrads grads_;
};

// Mean over steps of the replayed H(π) (no gradient).
double MeanReplayedEntropy(const model::Policy<float>::EpisodeCache& ep);
// dlogits_t = scale · dH(π_t)/dlogits for every step; returns mean H(π).
double EntropyGrads(const model::Policy<float>::EpisodeCache& ep, double scale,
                    model::Policy<float>::StepGrads* grads);

}  // namespace atena::adapt
