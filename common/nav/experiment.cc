#include "common/nav/experiment.h"

#include <chrono>
#include <numeric>

#include "common/model/layers/rng.h"

namespace atena {

namespace {
double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
void Count(Confusion* c, bool pred, bool truth) {
  (pred ? (truth ? c->tp : c->fp) : (truth ? c->fn : c->tn))++;
}
}  // namespace

std::vector<int> EpisodeOrder(size_t num_episodes, uint64_t order_seed, int max_episodes) {
  std::vector<int> order(num_episodes);
  std::iota(order.begin(), order.end(), 0);
  model::Rng rng(order_seed);
  for (int i = static_cast<int>(order.size()) - 1; i > 0; --i)
    std::swap(order[i], order[rng.UniformInt(i + 1)]);
  if (max_episodes > 0 && static_cast<size_t>(max_episodes) < order.size()) order.resize(max_episodes);
  return order;
}

Result<ExperimentResult> RunExperiment(const model::Policy<float>& base, const NavContext& ctx,
                                       const Dataset& ds, const EpisodeSet& split,
                                       const ExperimentConfig& cfg,
                                       const std::function<void(int, int)>& progress) {
  ATENA_RETURN_IF_ERROR(ValidateOracleConfig(cfg.oracle));
  int n = static_cast<int>(split.episodes.size());
  if (cfg.max_episodes > 0) n = std::min(n, cfg.max_episodes);
  if (n == 0) return Status::InvalidArgument("experiment: the split has no episodes");
  const std::vector<int> order = EpisodeOrder(split.episodes.size(), cfg.order_seed, n);

  adapt::SamplingConfig sampling = cfg.sampling;
  sampling.total_episodes = n;
  auto learner = LearnerCore::Create(base, cfg.adapt, sampling);
  if (!learner.ok()) return learner.status();
  AgentCore agent(base, ctx, &ds.graphs, cfg.max_steps);
  ScriptedOracle oracle(&ds.graphs, &split, ds.objects_or_null(), cfg.oracle);

  ExperimentResult res;
  std::vector<Prediction> preds;
  preds.reserve(n);
  WeightsUpdate weights;
  double nav_ms = 0, adapt_ms = 0;
  for (int i = 0; i < n; ++i) {
    const Episode& ep = split.episodes[order[i]];
    auto t0 = std::chrono::steady_clock::now();
    auto traj = agent.Navigate(ep);
    if (!traj.ok()) return traj.status();
    nav_ms += MsSince(t0);

    auto t1 = std::chrono::steady_clock::now();
    std::optional<bool> label;
    const bool ask = (*learner)->WantsHuman(*traj, i);
    auto answer = oracle.Answer(*traj);
    if (!answer.ok()) return answer.status();
    if (ask) {
      label = answer->success;
      ++res.human_episodes;
      res.human_steps += static_cast<long>(traj->steps.size());
      if (answer->success != answer->truth) ++res.human_label_errors;
    }
    auto upd = (*learner)->Apply(*traj, label);
    if (upd.updated) {
      ++res.updated_episodes;
      (*learner)->ExportWeights(&weights);
      auto st = agent.ApplyWeights(weights);  // sync mode: before the next episode
      if (!st.ok()) return st;
    }
    adapt_ms += MsSince(t1);
    if (upd.route == adapt::Route::kSelf) ++res.self_episodes;
    if (upd.has_self_prediction) {
      Count(&res.self_all, upd.self_prediction, answer->truth);
      if (upd.route == adapt::Route::kSelf) Count(&res.self_routed, upd.self_prediction, answer->truth);
    }
    res.total_steps += static_cast<long>(traj->steps.size());
    const NavGraph* g = ds.graphs.find(ep.scan);
    Prediction p;
    p.instr_id = ep.instr_id;
    for (int v : traj->path) p.trajectory.push_back(g->id(v));
    p.pred_obj_id = traj->pred_obj_id;
    preds.push_back(std::move(p));
    if (progress) progress(i + 1, n);
  }
  res.episodes = n;
  res.nav_ms = nav_ms / n;
  res.adapt_ms = adapt_ms / n;
  auto eval = Evaluate(ds.graphs, split, preds, ds.objects_or_null());
  if (!eval.ok()) return eval.status();
  res.eval = std::move(eval).value();
  return res;
}

}  // namespace atena
