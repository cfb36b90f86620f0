// Loading the real connectivity graphs and scoring predictions. Real-data benchmarks report an
// error (and do nothing) when ../shared/vln is absent; the synthetic one always runs.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "common/core/json_file.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"
#include "common/metrics/eval_files.h"
#include "common/metrics/evaluator.h"

namespace atena {
namespace {

const std::string kVln = ATENA_SOURCE_DIR "/../shared/vln";
const std::string kConnectivity = kVln + "/matterport3d/connectivity";
const std::string kR2RValSeen = kVln + "/r2r/R2R_val_seen.json";
const std::string kR2RTrain = kVln + "/r2r/R2R_train.json";
const std::string kReverieValSeen = kVln + "/reverie/data_v2/REVERIE_val_seen.json";

bool HaveData(benchmark::State& state) {
  if (std::filesystem::exists(kConnectivity)) return true;
  state.SkipWithError(("no real data at " + kVln).c_str());
  return false;
}

// All 90 scans, loaded once and shared by the scoring benchmarks.
const GraphSet& AllGraphs() {
  static const GraphSet* const kGraphs = [] {
    auto g = GraphSet::LoadDir(kConnectivity);
    return g.ok() ? new GraphSet(std::move(*g)) : new GraphSet();
  }();
  return *kGraphs;
}

EpisodeSet LoadOrEmpty(const std::string& path, Task task) {
  auto e = LoadEpisodes(path, task);
  return e.ok() ? std::move(*e) : EpisodeSet{};
}

// The reference path, then a seeded random walk of `tail` steps along graph edges (so DTW and
// CLS see paths longer than the reference, as real agents' are).
std::vector<Prediction> Walks(const GraphSet& graphs, const EpisodeSet& set, size_t limit, int tail) {
  std::mt19937 rng(1);
  std::vector<Prediction> preds;
  for (const Episode& e : set.episodes) {
    if (preds.size() == limit) break;
    Prediction p{e.instr_id, e.path, e.obj_id};
    const NavGraph* g = graphs.find(e.scan);
    int at = g->index_of(e.path.back());
    for (int k = 0; k < tail; ++k) {
      const auto& nb = g->neighbors(at);
      if (nb.empty()) break;
      at = nb[std::uniform_int_distribution<size_t>(0, nb.size() - 1)(rng)];
      p.trajectory.push_back(g->id(at));
    }
    preds.push_back(std::move(p));
  }
  return preds;
}

void BM_LoadAllConnectivity(benchmark::State& state) {
  if (!HaveData(state)) return;
  for (auto _ : state) {
    auto g = GraphSet::LoadDir(kConnectivity);
    if (!g.ok()) {
      state.SkipWithError(g.status().message().c_str());
      return;
    }
    benchmark::DoNotOptimize(g->size());
  }
}
BENCHMARK(BM_LoadAllConnectivity)->Unit(benchmark::kMillisecond)->Iterations(3);

void RunEvaluate(benchmark::State& state, const EpisodeSet& episodes, const std::vector<Prediction>& preds,
                 const ObjectIndex* objects) {
  for (auto _ : state) {
    auto r = Evaluate(AllGraphs(), episodes, preds, objects);
    if (!r.ok()) {
      state.SkipWithError(r.message().c_str());
      return;
    }
    benchmark::DoNotOptimize(r->mean.spl);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * preds.size()));
  state.counters["episodes"] = static_cast<double>(preds.size());
}

// R2R val_seen: every instruction's reference path (1,021 predictions).
void BM_EvaluateR2RValSeen(benchmark::State& state) {
  if (!HaveData(state)) return;
  static const EpisodeSet episodes = LoadOrEmpty(kR2RValSeen, Task::kR2R);
  static const std::vector<Prediction> preds = Walks(AllGraphs(), episodes, SIZE_MAX, 0);
  RunEvaluate(state, episodes, preds, nullptr);
}
BENCHMARK(BM_EvaluateR2RValSeen)->Unit(benchmark::kMillisecond);

// 2,349 R2R train instructions, each the reference path plus an 8-step wander.
void BM_EvaluateR2R2349(benchmark::State& state) {
  if (!HaveData(state)) return;
  static const EpisodeSet episodes = LoadOrEmpty(kR2RTrain, Task::kR2R);
  static const std::vector<Prediction> preds = Walks(AllGraphs(), episodes, 2349, 8);
  RunEvaluate(state, episodes, preds, nullptr);
}
BENCHMARK(BM_EvaluateR2R2349)->Unit(benchmark::kMillisecond);

// REVERIE val_seen (1,384 predictions), reference path plus a 4-step wander, grounded.
void BM_EvaluateReverieValSeen(benchmark::State& state) {
  if (!HaveData(state)) return;
  static const EpisodeSet episodes = LoadOrEmpty(kReverieValSeen, Task::kReverie);
  static const ObjectIndex objects = [] {
    std::vector<std::string> scans;
    for (const PathEntry& p : episodes.paths) scans.push_back(p.scan);
    auto o = ObjectIndex::Load(kVln + "/reverie/BBox", scans);
    return o.ok() ? std::move(*o) : ObjectIndex();
  }();
  static const std::vector<Prediction> preds = Walks(AllGraphs(), episodes, SIZE_MAX, 4);
  RunEvaluate(state, episodes, preds, &objects);
}
BENCHMARK(BM_EvaluateReverieValSeen)->Unit(benchmark::kMillisecond);

// Everything atena-eval does for R2R val_seen: parse episodes and predictions, load the 56 scans
// they name, score.
void BM_EvaluateFilesR2RValSeen(benchmark::State& state) {
  if (!HaveData(state)) return;
  const std::string preds_path =
      (std::filesystem::temp_directory_path() / "atena_eval_bench_r2r_val_seen.json").string();
  {
    const EpisodeSet episodes = LoadOrEmpty(kR2RValSeen, Task::kR2R);
    const Status st = WriteJsonFile(preds_path, PredictionsToJson(Walks(AllGraphs(), episodes, SIZE_MAX, 0)));
    if (!st.ok()) {
      state.SkipWithError(st.message().c_str());
      return;
    }
  }
  const EvalFiles files{kConnectivity, kR2RValSeen, preds_path, Task::kR2R, ""};
  for (auto _ : state) {
    auto r = EvaluateFiles(files);
    if (!r.ok()) {
      state.SkipWithError(r.message().c_str());
      break;
    }
    benchmark::DoNotOptimize(r->mean.spl);
  }
  std::filesystem::remove(preds_path);
}
BENCHMARK(BM_EvaluateFilesR2RValSeen)->Unit(benchmark::kMillisecond)->Iterations(3);

// No data needed: a 20×20 grid scan, 2,349 episodes with 6-viewpoint references and 15-step walks.
void BM_EvaluateSynthetic2349(benchmark::State& state) {
  constexpr int kSide = 20;
  std::vector<Viewpoint> vps;
  std::vector<std::pair<int, int>> edges;
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x) {
      const int i = y * kSide + x;
      vps.push_back({"vp" + std::to_string(i), Eigen::Vector3d(2.0 * x, 2.0 * y, 0.0), 1.5});
      if (x + 1 < kSide) edges.emplace_back(i, i + 1);
      if (y + 1 < kSide) edges.emplace_back(i, i + kSide);
    }
  auto built = NavGraph::Build("grid", std::move(vps), edges);
  if (!built.ok()) {
    state.SkipWithError(built.status().message().c_str());
    return;
  }
  GraphSet graphs;
  graphs.Add(std::move(*built));
  const NavGraph& g = *graphs.find("grid");
  std::mt19937 rng(3);
  auto walk = [&](int from, int steps) {
    std::vector<std::string> w = {g.id(from)};
    for (int k = 0; k < steps; ++k) {
      const auto& nb = g.neighbors(from);
      from = nb[std::uniform_int_distribution<size_t>(0, nb.size() - 1)(rng)];
      w.push_back(g.id(from));
    }
    return w;
  };
  EpisodeSet episodes;
  std::vector<Prediction> preds;
  for (int k = 0; k < 2349; ++k) {
    Episode e;
    e.instr_id = std::to_string(k) + "_0";
    e.scan = "grid";
    e.path = walk(std::uniform_int_distribution<int>(0, g.size() - 1)(rng), 5);
    preds.push_back({e.instr_id, walk(g.index_of(e.path.front()), 15), -1});
    episodes.by_instr_id[e.instr_id] = k;
    episodes.episodes.push_back(std::move(e));
  }
  for (auto _ : state) {
    auto r = Evaluate(graphs, episodes, preds);
    if (!r.ok()) {
      state.SkipWithError(r.message().c_str());
      return;
    }
    benchmark::DoNotOptimize(r->mean.spl);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * preds.size()));
}
BENCHMARK(BM_EvaluateSynthetic2349)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
