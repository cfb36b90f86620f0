// The console's own measure of a labeler: time per decision from the moment an episode is in
// front of them, undo share, and the summary file written on exit.
#include "oracle_console/labeler_stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/core/json_file.h"
#include "tests/support/test_util.h"

namespace atena::console {
namespace {

using std::chrono::milliseconds;

TEST(LabelerStats, TimesEachDecisionFromTheMomentItsEpisodeIsInFocus) {
  const Clock::time_point t0{};
  LabelerStats s(t0);
  EXPECT_TRUE(std::isnan(s.median_decision_s()));
  const Key a{"agent", 1}, b{"agent", 2}, c{"agent", 3};
  s.Focus(a, t0);
  s.Focus(a, t0 + milliseconds(500));  // the same episode again: its clock keeps running
  s.Decided(a, t0 + milliseconds(2000));
  s.Focus(b, t0 + milliseconds(2000));
  s.Focus(c, t0 + milliseconds(3000));  // moved on: c's clock starts here
  s.Decided(c, t0 + milliseconds(7000));
  s.Focus(b, t0 + milliseconds(7000));
  s.Decided(b, t0 + milliseconds(13000));
  s.Decided(Key{"agent", 9}, t0 + milliseconds(14000));  // not in focus: counted, not timed
  EXPECT_EQ(s.decisions(), 4);
  EXPECT_DOUBLE_EQ(s.median_decision_s(), 4.0);  // of 2, 4, 6
  EXPECT_DOUBLE_EQ(s.p90_decision_s(), 6.0);
  s.Undone();
  EXPECT_DOUBLE_EQ(s.undo_rate(), 0.25);
  EXPECT_NEAR(s.decisions_per_minute(t0 + milliseconds(60000)), 4.0, 1e-9);
}

TEST(LabelerStats, KeepsOnlyTheNewestWindowOfTimes) {
  const Clock::time_point t0{};
  LabelerStats s(t0);
  Clock::time_point t = t0;
  for (uint64_t i = 0; i < LabelerStats::kWindow + 500; ++i) {
    const Key k{"agent", i};
    s.Focus(k, t);
    t += milliseconds(i < 500 ? 100000 : 1000);  // the first 500 were slow, then 1 s each
    s.Decided(k, t);
  }
  EXPECT_DOUBLE_EQ(s.median_decision_s(), 1.0);
  EXPECT_DOUBLE_EQ(s.p90_decision_s(), 1.0);
}

TEST(LabelerStats, SummaryFileHoldsTheFigures) {
  atena::testing::TempDir dir;
  const Clock::time_point t0{};
  LabelerStats s(t0);
  s.Focus(Key{"a", 1}, t0);
  s.Decided(Key{"a", 1}, t0 + milliseconds(3000));
  const std::string path = dir.path() + "/alice.labeler.json";
  ArrivalStats arrivals;
  arrivals.Arrived(100);
  arrivals.Drawn(112);
  ASSERT_TRUE(s.WriteSummary(path, "alice", 1, 10, 0.9, t0 + milliseconds(60000), &arrivals).ok());
  auto j = ReadJsonFile(path);
  ASSERT_TRUE(j.ok()) << j.message();
  EXPECT_EQ((*j)["request_to_screen_ms"]["n"], 1);
  EXPECT_DOUBLE_EQ((*j)["request_to_screen_ms"]["p50"].get<double>(), 12.0);
  EXPECT_EQ((*j)["labeler_id"], "alice");
  EXPECT_EQ((*j)["decisions"], 1);
  EXPECT_DOUBLE_EQ((*j)["median_decision_s"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ((*j)["gold_accuracy"].get<double>(), 0.9);
  // Without gold checks and decisions: nulls, not made-up numbers.
  LabelerStats none(t0);
  ASSERT_TRUE(none.WriteSummary(path, "bob", 0, -1, 0, t0).ok());
  j = ReadJsonFile(path);
  ASSERT_TRUE(j.ok());
  EXPECT_TRUE((*j)["median_decision_s"].is_null());
  EXPECT_TRUE((*j)["gold_checked"].is_null());
  EXPECT_FALSE(s.WriteSummary(dir.path() + "/no/such/dir/x.json", "alice", 1, -1, 0, t0).ok());
}

TEST(ArrivalStats, EveryArrivalIsTimedAtTheNextFrameOnly) {
  ArrivalStats a;
  EXPECT_TRUE(std::isnan(a.p50_ms()));
  a.Arrived(1000);
  a.Arrived(1005);
  a.Drawn(1010.5);
  a.Drawn(2000);  // nothing new: nothing counted
  EXPECT_EQ(a.count(), 2);
  EXPECT_DOUBLE_EQ(a.p50_ms(), 5.5);
  EXPECT_DOUBLE_EQ(a.max_ms(), 10.5);
  a.Arrived(3000);
  a.Drawn(2999);  // a publisher's clock ahead of ours: not a negative wait
  EXPECT_EQ(a.count(), 3);
  EXPECT_DOUBLE_EQ(a.p50_ms(), 5.5);
  EXPECT_GE(a.p99_ms(), 0.0);
}

}  // namespace
}  // namespace atena::console
