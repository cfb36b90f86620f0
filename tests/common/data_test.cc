#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/core/json_file.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

using testing::TempDir;

const char* kR2R = R"([{"distance": 4.5, "scan": "s1", "path_id": 17, "path": ["a", "b", "c"],
  "heading": 1.25, "instructions": ["go", "walk", "move"]}])";
const char* kReverie = R"([{"id": "9_42", "scan": "s1", "path_id": 9, "path": ["a", "b"], "objId": 42,
  "heading": 0.5, "instructions": ["clean the mirror", "wipe the mirror"]}])";

TEST(Episodes, R2RInstrIdsAndFields) {
  auto set = ParseEpisodes(nlohmann::json::parse(kR2R), Task::kR2R, "t");
  ASSERT_TRUE(set.ok()) << set.message();
  ASSERT_EQ(set->episodes.size(), 3u);
  EXPECT_EQ(set->episodes[2].instr_id, "17_2");
  EXPECT_EQ(set->episodes[2].instruction, "move");
  EXPECT_DOUBLE_EQ(set->episodes[0].heading, 1.25);
  EXPECT_EQ(set->paths[0].distance, 4.5);
  ASSERT_NE(set->find("17_1"), nullptr);
  EXPECT_EQ(set->find("17_1")->path.back(), "c");
  EXPECT_EQ(set->find("17_3"), nullptr);
}

TEST(Episodes, ReverieInstrIdsUseObjectId) {
  auto set = ParseEpisodes(nlohmann::json::parse(kReverie), Task::kReverie, "t");
  ASSERT_TRUE(set.ok()) << set.message();
  ASSERT_EQ(set->episodes.size(), 2u);
  EXPECT_EQ(set->episodes[1].instr_id, "9_42_1");
  EXPECT_EQ(set->episodes[1].obj_id, 42);
}

TEST(Episodes, RoundTrip) {
  for (auto [text, task] : {std::pair{kR2R, Task::kR2R}, std::pair{kReverie, Task::kReverie}}) {
    auto a = ParseEpisodes(nlohmann::json::parse(text), task, "t");
    ASSERT_TRUE(a.ok());
    auto b = ParseEpisodes(EpisodesToJson(a->paths, task), task, "t2");
    ASSERT_TRUE(b.ok()) << b.message();
    ASSERT_EQ(a->episodes.size(), b->episodes.size());
    for (size_t i = 0; i < a->episodes.size(); ++i) {
      EXPECT_EQ(a->episodes[i].instr_id, b->episodes[i].instr_id);
      EXPECT_EQ(a->episodes[i].path, b->episodes[i].path);
      EXPECT_EQ(a->episodes[i].instruction, b->episodes[i].instruction);
      EXPECT_EQ(a->episodes[i].heading, b->episodes[i].heading);
    }
  }
}

TEST(Episodes, ErrorsNameEntryAndField) {
  auto check = [](const std::string& text, Task task, const std::string& expect) {
    auto set = ParseEpisodes(nlohmann::json::parse(text), task, "file.json");
    ASSERT_FALSE(set.ok()) << text;
    EXPECT_NE(set.message().find("file.json: entry 0"), std::string::npos) << set.message();
    EXPECT_NE(set.message().find(expect), std::string::npos) << set.message();
  };
  check(R"([{"scan": "s", "path_id": 1, "path": [], "instructions": ["x"], "distance": 1}])", Task::kR2R,
        "'path'");
  check(R"([{"scan": "s", "path_id": 1, "path": ["a"], "instructions": ["x"]}])", Task::kR2R, "distance");
  check(R"([{"scan": "s", "path_id": 1, "path": ["a"], "instructions": ["x"]}])", Task::kReverie, "objId");
  check(R"([{"scan": 3, "path_id": 1, "path": ["a"], "instructions": ["x"], "distance": 1}])", Task::kR2R,
        "scan");
  check(R"([5])", Task::kR2R, "not an object");
  auto dup = ParseEpisodes(
      nlohmann::json::parse(std::string("[") + std::string(kR2R).substr(1, std::string(kR2R).size() - 2) +
                            "," + std::string(kR2R).substr(1)),
      Task::kR2R, "f");
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.message().find("duplicate instr_id 17_0"), std::string::npos) << dup.message();
  EXPECT_FALSE(ParseTask("nav").ok());
}

const char* kBoxA =
    R"({"a": {"42": {"name": "mirror", "visible_pos": [1, 13], "bbox2d": [[1,2,3,4],[5,6,7,8]]},
                               "7": {"name": "lamp", "visible_pos": [], "bbox2d": []}}})";
const char* kBoxB = R"({"b": {"42": {"name": "mirror", "visible_pos": [20], "bbox2d": [[0,0,9,9]]}}})";

void ExpectIndex(const ObjectIndex& idx) {
  EXPECT_EQ(idx.objects_at("s1", "a").size(), 2u);
  EXPECT_EQ(idx.objects_at("s1", "a")[1].name, "mirror");
  EXPECT_EQ(idx.objects_at("s1", "a")[1].visible_pos, (std::vector<int>{1, 13}));
  EXPECT_TRUE(idx.objects_at("s1", "zz").empty());
  EXPECT_EQ(idx.goal_viewpoints("s1", 42), (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(idx.goal_viewpoints("s1", 7).empty());  // never visible: not a goal
}

TEST(Objects, DirectoryAndSingleFileShapesAgree) {
  TempDir dir;
  dir.write("BBox/s1_a.json", kBoxA);
  dir.write("BBox/s1_b.json", kBoxB);
  dir.write("BBox/s2_c.json", kBoxB);
  auto from_dir = ObjectIndex::Load(dir.file("BBox"), {"s1"});
  ASSERT_TRUE(from_dir.ok()) << from_dir.message();
  ExpectIndex(*from_dir);
  EXPECT_EQ(from_dir->num_viewpoints(), 2u);  // s2 filtered out

  nlohmann::json all;
  all["s1_a"] = nlohmann::json::parse(kBoxA)["a"];
  all["s1_b"] = nlohmann::json::parse(kBoxB);  // per-viewpoint shape nested under the key: accepted too
  dir.write("BBoxes.json", all.dump());
  auto from_file = ObjectIndex::Load(dir.file("BBoxes.json"));
  ASSERT_TRUE(from_file.ok()) << from_file.message();
  ExpectIndex(*from_file);
}

TEST(Objects, RoundTripAndErrors) {
  ObjectIndex idx;
  ASSERT_TRUE(idx.AddViewpoint("s1", "a", nlohmann::json::parse(kBoxA), "x").ok());
  auto j = ObjectIndex::ViewpointToJson("a", idx.objects_at("s1", "a"));
  ObjectIndex again;
  ASSERT_TRUE(again.AddViewpoint("s1", "a", j, "y").ok());
  EXPECT_EQ(again.objects_at("s1", "a")[1].bbox2d, idx.objects_at("s1", "a")[1].bbox2d);

  ObjectIndex bad;
  auto st = bad.AddViewpoint(
      "s1", "a", nlohmann::json::parse(R"({"a": {"4": {"name": "x", "visible_pos": [40]}}})"), "f.json");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("f.json: viewpoint a, object 4"), std::string::npos) << st.message();
  st = bad.AddViewpoint(
      "s1", "a", nlohmann::json::parse(R"({"a": {"x4": {"name": "x", "visible_pos": []}}})"), "f.json");
  EXPECT_FALSE(st.ok());
  EXPECT_FALSE(ObjectIndex::Load("/nonexistent/BBox").ok());
}

TEST(Predictions, ParseAndRoundTrip) {
  auto p = ParsePredictions(
      nlohmann::json::parse(
          R"([{"instr_id": "1_0", "trajectory": [["a", 0, 0], ["b", 1.0, 0.1]], "predObjId": 3},
                                    {"instr_id": "1_1", "trajectory": [["a", 0, 0]]}])"),
      "p");
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_EQ((*p)[0].trajectory, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ((*p)[0].pred_obj_id, 3);
  EXPECT_EQ((*p)[1].pred_obj_id, -1);
  auto q = ParsePredictions(PredictionsToJson(*p), "q");
  ASSERT_TRUE(q.ok());
  EXPECT_EQ((*q)[0].trajectory, (*p)[0].trajectory);
  auto bad =
      ParsePredictions(nlohmann::json::parse(R"([{"instr_id": "1_0", "trajectory": [[3]]}])"), "p.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("instr_id \"1_0\""), std::string::npos) << bad.message();
}

TEST(Predictions, DuetsPredObjidKeyIsReadAsWellAsPredObjId) {
  auto p = ParsePredictions(nlohmann::json::parse(R"([
      {"instr_id": "1_0", "trajectory": [["a", 0, 0]], "pred_objid": 7},
      {"instr_id": "1_1", "trajectory": [["a", 0, 0]], "pred_objid": 7, "predObjId": 7},
      {"instr_id": "1_2", "trajectory": [["a", 0, 0]], "pred_objid": null}])"),
                            "duet.json");
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_EQ((*p)[0].pred_obj_id, 7);
  EXPECT_EQ((*p)[1].pred_obj_id, 7);
  EXPECT_EQ((*p)[2].pred_obj_id, -1);
  // Written back in the submission's spelling.
  EXPECT_EQ(PredictionsToJson(*p)[0]["predObjId"], 7);
  struct Bad {
    const char* json;
    const char* want;
  };
  for (const Bad& b : {
           Bad{R"([{"instr_id": "1_0", "trajectory": [], "pred_objid": 3, "predObjId": 4}])",
               "prediction 0 (instr_id \"1_0\"): 'predObjId' 4 and 'pred_objid' 3 differ"},
           Bad{R"([{"instr_id": "1_0", "trajectory": [], "pred_objid": "3"}])",
               "'pred_objid' is not an integer"},
           Bad{R"([{"instr_id": "1_0", "trajectory": [], "pred_objid": 4294967301}])",
               "'pred_objid' 4294967301 is out of range"},
           Bad{R"([{"instr_id": "1_0", "trajectory": [], "predObjId": 2.5}])",
               "'predObjId' is not an integer"},
       }) {
    auto r = ParsePredictions(nlohmann::json::parse(b.json), "duet.json");
    ASSERT_FALSE(r.ok()) << b.json;
    EXPECT_NE(r.message().find(b.want), std::string::npos) << r.message();
  }
}

TEST(RealData, R2RAndReverieLoadAgainstGraphs) {
  if (!testing::HaveRealData()) GTEST_SKIP() << "no ../shared/vln";
  const std::string root = testing::RealDataDir();
  auto graphs = GraphSet::LoadDir(root + "/matterport3d/connectivity");
  ASSERT_TRUE(graphs.ok()) << graphs.message();
  auto r2r = LoadEpisodes(root + "/r2r/R2R_val_seen.json", Task::kR2R);
  ASSERT_TRUE(r2r.ok()) << r2r.message();
  EXPECT_EQ(r2r->paths.size(), 340u);
  EXPECT_EQ(r2r->episodes.size(), 1021u);
  // The files' `distance` is measured by the dataset authors, not always as the sum of edge lengths:
  // require it to match for nearly every path.
  int length_mismatch = 0;
  for (const auto& p : r2r->paths) {
    const NavGraph* g = graphs->find(p.scan);
    ASSERT_NE(g, nullptr) << p.scan;
    double len = 0;
    for (size_t i = 1; i < p.path.size(); ++i) {
      const int a = g->index_of(p.path[i - 1]), b = g->index_of(p.path[i]);
      ASSERT_TRUE(a >= 0 && b >= 0 && g->adjacent(a, b)) << p.path_id;
      len += g->euclidean(a, b);
    }
    if (std::abs(len - p.distance) > 0.01) ++length_mismatch;
  }
  EXPECT_LE(length_mismatch, 3);
  auto rev = LoadEpisodes(root + "/reverie/data_v2/REVERIE_val_seen.json", Task::kReverie);
  ASSERT_TRUE(rev.ok()) << rev.message();
  EXPECT_EQ(rev->episodes.size(), 1384u);
  std::vector<std::string> scans;
  for (const auto& p : rev->paths) scans.push_back(p.scan);
  auto objects = ObjectIndex::Load(root + "/reverie/BBox", scans);
  ASSERT_TRUE(objects.ok()) << objects.message();
  // A few reference paths end where the BBox files do not list the target; every
  // target must still have goal viewpoints.
  int end_not_listed = 0;
  for (const auto& p : rev->paths) {
    const auto& goals = objects->goal_viewpoints(p.scan, p.obj_id);
    EXPECT_FALSE(goals.empty()) << p.id;
    if (std::find(goals.begin(), goals.end(), p.path.back()) == goals.end()) ++end_not_listed;
  }
  EXPECT_LE(end_not_listed, 5);
}

}  // namespace
}  // namespace atena
