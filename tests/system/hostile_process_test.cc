// Hostile participants in a live run (a peer on the domain may send anything). A plain peer floods
// a running learner, sync agent, scripted oracle and interactive console (in tmux) with malformed
// samples of every wire type — raw bytes that are no sample, truncated samples, unknown schema
// versions, empty and ill-formed (UTF-8) ids, sizes that disagree, non-finite values, wrong
// checksums and shapes, labels and acks for episodes nobody sent, 50 MB payloads — while the agent
// runs its episodes.
// Every process stays up; each refusal is counted under its reason (rejected/<topic>/<reason> in
// the heartbeats and summaries: exactly what was sent, on the topics whose readers keep every
// sample); the run ends with the same predictions and bit-equal weights as a clean run of the
// same seed; and the peak memory of each process stays within a bound of the clean run's.
// ATENA_HOSTILE_COUNT (default 10000) sets the samples per type (deploy/hostile-soak.sh).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "learner/learner_state.h"
#include "tests/support/hostile_publisher.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"
#include "tests/support/tmux_util.h"

namespace atena {
namespace {

using testing::HostilePublisher;
using testing::Process;

long HostileCount() {
  const char* v = std::getenv("ATENA_HOSTILE_COUNT");
  return v != nullptr && std::atol(v) > 0 ? std::atol(v) : 10000;
}

class HostileProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::WorldSize w;
    w.r2r.val_unseen = 20;  // 180 episodes: the agent runs while the second flood lasts
    testing::MakeWorldAndCheckpoint(dir_->file("world"), dir_->file("policy.ckpt"), w);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& n) { return dir_->file(n); }
  static std::vector<std::string> Env(int domain) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain),
            "ATENA_STATE_DIR=" + File("state-" + std::to_string(domain))};
  }
  static std::vector<std::string> LearnerArgs(const std::string& tag) {
    return {"--checkpoint", File("policy.ckpt"),
            "--summary",    File(tag + "_l.json"),
            "--state",      File(tag + "_l.state"),
            "--log-level",  "warn",
            "--delta",      "0.9",
            "--lr-human",   "1e-3",
            "--lr-self",    "1e-4"};
  }
  // Answers after 100-120 ms: the agent waits for its human-routed episodes, so that it is still
  // running while the peer floods its topics (the labels, hence the run, do not depend on it).
  static std::vector<std::string> OracleArgs(const std::string& tag) {
    return {"--world", File("world"),    "--summary", File(tag + "_o.json"), "--log-level",
            "warn",    "--latency-mean", "0.1",       "--latency-max",       "0.12"};
  }
  static std::vector<std::string> AgentArgs(const std::string& tag, int episodes) {
    return {"--checkpoint",   File("policy.ckpt"),
            "--world",        File("world"),
            "--id",           "agent-1",
            "--max-episodes", std::to_string(episodes),
            "--summary",      File(tag + "_a.json"),
            "--predictions",  File(tag + "_p.json"),
            "--seed",         "3",
            "--log-level",    "warn",
            "--wait-learner", "60",
            "--sync-timeout", "120"};
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }
  static std::string Slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static testing::TempDir* dir_;
};
testing::TempDir* HostileProcessTest::dir_ = nullptr;

// The latest heartbeat of every process on a domain.
class Heartbeats {
 public:
  explicit Heartbeats(int domain) {
    dds::NodeOptions o;
    o.domain_id = domain;
    o.profiles_file = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    auto n = dds::Node::Create(o);
    EXPECT_TRUE(n.ok()) << n.message();
    if (!n.ok()) return;
    node_ = std::move(n).value();
    auto r = dds::DdsReader<StatusMsg>::Create(node_.get());
    EXPECT_TRUE(r.ok()) << r.message();
    if (r.ok()) reader_ = *r;
  }
  void Drain() {
    if (reader_ == nullptr) return;
    while (auto s = reader_->TryTake())
      if (s->ok() && !s->value().disposed) latest_[s->value().value.id] = s->value().value;
  }
  // The counter `name` of process `id` (-1: no heartbeat, 0: not counted).
  double Counter(const std::string& id, const std::string& name) {
    Drain();
    auto it = latest_.find(id);
    return it == latest_.end() ? -1 : it->second.counter(name, 0);
  }
  // Waits until `id` reports at least `n` for `name`.
  bool WaitFor(const std::string& id, const std::string& name, double n, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (Counter(id, name) < n) {
      if (std::chrono::steady_clock::now() > end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return true;
  }

 private:
  std::unique_ptr<dds::Node> node_;
  dds::DdsReader<StatusMsg>* reader_ = nullptr;
  std::map<std::string, StatusMsg> latest_;
};

// The topics every process of the run reads before the agent starts (learner, oracle, console),
// and the agent's own (weights, acks: flooded while it runs).
// Paced (256 samples, then until the readers have them: see Flood), so that the flood measures
// the receivers' checks rather than Fast DDS's repair of bursts larger than their histories.
constexpr long kPace = 256;
bool FloodServiceTopics(HostilePublisher* h, long n, int huge) {
  return h->Flood<TrajectoryMsg>(testing::HostileTrajectories(), n, huge, true, kPace) &&
         h->Flood<LabelMsg>(testing::HostileLabels(), n, huge, true, kPace) &&
         h->Flood<LabelRequestMsg>(testing::HostileRequests(), n, huge, true, kPace) &&
         h->Flood<LabelAckMsg>(testing::HostileLabelAcks(), n, huge, true, kPace) &&
         h->Flood<StatusMsg>(testing::HostileStatuses(), n, huge, true, kPace);
}
// Before the agent starts (`queued`): the samples wait in the peer's history (TRANSIENT_LOCAL)
// and reach the agent as it joins, in one burst. Once it runs: paced like the others.
bool FloodAgentTopics(HostilePublisher* h, long n, int huge, bool queued) {
  return h->Flood<WeightsMsg>(testing::HostileWeights(), n, huge, !queued, queued ? 0 : kPace) &&
         h->Flood<AckMsg>(testing::HostileAcks(), n, huge, !queued, queued ? 0 : kPace);
}

// A refusal count from a summary's rejected_by_reason (0 when absent).
long Count(const nlohmann::json& by_reason, const std::string& name) {
  return by_reason.contains(name) ? static_cast<long>(by_reason[name].get<double>()) : 0;
}

TEST_F(HostileProcessTest, EveryProcessRefusesAFloodOfMalformedSamplesAndTheRunIsUnchanged) {
  const long n = HostileCount();
  const int episodes = 150;
  // The clean run.
  double clean_peak[3] = {0, 0, 0};
  {
    Process learner, oracle, agent;
    ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs("clean"), File("clean_l.log"), Env(220)));
    ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs("clean"), File("clean_o.log"), Env(220)));
    ASSERT_TRUE(agent.Start("atena-agent", AgentArgs("clean", episodes), File("clean_a.log"), Env(220)));
    Heartbeats hb(220);
    ASSERT_TRUE(hb.WaitFor("agent-1", "episodes", episodes, 300)) << agent.Output();
    ASSERT_EQ(agent.Wait(120), 0) << agent.Output();
    clean_peak[0] = learner.PeakRssMiB();
    clean_peak[1] = oracle.PeakRssMiB();
    clean_peak[2] = agent.PeakRssMiB();
    ASSERT_EQ(learner.Stop(), 0) << learner.Output();
    ASSERT_EQ(oracle.Stop(), 0) << oracle.Output();
  }

  // The same run with a hostile peer on the domain.
  const int domain = 221;
  Process learner, oracle, agent;
  ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs("hostile"), File("hostile_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs("hostile"), File("hostile_o.log"), Env(domain)));
  const bool tmux = testing::HaveTmux();
  const std::string session = "atena_hostile_" + std::to_string(::getpid());
  std::unique_ptr<testing::Tmux> console;
  if (tmux) {
    console = std::make_unique<testing::Tmux>(session);
    ASSERT_TRUE(
        console->Start("cd " + dir_->path() + " && LANG=C.UTF-8 ATENA_DOMAIN_ID=" + std::to_string(domain) +
                       " ATENA_STATE_DIR=" + File("state-console") + " exec " + std::string(ATENA_BIN_DIR) +
                       "/atena-console --id console-h --world " + File("world") + " --log-level warn"));
  }
  Heartbeats hb(domain);
  ASSERT_TRUE(hb.WaitFor("learner", "received", 0, 60)) << learner.Output();
  ASSERT_TRUE(hb.WaitFor("oracle", "requests", 0, 60)) << oracle.Output();
  if (tmux) {
    ASSERT_TRUE(hb.WaitFor("console-h", "queue", 0, 60)) << console->Screen();
  }
  auto hostile = HostilePublisher::Create(domain);
  ASSERT_NE(hostile, nullptr);
  // First the flood alone: every episode follows it. The agent's own topics are queued for it
  // (TRANSIENT_LOCAL) and reach it in one burst as it joins: ATENA_HOSTILE_AGENT_COUNT each
  // (default 1,000; at 10,000 the burst overflows the agent's ack history, shared with the peer,
  // so the learner's acks wait for their writer's repairs and the run can change). Then, while the
  // agent runs, the full count on the agent's topics, paced, and a tenth as much again on the
  // service topics.
  const char* ac = std::getenv("ATENA_HOSTILE_AGENT_COUNT");
  const long agent_n = ac != nullptr && std::atol(ac) > 0 ? std::atol(ac) : std::min(n, 1000L);
  auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(FloodServiceTopics(hostile.get(), n, 2));
  ASSERT_TRUE(FloodAgentTopics(hostile.get(), agent_n, 2, true));
  const double before_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(agent.Start("atena-agent", AgentArgs("hostile", episodes), File("hostile_a.log"), Env(domain)));
  ASSERT_TRUE(hb.WaitFor("agent-1", "episodes", 1, 60)) << agent.Output();
  t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(FloodAgentTopics(hostile.get(), n, 0, false));
  const double episodes_then = hb.Counter("agent-1", "episodes");
  ASSERT_TRUE(FloodServiceTopics(hostile.get(), n / 10, 0));
  const double during_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const HostilePublisher::Counts sent = hostile->sent();
  std::printf(
      "flood: %ld samples per type (+2 of 50 MB) on the service topics and %ld (+2 of 50 MB) on the "
      "agent's in %.1f s before the agent; then %ld per agent topic (after which its heartbeat said %.0f "
      "of %d episodes) and %ld per service topic in %.1f s while it ran\n",
      n, agent_n, before_s, n, episodes_then, episodes, n / 10, during_s);
  // Every sample on its topics reached a running agent, between its episodes and inside its sync
  // waits (else the exact counts below would not test its checks).
  EXPECT_LT(episodes_then, episodes);

  ASSERT_TRUE(hb.WaitFor("agent-1", "episodes", episodes, 300)) << agent.Output();
  hostile.reset();  // the peer leaves
  ASSERT_EQ(agent.Wait(120), 0) << agent.Output();
  const double peak[3] = {learner.PeakRssMiB(), oracle.PeakRssMiB(), agent.PeakRssMiB()};
  // The console's heartbeat, once its last counts are out (it beats every second).
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  hb.Drain();
  ASSERT_EQ(learner.Stop(), 0) << learner.Output();
  ASSERT_EQ(oracle.Stop(), 0) << oracle.Output();
  double console_peak = -1;
  if (tmux) {
    const std::string pid = testing::Shell("tmux list-panes -t " + session + " -F '#{pane_pid}'");
    ASSERT_FALSE(pid.empty()) << "the console is gone:\n" << console->Screen();
    console_peak = testing::PeakRssMiB(std::stoi(pid));
    ::kill(std::stoi(pid), SIGINT);
  }
  std::printf(
      "peak RSS MiB, clean / hostile: learner %.1f / %.1f, oracle %.1f / %.1f, agent %.1f / %.1f, "
      "console %.1f\n",
      clean_peak[0], peak[0], clean_peak[1], peak[1], clean_peak[2], peak[2], console_peak);

  // Nothing changed the run: same predictions, same counters, the same weights to the bit.
  EXPECT_EQ(Slurp(File("hostile_p.json")), Slurp(File("clean_p.json")));
  const auto ca = Json(File("clean_a.json")), ha = Json(File("hostile_a.json"));
  const auto cl = Json(File("clean_l.json")), hl = Json(File("hostile_l.json"));
  for (const char* c : {"episodes", "weights_applied", "final_version", "sync_timeouts"})
    EXPECT_EQ(ha[c], ca[c]) << c << "\nagent:\n" << agent.Output() << "\nlearner:\n" << learner.Output();
  for (const char* c : {"updates", "self_labeled", "human_requested", "human_answered", "version"})
    EXPECT_EQ(hl[c], cl[c]) << c;
  EXPECT_GT(hl["updates"].get<int>(), 0);
  auto cs = LoadLearnerState(File("clean_l.state")), hs = LoadLearnerState(File("hostile_l.state"));
  ASSERT_TRUE(cs.ok() && hs.ok());
  EXPECT_TRUE(cs->policy.policy->params().FlattenValues() == hs->policy.policy->params().FlattenValues());

  // Every refusal counted under its reason, by every receiver of the topic. Readers that keep
  // every sample (KEEP_ALL: trajectory, label, ack, label_ack) count exactly what was sent; the
  // KEEP_LAST ones (weights, label_request, status) keep the latest per instance, so a sample
  // replaced before it was taken is counted by nobody: at most what was sent, and something.
  const auto lr = hl["rejected_by_reason"], ar = ha["rejected_by_reason"];
  const auto orr = Json(File("hostile_o.json"))["rejected_by_reason"];
  std::printf("learner %s\nagent %s\noracle %s\n", lr.dump().c_str(), ar.dump().c_str(), orr.dump().c_str());
  auto check = [&](const char* who, const nlohmann::json& got, const std::string& topic, bool exact) {
    long total = 0;
    for (const auto& [key, count] : sent) {
      if (key.rfind(topic + "/", 0) != 0) continue;
      const long counted = Count(got, "rejected/" + key);
      total += counted;
      if (exact) {
        EXPECT_EQ(counted, count) << who << " " << key;
      } else {
        EXPECT_LE(counted, count) << who << " " << key;
      }
    }
    EXPECT_GE(total, 1) << who << " counted nothing on " << topic;
  };
  check("learner", lr, "trajectory", true);
  check("learner", lr, "label", true);
  check("learner", lr, "status", false);
  // The agent takes its queued acks as it starts (KEEP_ALL: exactly what was sent); of the
  // Weights it keeps the last 8 per model (KEEP_LAST), so some of each reason may be gone.
  check("agent", ar, "ack", true);
  check("agent", ar, "weights", false);
  check("oracle", orr, "label_ack", true);
  check("oracle", orr, "label_request", false);
  // The console counts what it took too (from its last heartbeat).
  if (tmux) {
    for (const char* r : {"undecodable", "schema_version", "missing_field", "bad_utf8", "bad_value"})
      EXPECT_EQ(hb.Counter("console-h", std::string("rejected/label_ack/") + r),
                static_cast<double>(sent.at(std::string("label_ack/") + r)))
          << r;
    EXPECT_GE(hb.Counter("console-h", "rejected/label_request/undecodable"), 1);
    EXPECT_GE(hb.Counter("console-h", "rejected/status/undecodable"), 1);
  }
  // Memory: a 50 MB sample is held while it is refused, never decoded into a second copy; Fast
  // DDS reserves the whole sample when its first fragment arrives, so the peak is the 50 MB
  // samples in flight at once. Measured (VmHWM): learner and oracle ~75 MiB (24 clean), agent
  // 150-195 MiB (26 clean: it meets its queued Weights and acks in one burst as it joins).
  const double allowance[3] = {200, 200, 400};
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(peak[i], 0) << i;
    EXPECT_LT(peak[i], clean_peak[i] + allowance[i]) << i;
  }
  if (tmux) {
    EXPECT_LT(console_peak, 400);
  }
}

}  // namespace
}  // namespace atena
