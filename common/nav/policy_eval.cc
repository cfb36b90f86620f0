#include "common/nav/policy_eval.h"

#include <atomic>
#include <map>
#include <optional>
#include <thread>

#include "common/nav/memory_observe.h"
#include "common/world/phrasings.h"

namespace atena {

Result<std::vector<const NavGraph*>> EpisodeGraphs(const GraphSet& graphs, const EpisodeSet& episodes,
                                                   int n) {
  std::vector<const NavGraph*> g(n);
  for (int i = 0; i < n; ++i) {
    const Episode& ep = episodes.episodes[i];
    ATENA_ASSIGN_OR_RETURN_WITH(auto got, graphs.get(ep.scan), "episode " + ep.instr_id);
    g[i] = got;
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
  ATENA_ASSIGN_OR_RETURN(auto graphs_of, EpisodeGraphs(graphs, episodes, n));
  const std::vector<const NavGraph*> g = std::move(graphs_of);
  std::vector<Prediction> preds(n);
  std::vector<Status> errors(n);
  // Work units: single episodes, or (persistent memory) a building's episodes in file order.
  std::vector<std::vector<int>> units;
  const bool persistent = opt.persistent_memory && ctx.encoder->memory_layout().cols() > 0;
  if (persistent) {
    std::map<std::string, int> unit_of;
    for (int i = 0; i < n; ++i) {
      auto [it, fresh] = unit_of.try_emplace(episodes.episodes[i].scan, static_cast<int>(units.size()));
      if (fresh) units.emplace_back();
      units[it->second].push_back(i);
    }
  } else {
    for (int i = 0; i < n; ++i) units.push_back({i});
  }
  std::atomic<int> next{0};
  auto work = [&] {
    model::Policy<float>::EpisodeCache cache;
    Trajectory traj;
    RolloutOptions ro;
    ro.max_steps = opt.max_steps;
    for (int u; (u = next.fetch_add(1)) < static_cast<int>(units.size());) {
      memory::BuildingMemory house(episodes.episodes[units[u].front()].scan);
      for (int i : units[u]) {
        std::optional<memory::EpisodeMemory> em;
        if (persistent) {
          em.emplace(&house, episodes.episodes[i].instruction, ctx.encoder->memory_layout(),
                     &ctx.encoder->name_embedder(), &world::CatalogObjectNames());
          ro.memory = &*em;
        }
        errors[i] = Rollout(policy, ctx, *g[i], episodes.episodes[i], ro, nullptr, &cache, &traj);
        ro.memory = nullptr;
        if (!errors[i].ok()) continue;
        if (persistent) {
          auto seen = ObserveEpisode(*ctx.encoder, *g[i], traj, static_cast<uint64_t>(i) + 1);
          if (!seen.ok()) {
            errors[i] = seen.status();
            continue;
          }
          house.Feed(*seen, memory::MemoryBounds{});
        }
        Prediction& p = preds[i];
        p.instr_id = traj.instr_id;
        p.trajectory.clear();
        for (int v : traj.path) p.trajectory.push_back(g[i]->id(v));
        p.pred_obj_id = traj.pred_obj_id;
      }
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
