#include "common/nav/roles.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "common/nav/memory_observe.h"
#include "common/world/phrasings.h"

namespace atena {

std::unique_ptr<model::Policy<float>> ClonePolicy(const model::Policy<float>& p) {
  auto c = std::make_unique<model::Policy<float>>(p.config());
  c->params().CopyValuesFrom(p.params());
  return c;
}

AgentCore::AgentCore(const model::Policy<float>& initial, const NavContext& ctx, const GraphSet* graphs,
                     int max_steps)
    : policy_(ClonePolicy(initial)), ctx_(ctx), graphs_(graphs), max_steps_(max_steps) {}

Result<Trajectory> AgentCore::Navigate(const Episode& episode, const memory::BuildingMemory* mem) {
  ATENA_ASSIGN_OR_RETURN_WITH(auto g, graphs_->get(episode.scan), "episode " + episode.instr_id);
  if (g->index_of(episode.path.front()) < 0 || g->index_of(episode.path.back()) < 0)
    return Status::NotFound("episode " + episode.instr_id + ": path viewpoint not in scan " + episode.scan);
  Trajectory traj;
  RolloutOptions ro;
  ro.max_steps = max_steps_;
  std::optional<memory::EpisodeMemory> em;
  if (uses_memory()) {
    em.emplace(mem, episode.instruction, ctx_.encoder->memory_layout(), &ctx_.encoder->name_embedder(),
               &world::CatalogObjectNames());
    ro.memory = &*em;
  }
  ATENA_RETURN_IF_ERROR(Rollout(*policy_, ctx_, *g, episode, ro, nullptr, &cache_, &traj));
  traj.policy_version = version_;
  traj.memory_version = uses_memory() && mem != nullptr ? mem->version() : 0;
  return traj;
}

Result<memory::EpisodeObservations> AgentCore::Observe(const Trajectory& traj, uint64_t episode_uid) const {
  ATENA_ASSIGN_OR_RETURN(auto g, graphs_->get(traj.scan));
  return ObserveEpisode(*ctx_.encoder, *g, traj, episode_uid);
}

Status AgentCore::ApplyWeights(const WeightsUpdate& w) {
  if (w.names.size() != w.values.size())
    return Status::InvalidArgument("weights: names and tensors differ in count");
  auto& params = policy_->params();
  std::vector<model::Param<float>*> targets;
  for (size_t i = 0; i < w.names.size(); ++i) {
    auto* p = params.Find(w.names[i]);
    if (p == nullptr) return Status::InvalidArgument("weights: unknown tensor " + w.names[i]);
    if (p->value.rows() != w.values[i].rows() || p->value.cols() != w.values[i].cols())
      return Status::InvalidArgument("weights: tensor " + w.names[i] + " has the wrong shape");
    // x·0 is 0 for finite x and NaN otherwise: one vectorised pass instead of allFinite().
    if (!std::isfinite((w.values[i].array() * 0.0f).sum()))
      return Status::InvalidArgument("weights: tensor " + w.names[i] + " is not finite");
    targets.push_back(p);
  }
  for (size_t i = 0; i < targets.size(); ++i) targets[i]->value = w.values[i];
  version_ = w.version;
  return Status::Ok();
}

Result<std::unique_ptr<LearnerCore>> LearnerCore::Create(const model::Policy<float>& initial,
                                                         const adapt::AdaptConfig& adapt,
                                                         const adapt::SamplingConfig& sampling,
                                                         const model::ParamSet<float>* pretrained_head) {
  ATENA_RETURN_IF_ERROR(adapt::ValidateSamplingConfig(sampling));
  std::unique_ptr<LearnerCore> l(new LearnerCore());
  l->adapt_ = adapt;
  l->policy_ = ClonePolicy(initial);
  ATENA_ASSIGN_OR_RETURN(auto a, adapt::MakeAdapter(adapt, l->policy_.get(), pretrained_head));
  l->adapter_ = std::move(a);
  l->sampler_ = std::make_unique<adapt::FeedbackSampler>(sampling);
  l->adapted_ = l->adapter_->AdaptedParams();
  return l;
}

bool LearnerCore::WantsHuman(const Trajectory& traj, int index) {
  return adapt::UsesFeedback(adapter_->method()) && sampler_->AskHuman(index, traj.mean_entropy());
}

adapt::UpdateResult LearnerCore::Apply(const Trajectory& traj, std::optional<bool> human_label,
                                       double human_lr_scale) {
  adapter_->set_human_lr_scale(human_lr_scale);
  auto r = adapter_->Update(traj, human_label);
  adapter_->set_human_lr_scale(1.0);
  if (r.updated) ++version_;
  if (adapt_.guard_window > 0 && human_label.has_value()) {
    ++guard_.labels;
    if (*human_label) ++guard_.successes;
    if (guard_.labels >= adapt_.guard_window) CloseGuardWindow(&r);
  }
  return r;
}

std::vector<model::Param<float>*> LearnerCore::GuardedParams() {
  std::vector<model::Param<float>*> ps;
  for (const auto& n : adapted_) ps.push_back(policy_->params().Find(n));
  if (auto* m = adapter_->MethodParams())
    for (auto* p : m->Group(model::kGroupAll)) ps.push_back(p);
  return ps;
}

void LearnerCore::CloseGuardWindow(adapt::UpdateResult* r) {
  const double n = guard_.labels;
  const double rate = guard_.successes / n;
  guard_.labels = guard_.successes = 0;
  ++guard_.windows;
  const auto params = GuardedParams();
  bool good = true;
  if (guard_.reference < 0) {
    guard_.reference = rate;
  } else {
    // A binomial standard error at the reference rate, never below half a label's worth (a
    // reference of 0 or 1 would otherwise make any difference "clear").
    const double p0 = guard_.reference;
    const double se = std::max(std::sqrt(p0 * (1 - p0) / n), 0.5 / n);
    good = p0 - rate <= adapt_.guard_z * se;
  }
  if (good) {
    guard_.good.resize(params.size());
    for (size_t i = 0; i < params.size(); ++i) guard_.good[i] = params[i]->value;
    guard_.good_version = version_;
    return;
  }
  for (size_t i = 0; i < params.size() && i < guard_.good.size(); ++i) params[i]->value = guard_.good[i];
  ++guard_.rollbacks;
  ++version_;  // the restored weights go out as a new version: agents never go backwards
  r->rolled_back = true;
}

Status LearnerCore::RestoreGuard(GuardState g) {
  const auto params = GuardedParams();
  if (!g.good.empty()) {
    if (g.good.size() != params.size())
      return Status::InvalidArgument("guard state has " + std::to_string(g.good.size()) +
                                     " tensors, expected " + std::to_string(params.size()));
    for (size_t i = 0; i < params.size(); ++i)
      if (g.good[i].rows() != params[i]->value.rows() || g.good[i].cols() != params[i]->value.cols())
        return Status::InvalidArgument("guard state tensor " + params[i]->name + " has the wrong shape");
  }
  guard_ = std::move(g);
  return Status::Ok();
}

WeightsUpdate LearnerCore::ExportWeights() const {
  WeightsUpdate w;
  ExportWeights(&w);
  return w;
}

void LearnerCore::ExportWeights(WeightsUpdate* w) const {
  w->version = version_;
  if (w->names != adapted_) {
    w->names = adapted_;
    w->values.resize(adapted_.size());
    adapted_params_.clear();
    for (const auto& n : adapted_) adapted_params_.push_back(policy_->params().Find(n));
  }
  for (size_t i = 0; i < adapted_params_.size(); ++i)
    w->values[i] = adapted_params_[i]->value;  // same shape: no realloc
}

}  // namespace atena
