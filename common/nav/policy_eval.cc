#include "common/nav/policy_eval.h"

#include <atomic>
#include <thread>

namespace atena {

Result<std::vector<const NavGraph*>> EpisodeGraphs(const GraphSet& graphs, const EpisodeSet& episodes,
                                                   int n) {
  std::vector<const NavGraph*> g(n);
  for (int i = 0; i < n; ++i) {
    const Episode& ep = episodes.episodes[i];
    auto got = graphs.get(ep.scan);
    if (!got.ok()) return got.status().WithContext("episode " + ep.instr_id);
    g[i] = *got;
    if (g[i]->index_of(ep.path.front()) < 0 || g[i]->index_of(ep.path.back()) < 0)
      return Status::Corruption("episode " + ep.instr_id + ": path viewpoint not in scan " + ep.scan);
  }
  return g;
}

Result<EvalResult> EvaluatePolicy(const model::Policy<float>& policy, const NavContext& ctx,
                                  const GraphSet& graphs, const EpisodeSet& episodes,
                                  const ObjectIndex* objects, const PolicyEvalOptions& opt,
                                  std::vector<Prediction>* preds_out) {
  int n = static_cast<int>(episodes.episodes.size());
  if (opt.max_episodes > 0) n = std::min(n, opt.max_episodes);
  if (n == 0) return Status::InvalidArgument("no episodes to evaluate");
  auto graphs_of = EpisodeGraphs(graphs, episodes, n);
  if (!graphs_of.ok()) return graphs_of.status();
  const std::vector<const NavGraph*> g = std::move(graphs_of).value();
  std::vector<Prediction> preds(n);
  std::vector<Status> errors(n);
  std::atomic<int> next{0};
  auto work = [&] {
    model::Policy<float>::EpisodeCache cache;
    Trajectory traj;
    RolloutOptions ro;
    ro.max_steps = opt.max_steps;
    for (int i; (i = next.fetch_add(1)) < n;) {
      errors[i] = Rollout(policy, ctx, *g[i], episodes.episodes[i], ro, nullptr, &cache, &traj);
      if (!errors[i].ok()) continue;
      Prediction& p = preds[i];
      p.instr_id = traj.instr_id;
      p.trajectory.clear();
      for (int v : traj.path) p.trajectory.push_back(g[i]->id(v));
      p.pred_obj_id = traj.pred_obj_id;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, opt.threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (const Status& e : errors) ATENA_RETURN_IF_ERROR(e);
  auto result = Evaluate(graphs, episodes, preds, objects);
  if (preds_out) *preds_out = std::move(preds);
  return result;
}

}  // namespace atena
