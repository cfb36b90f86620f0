// The agent's outbox: what a killed agent leaves behind is enough to continue the run at the next
// episode under the same ids, with every prediction and every unacknowledged trajectory; a torn
// prediction line or a crash between the two writes of an episode loses nothing; another stream
// or an unfinished run without --resume is refused; a finished run is history. Add never waits for
// the disk, nothing is reported durable (publishable) before its sync, and a kill between an
// append and its sync resumes under the same ids without two trajectories for one uid.
#include "agent/agent_outbox.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include "tests/support/test_util.h"

namespace atena {
namespace {

TrajectoryMsg Episode(uint32_t run, uint64_t i) {
  TrajectoryMsg m;
  m.agent_id = "agent-1";
  m.model_id = kSharedModelId;
  m.episode_index = i;
  m.episode_uid = EpisodeUid(run, i);
  m.path_ids = {"v" + std::to_string(i), "w"};
  m.traj.instr_id = "e" + std::to_string(i);
  m.traj.scan = "s";
  m.traj.memory_version = 100 + i;
  StepRecord s;
  s.features = RowMatrixXf::Constant(2, 3, 0.5f);
  s.cand_vp = {1, -1};
  s.probs = Eigen::VectorXf::Constant(2, 0.5f);
  s.state = Eigen::VectorXf::Zero(4);
  s.action = 1;
  m.traj.steps.push_back(s);
  m.candidate_ids = {{"w", ""}};
  return m;
}

Prediction PredictionOf(const TrajectoryMsg& m) { return Prediction{m.traj.instr_id, m.path_ids, -1}; }

TEST(AgentOutbox, AKilledRunResumesWithItsIdsPredictionsAndUnacknowledgedTrajectories) {
  testing::TempDir dir;
  const std::string d = dir.file("agent-1");
  uint32_t run = 0;
  {
    auto o = AgentOutbox::Open(d, "agent-1", 42, 10, OutboxStart::kRefuseExisting);
    ASSERT_TRUE(o.ok()) << o.message();
    run = (*o)->run_id();
    for (uint64_t i = 0; i < 5; ++i)
      ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
    ASSERT_TRUE((*o)->MarkAcked(EpisodeUid(run, 0)).ok());
    ASSERT_TRUE((*o)->MarkAcked(EpisodeUid(run, 1)).ok());
  }  // no clean close matters: every write above is already in the files
  auto refused = AgentOutbox::Open(d, "agent-1", 42, 10, OutboxStart::kRefuseExisting);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(refused.message().find("--resume"), std::string::npos) << refused.message();

  auto o = AgentOutbox::Open(d, "agent-1", 42, 10, OutboxStart::kResume);
  ASSERT_TRUE(o.ok()) << o.message();
  EXPECT_TRUE((*o)->resumed());
  EXPECT_EQ((*o)->run_id(), run);
  ASSERT_EQ((*o)->predictions().size(), 5u);
  EXPECT_EQ((*o)->predictions()[4].instr_id, "e4");
  EXPECT_EQ((*o)->Unacked(),
            (std::vector<uint64_t>{EpisodeUid(run, 2), EpisodeUid(run, 3), EpisodeUid(run, 4)}));
  auto t = (*o)->FindDurable(EpisodeUid(run, 3));
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->traj.instr_id, "e3");
  EXPECT_EQ(t->traj.memory_version, 103u);  // the house memory it navigated with
  EXPECT_EQ(t->candidate_ids, (std::vector<std::vector<std::string>>{{"w", ""}}));

  auto other = AgentOutbox::Open(d, "agent-1", 43, 10, OutboxStart::kResume);
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().code(), StatusCode::kFailedPrecondition) << other.message();
}

TEST(AgentOutbox, ATornPredictionLineIsRebuiltFromTheDurableTrajectory) {
  testing::TempDir dir;
  const std::string d = dir.file("agent-1");
  uint32_t run = 0;
  {
    auto o = AgentOutbox::Open(d, "agent-1", 1, 10, OutboxStart::kResume);
    ASSERT_TRUE(o.ok()) << o.message();
    run = (*o)->run_id();
    for (uint64_t i = 0; i < 3; ++i)
      ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
  }
  // Killed while writing the third line: half of it is on disk.
  const std::string preds = d + "/predictions.jsonl";
  const auto size = std::filesystem::file_size(preds);
  std::filesystem::resize_file(preds, size - 10);
  auto o = AgentOutbox::Open(d, "agent-1", 1, 10, OutboxStart::kResume);
  ASSERT_TRUE(o.ok()) << o.message();
  ASSERT_EQ((*o)->predictions().size(), 3u);
  EXPECT_EQ((*o)->predictions()[2].trajectory, (std::vector<std::string>{"v2", "w"}));
  EXPECT_EQ(std::filesystem::file_size(preds), size) << "the line is written again whole";
}

TEST(AgentOutbox, AFinishedRunIsHistoryAndFreshMovesAnUnfinishedOneAside) {
  testing::TempDir dir;
  const std::string d = dir.file("agent-1");
  {
    auto o = AgentOutbox::Open(d, "agent-1", 1, 1, OutboxStart::kResume);
    ASSERT_TRUE(o.ok());
    const auto e = Episode((*o)->run_id(), 0);
    ASSERT_TRUE((*o)->Add(e, PredictionOf(e)).ok());
    ASSERT_TRUE((*o)->MarkAcked(e.episode_uid).ok());
    ASSERT_TRUE((*o)->MarkFinished().ok());
  }
  {
    auto o = AgentOutbox::Open(d, "agent-1", 1, 1, OutboxStart::kRefuseExisting);
    ASSERT_TRUE(o.ok()) << o.message();
    EXPECT_FALSE((*o)->resumed());
    EXPECT_TRUE((*o)->predictions().empty());
    EXPECT_TRUE(std::filesystem::exists(d + ".previous/predictions.jsonl"));
    const auto e = Episode((*o)->run_id(), 0);
    ASSERT_TRUE((*o)->Add(e, PredictionOf(e)).ok());
  }
  auto o = AgentOutbox::Open(d, "agent-1", 1, 1, OutboxStart::kFresh);
  ASSERT_TRUE(o.ok()) << o.message();
  EXPECT_FALSE((*o)->resumed());
  EXPECT_TRUE((*o)->predictions().empty());
  EXPECT_EQ((*o)->unacked(), 0u);
}

// A run.json that is valid JSON but not a run's (a number, a string, a "finished" that is not a
// bool) is reported as a damaged file, not thrown out of Open (found by tests/fuzz/records_fuzz.cc).
TEST(AgentOutbox, ARunFileOfTheWrongShapeIsCorruptionNotAnException) {
  for (const std::string text : {"7", "\"run\"", "[]", "{\"finished\": \"yes\"}"}) {
    testing::TempDir dir;
    const std::string d = dir.file("agent-1");
    dir.write("agent-1/run.json", text);
    Result<std::unique_ptr<AgentOutbox>> o = Status::Internal("not opened");
    EXPECT_NO_THROW(o = AgentOutbox::Open(d, "agent-1", 1, 1, OutboxStart::kResume)) << text;
    ASSERT_FALSE(o.ok()) << text;
    EXPECT_EQ(o.code(), StatusCode::kCorruption) << text << ": " << o.message();
    EXPECT_NE(o.message().find("run.json"), std::string::npos) << o.message();
  }
}

// A latch the writer thread's before-sync hook waits on.
struct Gate {
  std::mutex mu;
  std::condition_variable cv;
  bool open = false;
  int reached = 0;
  void Wait() {
    std::unique_lock<std::mutex> lock(mu);
    ++reached;
    cv.notify_all();
    cv.wait(lock, [&] { return open; });
  }
  void AwaitReached() {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return reached > 0; }));
  }
  void Open() {
    std::lock_guard<std::mutex> lock(mu);
    open = true;
    cv.notify_all();
  }
};

// What a sender would have published: every uid OnDurable reported, with its trajectory then.
struct Published {
  std::mutex mu;
  std::map<uint64_t, std::vector<std::string>> paths;
  std::vector<uint64_t> order;
  void Attach(AgentOutbox* o) {
    o->SetOnDurable([this, o](const std::vector<uint64_t>& uids) {
      std::lock_guard<std::mutex> lock(mu);
      for (uint64_t u : uids) {
        auto m = o->FindDurable(u);
        ASSERT_NE(m, nullptr) << "reported durable but not readable as durable";
        paths[u] = m->path_ids;
        order.push_back(u);
      }
    });
  }
  std::map<uint64_t, std::vector<std::string>> Snapshot() {
    std::lock_guard<std::mutex> lock(mu);
    return paths;
  }
};

TEST(AgentOutbox, AddDoesNotWaitForTheSyncAndNothingIsDurableBeforeIt) {
  testing::TempDir dir;
  auto o = AgentOutbox::Open(dir.file("agent-1"), "agent-1", 1, 10, OutboxStart::kFresh);
  ASSERT_TRUE(o.ok()) << o.message();
  Published pub;
  pub.Attach(o->get());
  Gate gate;  // a sync that takes as long as the test wants
  (*o)->SetBeforeSyncHookForTest([&] { gate.Wait(); });
  const uint32_t run = (*o)->run_id();
  double longest_ms = 0;
  for (uint64_t i = 0; i < 5; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
    longest_ms = std::max(
        longest_ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (i == 0) gate.AwaitReached();  // the writer is inside the first batch's sync from here on
  }
  EXPECT_LT(longest_ms, 50.0) << "Add waited for the disk";
  EXPECT_EQ((*o)->predictions().size(), 5u);
  EXPECT_EQ((*o)->unacked(), 5u) << "the backlog counts what is not durable yet";
  EXPECT_TRUE((*o)->Unacked().empty());
  for (uint64_t i = 0; i < 5; ++i) EXPECT_EQ((*o)->FindDurable(EpisodeUid(run, i)), nullptr) << i;
  EXPECT_TRUE(pub.Snapshot().empty());
  gate.Open();
  ASSERT_TRUE((*o)->Flush().ok());
  std::vector<uint64_t> want;
  for (uint64_t i = 0; i < 5; ++i) want.push_back(EpisodeUid(run, i));
  EXPECT_EQ(pub.order, want) << "reported once each, in episode order";
  EXPECT_EQ((*o)->Unacked(), want);
}

// Kill -9 between an append and its sync (the page cache keeps the appended records), and power
// losses that also drop unsynced bytes (the log's and the prediction lines'): each resumes under
// the same run id at the episode after the last durable one; everything published before the
// crash is there unchanged, nothing else was published, and the predictions match the outbox.
TEST(AgentOutbox, AKillAtTheHandOffResumesWithTheSameIdsAndOneTrajectoryPerUid) {
  namespace fs = std::filesystem;
  testing::TempDir dir;
  const std::string d = dir.file("agent-1");
  auto o = AgentOutbox::Open(d, "agent-1", 7, 10, OutboxStart::kFresh);
  ASSERT_TRUE(o.ok()) << o.message();
  const uint32_t run = (*o)->run_id();
  Published first;
  first.Attach(o->get());
  for (uint64_t i = 0; i < 4; ++i)
    ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
  ASSERT_TRUE((*o)->Flush().ok());
  const uint64_t synced_log = fs::file_size(d + "/outbox.log");
  Gate gate;
  (*o)->SetBeforeSyncHookForTest([&] { gate.Wait(); });
  for (uint64_t i = 4; i < 7; ++i)
    ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
  gate.AwaitReached();
  // The files as a kill -9 leaves them now: episode 4 (perhaps more) appended, not synced.
  const std::string killed = dir.file("killed");
  fs::copy(d, killed, fs::copy_options::recursive);
  const auto published = first.Snapshot();
  gate.Open();
  o->reset();
  ASSERT_EQ(published.size(), 4u) << "only synced episodes may be published";
  const uint64_t appended_log = fs::file_size(killed + "/outbox.log");
  ASSERT_GT(appended_log, synced_log);

  struct Crash {
    std::string name;
    uint64_t log_bytes;  // what survived of the log
    long lines;          // what survived of predictions.jsonl (-1: all)
  };
  const std::vector<Crash> crashes = {{"kill -9", appended_log, -1},
                                      {"power loss: unsynced tail gone", synced_log, -1},
                                      {"power loss: record torn", synced_log + 9, 2},
                                      {"power loss: one byte short", appended_log - 1, 0}};
  for (const Crash& c : crashes) {
    SCOPED_TRACE(c.name);
    const std::string cd = dir.file("case-" + std::to_string(&c - crashes.data()));
    fs::copy(killed, cd, fs::copy_options::recursive);
    fs::resize_file(cd + "/outbox.log", c.log_bytes);
    if (c.lines >= 0) {
      std::ifstream in(cd + "/predictions.jsonl");
      std::string line, kept;
      for (long k = 0; k < c.lines && std::getline(in, line); ++k) kept += line + "\n";
      in.close();
      std::ofstream(cd + "/predictions.jsonl", std::ios::trunc) << kept;
    }
    auto r = AgentOutbox::Open(cd, "agent-1", 7, 10, OutboxStart::kResume);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_EQ((*r)->run_id(), run);
    const size_t k = (*r)->predictions().size();
    ASSERT_GE(k, 4u) << "a synced episode was lost";
    ASSERT_LE(k, 7u);
    // Everything published is still there, as published: resent, never navigated again.
    for (const auto& [uid, path] : published) {
      auto m = (*r)->FindDurable(uid);
      ASSERT_NE(m, nullptr) << uid;
      EXPECT_EQ(m->path_ids, path);
    }
    // The resumed process navigates k.. again, under the same ids, possibly to other places.
    Published second;
    second.Attach(r->get());
    for (uint64_t uid : (*r)->Unacked()) second.paths[uid] = (*r)->FindDurable(uid)->path_ids;  // resent
    for (uint64_t i = k; i < 7; ++i) {
      TrajectoryMsg again = Episode(run, i);
      again.path_ids = {"elsewhere" + std::to_string(i)};
      ASSERT_TRUE((*r)->Add(again, PredictionOf(again)).ok());
    }
    ASSERT_TRUE((*r)->Flush().ok());
    for (const auto& [uid, path] : second.Snapshot()) {
      if (auto it = published.find(uid); it != published.end()) {
        EXPECT_EQ(path, it->second) << "two trajectories for uid " << uid;
      }
    }
    // Predictions: one per episode, each the path of the trajectory the learner gets.
    const auto preds = (*r)->predictions();
    ASSERT_EQ(preds.size(), 7u);
    for (uint64_t i = 0; i < 7; ++i) {
      auto want = second.paths.count(EpisodeUid(run, i)) ? second.paths[EpisodeUid(run, i)]
                                                         : published.at(EpisodeUid(run, i));
      EXPECT_EQ(preds[i].trajectory, want) << i;
      EXPECT_EQ(preds[i].instr_id, "e" + std::to_string(i));
    }
    r->reset();
    // And on disk: the next start reads the same predictions back.
    auto again = AgentOutbox::Open(cd, "agent-1", 7, 10, OutboxStart::kResume);
    ASSERT_TRUE(again.ok()) << again.message();
    ASSERT_EQ((*again)->predictions().size(), 7u);
    for (size_t i = 0; i < 7; ++i) EXPECT_EQ((*again)->predictions()[i].trajectory, preds[i].trajectory) << i;
  }
}

TEST(AgentOutbox, AcknowledgementsCompactTheLogOffTheCallersThread) {
  testing::TempDir dir;
  const std::string d = dir.file("agent-1");
  uint32_t run = 0;
  {
    auto o = AgentOutbox::Open(d, "agent-1", 3, 400, OutboxStart::kFresh);
    ASSERT_TRUE(o.ok()) << o.message();
    run = (*o)->run_id();
    uint64_t one_record = 0;
    for (uint64_t i = 0; i < 300; ++i) {
      ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
      if (i == 0) {
        ASSERT_TRUE((*o)->Flush().ok());
        one_record = std::filesystem::file_size(d + "/outbox.log") - 9;  // less the header
      }
      if (i >= 10) {
        ASSERT_TRUE((*o)->Flush().ok());  // acknowledged only after it could have been published
        ASSERT_TRUE((*o)->MarkAcked(EpisodeUid(run, i - 10)).ok());
      }
    }
    ASSERT_TRUE((*o)->Flush().ok());
    // Uncompacted it would hold 300 trajectories; compacted, 10 and fewer than 256 acks.
    EXPECT_LT(std::filesystem::file_size(d + "/outbox.log"), 100 * one_record) << "never compacted";
  }
  auto o = AgentOutbox::Open(d, "agent-1", 3, 400, OutboxStart::kResume);
  ASSERT_TRUE(o.ok()) << o.message();
  EXPECT_EQ((*o)->predictions().size(), 300u);
  std::vector<uint64_t> want;
  for (uint64_t i = 290; i < 300; ++i) want.push_back(EpisodeUid(run, i));
  EXPECT_EQ((*o)->Unacked(), want);
}

TEST(AgentOutbox, InMemoryWithoutADirectory) {
  auto o = AgentOutbox::Open("", "agent-1", 1, 1, OutboxStart::kRefuseExisting);
  ASSERT_TRUE(o.ok());
  const auto e = Episode((*o)->run_id(), 0);
  ASSERT_TRUE((*o)->Add(e, PredictionOf(e)).ok());
  EXPECT_EQ((*o)->unacked(), 1u);
  ASSERT_TRUE((*o)->MarkAcked(e.episode_uid).ok());
  EXPECT_EQ((*o)->unacked(), 0u);
}

}  // namespace
}  // namespace atena
