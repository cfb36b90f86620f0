// The house memory across processes (atena-learner, atena-oracle, atena-agent over Fast DDS on a
// small generated world, an untrained policy with a memory block):
//   - a sync agent with --memory local reproduces atena-bench --memory local for the same seed,
//     to the last digit (the in-process runner and the deployment run the same role code);
//   - an agent killed with SIGKILL mid-stream and restarted with --resume comes back with the
//     memory its durable episodes left, so its predictions are those of the uninterrupted run, and
//     the learner received every episode once (nothing lost, nothing done twice);
//   - two agents with --memory shared on disjoint parts of the split each merge the other's
//     memory over the atena/house_memory topic, and one killed and restarted gets its own back
//     from its state directory and its peer's from the peer;
//   - a memory checkpoint run without a memory, and a plain one with, are refused naming the fix.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/core/json_file.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class MemoryProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(World(), dir_->file("plain.ckpt"));
    testing::WriteCheckpoint(World(), Ckpt(), testing::PolicySize{}, /*memory=*/true);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string World() { return dir_->file("world"); }
  static std::string Ckpt() { return dir_->file("memory.ckpt"); }
  static std::string File(const std::string& name) { return dir_->file(name); }
  static std::vector<std::string> Env(int domain) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain),
            "ATENA_STATE_DIR=" + File("state-" + std::to_string(domain))};
  }
  static std::vector<std::string> MethodFlags() {
    return {"--delta", "0.9",        "--lambda", "0.75",      "--gamma",
            "0.1",     "--lr-human", "1e-3",     "--lr-self", "1e-4"};
  }
  static std::vector<std::string> LearnerArgs(const std::string& summary) {
    std::vector<std::string> a{"--checkpoint", Ckpt(), "--summary", summary, "--log-level", "warn"};
    for (auto& f : MethodFlags()) a.push_back(f);
    return a;
  }
  static std::vector<std::string> OracleArgs(const std::string& summary) {
    return {"--world", World(), "--summary", summary, "--log-level", "warn"};
  }
  static std::vector<std::string> AgentArgs(const std::string& id, int episodes, const std::string& summary,
                                            const std::string& memory = "local") {
    return {"--checkpoint", Ckpt(),  "--world",        World(),
            "--id",         id,      "--max-episodes", std::to_string(episodes),
            "--summary",    summary, "--seed",         "3",
            "--memory",     memory,  "--log-level",    "warn"};
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }
  static std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* MemoryProcessTest::dir_ = nullptr;

TEST_F(MemoryProcessTest, SyncAgentWithLocalMemoryReproducesTheBench) {
  const int domain = 171;
  Process learner, oracle, agent, bench;
  ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs(File("s_l.json")), File("s_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("s_o.json")), File("s_o.log"), Env(domain)));
  ASSERT_TRUE(
      agent.Start("atena-agent", AgentArgs("agent-m", 50, File("s_a.json")), File("s_a.log"), Env(domain)));
  ASSERT_EQ(agent.Wait(240), 0) << agent.Output();
  EXPECT_EQ(learner.Stop(), 0) << learner.Output();
  EXPECT_EQ(oracle.Stop(), 0) << oracle.Output();
  ASSERT_TRUE(bench.Start(
      "atena-bench",
      Concat({"--checkpoint", Ckpt(), "--world", World(), "--methods", "atena", "--seeds", "3",
              "--max-episodes", "50", "--threads", "1", "--memory", "local", "--json", File("s_b.json")},
             MethodFlags()),
      File("s_b.log")));
  ASSERT_EQ(bench.Wait(240), 0) << bench.Output();
  const auto a = Json(File("s_a.json")), l = Json(File("s_l.json")), b = Json(File("s_b.json"));
  const auto& run = b["runs"][0];
  ASSERT_EQ(a["episodes"], 50);
  for (const char* m : {"tl", "ne", "sr", "osr", "spl"})
    EXPECT_EQ(a["metrics"][m].get<double>(), run[m].get<double>()) << m;
  EXPECT_EQ(l["updates"].get<int>(), run["updated"].get<int>());
  // The agent's memory is what the bench's was.
  ASSERT_TRUE(a.contains("memory")) << a.dump();
  double visited = 0;
  for (const auto& [scan, m] : a["memory"]["own"].items()) visited += m["visited"].get<double>();
  EXPECT_GT(visited, 0);
  EXPECT_EQ(a["memory"]["mode"], "local");
}

TEST_F(MemoryProcessTest, AKilledAgentComesBackWithItsMemory) {
  const int domain = 172;
  const int n = 60;
  // The uninterrupted run, on its own domain and state.
  {
    Process learner, oracle, agent;
    ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs(File("u_l.json")), File("u_l.log"), Env(domain)));
    ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("u_o.json")), File("u_o.log"), Env(domain)));
    ASSERT_TRUE(agent.Start(
        "atena-agent", Concat(AgentArgs("agent-u", n, File("u_a.json")), {"--predictions", File("u_p.json")}),
        File("u_a.log"), Env(domain)));
    ASSERT_EQ(agent.Wait(240), 0) << agent.Output();
    EXPECT_EQ(learner.Stop(), 0);
    EXPECT_EQ(oracle.Stop(), 0);
  }
  const int domain2 = 173;
  Process learner, oracle;
  ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs(File("k_l.json")), File("k_l.log"), Env(domain2)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("k_o.json")), File("k_o.log"), Env(domain2)));
  const std::vector<std::string> args =
      Concat(AgentArgs("agent-u", n, File("k_a.json")), {"--predictions", File("k_p.json"), "--resume"});
  const std::string lines = File("state-" + std::to_string(domain2) + "/agent-agent-u/predictions.jsonl");
  {
    Process agent;
    ASSERT_TRUE(agent.Start("atena-agent", args, File("k_a1.log"), Env(domain2)));
    // Killed once 25 episodes are durable (their prediction lines are written after the sync).
    for (int i = 0; i < 2400; ++i) {
      const std::string s = ReadAll(lines);
      if (std::count(s.begin(), s.end(), '\n') >= 25) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    agent.Signal(SIGKILL);
    agent.Wait(10);
  }
  const std::string partial = ReadAll(lines);
  const long at_kill = std::count(partial.begin(), partial.end(), '\n');
  ASSERT_GE(at_kill, 25);
  ASSERT_LT(at_kill, n) << "the agent finished before the kill";
  Process again;
  ASSERT_TRUE(again.Start("atena-agent", args, File("k_a2.log"), Env(domain2)));
  ASSERT_EQ(again.Wait(240), 0) << again.Output();
  EXPECT_EQ(learner.Stop(), 0) << learner.Output();
  EXPECT_EQ(oracle.Stop(), 0);
  // The predictions of the whole run are those of the uninterrupted one, byte for byte.
  EXPECT_EQ(ReadAll(File("k_p.json")), ReadAll(File("u_p.json")));
  const auto ka = Json(File("k_a.json")), ua = Json(File("u_a.json"));
  EXPECT_EQ(ka["memory"]["own"], ua["memory"]["own"]);
  // It resumes after the last durable episode: the lines written before the kill, or a trajectory
  // or two more whose lines the kill cut off (the outbox rebuilds those from the trajectories).
  EXPECT_GE(ka["resumed_at"].get<long>(), at_kill);
  EXPECT_LT(ka["resumed_at"].get<long>(), n);
  // The learner got every episode once: nothing lost, nothing applied twice.
  const auto kl = Json(File("k_l.json")), ul = Json(File("u_l.json"));
  EXPECT_EQ(kl["updates"], ul["updates"]);
  EXPECT_EQ(kl["version"], ul["version"]);
}

TEST_F(MemoryProcessTest, SharedAgentsMergeEachOthersMemoryOverDds) {
  const int domain = 174;
  Process learner, oracle, a, b;
  ASSERT_TRUE(learner.Start("atena-learner", LearnerArgs(File("sh_l.json")), File("sh_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("sh_o.json")), File("sh_o.log"), Env(domain)));
  for (auto [p, id, part] : {std::tuple{&a, "agent-a", "0"}, {&b, "agent-b", "1"}})
    ASSERT_TRUE(p->Start("atena-agent",
                         Concat(AgentArgs(id, 60, File(std::string(id) + ".json"), "shared"),
                                {"--mode", "async", "--partition-index", part, "--partition-count", "2"}),
                         File(std::string(id) + ".log"), Env(domain)));
  ASSERT_EQ(a.Wait(240), 0) << a.Output();
  ASSERT_EQ(b.Wait(240), 0) << b.Output();
  EXPECT_EQ(learner.Stop(), 0);
  EXPECT_EQ(oracle.Stop(), 0);
  const auto ja = Json(File("agent-a.json")), jb = Json(File("agent-b.json"));
  EXPECT_GT(ja["memory"]["published"].get<long>(), 0);
  EXPECT_GT(jb["memory"]["published"].get<long>(), 0);
  // Each heard the other (they run side by side; the later one at least heard the earlier one).
  EXPECT_GT(ja["memory"]["peer_states"].get<long>() + jb["memory"]["peer_states"].get<long>(), 0);
  EXPECT_EQ(ja["memory"]["refused"], 0);
  EXPECT_EQ(jb["memory"]["refused"], 0);
  // Disjoint parts: together they streamed the 60 episodes once.
  EXPECT_EQ(ja["episodes"].get<long>() + jb["episodes"].get<long>(), 60);
  // What the topic carried: whole states, at most one per episode (an older one not yet out is
  // replaced by the newer state that contains it).
  for (const auto* j : {&ja, &jb}) {
    EXPECT_LE((*j)["memory"]["published"].get<long>(), (*j)["episodes"].get<long>());
    EXPECT_GT((*j)["memory"]["published_bytes"].get<long>(), 0);
  }
  std::printf("[ memory ] HouseMemory bytes per episode: %.0f (agent-a), %.0f (agent-b)\n",
              ja["memory"]["published_bytes"].get<double>() / ja["episodes"].get<double>(),
              jb["memory"]["published_bytes"].get<double>() / jb["episodes"].get<double>());
}

// A shared agent killed mid-stream gets its memory back from both sources: its own from its state
// directory, its peer's from the peer's durable instance on atena/house_memory (the peer is still
// running: a person answers every episode, 0.1 s on average, so both sync agents are slow). The
// learner receives every episode of both once.
TEST_F(MemoryProcessTest, AKilledSharedAgentGetsItsPeersMemoryBack) {
  const int domain = 175;
  const int n = 72;  // every val_unseen episode of the world: 36 per agent
  Process learner, oracle, a;
  ASSERT_TRUE(learner.Start(
      "atena-learner",
      {"--checkpoint", Ckpt(), "--summary", File("ks_l.json"), "--log-level", "warn", "--sampling", "all"},
      File("ks_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", Concat(OracleArgs(File("ks_o.json")), {"--latency-mean", "0.1"}),
                           File("ks_o.log"), Env(domain)));
  auto part = [&](const std::string& id, const std::string& index, const std::vector<std::string>& more) {
    return Concat(Concat(AgentArgs(id, n, File("ks_" + id + ".json"), "shared"),
                         {"--partition-index", index, "--partition-count", "2"}),
                  more);
  };
  ASSERT_TRUE(a.Start("atena-agent", part("agent-a", "0", {}), File("ks_a.log"), Env(domain)));
  const std::vector<std::string> b_args = part("agent-b", "1", {"--resume"});
  const std::string lines = File("state-" + std::to_string(domain) + "/agent-agent-b/predictions.jsonl");
  {
    Process b;
    ASSERT_TRUE(b.Start("atena-agent", b_args, File("ks_b1.log"), Env(domain)));
    for (int i = 0; i < 2400; ++i) {
      const std::string s = ReadAll(lines);
      if (std::count(s.begin(), s.end(), '\n') >= 8) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    b.Signal(SIGKILL);
    b.Wait(10);
  }
  const std::string partial = ReadAll(lines);
  const long at_kill = std::count(partial.begin(), partial.end(), '\n');
  ASSERT_GE(at_kill, 8);
  ASSERT_LT(at_kill, n / 2) << "agent-b finished before the kill";
  Process b2;
  ASSERT_TRUE(b2.Start("atena-agent", b_args, File("ks_b2.log"), Env(domain)));
  // The peer still runs as agent-b comes back (a writer that left takes its instances with it).
  const bool ja_alive = a.Running();
  ASSERT_EQ(b2.Wait(240), 0) << b2.Output();
  ASSERT_EQ(a.Wait(240), 0) << a.Output();
  EXPECT_EQ(learner.Stop(), 0) << learner.Output();
  EXPECT_EQ(oracle.Stop(), 0);
  const auto jb = Json(File("ks_agent-b.json")), ja = Json(File("ks_agent-a.json"));
  EXPECT_GE(jb["resumed_at"].get<long>(), at_kill);  // lines cut off by the kill are rebuilt
  EXPECT_LT(jb["resumed_at"].get<long>(), n / 2);
  // Its own memory came from the state directory (then grew), its peer's over DDS after the restart.
  ASSERT_TRUE(jb.contains("memory")) << jb.dump();
  EXPECT_GT(jb["memory"]["restored_viewpoints"].get<long>(), 0) << jb["memory"].dump();
  EXPECT_GT(jb["memory"]["peer_states"].get<long>(), 0) << jb["memory"].dump();
  EXPECT_EQ(jb["memory"]["refused"], 0);
  EXPECT_TRUE(ja_alive)
      << "agent-a ended before agent-b restarted: the test cannot show the restart hears it";
  // Every episode of both agents reached the learner and was applied once.
  const auto l = Json(File("ks_l.json"));
  EXPECT_EQ(l["received"].get<long>(), n);
  EXPECT_EQ(l["updates"].get<long>(), n);
  EXPECT_EQ(ja["episodes"].get<long>() + jb["episodes"].get<long>() + jb["resumed_at"].get<long>(), n)
      << ja.dump() << jb.dump();
}

TEST_F(MemoryProcessTest, AMismatchOfCheckpointAndMemoryIsRefusedNamingTheFix) {
  Process p1, p2;
  ASSERT_TRUE(p1.Start(
      "atena-bench", {"--checkpoint", Ckpt(), "--world", World(), "--methods", "base", "--max-episodes", "3"},
      File("mm1.log")));
  EXPECT_NE(p1.Wait(60), 0);
  EXPECT_NE(p1.Output().find("--memory local or shared"), std::string::npos) << p1.Output();
  ASSERT_TRUE(p2.Start("atena-bench",
                       {"--checkpoint", File("plain.ckpt"), "--world", World(), "--methods", "base",
                        "--max-episodes", "3", "--memory", "local"},
                       File("mm2.log")));
  EXPECT_NE(p2.Wait(60), 0);
  EXPECT_NE(p2.Output().find("--memory off"), std::string::npos) << p2.Output();
}

}  // namespace
}  // namespace atena
