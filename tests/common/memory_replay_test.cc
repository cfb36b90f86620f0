// The house memory uses only what agents observed: a stream's observations, replayed into a fresh
// memory with nothing else (no navigation graph at all, an object index cut down to the objects
// the observations list), rebuild the live run's memory exactly and every memory feature each
// step read, bit for bit. And the experiment's memory protocols: passes start empty, one agent's
// shared memory is its local one, the checkpoint and the tools refuse a mismatch.
#include <gtest/gtest.h>

#include <map>

#include "common/adapt/replay.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/memory/memory_store.h"
#include "common/nav/experiment.h"
#include "common/nav/memory_observe.h"
#include "common/nav/roles.h"
#include "common/nav/self_head_data.h"
#include "common/world/phrasings.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using RowBlock = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct MemoryWorld {
  testing::TempDir dir;
  Dataset ds;
  Tokenizer tok;
  std::unique_ptr<ObservationEncoder> enc;
  std::unique_ptr<model::Policy<float>> policy;
  const EpisodeSet& unseen() const { return *ds.split("val_unseen"); }
};

std::unique_ptr<MemoryWorld> LoadMemoryWorld() {
  auto w = std::make_unique<MemoryWorld>();
  testing::WorldSize size;
  size.r2r = {4, 2, 10};
  EXPECT_TRUE(testing::WriteGeneratedWorld(w->dir.path(), size).ok());
  auto ds = LoadDataset(WorldSpec(w->dir.path(), Task::kR2R, {"val_unseen"}));
  EXPECT_TRUE(ds.ok()) << ds.message();
  w->ds = std::move(ds).value();
  w->tok = testing::TokenizerOf(w->unseen(), 1);
  w->enc = std::make_unique<ObservationEncoder>(w->ds.objects_or_null(), 8);
  w->enc->set_memory_version(memory::kMemoryLayoutVersion);
  w->policy =
      std::make_unique<model::Policy<float>>(MakePolicyConfig(testing::PolicySize{}, w->tok, *w->enc));
  return w;
}

struct Recorded {
  const Episode* ep;
  Trajectory traj;
  memory::EpisodeObservations seen;
  memory::BuildingMemory before;
};

TEST(MemoryReplay, ObservationsAloneRebuildTheMemoryAndEveryFeature) {
  auto w = LoadMemoryWorld();
  NavContext ctx{w->enc.get(), &w->tok};
  AgentCore agent(*w->policy, ctx, &w->ds.graphs);
  memory::MemoryStore store("agent-1", memory::MemoryMode::kLocal, {});
  std::vector<Recorded> run;
  const auto order = EpisodeOrder(w->unseen().episodes.size(), 3, 0);
  for (size_t i = 0; i < order.size(); ++i) {
    const Episode& ep = w->unseen().episodes[order[i]];
    const memory::BuildingMemory* view = store.View(ep.scan);
    Recorded r{&ep, {}, {}, view ? *view : memory::BuildingMemory(ep.scan)};
    auto traj = agent.Navigate(ep, view);
    ASSERT_TRUE(traj.ok()) << traj.message();
    auto seen = agent.Observe(*traj, i + 1);
    ASSERT_TRUE(seen.ok()) << seen.message();
    store.FeedOwn(*seen);
    r.traj = std::move(traj).value();
    r.seen = std::move(seen).value();
    run.push_back(std::move(r));
  }
  ASSERT_GT(run.size(), 50u);

  // The objects the observations list, and nothing else, as the object index of the replay.
  ObjectIndex cut;
  for (const auto& r : run)
    for (const auto& s : r.seen.steps) {
      std::vector<ObjectView> objs;
      for (const auto& o : s.objects) {
        ObjectView v{o.obj_id, o.name, {}, {}};
        for (int b = 0; b < memory::kNumMemoryViews; ++b)
          if (o.views >> b & 1) v.visible_pos.push_back(b);
        objs.push_back(v);
      }
      ASSERT_TRUE(
          cut.AddViewpoint(r.seen.scan, s.vp, ObjectIndex::ViewpointToJson(s.vp, objs), "replay").ok());
    }
  ObservationEncoder cut_enc(&cut, 8);
  cut_enc.set_memory_version(memory::kMemoryLayoutVersion);
  const memory::MemoryLayout& layout = cut_enc.memory_layout();
  ASSERT_EQ(layout.cols(), w->enc->memory_layout().cols());

  std::map<std::string, memory::BuildingMemory> replay;
  long steps = 0, nonzero_goal = 0, visited_cands = 0;
  for (const auto& r : run) {
    auto [it, fresh] = replay.try_emplace(r.seen.scan, memory::BuildingMemory(r.seen.scan));
    memory::BuildingMemory& mem = it->second;
    ASSERT_EQ(mem.visited(), r.before.visited()) << r.ep->instr_id;
    ASSERT_EQ(mem.frontier(), r.before.frontier()) << r.ep->instr_id;
    const memory::EpisodeMemory em(&mem, r.ep->instruction, layout, &cut_enc.name_embedder(),
                                   &world::CatalogObjectNames());
    ASSERT_LE(r.traj.steps.size(), r.seen.steps.size());
    for (size_t t = 0; t < r.traj.steps.size(); ++t) {
      const auto& s = r.seen.steps[t];
      std::vector<std::string> ids;
      std::vector<double> lengths;
      const Eigen::Vector3d here(s.pos.x, s.pos.y, s.pos.z);
      for (const auto& n : s.neighbours) {
        ids.push_back(n.id);
        lengths.push_back((here - Eigen::Vector3d(n.pos.x, n.pos.y, n.pos.z)).norm());
      }
      RowBlock block(ids.size() + 1, layout.cols());
      em.Fill(s.vp, ids, lengths, block);
      const auto& live = r.traj.steps[t].features;
      ASSERT_EQ(live.rows(), block.rows());
      const RowBlock live_block = live.rightCols(layout.cols());
      ASSERT_TRUE(live_block == block) << r.ep->instr_id << " step " << t;
      ++steps;
      nonzero_goal += block.col(7).sum() > 0;
      visited_cands += block.col(0).sum() > 0;
    }
    mem.Feed(r.seen, {});
  }
  for (const auto& [scan, m] : replay) {
    ASSERT_NE(store.own(scan), nullptr);
    EXPECT_EQ(m, *store.own(scan));
  }
  // The comparison had something to compare: remembered candidates and reachable goal phrases.
  EXPECT_GT(visited_cands, steps / 2);
  EXPECT_GT(nonzero_goal, 10);
}

// The learner replays an episode from its Trajectory alone: the memory inputs each step used are
// in the recorded features (the block after the geometry), so its forward pass is the agent's to
// the bit, and without them it is not (the memory mattered to π on this stream).
TEST(MemoryReplay, TheLearnersReplayIsTheAgentsForwardPass) {
  auto w = LoadMemoryWorld();
  const EpisodeSet& eps = w->unseen();
  const NavContext ctx{w->enc.get(), &w->tok};
  const int cols = w->enc->memory_layout().cols();
  ASSERT_GT(cols, 0);
  memory::MemoryStore store("agent", memory::MemoryMode::kLocal, memory::MemoryBounds{});
  AgentCore agent(*w->policy, ctx, &w->ds.graphs);
  model::Policy<float>::EpisodeCache replayed;
  int steps = 0, changed = 0;
  uint64_t uid = 0;
  for (int i : EpisodeOrder(eps.episodes.size(), 2, 0)) {
    const Episode& ep = eps.episodes[i];
    const memory::BuildingMemory* view = store.View(ep.scan);
    auto traj = agent.Navigate(ep, view);
    ASSERT_TRUE(traj.ok()) << traj.message();
    EXPECT_EQ(traj->memory_version, view != nullptr ? view->version() : 0u);
    adapt::Replay(*w->policy, *traj, &replayed);
    ASSERT_EQ(replayed.num_steps, static_cast<int>(traj->steps.size()));
    for (size_t t = 0; t < traj->steps.size(); ++t) {
      EXPECT_EQ(replayed.steps[t].softmax.probs, traj->steps[t].probs) << ep.instr_id << " step " << t;
      EXPECT_EQ(replayed.steps[t].entropy, traj->steps[t].entropy) << ep.instr_id << " step " << t;
      ++steps;
    }
    Trajectory blind = *traj;
    for (auto& st : blind.steps) st.features.rightCols(cols).setZero();
    adapt::Replay(*w->policy, blind, &replayed);
    for (size_t t = 0; t < traj->steps.size(); ++t)
      changed += replayed.steps[t].softmax.probs != traj->steps[t].probs;
    auto seen = agent.Observe(*traj, ++uid);
    ASSERT_TRUE(seen.ok()) << seen.message();
    store.FeedOwn(*seen);
  }
  EXPECT_GT(steps, 100);
  EXPECT_GT(changed, 0) << "no step's π depended on its memory inputs";
}

TEST(MemoryExperiment, PassesStartEmptyAndOneAgentSharesWithItself) {
  auto w = LoadMemoryWorld();
  NavContext ctx{w->enc.get(), &w->tok};
  ExperimentConfig cfg;
  cfg.adapt.method = adapt::Method::kBase;
  cfg.memory = ExperimentMemory::kLocal;
  cfg.passes = 2;
  auto local = RunExperiment(*w->policy, ctx, w->ds, w->unseen(), cfg);
  ASSERT_TRUE(local.ok()) << local.message();
  ASSERT_EQ(local->passes.size(), 2u);
  // No adaptation, memory reset between passes: the second pass is the first again.
  EXPECT_EQ(local->passes[0].eval.mean.sr, local->passes[1].eval.mean.sr);
  EXPECT_EQ(local->passes[0].eval.mean.tl, local->passes[1].eval.mean.tl);
  EXPECT_GT(local->memory_entries_mean, 0);
  const int n = static_cast<int>(w->unseen().episodes.size());
  ASSERT_EQ(local->building_rank.size(), static_cast<size_t>(2 * n));
  EXPECT_EQ(local->building_rank[n], 0);  // the second pass counts again from its first episode

  cfg.memory = ExperimentMemory::kShared;
  auto shared = RunExperiment(*w->policy, ctx, w->ds, w->unseen(), cfg);
  ASSERT_TRUE(shared.ok());
  EXPECT_EQ(shared->eval.mean.tl, local->eval.mean.tl);
  EXPECT_EQ(shared->eval.mean.sr, local->eval.mean.sr);

  // Four agents on disjoint parts: sharing gives each the others' observations.
  cfg.passes = 1;
  cfg.memory_agents = 4;
  auto four_local = RunExperiment(*w->policy, ctx, w->ds, w->unseen(), cfg);
  cfg.memory = ExperimentMemory::kLocal;
  auto four_apart = RunExperiment(*w->policy, ctx, w->ds, w->unseen(), cfg);
  ASSERT_TRUE(four_local.ok() && four_apart.ok());
  EXPECT_EQ(four_local->eval.mean.tl, shared->passes[0].eval.mean.tl);  // shared by 4 = one memory
  EXPECT_LT(four_apart->memory_entries_mean, four_local->memory_entries_mean);

  cfg.memory = ExperimentMemory::kOff;
  EXPECT_FALSE(RunExperiment(*w->policy, ctx, w->ds, w->unseen(), cfg).ok());
}

TEST(MemoryCheckpoint, RecordsTheLayoutAndToolsRefuseAMismatch) {
  auto w = LoadMemoryWorld();
  CheckpointMeta meta;
  meta.visual_dim = 8;
  meta.memory_version = memory::kMemoryLayoutVersion;
  const std::string path = w->dir.file("mem.ckpt");
  ASSERT_TRUE(SaveCheckpoint(path, *w->policy, w->tok, meta).ok());
  auto loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(loaded->meta.memory_version, memory::kMemoryLayoutVersion);
  auto without = app::MakeEncoder(w->ds, *loaded, "mem.ckpt", /*memory_on=*/false);
  ASSERT_FALSE(without.ok());
  EXPECT_NE(without.message().find("--memory local or shared"), std::string::npos) << without.message();
  auto with = app::MakeEncoder(w->ds, *loaded, "mem.ckpt", true);
  ASSERT_TRUE(with.ok()) << with.message();
  EXPECT_EQ((*with)->feature_dim(), w->enc->feature_dim());
  // A width that does not match the layout is refused when saving.
  meta.memory_version = 0;
  meta.input = CandidateInput::kImageAndObjects;
  meta.image_dim = 3;
  EXPECT_FALSE(SaveCheckpoint(w->dir.file("bad.ckpt"), *w->policy, w->tok, meta).ok());
  // The reverse: a plain checkpoint with a memory.
  ObservationEncoder plain(w->ds.objects_or_null(), 8);
  model::Policy<float> p(MakePolicyConfig(testing::PolicySize{}, w->tok, plain));
  CheckpointMeta pm;
  pm.visual_dim = 8;
  ASSERT_TRUE(SaveCheckpoint(w->dir.file("plain.ckpt"), p, w->tok, pm).ok());
  auto plain_loaded = LoadCheckpoint(w->dir.file("plain.ckpt"));
  ASSERT_TRUE(plain_loaded.ok());
  auto refused = app::MakeEncoder(w->ds, *plain_loaded, "plain.ckpt", true);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("--memory off"), std::string::npos) << refused.message();
}

// The self head's training data for a memory policy: each building's episodes in the seeded stream
// order with the memory carried over, as an agent streaming them would meet it — the same mean
// states as rolling them out by hand that way, with one thread or two, and not those of episodes
// that each start from nothing.
TEST(MemoryHeadData, RolloutsCarryEachBuildingsMemoryInTheStreamOrder) {
  auto w = LoadMemoryWorld();
  const EpisodeSet& eps = w->unseen();
  const NavContext ctx{w->enc.get(), &w->tok};
  HeadRolloutOptions ho;
  ho.seed = 4;
  ho.threads = 2;
  auto two = CollectHeadRollouts(*w->policy, ctx, w->ds.graphs, eps, nullptr, ho);
  ASSERT_TRUE(two.ok()) << two.message();
  ho.threads = 1;
  auto one = CollectHeadRollouts(*w->policy, ctx, w->ds.graphs, eps, nullptr, ho);
  ASSERT_TRUE(one.ok()) << one.message();
  EXPECT_EQ(one->data.states, two->data.states);
  EXPECT_EQ(one->data.success, two->data.success);

  memory::MemoryStore store("hand", memory::MemoryMode::kLocal, memory::MemoryBounds{});
  model::Policy<float>::EpisodeCache cache;
  Trajectory traj;
  int differs = 0;
  for (int i : EpisodeOrder(eps.episodes.size(), ho.seed, 0)) {
    const Episode& ep = eps.episodes[i];
    const NavGraph& g = *w->ds.graphs.find(ep.scan);
    RolloutOptions ro;
    memory::EpisodeMemory blank(nullptr, ep.instruction, w->enc->memory_layout(), &w->enc->name_embedder(),
                                &world::CatalogObjectNames());
    ro.memory = &blank;
    ASSERT_TRUE(Rollout(*w->policy, ctx, g, ep, ro, nullptr, &cache, &traj).ok());
    const model::Mat<float> alone = adapt::MeanState(cache);
    memory::EpisodeMemory em(store.View(ep.scan), ep.instruction, w->enc->memory_layout(),
                             &w->enc->name_embedder(), &world::CatalogObjectNames());
    ro.memory = &em;
    ASSERT_TRUE(Rollout(*w->policy, ctx, g, ep, ro, nullptr, &cache, &traj).ok());
    EXPECT_EQ(adapt::MeanState(cache), one->data.states.row(i)) << ep.instr_id;
    differs += adapt::MeanState(cache) != alone;
    auto seen = ObserveEpisode(*w->enc, g, traj, static_cast<uint64_t>(i) + 1);
    ASSERT_TRUE(seen.ok()) << seen.message();
    store.FeedOwn(*seen);
  }
  EXPECT_GT(differs, 0) << "no episode's state depended on what its building remembered";
}

}  // namespace
}  // namespace atena
