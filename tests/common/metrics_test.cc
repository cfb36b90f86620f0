// Every DUET metric on small hand-made graphs whose answers are worked out by hand, plus the
// rolling-row DTW against a naive full-matrix DTW on random walks.
#include "common/metrics/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace atena {
namespace {

// A - B - C - D - E on the x axis, 2 m apart, and F 3 m off C (so d(C, F) is exactly 3):
//
//                 F (4,3)
//                 |
//   A(0) - B(2) - C(4) - D(6) - E(8)
//
// plus an island G - H far away (another component).
enum : int { A, B, C, D, E, F, G, H };

NavGraph LineGraph() {
  std::vector<Viewpoint> vps;
  auto add = [&](const char* id, double x, double y) {
    vps.push_back({id, Eigen::Vector3d(x, y, 0.0), 1.5});
  };
  add("A", 0, 0), add("B", 2, 0), add("C", 4, 0), add("D", 6, 0), add("E", 8, 0), add("F", 4, 3);
  add("G", 100, 0), add("H", 101, 0);
  auto g = NavGraph::Build("line", std::move(vps), {{A, B}, {B, C}, {C, D}, {D, E}, {C, F}, {G, H}});
  EXPECT_TRUE(g.ok());
  return std::move(g).value();
}

class MetricsTest : public ::testing::Test {
 protected:
  R2RScores R2R(const std::vector<int>& path) { return ScoreR2R(g_, path, ref_, &scratch_); }
  ReverieScores Reverie(const std::vector<int>& path, bool grounded) {
    return ScoreReverie(g_, path, ref_, goals_, grounded);
  }
  // coverage term of one reference viewpoint at distance `m` from the path
  static double Cov(double m) { return std::exp(-m / 3.0); }

  NavGraph g_ = LineGraph();
  std::vector<int> ref_ = {A, B, C, D};  // L* = 6, |ref| = 4, goal D
  std::vector<int> goals_ = {D, F};      // REVERIE: the object is seen from D and F (sorted)
  MetricScratch scratch_;
};

TEST_F(MetricsTest, GraphDistancesAreWhatTheHandCalculationsAssume) {
  EXPECT_DOUBLE_EQ(g_.distance(A, D), 6.0);
  EXPECT_DOUBLE_EQ(g_.distance(C, F), 3.0);
  EXPECT_DOUBLE_EQ(g_.distance(F, A), 7.0);
  EXPECT_DOUBLE_EQ(g_.distance(F, D), 5.0);
  EXPECT_EQ(g_.distance(A, G), kUnreachable);
  EXPECT_DOUBLE_EQ(PathLength(g_, ref_), 6.0);
}

TEST_F(MetricsTest, StopAtStart) {
  const R2RScores s = R2R({A});
  EXPECT_DOUBLE_EQ(s.tl, 0.0);
  EXPECT_DOUBLE_EQ(s.ne, 6.0);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 0.0);
  EXPECT_EQ(s.spl, 0.0);
  // DTW = d(A,A) + d(A,B) + d(A,C) + d(A,D) = 12 → exp(-12 / 12).
  EXPECT_DOUBLE_EQ(Dtw(g_, std::vector<int>{A}, ref_, &scratch_), 12.0);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-1.0));
  EXPECT_EQ(s.sdtw, 0.0);
  // length(path) = 0, so expected / (expected + expected) = 1/2.
  const double coverage = (Cov(0) + Cov(2) + Cov(4) + Cov(6)) / 4;
  EXPECT_DOUBLE_EQ(s.cls, coverage * 0.5);
}

TEST_F(MetricsTest, StayInPlaceRepeatsChangeNothingHere) {
  // Repeats are scored as given (not collapsed); with all rows at A the best warp still costs 12.
  const R2RScores once = R2R({A});
  const R2RScores thrice = R2R({A, A, A});
  EXPECT_DOUBLE_EQ(thrice.tl, 0.0);
  EXPECT_DOUBLE_EQ(thrice.ne, once.ne);
  EXPECT_DOUBLE_EQ(thrice.ndtw, once.ndtw);
  EXPECT_DOUBLE_EQ(thrice.cls, once.cls);
}

TEST_F(MetricsTest, RepeatsAreDtwRowsOfTheirOwn) {
  // [A, B, B, C, D] vs [A, B, C, D]: the repeated B aligns with ref B at cost 0 ...
  EXPECT_DOUBLE_EQ(Dtw(g_, std::vector<int>{A, B, B, C, D}, ref_, &scratch_), 0.0);
  // ... but a repeated final D against a reference ending at C costs d(D, C) twice over.
  const std::vector<int> ref = {A, B, C};
  EXPECT_DOUBLE_EQ(Dtw(g_, std::vector<int>{A, B, C, D}, ref, &scratch_), 2.0);
  EXPECT_DOUBLE_EQ(Dtw(g_, std::vector<int>{A, B, C, D, D}, ref, &scratch_), 4.0);
}

TEST_F(MetricsTest, GoOutAndComeBackToStart) {
  const R2RScores s = R2R({A, B, A});
  EXPECT_DOUBLE_EQ(s.tl, 4.0);
  EXPECT_DOUBLE_EQ(s.ne, 6.0);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 0.0);  // closest approach is B, 4 m from D
  // Cheapest warp: (A,A) 0, (B,B) 0, (B,C) 2, then the last A must cover D: (A,D) 6 → 8.
  EXPECT_DOUBLE_EQ(Dtw(g_, std::vector<int>{A, B, A}, ref_, &scratch_), 8.0);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-8.0 / 12.0));
  // coverage: A 0, B 0, C 2, D 4 away; expected = cov·6, length = 4.
  const double coverage = (Cov(0) + Cov(0) + Cov(2) + Cov(4)) / 4;
  const double expected = coverage * 6;
  EXPECT_DOUBLE_EQ(s.cls, coverage * expected / (expected + std::abs(expected - 4.0)));
}

TEST_F(MetricsTest, ExactReference) {
  const R2RScores s = R2R(ref_);
  EXPECT_DOUBLE_EQ(s.tl, 6.0);
  EXPECT_DOUBLE_EQ(s.ne, 0.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_EQ(s.osr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 1.0);
  EXPECT_DOUBLE_EQ(s.ndtw, 1.0);
  EXPECT_DOUBLE_EQ(s.sdtw, 1.0);
  EXPECT_DOUBLE_EQ(s.cls, 1.0);
}

TEST_F(MetricsTest, DetourThroughSideBranch) {
  // A B C F C D: TL = 2+2+3+3+2 = 12; the F row warps onto ref C at cost 3.
  const R2RScores s = R2R({A, B, C, F, C, D});
  EXPECT_DOUBLE_EQ(s.tl, 12.0);
  EXPECT_DOUBLE_EQ(s.ne, 0.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_EQ(s.osr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 0.5);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-3.0 / 12.0));
  EXPECT_DOUBLE_EQ(s.sdtw, std::exp(-3.0 / 12.0));
  EXPECT_DOUBLE_EQ(s.cls, 0.5);  // full coverage, 6 / (6 + |6 - 12|)
}

TEST_F(MetricsTest, OvershootWithinMargin) {
  // Ends at E, 2 m past the goal: still a success.
  const R2RScores s = R2R({A, B, C, D, E});
  EXPECT_DOUBLE_EQ(s.tl, 8.0);
  EXPECT_DOUBLE_EQ(s.ne, 2.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 0.75);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-2.0 / 12.0));
  EXPECT_DOUBLE_EQ(s.cls, 0.75);  // 6 / (6 + 2)
}

TEST_F(MetricsTest, RevisitBackAndForth) {
  // A B A B C D: TL 10; the extra A, B rows warp at a total cost of 2.
  const R2RScores s = R2R({A, B, A, B, C, D});
  EXPECT_DOUBLE_EQ(s.tl, 10.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 0.6);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-2.0 / 12.0));
  EXPECT_DOUBLE_EQ(s.cls, 0.6);  // 6 / (6 + 4)
}

TEST_F(MetricsTest, ShortStopInsideMarginHasFullSpl) {
  // Stops at C, 2 m short: success, and TL 4 < L* 6 so SPL = 6 / max(4, 6) = 1.
  const R2RScores s = R2R({A, B, C});
  EXPECT_DOUBLE_EQ(s.ne, 2.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 1.0);
  EXPECT_DOUBLE_EQ(s.ndtw, std::exp(-2.0 / 12.0));
  const double coverage = (3 + Cov(2)) / 4;
  const double expected = coverage * 6;
  EXPECT_DOUBLE_EQ(s.cls, coverage * expected / (expected + std::abs(expected - 4.0)));
}

TEST_F(MetricsTest, ExactlyThreeMetresIsNotASuccess) {
  const std::vector<int> ref = {A, B, C};
  const R2RScores s = ScoreR2R(g_, std::vector<int>{A, B, C, F}, ref, &scratch_);
  EXPECT_DOUBLE_EQ(s.ne, 3.0);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 1.0);  // it passed through C
  EXPECT_EQ(s.spl, 0.0);
  EXPECT_EQ(s.sdtw, 0.0);
}

TEST_F(MetricsTest, PassTheGoalThenWanderOff) {
  // A B C D C F ends 5 m from D: failure, but the path touched D.
  const R2RScores s = R2R({A, B, C, D, C, F});
  EXPECT_DOUBLE_EQ(s.tl, 11.0);
  EXPECT_DOUBLE_EQ(s.ne, 5.0);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 1.0);
  EXPECT_EQ(s.spl, 0.0);
  EXPECT_EQ(s.sdtw, 0.0);
  EXPECT_GT(s.ndtw, 0.0);
}

TEST_F(MetricsTest, SplFloorOfOneCentimetre) {
  EXPECT_DOUBLE_EQ(Spl(1.0, 0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(Spl(1.0, 0.0, 0.005), 0.5);
  EXPECT_DOUBLE_EQ(Spl(0.0, 5.0, 5.0), 0.0);
}

TEST_F(MetricsTest, ClsOfZeroLengthReferenceAndPath) {
  // 0/0 in the length factor is taken as 1 (lengths agree): CLS = coverage = 1 here.
  const std::vector<int> ref = {C};
  EXPECT_DOUBLE_EQ(Cls(g_, std::vector<int>{C}, ref), 1.0);
  EXPECT_DOUBLE_EQ(Cls(g_, std::vector<int>{C, C}, ref), 1.0);
  // A non-zero path against a zero-length reference scores 0.
  EXPECT_DOUBLE_EQ(Cls(g_, std::vector<int>{C, D}, ref), 0.0);
}

TEST_F(MetricsTest, ReverieGoalSets) {
  // Ends at F (a goal viewpoint): success although F is not the reference end.
  ReverieScores s = Reverie({A, B, C, F}, true);
  EXPECT_DOUBLE_EQ(s.tl, 7.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_EQ(s.osr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 6.0 / 7.0);
  EXPECT_EQ(s.rgs, 1.0);
  EXPECT_DOUBLE_EQ(s.rgspl, 6.0 / 7.0);
  // Passes D, ends at E (not a goal, though within 3 m of one): REVERIE has no margin.
  s = Reverie({A, B, C, D, E}, true);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 1.0);
  EXPECT_EQ(s.spl, 0.0);
  // Grounding counts on its own, whatever the navigation did (as DUET scores it).
  EXPECT_EQ(s.rgs, 1.0);
  EXPECT_DOUBLE_EQ(s.rgspl, 6.0 / 8.0);
  // Never near a goal.
  s = Reverie({A, B}, false);
  EXPECT_EQ(s.sr, 0.0);
  EXPECT_EQ(s.osr, 0.0);
  EXPECT_EQ(s.rgs, 0.0);
  EXPECT_EQ(s.rgspl, 0.0);
}

TEST_F(MetricsTest, ReverieExactReferenceWrongObject) {
  const ReverieScores s = Reverie(ref_, false);
  EXPECT_DOUBLE_EQ(s.tl, 6.0);
  EXPECT_EQ(s.sr, 1.0);
  EXPECT_DOUBLE_EQ(s.spl, 1.0);
  EXPECT_EQ(s.rgs, 0.0);
  EXPECT_EQ(s.rgspl, 0.0);
}

// Straightforward full-matrix DTW, the way the DUET code writes it.
double NaiveDtw(const NavGraph& g, const std::vector<int>& p, const std::vector<int>& r) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> m(p.size() + 1, std::vector<double>(r.size() + 1, inf));
  m[0][0] = 0.0;
  for (size_t i = 1; i <= p.size(); ++i)
    for (size_t j = 1; j <= r.size(); ++j)
      m[i][j] = g.distance(p[i - 1], r[j - 1]) + std::min({m[i - 1][j], m[i][j - 1], m[i - 1][j - 1]});
  return m[p.size()][r.size()];
}

std::vector<int> RandomWalk(const NavGraph& g, int start, int steps, std::mt19937* rng) {
  std::vector<int> walk = {start};
  for (int k = 0; k < steps; ++k) {
    const auto& nb = g.neighbors(walk.back());
    std::uniform_int_distribution<int> pick(0, static_cast<int>(nb.size()));  // nb.size() = stay
    const int i = pick(*rng);
    walk.push_back(i == static_cast<int>(nb.size()) ? walk.back() : nb[i]);
  }
  return walk;
}

TEST_F(MetricsTest, RollingDtwMatchesFullMatrixAndScoresStayFinite) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 500; ++trial) {
    const std::vector<int> path = RandomWalk(g_, A, 1 + trial % 12, &rng);
    const std::vector<int> ref = RandomWalk(g_, A, 1 + trial % 5, &rng);
    ASSERT_NEAR(Dtw(g_, path, ref, &scratch_), NaiveDtw(g_, path, ref), 1e-9) << "trial " << trial;
    // Paths that only move along edges from the reference start never meet an unreachable pair.
    const R2RScores s = ScoreR2R(g_, path, ref, &scratch_);
    for (double v : {s.tl, s.ne, s.sr, s.osr, s.spl, s.ndtw, s.sdtw, s.cls}) ASSERT_TRUE(std::isfinite(v));
    for (double v : {s.sr, s.osr, s.spl, s.ndtw, s.sdtw, s.cls}) {
      ASSERT_GE(v, 0.0);
      ASSERT_LE(v, 1.0 + 1e-12);
    }
  }
}

}  // namespace
}  // namespace atena
