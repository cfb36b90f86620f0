// A labeler killed at every point of the label exchange, then restarted on its journal: a desk
// (with its journal) is destroyed without any shutdown after each step of a script of decisions,
// sends, learner answers and confirmations — and, separately, with the journal cut at every byte
// of its last record (a crash in the middle of a write). After each restart the desk carries on
// against the same fake learner, which also loses Labels and acknowledgements. Every episode must
// reach the learner and be applied exactly once with the label the person gave, and be confirmed
// exactly once in the journal.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/label_link.h"
#include "tests/oracle_console/label_fakes.h"

namespace atena::console {
namespace {

using testing::FakeLearner;
using testing::RecordStarts;

constexpr int kEpisodes = 4;
bool Truth(uint64_t uid) { return uid % 2 == 1; }

// The labeler process: a desk on the journal and its own endpoints (a restarted process has new
// readers, which see only what is written from then on).
struct Labeler {
  std::unique_ptr<LabelDesk> desk;
  OraclePorts ports;
};

// Everything that outlives the labeler: the learner and the topics.
struct World {
  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<LabelMsg> labels;
  LocalTopic<LabelAckMsg> acks;
  FakeLearner learner{&requests, &labels, &acks};
};

class LabelCrashTest : public ::testing::Test {
 protected:
  // A fresh learner, no journal.
  void Reset() {
    world_ = std::make_unique<World>();
    std::filesystem::remove(journal_);
  }

  Labeler Start(Clock::time_point now) {
    DeskOptions o;
    o.labeler_id = "console";
    o.grace_s = 0;
    o.resend_s = 2;
    o.journal_path = journal_;
    Labeler l;
    l.ports = OraclePorts{world_->requests.NewReader(), world_->labels.NewWriter(), nullptr,
                          world_->acks.NewReader()};
    auto d = LabelDesk::Open(o, now);
    EXPECT_TRUE(d.ok()) << d.message();
    if (d.ok()) l.desk = std::move(d).value();
    world_->learner.Reannounce();  // what a late joiner of the TRANSIENT_LOCAL request topic receives
    return l;
  }
  static void TakeRequests(Labeler& l, Clock::time_point now) {
    while (auto r = l.ports.requests->TryTake())
      if (r->ok() && !r->value().disposed) l.desk->OnRequest(r->value().value, now);
  }
  // The person: decides every queued request with its truth.
  static void DecideAll(Labeler& l, Clock::time_point now) {
    std::vector<Key> keys;
    for (const QueuedRequest* q : l.desk->Queue())
      keys.emplace_back(q->request.agent_id, q->request.episode_uid);
    for (const Key& k : keys) EXPECT_TRUE(l.desk->Decide(k, Truth(k.second), now).ok());
  }

  // The steps of one session, each a point where the process may die.
  std::vector<std::function<void(Labeler&)>> Script() {
    auto take = [this](Labeler& l) { TakeRequests(l, now_); };
    auto decide_one = [this](uint64_t uid) {
      return [this, uid](Labeler& l) {
        TakeRequests(l, now_);
        ASSERT_TRUE(l.desk->Decide({"agent", uid}, Truth(uid), now_).ok());
      };
    };
    auto exchange = [this](Labeler& l) { ExchangeLabels(l.desk.get(), l.ports, now_); };
    auto learner = [this](Labeler&) { world_->learner.Pump(); };
    auto later = [this](Labeler&) { now_ += std::chrono::seconds(3); };
    return {take,     decide_one(0), exchange, learner,  exchange,      decide_one(1), decide_one(2),
            exchange, learner,       later,    exchange, decide_one(3), exchange,      later,
            exchange, learner,       exchange, later,    exchange,      learner,       exchange};
  }

  // After a restart: the person decides what came back to the queue; the exchange runs until the
  // learner has everything and the desk nothing unconfirmed.
  void Finish(Labeler& l) {
    for (int round = 0; round < 50; ++round) {
      TakeRequests(l, now_);
      DecideAll(l, now_);
      ExchangeLabels(l.desk.get(), l.ports, now_);
      world_->learner.Pump();
      ExchangeLabels(l.desk.get(), l.ports, now_);
      if (world_->learner.open() == 0 && l.desk->pending() + l.desk->unconfirmed() == 0 &&
          l.desk->Queue().empty())
        return;
      now_ += std::chrono::seconds(2);
    }
    ADD_FAILURE() << "not done after 50 rounds: learner has " << world_->learner.open() << " open, desk "
                  << l.desk->pending() << " pending, " << l.desk->unconfirmed() << " unconfirmed";
  }

  void ExpectEveryLabelAppliedAndConfirmedOnce(const std::string& what) {
    SCOPED_TRACE(what);
    for (uint64_t uid = 0; uid < kEpisodes; ++uid) {
      const Key k{"agent", uid};
      ASSERT_EQ(world_->learner.applied.count(k), 1u) << "episode " << uid << " never applied";
      EXPECT_EQ(world_->learner.applied.at(k), Truth(uid)) << "episode " << uid;
      EXPECT_EQ(world_->learner.applied_count.at(k), 1) << "episode " << uid;
      EXPECT_GE(world_->learner.label_count.at(k), 1) << "episode " << uid;
    }
    auto c = ReadJournal(journal_);
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->damage, "");
    std::map<Key, int> confirmed;
    for (const JournalEntry& e : c->entries)
      if (e.kind == JournalEntry::Kind::kConfirmed) ++confirmed[{e.agent_id, e.episode_uid}];
    for (uint64_t uid = 0; uid < kEpisodes; ++uid)
      EXPECT_EQ(confirmed[Key("agent", uid)], 1) << "episode " << uid << " confirmations in the journal";
  }

  // Opens the episodes, runs the script until step `kill_after` (inclusive), drops the desk,
  // applies `damage` to the journal, restarts and finishes.
  void Run(size_t kill_after, const std::function<void()>& damage) {
    {
      Labeler l = Start(now_);
      ASSERT_NE(l.desk, nullptr);
      for (uint64_t uid = 0; uid < kEpisodes; ++uid) world_->learner.Open("agent", uid);
      const auto script = Script();
      for (size_t i = 0; i <= kill_after && i < script.size(); ++i) script[i](l);
      // kill -9: the desk goes without a word; what it had not journaled is gone.
    }
    damage();
    Labeler l = Start(now_);
    ASSERT_NE(l.desk, nullptr);
    Finish(l);
  }

  testing::FastTempDir dir_;
  const std::string journal_ = dir_.file("console.journal");
  Clock::time_point now_ = Clock::now();
  std::unique_ptr<World> world_;
};

TEST_F(LabelCrashTest, KilledAfterAnyStepNothingIsLostOrAppliedTwice) {
  const size_t steps = Script().size();
  for (size_t k = 0; k < steps; ++k) {
    for (int loss : {0, 1}) {
      Reset();
      world_->learner.drop_acks = loss;    // the first answer lost on the way back
      world_->learner.drop_labels = loss;  // and the first Label on the way there
      Run(k, [] {});
      ExpectEveryLabelAppliedAndConfirmedOnce("killed after step " + std::to_string(k) + ", loss " +
                                              std::to_string(loss));
      if (HasFailure()) return;
    }
  }
}

TEST_F(LabelCrashTest, KilledDuringAnyByteOfTheLastWriteNothingIsLostOrAppliedTwice) {
  const size_t steps = Script().size();
  int runs = 0;
  for (size_t k = 0; k < steps; ++k) {
    // Where the journal's last record lies after step k (a dry run of the same steps).
    Reset();
    std::vector<uint64_t> starts;
    {
      Labeler l = Start(now_);
      ASSERT_NE(l.desk, nullptr);
      for (uint64_t uid = 0; uid < kEpisodes; ++uid) world_->learner.Open("agent", uid);
      const auto script = Script();
      for (size_t i = 0; i <= k; ++i) script[i](l);
      starts = RecordStarts(journal_);
    }
    if (starts.size() < 2) continue;  // nothing journaled yet
    const uint64_t last = starts[starts.size() - 2], end = starts.back();
    for (uint64_t cut = last; cut < end; ++cut) {
      Reset();
      Run(k, [&] { std::filesystem::resize_file(journal_, cut); });
      ExpectEveryLabelAppliedAndConfirmedOnce("killed after step " + std::to_string(k) +
                                              ", journal cut at byte " + std::to_string(cut) + " of [" +
                                              std::to_string(last) + ", " + std::to_string(end) + ")");
      ++runs;
      if (HasFailure()) return;
    }
  }
  EXPECT_GT(runs, 100);  // every byte of a dozen or so different last records
  RecordProperty("restarts", runs);
}

}  // namespace
}  // namespace atena::console
