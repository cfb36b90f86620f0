// The durable learner: a learner destroyed without a clean stop (what kill -9 leaves: a synced
// log, no final snapshot) and started again from its journal ends with bit-identical weights to
// one that never stopped; resent trajectories and labels are acknowledged, never applied twice
// (and counted, across a restart too);
// an episode waiting for a label survives the restart; a torn log tail loses only what was never
// acknowledged; a journal of other settings is refused.
#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>

#include "common/nav/dataset.h"
#include "common/nav/roles.h"
#include "common/service/local_channel.h"
#include "learner/learner_service.h"
#include "tests/support/reader_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

struct World : testing::LoadedWorld {
  testing::TempDir dir;
  std::vector<TrajectoryMsg> trajs;  // the stream every learner below is fed
};
World* w_ = nullptr;
// The tests below run the paper's atena unless a test switches to the atena+ safeguards (budget
// routing, margin, anchor, collapse guard), whose state a restart must carry too.
bool g_safeguards = false;

class LearnerDurableTest : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    w_ = new World();
    const Status loaded =
        testing::WriteAndLoadWorld(w_->dir.path(), {1, 2, {2, 1, 6}, {1, 1, 1}}, testing::kTinyPolicy, w_);
    ASSERT_TRUE(loaded.ok()) << loaded.message();
    AgentCore agent(*w_->policy, NavContext{&w_->enc, &w_->tok}, &w_->ds.graphs);
    const auto& eps = w_->ds.split("val_unseen")->episodes;
    for (size_t i = 0; i < 30 && i < eps.size(); ++i) {
      auto t = agent.Navigate(eps[i]);
      ASSERT_TRUE(t.ok()) << t.message();
      TrajectoryMsg m;
      m.agent_id = "agent-1";
      m.model_id = kSharedModelId;
      m.episode_index = i;
      m.episode_uid = EpisodeUid(0xabcd, i);
      m.instruction = eps[i].instruction;
      const NavGraph* g = w_->ds.graphs.find(eps[i].scan);
      for (int v : t->path) m.path_ids.push_back(g->id(v));
      m.traj = std::move(t).value();
      w_->trajs.push_back(std::move(m));
    }
  }
  static void TearDownTestSuite() { delete w_; }

  static adapt::AdaptConfig Adapt() {
    adapt::AdaptConfig a;
    a.method = adapt::Method::kAtena;
    a.lr_human = 1e-3;
    a.lr_self = 1e-4;
    if (g_safeguards) {
      a.method = adapt::Method::kAtenaPlus;
      a.self_margin = 0.001;
      a.anchor = 0.05;
      a.failure_lr_scale = 0.5;
      a.guard_window = 3;
    }
    return a;
  }
  // About half the episodes above δ: both routes are taken.
  static adapt::SamplingConfig Sampling() {
    std::vector<float> h;
    for (const auto& t : w_->trajs) h.push_back(t.traj.mean_entropy());
    std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
    adapt::SamplingConfig s;
    s.delta = h[h.size() / 2];
    if (g_safeguards) {
      s.kind = adapt::Sampling::kBudget;
      s.human_budget = 0.5;
      s.budget_window = 12;
    }
    return s;
  }
};

// The channels of one learner incarnation, with the test's taps on what it sends.
struct Bus {
  LocalTopic<TrajectoryMsg> traj;
  LocalTopic<LabelMsg> labels;
  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<WeightsMsg> weights;
  LocalTopic<AckMsg> acks;
  LocalTopic<LabelAckMsg> label_acks;
  Reader<LabelRequestMsg>* request_tap = requests.NewReader();
  Reader<AckMsg>* ack_tap = acks.NewReader();
  Reader<LabelAckMsg>* label_ack_tap = label_acks.NewReader();
  Reader<WeightsMsg>* weights_tap = weights.NewReader();
  Writer<TrajectoryMsg>* agent = traj.NewWriter();
  Writer<LabelMsg>* console = labels.NewWriter();
  LearnerPorts Ports() {
    return {traj.NewReader(),
            labels.NewReader(),
            requests.NewWriter(),
            weights.NewWriter(),
            acks.NewWriter(),
            label_acks.NewWriter(),
            nullptr,
            nullptr};
  }
};

using testing::TakeAll;

Result<std::unique_ptr<LearnerService>> Start(Bus* bus, const std::string& dir, long snapshot_every = 1000) {
  LearnerOptions o;
  o.journal_dir = dir;
  o.snapshot_every = snapshot_every;
  return LearnerService::Create(*w_->policy, LearnerDurableTest::Adapt(), LearnerDurableTest::Sampling(),
                                bus->Ports(), o);
}

// Feeds trajectories [from, to) one by one and answers every label request it sees (label by
// episode parity), as a console would.
void Feed(LearnerService* l, Bus* bus, size_t from, size_t to) {
  for (size_t i = from; i < to; ++i) {
    ASSERT_TRUE(bus->agent->Write(w_->trajs[i]).ok());
    l->Poll();
    for (const auto& r : TakeAll(bus->request_tap)) {
      if (!r.open) continue;
      // With the guard on: people say success early and failure later, so that it rolls back.
      const bool success = g_safeguards ? (r.episode_uid & 0xffffffffu) < 12 : (r.episode_uid & 1) == 0;
      LabelMsg m{r.agent_id, r.episode_uid, success, "console-1", 0};
      ASSERT_TRUE(bus->console->Write(m).ok());
      l->Poll();
    }
  }
}

uint64_t Checksum(const LearnerService& l) {
  return WeightsChecksum(l.model(kSharedModelId)->ExportWeights());
}

void KilledTwiceEndsBitIdentical();

TEST_F(LearnerDurableTest, KilledTwiceEndsBitIdenticalToAnUninterruptedRun) { KilledTwiceEndsBitIdentical(); }

TEST_F(LearnerDurableTest, SafeguardStateSurvivesKillsToo) {
  g_safeguards = true;
  KilledTwiceEndsBitIdentical();
  g_safeguards = false;
}

void KilledTwiceEndsBitIdentical() {
  const size_t n = w_->trajs.size();
  testing::TempDir dir;
  Bus ref_bus;
  auto ref = Start(&ref_bus, dir.file("ref"));
  ASSERT_TRUE(ref.ok()) << ref.message();
  Feed(ref->get(), &ref_bus, 0, n);
  const LearnerStats rs = (*ref)->stats();
  ASSERT_GT(rs.human_answered, 0);
  ASSERT_GT(rs.self_labeled, 0);
  ASSERT_GT(rs.updates, 0);
  if (g_safeguards) {
    ASSERT_GT(rs.rollbacks, 0) << "the guard must act in this stream";
  }

  for (long snapshot_every : {1000L, 4L}) {  // log replay only; snapshots + log tail
    SCOPED_TRACE("snapshot_every " + std::to_string(snapshot_every));
    const std::string jd = dir.file("crash" + std::to_string(snapshot_every));
    uint64_t epoch = 0;
    for (auto [from, to] : {std::pair<size_t, size_t>{0, n / 3}, {n / 3, 2 * n / 3}, {2 * n / 3, n}}) {
      Bus bus;
      auto l = Start(&bus, jd, snapshot_every);
      ASSERT_TRUE(l.ok()) << l.message();
      EXPECT_GT((*l)->stats().epoch, epoch) << "epochs grow across restarts";
      epoch = (*l)->stats().epoch;
      // The agent resends what it may not have had acknowledged: the last two of before.
      for (size_t i = from >= 2 ? from - 2 : from; i < from; ++i)
        ASSERT_TRUE(bus.agent->Write(w_->trajs[i]).ok());
      (*l)->Poll();
      for (const AckMsg& a : TakeAll(bus.ack_tap)) {
        EXPECT_TRUE(a.duplicate) << a.episode_uid;
        EXPECT_EQ(a.learner_epoch, epoch);
      }
      Feed(l->get(), &bus, from, to);
      // Destroyed without Run()'s clean stop: no final snapshot, as after kill -9.
    }
    Bus bus;
    auto last = Start(&bus, jd, snapshot_every);
    ASSERT_TRUE(last.ok()) << last.message();
    const LearnerStats s = (*last)->stats();
    EXPECT_EQ(s.received, rs.received);
    EXPECT_EQ(s.updates, rs.updates);
    EXPECT_EQ(s.human_answered, rs.human_answered);
    EXPECT_EQ(s.self_labeled, rs.self_labeled);
    EXPECT_EQ(s.rollbacks, rs.rollbacks);
    EXPECT_EQ(s.self_gated, rs.self_gated);
    const LearnerCore* a = (*last)->model(kSharedModelId);
    const LearnerCore* b = (*ref)->model(kSharedModelId);
    EXPECT_EQ(a->sampler().history(), b->sampler().history());
    EXPECT_EQ(a->guard().rollbacks, b->guard().rollbacks);
    EXPECT_EQ(a->guard().labels, b->guard().labels);
    EXPECT_EQ(a->guard().reference, b->guard().reference);
    EXPECT_EQ((*last)->model(kSharedModelId)->version(), (*ref)->model(kSharedModelId)->version());
    EXPECT_EQ(Checksum(**last), Checksum(**ref)) << "weights differ from the uninterrupted run";
  }
}

TEST_F(LearnerDurableTest, DuplicateTrajectoriesAndLabelsAreAcknowledgedNotApplied) {
  testing::TempDir dir;
  Bus bus;
  auto l = Start(&bus, dir.file("j"));
  ASSERT_TRUE(l.ok()) << l.message();
  Feed(l->get(), &bus, 0, 10);
  const LearnerStats before = (*l)->stats();
  TakeAll(bus.ack_tap);
  auto label_acks = TakeAll(bus.label_ack_tap);
  ASSERT_EQ(static_cast<long>(label_acks.size()), before.human_answered);
  for (const auto& a : label_acks) EXPECT_EQ(a.outcome, LabelOutcome::kApplied);
  const uint64_t sum = Checksum(**l);
  for (size_t i = 0; i < 10; ++i) ASSERT_TRUE(bus.agent->Write(w_->trajs[i]).ok());
  for (const auto& a : label_acks)
    ASSERT_TRUE(bus.console->Write(LabelMsg{a.agent_id, a.episode_uid, true, "console-2", 0}).ok());
  ASSERT_TRUE(bus.console->Write(LabelMsg{"agent-1", 999999, true, "console-2", 0}).ok());
  (*l)->Poll();
  const LearnerStats after = (*l)->stats();
  EXPECT_EQ(after.updates, before.updates);
  EXPECT_EQ(after.received, before.received);
  EXPECT_EQ(after.duplicate_trajectories, 10);
  EXPECT_EQ(after.duplicate_labels, before.human_answered);
  EXPECT_EQ(Checksum(**l), sum);
  const auto acks = TakeAll(bus.ack_tap);
  ASSERT_EQ(acks.size(), 10u);
  for (const auto& a : acks) EXPECT_TRUE(a.duplicate);
  const auto again = TakeAll(bus.label_ack_tap);
  ASSERT_EQ(static_cast<long>(again.size()), before.human_answered + 1);
  for (size_t i = 0; i + 1 < again.size(); ++i) EXPECT_EQ(again[i].outcome, LabelOutcome::kDuplicate);
  EXPECT_EQ(again.back().outcome, LabelOutcome::kUnknown);

  // The counts are journaled: a learner killed now (no final snapshot) restarts with them.
  l->reset();
  Bus bus2;
  auto back = Start(&bus2, dir.file("j"));
  ASSERT_TRUE(back.ok()) << back.message();
  const LearnerStats replayed = (*back)->stats();
  EXPECT_EQ(replayed.duplicate_trajectories, 10);
  EXPECT_EQ(replayed.duplicate_labels, before.human_answered);
  EXPECT_EQ(replayed.labels_unmatched, 1);
  EXPECT_EQ(replayed.updates, before.updates);
}

// A peer resending labels cannot flood the log: 70 duplicates of one labelled episode are all
// answered and counted, but logged as refusals are (the first ten, then every power of ten).
TEST_F(LearnerDurableTest, DuplicateLabelsAreAllAnsweredButTheirLogLinesAreRateLimited) {
  testing::TempDir dir;
  Bus bus;
  auto l = Start(&bus, dir.file("j"));
  ASSERT_TRUE(l.ok()) << l.message();
  Feed(l->get(), &bus, 0, 10);
  auto label_acks = TakeAll(bus.label_ack_tap);
  ASSERT_FALSE(label_acks.empty());
  const LearnerStats before = (*l)->stats();
  auto saved = spdlog::default_logger();
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000);
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("dup-test", sink));
  const LabelAckMsg& a = label_acks.front();
  for (int i = 0; i < 70; ++i) {
    ASSERT_TRUE(bus.console->Write(LabelMsg{a.agent_id, a.episode_uid, true, "console-2", 0}).ok());
    (*l)->Poll();
  }
  spdlog::set_default_logger(saved);
  int lines = 0;
  for (const auto& m : sink->last_formatted()) lines += m.find("is a duplicate") != std::string::npos;
  EXPECT_EQ(lines, 10);  // the 1st to the 10th; the next would be the 100th
  EXPECT_EQ((*l)->stats().duplicate_labels, before.duplicate_labels + 70);
  const auto again = TakeAll(bus.label_ack_tap);
  ASSERT_EQ(again.size(), 70u);
  for (const auto& b : again) EXPECT_EQ(b.outcome, LabelOutcome::kDuplicate);
}

// A trajectory refused at decoding still gets its answer (not applied), so that its sender moves
// on at once; an episode already known keeps the answer it had.
TEST_F(LearnerDurableTest, ARefusedTrajectoryIsAnsweredNotApplied) {
  testing::TempDir dir;
  Bus bus;
  auto l = Start(&bus, dir.file("j"));
  ASSERT_TRUE(l.ok()) << l.message();
  Feed(l->get(), &bus, 0, 3);
  TakeAll(bus.ack_tap);
  const LearnerStats before = (*l)->stats();
  const uint64_t sum = Checksum(**l);

  TrajectoryMsg garbled;
  garbled.agent_id = "agent-9";
  garbled.episode_uid = EpisodeUid(0x77, 4);
  bus.traj.Inject(Received<TrajectoryMsg>{garbled, false, "step 0: π has 3 entries, not K"});
  TrajectoryMsg known = garbled;
  known.agent_id = w_->trajs[0].agent_id;
  known.episode_uid = w_->trajs[0].episode_uid;
  bus.traj.Inject(Received<TrajectoryMsg>{known, false, "no steps"});
  (*l)->Poll();

  const auto acks = TakeAll(bus.ack_tap);
  ASSERT_EQ(acks.size(), 2u);
  EXPECT_EQ(acks[0].agent_id, "agent-9");
  EXPECT_EQ(acks[0].episode_uid, garbled.episode_uid);
  EXPECT_FALSE(acks[0].updated);
  EXPECT_FALSE(acks[0].pending);
  EXPECT_EQ(acks[0].route, AckRoute::kNone);
  EXPECT_EQ(acks[1].episode_uid, known.episode_uid);
  EXPECT_TRUE(acks[1].duplicate);
  const LearnerStats after = (*l)->stats();
  EXPECT_EQ(after.decode_rejected, before.decode_rejected + 2);
  EXPECT_EQ(after.received, before.received);
  EXPECT_EQ(after.updates, before.updates);
  EXPECT_EQ(Checksum(**l), sum);
}

// A trajectory the model cannot take (it decodes, but its feature width is wrong) is refused
// before it is journaled: killed and restarted from the journal, the learner has lost none of the
// valid episodes around it, applied none twice, and refuses the bad one again when it is resent.
TEST_F(LearnerDurableTest, ARefusedTrajectoryLeavesNoJournalRecordAndSurvivesAKill) {
  TrajectoryMsg wide = w_->trajs[3];
  wide.agent_id = "intruder";
  wide.episode_uid = EpisodeUid(0x99, 0);
  for (auto& st : wide.traj.steps) st.features.conservativeResize(st.features.rows(), st.features.cols() + 1);
  uint64_t uninterrupted = 0;
  long clean_replayed = 0;  // records a restart replays from the journal of the same run without it
  {
    testing::TempDir clean;
    {
      Bus bus;
      auto l = Start(&bus, clean.file("j"));
      ASSERT_TRUE(l.ok()) << l.message();
      Feed(l->get(), &bus, 0, 6);
      uninterrupted = Checksum(**l);
    }
    Bus bus;
    auto l = Start(&bus, clean.file("j"));
    ASSERT_TRUE(l.ok()) << l.message();
    clean_replayed = (*l)->stats().replayed;
  }
  testing::TempDir dir;
  LearnerStats first;
  {
    Bus bus;
    auto l = Start(&bus, dir.file("j"));
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, 3);
    ASSERT_TRUE(bus.agent->Write(wide).ok());
    (*l)->Poll();
    Feed(l->get(), &bus, 3, 6);
    first = (*l)->stats();
    EXPECT_EQ(first.rejected, 1);
    StatusCounters c = (*l)->rejected_counters();
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0], (std::pair<std::string, double>{"rejected/trajectory/shape", 1}));
  }  // killed: no stop, no final snapshot; only what the journal holds survives
  Bus bus;
  auto l = Start(&bus, dir.file("j"));
  ASSERT_TRUE(l.ok()) << l.message();
  const LearnerStats again = (*l)->stats();
  EXPECT_EQ(again.updates, first.updates);    // nothing lost
  EXPECT_EQ(again.rejected, 0);               // the refusal left no record
  EXPECT_EQ(again.replayed, clean_replayed);  // the refusal left no record either
  EXPECT_EQ(Checksum(**l), uninterrupted);
  ASSERT_TRUE(bus.agent->Write(wide).ok());
  ASSERT_TRUE(bus.agent->Write(w_->trajs[2]).ok());
  (*l)->Poll();
  const auto acks = TakeAll(bus.ack_tap);
  ASSERT_EQ(acks.size(), 2u);
  EXPECT_FALSE(acks[0].duplicate);  // refused again, as the first time
  EXPECT_FALSE(acks[0].updated);
  EXPECT_TRUE(acks[1].duplicate);  // applied once, not twice
  EXPECT_EQ((*l)->stats().updates, first.updates);
  EXPECT_EQ(Checksum(**l), uninterrupted);
}

// One Weights sample per processed batch, carrying the newest version: agents apply only the
// newest they have, and each sample is the whole policy.
TEST_F(LearnerDurableTest, ABatchOfUpdatesPublishesItsWeightsOnce) {
  testing::TempDir dir;
  Bus bus;
  adapt::SamplingConfig none = Sampling();
  none.kind = adapt::Sampling::kNone;
  LearnerOptions o;
  o.journal_dir = dir.file("j");
  auto l = LearnerService::Create(*w_->policy, Adapt(), none, bus.Ports(), o);
  ASSERT_TRUE(l.ok()) << l.message();
  ASSERT_EQ(TakeAll(bus.weights_tap).size(), 1u);  // the start's v0
  for (size_t i = 0; i < 10; ++i) ASSERT_TRUE(bus.agent->Write(w_->trajs[i]).ok());
  (*l)->Poll();
  const LearnerStats st = (*l)->stats();
  ASSERT_EQ(st.self_labeled, 10);
  ASSERT_GT(st.updates, 1);
  const auto published = TakeAll(bus.weights_tap);
  ASSERT_EQ(published.size(), 1u);
  EXPECT_EQ(published[0].weights.version, (*l)->model(kSharedModelId)->version());
  EXPECT_EQ(published[0].weights.version, static_cast<uint64_t>(st.updates));
  const auto acks = TakeAll(bus.ack_tap);
  ASSERT_EQ(acks.size(), 10u);
  for (const auto& a : acks) EXPECT_LE(a.weights_version, published[0].weights.version);
}

TEST_F(LearnerDurableTest, AnEpisodeWaitingForALabelSurvivesARestart) {
  testing::TempDir dir;
  const std::string jd = dir.file("j");
  LabelRequestMsg open;
  {
    Bus bus;
    auto l = Start(&bus, jd);
    ASSERT_TRUE(l.ok()) << l.message();
    for (size_t i = 0; i < w_->trajs.size() && open.agent_id.empty(); ++i) {
      ASSERT_TRUE(bus.agent->Write(w_->trajs[i]).ok());
      (*l)->Poll();
      for (const auto& r : TakeAll(bus.request_tap))
        if (r.open) open = r;
    }
    ASSERT_FALSE(open.agent_id.empty()) << "no episode was routed to a person";
    const auto acks = TakeAll(bus.ack_tap);
    ASSERT_FALSE(acks.empty());
    EXPECT_TRUE(acks.back().pending) << "a human-routed episode is acknowledged as durable and pending";
  }
  Bus bus;
  auto l = Start(&bus, jd);
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ((*l)->stats().pending_human + static_cast<long>(0), 0);  // gauge is set by Poll
  const auto again = TakeAll(bus.request_tap);
  ASSERT_EQ(again.size(), 1u) << "the restarted learner publishes the open request again";
  EXPECT_TRUE(again[0].open);
  EXPECT_EQ(again[0].episode_uid, open.episode_uid);
  EXPECT_GT(again[0].learner_epoch, open.learner_epoch);
  const long updates = (*l)->stats().updates;
  ASSERT_TRUE(bus.console->Write(LabelMsg{open.agent_id, open.episode_uid, true, "console-1", 0}).ok());
  (*l)->Poll();
  EXPECT_EQ((*l)->stats().human_answered, 1);
  EXPECT_EQ((*l)->stats().updates, updates + 1);
  const auto la = TakeAll(bus.label_ack_tap);
  ASSERT_EQ(la.size(), 1u);
  EXPECT_EQ(la[0].outcome, LabelOutcome::kApplied);
}

TEST_F(LearnerDurableTest, ATornLogTailLosesOnlyWhatWasNeverAcknowledged) {
  testing::TempDir dir;
  const std::string jd = dir.file("j");
  long acked = 0;
  {
    Bus bus;
    auto l = Start(&bus, jd);
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, 8);
    acked = (*l)->stats().received;
  }
  // A record being written when the process died: half a record of garbage at the end.
  {
    std::ofstream f(jd + "/wal.log", std::ios::binary | std::ios::app);
    f << std::string(100, '\x7f');
  }
  Bus bus;
  auto l = Start(&bus, jd);
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ((*l)->stats().received, acked);
}

TEST_F(LearnerDurableTest, AJournalOfOtherSettingsIsRefused) {
  testing::TempDir dir;
  const std::string jd = dir.file("j");
  {
    Bus bus;
    auto l = Start(&bus, jd);
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, 3);
  }
  Bus bus;
  LearnerOptions o;
  o.journal_dir = jd;
  adapt::AdaptConfig other = Adapt();
  other.lambda = 0.25;
  auto l = LearnerService::Create(*w_->policy, other, Sampling(), bus.Ports(), o);
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(l.message().find(jd), std::string::npos) << l.message();
}

}  // namespace
}  // namespace atena
