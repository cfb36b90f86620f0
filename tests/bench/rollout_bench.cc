// Navigation cost per episode on a small generated world (D = 128 policy, untrained weights: the
// cost does not depend on their values), with and without ATENA's per-step bookkeeping (keeping
// π, H(π), s_t and the candidate features for the learner), and the learner's adaptation cost per
// episode (replay + MEO/SAL backward + AdamW step + weight export/apply), for the overhead targets.
// With a house memory: the same at equal paths, with a memory of a stated size (below).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <optional>

#include "common/memory/memory_codec.h"
#include "common/memory/memory_features.h"
#include "common/memory/memory_store.h"
#include "common/nav/dataset.h"
#include "common/nav/memory_observe.h"
#include "common/nav/roles.h"
#include "common/world/dataset_writer.h"
#include "common/world/phrasings.h"
#include "common/world/world_generator.h"

namespace atena {
namespace {

struct Env {
  std::string dir;
  Dataset ds;
  std::unique_ptr<ObservationEncoder> enc;
  Tokenizer tok;
  std::unique_ptr<model::Policy<float>> policy;
  std::vector<Trajectory> trajs;
  Env() {
    dir = (std::filesystem::temp_directory_path() / "atena_rollout_bench").string();
    world::WorldOptions o;
    o.train_houses = 4;
    o.unseen_houses = 2;
    o.write_meta = false;
    auto w = world::GenerateWorld(o);
    if (!w.ok() || !world::WriteWorld(*w, dir, true).ok()) std::abort();
    auto d = LoadDataset(WorldSpec(dir, Task::kR2R, {"val_unseen"}));
    if (!d.ok()) std::abort();
    ds = std::move(d).value();
    enc = std::make_unique<ObservationEncoder>(ds.objects_or_null(), 32);
    std::vector<std::string> texts;
    for (const auto& e : ds.split("val_unseen")->episodes) texts.push_back(e.instruction);
    tok = Tokenizer::Build(texts, 1);
    model::PolicyConfig c;
    c.vocab_size = tok.vocab_size();
    c.candidate_dim = enc->feature_dim();
    policy = std::make_unique<model::Policy<float>>(c);
  }
  ~Env() { std::filesystem::remove_all(dir); }
};

Env& TheEnv() {
  static Env* env = new Env();  // benchmark fixture shared by every case; never destroyed mid-run
  return *env;
}

void Navigate(benchmark::State& state, bool record) {
  Env& env = TheEnv();
  NavContext ctx{env.enc.get(), &env.tok};
  const auto& eps = env.ds.split("val_unseen")->episodes;
  model::Policy<float>::EpisodeCache cache;
  Trajectory traj;
  RolloutOptions ro;
  ro.record = record;
  size_t i = 0;
  long steps = 0;
  for (auto _ : state) {
    const Episode& ep = eps[i++ % eps.size()];
    if (!Rollout(*env.policy, ctx, *env.ds.graphs.find(ep.scan), ep, ro, nullptr, &cache, &traj).ok()) {
      state.SkipWithError("rollout failed");
      break;
    }
    steps += static_cast<long>(traj.path.size());
  }
  state.counters["steps/episode"] = static_cast<double>(steps) / state.iterations();
}
void BM_NavigateNoBookkeeping(benchmark::State& s) { Navigate(s, false); }
void BM_NavigateWithBookkeeping(benchmark::State& s) { Navigate(s, true); }
BENCHMARK(BM_NavigateNoBookkeeping)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NavigateWithBookkeeping)->Unit(benchmark::kMicrosecond);

// What an agent with --memory local pays per episode: the building's view, the episode's memory
// features (EpisodeMemory), navigation with the memory block, observing what it saw and feeding
// it to the store; against the same navigation without a memory. Both follow the teacher's path
// (an untrained policy's own choice of STOP would make the two walk different lengths), so the
// difference is the memory's cost at equal steps. `warm` episodes of the stream fill the store
// first: the memory a building has after that many (counters: its size when the warm-up ended;
// it keeps growing as the timed episodes feed it).
void NavigateTeacherPath(benchmark::State& state, bool with_memory) {
  Env& env = TheEnv();
  const int warm = static_cast<int>(state.range(0));
  ObservationEncoder enc(env.ds.objects_or_null(), 32);
  if (with_memory) enc.set_memory_version(memory::kMemoryLayoutVersion);
  model::PolicyConfig c;
  c.vocab_size = env.tok.vocab_size();
  c.candidate_dim = enc.feature_dim();
  const model::Policy<float> policy(c);
  const NavContext ctx{&enc, &env.tok};
  memory::MemoryStore store("bench", memory::MemoryMode::kLocal, memory::MemoryBounds{});
  const auto& eps = env.ds.split("val_unseen")->episodes;
  model::Policy<float>::EpisodeCache cache;
  model::Rng rng(1);
  Trajectory traj;
  RolloutOptions ro;
  ro.mode = ActionMode::kTeacherMix;
  ro.teacher_prob = 1.0;
  uint64_t uid = 0;
  auto one = [&](const Episode& ep) {
    const NavGraph& g = *env.ds.graphs.find(ep.scan);
    std::optional<memory::EpisodeMemory> em;
    if (with_memory) {
      em.emplace(store.View(ep.scan), ep.instruction, enc.memory_layout(), &enc.name_embedder(),
                 &world::CatalogObjectNames());
      ro.memory = &*em;
    }
    if (!Rollout(policy, ctx, g, ep, ro, &rng, &cache, &traj).ok()) std::abort();
    if (with_memory) {
      auto o = ObserveEpisode(enc, g, traj, ++uid);
      if (!o.ok()) std::abort();
      store.FeedOwn(*o);
    }
    return traj.path.size();
  };
  for (int i = 0; i < warm; ++i) one(eps[i % eps.size()]);
  size_t vps = 0, bytes = 0;
  for (const auto& [scan, m] : store.own_all()) {
    vps += m.visited().size() + m.frontier().size();
    bytes += memory::EncodeBuildingMemory(m).size();
  }
  const double buildings = static_cast<double>(std::max<size_t>(1, store.own_all().size()));
  size_t i = static_cast<size_t>(warm);
  long steps = 0;
  for (auto _ : state) steps += static_cast<long>(one(eps[i++ % eps.size()]));
  state.counters["steps/episode"] = static_cast<double>(steps) / state.iterations();
  state.counters["viewpoints/building"] = static_cast<double>(vps) / buildings;
  state.counters["KB/building"] = static_cast<double>(bytes) / 1024.0 / buildings;
}
void BM_NavigateTeacherPath(benchmark::State& s) { NavigateTeacherPath(s, false); }
void BM_NavigateTeacherPathWithMemory(benchmark::State& s) { NavigateTeacherPath(s, true); }
BENCHMARK(BM_NavigateTeacherPath)->Arg(0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NavigateTeacherPathWithMemory)->Arg(0)->Arg(200)->Arg(2000)->Unit(benchmark::kMicrosecond);

void BM_AtenaAdaptEpisode(benchmark::State& state) {
  Env& env = TheEnv();
  NavContext ctx{env.enc.get(), &env.tok};
  adapt::AdaptConfig ac;
  ac.method = adapt::Method::kAtena;
  auto learner = LearnerCore::Create(*env.policy, ac, {});
  AgentCore agent(*env.policy, ctx, &env.ds.graphs);
  const auto& eps = env.ds.split("val_unseen")->episodes;
  std::vector<Trajectory> trajs;
  for (size_t i = 0; i < 64 && i < eps.size(); ++i) trajs.push_back(*agent.Navigate(eps[i]));
  size_t i = 0;
  WeightsUpdate w;
  for (auto _ : state) {
    const Trajectory& t = trajs[i++ % trajs.size()];
    auto r = (*learner)->Apply(t, (i % 2) ? std::optional<bool>(true) : std::nullopt);
    benchmark::DoNotOptimize(r.loss);
    (*learner)->ExportWeights(&w);
    if (!agent.ApplyWeights(w).ok()) std::abort();
  }
}
BENCHMARK(BM_AtenaAdaptEpisode)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
