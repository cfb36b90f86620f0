// The agent's outbox: what a killed agent leaves behind is enough to continue the run at the next
// episode under the same ids, with every prediction and every unacknowledged trajectory; a torn
// prediction line or a crash between the two writes of an episode loses nothing; another stream
// or an unfinished run without --resume is refused; a finished run is history.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "agent/agent_outbox.h"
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
    for (uint64_t i = 0; i < 5; ++i) ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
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
  EXPECT_EQ((*o)->Unacked(), (std::vector<uint64_t>{EpisodeUid(run, 2), EpisodeUid(run, 3), EpisodeUid(run, 4)}));
  const TrajectoryMsg* t = (*o)->Find(EpisodeUid(run, 3));
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->traj.instr_id, "e3");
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
    for (uint64_t i = 0; i < 3; ++i) ASSERT_TRUE((*o)->Add(Episode(run, i), PredictionOf(Episode(run, i))).ok());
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
