// The distributed service end to end: atena-learner, atena-oracle and atena-agent as separate
// processes over Fast DDS (loopback profile), on a small generated world with an untrained policy.
//   - sync mode reproduces atena-bench's in-process run for the same seed, to the last digit;
//   - async mode loses no trajectory and never makes the agent wait;
//   - a late agent starts from the current weights; agents keep navigating while the learner is
//     down, and a restarted learner (--state) carries on from its version and takes the backlog;
//   - malformed samples from a test publisher are rejected and counted, never applied.
// Every test runs on its own DDS domain so that ctest can run them in parallel.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <tuple>

#include "common/checkpoint/checkpoint.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/dataset.h"
#include "common/nav/experiment.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;

class ServiceProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(World(), Ckpt());
  }
  static void TearDownTestSuite() { delete dir_; }

  static std::string World() { return dir_->file("world"); }
  static std::string Ckpt() { return dir_->file("policy.ckpt"); }
  static std::string File(const std::string& name) { return dir_->file(name); }
  // One state directory per domain (per test): journals and outboxes of one test never leak into
  // another; processes of one test (a restarted learner) share it on purpose.
  static std::vector<std::string> Env(int domain) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain),
            "ATENA_STATE_DIR=" + File("state-" + std::to_string(domain))};
  }
  // The hyperparameters of both sides of every comparison.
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
  static std::vector<std::string> AgentArgs(const std::string& id, int episodes, const std::string& summary) {
    return {"--checkpoint", Ckpt(),  "--world",        World(),
            "--id",         id,      "--max-episodes", std::to_string(episodes),
            "--summary",    summary, "--seed",         "3",
            "--log-level",  "warn"};
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ServiceProcessTest::dir_ = nullptr;

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Fast DDS names its shared-memory port segments after the domain's ports (7400 + 250·domain + …).
std::vector<std::string> ShmPortSegments(int domain) {
  std::vector<std::string> left;
  const int base = 7400 + 250 * domain;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    for (int p = base; p < base + 250; ++p)
      if (n.find("fastrtps_port" + std::to_string(p)) != std::string::npos) left.push_back(n);
  }
  return left;
}

TEST_F(ServiceProcessTest, SyncThreeProcessesReproduceTheInProcessBench) {
  const int domain = 150;
  Process learner, oracle, agent, bench;
  ASSERT_TRUE(
      learner.Start("atena-learner", LearnerArgs(File("sync_l.json")), File("sync_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("sync_o.json")), File("sync_o.log"), Env(domain)));
  ASSERT_TRUE(agent.Start("atena-agent", AgentArgs("agent-s", 50, File("sync_a.json")), File("sync_a.log"),
                          Env(domain)));
  ASSERT_EQ(agent.Wait(240), 0) << agent.Output();
  EXPECT_EQ(learner.Stop(), 0) << learner.Output();
  EXPECT_EQ(oracle.Stop(), 0) << oracle.Output();
  EXPECT_TRUE(ShmPortSegments(domain).empty()) << "shared-memory segments left after a clean exit";

  ASSERT_TRUE(
      bench.Start("atena-bench",
                  Concat({"--checkpoint", Ckpt(), "--world", World(), "--methods", "atena", "--seeds", "3",
                          "--max-episodes", "50", "--threads", "1", "--json", File("sync_b.json")},
                         MethodFlags()),
                  File("sync_b.log")));
  ASSERT_EQ(bench.Wait(240), 0) << bench.Output();

  const auto a = Json(File("sync_a.json")), l = Json(File("sync_l.json")), b = Json(File("sync_b.json"));
  const auto& run = b["runs"][0];
  ASSERT_EQ(a["episodes"], 50);
  for (const char* m : {"tl", "ne", "sr", "osr", "spl"})
    EXPECT_EQ(a["metrics"][m].get<double>(), run[m].get<double>()) << m;  // exact: same arithmetic
  EXPECT_EQ(l["updates"].get<int>(), run["updated"].get<int>());
  EXPECT_EQ(l["self_labeled"].get<int>(), run["self_labeled"].get<int>());
  EXPECT_DOUBLE_EQ(100.0 * l["human_requested"].get<double>() / 50, run["active_episodes_pct"].get<double>());
  EXPECT_EQ(l["human_answered"], l["human_requested"]);
  EXPECT_GT(l["human_requested"].get<int>(), 0);  // both routes were exercised
  EXPECT_GT(l["self_labeled"].get<int>(), 0);
  // The learner's version 0 is applied too: a new learner epoch always is (the agent follows it).
  EXPECT_EQ(a["weights_applied"].get<int>(), l["updates"].get<int>() + 1);
  EXPECT_EQ(a["sync_timeouts"], 0);
  EXPECT_EQ(a["final_version"].get<int>(), l["version"].get<int>());
}

TEST_F(ServiceProcessTest, AsyncLosesNothingAndNeverWaits) {
  const int domain = 151;
  Process learner, oracle, agent;
  ASSERT_TRUE(
      learner.Start("atena-learner", LearnerArgs(File("async_l.json")), File("async_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle",
                           Concat(OracleArgs(File("async_o.json")), {"--latency-mean", "0.05"}),
                           File("async_o.log"), Env(domain)));
  ASSERT_TRUE(agent.Start("atena-agent",
                          Concat(AgentArgs("agent-a", 50, File("async_a.json")), {"--mode", "async"}),
                          File("async_a.log"), Env(domain)));
  ASSERT_EQ(agent.Wait(240), 0) << agent.Output();
  std::this_thread::sleep_for(std::chrono::seconds(3));  // the last human labels (≤ 0.05 s mean latency)
  EXPECT_EQ(learner.Stop(), 0) << learner.Output();
  EXPECT_EQ(oracle.Stop(), 0);
  const auto a = Json(File("async_a.json")), l = Json(File("async_l.json"));
  EXPECT_EQ(a["episodes"], 50);
  EXPECT_EQ(a["wait_ms"]["max"].get<double>(), 0.0);
  EXPECT_EQ(a["publish_retries"], 0);
  EXPECT_EQ(a["backlog_left"], 0);
  EXPECT_EQ(a["unacknowledged"], false);
  EXPECT_EQ(l["received"], 50);  // every trajectory arrived
  EXPECT_EQ(l["decode_rejected"], 0);
  EXPECT_EQ(l["rejected"], 0);
  EXPECT_EQ(l["self_labeled"].get<int>() + l["human_answered"].get<int>() + l["timeouts_self"].get<int>(),
            50);
  EXPECT_EQ(l["pending_human"], 0);
}

TEST_F(ServiceProcessTest, LateAgentGetsCurrentWeightsAndARestartedLearnerCarriesOn) {
  const int domain = 152;
  const std::string state = File("restart_state.ckpt");
  Process l1, oracle;
  ASSERT_TRUE(l1.Start("atena-learner", Concat(LearnerArgs(File("r_l1.json")), {"--state", state}),
                       File("r_l1.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", OracleArgs(File("r_o.json")), File("r_o.log"), Env(domain)));
  {
    Process a;
    ASSERT_TRUE(
        a.Start("atena-agent", AgentArgs("agent-first", 20, File("r_a.json")), File("r_a.log"), Env(domain)));
    ASSERT_EQ(a.Wait(240), 0) << a.Output();
  }
  const int v1 = Json(File("r_a.json"))["final_version"].get<int>();
  ASSERT_GT(v1, 0);
  {
    Process late;
    ASSERT_TRUE(late.Start("atena-agent", AgentArgs("agent-late", 1, File("r_late.json")), File("r_late.log"),
                           Env(domain)));
    ASSERT_EQ(late.Wait(240), 0) << late.Output();
  }
  EXPECT_EQ(Json(File("r_late.json"))["initial_version"].get<int>(), v1);  // started from the current weights
  const int v2 = Json(File("r_late.json"))["final_version"].get<int>();
  ASSERT_EQ(l1.Stop(), 0) << l1.Output();
  ASSERT_TRUE(std::filesystem::exists(state));

  // No learner: an async agent keeps navigating; its trajectories wait in its backlog.
  Process offline;
  ASSERT_TRUE(offline.Start("atena-agent",
                            Concat(AgentArgs("agent-offline", 10, File("r_off.json")),
                                   {"--mode", "async", "--wait-learner", "0", "--drain-timeout", "60"}),
                            File("r_off.log"), Env(domain)));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  Process l2;
  ASSERT_TRUE(l2.Start("atena-learner", Concat(LearnerArgs(File("r_l2.json")), {"--state", state}),
                       File("r_l2.log"), Env(domain)));
  ASSERT_EQ(offline.Wait(120), 0) << offline.Output();
  const auto off = Json(File("r_off.json"));
  EXPECT_EQ(off["episodes"], 10);
  EXPECT_EQ(off["backlog_left"], 0);  // and the restarted learner took them
  EXPECT_EQ(off["initial_version"], 0);
  {
    Process next;
    ASSERT_TRUE(next.Start("atena-agent", AgentArgs("agent-next", 5, File("r_next.json")), File("r_next.log"),
                           Env(domain)));
    ASSERT_EQ(next.Wait(240), 0) << next.Output();
  }
  ASSERT_EQ(l2.Stop(), 0) << l2.Output();
  EXPECT_EQ(oracle.Stop(), 0);
  const auto next = Json(File("r_next.json")), l2s = Json(File("r_l2.json"));
  EXPECT_GE(next["initial_version"].get<int>(), v2);  // carried on from where the first learner stopped
  EXPECT_GT(next["final_version"].get<int>(), next["initial_version"].get<int>());
  // The durable learner's counters continue across its restart: the first learner's 21 episodes,
  // then the backlog of ten and the five new ones.
  EXPECT_EQ(l2s["received"], 21 + 15);
  EXPECT_GT(l2s["epoch"].get<uint64_t>(), Json(File("r_l1.json"))["epoch"].get<uint64_t>());
}

TEST_F(ServiceProcessTest, TwoLabelersNeverLabelAnEpisodeTwice) {
  const int domain = 154;
  Process learner, c1, c2, agent;
  ASSERT_TRUE(learner.Start("atena-learner", Concat(LearnerArgs(File("two_l.json")), {"--sampling", "all"}),
                            File("two_l.log"), Env(domain)));
  // Two scripted consoles on the same requests, with different delays: both try to answer each.
  for (auto [p, id, latency] : {std::tuple{&c1, "console-1", "0.02"}, std::tuple{&c2, "console-2", "0.03"}})
    ASSERT_TRUE(p->Start("atena-console",
                         {"--scripted", "--world", World(), "--id", id, "--latency-mean", latency,
                          "--journal", File(std::string(id) + ".journal"), "--log-level", "warn"},
                         File(std::string(id) + ".log"), Env(domain)));
  ASSERT_TRUE(agent.Start("atena-agent",
                          Concat(AgentArgs("agent-two", 20, File("two_a.json")), {"--mode", "async"}),
                          File("two_a.log"), Env(domain)));
  ASSERT_EQ(agent.Wait(240), 0) << agent.Output();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  EXPECT_EQ(learner.Stop(), 0);
  EXPECT_EQ(c1.Stop(), 0);
  EXPECT_EQ(c2.Stop(), 0);
  const auto l = Json(File("two_l.json"));
  EXPECT_EQ(l["human_requested"], 20);
  EXPECT_EQ(l["human_answered"], 20);  // each episode's update applied once, from the first label
  EXPECT_EQ(l["updates"], 20);
  EXPECT_EQ(l["pending_human"], 0);
  // Every decision the two consoles made was either the first for its episode (applied) or reached
  // the learner and was answered as a duplicate / unknown (resends of unconfirmed decisions add to
  // those counts, never to the updates).
  auto answered = [](const std::string& out) {
    const size_t at = out.find(" answered");
    const size_t start = out.rfind(' ', at - 1);
    return at == std::string::npos ? -1 : std::stoi(out.substr(start + 1, at - start - 1));
  };
  const int sent = answered(c1.Output()) + answered(c2.Output());
  EXPECT_GE(sent, 20) << c1.Output() << c2.Output();
  EXPECT_GE(l["duplicate_labels"].get<int>() + l["labels_unmatched"].get<int>(), sent - 20)
      << c1.Output() << c2.Output();
}

// A test publisher writes wire samples directly (what a buggy or hostile peer could send).
class RawTrajectoryWriter {
 public:
  explicit RawTrajectoryWriter(dds::Node* node) : node_(node) {
    auto topic = node->GetTopic("atena/trajectory", std::make_unique<wire::TrajectoryPubSubType>());
    EXPECT_TRUE(topic.ok());
    writer_ = node->publisher()->create_datawriter_with_profile(*topic, "atena_trajectory_writer");
  }
  ~RawTrajectoryWriter() {
    if (writer_) node_->publisher()->delete_datawriter(writer_);
  }
  bool Write(wire::Trajectory& t) {
    return writer_->write(&t, eprosima::fastrtps::rtps::InstanceHandle_t()) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  int matched() {
    eprosima::fastdds::dds::PublicationMatchedStatus s;
    writer_->get_publication_matched_status(s);
    return s.current_count;
  }

 private:
  dds::Node* node_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

TEST_F(ServiceProcessTest, MalformedSamplesAreRejectedAndCounted) {
  const int domain = 153;
  Process learner;
  ASSERT_TRUE(
      learner.Start("atena-learner", LearnerArgs(File("bad_l.json")), File("bad_l.log"), Env(domain)));

  // One real trajectory, navigated in-process with the same checkpoint and world.
  auto loaded = LoadCheckpoint(Ckpt());
  ASSERT_TRUE(loaded.ok());
  auto ds = LoadDataset(WorldSpec(World(), Task::kR2R, {"val_unseen"}));
  ASSERT_TRUE(ds.ok());
  ObservationEncoder enc(ds->objects_or_null(), loaded->meta.visual_dim);
  NavContext ctx{&enc, &loaded->tokenizer};
  AgentCore core(*loaded->policy, ctx, &ds->graphs);
  const Episode& ep = ds->split("val_unseen")->episodes[0];
  auto traj = core.Navigate(ep);
  ASSERT_TRUE(traj.ok());
  TrajectoryMsg msg;
  msg.agent_id = "injector";
  msg.model_id = kSharedModelId;
  msg.dataset = Task::kR2R;
  msg.traj = *traj;
  for (int v : traj->path) msg.path_ids.push_back(ds->graphs.find(ep.scan)->id(v));
  wire::Trajectory good;
  dds::ToWire(msg, &good);

  dds::NodeOptions no;
  no.domain_id = domain;
  auto node = dds::Node::Create(no);
  ASSERT_TRUE(node.ok()) << node.message();
  {
    RawTrajectoryWriter w(node->get());
    for (int i = 0; i < 500 && w.matched() == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_GT(w.matched(), 0);
    uint64_t uid = 1;
    auto send = [&](wire::Trajectory t) {
      t.episode_uid(uid++);
      ASSERT_TRUE(w.Write(t));
    };
    wire::Trajectory t = good;  // unknown schema version
    t.schema_version(99);
    send(t);
    t = good;  // features are not K×F
    t.steps()[0].features().pop_back();
    send(t);
    t = good;  // a NaN in the state
    t.steps()[0].state()[0] = std::numeric_limits<float>::quiet_NaN();
    send(t);
    t = good;  // action out of range
    t.steps()[0].action(static_cast<int32_t>(t.steps()[0].num_candidates()));
    send(t);
    t = good;  // token outside the learner's vocabulary (decodes, fails the model check)
    t.tokens()[0] = 1 << 20;
    send(t);
    t = good;  // feature width the model does not have
    for (auto& s : t.steps()) {
      s.feature_dim(s.feature_dim() + 1);
      s.features().resize(s.num_candidates() * s.feature_dim(), 0.0f);
    }
    send(t);
    send(good);
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  ASSERT_EQ(learner.Stop(), 0) << learner.Output();
  const auto l = Json(File("bad_l.json"));
  EXPECT_EQ(l["decode_rejected"], 4) << learner.Output();
  EXPECT_EQ(l["rejected"], 2) << learner.Output();
  EXPECT_EQ(l["received"], 3);
  EXPECT_EQ(l["self_labeled"].get<int>() + l["human_requested"].get<int>(), 1);  // only the good one routed
  const std::string log = learner.Output();
  EXPECT_NE(log.find("unknown schema version 99"), std::string::npos) << log;
  EXPECT_NE(log.find("outside the vocabulary"), std::string::npos) << log;
}

}  // namespace
}  // namespace atena
