// Gold checks and labeler quality in the learner (how far each labeler's answers can be trusted):
// with --gold-rate the learner scores labels against the truth of the episode; a self-routed gold
// episode is asked of people exactly as a human-routed one and its answer never changes the
// weights; the labeler filter weights or drops labels of a labeler below the gold-accuracy
// threshold; the per-labeler record survives a kill and a restart exactly.
#include <gtest/gtest.h>

#include <functional>
#include <thread>

#include "common/config/config_file.h"
#include "common/dds/convert.h"
#include "common/nav/oracle.h"
#include "common/nav/roles.h"
#include "common/service/local_channel.h"
#include "learner/learner_config.h"
#include "learner/learner_service.h"
#include "tests/support/reader_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::TakeAll;

struct World : testing::LoadedWorld {
  testing::TempDir dir;
  std::unique_ptr<ScriptedOracle> oracle;
  std::vector<TrajectoryMsg> trajs;
};
World* w_ = nullptr;

// Enough episodes for an accuracy within a few points: the world's episodes, navigated once,
// sent by several agents (distinct episode uids, the same truth).
constexpr int kAgents = 4;

class LearnerGoldTest : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    w_ = new World();
    const Status loaded =
        testing::WriteAndLoadWorld(w_->dir.path(), {1, 2, {2, 1, 6}, {1, 1, 1}}, testing::kTinyPolicy, w_);
    ASSERT_TRUE(loaded.ok()) << loaded.message();
    w_->oracle =
        std::make_unique<ScriptedOracle>(&w_->ds.graphs, w_->ds.split("val_unseen"), nullptr, OracleConfig{});
    AgentCore agent(*w_->policy, NavContext{&w_->enc, &w_->tok}, &w_->ds.graphs);
    const auto& eps = w_->ds.split("val_unseen")->episodes;
    for (int a = 0; a < kAgents; ++a)
      for (size_t i = 0; i < 30 && i < eps.size(); ++i) {
        auto t = agent.Navigate(eps[i]);
        ASSERT_TRUE(t.ok()) << t.message();
        TrajectoryMsg m;
        m.agent_id = "agent-" + std::to_string(a);
        m.model_id = kSharedModelId;
        m.episode_index = i;
        m.episode_uid = EpisodeUid(0xabcd, i);
        m.instruction = eps[i].instruction;
        const NavGraph* g = w_->ds.graphs.find(eps[i].scan);
        for (int v : t->path) m.path_ids.push_back(g->id(v));
        m.traj = std::move(t).value();
        w_->trajs.push_back(std::move(m));
      }
    ASSERT_GE(w_->trajs.size(), 40u);
  }
  static void TearDownTestSuite() { delete w_; }

  static adapt::AdaptConfig Adapt() {
    adapt::AdaptConfig a;
    a.method = adapt::Method::kAtena;
    a.lr_human = 1e-3;
    a.lr_self = 1e-4;
    return a;
  }
  // delta 0: every episode to a person; huge: none; default: about half.
  static adapt::SamplingConfig Sampling(std::optional<double> delta = std::nullopt) {
    std::vector<float> h;
    for (const auto& t : w_->trajs) h.push_back(t.traj.mean_entropy());
    std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
    adapt::SamplingConfig s;
    s.delta = delta ? *delta : h[h.size() / 2];
    return s;
  }
  static bool Truth(const std::string& agent, uint64_t uid) {
    for (const auto& t : w_->trajs)
      if (t.agent_id == agent && t.episode_uid == uid) return *w_->oracle->Truth(t.traj);
    ADD_FAILURE() << "no episode " << agent << " " << uid;
    return false;
  }
};

LearnerOptions GoldOptions(double rate) {
  LearnerOptions o;
  o.gold_rate = rate;
  o.gold_seed = 7;
  o.gold_truth = [](const TrajectoryMsg& t) { return w_->oracle->Truth(t.traj); };
  o.status_period_s = 1e-6;  // a Status on every poll
  return o;
}

struct Bus {
  LocalTopic<TrajectoryMsg> traj;
  LocalTopic<LabelMsg> labels;
  LocalTopic<LabelRequestMsg> requests;
  LocalTopic<WeightsMsg> weights;
  LocalTopic<AckMsg> acks;
  LocalTopic<LabelAckMsg> label_acks;
  LocalTopic<StatusMsg> status;
  Reader<LabelRequestMsg>* request_tap = requests.NewReader();
  Reader<AckMsg>* ack_tap = acks.NewReader();
  Reader<LabelAckMsg>* label_ack_tap = label_acks.NewReader();
  Reader<StatusMsg>* status_tap = status.NewReader();
  Writer<TrajectoryMsg>* agent = traj.NewWriter();
  Writer<LabelMsg>* console = labels.NewWriter();
  LearnerPorts Ports() {
    return {traj.NewReader(), labels.NewReader(),     requests.NewWriter(), weights.NewWriter(),
            acks.NewWriter(), label_acks.NewWriter(), status.NewWriter(),   nullptr};
  }
  StatusMsg LastStatus() {
    auto all = TakeAll(status_tap);
    if (!all.empty()) last = all.back();
    return last;
  }
  StatusMsg last;
};

// A scripted labeler: given the request and the truth, its answer and its id.
using Labeler = std::function<std::pair<bool, std::string>(const LabelRequestMsg&, bool truth)>;

Result<std::unique_ptr<LearnerService>> Start(Bus* bus, LearnerOptions o,
                                              const adapt::SamplingConfig& s = LearnerGoldTest::Sampling()) {
  return LearnerService::Create(*w_->policy, LearnerGoldTest::Adapt(), s, bus->Ports(), o);
}

// Feeds trajectories [from, to); every open request is answered by `labeler` unless `answer` is
// false (left open). Returns the requests seen.
std::vector<LabelRequestMsg> Feed(LearnerService* l, Bus* bus, size_t from, size_t to, const Labeler& labeler,
                                  bool answer = true) {
  std::vector<LabelRequestMsg> seen;
  for (size_t i = from; i < to; ++i) {
    EXPECT_TRUE(bus->agent->Write(w_->trajs[i]).ok());
    l->Poll();
    for (const auto& r : TakeAll(bus->request_tap)) {
      seen.push_back(r);
      if (!r.open || !answer) continue;
      auto [success, who] = labeler(r, LearnerGoldTest::Truth(r.agent_id, r.episode_uid));
      EXPECT_TRUE(bus->console->Write(LabelMsg{r.agent_id, r.episode_uid, success, who, 0}).ok());
      l->Poll();
    }
  }
  for (const auto& r : TakeAll(bus->request_tap)) seen.push_back(r);  // the last answer's close
  return seen;
}

Labeler Right(const std::string& id = "right") {
  return [id](const LabelRequestMsg&, bool t) { return std::pair{t, id}; };
}
Labeler Wrong(const std::string& id = "wrong") {
  return [id](const LabelRequestMsg&, bool t) { return std::pair{!t, id}; };
}
// Wrong on 3 answers of every 10: accuracy 0.7 up to one answer.
Labeler Flips30(const std::string& id = "flipper") {
  auto n = std::make_shared<int>(0);
  return [id, n](const LabelRequestMsg&, bool t) { return std::pair{(*n)++ % 10 < 3 ? !t : t, id}; };
}

uint64_t Checksum(const LearnerService& l) {
  return WeightsChecksum(l.model(kSharedModelId)->ExportWeights());
}

TEST_F(LearnerGoldTest, RateZeroChangesNothing) {
  Bus a, b;
  auto today = Start(&a, LearnerOptions{});
  LearnerOptions o = GoldOptions(0);
  o.labeler_filter = LabelerFilter::kDrop;
  o.labeler_min_gold_checks = 1;
  auto gold0 = Start(&b, o);
  ASSERT_TRUE(today.ok() && gold0.ok());
  const auto ra = Feed(today->get(), &a, 0, w_->trajs.size(), Wrong());
  const auto rb = Feed(gold0->get(), &b, 0, w_->trajs.size(), Wrong());
  EXPECT_EQ(ra.size(), rb.size());
  EXPECT_EQ(Checksum(**today), Checksum(**gold0));
  const LearnerStats s = (*gold0)->stats();
  EXPECT_EQ(s.gold_episodes, 0);
  EXPECT_EQ(s.gold_requested, 0);
  EXPECT_EQ(s.human_answered, (*today)->stats().human_answered);
  ASSERT_EQ((*gold0)->labelers().count("wrong"), 1u);
  EXPECT_EQ((*gold0)->labelers().at("wrong").gold_checked, 0);
  EXPECT_EQ(b.LastStatus().counter("labeler/wrong/filtered", -1), 0);
}

TEST_F(LearnerGoldTest, GoldAccuracyFollowsTheLabeler) {
  const long n = static_cast<long>(w_->trajs.size());
  for (auto [labeler, id, want] : {std::tuple{Right(), "right", 1.0}, std::tuple{Wrong(), "wrong", 0.0},
                                   std::tuple{Flips30(), "flipper", 0.7}}) {
    SCOPED_TRACE(id);
    Bus bus;
    auto l = Start(&bus, GoldOptions(1));
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, n, labeler);
    const LearnerStats s = (*l)->stats();
    EXPECT_EQ(s.gold_episodes, n);
    EXPECT_GT(s.gold_requested, 0) << "self-routed episodes are gold checks too";
    EXPECT_EQ(s.gold_requested, s.self_labeled);
    EXPECT_EQ(s.gold_answered, s.gold_requested);
    const LabelerStats ls = (*l)->labelers().at(id);
    EXPECT_EQ(ls.gold_checked, n);
    EXPECT_NEAR(ls.gold_accuracy(), want, 1.0 / n + 1e-9);
    EXPECT_EQ(ls.applied, s.human_answered) << "score-only answers are not applied";
    const StatusMsg st = bus.LastStatus();
    const std::string k = std::string("labeler/") + id + "/";
    EXPECT_EQ(st.counter(k + "gold_checked", -1), n);
    EXPECT_NEAR(st.counter(k + "gold_accuracy", -1), want, 1.0 / n + 1e-9);
    EXPECT_EQ(st.counter(k + "filtered", -1), 0) << "filter off";
    EXPECT_TRUE((*l)->stats().pending_human == 0);
  }
}

TEST_F(LearnerGoldTest, UnknownEpisodeIsNotGold) {
  Bus bus;
  auto l = Start(&bus, GoldOptions(1), Sampling(1e9));
  ASSERT_TRUE(l.ok()) << l.message();
  TrajectoryMsg t = w_->trajs[0];
  t.traj.instr_id = "no-such-episode";
  ASSERT_TRUE(bus.agent->Write(t).ok());
  (*l)->Poll();
  EXPECT_EQ((*l)->stats().gold_unknown, 1);
  EXPECT_EQ((*l)->stats().gold_episodes, 0);
  EXPECT_TRUE(TakeAll(bus.request_tap).empty());
}

TEST_F(LearnerGoldTest, SelfRoutedGoldAnswersNeverChangeTheWeights) {
  // The same stream and the same answers to human-routed episodes; the gold learner also gets
  // (wrong) answers to every self-routed one.
  const size_t n = w_->trajs.size();
  Bus a, b;
  auto plain = Start(&a, LearnerOptions{});
  auto gold = Start(&b, GoldOptions(1));
  ASSERT_TRUE(plain.ok() && gold.ok());
  auto parity = [](const LabelRequestMsg& r, bool) { return std::pair{(r.episode_uid & 1) == 0, "p"}; };
  Feed(plain->get(), &a, 0, n, parity);
  Feed(gold->get(), &b, 0, n, parity);
  EXPECT_GT((*gold)->stats().gold_answered, 0);
  EXPECT_EQ((*gold)->stats().updates, (*plain)->stats().updates);
  EXPECT_EQ((*gold)->model(kSharedModelId)->version(), (*plain)->model(kSharedModelId)->version());
  EXPECT_EQ(Checksum(**gold), Checksum(**plain));
  // Answered like any accepted label, closed by the labeler.
  for (const auto& ack : TakeAll(b.label_ack_tap)) EXPECT_EQ(ack.outcome, LabelOutcome::kApplied);
  // Each agent got exactly one ack per episode, none pending for a self-routed gold episode.
  long pending_acks = 0;
  for (const auto& ack : TakeAll(b.ack_tap)) pending_acks += ack.pending;
  EXPECT_EQ(pending_acks, (*gold)->stats().human_requested);
}

TEST_F(LearnerGoldTest, ConsolesCannotTellGoldRequests) {
  // Everything self-routed (all gold) vs. everything human-routed (no gold): the requests the
  // consoles see for the same episodes are the same, field for field.
  const size_t n = 12;
  Bus a, b;
  auto gold = Start(&a, GoldOptions(1), Sampling(1e9));
  auto human = Start(&b, LearnerOptions{}, Sampling(0.0));
  ASSERT_TRUE(gold.ok() && human.ok());
  const auto ra = Feed(gold->get(), &a, 0, n, Right());
  const auto rb = Feed(human->get(), &b, 0, n, Right());
  ASSERT_EQ((*gold)->stats().self_labeled, static_cast<long>(n));
  ASSERT_EQ((*human)->stats().human_requested, static_cast<long>(n));
  ASSERT_EQ(ra.size(), rb.size());
  ASSERT_EQ(ra.size(), 2 * n) << "one open, one closed sample per episode";
  for (size_t i = 0; i < ra.size(); ++i) {
    SCOPED_TRACE(i);
    const LabelRequestMsg &x = ra[i], &y = rb[i];
    EXPECT_EQ(x.learner_id, y.learner_id);
    EXPECT_EQ(x.slot, y.slot);
    EXPECT_EQ(x.agent_id, y.agent_id);
    EXPECT_EQ(x.episode_uid, y.episode_uid);
    EXPECT_EQ(x.open, y.open);
    EXPECT_EQ(x.closed_by, y.closed_by);
    EXPECT_EQ(x.dataset, y.dataset);
    EXPECT_EQ(x.instr_id, y.instr_id);
    EXPECT_EQ(x.scan, y.scan);
    EXPECT_EQ(x.instruction, y.instruction);
    EXPECT_EQ(x.path_ids, y.path_ids);
    EXPECT_EQ(x.start_heading, y.start_heading);
    EXPECT_EQ(x.step_confidence, y.step_confidence);
    EXPECT_EQ(x.mean_entropy, y.mean_entropy);
    EXPECT_EQ(x.pred_obj_id, y.pred_obj_id);
    EXPECT_EQ(x.policy_version, y.policy_version);
    EXPECT_EQ(x.requested_unix_ms == 0, y.requested_unix_ms == 0);
  }
  // A second console's late answer is a duplicate in both.
  TakeAll(a.label_ack_tap);
  TakeAll(b.label_ack_tap);
  const LabelMsg late{ra[0].agent_id, ra[0].episode_uid, true, "late", 0};
  ASSERT_TRUE(a.console->Write(late).ok());
  ASSERT_TRUE(b.console->Write(late).ok());
  (*gold)->Poll();
  (*human)->Poll();
  EXPECT_EQ(TakeAll(a.label_ack_tap).at(0).outcome, LabelOutcome::kDuplicate);
  EXPECT_EQ(TakeAll(b.label_ack_tap).at(0).outcome, LabelOutcome::kDuplicate);
}

TEST_F(LearnerGoldTest, SelfRoutedGoldTimeoutScoresNothing) {
  Bus bus;
  LearnerOptions o = GoldOptions(1);
  o.label_timeout_s = 0.5;
  auto l = Start(&bus, o, Sampling(1e9));
  ASSERT_TRUE(l.ok());
  Feed(l->get(), &bus, 0, 3, Right(), /*answer=*/false);
  const uint64_t sum = Checksum(**l);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  (*l)->Poll();
  const LearnerStats s = (*l)->stats();
  EXPECT_EQ(s.gold_timeouts, 3);
  EXPECT_EQ(s.timeouts_self + s.timeouts_skipped, 0) << "the episodes were done already";
  EXPECT_EQ(Checksum(**l), sum);
  long closed = 0;
  for (const auto& r : TakeAll(bus.request_tap)) closed += !r.open && r.closed_by == "timeout";
  EXPECT_EQ(closed, 3);
  EXPECT_TRUE((*l)->labelers().empty());
}

TEST_F(LearnerGoldTest, WeightFilterScalesTheLabelersUpdatesDown) {
  // Every episode to a person, every one gold; a labeler always wrong: judged after 5 checks,
  // weight clamp((0 - 0.5) / 0.5, 0, 1) = 0: its labels then leave the weights unchanged.
  Bus bus;
  LearnerOptions o = GoldOptions(1);
  o.labeler_filter = LabelerFilter::kWeight;
  o.labeler_min_gold_checks = 5;
  auto l = Start(&bus, o, Sampling(0.0));
  ASSERT_TRUE(l.ok());
  const uint64_t v0 = Checksum(**l);
  Feed(l->get(), &bus, 0, 5, Wrong());
  const uint64_t v5 = Checksum(**l);
  EXPECT_NE(v5, v0) << "before the judgement its labels are applied";
  EXPECT_TRUE((*l)->labelers().at("wrong").below);
  EXPECT_EQ(bus.LastStatus().counter("labeler/wrong/filtered", -1), 1);
  Feed(l->get(), &bus, 5, 15, Wrong());
  EXPECT_EQ(Checksum(**l), v5) << "weight 0: no change";
  EXPECT_EQ((*l)->stats().human_answered, 15);
  // A good labeler is not affected.
  Feed(l->get(), &bus, 15, 18, Right());
  EXPECT_NE(Checksum(**l), v5);
  EXPECT_EQ(bus.LastStatus().counter("labeler/right/filtered", -1), 0);
}

TEST_F(LearnerGoldTest, WeightIsLinearInAccuracyAboveHalf) {
  // Accuracy 0.7 below a threshold of 0.9: lr_human × 0.4, the same update as a learner whose
  // lr_human is 0.4 of it (compared on the first judged label).
  EXPECT_NEAR(std::clamp((0.7 - 0.5) / 0.5, 0.0, 1.0), 0.4, 1e-12);
  Bus bus;
  LearnerOptions o = GoldOptions(1);
  o.labeler_filter = LabelerFilter::kWeight;
  o.labeler_min_gold_checks = 10;
  o.labeler_min_gold_accuracy = 0.9;
  auto l = Start(&bus, o, Sampling(0.0));
  ASSERT_TRUE(l.ok());
  Feed(l->get(), &bus, 0, 10, Flips30());
  const LabelerStats ls = (*l)->labelers().at("flipper");
  ASSERT_TRUE(ls.below);
  ASSERT_NEAR(ls.gold_accuracy(), 0.7, 1e-9);
  // Same core state, applied the next episode by hand with scale 0.4 vs. lr_human × 0.4.
  auto core_a = LearnerCore::Create(*w_->policy, Adapt(), Sampling(0.0));
  adapt::AdaptConfig scaled = Adapt();
  scaled.lr_human *= 0.4;
  auto core_b = LearnerCore::Create(*w_->policy, scaled, Sampling(0.0));
  ASSERT_TRUE(core_a.ok() && core_b.ok());
  (*core_a)->Apply(w_->trajs[0].traj, true, 0.4);
  (*core_b)->Apply(w_->trajs[0].traj, true);
  EXPECT_EQ(WeightsChecksum((*core_a)->ExportWeights()), WeightsChecksum((*core_b)->ExportWeights()));
}

TEST_F(LearnerGoldTest, DropFilterRefusesAndTheEpisodeWaitsForAnother) {
  Bus bus;
  LearnerOptions o = GoldOptions(1);
  o.labeler_filter = LabelerFilter::kDrop;
  o.labeler_min_gold_checks = 5;
  auto l = Start(&bus, o, Sampling(0.0));
  ASSERT_TRUE(l.ok());
  Feed(l->get(), &bus, 0, 5, Wrong());
  TakeAll(bus.label_ack_tap);
  const uint64_t before = Checksum(**l);
  const auto reqs = Feed(l->get(), &bus, 5, 6, Wrong());
  ASSERT_EQ(reqs.size(), 1u);
  auto acks = TakeAll(bus.label_ack_tap);
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].outcome, LabelOutcome::kRejected);
  EXPECT_EQ(Checksum(**l), before);
  EXPECT_EQ((*l)->stats().pending_human + (*l)->stats().labels_dropped, 2) << "still open, counted";
  EXPECT_EQ(bus.LastStatus().counter("labeler/wrong/filtered", -1), 1);
  // Its resend: refused again, scored once.
  ASSERT_TRUE(bus.console->Write(LabelMsg{reqs[0].agent_id, reqs[0].episode_uid, false, "wrong", 0}).ok());
  (*l)->Poll();
  EXPECT_EQ(TakeAll(bus.label_ack_tap).at(0).outcome, LabelOutcome::kRejected);
  EXPECT_EQ((*l)->labelers().at("wrong").gold_checked, 6);
  EXPECT_EQ((*l)->labelers().at("wrong").dropped, 1);
  // Another labeler's label is applied and closes it.
  ASSERT_TRUE(bus.console->Write(LabelMsg{reqs[0].agent_id, reqs[0].episode_uid, true, "good", 0}).ok());
  (*l)->Poll();
  EXPECT_EQ(TakeAll(bus.label_ack_tap).at(0).outcome, LabelOutcome::kApplied);
  EXPECT_NE(Checksum(**l), before);
  EXPECT_EQ((*l)->stats().pending_human, 0);
  const auto closed = TakeAll(bus.request_tap);
  ASSERT_EQ(closed.size(), 1u);
  EXPECT_EQ(closed[0].closed_by, "good");
}

TEST_F(LearnerGoldTest, KillAndRestartKeepTheCountersExact) {
  const size_t n = w_->trajs.size();
  testing::TempDir dir;
  LearnerOptions o = GoldOptions(0.5);
  o.labeler_min_gold_checks = 8;
  o.labeler_min_gold_accuracy = 0.8;  // the flipper crosses it
  // Two labelers sharing the episodes by index, one wrong on 3 of 10: what each answers depends
  // on the episode only, not on the order the requests come in (a restart reorders them).
  auto make = [] {
    return Labeler([](const LabelRequestMsg& r, bool t) {
      const uint64_t i = r.episode_uid & 0xffffffffu;
      if (i % 2 == 0) return std::pair{t, std::string("right")};
      return std::pair{(i / 2) % 10 < 3 ? !t : t, std::string("flipper")};
    });
  };
  Bus ref_bus;
  o.journal_dir = dir.file("ref");
  auto ref = Start(&ref_bus, o);
  ASSERT_TRUE(ref.ok()) << ref.message();
  Feed(ref->get(), &ref_bus, 0, n, make());
  const auto want = (*ref)->labelers();
  const LearnerStats rs = (*ref)->stats();
  ASSERT_GT(rs.gold_answered, 0);
  ASSERT_GT(want.at("right").gold_checked, 0);
  ASSERT_GT(want.at("flipper").gold_checked, 0);
  ASSERT_TRUE(want.at("flipper").below);

  for (long snapshot_every : {1000L, 4L}) {
    SCOPED_TRACE("snapshot_every " + std::to_string(snapshot_every));
    o.journal_dir = dir.file("crash" + std::to_string(snapshot_every));
    o.snapshot_every = snapshot_every;
    Labeler lab = make();
    for (auto [from, to] : {std::pair<size_t, size_t>{0, n / 3}, {n / 3, 2 * n / 3}, {2 * n / 3, n}}) {
      Bus bus;
      auto l = Start(&bus, o);
      ASSERT_TRUE(l.ok()) << l.message();
      // The requests still open when it was killed come again: answered now, once.
      for (const auto& r : TakeAll(bus.request_tap)) {
        if (!r.open) continue;
        auto [success, who] = lab(r, Truth(r.agent_id, r.episode_uid));
        ASSERT_TRUE(bus.console->Write(LabelMsg{r.agent_id, r.episode_uid, success, who, 0}).ok());
      }
      (*l)->Poll();
      // The last trajectory of each part stays unanswered at the kill; and a console resends a
      // label it had no ack for: never scored twice.
      Feed(l->get(), &bus, from, to - 1, lab);
      Feed(l->get(), &bus, to - 1, to, lab, /*answer=*/false);
      // Destroyed without a clean stop, as after kill -9.
    }
    Bus bus;
    auto last = Start(&bus, o);
    ASSERT_TRUE(last.ok()) << last.message();
    for (const auto& r : TakeAll(bus.request_tap)) {
      if (!r.open) continue;
      auto [success, who] = lab(r, Truth(r.agent_id, r.episode_uid));
      ASSERT_TRUE(bus.console->Write(LabelMsg{r.agent_id, r.episode_uid, success, who, 0}).ok());
      // The console's resend of the same decision.
      ASSERT_TRUE(bus.console->Write(LabelMsg{r.agent_id, r.episode_uid, success, who, 0}).ok());
    }
    (*last)->Poll();
    (*last)->Poll();
    const auto got = (*last)->labelers();
    for (const std::string id : {"right", "flipper"}) {
      SCOPED_TRACE(id);
      EXPECT_EQ(got.at(id).gold_checked, want.at(id).gold_checked);
      EXPECT_EQ(got.at(id).gold_correct, want.at(id).gold_correct);
      EXPECT_EQ(got.at(id).received, want.at(id).received);
      EXPECT_EQ(got.at(id).applied, want.at(id).applied);
      EXPECT_EQ(got.at(id).below, want.at(id).below);
    }
    const LearnerStats s = (*last)->stats();
    EXPECT_EQ(s.gold_episodes, rs.gold_episodes);
    EXPECT_EQ(s.gold_requested, rs.gold_requested);
    EXPECT_EQ(s.gold_answered, rs.gold_answered);
    EXPECT_EQ(s.pending_human, 0);
  }
}

// A filtered labeler's answer and another's for the same episode in one batch: the second is not a
// duplicate of a refused one; it is applied, and a restart replays the pair the same way.
TEST_F(LearnerGoldTest, RefusedAndGoodLabelInOneBatch) {
  testing::TempDir dir;
  LearnerOptions o = GoldOptions(1);
  o.labeler_filter = LabelerFilter::kDrop;
  o.labeler_min_gold_checks = 5;
  o.journal_dir = dir.file("j");
  uint64_t after = 0;
  {
    Bus bus;
    auto l = Start(&bus, o, Sampling(0.0));
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, 5, Wrong());
    TakeAll(bus.label_ack_tap);
    const uint64_t before = Checksum(**l);
    const auto reqs = Feed(l->get(), &bus, 5, 6, Wrong(), /*answer=*/false);
    ASSERT_EQ(reqs.size(), 1u);
    ASSERT_TRUE(bus.console->Write(LabelMsg{reqs[0].agent_id, reqs[0].episode_uid, false, "wrong", 0}).ok());
    ASSERT_TRUE(bus.console->Write(LabelMsg{reqs[0].agent_id, reqs[0].episode_uid, true, "good", 0}).ok());
    (*l)->Poll();  // one poll takes both
    const auto acks = TakeAll(bus.label_ack_tap);
    ASSERT_EQ(acks.size(), 2u);
    EXPECT_EQ(acks[0].labeler_id, "wrong");
    EXPECT_EQ(acks[0].outcome, LabelOutcome::kRejected);
    EXPECT_EQ(acks[1].labeler_id, "good");
    EXPECT_EQ(acks[1].outcome, LabelOutcome::kApplied);
    EXPECT_NE(Checksum(**l), before);
    EXPECT_EQ((*l)->stats().pending_human, 0);
    EXPECT_EQ((*l)->stats().duplicate_labels, 0);
    after = Checksum(**l);
  }  // killed: the restart rebuilds from the log alone
  Bus bus;
  auto l = Start(&bus, o, Sampling(0.0));
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ(Checksum(**l), after);
  EXPECT_EQ((*l)->stats().pending_human, 0);
  EXPECT_EQ((*l)->labelers().at("wrong").dropped, 1);
  EXPECT_EQ((*l)->labelers().at("good").applied, 1);
}

// An accuracy wandering around the threshold: without hysteresis the filter switches with the
// checks; with it, a filtered labeler comes back only at threshold + hysteresis.
TEST_F(LearnerGoldTest, HysteresisKeepsTheFilterFromFlapping) {
  // right/wrong per answer: 0.7 after 10, then around it, then clearly above.
  const std::string pattern =
      "RRWRRWRRWR"
      "WRRRWRRRWRRWRRR"
      "RRRRRRRRRR";
  auto run = [&](double hysteresis, std::vector<double>* back_at) {
    Bus bus;
    LearnerOptions o = GoldOptions(1);
    o.labeler_filter = LabelerFilter::kWeight;
    o.labeler_min_gold_checks = 10;
    o.labeler_gold_hysteresis = hysteresis;
    auto l = Start(&bus, o, Sampling(0.0));
    EXPECT_TRUE(l.ok());
    auto n = std::make_shared<size_t>(0);
    Labeler p = [&pattern, n](const LabelRequestMsg&, bool t) {
      return std::pair{pattern[(*n)++ % pattern.size()] == 'R' ? t : !t, std::string("p")};
    };
    int switches = 0;
    bool was = false;
    for (size_t i = 0; i < pattern.size(); ++i) {
      Feed(l->get(), &bus, i, i + 1, p);
      const LabelerStats ls = (*l)->labelers().at("p");
      if (ls.below != was) {
        ++switches;
        if (!ls.below) back_at->push_back(ls.gold_accuracy());
      }
      was = ls.below;
    }
    EXPECT_EQ(*n, pattern.size());
    return switches;
  };
  std::vector<double> back_plain, back_hyst;
  const int plain = run(0.0, &back_plain), hyst = run(0.1, &back_hyst);
  EXPECT_GE(plain, 4) << "the pattern crosses 0.7 several times";
  EXPECT_LT(hyst, plain);
  EXPECT_GE(hyst, 2) << "filtered once, let back once";
  for (double a : back_hyst) EXPECT_GE(a, 0.8 - 1e-9);
}

class DroppedAcrossAKill : public LearnerGoldTest, public ::testing::WithParamInterface<long> {};
INSTANTIATE_TEST_SUITE_P(LogOnlyAndSnapshot, DroppedAcrossAKill, ::testing::Values(1000L, 1L));

TEST_P(DroppedAcrossAKill, DroppedLabelStaysRefused) {
  testing::TempDir dir;
  LearnerOptions o = GoldOptions(1);
  o.labeler_filter = LabelerFilter::kDrop;
  o.labeler_min_gold_checks = 5;
  o.journal_dir = dir.file("j");
  o.snapshot_every = GetParam();  // 1: the state comes from the snapshot, not the log
  LabelRequestMsg open;
  {
    Bus bus;
    auto l = Start(&bus, o, Sampling(0.0));
    ASSERT_TRUE(l.ok()) << l.message();
    Feed(l->get(), &bus, 0, 5, Wrong());
    const auto reqs = Feed(l->get(), &bus, 5, 6, Wrong());
    ASSERT_EQ(reqs.size(), 1u);
    open = reqs[0];
    ASSERT_EQ((*l)->labelers().at("wrong").dropped, 1);
  }  // killed: no clean stop
  Bus bus;
  auto l = Start(&bus, o, Sampling(0.0));
  ASSERT_TRUE(l.ok()) << l.message();
  const auto again = TakeAll(bus.request_tap);
  ASSERT_EQ(again.size(), 1u) << "the open request is published again";
  EXPECT_EQ(again[0].episode_uid, open.episode_uid);
  LabelerStats ls = (*l)->labelers().at("wrong");
  EXPECT_EQ(ls.gold_checked, 6);
  EXPECT_EQ(ls.dropped, 1);
  EXPECT_TRUE(ls.below);
  ASSERT_TRUE(bus.console->Write(LabelMsg{open.agent_id, open.episode_uid, false, "wrong", 0}).ok());
  (*l)->Poll();
  EXPECT_EQ(TakeAll(bus.label_ack_tap).at(0).outcome, LabelOutcome::kRejected);
  ls = (*l)->labelers().at("wrong");
  EXPECT_EQ(ls.gold_checked, 6) << "a resend is not scored again";
  EXPECT_EQ(ls.received, 6);
  ASSERT_TRUE(bus.console->Write(LabelMsg{open.agent_id, open.episode_uid, true, "good", 0}).ok());
  (*l)->Poll();
  EXPECT_EQ(TakeAll(bus.label_ack_tap).at(0).outcome, LabelOutcome::kApplied);
  EXPECT_EQ((*l)->stats().pending_human, 0);
}

TEST(LearnerGoldWire, RejectedOutcomeCrossesTheWire) {
  LabelAckMsg a;
  a.labeler_id = "wrong";
  a.agent_id = "agent-1";
  a.outcome = LabelOutcome::kRejected;
  wire::LabelAck w;
  dds::ToWire(a, &w);
  auto back = dds::FromWire(w);
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->outcome, LabelOutcome::kRejected);
  w.outcome(4);
  EXPECT_FALSE(dds::FromWire(w).ok());
}

TEST(LearnerGoldOptions, SchemaDefaultsEqualTheOptions) {
  proto::Deployment d;
  config::FillDefaults(&d);
  const LearnerOptions l = ToLearnerOptions(d.learner()), el;
  EXPECT_EQ(l.gold_rate, el.gold_rate);
  EXPECT_EQ(l.labeler_filter, el.labeler_filter);
  EXPECT_EQ(l.labeler_min_gold_accuracy, el.labeler_min_gold_accuracy);
  EXPECT_EQ(l.labeler_min_gold_checks, el.labeler_min_gold_checks);
  EXPECT_EQ(l.labeler_gold_hysteresis, el.labeler_gold_hysteresis);
  proto::Learner w;
  w.set_labeler_filter(proto::Learner::WEIGHT);
  EXPECT_EQ(ToLearnerOptions(w).labeler_filter, LabelerFilter::kWeight);
  w.set_labeler_filter(proto::Learner::DROP);
  EXPECT_EQ(ToLearnerOptions(w).labeler_filter, LabelerFilter::kDrop);
}

TEST(LearnerGoldOptions, RateNeedsTruthAndRange) {
  LearnerOptions o;
  o.gold_rate = 0.1;
  EXPECT_FALSE(ValidateLearnerOptions(o).ok());
  o.gold_truth = [](const TrajectoryMsg&) -> Result<bool> { return true; };
  EXPECT_TRUE(ValidateLearnerOptions(o).ok());
  o.gold_rate = 1.5;
  EXPECT_FALSE(ValidateLearnerOptions(o).ok());
  o.gold_rate = 0.1;
  o.labeler_min_gold_accuracy = -0.1;
  EXPECT_FALSE(ValidateLearnerOptions(o).ok());
  o.labeler_min_gold_accuracy = 0.7;
  o.labeler_gold_hysteresis = -0.01;
  EXPECT_FALSE(ValidateLearnerOptions(o).ok());
}

}  // namespace
}  // namespace atena
