// The image-feature path end to end with the real binaries, on a small generated world and its
// synthetic features (features/views.h5), in both file formats:
//   - atena-pretrain --features trains an image checkpoint, and records its input; from the TSV
//     it writes the same checkpoint, byte for byte;
//   - a sync run of atena-learner, atena-oracle and atena-agent --features reproduces atena-bench's
//     in-process run to the last digit, from the HDF5 file and from the same values as R2R TSV;
//   - the agent killed (-9) mid-run and restarted with --resume ends where the uninterrupted run
//     ends: the same predictions, each episode updated exactly once;
//   - the wrong pairings are refused before any work, naming what is missing.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/app/exit_codes.h"
#include "common/checkpoint/checkpoint.h"
#include "common/core/json_file.h"
#include "common/data/view_features.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;

constexpr int kEpisodes = 30;

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class ImageProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    ASSERT_TRUE(testing::WriteGeneratedWorld(World()).ok());
    testing::WriteCheckpoint(World(), File("objects.ckpt"));
    // The same values as R2R's TSV layout.
    auto h5 = ViewFeatures::Open(H5());
    ASSERT_TRUE(h5.ok()) << h5.message();
    std::vector<ViewFeatureRecord> recs;
    std::ifstream scans(World() + "/connectivity/scans.txt");
    for (std::string scan; std::getline(scans, scan);) {
      auto conn = ReadJsonFile(World() + "/connectivity/" + scan + "_connectivity.json");
      ASSERT_TRUE(conn.ok());
      for (const auto& vp : *conn) {
        if (!vp["included"].get<bool>()) continue;
        ViewFeatureRecord r{scan, vp["image_id"].get<std::string>(), {}};
        ASSERT_TRUE((*h5)->Read(r.scan, r.viewpoint, &r.values).ok());
        recs.push_back(std::move(r));
      }
    }
    ASSERT_EQ(recs.size(), (*h5)->size());
    ASSERT_TRUE(WriteViewFeaturesTsv(Tsv(), recs, (*h5)->dim()).ok());
    // One epoch of pre-training through the tool: an untrained-enough policy whose checkpoint
    // says it reads images.
    Process pre;
    ASSERT_TRUE(pre.Start("atena-pretrain",
                          {"--world", World(), "--features", H5(), "--epochs", "1", "--dim", "32", "--heads",
                           "2", "--ffn", "64", "--threads", "2", "--out", Ckpt()},
                          File("pretrain.log")));
    ASSERT_EQ(pre.Wait(300), 0) << pre.Output();
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& f) { return dir_->file(f); }
  static std::string World() { return File("world"); }
  static std::string H5() { return World() + "/features/views.h5"; }
  static std::string Tsv() { return File("views.tsv"); }
  static std::string Ckpt() { return File("image.ckpt"); }
  static std::vector<std::string> Env(int domain) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain),
            "ATENA_STATE_DIR=" + File("state-" + std::to_string(domain))};
  }
  static std::vector<std::string> MethodFlags() {
    return {"--delta", "0.9",        "--lambda", "0.75",      "--gamma",
            "0.1",     "--lr-human", "1e-3",     "--lr-self", "1e-4"};
  }
  static std::vector<std::string> AgentArgs(int domain, const std::string& features) {
    return {"--checkpoint",
            Ckpt(),
            "--world",
            World(),
            "--features",
            features,
            "--id",
            "agent-i",
            "--max-episodes",
            std::to_string(kEpisodes),
            "--seed",
            "3",
            "--resume",
            "--sync-timeout",
            "30",
            "--predictions",
            File("preds-" + std::to_string(domain) + ".json"),
            "--summary",
            File("agent-" + std::to_string(domain) + ".json"),
            "--log-level",
            "warn"};
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }

  struct RunResult {
    nlohmann::json agent, learner;
    std::string predictions;
    int agent_starts = 0;
  };
  // A sync run on `domain`; with `kill_after` > 0 the agent is killed -9 once that many episodes
  // are durable in its outbox and started again with the same command.
  static RunResult SyncRun(int domain, const std::string& features, long kill_after) {
    Process learner, oracle;
    std::vector<std::string> la{"--checkpoint", Ckpt(),
                                "--summary",    File("learner-" + std::to_string(domain) + ".json"),
                                "--log-level",  "warn"};
    for (const auto& f : MethodFlags()) la.push_back(f);
    EXPECT_TRUE(learner.Start("atena-learner", la, File("l" + std::to_string(domain) + ".log"), Env(domain)));
    EXPECT_TRUE(oracle.Start("atena-oracle",
                             {"--world", World(), "--summary", File("o" + std::to_string(domain) + ".json"),
                              "--log-level", "warn"},
                             File("o" + std::to_string(domain) + ".log"), Env(domain)));
    RunResult r;
    auto agent = std::make_unique<Process>();
    const std::string outbox = File("state-" + std::to_string(domain) + "/agent-agent-i/predictions.jsonl");
    EXPECT_TRUE(agent->Start("atena-agent", AgentArgs(domain, features),
                             File("a" + std::to_string(domain) + ".log"), Env(domain)));
    r.agent_starts = 1;
    if (kill_after > 0) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(200);
      for (;;) {
        const std::string s = ReadAll(outbox);
        if (std::count(s.begin(), s.end(), '\n') >= kill_after) break;
        if (std::chrono::steady_clock::now() > give_up) {
          ADD_FAILURE() << "the agent never reached episode " << kill_after << "\n" << agent->Output();
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      agent->Signal(SIGKILL);
      EXPECT_EQ(agent->Wait(10), 128 + SIGKILL);
      agent = std::make_unique<Process>();
      EXPECT_TRUE(agent->Start("atena-agent", AgentArgs(domain, features),
                               File("a" + std::to_string(domain) + ".2.log"), Env(domain)));
      r.agent_starts = 2;
    }
    EXPECT_EQ(agent->Wait(240), 0) << agent->Output();
    EXPECT_EQ(learner.Stop(), 0) << learner.Output();
    EXPECT_EQ(oracle.Stop(), 0) << oracle.Output();
    r.agent = Json(File("agent-" + std::to_string(domain) + ".json"));
    r.learner = Json(File("learner-" + std::to_string(domain) + ".json"));
    r.predictions = ReadAll(File("preds-" + std::to_string(domain) + ".json"));
    return r;
  }
  static nlohmann::json Bench(const std::string& features, const std::string& name) {
    Process bench;
    std::vector<std::string> a{"--checkpoint", Ckpt(),   "--world",        World(),
                               "--features",   features, "--methods",      "atena",
                               "--seeds",      "3",      "--max-episodes", std::to_string(kEpisodes),
                               "--threads",    "1",      "--json",         File(name + ".json")};
    for (const auto& f : MethodFlags()) a.push_back(f);
    EXPECT_TRUE(bench.Start("atena-bench", a, File(name + ".log")));
    EXPECT_EQ(bench.Wait(240), 0) << bench.Output();
    return Json(File(name + ".json"))["runs"][0];
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ImageProcessTest::dir_ = nullptr;

TEST_F(ImageProcessTest, PretrainingRecordsTheImageInput) {
  auto loaded = LoadCheckpoint(Ckpt());
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(loaded->meta.input, CandidateInput::kImage);
  EXPECT_EQ(loaded->meta.image_dim, world::WorldOptions{}.feature_dim);
  EXPECT_EQ(loaded->policy->config().candidate_dim, loaded->meta.image_dim + 7);
}

// Pre-training is deterministic for a seed and thread count, and the two files hold the same
// values: the TSV-trained checkpoint is the HDF5-trained one, byte for byte.
TEST_F(ImageProcessTest, PretrainingFromTheTsvGivesTheSameCheckpoint) {
  Process pre;
  ASSERT_TRUE(pre.Start("atena-pretrain",
                        {"--world", World(), "--features", Tsv(), "--epochs", "1", "--dim", "32", "--heads",
                         "2", "--ffn", "64", "--threads", "2", "--out", File("image_tsv.ckpt")},
                        File("pretrain_tsv.log")));
  ASSERT_EQ(pre.Wait(300), 0) << pre.Output();
  const std::string a = ReadAll(Ckpt()), b = ReadAll(File("image_tsv.ckpt"));
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "the checkpoints differ (" << a.size() << " and " << b.size() << " bytes)";
}

TEST_F(ImageProcessTest, DistributedRunMatchesTheBenchInBothFormatsAndSurvivesAKilledAgent) {
  const nlohmann::json h5 = Bench(H5(), "bench_h5"), tsv = Bench(Tsv(), "bench_tsv");
  for (const char* m : {"tl", "ne", "sr", "osr", "spl", "updated", "self_labeled"})
    EXPECT_EQ(h5[m], tsv[m]) << m << ": the two formats hold the same values";
  const RunResult clean = SyncRun(225, H5(), 0);
  ASSERT_EQ(clean.agent.value("episodes", 0), kEpisodes);
  for (const char* m : {"tl", "ne", "sr", "osr", "spl"})
    EXPECT_EQ(clean.agent["metrics"][m].get<double>(), h5[m].get<double>()) << m;
  EXPECT_EQ(clean.learner["updates"].get<int>(), h5["updated"].get<int>());
  EXPECT_GT(clean.learner["updates"].get<int>(), 0);
  EXPECT_EQ(clean.agent["sync_timeouts"], 0);

  const RunResult killed = SyncRun(226, Tsv(), 12);
  ASSERT_EQ(killed.agent_starts, 2);
  EXPECT_FALSE(clean.predictions.empty());
  EXPECT_EQ(killed.predictions, clean.predictions) << "lost or changed episodes after kill -9 and --resume";
  for (const char* k : {"received", "updates", "self_labeled", "human_requested", "version"})
    EXPECT_EQ(killed.learner.value(k, -1L), clean.learner.value(k, -2L))
        << k << ": something done twice or lost";
  EXPECT_EQ(killed.learner.value("received", 0L), kEpisodes);
}

// REVERIE with image features: navigation reads the views, grounding still the BBox objects.
TEST_F(ImageProcessTest, ReverieImageCheckpointNavigatesAndGrounds) {
  Process pre;
  ASSERT_TRUE(
      pre.Start("atena-pretrain",
                {"--world", World(), "--task", "reverie", "--features", H5(), "--epochs", "1", "--dim", "32",
                 "--heads", "2", "--ffn", "64", "--threads", "2", "--out", File("reverie_image.ckpt")},
                File("pretrain_reverie.log")));
  ASSERT_EQ(pre.Wait(300), 0) << pre.Output();
  auto loaded = LoadCheckpoint(File("reverie_image.ckpt"));
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(loaded->meta.input, CandidateInput::kImage);
  EXPECT_GT(loaded->policy->config().object_dim, 0) << "the grounding head reads objects";
  Process bench;
  ASSERT_TRUE(bench.Start(
      "atena-bench",
      {"--checkpoint", File("reverie_image.ckpt"), "--world", World(), "--task", "reverie", "--features",
       H5(), "--methods", "base", "--seeds", "1", "--threads", "1", "--json", File("bench_reverie.json")},
      File("bench_reverie.log")));
  ASSERT_EQ(bench.Wait(240), 0) << bench.Output();
  const auto run = Json(File("bench_reverie.json"))["runs"][0];
  EXPECT_TRUE(run.contains("rgs")) << run.dump();
}

TEST_F(ImageProcessTest, WrongPairingsAreRefusedBeforeAnyWork) {
  struct Case {
    std::string bin;
    std::vector<std::string> args;
    std::string want;
  };
  const std::vector<Case> cases = {
      {"atena-agent",
       {"--checkpoint", Ckpt(), "--world", World(), "--max-episodes", "1"},
       "was trained on image features"},
      {"atena-bench",
       {"--checkpoint", File("objects.ckpt"), "--world", World(), "--features", H5()},
       "was trained on object bags"},
      {"atena-bench",
       {"--checkpoint", Ckpt(), "--world", World(), "--features", File("absent.h5")},
       "absent.h5"},
      {"atena-pretrain", {"--world", World(), "--input", "image", "--out", File("x.ckpt")}, "--features"},
      {"atena-pretrain",
       {"--world", World(), "--input", "pixels", "--features", H5(), "--out", File("x.ckpt")},
       "--input 'pixels'"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    Process p;
    ASSERT_TRUE(p.Start(cases[i].bin, cases[i].args, File("refuse" + std::to_string(i) + ".log"), Env(227)));
    const int rc = p.Wait(60);
    EXPECT_NE(rc, 0) << cases[i].bin;
    EXPECT_NE(rc, -1) << cases[i].bin << " did not stop";
    EXPECT_TRUE(Contains(p.Output(), cases[i].want)) << cases[i].bin << ": " << p.Output();
  }
}

}  // namespace
}  // namespace atena
