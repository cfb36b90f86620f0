#include "common/adapt/adapter.h"

#include <cmath>

#include "common/adapt/entropy_methods.h"
#include "common/adapt/fstta.h"

namespace atena::adapt {

namespace {

struct MethodInfo {
  Method method;
  const char* name;
  bool feedback;
};
constexpr MethodInfo kMethods[] = {
    {Method::kBase, "base", false},       {Method::kTent, "tent", false},
    {Method::kFstta, "fstta", false},     {Method::kTentAl, "tent-al", true},
    {Method::kFsttaAl, "fstta-al", true}, {Method::kMeoAl, "meo-al", true},
    {Method::kAtena, "atena", true},      {Method::kAtenaPlus, "atena+", true},
};

class BaseAdapter : public Adapter {
 public:
  Method method() const override { return Method::kBase; }
  UpdateResult Update(const Trajectory& traj, std::optional<bool>) override {
    UpdateResult r;
    r.mean_entropy = traj.mean_entropy();
    return r;
  }
  std::vector<std::string> AdaptedParams() const override { return {}; }
};

}  // namespace

Result<Method> ParseMethod(const std::string& name) {
  for (const auto& m : kMethods)
    if (name == m.name) return m.method;
  return Status::InvalidArgument(
      "unknown method '" + name +
      "' (expected base, tent, fstta, tent-al, fstta-al, meo-al, atena or atena+)");
}

const char* MethodName(Method m) {
  for (const auto& i : kMethods)
    if (i.method == m) return i.name;
  return "?";
}

bool UsesFeedback(Method m) {
  for (const auto& i : kMethods)
    if (i.method == m) return i.feedback;
  return false;
}

const char* RouteName(Route r) { return r == Route::kHuman ? "human" : r == Route::kSelf ? "self" : "none"; }

Status ValidateAdaptConfig(const AdaptConfig& c) {
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!(c.lambda >= 0 && c.lambda <= 1)) return Status::InvalidArgument("lambda must be in [0, 1]");
  if (!finite_nonneg(c.gamma)) return Status::InvalidArgument("gamma must be a finite number >= 0");
  for (auto [v, n] : {std::pair{c.lr_human, "lr_human"},
                      {c.lr_self, "lr_self"},
                      {c.tent_lr, "tent_lr"},
                      {c.weight_decay, "weight_decay"},
                      {c.fstta_slow_lr, "fstta_slow_lr"}})
    if (!finite_nonneg(v) || v > 1) return Status::InvalidArgument(std::string(n) + " must be in [0, 1]");
  if (c.group != "all" && c.group != "norm" && c.group != "head" && c.group != "body")
    return Status::InvalidArgument("group must be all, norm, head or body (got '" + c.group + "')");
  if (c.fstta_fast_steps < 1 || c.fstta_slow_episodes < 1)
    return Status::InvalidArgument("fstta_fast_steps and fstta_slow_episodes must be >= 1");
  if (!(c.fstta_ema >= 0 && c.fstta_ema < 1)) return Status::InvalidArgument("fstta_ema must be in [0, 1)");
  if (!(c.fstta_lr_clamp_lo > 0 && c.fstta_lr_clamp_lo <= c.fstta_lr_clamp_hi))
    return Status::InvalidArgument("fstta step-size clamp must satisfy 0 < lo <= hi");
  if (!(c.self_margin >= 0 && c.self_margin <= 0.5))
    return Status::InvalidArgument("self_margin must be in [0, 0.5]");
  if (!(c.anchor >= 0 && c.anchor <= 1)) return Status::InvalidArgument("anchor must be in [0, 1]");
  if (!(c.failure_lr_scale >= 0 && c.failure_lr_scale <= 1))
    return Status::InvalidArgument("failure_lr_scale must be in [0, 1]");
  if (c.guard_window < 0) return Status::InvalidArgument("guard_window must be >= 0 (0 = off)");
  if (!(std::isfinite(c.guard_z) && c.guard_z > 0))
    return Status::InvalidArgument("guard_z must be a finite number > 0");
  return Status::Ok();
}

Recipe AtenaPlusRecipe() {
  Recipe r;
  r.self_margin = 0.2;
  r.anchor = 0.01;
  r.failure_lr_scale = 0.5;
  r.guard_window = 50;
  r.guard_z = 2.0;
  r.use_pretrained_head = true;
  r.human_budget = 0.3;
  return r;
}

Result<std::unique_ptr<Adapter>> MakeAdapter(const AdaptConfig& config, model::Policy<float>* policy,
                                             const model::ParamSet<float>* pretrained_head) {
  ATENA_RETURN_IF_ERROR(ValidateAdaptConfig(config));
  std::unique_ptr<Adapter> a;
  switch (config.method) {
    case Method::kBase:
      a = std::make_unique<BaseAdapter>();
      break;
    case Method::kTent:
      a = std::make_unique<TentAdapter>(config, policy, false);
      break;
    case Method::kTentAl:
      a = std::make_unique<TentAdapter>(config, policy, true);
      break;
    case Method::kFstta:
      a = std::make_unique<FsttaAdapter>(config, policy, false);
      break;
    case Method::kFsttaAl:
      a = std::make_unique<FsttaAdapter>(config, policy, true);
      break;
    case Method::kMeoAl:
      a = std::make_unique<MeoAdapter>(config, policy, false);
      break;
    case Method::kAtena:
    case Method::kAtenaPlus: {
      auto m = std::make_unique<MeoAdapter>(config, policy, true);
      if (pretrained_head != nullptr) ATENA_RETURN_IF_ERROR(m->LoadHead(*pretrained_head));
      a = std::move(m);
      break;
    }
  }
  return a;
}

}  // namespace atena::adapt
