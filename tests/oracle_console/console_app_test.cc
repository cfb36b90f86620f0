// The console's event loop without a terminal or a transport: ConsoleApp over the in-process
// channel, with a scripted display that types keys and lets time pass on an injected clock, so
// that grace periods and heartbeats are exact and nothing waits in real time (except the test of
// Stop() from another thread, which is about real time).
#include "oracle_console/console_app.h"

#include <gtest/gtest.h>
#include <poll.h>

#include <deque>
#include <thread>

#include "common/service/local_channel.h"
#include "oracle_console/keymap.h"
#include "tests/oracle_console/label_fakes.h"
#include "tests/support/reader_util.h"

namespace atena::console {
namespace {

using std::chrono::milliseconds;

constexpr double kGrace = 5.0;

LabelRequestMsg Request(const std::string& agent, uint64_t uid, uint64_t epoch = 1) {
  LabelRequestMsg r;
  r.slot = static_cast<uint32_t>(std::hash<std::string>{}(agent) % 1000 * 1000 + uid % 1000);
  r.learner_epoch = epoch;
  r.agent_id = agent;
  r.episode_uid = uid;
  r.open = true;
  r.learner_id = "learner";
  r.instr_id = agent + "_" + std::to_string(uid);
  r.instruction = "walk to the kitchen";
  return r;
}

// What the display was asked to show each turn.
struct Frame {
  Mode mode;
  std::string message;
  size_t queue, pending, learners;
  std::string newest;  // what the newest decision's row says
};

// Each ReadKey runs the next step: a key typed at once, or time passing on the test clock with no
// key. When the script is over it stops the app (or, with `stop_at_end` false, waits out the
// timeout in real time, as a terminal with nobody typing does).
class ScriptedDisplay final : public Display {
 public:
  using Step = std::function<int(int timeout_ms)>;
  explicit ScriptedDisplay(Clock::time_point* now) : now_(now) {}

  void Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys, const GraphSet*,
            const Evidence*) override {
    const auto recent = desk.Recent();
    frames.push_back({view.mode, view.message, desk.Queue().size(), desk.pending(), sys.learners.size(),
                      recent.empty() ? "" : EntryText(*recent[0])});
  }
  int ReadKey(int timeout_ms, int wake_fd) override {
    ++reads;
    this->wake_fd = wake_fd;
    if (script_.empty()) {
      if (stop_at_end && app != nullptr) app->Stop();
      if (!stop_at_end) std::this_thread::sleep_for(milliseconds(timeout_ms));
      return -1;
    }
    Step s = std::move(script_.front());
    script_.pop_front();
    return s(timeout_ms);
  }

  ScriptedDisplay& Type(int key) {
    script_.push_back([key](int) { return key; });
    return *this;
  }
  ScriptedDisplay& Wait(double seconds) {
    script_.push_back([this, seconds](int) {
      *now_ += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
      return -1;
    });
    return *this;
  }
  // Runs `f` on the loop's thread between two turns (no key, no time).
  ScriptedDisplay& Then(std::function<void()> f) {
    script_.push_back([f = std::move(f)](int) {
      f();
      return -1;
    });
    return *this;
  }

  ConsoleApp* app = nullptr;
  bool stop_at_end = true;
  int wake_fd = -1;  // what the loop asked the last wait to watch
  std::vector<Frame> frames;
  std::atomic<int> reads{0};  // read by the thread that calls Stop()

 private:
  Clock::time_point* now_;
  std::deque<Step> script_;
};

using testing::TakeAll;

class ConsoleAppTest : public ::testing::Test {
 protected:
  void SetUp() override { Build(true); }
  // The app over fresh topics; `acks` false: wired without a LabelAck channel.
  void Build(bool acks) {
    DeskOptions d;
    d.labeler_id = "console-t";
    d.grace_s = kGrace;
    auto desk = LabelDesk::Open(d, now_);
    ASSERT_TRUE(desk.ok()) << desk.message();
    desk_ = std::move(desk).value();
    labels_out_ = labels_.NewReader();
    console_status_ = status_.NewReader();
    request_writer_ = requests_.NewWriter();
    learner_writer_ = status_.NewWriter();
    ack_writer_ = acks_.NewWriter();
    ConsoleAppOptions o;
    o.domain = 7;
    o.clock = [this] { return now_; };
    app_ = std::make_unique<ConsoleApp>(o, desk_.get(),
                                        OraclePorts{requests_.NewReader(), labels_.NewWriter(),
                                                    status_.NewWriter(), acks ? acks_.NewReader() : nullptr},
                                        status_.NewReader(), &display_);
    display_.app = app_.get();
  }

  // The learner's answer to a Label.
  void Confirm(const LabelMsg& l, LabelOutcome outcome = LabelOutcome::kApplied, uint64_t epoch = 1) {
    const LabelAckMsg a = testing::LabelAckTo(l.labeler_id, l.agent_id, l.episode_uid, outcome, epoch);
    ASSERT_TRUE(ack_writer_->Write(a).ok());
  }
  void Send(const LabelRequestMsg& r) { ASSERT_TRUE(request_writer_->Write(r).ok()); }
  void LearnerStatus(const std::string& id, uint64_t version) {
    StatusMsg s;
    s.id = id;
    s.role = "learner";
    s.model_version = version;
    s.counters = {{"human_share", 0.25}, {"human_budget", 0.3}, {"rollbacks", 2}};
    ASSERT_TRUE(learner_writer_->Write(s).ok());
  }
  std::vector<StatusMsg> ConsoleHeartbeats() {
    std::vector<StatusMsg> out;
    for (StatusMsg& s : TakeAll(console_status_))
      if (s.role == "console") out.push_back(std::move(s));
    return out;
  }

  Clock::time_point now_ = Clock::now();
  LocalTopic<LabelRequestMsg> requests_;
  LocalTopic<LabelMsg> labels_;
  LocalTopic<StatusMsg> status_;
  LocalTopic<LabelAckMsg> acks_;
  Writer<LabelAckMsg>* ack_writer_ = nullptr;
  Reader<LabelMsg>* labels_out_ = nullptr;
  Reader<StatusMsg>* console_status_ = nullptr;
  Writer<LabelRequestMsg>* request_writer_ = nullptr;
  Writer<StatusMsg>* learner_writer_ = nullptr;
  std::unique_ptr<LabelDesk> desk_;
  ScriptedDisplay display_{&now_};
  std::unique_ptr<ConsoleApp> app_;
};

bool Readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
}

// A request that arrives during the key wait ends it (the wait watches a descriptor the readers'
// callbacks poke), and its publication → screen time is counted once, at the first frame.
TEST_F(ConsoleAppTest, ANewRequestEndsTheKeyWaitAndItsArrivalIsTimedOnce) {
  bool before = true, after_send = false, after_turn = true;
  long counted_first = -1, counted_republished = -1;
  double p50 = -1;
  LabelRequestMsg r = Request("agent-a", 1);
  display_
      .Then([] {})  // the first turn's own heartbeat wakes the wait once (the status topic)
      .Then([&] {
        before = Readable(display_.wake_fd);
        r.requested_unix_ms = UnixMs() - 40;  // published 40 ms ago
        Send(r);
        after_send = Readable(display_.wake_fd);
      })
      .Then([&] {
        after_turn = Readable(display_.wake_fd);
        counted_first = app_->arrivals().count();
        p50 = app_->arrivals().p50_ms();
        r.requested_unix_ms = UnixMs();
        Send(r);  // the learner's republication of a request on screen already
      })
      .Then([&] { counted_republished = app_->arrivals().count(); });
  EXPECT_EQ(app_->Run(), ConsoleExit::kStopped);
  ASSERT_GE(display_.wake_fd, 0);
  EXPECT_FALSE(before);
  EXPECT_TRUE(after_send) << "a sample must wake the key wait";
  EXPECT_FALSE(after_turn) << "drained each turn";
  EXPECT_EQ(counted_first, 1);
  EXPECT_GE(p50, 40.0);
  EXPECT_LT(p50, 5000.0);
  EXPECT_EQ(counted_republished, 1);
}

TEST_F(ConsoleAppTest, SuccessIsSentAfterTheGraceAndUntilTheLearnerConfirmsIt) {
  Send(Request("agent-a", 1));
  std::vector<LabelMsg> within_grace, after_grace, resent, after_ack;
  std::string shown_sent, shown_confirmed;
  long labeled_before_ack = -1;
  display_.Type('s')
      .Wait(kGrace - 0.5)
      .Then([&] { within_grace = TakeAll(labels_out_); })
      .Wait(1.0)
      .Then([&] {
        after_grace = TakeAll(labels_out_);
        shown_sent = display_.frames.back().newest;
        labeled_before_ack = desk_->labeled();
      })
      .Wait(2.0)  // resend_s: the learner has not answered, so it is written again
      .Then([&] { resent = TakeAll(labels_out_); })
      .Then([&] {
        ASSERT_FALSE(resent.empty());
        Confirm(resent.back());
      })
      .Wait(0.1)
      .Then([&] { shown_confirmed = display_.frames.back().newest; })
      .Wait(kGrace)
      .Wait(kGrace)
      .Then([&] { after_ack = TakeAll(labels_out_); });
  EXPECT_EQ(app_->Run(), ConsoleExit::kStopped);
  EXPECT_TRUE(within_grace.empty());
  ASSERT_EQ(after_grace.size(), 1u);
  EXPECT_EQ(after_grace[0].agent_id, "agent-a");
  EXPECT_EQ(after_grace[0].episode_uid, 1u);
  EXPECT_TRUE(after_grace[0].success);
  EXPECT_EQ(after_grace[0].labeler_id, "console-t");
  EXPECT_GT(after_grace[0].decided_unix_ms, 0u);
  EXPECT_EQ(shown_sent, "sent, waiting for learner");
  EXPECT_EQ(labeled_before_ack, 0) << "a sent label is not labeled until the learner confirms it";
  ASSERT_EQ(resent.size(), 1u);
  EXPECT_EQ(resent[0].episode_uid, 1u);
  EXPECT_EQ(shown_confirmed, "confirmed");
  EXPECT_TRUE(after_ack.empty()) << "written again after the learner confirmed it";
  EXPECT_EQ(desk_->labeled(), 1);
  EXPECT_EQ(desk_->pending(), 0u);
  EXPECT_EQ(desk_->unconfirmed(), 0u);
  EXPECT_TRUE(desk_->Queue().empty());
}

TEST_F(ConsoleAppTest, ARestartedLearnerGetsTheUnconfirmedLabelsAtOnce) {
  Send(Request("agent-a", 1, /*epoch=*/1));
  Send(Request("agent-b", 2, /*epoch=*/1));
  std::vector<LabelMsg> first, at_restart;
  display_.Type('s')
      .Type('f')
      .Wait(kGrace + 0.1)
      .Then([&] { first = TakeAll(labels_out_); })
      .Wait(0.5)                                                // well within resend_s
      .Then([&] { Send(Request("agent-c", 3, /*epoch=*/2)); })  // the learner restarted
      .Wait(0.1)
      .Then([&] { at_restart = TakeAll(labels_out_); });
  app_->Run();
  EXPECT_EQ(first.size(), 2u);
  ASSERT_EQ(at_restart.size(), 2u);
  EXPECT_EQ(at_restart[0].agent_id, "agent-a");
  EXPECT_TRUE(at_restart[0].success);
  EXPECT_EQ(at_restart[1].agent_id, "agent-b");
  EXPECT_FALSE(at_restart[1].success);
  EXPECT_EQ(desk_->unconfirmed(), 2u);
}

TEST_F(ConsoleAppTest, TheLearnersVerdictIsShownAsItIs) {
  Send(Request("agent-a", 1));
  Send(Request("agent-b", 2));
  std::vector<std::string> shown;
  display_.Type('s')
      .Wait(kGrace + 0.1)
      .Then([&] {
        for (const LabelMsg& l : TakeAll(labels_out_)) Confirm(l, LabelOutcome::kDuplicate);
      })
      .Wait(0.1)
      .Then([&] { shown.push_back(display_.frames.back().newest); })
      .Type('s')
      .Wait(kGrace + 0.1)
      .Then([&] {
        for (const LabelMsg& l : TakeAll(labels_out_)) Confirm(l, LabelOutcome::kUnknown);
      })
      .Wait(0.1)
      .Then([&] { shown.push_back(display_.frames.back().newest); });
  app_->Run();
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[0], "taken by another console");
  EXPECT_EQ(shown[1], "learner did not know it (timed out or never requested)");
  EXPECT_EQ(desk_->labeled(), 2);
  EXPECT_EQ(desk_->unconfirmed(), 0u);
}

TEST_F(ConsoleAppTest, WithoutAnAckChannelAWriteCountsAsConfirmedAndSaysSo) {
  Build(false);
  Send(Request("agent-a", 1));
  std::string shown;
  display_.Type('s').Wait(kGrace + 0.1).Then([&] { shown = display_.frames.back().newest; }).Wait(3 * kGrace);
  app_->Run();
  EXPECT_EQ(TakeAll(labels_out_).size(), 1u);
  EXPECT_EQ(shown, "sent (no confirmation channel)");
  EXPECT_EQ(desk_->labeled(), 1);
}

TEST_F(ConsoleAppTest, QuitAsksFirstWhileADecisionIsUnconfirmed) {
  Send(Request("agent-a", 1));
  Mode after_q = Mode::kQueue;
  display_.Type('s').Wait(kGrace + 0.1).Type('q').Then([&] { after_q = app_->view().mode; }).Type('n');
  app_->Run();
  EXPECT_EQ(after_q, Mode::kConfirmQuit);
  EXPECT_EQ(desk_->unconfirmed(), 1u);
}

TEST_F(ConsoleAppTest, FailureUndoneIsNeverSentAndTheRequestIsBackInTheQueue) {
  Send(Request("agent-a", 1));
  size_t pending_after_f = 0;
  display_.Type('f').Then([&] { pending_after_f = desk_->pending(); }).Type('u').Wait(3 * kGrace);
  app_->Run();
  EXPECT_EQ(pending_after_f, 1u);
  EXPECT_TRUE(TakeAll(labels_out_).empty());
  EXPECT_EQ(desk_->pending(), 0u);
  ASSERT_EQ(desk_->Queue().size(), 1u);
  EXPECT_EQ(desk_->Queue()[0]->request.episode_uid, 1u);
  EXPECT_EQ(app_->view().message, "undone: back in the queue");
}

TEST_F(ConsoleAppTest, TheSelectedRowIsTheOneLabeled) {
  Send(Request("agent-a", 1));
  Send(Request("agent-b", 2));
  display_.Type(kKeyDown).Type('f').Wait(kGrace + 0.1);
  app_->Run();
  const auto sent = TakeAll(labels_out_);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].agent_id, "agent-b");
  EXPECT_FALSE(sent[0].success);
  EXPECT_EQ(app_->view().message, "agent-b_2: failure (pending, u undoes)");
  ASSERT_EQ(desk_->Queue().size(), 1u);
  EXPECT_EQ(desk_->Queue()[0]->request.agent_id, "agent-a");
  EXPECT_EQ(app_->view().selected, 0u) << "the cursor must stay on a row when its row leaves";
}

TEST_F(ConsoleAppTest, QuitAsksFirstWhileADecisionIsPending) {
  Send(Request("agent-a", 1));
  Mode after_q = Mode::kQueue, after_n = Mode::kConfirmQuit;
  display_.Type('s')
      .Type('q')
      .Then([&] { after_q = app_->view().mode; })
      .Type('n')
      .Then([&] { after_n = app_->view().mode; })
      .Type('q')
      .Type('y');
  EXPECT_EQ(app_->Run(), ConsoleExit::kQuit);
  EXPECT_EQ(after_q, Mode::kConfirmQuit);
  EXPECT_EQ(after_n, Mode::kQueue);
  // The confirmation was drawn, and quitting sent nothing: the decision stays pending (journaled).
  bool drawn = false;
  for (const Frame& f : display_.frames) drawn |= f.mode == Mode::kConfirmQuit && f.pending == 1;
  EXPECT_TRUE(drawn);
  EXPECT_EQ(desk_->pending(), 1u);
  EXPECT_TRUE(TakeAll(labels_out_).empty());
}

TEST_F(ConsoleAppTest, QuitWithNothingPendingEndsAtOnce) {
  display_.Type('q');
  EXPECT_EQ(app_->Run(), ConsoleExit::kQuit);
  EXPECT_EQ(display_.reads, 1);
}

TEST_F(ConsoleAppTest, HeartbeatOncePerPeriodWithTheDesksCounters) {
  Send(Request("agent-a", 1));
  std::vector<StatusMsg> first, second;
  display_.Wait(0.3).Wait(0.3).Then([&] { first = ConsoleHeartbeats(); }).Wait(0.5).Wait(0.1).Then([&] {
    second = ConsoleHeartbeats();
  });
  app_->Run();
  ASSERT_EQ(first.size(), 1u);  // at t=0 only: 0.3 and 0.6 s are within the 1 s period
  EXPECT_EQ(first[0].id, "console-t");
  EXPECT_EQ(first[0].counter("queue", -1), 1);
  EXPECT_EQ(first[0].counter("pending", -1), 0);
  EXPECT_EQ(second.size(), 1u);  // at t=1.1 s
}

TEST_F(ConsoleAppTest, LearnersAreListedWhileTheirStatusIsFresh) {
  LearnerStatus("learner-1", 42);
  size_t listed_later = 9;
  display_.Wait(4.0).Wait(2.0).Then([&] { listed_later = app_->system().learners.size(); });
  app_->Run();
  ASSERT_GE(display_.frames.size(), 2u);
  EXPECT_EQ(display_.frames[0].learners, 1u);
  EXPECT_EQ(display_.frames[1].learners, 1u);  // 4 s old
  EXPECT_EQ(app_->system().model_version, 42u);
  EXPECT_DOUBLE_EQ(app_->system().human_share, 0.25);
  EXPECT_DOUBLE_EQ(app_->system().human_budget, 0.3);  // the share reached beside the target
  EXPECT_EQ(app_->system().rollbacks, 2);
  EXPECT_EQ(app_->system().domain, 7);
  EXPECT_EQ(listed_later, 0u);  // 6 s without a Status
}

TEST_F(ConsoleAppTest, ARequestClosedElsewhereLeavesTheDetailView) {
  Send(Request("agent-a", 1));
  Mode opened = Mode::kQueue;
  LabelRequestMsg closed = Request("agent-a", 1);
  closed.open = false;
  closed.closed_by = "console-2";
  display_.Type('\n').Then([&] { opened = app_->view().mode; }).Then([&] { Send(closed); });
  app_->Run();
  EXPECT_EQ(opened, Mode::kDetail);
  EXPECT_EQ(display_.frames.back().mode, Mode::kQueue);
  EXPECT_EQ(display_.frames.back().queue, 0u);
}

TEST_F(ConsoleAppTest, StopFromAnotherThreadEndsRunPromptly) {
  display_.stop_at_end = false;  // nobody types: every turn waits out the key timeout for real
  ConsoleExit exit = ConsoleExit::kQuit;
  std::thread runner([&] { exit = app_->Run(); });
  while (display_.reads.load() == 0) std::this_thread::yield();
  const auto asked = std::chrono::steady_clock::now();
  app_->Stop();
  runner.join();
  EXPECT_LT(std::chrono::steady_clock::now() - asked, milliseconds(1000));
  EXPECT_EQ(exit, ConsoleExit::kStopped);
}

TEST_F(ConsoleAppTest, AnOutsideStopFlagEndsRun) {
  std::atomic<bool> signalled{false};
  display_.stop_at_end = false;
  display_.Type('j').Then([&] { signalled = true; });
  EXPECT_EQ(app_->Run(&signalled), ConsoleExit::kStopped);
  EXPECT_EQ(display_.reads, 2);  // seen on the turn right after it was set
}

}  // namespace
}  // namespace atena::console
