#include "common/baselines/reference_agents.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "common/metrics/evaluator.h"

namespace atena {
namespace {

// A 3×3 grid of viewpoints 2 m apart; objects facing east from the centre make east "object-rich".
struct Grid {
  GraphSet graphs;
  EpisodeSet episodes;
  ObjectIndex objects;
  Grid() {
    std::vector<Viewpoint> vps;
    std::vector<std::pair<int, int>> edges;
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 3; ++x) {
        vps.push_back({"v" + std::to_string(y * 3 + x), {2.0 * x, 2.0 * y, 0}, 1.5});
        if (x > 0) edges.emplace_back(y * 3 + x - 1, y * 3 + x);
        if (y > 0) edges.emplace_back((y - 1) * 3 + x, y * 3 + x);
      }
    graphs.Add(*NavGraph::Build("g", vps, edges));
    episodes.task = Task::kR2R;
    for (int i = 0; i < 20; ++i) {
      Episode e;
      e.instr_id = std::to_string(i) + "_0";
      e.scan = "g";
      e.path = {"v4", "v5", "v8"};
      episodes.by_instr_id[e.instr_id] = i;
      episodes.episodes.push_back(e);
    }
    // From v4 (centre), east (+x) is heading 90°: view index 12 + 3 = 15 (level elevation).
    ObjectView lamp{1, "lamp", {15}, {}}, chair{2, "chair", {15, 16}, {}};
    EXPECT_TRUE(
        objects.AddViewpoint("g", "v4", ObjectIndex::ViewpointToJson("v4", {lamp, chair}), "test").ok());
  }
};

TEST(ReferenceAgents, ReferencePathScoresPerfectly) {
  Grid w;
  auto preds = RunReferenceAgent(ReferenceAgent::kReferencePath, w.graphs, w.episodes);
  ASSERT_TRUE(preds.ok()) << preds.message();
  auto r = Evaluate(w.graphs, w.episodes, *preds);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_DOUBLE_EQ(r->mean.sr, 100.0);
  EXPECT_DOUBLE_EQ(r->mean.spl, 100.0);
}

TEST(ReferenceAgents, RandomWalkIsValidSeededAndVaried) {
  Grid w;
  RandomWalkOptions o;
  o.seed = 3;
  auto a = RunReferenceAgent(ReferenceAgent::kRandomWalk, w.graphs, w.episodes, o);
  auto b = RunReferenceAgent(ReferenceAgent::kRandomWalk, w.graphs, w.episodes, o);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(Evaluate(w.graphs, w.episodes, *a).ok());  // every move is an edge, start is right
  std::set<std::vector<std::string>> distinct;
  for (size_t i = 0; i < a->size(); ++i) {
    EXPECT_EQ((*a)[i].trajectory, (*b)[i].trajectory);
    const size_t moves = (*a)[i].trajectory.size() - 1;
    EXPECT_GE(moves, 4u);
    EXPECT_LE(moves, 7u);
    distinct.insert((*a)[i].trajectory);
  }
  EXPECT_GT(distinct.size(), 5u);
  o.min_steps = 5;
  o.max_steps = 4;
  EXPECT_FALSE(RunReferenceAgent(ReferenceAgent::kRandomWalk, w.graphs, w.episodes, o).ok());
}

TEST(ReferenceAgents, HeuristicHeadsForTheObjectRichViewWithoutRevisiting) {
  Grid w;
  RandomWalkOptions o;
  auto p = RunReferenceAgent(ReferenceAgent::kObjectRich, w.graphs, w.episodes, o, &w.objects);
  ASSERT_TRUE(p.ok()) << p.message();
  const auto& t = (*p)[0].trajectory;
  ASSERT_EQ(t.size(), 5u);  // start + 4 hops
  EXPECT_EQ(t[1], "v5");    // east of the centre, where the objects are
  std::set<std::string> unique(t.begin(), t.end());
  EXPECT_EQ(unique.size(), t.size());
  EXPECT_FALSE(RunReferenceAgent(ReferenceAgent::kObjectRich, w.graphs, w.episodes, o, nullptr).ok());
  EXPECT_FALSE(ParseReferenceAgent("smart").ok());
}

}  // namespace
}  // namespace atena
