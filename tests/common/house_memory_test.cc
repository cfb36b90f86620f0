// The house memory's own rules: feeding is idempotent per episode, merging is a union that does
// not depend on order, the bounds keep a fixed order, bytes round-trip and damaged bytes are
// refused, and the memory features follow from the explored subgraph alone.
#include "common/memory/house_memory.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/memory/memory_codec.h"
#include "common/memory/memory_features.h"
#include "common/memory/memory_store.h"

namespace atena::memory {
namespace {

// A corridor A - B - C - D along x (2 m apart), objects given per viewpoint.
ViewpointObservation At(const std::string& vp, double x, std::vector<std::pair<std::string, double>> nbs,
                        std::vector<SeenObject> objs = {}, const std::string& moved_to = "") {
  ViewpointObservation o;
  o.vp = vp;
  o.pos = {x, 0, 0};
  for (auto& [id, nx] : nbs) o.neighbours.push_back({id, {nx, 0, 0}});
  o.objects = std::move(objs);
  o.moved_to = moved_to;
  return o;
}

EpisodeObservations Walk(uint64_t uid, std::vector<ViewpointObservation> steps,
                         const std::string& scan = "s1") {
  EpisodeObservations e;
  e.episode_uid = uid;
  e.scan = scan;
  e.steps = std::move(steps);
  return e;
}

EpisodeObservations AB(uint64_t uid) {
  return Walk(uid, {At("A", 0, {{"B", 2}}, {{1, "door", 1}}, "B"),
                    At("B", 2, {{"A", 0}, {"C", 4}}, {{2, "sofa", 3}})});
}
EpisodeObservations CD(uint64_t uid) {
  return Walk(uid, {At("C", 4, {{"B", 2}, {"D", 6}}, {{3, "lamp", 4}}, "D"),
                    At("D", 6, {{"C", 4}}, {{4, "towel", 8}, {5, "sink", 8}})});
}

TEST(HouseMemory, FeedingAnEpisodeTwiceCountsItOnce) {
  BuildingMemory m("s1");
  const MemoryBounds b;
  EXPECT_TRUE(m.Feed(AB(7), b));
  const BuildingMemory once = m;
  EXPECT_FALSE(m.Feed(AB(7), b));  // a resent episode
  EXPECT_EQ(m, once);
  EXPECT_EQ(m.version(), 1u);
  ASSERT_NE(m.find_visited("A"), nullptr);
  EXPECT_EQ(m.find_visited("A")->visits, (std::vector<uint64_t>{7}));
  EXPECT_TRUE(m.find_visited("A")->edges.front().traversed);
  ASSERT_NE(m.find_frontier("C"), nullptr);  // seen from B, never stood at
  EXPECT_EQ(m.find_visited("C"), nullptr);
  EXPECT_TRUE(m.Feed(AB(8), b));  // another episode on the same path: a second visit
  EXPECT_EQ(m.find_visited("B")->visits, (std::vector<uint64_t>{7, 8}));
  EXPECT_FALSE(m.Feed(Walk(9, {}, "other-scan"), b));  // another building's episode is not this one's
}

TEST(HouseMemory, FrontierNeverHoldsObjectsAndBecomesVisited) {
  BuildingMemory m("s1");
  m.Feed(AB(1), {});
  EXPECT_EQ(m.frontier().size(), 1u);
  m.Feed(CD(2), {});
  EXPECT_TRUE(m.frontier().empty());  // C was frontier; it is visited now
  EXPECT_EQ(m.visited().size(), 4u);
  EXPECT_EQ(m.find_visited("D")->objects.size(), 2u);
}

BuildingMemory RandomState(std::mt19937* rng, int episodes) {
  BuildingMemory m("s1");
  std::uniform_int_distribution<int> vp(0, 30), obj(0, 40), view(0, 35);
  for (int e = 0; e < episodes; ++e) {
    EpisodeObservations ep;
    ep.scan = "s1";
    ep.episode_uid = (*rng)() % 1000;
    for (int s = 0; s < 4; ++s) {
      const int v = vp(*rng);
      ViewpointObservation o =
          At("v" + std::to_string(v), v,
             {{"v" + std::to_string(v + 1), v + 1.0}, {"v" + std::to_string(v + 2), v + 2.0}});
      const int oid = obj(*rng);
      o.objects.push_back({oid, "obj" + std::to_string(oid % 7), uint64_t{1} << view(*rng)});
      ep.steps.push_back(o);
    }
    m.Feed(ep, {});
  }
  return m;
}

TEST(HouseMemory, MergeIsCommutativeAssociativeAndIdempotent) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const BuildingMemory a = RandomState(&rng, 5), b = RandomState(&rng, 5), c = RandomState(&rng, 5);
    const MemoryBounds bounds;
    BuildingMemory ab("s1"), ba("s1"), abc1("s1"), abc2("s1"), aa("s1");
    ab.MergeFrom(a, bounds), ab.MergeFrom(b, bounds);
    ba.MergeFrom(b, bounds), ba.MergeFrom(a, bounds);
    EXPECT_EQ(ab.visited(), ba.visited());
    EXPECT_EQ(ab.frontier(), ba.frontier());
    abc1.MergeFrom(ab, bounds), abc1.MergeFrom(c, bounds);
    BuildingMemory bc("s1");
    bc.MergeFrom(b, bounds), bc.MergeFrom(c, bounds);
    abc2.MergeFrom(a, bounds), abc2.MergeFrom(bc, bounds);
    EXPECT_EQ(abc1.visited(), abc2.visited());
    EXPECT_EQ(abc1.frontier(), abc2.frontier());
    aa.MergeFrom(a, bounds), aa.MergeFrom(a, bounds);
    EXPECT_EQ(aa.visited(), a.visited());
    EXPECT_EQ(aa.frontier(), a.frontier());
  }
}

TEST(HouseMemory, BoundsKeepAFixedOrderWhateverTheMergeOrder) {
  std::mt19937 rng(11);
  MemoryBounds small;
  small.max_viewpoints = 6;
  small.max_visit_ids = 2;
  small.max_objects = 1;
  const BuildingMemory a = RandomState(&rng, 8), b = RandomState(&rng, 8);
  BuildingMemory ab("s1"), ba("s1");
  ab.MergeFrom(a, small), ab.MergeFrom(b, small);
  ba.MergeFrom(b, small), ba.MergeFrom(a, small);
  EXPECT_EQ(ab.entries(), 6u);
  EXPECT_EQ(ab.visited(), ba.visited());
  EXPECT_EQ(ab.frontier(), ba.frontier());
  for (const auto& [id, v] : ab.visited()) {
    EXPECT_LE(v.visits.size(), 2u);
    EXPECT_LE(v.objects.size(), 1u);
  }
  // Bounded merging is the bound of the unbounded union: nothing depends on when it was cut.
  BuildingMemory all("s1");
  all.MergeFrom(a, MemoryBounds{}), all.MergeFrom(b, MemoryBounds{});
  EXPECT_GT(all.entries(), ab.entries());
  all.Enforce(small);
  EXPECT_EQ(all.visited(), ab.visited());
  EXPECT_EQ(all.frontier(), ab.frontier());
  EXPECT_TRUE(ab.ValidateStructure(small).ok());
}

TEST(HouseMemory, BytesRoundTripAndDamagedBytesAreRefused) {
  std::mt19937 rng(5);
  BuildingMemory m = RandomState(&rng, 6);
  m.mutable_visited()->begin()->second.image_summary = {0.5f, -1.25f, 3.0f};
  const std::string bytes = EncodeBuildingMemory(m);
  auto back = DecodeBuildingMemory(bytes, {});
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(*back, m);
  // Every truncation is refused with a reason, never a crash.
  for (size_t n = 0; n < bytes.size(); n += 7) {
    auto cut = DecodeBuildingMemory(std::string_view(bytes).substr(0, n), {});
    ASSERT_FALSE(cut.ok()) << n;
    EXPECT_EQ(cut.status().code(), StatusCode::kCorruption);
  }
  // One flipped byte: refused or decoded into something that still validates.
  for (size_t i = 0; i < bytes.size(); i += 3) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ 0x5a);
    auto d = DecodeBuildingMemory(bad, {});
    if (d.ok()) {
      EXPECT_TRUE(d->ValidateStructure({}).ok());
    }
  }
  EXPECT_NE(DecodeBuildingMemory(bytes + "x", {}).message().find("after the end"), std::string::npos);
  MemoryBounds tight;
  tight.max_viewpoints = 2;
  EXPECT_NE(DecodeBuildingMemory(bytes, tight).message().find("more than the bound"), std::string::npos);

  const EpisodeObservations e = CD(42);
  auto eb = DecodeEpisodeObservations(EncodeEpisodeObservations(e), {});
  ASSERT_TRUE(eb.ok()) << eb.message();
  EXPECT_EQ(eb->steps.size(), 2u);
  EXPECT_EQ(eb->steps[1].objects, e.steps[1].objects);
  EXPECT_FALSE(DecodeBuildingMemory(EncodeEpisodeObservations(e), {}).ok());  // another kind
}

TEST(HouseMemory, ValidateNamesAViewpointOutsideTheBuilding) {
  BuildingMemory m("s1");
  m.Feed(AB(1), {});
  auto known = [](const std::string& vp) { return vp == "A" || vp == "B"; };
  const Status st = m.Validate(MemoryBounds{}, known);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("C"), std::string::npos) << st.message();
  EXPECT_TRUE(m.Validate(MemoryBounds{}, [](const std::string&) { return true; }).ok());
}

TEST(MemoryStore, SharedViewMergesWritersInOneOrderAndDropsAWriter) {
  MemoryStore x("agent-a", MemoryMode::kShared, {}), y("agent-b", MemoryMode::kShared, {});
  const BuildingMemory* ax = x.FeedOwn(AB(1));
  const BuildingMemory* by = y.FeedOwn(CD(2));
  ASSERT_NE(ax, nullptr);
  ASSERT_NE(by, nullptr);
  EXPECT_TRUE(y.PutPeer("agent-a", *ax));
  EXPECT_TRUE(x.PutPeer("agent-b", *by));
  EXPECT_FALSE(x.PutPeer("agent-b", *by));  // not newer: ignored
  EXPECT_EQ(x.counters().stale_states, 1);
  const BuildingMemory* vx = x.View("s1");
  const BuildingMemory* vy = y.View("s1");
  ASSERT_NE(vx, nullptr);
  ASSERT_NE(vy, nullptr);
  EXPECT_EQ(vx->visited(), vy->visited());
  EXPECT_EQ(vx->visited().size(), 4u);
  EXPECT_EQ(x.DropWriter("agent-b"), 1);
  EXPECT_EQ(x.View("s1")->visited().size(), 2u);  // only its own observations are left
  MemoryStore local("agent-c", MemoryMode::kLocal, {});
  local.FeedOwn(AB(3));
  local.PutPeer("agent-b", *by);
  EXPECT_EQ(local.View("s1")->visited().size(), 2u);  // local mode reads only its own
}

TEST(MemoryStore, PeerWritersAreBounded) {
  MemoryStore s("me", MemoryMode::kShared, {}, /*max_peer_writers=*/2);
  BuildingMemory m("s1");
  m.Feed(AB(1), {});
  EXPECT_TRUE(s.PutPeer("p1", m));
  EXPECT_TRUE(s.PutPeer("p2", m));
  EXPECT_FALSE(s.PutPeer("p3", m));
  EXPECT_EQ(s.counters().refused_states, 1);
  EXPECT_EQ(s.peer_writers(), 2u);
}

Eigen::VectorXf OneHot(const std::string& name) {
  Eigen::VectorXf v = Eigen::VectorXf::Zero(4);
  v[name.size() % 4] = 1;
  return v;
}

TEST(MemoryFeatures, StepTowardTheRememberedGoalObjectOnTheExploredGraph) {
  BuildingMemory m("s1");
  m.Feed(AB(1), {});
  m.Feed(CD(2), {});
  MemoryLayout layout{kMemoryLayoutVersion, 4, 0};
  const NameEmbedder embed = OneHot;
  // "towel" is the last object named: the goal phrase; it was seen at D only.
  EpisodeMemory em(&m, "Walk past the sofa and stop next to the towels.", layout, &embed);
  EXPECT_EQ(em.goal_names(), (std::vector<std::string>{"towel"}));
  EXPECT_EQ(em.landmark_names(), (std::vector<std::string>{"sofa", "towel"}));
  EXPECT_DOUBLE_EQ(em.goal_distance("D"), 0.0);
  EXPECT_DOUBLE_EQ(em.goal_distance("B"), 4.0);
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> block(3, layout.cols());
  // Standing at B, candidates A and C, STOP last.
  em.Fill("B", {"A", "C"}, {2.0, 2.0}, block);
  EXPECT_FLOAT_EQ(block(0, 6), -2.0f / 3.0f);  // toward A: 2 m farther from the towel
  EXPECT_FLOAT_EQ(block(1, 6), 2.0f / 3.0f);   // toward C: 2 m nearer
  EXPECT_FLOAT_EQ(block(2, 6), 0.0f);          // STOP gains nothing
  EXPECT_FLOAT_EQ(block(1, 7), 1.0f);          // the goal is reachable
  EXPECT_FLOAT_EQ(block(1, 8), static_cast<float>(std::exp(-2.0 / 5.0)));
  EXPECT_FLOAT_EQ(block(0, 10), 0.0f);  // B→A was never taken (A→B was)
  EXPECT_FLOAT_EQ(block(2, 5), 0.5f);   // the sofa (1 of 2 named objects) is at B
  EXPECT_FLOAT_EQ(block(0, 0), 1.0f);   // A was stood at
  // The lookahead bag of C is the lamp's embedding.
  EXPECT_TRUE(block.row(1).segment(kMemoryScalarCols, 4).isApprox(OneHot("lamp").transpose()));
  // A viewpoint the memory has never heard of: unknown, no distance.
  em.Fill("Z", {"Y"}, {2.0}, block.topRows(2));
  EXPECT_FLOAT_EQ(block(0, 3), 1.0f);
  EXPECT_FLOAT_EQ(block(0, 7), 0.0f);
  // No memory: every candidate unknown, nothing else.
  EpisodeMemory none(nullptr, "stop next to the towel", layout, &embed);
  none.Fill("B", {"A", "C"}, {2.0, 2.0}, block);
  EXPECT_FLOAT_EQ(block(0, 3), 1.0f);
  EXPECT_FLOAT_EQ(block.col(6).cwiseAbs().sum(), 0.0f);
  // The reserved labelled-goal columns stay zero in this layout.
  EXPECT_FLOAT_EQ(
      block.col(kLabelledGoalCols[0]).cwiseAbs().sum() + block.col(kLabelledGoalCols[1]).cwiseAbs().sum(),
      0.0f);
}

TEST(MemoryFeatures, AnInstructionNamingNothingRememberedSteersNowhere) {
  BuildingMemory m("s1");
  m.Feed(CD(1), {});
  MemoryLayout layout{kMemoryLayoutVersion, 0, 0};
  EpisodeMemory em(&m, "go up the stairs and wait by the piano", layout, nullptr);
  EXPECT_TRUE(em.goal_names().empty());
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> block(2, layout.cols());
  em.Fill("C", {"D"}, {2.0}, block);
  EXPECT_FLOAT_EQ(block(0, 7), 0.0f);
  EXPECT_FLOAT_EQ(block(0, 0), 1.0f);  // D itself is remembered
}

}  // namespace
}  // namespace atena::memory
