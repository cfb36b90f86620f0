#include "common/nav/self_head_data.h"

#include <atomic>
#include <map>
#include <optional>
#include <thread>

#include "common/adapt/replay.h"
#include "common/core/hash.h"
#include "common/memory/memory_features.h"
#include "common/nav/experiment.h"
#include "common/nav/memory_observe.h"
#include "common/nav/oracle.h"
#include "common/nav/policy_eval.h"
#include "common/world/phrasings.h"

namespace atena {

Result<HeadRollouts> CollectHeadRollouts(const model::Policy<float>& policy, const NavContext& ctx,
                                         const GraphSet& graphs, const EpisodeSet& episodes,
                                         const ObjectIndex* objects, const HeadRolloutOptions& opt,
                                         const std::function<void(int, int)>& progress) {
  int n = static_cast<int>(episodes.episodes.size());
  if (opt.max_episodes > 0) n = std::min(n, opt.max_episodes);
  if (n == 0) return Status::InvalidArgument("self head data: no episodes");
  if (episodes.task == Task::kReverie && objects == nullptr)
    return Status::InvalidArgument("self head data: REVERIE needs object annotations");
  ATENA_ASSIGN_OR_RETURN(auto graphs_of, EpisodeGraphs(graphs, episodes, n));
  const std::vector<const NavGraph*> g = std::move(graphs_of);
  const ScriptedOracle oracle(&graphs, &episodes, objects, OracleConfig{});
  HeadRollouts out;
  out.data.states.resize(n, policy.config().dim);
  out.data.success.assign(n, 0);
  out.instr_ids.resize(n);
  out.path_index.resize(n);
  std::vector<Prediction> preds(n);
  std::vector<Status> errors(n);
  std::atomic<int> next{0}, done{0};
  // A policy that reads the house memory meets at deployment each building's memory as that
  // building's earlier episodes left it: its head data is rolled out the same way, one building's
  // episodes in a seeded stream order with the memory carried over (a worker per building).
  const bool with_memory = ctx.encoder->memory_layout().cols() > 0;
  std::vector<std::vector<int>> buildings;
  if (with_memory) {
    std::map<std::string, size_t> slot;
    for (int i : EpisodeOrder(static_cast<size_t>(n), opt.seed, 0)) {
      auto [it, fresh] = slot.try_emplace(episodes.episodes[i].scan, buildings.size());
      if (fresh) buildings.emplace_back();
      buildings[it->second].push_back(i);
    }
  }
  const memory::MemoryBounds bounds;
  auto one = [&](int i, model::Policy<float>::EpisodeCache* cache, Trajectory* traj,
                 memory::BuildingMemory* house) {
    const Episode& ep = episodes.episodes[i];
    model::Rng rng(SplitMix64(opt.seed ^ SplitMix64(static_cast<uint64_t>(i))));
    RolloutOptions ro;
    ro.max_steps = opt.max_steps;
    ro.mode = opt.mode == ActionMode::kSample ? ActionMode::kSample : ActionMode::kGreedy;
    std::optional<memory::EpisodeMemory> em;
    if (house != nullptr) {
      em.emplace(house, ep.instruction, ctx.encoder->memory_layout(), &ctx.encoder->name_embedder(),
                 &world::CatalogObjectNames());
      ro.memory = &*em;
    }
    if (Status st = Rollout(policy, ctx, *g[i], ep, ro, &rng, cache, traj); !st.ok()) {
      errors[i] = st;
      return;
    }
    // The rollout's own forward pass is the one the adapter replays from the trajectory with the
    // same weights (tests/common/self_head_train_test.cc checks they agree bit for bit), so its
    // mean state is the head's test-time input without a second forward pass.
    out.data.states.row(i) = adapt::MeanState(*cache);
    auto truth = oracle.Truth(*traj);
    if (truth.ok())
      out.data.success[i] = *truth ? 1 : 0;
    else
      errors[i] = truth.status();
    out.instr_ids[i] = ep.instr_id;
    out.path_index[i] = ep.path_index;
    Prediction& p = preds[i];
    p.instr_id = traj->instr_id;
    for (int v : traj->path) p.trajectory.push_back(g[i]->id(v));
    p.pred_obj_id = traj->pred_obj_id;
    if (house != nullptr) {
      auto seen = ObserveEpisode(*ctx.encoder, *g[i], *traj, static_cast<uint64_t>(i) + 1);
      if (!seen.ok()) {
        errors[i] = seen.status();
        return;
      }
      house->Feed(*seen, bounds);
    }
  };
  auto work = [&](bool report) {
    model::Policy<float>::EpisodeCache cache;
    Trajectory traj;
    if (with_memory) {
      for (size_t b; (b = static_cast<size_t>(next.fetch_add(1))) < buildings.size();) {
        memory::BuildingMemory house(episodes.episodes[buildings[b].front()].scan);
        for (int i : buildings[b]) {
          one(i, &cache, &traj, &house);
          const int d = done.fetch_add(1) + 1;
          if (report && progress) progress(d, n);
        }
      }
      return;
    }
    for (int i; (i = next.fetch_add(1)) < n;) {
      one(i, &cache, &traj, nullptr);
      const int d = done.fetch_add(1) + 1;
      if (report && progress) progress(d, n);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, opt.threads); ++t) pool.emplace_back(work, false);
  work(true);
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (!e.ok()) return e;
  ATENA_ASSIGN_OR_RETURN(auto eval, Evaluate(graphs, episodes, preds, objects));
  out.eval = std::move(eval);
  for (int i = 0; i < n; ++i)
    if ((out.eval.episodes[i].scores.sr > 0.5) != static_cast<bool>(out.data.success[i]))
      return Status::Internal("self head data: episode " + out.instr_ids[i] +
                              ": the oracle and the evaluator disagree about its success");
  return out;
}

}  // namespace atena
