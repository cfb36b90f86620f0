#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "common/graph/geometry.h"
#include "common/graph/graph_set.h"
#include "common/graph/nav_graph.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

using testing::TempDir;

// One connectivity entry at (x, y, z) with the given unobstructed row.
nlohmann::json Entry(const std::string& id, double x, double y, double z, std::vector<bool> un,
                     bool included = true) {
  nlohmann::json e;
  e["image_id"] = id;
  e["pose"] = {1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1};
  e["included"] = included;
  e["unobstructed"] = un;
  e["visible"] = un;
  e["height"] = 1.5;
  return e;
}

// A line a-b-c (2 m apart) plus a shortcut-free branch b-d (1 m up in y).
std::string LineGraph() {
  nlohmann::json j = nlohmann::json::array();
  j.push_back(Entry("a", 0, 0, 0, {false, true, false, false}));
  j.push_back(Entry("b", 2, 0, 0, {true, false, true, true}));
  j.push_back(Entry("c", 4, 0, 0, {false, true, false, false}));
  j.push_back(Entry("d", 2, 1, 0, {false, true, false, false}));
  return j.dump();
}

TEST(NavGraph, LoadsAndComputesShortestPaths) {
  TempDir dir;
  dir.write("s1_connectivity.json", LineGraph());
  auto g = LoadConnectivityFile(dir.file("s1_connectivity.json"), "s1");
  ASSERT_TRUE(g.ok()) << g.message();
  EXPECT_EQ(g->size(), 4);
  EXPECT_EQ(g->num_edges(), 3);
  const int a = g->index_of("a"), c = g->index_of("c"), d = g->index_of("d");
  EXPECT_EQ(g->index_of("zzz"), -1);
  EXPECT_DOUBLE_EQ(g->distance(a, c), 4.0);
  EXPECT_DOUBLE_EQ(g->distance(c, d), 3.0);
  EXPECT_DOUBLE_EQ(g->distance(a, a), 0.0);
  EXPECT_EQ(g->shortest_path(a, d), (std::vector<int>{a, g->index_of("b"), d}));
  EXPECT_EQ(g->next_hop(a, a), a);
  EXPECT_TRUE(g->adjacent(a, g->index_of("b")));
  EXPECT_FALSE(g->adjacent(a, c));
}

TEST(NavGraph, ExcludedViewpointsAndComponents) {
  nlohmann::json j = nlohmann::json::array();
  j.push_back(Entry("a", 0, 0, 0, {false, true, false}));
  j.push_back(Entry("x", 1, 0, 0, {true, false, true}, /*included=*/false));
  j.push_back(Entry("c", 2, 0, 0, {false, true, false}));
  TempDir dir;
  dir.write("s_connectivity.json", j.dump());
  auto g = LoadConnectivityFile(dir.file("s_connectivity.json"), "s");
  ASSERT_TRUE(g.ok()) << g.message();
  EXPECT_EQ(g->size(), 2);
  EXPECT_EQ(g->index_of("x"), -1);
  EXPECT_EQ(g->distance(0, 1), kUnreachable);
  EXPECT_EQ(g->next_hop(0, 1), -1);
  EXPECT_TRUE(g->shortest_path(0, 1).empty());
}

TEST(NavGraph, ErrorsNameFileAndEntry) {
  TempDir dir;
  auto check = [&](const std::string& text, const std::string& expect) {
    dir.write("bad_connectivity.json", text);
    auto g = LoadConnectivityFile(dir.file("bad_connectivity.json"), "bad");
    ASSERT_FALSE(g.ok()) << "accepted: " << text;
    EXPECT_NE(g.message().find("bad_connectivity.json"), std::string::npos) << g.message();
    EXPECT_NE(g.message().find(expect), std::string::npos) << g.message();
  };
  check("[{\"image_id\": ", "malformed JSON");
  check("{}", "array");
  auto short_pose = Entry("p", 0, 0, 0, {false});
  short_pose["pose"] = {1, 2, 3};
  check("[" + short_pose.dump() + "]", "pose has 3 numbers");
  nlohmann::json asym =
      nlohmann::json::array({Entry("a", 0, 0, 0, {false, true}), Entry("b", 1, 0, 0, {false, false})});
  check(asym.dump(), "asymmetric edge");
  nlohmann::json wrong_len =
      nlohmann::json::array({Entry("a", 0, 0, 0, {false, true, true}), Entry("b", 1, 0, 0, {true, false})});
  check(wrong_len.dump(), "expected 2");
  auto missing = LoadConnectivityFile(dir.file("nope.json"), "nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos);
}

TEST(NavGraph, BuildRejectsOutOfRangeEdges) {
  std::vector<Viewpoint> vps = {{"a", {0, 0, 0}, 0}, {"b", {1, 0, 0}, 0}};
  auto g = NavGraph::Build("s", vps, {{0, 5}});
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.message().find("out of range"), std::string::npos);
}

TEST(GraphSet, LoadsScanListAndReportsUnknownScan) {
  TempDir dir;
  dir.write("scans.txt", "s1\ns2\n");
  dir.write("s1_connectivity.json", LineGraph());
  dir.write("s2_connectivity.json", LineGraph());
  auto set = GraphSet::LoadDir(dir.path());
  ASSERT_TRUE(set.ok()) << set.message();
  EXPECT_EQ(set->size(), 2u);
  EXPECT_NE(set->find("s2"), nullptr);
  auto unknown = set->get("s9");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("s9"), std::string::npos);
  auto missing = GraphSet::LoadDir(dir.path(), {"s1", "s3"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("s3"), std::string::npos);
}

TEST(Geometry, MatterportHeadingConvention) {
  const Eigen::Vector3d o(0, 0, 0);
  EXPECT_NEAR(HeadingTo(o, {0, 1, 0}), 0.0, 1e-12);      // +y is heading 0
  EXPECT_NEAR(HeadingTo(o, {1, 0, 0}), kPi / 2, 1e-12);  // clockwise: +x is 90°
  EXPECT_NEAR(HeadingTo(o, {0, -1, 0}), kPi, 1e-12);
  EXPECT_NEAR(HeadingTo(o, {-1, 0, 0}), 3 * kPi / 2, 1e-12);
  EXPECT_NEAR(ElevationTo(o, {1, 0, 1}), kPi / 4, 1e-12);
  EXPECT_NEAR(ElevationTo(o, {1, 0, -1}), -kPi / 4, 1e-12);
  EXPECT_EQ(HeadingBin(0.0), 0);
  EXPECT_EQ(HeadingBin(2 * kPi - 0.1), 0);  // within 15° of 0 from below
  EXPECT_EQ(HeadingBin(kPi / 6), 1);
  EXPECT_EQ(HeadingBin(-kPi / 2), 9);
  EXPECT_EQ(ViewIndex(0.0, -0.5), 0);
  EXPECT_EQ(ViewIndex(0.0, 0.0), 12);
  EXPECT_EQ(ViewIndex(kPi / 2, 0.5), 27);
  EXPECT_NEAR(WrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngle(-kPi / 2), -kPi / 2, 1e-12);
}

TEST(RealData, AllScansLoad) {
  if (!testing::HaveRealData()) GTEST_SKIP() << "no ../shared/vln";
  auto set = GraphSet::LoadDir(testing::RealDataDir() + "/matterport3d/connectivity");
  ASSERT_TRUE(set.ok()) << set.message();
  EXPECT_EQ(set->size(), 90u);
  size_t vps = 0;
  for (const auto& s : set->scans()) {
    const NavGraph* g = set->find(s);
    vps += g->size();
    // Shortest paths are consistent with edges: every hop is an edge and lengths add up.
    if (g->size() > 1) {
      auto p = g->shortest_path(0, g->size() - 1);
      double len = 0;
      for (size_t i = 1; i < p.size(); ++i) {
        EXPECT_TRUE(g->adjacent(p[i - 1], p[i]));
        len += g->euclidean(p[i - 1], p[i]);
      }
      if (!p.empty()) {
        EXPECT_NEAR(len, g->distance(0, g->size() - 1), 1e-9);
      }
    }
  }
  EXPECT_EQ(vps, 10567u);
}

}  // namespace
}  // namespace atena
