// What every role shares in common/service: the heartbeat (paced, forced on demand, the fields the
// console and the learner read) and the retry loop (backs off instead of spinning, gives up on
// its deadline or on stop, one warning per stall).
#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>

#include "common/service/heartbeat.h"
#include "common/service/local_channel.h"
#include "common/service/retry.h"
#include "tests/support/reader_util.h"

namespace atena {
namespace {

using Clock = std::chrono::steady_clock;

using testing::TakeAll;

TEST(Heartbeat, BeatsOncePerPeriodUnlessForcedAndCarriesEveryField) {
  LocalTopic<StatusMsg> topic;
  Reader<StatusMsg>* tap = topic.NewReader();
  Heartbeat hb("learner-7", kRoleLearner, 1.0, topic.NewWriter());
  const auto t0 = Clock::now();
  EXPECT_TRUE(hb.Due(t0));  // the first beat is always due
  EXPECT_TRUE(hb.Beat(t0, "ok", "atena", {kSharedModelId, 4}, {{"updates", 3}}));
  EXPECT_FALSE(hb.Due(t0 + std::chrono::milliseconds(999)));
  EXPECT_FALSE(hb.Beat(t0 + std::chrono::milliseconds(999), "ok", "", {}, {}));
  EXPECT_TRUE(hb.Beat(t0 + std::chrono::milliseconds(999), "stopping", "", {}, {}, /*force=*/true));
  // The period counts from the last beat, forced or not.
  EXPECT_FALSE(hb.Beat(t0 + std::chrono::milliseconds(1500), "ok", "", {}, {}));
  EXPECT_TRUE(hb.Beat(t0 + std::chrono::milliseconds(2000), "ok", "", {}, {}));

  const auto got = TakeAll(tap);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].id, "learner-7");
  EXPECT_EQ(got[0].role, kRoleLearner);
  EXPECT_EQ(got[0].health, "ok");
  EXPECT_EQ(got[0].detail, "atena");
  EXPECT_EQ(got[0].model_id, kSharedModelId);
  EXPECT_EQ(got[0].model_version, 4u);
  EXPECT_EQ(got[0].counter("updates", -1), 3);
  EXPECT_GT(got[0].unix_ms, 0u);
  EXPECT_EQ(got[1].health, "stopping");
  EXPECT_EQ(got[1].id, "learner-7");  // id and role stay when the rest changes
  EXPECT_EQ(got[1].role, kRoleLearner);
  EXPECT_EQ(got[1].counter("updates", -1), -1);
}

TEST(Heartbeat, WithoutAWriterNothingIsDue) {
  Heartbeat hb("agent-1", kRoleAgent, 1.0, nullptr);
  EXPECT_FALSE(hb.Due(Clock::now()));
  EXPECT_FALSE(hb.Beat(Clock::now(), "ok", "", {}, {}, true));
}

// Captures what RetryFor logs, restoring the default logger afterwards.
class RetryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    saved_ = spdlog::default_logger();
    sink_ = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(100);
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("retry-test", sink_));
  }
  void TearDown() override { spdlog::set_default_logger(saved_); }
  int Logged(spdlog::level::level_enum level) {
    int n = 0;
    for (const auto& m : sink_->last_raw()) n += m.level == level;
    return n;
  }
  std::shared_ptr<spdlog::logger> saved_;
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

TEST_F(RetryTest, RetriesWithBackoffUntilTheWriteGoesThrough) {
  int calls = 0;
  long retries = 0;
  RetryOptions o;
  o.what = "test sample";
  const auto t0 = Clock::now();
  Status st =
      RetryFor([&] { return ++calls <= 4 ? Status::Error("history full") : Status::Ok(); }, o, &retries);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(calls, 5);
  EXPECT_EQ(retries, 4);
  EXPECT_GE(ms, 1 + 2 + 4 + 8);               // it slept between tries, doubling
  EXPECT_EQ(Logged(spdlog::level::warn), 1);  // one warning for the stall, not one per try
  EXPECT_EQ(Logged(spdlog::level::info), 1);  // and one line when it ends
}

TEST_F(RetryTest, GivesUpAtTheDeadlineWithoutSpinning) {
  long calls = 0;
  RetryOptions o;
  o.timeout_s = 0.3;
  const auto t0 = Clock::now();
  Status st = RetryFor(
      [&] {
        ++calls;
        return Status::Error("history full");
      },
      o);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "history full");  // the last attempt's error, for the caller to report
  EXPECT_GE(s, 0.3);
  EXPECT_LT(s, 2.0);
  // 1+2+…+32 ms, then 50 ms steps: about a dozen tries in 0.3 s (a spinning loop makes millions).
  EXPECT_GE(calls, 3);
  EXPECT_LE(calls, 20);
  EXPECT_EQ(Logged(spdlog::level::warn), 1);
}

TEST_F(RetryTest, StopEndsTheWaitAtOnce) {
  std::atomic<bool> stop{true};
  int calls = 0;
  RetryOptions o;
  o.timeout_s = 60;
  o.stop = &stop;
  const auto t0 = Clock::now();
  Status st = RetryFor(
      [&] {
        ++calls;
        return Status::Error("history full");
      },
      o);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(calls, 1);  // one try: a sample written while stopping still gets its chance
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
}

}  // namespace
}  // namespace atena
