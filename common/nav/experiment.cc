#include "common/nav/experiment.h"

#include <chrono>
#include <iterator>
#include <map>
#include <memory>
#include <numeric>
#include <utility>

#include "common/memory/memory_codec.h"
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

const char* ExperimentMemoryName(ExperimentMemory m) {
  switch (m) {
    case ExperimentMemory::kOff:
      return "off";
    case ExperimentMemory::kEpisode:
      return "episode";
    case ExperimentMemory::kLocal:
      return "local";
    case ExperimentMemory::kShared:
      return "shared";
  }
  return "off";
}

std::optional<ExperimentMemory> ParseExperimentMemory(const std::string& s) {
  for (auto m : {ExperimentMemory::kOff, ExperimentMemory::kEpisode, ExperimentMemory::kLocal,
                 ExperimentMemory::kShared})
    if (s == ExperimentMemoryName(m)) return m;
  return std::nullopt;
}

std::vector<int> EpisodeOrder(size_t num_episodes, uint64_t order_seed, int max_episodes) {
  std::vector<int> order(num_episodes);
  std::iota(order.begin(), order.end(), 0);
  model::Rng rng(order_seed);
  for (int i = static_cast<int>(order.size()) - 1; i > 0; --i)
    std::swap(order[i], order[rng.UniformInt(i + 1)]);
  if (max_episodes > 0 && static_cast<size_t>(max_episodes) < order.size()) order.resize(max_episodes);
  return order;
}

std::vector<int> BuildingPartition(const EpisodeSet& split, const std::vector<int>& order, int index,
                                   int count) {
  std::vector<int> out;
  std::map<std::string, int> seen;
  for (int i : order)
    if (seen[split.episodes[i].scan]++ % count == index) out.push_back(i);
  return out;
}

namespace {
// The passes' scores as one result: per-episode scores in stream order, and the mean of the
// pass means (exact up to rounding, since every pass scores the same number of episodes).
EvalResult Concatenate(std::vector<EvalResult> passes) {
  EvalResult all;
  all.task = passes.front().task;
  const double k = static_cast<double>(passes.size());
  for (auto& p : passes) {
    all.count += p.count;
    for (auto [sum, x] : {std::pair{&all.mean.tl, p.mean.tl},
                          {&all.mean.ne, p.mean.ne},
                          {&all.mean.sr, p.mean.sr},
                          {&all.mean.osr, p.mean.osr},
                          {&all.mean.spl, p.mean.spl},
                          {&all.mean.ndtw, p.mean.ndtw},
                          {&all.mean.sdtw, p.mean.sdtw},
                          {&all.mean.cls, p.mean.cls},
                          {&all.mean.rgs, p.mean.rgs},
                          {&all.mean.rgspl, p.mean.rgspl}})
      *sum += x / k;
    all.episodes.insert(all.episodes.end(), std::make_move_iterator(p.episodes.begin()),
                        std::make_move_iterator(p.episodes.end()));
  }
  return all;
}
}  // namespace

Result<ExperimentResult> RunExperiment(const model::Policy<float>& base, const NavContext& ctx,
                                       const Dataset& ds, const EpisodeSet& split,
                                       const ExperimentConfig& cfg,
                                       const std::function<void(int, int)>& progress) {
  ATENA_RETURN_IF_ERROR(ValidateOracleConfig(cfg.oracle));
  if (cfg.passes < 1)
    return Status::InvalidArgument("experiment: passes must be >= 1, got " + std::to_string(cfg.passes));
  int n = static_cast<int>(split.episodes.size());
  if (cfg.max_episodes > 0) n = std::min(n, cfg.max_episodes);
  if (n == 0) return Status::InvalidArgument("experiment: the split has no episodes");
  const std::vector<int> order = EpisodeOrder(split.episodes.size(), cfg.order_seed, n);
  const int total = n * cfg.passes;

  adapt::SamplingConfig sampling = cfg.sampling;
  sampling.total_episodes = total;  // consecutive sampling: the whole stream, every pass
  ATENA_ASSIGN_OR_RETURN(auto learner,
                         LearnerCore::Create(base, cfg.adapt, sampling,
                                             cfg.adapt.use_pretrained_head ? cfg.pretrained_head : nullptr));
  AgentCore agent(base, ctx, &ds.graphs, cfg.max_steps);
  ScriptedOracle oracle(&ds.graphs, &split, ds.objects_or_null(), cfg.oracle);
  const bool memory_on = cfg.memory != ExperimentMemory::kOff;
  if (memory_on != agent.uses_memory())
    return Status::InvalidArgument(agent.uses_memory()
                                       ? "experiment: the policy reads a house memory: choose a memory mode"
                                       : "experiment: the policy has no memory block: memory must be off");
  if (cfg.memory_agents < 1)
    return Status::InvalidArgument("experiment: memory_agents must be >= 1, got " +
                                   std::to_string(cfg.memory_agents));
  ATENA_RETURN_IF_ERROR(memory::ValidateBounds(cfg.memory_bounds));
  const bool persistent = cfg.memory == ExperimentMemory::kLocal || cfg.memory == ExperimentMemory::kShared;
  std::vector<std::unique_ptr<memory::MemoryStore>> stores;
  auto reset_memory = [&] {
    stores.clear();
    const auto mode =
        cfg.memory == ExperimentMemory::kShared ? memory::MemoryMode::kShared : memory::MemoryMode::kLocal;
    for (int k = 0; k < cfg.memory_agents; ++k)
      stores.push_back(
          std::make_unique<memory::MemoryStore>("agent-" + std::to_string(k + 1), mode, cfg.memory_bounds));
  };
  std::map<std::string, int> building_runs;

  ExperimentResult res;
  res.building_rank.reserve(total);
  res.success.reserve(total);
  res.self_prob.reserve(total);
  res.self_truth.reserve(total);
  std::vector<EvalResult> pass_evals;
  std::vector<Prediction> preds;
  preds.reserve(n);
  WeightsUpdate weights;
  double nav_ms = 0, adapt_ms = 0;
  for (int pass = 0; pass < cfg.passes; ++pass) {
    PassResult pr;
    preds.clear();
    reset_memory();  // a repeated stream starts with an empty memory: no pass sees its own past
    building_runs.clear();
    for (int i = 0; i < n; ++i) {
      const int index = pass * n + i;
      const Episode& ep = split.episodes[order[i]];
      const int rank = building_runs[ep.scan]++;
      res.building_rank.push_back(rank);
      memory::MemoryStore* store = stores[rank % cfg.memory_agents].get();
      auto t0 = std::chrono::steady_clock::now();
      ATENA_ASSIGN_OR_RETURN(auto traj, agent.Navigate(ep, persistent ? store->View(ep.scan) : nullptr));
      if (persistent) {
        ATENA_ASSIGN_OR_RETURN(auto seen, agent.Observe(traj, (static_cast<uint64_t>(pass) << 32) |
                                                                  static_cast<uint64_t>(i + 1)));
        const memory::BuildingMemory* changed = store->FeedOwn(seen);
        if (changed != nullptr && cfg.memory == ExperimentMemory::kShared)
          for (auto& other : stores)
            if (other.get() != store) other->PutPeer(store->writer_id(), *changed);
      }
      nav_ms += MsSince(t0);

      auto t1 = std::chrono::steady_clock::now();
      std::optional<bool> label;
      const bool ask = learner->WantsHuman(traj, index);
      ATENA_ASSIGN_OR_RETURN(auto answer, oracle.Answer(traj));
      if (ask) {
        label = answer.success;
        ++pr.human_episodes;
        pr.person_seconds += answer.latency_s;
        res.human_steps += static_cast<long>(traj.steps.size());
        if (answer.success != answer.truth) ++res.human_label_errors;
      }
      auto upd = learner->Apply(traj, label);
      if (upd.updated) ++res.updated_episodes;
      if (upd.rolled_back) ++pr.rollbacks;
      // A rollback changes the weights even when the label itself updated nothing.
      if (upd.updated || upd.rolled_back) {
        learner->ExportWeights(&weights);
        auto st = agent.ApplyWeights(weights);  // sync mode: before the next episode
        if (!st.ok()) return st;
      }
      adapt_ms += MsSince(t1);
      const bool self_used = upd.route == adapt::Route::kSelf && !upd.gated;
      if (upd.route == adapt::Route::kSelf) ++res.self_episodes;
      if (upd.gated) ++res.gated_episodes;
      if (upd.has_self_prediction) {
        Count(&res.self_all, upd.self_prediction, answer.truth);
        if (self_used) Count(&res.self_routed, upd.self_prediction, answer.truth);
        res.self_prob.push_back(upd.self_prob);
        res.self_truth.push_back(answer.truth ? 1 : 0);
      }
      pr.steps += static_cast<long>(traj.steps.size());
      const NavGraph* g = ds.graphs.find(ep.scan);
      Prediction p;
      p.instr_id = ep.instr_id;
      for (int v : traj.path) p.trajectory.push_back(g->id(v));
      p.pred_obj_id = traj.pred_obj_id;
      preds.push_back(std::move(p));
      if (progress) progress(index + 1, total);
    }
    ATENA_ASSIGN_OR_RETURN(auto eval, Evaluate(ds.graphs, split, preds, ds.objects_or_null()));
    for (const auto& e : eval.episodes) res.success.push_back(e.scores.sr > 0.5 ? 1 : 0);
    pr.episodes = n;
    pr.eval.task = eval.task;
    pr.eval.count = eval.count;
    pr.eval.mean = eval.mean;
    res.human_episodes += pr.human_episodes;
    res.rollbacks += pr.rollbacks;
    res.total_steps += pr.steps;
    res.person_seconds += pr.person_seconds;
    res.passes.push_back(std::move(pr));
    pass_evals.push_back(std::move(eval));
  }
  if (persistent) {
    int buildings = 0;
    for (const auto& [scan, runs] : building_runs) {
      const memory::BuildingMemory* m = stores.front()->View(scan);
      if (m == nullptr) continue;
      ++buildings;
      res.memory_entries_mean += static_cast<double>(m->entries());
      res.memory_entries_max = std::max(res.memory_entries_max, static_cast<double>(m->entries()));
      res.memory_bytes_mean += static_cast<double>(memory::EncodeBuildingMemory(*m).size());
    }
    if (buildings > 0) {
      res.memory_entries_mean /= buildings;
      res.memory_bytes_mean /= buildings;
    }
  }
  res.episodes = total;
  res.nav_ms = nav_ms / total;
  res.adapt_ms = adapt_ms / total;
  res.eval = pass_evals.size() == 1 ? std::move(pass_evals.front()) : Concatenate(std::move(pass_evals));
  return res;
}

}  // namespace atena
