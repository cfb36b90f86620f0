// kill -9 in the middle of a sync run (the short ctest version of deploy/soak.sh): atena-learner,
// atena-oracle and atena-agent as processes on the small generated world; the learner is killed
// twice and the agent once at fixed points, each restarted with the same command (the agent
// always with --resume). The run must end exactly where an uninterrupted one does: the same
// predictions to the byte, the same updates and labels, the same final weights — and no episode
// may wait long for its update (a restarted learner must not leave the agent waiting out its
// sync timeout).
//
// The learner is killed just after it has made a label durable (its "label ... from" log line),
// while it applies that label's update: the restarted learner finishes the episode from its log,
// and the agent has to learn that from it. The policy has the deployment's size (D=128), so
// that the update lasts long enough (milliseconds) for the kill to land inside it.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "proto/learner_state.pb.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;
using Clock = std::chrono::steady_clock;

constexpr int kEpisodes = 40;
const char* const kAgentId = "agent-k";

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

long CountLines(const std::string& path) {
  const std::string s = ReadAll(path);
  return static_cast<long>(std::count(s.begin(), s.end(), '\n'));
}

class KillRestartTest : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    // The fixture's world; its small policy (D=32) updates too fast for a kill to land inside.
    testing::MakeWorldAndCheckpoint(dir_->file("world"), dir_->file("small.ckpt"));
    // An untrained policy of the deployment's size on the same world.
    testing::WriteCheckpoint(dir_->file("world"), dir_->file("policy.ckpt"), testing::kDeploymentPolicy);
  }
  static void TearDownTestSuite() { delete dir_; }

  // One run's files: its own state directory and DDS domain, a log per process incarnation.
  struct Run {
    std::string name;
    int domain = 0;
    std::string File(const std::string& f) const { return dir_->file(name + "/" + f); }
    std::vector<std::string> Env() const {
      return {"ATENA_DOMAIN_ID=" + std::to_string(domain), "ATENA_STATE_DIR=" + File("state")};
    }
    std::string Outbox() const { return File(std::string("state/agent-") + kAgentId + "/predictions.jsonl"); }
    std::string Snapshot() const { return File("state/learner-learner/snapshot.pb"); }
  };

  static std::vector<std::string> LearnerArgs(const Run& r) {
    return {"--checkpoint", dir_->file("policy.ckpt"),
            "--summary",    r.File("learner.json"),
            "--delta",      "0.9",
            "--lambda",     "0.75",
            "--gamma",      "0.1",
            "--lr-human",   "1e-3",
            "--lr-self",    "1e-4",
            "--log-level",  "info"};
  }
  static std::vector<std::string> OracleArgs(const Run& r) {
    return {"--world", dir_->file("world"), "--summary", r.File("oracle.json"), "--log-level", "info"};
  }
  // The same command for the first start and every restart.
  static std::vector<std::string> AgentArgs(const Run& r) {
    return {"--checkpoint", dir_->file("policy.ckpt"), "--world", dir_->file("world"), "--id", kAgentId,
            "--max-episodes", std::to_string(kEpisodes), "--seed", "3", "--resume",
            // A stall shows in the gap check below; a short timeout keeps a failing run short.
            "--sync-timeout", "20", "--predictions", r.File("predictions.json"), "--summary",
            r.File("agent.json"), "--log-level", "info"};
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }

  static testing::TempDir* dir_;
};
testing::TempDir* KillRestartTest::dir_ = nullptr;

// A process role that can be killed and started again with the same arguments.
struct Role {
  std::string bin;
  std::vector<std::string> args;
  std::string log_prefix;
  std::vector<std::string> env;
  std::unique_ptr<Process> p;
  int starts = 0;
  bool Start() {
    p = std::make_unique<Process>();
    ++starts;
    return p->Start(bin, args, Log(), env);
  }
  std::string Log() const { return log_prefix + "." + std::to_string(starts) + ".log"; }
  void Kill9() {
    p->Signal(SIGKILL);
    p->Wait(10);
  }
};

// Process::Wait kills what is still running, so the end of the agent is seen in its files: the
// final summary (the periodic ones say "in_progress"), or an error line from atena-agent.
bool AgentEnded(const std::string& summary, const std::string& log) {
  const std::string s = ReadAll(summary);
  if (!s.empty() && s.find("in_progress") == std::string::npos) return true;
  const std::string l = ReadAll(log);
  return l.rfind("atena-agent: ", 0) == 0 || l.find("\natena-agent: ") != std::string::npos;
}

// What one run left behind.
struct Outcome {
  std::string predictions;
  nlohmann::json learner, agent;
  double longest_gap_s = 0;    // the longest time the agent went without finishing an episode
  std::vector<long> kills_at;  // episodes finished at each kill
  std::string logs;            // every process's output, for failure messages
};

// A kill point: once the agent has finished `after` episodes, `role` is killed with SIGKILL and
// restarted — at once, or (`at_label`, learner only) at the next label the learner makes durable.
struct Kill {
  long after = 0;
  std::string role;
  bool at_label = false;
};

size_t CountOf(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Runs learner + oracle + agent until the agent is done, killing and restarting at `kills`.
Outcome RunWithKills(const KillRestartTest::Run& run, const std::vector<std::string>& learner_args,
                     const std::vector<std::string>& oracle_args, const std::vector<std::string>& agent_args,
                     const std::vector<Kill>& kills) {
  std::filesystem::create_directories(run.File(""));
  Role learner{"atena-learner", learner_args, run.File("learner"), run.Env(), nullptr};
  Role oracle{"atena-oracle", oracle_args, run.File("oracle"), run.Env(), nullptr};
  Role agent{"atena-agent", agent_args, run.File("agent"), run.Env(), nullptr};
  Outcome out;
  EXPECT_TRUE(learner.Start());
  EXPECT_TRUE(oracle.Start());
  EXPECT_TRUE(agent.Start());
  size_t next = 0;
  long done = 0;
  size_t labels_seen = std::string::npos;  // learner label lines when an at_label kill was armed
  auto last_progress = Clock::now();
  const auto give_up = Clock::now() + std::chrono::seconds(240);
  int agent_rc = -1;
  for (;;) {
    const long n = CountLines(run.Outbox());
    const auto now = Clock::now();
    if (n > done) {
      done = n;
      last_progress = now;
    }
    // Between the first and the last episode: the starts and the final drain do not count.
    if (n > 0 && n < kEpisodes)
      out.longest_gap_s =
          std::max(out.longest_gap_s, std::chrono::duration<double>(now - last_progress).count());
    if (next < kills.size() && n >= kills[next].after) {
      const Kill& k = kills[next];
      Role* r = k.role == "learner" ? &learner : k.role == "agent" ? &agent : &oracle;
      bool fire = !k.at_label;
      if (k.at_label) {
        const size_t labels = CountOf(ReadAll(r->Log()), "learner: label ");
        if (labels_seen == std::string::npos) labels_seen = labels;
        fire = labels > labels_seen;
      }
      if (fire) {
        r->Kill9();
        EXPECT_TRUE(r->Start());
        ++next;
        labels_seen = std::string::npos;
        out.kills_at.push_back(n);
        continue;
      }
    }
    if (AgentEnded(run.File("agent.json"), agent.log_prefix + "." + std::to_string(agent.starts) + ".log")) {
      agent_rc = agent.p->Wait(60);
      break;
    }
    if (now > give_up) {
      agent_rc = agent.p->Wait(0);  // kills it
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(agent_rc, 0) << "agent did not finish cleanly\n" << agent.p->Output();
  EXPECT_EQ(next, kills.size()) << "kills left unfired";
  EXPECT_EQ(oracle.p->Stop(), 0) << oracle.p->Output();
  EXPECT_EQ(learner.p->Stop(), 0) << learner.p->Output();
  for (Role* r : {&learner, &agent, &oracle})
    for (int i = 1; i <= r->starts; ++i)
      out.logs += "---- " + r->log_prefix + "." + std::to_string(i) + ".log\n" +
                  ReadAll(r->log_prefix + "." + std::to_string(i) + ".log");
  out.predictions = ReadAll(run.File("predictions.json"));
  out.learner = KillRestartTest::Json(run.File("learner.json"));
  out.agent = KillRestartTest::Json(run.File("agent.json"));
  return out;
}

// A checksum of every tensor of the learner's final snapshot (policy and self head), with the
// version and the sampler's position: equal only for bit-identical weights.
std::string SnapshotWeights(const std::string& path) {
  proto::LearnerSnapshot s;
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  EXPECT_TRUE(s.ParseFromIstream(&in)) << path;
  std::string w;
  for (const auto& m : s.models()) {
    w += m.model_id() + "@" + std::to_string(m.weights_version()) + "/" +
         std::to_string(m.episodes_routed()) + ";";
    for (const auto* ts : {&m.policy(), &m.method_state()})
      for (const auto& t : *ts) {
        w += t.name() + ":";
        w.append(reinterpret_cast<const char*>(t.data().data()), sizeof(float) * t.data_size());
      }
  }
  std::ostringstream out;
  out << s.models_size() << " model(s), " << w.size() << " bytes, checksum " << std::hex
      << Checksum64(w.data(), w.size());
  return out.str();
}

// The agent restarted after kill -9 used to stay unmatched by the learner's writers for over a
// minute (1 run in 3, under load): Fast DDS 2.9's shared-memory transport, which the profiles no
// longer use (deploy/dds/profiles.xml).
TEST_F(KillRestartTest, SyncRunWithLearnerAndAgentKilledEndsWhereAnUninterruptedRunEnds) {
  const Run ref{"ref", 180}, killed{"killed", 181};
  const Outcome a = RunWithKills(ref, LearnerArgs(ref), OracleArgs(ref), AgentArgs(ref), {});
  ASSERT_EQ(a.agent.value("episodes_done", 0), kEpisodes) << a.logs;
  const Outcome b = RunWithKills(killed, LearnerArgs(killed), OracleArgs(killed), AgentArgs(killed),
                                 {{10, "learner", true}, {20, "agent", false}, {30, "learner", true}});
  ASSERT_EQ(b.kills_at.size(), 3u) << b.logs;

  EXPECT_FALSE(a.predictions.empty());
  EXPECT_EQ(a.predictions, b.predictions) << "predictions differ from the uninterrupted run\n" << b.logs;
  EXPECT_EQ(b.agent.value("episodes_done", 0), kEpisodes);
  EXPECT_EQ(b.agent.value("backlog_left", -1), 0);
  // Every episode applied exactly once, every label used once, nothing left waiting.
  for (const char* k :
       {"received", "updates", "self_labeled", "human_requested", "human_answered", "version"})
    EXPECT_EQ(b.learner.value(k, -1L), a.learner.value(k, -2L)) << k;
  EXPECT_EQ(b.learner.value("received", 0L), kEpisodes);
  EXPECT_GT(a.learner.value("human_answered", 0L), 0) << "both routes must be exercised";
  EXPECT_GT(a.learner.value("self_labeled", 0L), 0);
  EXPECT_EQ(b.learner.value("pending_human", -1L), 0);
  EXPECT_EQ(b.learner.value("timeouts_self", -1L) + b.learner.value("timeouts_skipped", -1L), 0);
  EXPECT_GT(b.learner.value("replayed", 0L), 0) << "the last learner recovered from its journal";
  EXPECT_EQ(SnapshotWeights(ref.Snapshot()), SnapshotWeights(killed.Snapshot())) << "final weights differ";
  // A restart costs a process start (seconds), never a sync timeout.
  EXPECT_LT(a.longest_gap_s, 10.0);
  EXPECT_LT(b.longest_gap_s, 10.0) << "an episode waited " << b.longest_gap_s << " s for its update\n"
                                   << b.logs;
  EXPECT_EQ(b.agent.value("sync_timeouts", -1), 0);
}

}  // namespace
}  // namespace atena
