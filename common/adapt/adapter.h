// Test-time adaptation methods behind one interface. The runner (atena-bench) and the learner
// process call the same code: for each finished episode, the feedback sampler decides whether a
// human is asked; then Update(trajectory, human label if any) recomputes the forward pass with
// the current weights and applies at most one update.
//
// Methods (the paper's Tables 1 and 3):
//   base      no adaptation
//   tent      minimise mean H(π) over the episode, `norm` group, persistent Adam
//   fstta     TENT's objective with FSTTA's fast/slow gradient and parameter shaping
//   tent-al   human-labeled episodes only: ±mean H(π) by the label; others: no update
//   fstta-al  likewise with FSTTA's updates
//   meo-al    human-labeled episodes only: ±mean H(q_mix) (MEO); others: no update
//   atena     MEO on human-labeled episodes + SAL: the self-prediction head labels the rest;
//             L = L_mix + γ·BCE(head, label); fresh AdamW per episode, lr by label source
//   atena+    atena with the safeguards of AtenaPlusRecipe() for every option left unset
//             (config::ApplyRecipe): a pre-trained, confidence-gated self head, a label
//             budget, an anchor to the pre-trained weights, gentler failure updates and the
//             learner's collapse guard. Each safeguard is also an option of atena itself.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/model/policy.h"
#include "common/model/trajectory.h"

namespace atena::adapt {

enum class Method { kBase, kTent, kFstta, kTentAl, kFsttaAl, kMeoAl, kAtena, kAtenaPlus };
Result<Method> ParseMethod(const std::string& name);
const char* MethodName(Method m);
// True for methods that use human feedback (and so consult the feedback sampler).
bool UsesFeedback(Method m);

struct AdaptConfig {
  Method method = Method::kAtena;
  // MEO / SAL (defaults: the authors' REVERIE settings).
  // (δ, the uncertainty threshold, is the feedback sampler's: SamplingConfig::delta.)
  double lambda = 0.5;     // mixture weight of onehot(argmax) in q_mix
  double gamma = 0.25;     // weight of the self-prediction BCE
  double lr_human = 5e-6;  // AdamW lr on human-labeled episodes
  double lr_self = 1e-7;   // AdamW lr on self-labeled episodes
  double weight_decay = 0.01;
  bool persistent_optimizer = false;  // default: a new AdamW per episode, as the reference code does
  std::string group = "all";          // policy parameter group adapted by MEO/SAL ("all", "norm", "head")
  bool detach_state = false;          // true: the BCE trains only the head, not the policy
  uint64_t head_seed = 17;            // self-prediction head initialisation
  // Safeguards (all off by default: the paper's ATENA).
  // A self-labeled episode updates only when |σ(head) − 0.5| >= self_margin (0: always).
  double self_margin = 0.0;
  // After each update the adapted tensors are pulled back towards the pre-trained ones:
  // θ ← θ₀ + (1 − anchor)·(θ − θ₀). Bounds the drift of a long stream (0: no anchor).
  double anchor = 0.0;
  // Learning-rate multiplier of failure (label = false) updates, which maximise the mixture
  // entropy and so flatten π, stop included (1: the paper; 0: failures do not update).
  double failure_lr_scale = 1.0;
  // Collapse guard (LearnerCore): human labels in windows of `guard_window`; when a window's
  // success rate is below the first window's (the policy's own, before adaptation moved it) by
  // more than guard_z binomial standard errors, the last good weights are restored (0: off).
  int guard_window = 0;
  double guard_z = 2.0;
  // SAL starts from the checkpoint's pre-trained self head (atena-train-head) when it has one;
  // false: the fresh head of head_seed (the paper).
  bool use_pretrained_head = false;
  // TENT / FSTTA.
  double tent_lr = 1e-4;           // Adam lr, `norm` group
  int fstta_fast_steps = 3;        // M: steps buffered per fast update
  int fstta_slow_episodes = 4;     // N: episodes between slow updates
  double fstta_slow_lr = 0.5;      // step of the slow weights along the aligned principal direction
  double fstta_ema = 0.9;          // EMA factor of the slow phase's reference difference
  double fstta_lr_clamp_lo = 0.5;  // fast step-size multiplier range (from the gradient-variance change)
  double fstta_lr_clamp_hi = 2.0;
};
Status ValidateAdaptConfig(const AdaptConfig& c);

enum class Route { kNone, kHuman, kSelf };
const char* RouteName(Route r);

struct UpdateResult {
  Route route = Route::kNone;
  bool updated = false;
  bool label = false;  // the label used (success = true); meaningful when updated
  bool has_self_prediction = false;
  bool self_prediction = false;  // σ(head) > 0.5 (ATENA only; computed on every episode)
  float self_prob = 0.0f;
  bool gated = false;        // a self-labeled episode left without update by self_margin
  bool rolled_back = false;  // set by LearnerCore: the collapse guard restored the last good weights
  double loss = 0.0;
  double mean_entropy = 0.0;  // of the replayed π (no gradient)
};

class Adapter {
 public:
  virtual ~Adapter() = default;
  virtual Method method() const = 0;
  // `human_label`: the oracle's success/failure when the sampler asked a human (and it answered).
  virtual UpdateResult Update(const Trajectory& traj, std::optional<bool> human_label) = 0;
  // Names of the policy parameters this method may change (what Weights messages must carry).
  virtual std::vector<std::string> AdaptedParams() const = 0;
  // Parameters the method learns outside the policy (ATENA's self-prediction head), or null:
  // what a learner's resume state must carry besides the policy.
  virtual model::ParamSet<float>* MethodParams() { return nullptr; }
  // Multiplies lr_human of the following human-labeled updates (a learner weighting down a
  // labeler with poor gold accuracy); 1 = as configured. Honoured by the MEO family (meo-al,
  // atena, atena+), the methods whose update uses lr_human.
  void set_human_lr_scale(double s) { human_lr_scale_ = s; }
  double human_lr_scale() const { return human_lr_scale_; }

 protected:
  double human_lr_scale_ = 1.0;
};

// The atena+ recipe's values of the safeguard options: first choices, set before any held-out
// run and not tuned since (a 3-seed val_seen ablation did not separate the parts; see the README's
// results). Only the fields a recipe sets are meaningful.
struct Recipe {
  double self_margin, anchor, failure_lr_scale, guard_z;
  int guard_window;
  bool use_pretrained_head;
  double human_budget;  // SamplingConfig::human_budget with Sampling::kBudget
};
Recipe AtenaPlusRecipe();

// `policy` must outlive the adapter; the adapter updates it in place. `pretrained_head`: the
// self-prediction head stored in the checkpoint (atena-train-head), copied; null keeps the fresh
// head from head_seed (the paper's default). Its width must match the policy's.
Result<std::unique_ptr<Adapter>> MakeAdapter(const AdaptConfig& config, model::Policy<float>* policy,
                                             const model::ParamSet<float>* pretrained_head = nullptr);

}  // namespace atena::adapt
