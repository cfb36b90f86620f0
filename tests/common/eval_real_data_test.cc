// The evaluator on the real Matterport3D / R2R / REVERIE data (read at run time from
// ../shared/vln, skipped when absent; nothing derived is written anywhere): every scan loads, and
// the reference paths of every val_seen episode score perfectly (up to REVERIE's annotation gaps).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"
#include "common/metrics/evaluator.h"

namespace atena {
namespace {

const std::string kVln = ATENA_SOURCE_DIR "/../shared/vln";
const std::string kConnectivity = kVln + "/matterport3d/connectivity";

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The reference path of every episode, grounded on the target object.
std::vector<Prediction> ReferencePredictions(const EpisodeSet& set) {
  std::vector<Prediction> preds;
  for (const Episode& e : set.episodes) preds.push_back({e.instr_id, e.path, e.obj_id});
  return preds;
}

std::vector<std::string> ScansOf(const EpisodeSet& set) {
  std::vector<std::string> scans;
  for (const PathEntry& p : set.paths) scans.push_back(p.scan);
  std::sort(scans.begin(), scans.end());
  scans.erase(std::unique(scans.begin(), scans.end()), scans.end());
  return scans;
}

class RealDataTest : public ::testing::Test {
 protected:
  // All scans are loaded once for the suite: the tests below need most of them anyway.
  static void SetUpTestSuite() {
    if (!std::filesystem::exists(kConnectivity)) return;
    const auto t0 = std::chrono::steady_clock::now();
    auto g = GraphSet::LoadDir(kConnectivity);
    ASSERT_TRUE(g.ok()) << g.status().message();
    graphs_ = new GraphSet(std::move(*g));
    std::cout << "loaded " << graphs_->size() << " scans in " << Seconds(t0) << " s\n";
  }
  static void TearDownTestSuite() {
    delete graphs_;
    graphs_ = nullptr;
  }
  void SetUp() override {
    if (graphs_ == nullptr) GTEST_SKIP() << "no real data at " << kVln;
  }

  static GraphSet* graphs_;
};
GraphSet* RealDataTest::graphs_ = nullptr;

TEST_F(RealDataTest, AllScansLoad) {
  auto listed = ReadScanList(kConnectivity + "/scans.txt");
  ASSERT_TRUE(listed.ok());
  EXPECT_EQ(listed->size(), 90u);
  EXPECT_EQ(graphs_->size(), 90u);
  for (const std::string& scan : *listed) {
    const NavGraph* g = graphs_->find(scan);
    ASSERT_NE(g, nullptr) << scan;
    EXPECT_GT(g->size(), 0) << scan;
    EXPECT_GT(g->num_edges(), 0) << scan;
  }
}

TEST_F(RealDataTest, R2RValSeenReferencePathsScorePerfectly) {
  auto episodes = LoadEpisodes(kVln + "/r2r/R2R_val_seen.json", Task::kR2R);
  ASSERT_TRUE(episodes.ok()) << episodes.status().message();
  const auto preds = ReferencePredictions(*episodes);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = Evaluate(*graphs_, *episodes, preds);
  const double secs = Seconds(t0);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->count, static_cast<int>(episodes->episodes.size()));
  EXPECT_NEAR(r->mean.sr, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.osr, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.spl, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.ne, 0.0, 1e-12);
  EXPECT_NEAR(r->mean.ndtw, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.sdtw, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.cls, 100.0, 1e-9);
  EXPECT_LT(secs, 0.5);
  // The file's `distance` is the reference length on the graph, to its 2-decimal rounding, for all
  // but the odd path whose recorded distance is stale; many disagreements would mean a graph bug.
  int disagree = 0;
  for (const EpisodeScores& e : r->episodes) {
    const PathEntry& p = episodes->paths[episodes->find(e.instr_id)->path_index];
    disagree += std::abs(e.scores.tl - p.distance) > 0.01 ? 1 : 0;
  }
  EXPECT_LT(disagree, r->count / 100);
}

TEST_F(RealDataTest, ReverieValSeenReferencePathsScorePerfectly) {
  auto episodes = LoadEpisodes(kVln + "/reverie/data_v2/REVERIE_val_seen.json", Task::kReverie);
  ASSERT_TRUE(episodes.ok()) << episodes.status().message();
  const auto t_load = std::chrono::steady_clock::now();
  auto objects = ObjectIndex::Load(kVln + "/reverie/BBox", ScansOf(*episodes));
  ASSERT_TRUE(objects.ok()) << objects.status().message();
  std::cout << "loaded object boxes of " << objects->num_viewpoints() << " viewpoints in " << Seconds(t_load)
            << " s\n";
  const auto preds = ReferencePredictions(*episodes);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = Evaluate(*graphs_, *episodes, preds, &*objects);
  const double secs = Seconds(t0);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->count, static_cast<int>(episodes->episodes.size()));
  EXPECT_NEAR(r->mean.osr, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.rgs, 100.0, 1e-9);
  EXPECT_NEAR(r->mean.rgspl, 100.0, 1e-9);
  int ends_off_goal = 0;
  for (const EpisodeScores& e : r->episodes) {
    const Episode& ep = *episodes->find(e.instr_id);
    const auto& goals = objects->goal_viewpoints(ep.scan, ep.obj_id);
    const bool final_is_goal = std::binary_search(goals.begin(), goals.end(), ep.path.back());
    ends_off_goal += final_is_goal ? 0 : 1;
    ASSERT_EQ(e.scores.sr, final_is_goal ? 1.0 : 0.0) << e.instr_id;
    ASSERT_NEAR(e.scores.spl, e.scores.sr, 1e-12) << e.instr_id;
  }
  const double n = static_cast<double>(r->count);
  EXPECT_NEAR(r->mean.sr, 100.0 * (n - ends_off_goal) / n, 1e-9);
  EXPECT_NEAR(r->mean.spl, 100.0 * (n - ends_off_goal) / n, 1e-9);
  EXPECT_LT(ends_off_goal, r->count / 100) << "more than 1% of reference paths end off the goal";
  std::cout << ends_off_goal << " reference paths end where the target is not visible\n";
  EXPECT_LT(secs, 0.5);
}

}  // namespace
}  // namespace atena
