// The evaluator on a hand-made scan: validation of every kind of bad prediction, aggregation into
// percentages, REVERIE goal sets and grounding, and the JSON shape.
#include "common/metrics/evaluator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

namespace atena {
namespace {

// Scan "line": A - B - C - D - E, 2 m apart on x, F 3 m off C; island G - H.
GraphSet LineGraphs() {
  std::vector<Viewpoint> vps;
  auto add = [&](const char* id, double x, double y) {
    vps.push_back({id, Eigen::Vector3d(x, y, 0.0), 1.5});
  };
  add("A", 0, 0), add("B", 2, 0), add("C", 4, 0), add("D", 6, 0), add("E", 8, 0), add("F", 4, 3);
  add("G", 100, 0), add("H", 101, 0);
  auto g = NavGraph::Build("line", std::move(vps), {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {2, 5}, {6, 7}});
  EXPECT_TRUE(g.ok());
  GraphSet set;
  set.Add(std::move(g).value());
  return set;
}

EpisodeSet R2REpisodes() {
  // path 7: A→D with two instructions (7_0, 7_1); path 8 lives in a scan that is not loaded.
  const nlohmann::json j = nlohmann::json::parse(R"([
    {"scan": "line", "path_id": 7, "path": ["A", "B", "C", "D"], "heading": 0.0, "distance": 6.0,
     "instructions": ["go to D", "walk to D"]},
    {"scan": "elsewhere", "path_id": 8, "path": ["X", "Y"], "heading": 0.0, "distance": 1.0,
     "instructions": ["go"]}
  ])");
  auto set = ParseEpisodes(j, Task::kR2R, "test");
  EXPECT_TRUE(set.ok()) << set.status().message();
  return std::move(set).value();
}

Prediction Pred(const std::string& id, std::vector<std::string> traj, int obj = -1) {
  return Prediction{id, std::move(traj), obj};
}

class EvaluatorTest : public ::testing::Test {
 protected:
  // Expects an error mentioning the instr_id and `problem`.
  void ExpectError(const std::vector<Prediction>& preds, const std::string& instr_id,
                   const std::string& problem) {
    auto r = Evaluate(graphs_, episodes_, preds);
    ASSERT_FALSE(r.ok()) << "expected an error about " << problem;
    EXPECT_NE(r.message().find("instr_id " + instr_id), std::string::npos) << r.message();
    EXPECT_NE(r.message().find(problem), std::string::npos) << r.message();
  }

  GraphSet graphs_ = LineGraphs();
  EpisodeSet episodes_ = R2REpisodes();
};

TEST_F(EvaluatorTest, MeansArePercentAndMetres) {
  // 7_0 follows the reference; 7_1 stops at the start.
  auto r = Evaluate(graphs_, episodes_, {Pred("7_0", {"A", "B", "C", "D"}), Pred("7_1", {"A"})});
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->count, 2);
  ASSERT_EQ(r->episodes.size(), 2u);
  EXPECT_EQ(r->episodes[0].instr_id, "7_0");
  EXPECT_EQ(r->episodes[1].instr_id, "7_1");
  EXPECT_EQ(r->episodes[0].scores.sr, 1.0);
  EXPECT_DOUBLE_EQ(r->mean.tl, 3.0);   // (6 + 0) / 2 metres
  EXPECT_DOUBLE_EQ(r->mean.ne, 3.0);   // (0 + 6) / 2 metres
  EXPECT_DOUBLE_EQ(r->mean.sr, 50.0);  // percent
  EXPECT_DOUBLE_EQ(r->mean.osr, 50.0);
  EXPECT_DOUBLE_EQ(r->mean.spl, 50.0);
  EXPECT_DOUBLE_EQ(r->mean.ndtw, 100.0 * (1.0 + std::exp(-1.0)) / 2);
  EXPECT_DOUBLE_EQ(r->mean.sdtw, 50.0);
}

TEST_F(EvaluatorTest, ConsecutiveRepeatsAreAllowed) {
  auto r = Evaluate(graphs_, episodes_, {Pred("7_0", {"A", "A", "B", "B", "C", "D", "D"})});
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_DOUBLE_EQ(r->mean.tl, 6.0);
  EXPECT_DOUBLE_EQ(r->mean.spl, 100.0);
}

TEST_F(EvaluatorTest, UnknownInstrId) { ExpectError({Pred("7_9", {"A"})}, "7_9", "unknown instr_id"); }

TEST_F(EvaluatorTest, EmptyTrajectory) { ExpectError({Pred("7_0", {})}, "7_0", "empty trajectory"); }

TEST_F(EvaluatorTest, WrongStart) {
  ExpectError({Pred("7_0", {"B", "C"})}, "7_0", "not at the episode's start A");
}

TEST_F(EvaluatorTest, UnknownViewpoint) {
  ExpectError({Pred("7_0", {"A", "B", "Q"})}, "7_0", "viewpoint Q is not in scan line");
}

TEST_F(EvaluatorTest, MoveThatIsNotAnEdge) {
  ExpectError({Pred("7_0", {"A", "C", "D"})}, "7_0", "A -> C is not an edge");
  // A jump to another component is the same error, so an unreachable pair never gets scored.
  ExpectError({Pred("7_0", {"A", "B", "G"})}, "7_0", "B -> G is not an edge");
}

TEST_F(EvaluatorTest, DuplicatePrediction) {
  ExpectError({Pred("7_1", {"A"}), Pred("7_0", {"A"}), Pred("7_1", {"A", "B"})}, "7_1",
              "duplicate prediction");
}

TEST_F(EvaluatorTest, ErrorNamesThePredictionIndex) {
  auto r = Evaluate(graphs_, episodes_, {Pred("7_0", {"A"}), Pred("7_1", {})});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("prediction 1 "), std::string::npos) << r.message();
}

TEST_F(EvaluatorTest, ScanNotLoaded) {
  ExpectError({Pred("8_0", {"X", "Y"})}, "8_0", "scan elsewhere is not loaded");
}

TEST_F(EvaluatorTest, NoPredictions) {
  auto r = Evaluate(graphs_, episodes_, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("no predictions"), std::string::npos);
}

TEST_F(EvaluatorTest, BrokenReferencePathIsADataError) {
  const nlohmann::json j = nlohmann::json::parse(R"([
    {"scan": "line", "path_id": 1, "path": ["A", "G"], "distance": 1.0, "instructions": ["x"]},
    {"scan": "line", "path_id": 2, "path": ["A", "Z"], "distance": 1.0, "instructions": ["x"]}])");
  auto eps = ParseEpisodes(j, Task::kR2R, "test");
  ASSERT_TRUE(eps.ok());
  auto r = Evaluate(graphs_, *eps, {Pred("1_0", {"A"})});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("reference path: G is unreachable from A"), std::string::npos) << r.message();
  r = Evaluate(graphs_, *eps, {Pred("2_0", {"A"})});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("reference path step 1: viewpoint Z"), std::string::npos) << r.message();
}

TEST_F(EvaluatorTest, R2RJsonKeys) {
  auto r = Evaluate(graphs_, episodes_, {Pred("7_0", {"A", "B"})});
  ASSERT_TRUE(r.ok());
  const nlohmann::json j = EvalResultToJson(*r, false);
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"tl", "ne", "sr", "osr", "spl", "ndtw", "sdtw", "cls", "count"}));
  EXPECT_EQ(j["count"], 1);
  const nlohmann::json per = EvalResultToJson(*r, true);
  ASSERT_TRUE(per["episodes"].is_array());
  ASSERT_EQ(per["episodes"].size(), 1u);
  EXPECT_EQ(per["episodes"][0]["instr_id"], "7_0");
  EXPECT_DOUBLE_EQ(per["episodes"][0]["tl"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(per["episodes"][0]["ne"].get<double>(), 4.0);
  EXPECT_EQ(per["episodes"][0].size(), 9u);  // instr_id + 8 metrics
  EXPECT_EQ(MetricNames(Task::kR2R).size(), 8u);
}

class ReverieEvaluatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // path 3 targets object 42, seen from D and F; object 43 is seen from nowhere (empty visible_pos).
    const nlohmann::json j = nlohmann::json::parse(R"([
      {"scan": "line", "path_id": 3, "objId": 42, "path": ["A", "B", "C", "D"], "heading": 0.0,
       "instructions": ["find the lamp", "lamp"]},
      {"scan": "line", "path_id": 4, "objId": 43, "path": ["A", "B"], "instructions": ["x"]}])");
    auto eps = ParseEpisodes(j, Task::kReverie, "test");
    ASSERT_TRUE(eps.ok()) << eps.status().message();
    episodes_ = std::move(*eps);
    const auto lamp = nlohmann::json::parse(R"({"42": {"name": "lamp", "visible_pos": [3, 14]}})");
    ASSERT_TRUE(objects_.AddViewpoint("line", "D", lamp, "test").ok());
    ASSERT_TRUE(objects_.AddViewpoint("line", "F", lamp, "test").ok());
    const auto hidden = nlohmann::json::parse(R"({"43": {"name": "box", "visible_pos": []}})");
    ASSERT_TRUE(objects_.AddViewpoint("line", "B", hidden, "test").ok());
  }

  GraphSet graphs_ = LineGraphs();
  EpisodeSet episodes_;
  ObjectIndex objects_;
};

TEST_F(ReverieEvaluatorTest, GoalSetsAndGrounding) {
  auto r = Evaluate(graphs_, episodes_,
                    {Pred("3_42_0", {"A", "B", "C", "F"}, 42), Pred("3_42_1", {"A", "B", "C", "D", "E"}, 7)},
                    &objects_);
  ASSERT_TRUE(r.ok()) << r.message();
  const Scores& a = r->episodes[0].scores;
  EXPECT_EQ(a.sr, 1.0);  // F is a goal viewpoint
  EXPECT_DOUBLE_EQ(a.spl, 6.0 / 7.0);
  EXPECT_EQ(a.rgs, 1.0);
  EXPECT_DOUBLE_EQ(a.rgspl, 6.0 / 7.0);
  const Scores& b = r->episodes[1].scores;
  EXPECT_EQ(b.sr, 0.0);  // E is not a goal viewpoint
  EXPECT_EQ(b.osr, 1.0);
  EXPECT_EQ(b.rgs, 0.0);  // wrong object
  EXPECT_DOUBLE_EQ(r->mean.sr, 50.0);
  EXPECT_DOUBLE_EQ(r->mean.osr, 100.0);
  EXPECT_DOUBLE_EQ(r->mean.rgs, 50.0);
  EXPECT_DOUBLE_EQ(r->mean.tl, 7.5);

  const nlohmann::json j = EvalResultToJson(*r, false);
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"tl", "sr", "osr", "spl", "rgs", "rgspl", "count"}));
}

TEST_F(ReverieEvaluatorTest, MissingPredObjIdIsNotGrounded) {
  auto r = Evaluate(graphs_, episodes_, {Pred("3_42_0", {"A", "B", "C", "D"})}, &objects_);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_DOUBLE_EQ(r->mean.sr, 100.0);
  EXPECT_DOUBLE_EQ(r->mean.rgs, 0.0);
}

TEST_F(ReverieEvaluatorTest, NeedsObjects) {
  auto r = Evaluate(graphs_, episodes_, {Pred("3_42_0", {"A"})});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("object annotations"), std::string::npos);
}

TEST_F(ReverieEvaluatorTest, ObjectWithoutGoalViewpoints) {
  auto r = Evaluate(graphs_, episodes_, {Pred("4_43_0", {"A", "B"})}, &objects_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("instr_id 4_43_0"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("object 43 of scan line"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace atena
