// Bounded memory of the labelers over a long stream: 50,000 LabelRequests through a LabelDesk
// (journaled) and through the scripted OracleService, against a fake learner that reuses slots,
// answers every Label with a LabelAck and lets some requests time out or go to another labeler.
// Every in-memory table must stay within its bound the whole time, and so must a desk that
// replays the 50,000-decision journal.
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "common/nav/dataset.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/label_link.h"
#include "oracle_console/oracle_service.h"
#include "tests/oracle_console/label_fakes.h"
#include "tests/support/test_world.h"

namespace atena::console {
namespace {

using testing::FakeLearner;

constexpr int kRequests = 50000;

// The largest each table got.
struct Peak {
  DeskSizes s;
  void Note(const DeskSizes& d) {
    s.queue = std::max(s.queue, d.queue);
    s.decisions = std::max(s.decisions, d.decisions);
    s.tombstones = std::max(s.tombstones, d.tombstones);
    s.tombstone_order = std::max(s.tombstone_order, d.tombstone_order);
    s.taken = std::max(s.taken, d.taken);
    s.skip_order = std::max(s.skip_order, d.skip_order);
    s.slots = std::max(s.slots, d.slots);
    s.learners = std::max(s.learners, d.learners);
    s.confirm_times = std::max(s.confirm_times, d.confirm_times);
    s.warnings = std::max(s.warnings, d.warnings);
  }
};

void ExpectBounded(const DeskSizes& s, const DeskOptions& o, size_t in_flight, size_t confirms_per_minute) {
  EXPECT_LE(s.queue, in_flight);
  EXPECT_LE(s.decisions, o.history + in_flight);
  EXPECT_LE(s.tombstones, o.max_tombstones);
  EXPECT_LE(s.tombstone_order, o.max_tombstones);
  EXPECT_LE(s.taken, in_flight);
  EXPECT_LE(s.skip_order, in_flight);
  EXPECT_LE(s.slots, in_flight);
  EXPECT_LE(s.learners, 1u);
  EXPECT_LE(s.confirm_times, confirms_per_minute);
  EXPECT_EQ(s.warnings, 0u);
}

TEST(LabelMemory, DeskTablesStayBoundedOverFiftyThousandRequests) {
  testing::FastTempDir dir;
  DeskOptions o;
  o.labeler_id = "me";
  o.grace_s = 0.5;
  o.tombstone_s = 300;  // bound by time here (the count bound is reached in the oracle's test)
  o.journal_path = dir.file("me.journal");
  o.journal_compact_bytes = 0;  // the whole stream stays in the journal, for the replay below
  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<LabelMsg> labels;
  LocalTopic<LabelAckMsg> acks;
  FakeLearner learner(&requests, &labels, &acks);
  Clock::time_point now = Clock::now();
  Peak peak;
  size_t tombstones_at_20k = 0, tombstones_at_50k = 0;
  {
    auto opened = LabelDesk::Open(o, now);
    ASSERT_TRUE(opened.ok()) << opened.message();
    LabelDesk& desk = **opened;
    const OraclePorts ports{requests.NewReader(), labels.NewWriter(), nullptr, acks.NewReader()};
    auto take = [&] {
      while (auto r = ports.requests->TryTake())
        if (r->ok()) desk.OnRequest(r->value().value, now);
    };
    long decided = 0;
    for (int i = 0; i < kRequests; ++i) {
      const uint64_t uid = static_cast<uint64_t>(i);
      learner.Open("agent", uid);
      take();
      // Fates: most are labeled here; some go to another labeler or time out, some after a skip.
      if (i % 10 == 3) {
        learner.Close({"agent", uid}, "other");
      } else if (i % 10 == 7) {
        ASSERT_TRUE(desk.Skip({"agent", uid}).ok());
        learner.Close({"agent", uid}, "timeout");
      } else {
        ASSERT_TRUE(desk.Decide({"agent", uid}, i % 2 == 0, now).ok());
        ++decided;
      }
      if (i % 100 == 0) learner.drop_acks = 1;  // some answers are lost: resent and confirmed later
      now += std::chrono::milliseconds(50);
      take();
      ExchangeLabels(&desk, ports, now);
      learner.Pump();
      ExchangeLabels(&desk, ports, now);
      if (i % 1000 == 0) learner.ForgetApplied();
      peak.Note(desk.sizes());
      if (i == 20000) tombstones_at_20k = desk.sizes().tombstones;
      if (i == kRequests - 1) tombstones_at_50k = desk.sizes().tombstones;
    }
    // Drain what is left in flight.
    for (int round = 0; round < 10 && desk.pending() + desk.unconfirmed() > 0; ++round) {
      now += std::chrono::seconds(2);
      ExchangeLabels(&desk, ports, now);
      learner.Pump();
      ExchangeLabels(&desk, ports, now);
    }
    EXPECT_EQ(desk.pending() + desk.unconfirmed(), 0u);
    EXPECT_EQ(desk.labeled(), decided);
    EXPECT_EQ(learner.open(), 0u);
    // In flight at once: a request or two and the decisions waiting out their 0.5 s grace (10
    // requests at 50 ms each) or an acknowledgement.
    ExpectBounded(peak.s, o, 16, 60 * 20 + 1);
    // Flat, not growing: at 20,000 requests the tombstones were already at their bound (the
    // last 300 s of requests, 50 ms apart), give or take the requests still open.
    EXPECT_NEAR(static_cast<double>(tombstones_at_50k), static_cast<double>(tombstones_at_20k), 20.0);
    EXPECT_NEAR(static_cast<double>(tombstones_at_20k), 300 / 0.05, 20.0);
    RecordProperty("peak_tombstones", static_cast<int>(peak.s.tombstones));
    RecordProperty("peak_decisions", static_cast<int>(peak.s.decisions));
  }
  // The journal holds all 50,000 decisions; a desk replaying it keeps only what is bounded.
  auto c = ScanJournal(o.journal_path, [](const JournalEntry&) {});
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_GT(c->records, static_cast<uint64_t>(kRequests) * 2);
  auto again = LabelDesk::Open(o, now);
  ASSERT_TRUE(again.ok()) << again.message();
  const DeskSizes s = (*again)->sizes();
  EXPECT_LE(s.decisions, o.history);
  EXPECT_LE(s.tombstones, o.max_tombstones);
  EXPECT_EQ(s.queue, 0u);
  EXPECT_EQ((*again)->pending() + (*again)->unconfirmed(), 0u);
}

TEST(LabelMemory, OracleServiceTablesStayBoundedOverFiftyThousandRequests) {
  spdlog::set_level(spdlog::level::err);  // a warning per unanswerable request
  testing::FastTempDir dir;
  const Status written = testing::WriteGeneratedWorld(dir.file("world"), {1, 1, {1, 1, 4}, {1, 1, 1}});
  ASSERT_TRUE(written.ok()) << written.message();
  auto ds = LoadDataset(WorldSpec(dir.file("world"), Task::kR2R, {"val_unseen"}));
  ASSERT_TRUE(ds.ok()) << ds.message();
  const EpisodeSet& split = *ds->split("val_unseen");
  ASSERT_FALSE(split.episodes.empty());
  ScriptedOracle scripted(&ds->graphs, &split, nullptr, OracleConfig{});

  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<LabelMsg> labels;
  LocalTopic<LabelAckMsg> acks;
  LocalTopic<StatusMsg> status;
  FakeLearner learner(&requests, &labels, &acks);
  OracleServiceOptions so;
  so.journal_path = dir.file("oracle.journal");
  auto created = OracleService::Create(
      &scripted, &ds->graphs,
      OraclePorts{requests.NewReader(), labels.NewWriter(), status.NewWriter(), acks.NewReader()}, so);
  ASSERT_TRUE(created.ok()) << created.message();
  OracleService& oracle = **created;
  Peak peak;
  size_t max_planned = 0;
  for (int i = 0; i < kRequests; ++i) {
    const Episode& ep = split.episodes[static_cast<size_t>(i) % split.episodes.size()];
    LabelRequestMsg r;
    r.agent_id = "agent";
    r.episode_uid = static_cast<uint64_t>(i);
    r.instr_id = ep.instr_id;
    r.scan = ep.scan;
    r.path_ids = ep.path;
    if (i % 10 == 9) r.scan = "no-such-scan";  // unanswerable: stays queued until it times out
    learner.Open(r);
    if (i % 10 == 5) learner.Close({"agent", r.episode_uid}, "other");
    oracle.Poll();
    if (i % 10 == 9) learner.Close({"agent", r.episode_uid}, "timeout");
    learner.Pump();
    oracle.Poll();
    if (i % 1000 == 0) learner.ForgetApplied();
    peak.Note(oracle.desk().sizes());
    max_planned = std::max(max_planned, oracle.planned());
  }
  const OracleStats st = oracle.stats();
  EXPECT_EQ(st.answered, kRequests * 8 / 10);
  EXPECT_EQ(st.confirmed, st.answered);
  EXPECT_EQ(st.unknown, kRequests / 10);
  EXPECT_EQ(learner.open(), 0u);
  console::DeskOptions d;                                       // the service's desk: the default bounds
  ExpectBounded(peak.s, d, 4, static_cast<size_t>(kRequests));  // (real time: all within a minute)
  EXPECT_EQ(peak.s.tombstones, d.max_tombstones);  // 50,000 closed within seconds: the count bound
  EXPECT_LE(max_planned, 2u);
  EXPECT_EQ(oracle.planned(), 0u);
  RecordProperty("peak_tombstones", static_cast<int>(peak.s.tombstones));
  spdlog::set_level(spdlog::level::info);
}

}  // namespace
}  // namespace atena::console
