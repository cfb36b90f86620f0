#include "common/adapt/entropy_methods.h"

#include <cmath>

#include "common/adapt/objectives.h"
#include "common/adapt/replay.h"

namespace atena::adapt {

void FreshAdamWStep(const std::vector<model::Param<float>*>& params, double lr, double weight_decay,
                    double eps) {
  const float decay = static_cast<float>(1.0 - lr * weight_decay);
  const float step = static_cast<float>(lr);
  const float e = static_cast<float>(eps);
  for (auto* p : params) {
    auto v = p->value.array();
    const auto g = p->grad.array();
    v = v * decay - step * g / (g.abs() + e);
  }
}

double MeanReplayedEntropy(const model::Policy<float>::EpisodeCache& ep) {
  double s = 0;
  for (int t = 0; t < ep.num_steps; ++t) s += ep.steps[t].entropy;
  return ep.num_steps > 0 ? s / ep.num_steps : 0.0;
}

double EntropyGrads(const model::Policy<float>::EpisodeCache& ep, double scale,
                    model::Policy<float>::StepGrads* grads) {
  const int n = ep.num_steps;
  grads->dlogits.resize(n);
  grads->dstate.clear();
  grads->dground.resize(0);
  for (int t = 0; t < n; ++t)
    model::MaskedEntropyBackward<float>(ep.steps[t].softmax, static_cast<float>(scale / n),
                                        &grads->dlogits[t]);
  return MeanReplayedEntropy(ep);
}

// ---- MEO / ATENA -------------------------------------------------------------------------------

MeoAdapter::MeoAdapter(const AdaptConfig& config, model::Policy<float>* policy, bool with_sal)
    : cfg_(config), policy_(policy), with_sal_(with_sal), head_(policy->config().dim, config.head_seed) {
  trainable_ = policy_->params().Group(cfg_.group);
  adapted_ = trainable_;
  if (cfg_.anchor > 0)
    for (const auto* p : adapted_) anchor_.push_back(p->value);
  if (with_sal_)
    for (auto* p : head_.params().Group(model::kGroupAll)) trainable_.push_back(p);
  if (cfg_.persistent_optimizer) {
    model::AdamOptions ao;
    ao.lr = cfg_.lr_human;
    ao.weight_decay = cfg_.weight_decay;
    persistent_ = std::make_unique<model::Adam<float>>(trainable_, ao);
  }
}

Status MeoAdapter::LoadHead(const model::ParamSet<float>& head) {
  auto& mine = head_.params();
  if (head.size() != mine.size())
    return Status::FailedPrecondition("pre-trained self head has " + std::to_string(head.size()) +
                                      " tensors, this policy's head has " + std::to_string(mine.size()));
  for (int i = 0; i < mine.size(); ++i) {
    const auto* src = head.Find(mine.at(i).name);
    if (src == nullptr)
      return Status::FailedPrecondition("pre-trained self head has no tensor " + mine.at(i).name);
    if (src->value.rows() != mine.at(i).value.rows() || src->value.cols() != mine.at(i).value.cols())
      return Status::FailedPrecondition("pre-trained self head tensor " + mine.at(i).name +
                                        " has the wrong shape (another policy width?)");
  }
  mine.CopyValuesFrom(head);
  return Status::Ok();
}

void MeoAdapter::PullTowardsAnchor() {
  const float keep = static_cast<float>(1.0 - cfg_.anchor);
  for (size_t i = 0; i < adapted_.size(); ++i) {
    auto& v = adapted_[i]->value;
    v = anchor_[i] + keep * (v - anchor_[i]);
  }
}

std::vector<std::string> MeoAdapter::AdaptedParams() const {
  std::vector<std::string> names;
  for (const auto* p : policy_->params().Group(cfg_.group)) names.push_back(p->name);
  return names;
}

UpdateResult MeoAdapter::Update(const Trajectory& traj, std::optional<bool> human_label) {
  UpdateResult r;
  if (traj.steps.empty()) return r;
  Replay(*policy_, traj, &ep_);
  r.mean_entropy = MeanReplayedEntropy(ep_);
  const int n = ep_.num_steps;
  model::Mat<float> s_avg = MeanState(ep_);
  float z = 0;
  if (with_sal_) {
    z = head_.Forward(s_avg, &head_cache_);
    r.self_prob = 1.0f / (1.0f + std::exp(-z));
    r.self_prediction = r.self_prob > 0.5f;
    r.has_self_prediction = true;
  }
  if (human_label.has_value()) {
    r.route = Route::kHuman;
    r.label = *human_label;
  } else if (with_sal_) {
    r.route = Route::kSelf;
    r.label = r.self_prediction;
    if (std::abs(r.self_prob - 0.5f) < cfg_.self_margin) {
      r.gated = true;  // the head is not sure enough: no update
      return r;
    }
  } else {
    return r;  // meo-al: certain episodes get no update
  }
  double lr = r.route == Route::kHuman ? cfg_.lr_human * human_lr_scale_ : cfg_.lr_self;
  if (!r.label) lr *= cfg_.failure_lr_scale;
  if (lr == 0.0) return r;  // failure updates turned off: nothing would change
  // L_mix = ±(1/T)·Σ H(q_t): minimised on success, maximised on failure.
  const double sign = r.label ? 1.0 : -1.0;
  grads_.dlogits.resize(n);
  grads_.dstate.clear();
  grads_.dground.resize(0);
  double hmix = 0;
  for (int t = 0; t < n; ++t) {
    const auto& sm = ep_.steps[t].softmax;
    hmix += MixtureEntropy<float>(sm, ArgmaxValid(sm), cfg_.lambda, &grads_.dlogits[t]);
    grads_.dlogits[t] *= static_cast<float>(sign / n);
  }
  r.loss = sign * hmix / n;
  policy_->params().ZeroGrad();
  if (with_sal_) {
    head_.params().ZeroGrad();
    float dz = 0;
    const double bce = model::BceWithLogits<float>(z, r.label ? 1.0f : 0.0f, &dz);
    r.loss += cfg_.gamma * bce;
    model::Mat<float> ds;
    head_.Backward(head_cache_, static_cast<float>(cfg_.gamma) * dz, &ds);
    if (!cfg_.detach_state) grads_.dstate.assign(n, ds / static_cast<float>(n));
  }
  policy_->Backward(ep_, grads_);

  if (persistent_) {
    persistent_->set_lr(lr);
    persistent_->Step();
  } else {
    FreshAdamWStep(trainable_, lr, cfg_.weight_decay);
  }
  if (!anchor_.empty()) PullTowardsAnchor();
  r.updated = true;
  return r;
}

// ---- TENT --------------------------------------------------------------------------------------

namespace {
model::AdamOptions TentOptions(const AdaptConfig& c) {
  model::AdamOptions o;
  o.lr = c.tent_lr;
  return o;
}
}  // namespace

TentAdapter::TentAdapter(const AdaptConfig& config, model::Policy<float>* policy, bool active)
    : cfg_(config),
      policy_(policy),
      active_(active),
      adam_(&policy->params(), std::string(model::kGroupNorm), TentOptions(config)) {}

std::vector<std::string> TentAdapter::AdaptedParams() const {
  std::vector<std::string> names;
  for (const auto* p : policy_->params().Group(model::kGroupNorm)) names.push_back(p->name);
  return names;
}

UpdateResult TentAdapter::Update(const Trajectory& traj, std::optional<bool> human_label) {
  UpdateResult r;
  if (traj.steps.empty()) return r;
  if (active_ && !human_label.has_value()) return r;  // tent-al: no update without a label
  Replay(*policy_, traj, &ep_);
  double sign = 1.0;
  if (active_) {
    r.route = Route::kHuman;
    r.label = *human_label;
    sign = r.label ? 1.0 : -1.0;
  }
  r.mean_entropy = EntropyGrads(ep_, sign, &grads_);
  r.loss = sign * r.mean_entropy;
  policy_->params().ZeroGrad();
  policy_->Backward(ep_, grads_);
  adam_.Step();
  r.updated = true;
  return r;
}

}  // namespace atena::adapt
