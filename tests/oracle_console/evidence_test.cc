// The console's evidence is what the agent could observe, in words: objects at the stop by
// direction, each move, the words of the instruction that name something visible, REVERIE's
// pick; and it never fails on data it cannot place.
#include "oracle_console/evidence.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/graph/geometry.h"

namespace atena::console {
namespace {

constexpr double kDeg = kPi / 180;

// A(0,0) → B(0,2) north → C(2,2) east → D(4,2) east and 1.5 m up (stairs).
GraphSet Graphs() {
  std::vector<Viewpoint> vps = {
      {"A", {0, 0, 0}, 1.5}, {"B", {0, 2, 0}, 1.5}, {"C", {2, 2, 0}, 1.5}, {"D", {4, 2, 1.5}, 1.5}};
  auto g = NavGraph::Build("s1", std::move(vps), {{0, 1}, {1, 2}, {2, 3}});
  EXPECT_TRUE(g.ok()) << g.message();
  GraphSet set;
  set.Add(std::move(g).value());
  return set;
}

nlohmann::json Obj(const std::string& name, std::vector<int> views) {
  return {{"name", name}, {"visible_pos", views}, {"bbox2d", nlohmann::json::array()}};
}

ObjectIndex Objects() {
  ObjectIndex idx;
  // At the stop D, facing east (heading bin 3): bin 3 ahead, 0 (north) left, 6 (south) right,
  // 9 (west) behind. Two sofas; the plant spans bins 2–4 (its mean is still east).
  nlohmann::json d = {{"7", Obj("plant", {14, 15, 16})},
                      {"8", Obj("sofa", {12})},
                      {"9", Obj("sofa", {0, 24})},
                      {"10", Obj("clock", {18})},
                      {"11", Obj("bed", {21})}};
  EXPECT_TRUE(idx.AddViewpoint("s1", "D", d, "test").ok());
  // At B, the view towards C (east, level: index 12 + 3) shows a painting; the fridge is elsewhere.
  EXPECT_TRUE(
      idx.AddViewpoint("s1", "B", {{"3", Obj("painting", {15})}, {"4", Obj("fridge", {20})}}, "test").ok());
  return idx;
}

LabelRequestMsg Request() {
  LabelRequestMsg r;
  r.agent_id = "agent-1";
  r.episode_uid = 1;
  r.instr_id = "1_0";
  r.scan = "s1";
  r.instruction = "Walk past the Sofas, turn right and stop by the greenery.";
  r.path_ids = {"A", "B", "C", "D"};
  r.start_heading = 0;  // north
  return r;
}

std::vector<std::string> Names(const std::vector<SeenObject>& v) {
  std::vector<std::string> n;
  for (const auto& o : v)
    n.push_back(o.name + (o.count > 1 ? "x" + std::to_string(o.count) : "") + (o.named ? "*" : ""));
  return n;
}

TEST(Evidence, DirectionsAreRelativeToTheHeading) {
  EXPECT_EQ(DirectionOf(90 * kDeg, 90 * kDeg), Direction::kAhead);
  EXPECT_EQ(DirectionOf(135 * kDeg, 90 * kDeg), Direction::kAhead);  // 45° still ahead
  EXPECT_EQ(DirectionOf(180 * kDeg, 90 * kDeg), Direction::kRight);  // clockwise is right
  EXPECT_EQ(DirectionOf(0, 90 * kDeg), Direction::kLeft);
  EXPECT_EQ(DirectionOf(270 * kDeg, 90 * kDeg), Direction::kBehind);
  EXPECT_EQ(DirectionOf(350 * kDeg, 10 * kDeg), Direction::kAhead);  // across north
}

TEST(Evidence, ObjectsAtTheStopByDirectionWithTheNamedOnesMarked) {
  const GraphSet g = Graphs();
  const ObjectIndex o = Objects();
  const Evidence e = BuildEvidence(Request(), &g, &o);
  EXPECT_NEAR(e.final_heading, 90 * kDeg, 1e-9);
  EXPECT_EQ(Names(e.final_view[static_cast<int>(Direction::kAhead)]), std::vector<std::string>{"plant*"});
  EXPECT_EQ(Names(e.final_view[static_cast<int>(Direction::kLeft)]), std::vector<std::string>{"sofax2*"});
  EXPECT_EQ(Names(e.final_view[static_cast<int>(Direction::kRight)]), std::vector<std::string>{"clock"});
  EXPECT_EQ(Names(e.final_view[static_cast<int>(Direction::kBehind)]), std::vector<std::string>{"bed"});
  // "Sofas" (plural, capitalised) and "greenery" (a phrasing of plant) are highlighted; nothing else.
  const std::string& text = Request().instruction;
  ASSERT_EQ(e.highlights.size(), 2u);
  EXPECT_EQ(text.substr(e.highlights[0].begin, e.highlights[0].end - e.highlights[0].begin), "Sofas");
  EXPECT_EQ(text.substr(e.highlights[1].begin, e.highlights[1].end - e.highlights[1].begin), "greenery");
  EXPECT_FALSE(e.picked.has_value());  // R2R: no pick
  EXPECT_TRUE(e.notes.empty());
}

TEST(Evidence, EachMoveInWordsWithWhatTheAgentFaced) {
  const GraphSet g = Graphs();
  const ObjectIndex o = Objects();
  const Evidence e = BuildEvidence(Request(), &g, &o);
  ASSERT_EQ(e.steps.size(), 3u);
  EXPECT_EQ(e.steps[0].text, "forward 2.0 m");
  EXPECT_EQ(e.steps[1].text, "turn right 90°, forward 2.0 m");
  EXPECT_EQ(Names(e.steps[1].faced), std::vector<std::string>{"painting"});
  EXPECT_EQ(e.steps[2].text, "forward 2.0 m, up the stairs (+1.5 m)");

  LabelRequestMsg back = Request();
  back.path_ids = {"D", "C", "B", "A"};  // west (a U-turn from the east start), west, then south = left
  back.start_heading = 90 * kDeg;
  const Evidence b = BuildEvidence(back, &g, &o);
  ASSERT_EQ(b.steps.size(), 3u);
  EXPECT_EQ(b.steps[0].text, "turn around, forward 2.0 m, down the stairs (-1.5 m)");
  EXPECT_EQ(b.steps[1].text, "forward 2.0 m");
  EXPECT_EQ(b.steps[2].text, "turn left 90°, forward 2.0 m");
}

TEST(Evidence, ReverieShowsThePickWithItsDirection) {
  const GraphSet g = Graphs();
  const ObjectIndex o = Objects();
  LabelRequestMsg r = Request();
  r.dataset = Task::kReverie;
  r.pred_obj_id = 10;
  Evidence e = BuildEvidence(r, &g, &o);
  ASSERT_TRUE(e.picked.has_value());
  EXPECT_EQ(e.picked->name, "clock");
  ASSERT_TRUE(e.picked->direction.has_value());
  EXPECT_EQ(*e.picked->direction, Direction::kRight);
  r.pred_obj_id = 99;  // not annotated at the stop
  e = BuildEvidence(r, &g, &o);
  EXPECT_EQ(e.picked->name, "");
  r.pred_obj_id = -1;
  e = BuildEvidence(r, &g, &o);
  bool none = false;
  for (const auto& line : EvidenceLines(e, 80))
    for (const auto& p : line) none = none || p.text.find("none") != std::string::npos;
  EXPECT_TRUE(none);
}

TEST(Evidence, MissingDataBecomesNotesNeverAFailure) {
  const GraphSet g = Graphs();
  const ObjectIndex o = Objects();
  Evidence e = BuildEvidence(Request(), nullptr, nullptr);
  EXPECT_FALSE(e.has_map);
  EXPECT_FALSE(e.has_objects);
  EXPECT_TRUE(e.steps.empty());
  EXPECT_EQ(e.notes.size(), 2u);

  LabelRequestMsg r = Request();
  r.scan = "elsewhere";
  e = BuildEvidence(r, &g, &o);
  EXPECT_TRUE(e.steps.empty());
  ASSERT_FALSE(e.notes.empty());
  EXPECT_NE(e.notes[0].find("elsewhere"), std::string::npos);

  r = Request();
  r.path_ids = {"A", "nowhere"};
  e = BuildEvidence(r, &g, &o);
  EXPECT_TRUE(e.steps.empty());
  ASSERT_FALSE(e.notes.empty());
  EXPECT_NE(e.notes.back().find("nowhere"), std::string::npos);

  r = Request();
  r.path_ids = {"D"};  // stopped where it started: facing the start heading (north)
  r.start_heading = 0;
  e = BuildEvidence(r, &g, &o);
  EXPECT_TRUE(e.steps.empty());
  EXPECT_EQ(Names(e.final_view[static_cast<int>(Direction::kAhead)]), std::vector<std::string>{"sofax2*"});

  r.path_ids.clear();
  r.instruction.clear();
  e = BuildEvidence(r, &g, &o);  // nothing to show, nothing to crash on
  EXPECT_TRUE(e.highlights.empty());
}

TEST(Evidence, LinesWrapAtTheWidthAndMarkTheNamedObjects) {
  const GraphSet g = Graphs();
  const ObjectIndex o = Objects();
  const Evidence e = BuildEvidence(Request(), &g, &o);
  const auto lines = EvidenceLines(e, 30);
  bool marked = false;
  for (const auto& line : lines) {
    int cols = 0;
    for (const auto& p : line) {
      for (unsigned char c : p.text) cols += (c & 0xC0) != 0x80;
      marked = marked || (p.strong && p.text.rfind("*plant", 0) == 0);
    }
    EXPECT_LE(cols, 30);
  }
  EXPECT_TRUE(marked);
  EXPECT_GT(lines.size(), EvidenceLines(e, 200).size());  // narrower: more lines
}

}  // namespace
}  // namespace atena::console
