// atena-bench end to end on a small generated world and an untrained checkpoint: atena+'s recipe
// reaches only atena+ rows, --ablations undoes one safeguard per row, --passes reports every
// pass, the human-time columns, --plots writes PNG charts with their data (when gnuplot is
// installed), and bad values are refused naming the flag or field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/app/exit_codes.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

bool GnuplotOnPath() {
  std::stringstream dirs(std::getenv("PATH") ? std::getenv("PATH") : "");
  for (std::string d; std::getline(dirs, d, ':');)
    if (!d.empty() && ::access((d + "/gnuplot").c_str(), X_OK) == 0) return true;
  return false;
}

class BenchCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(dir_->file("world"), dir_->file("policy.ckpt"));
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& name) { return dir_->file(name); }

  // atena-bench on 8 episodes, one seed, one thread, plus `args`.
  int Run(const std::vector<std::string>& args, std::string* output = nullptr) {
    std::vector<std::string> a{"--checkpoint",   File("policy.ckpt"),
                               "--world",        File("world"),
                               "--seeds",        "1",
                               "--threads",      "1",
                               "--max-episodes", "8"};
    a.insert(a.end(), args.begin(), args.end());
    testing::Process p;
    const std::string log = File("run" + std::to_string(runs_++) + ".log");
    EXPECT_TRUE(p.Start("atena-bench", a, log, {"ATENA_STATE_DIR=" + File("state")}));
    const int code = p.Wait(300);
    if (output) *output = p.Output();
    return code;
  }
  static json Read(const std::string& path) {
    std::ifstream in(path);
    return json::parse(in);
  }
  static const json* RunOf(const json& j, const std::string& label) {
    for (const auto& r : j["runs"])
      if (r["label"] == label) return &r;
    return nullptr;
  }
  static testing::TempDir* dir_;
  int runs_ = 0;
};
testing::TempDir* BenchCliTest::dir_ = nullptr;

TEST_F(BenchCliTest, TheRecipeReachesOnlyAtenaPlusRowsAndAblationsUndoOneSafeguardEach) {
  std::string out;
  ASSERT_EQ(Run({"--methods", "base,atena,atena+", "--ablations", "--json", File("recipe.json")}, &out),
            app::kExitOk)
      << out;
  const json j = Read(File("recipe.json"));
  const json* atena = RunOf(j, "atena");
  const json* plus = RunOf(j, "atena+");
  ASSERT_TRUE(atena && plus);
  for (const json* r : {atena, RunOf(j, "base")}) {
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)["self_margin"], 0.0);
    EXPECT_EQ((*r)["anchor"], 0.0);
    EXPECT_EQ((*r)["failure_lr_scale"], 1.0);
    EXPECT_EQ((*r)["guard_window"], 0);
    EXPECT_EQ((*r)["sampling"], "uncertainty");
  }
  EXPECT_EQ((*plus)["self_margin"], 0.2);
  EXPECT_EQ((*plus)["anchor"], 0.01);
  EXPECT_EQ((*plus)["failure_lr_scale"], 0.5);
  EXPECT_EQ((*plus)["guard_window"], 50);
  EXPECT_EQ((*plus)["sampling"], "budget");
  EXPECT_EQ((*plus)["human_budget"], 0.3);
  // Each ablation row is atena+ with exactly one safeguard back at atena's value.
  const std::vector<std::pair<std::string, std::string>> undone = {{"-margin", "self_margin"},
                                                                   {"-anchor", "anchor"},
                                                                   {"-failure", "failure_lr_scale"},
                                                                   {"-guard", "guard_window"},
                                                                   {"-budget", "sampling"}};
  for (const auto& [name, field] : undone) {
    const json* r = RunOf(j, "atena+ " + name);
    ASSERT_TRUE(r) << name;
    EXPECT_EQ((*r)["ablation"], name);
    for (const char* f : {"self_margin", "anchor", "failure_lr_scale", "guard_window", "sampling"})
      EXPECT_EQ((*r)[f], f == field ? (*atena)[f] : (*plus)[f]) << name << " " << f;
  }
  EXPECT_EQ(RunOf(j, "atena+ -head"), nullptr);  // no trained head in use: nothing to undo
  EXPECT_TRUE(Contains(out, "no -head")) << out;
  EXPECT_EQ(j["runs"].size(), 3u + undone.size());

  // A safeguard the user set stays the user's; its ablation row goes back to atena's value.
  ASSERT_EQ(
      Run({"--methods", "atena,atena+", "--anchor", "0.05", "--ablations", "--json", File("own.json")}, &out),
      app::kExitOk)
      << out;
  const json k = Read(File("own.json"));
  EXPECT_EQ((*RunOf(k, "atena+"))["anchor"], 0.05);
  EXPECT_EQ((*RunOf(k, "atena"))["anchor"], 0.05);  // the flag is atena's option too
  EXPECT_EQ((*RunOf(k, "atena+"))["self_margin"], 0.2);
  EXPECT_EQ((*RunOf(k, "atena+ -anchor"))["anchor"], 0.0);
}

TEST_F(BenchCliTest, PassesAndHumanTimeAreReportedPerRunAndPerPass) {
  std::string out;
  ASSERT_EQ(Run({"--methods", "base,atena", "--passes", "2", "--latency-mean", "5", "--json", File("p.json"),
                 "--csv", File("p.csv")},
                &out),
            app::kExitOk)
      << out;
  for (const char* col : {"steps/ep", "rollbacks", "human_min", "self_used%", "tl", "SR per pass", "pass 2"})
    EXPECT_TRUE(Contains(out, col)) << col << "\n" << out;
  const json j = Read(File("p.json"));
  EXPECT_EQ(j["passes"], 2);
  const json* a = RunOf(j, "atena");
  ASSERT_TRUE(a);
  EXPECT_EQ((*a)["episodes"], 16);
  ASSERT_EQ((*a)["per_pass"].size(), 2u);
  double seconds = 0;
  int human = 0;
  for (const auto& p : (*a)["per_pass"]) {
    EXPECT_EQ(p["episodes"], 8);
    for (const char* m : {"sr", "spl", "tl", "ne", "steps_per_episode", "rollbacks"})
      EXPECT_TRUE(p.contains(m)) << m;
    seconds += p["person_seconds"].get<double>();
    human += p["human_episodes"].get<int>();
  }
  ASSERT_GT(human, 0);
  EXPECT_NEAR((*a)["person_seconds"].get<double>(), seconds, 1e-9 * seconds);
  EXPECT_NEAR((*a)["human_min"].get<double>(), seconds / 60, 1e-9 * seconds);
  EXPECT_NEAR((*a)["labels_per_person_hour"].get<double>(), 3600.0 * human / seconds, 1e-6);
  EXPECT_EQ((*a)["success"].get<std::string>().size(), 16u);
  const json* b = RunOf(j, "base");
  ASSERT_TRUE(b);
  EXPECT_EQ((*b)["person_seconds"], 0.0);
  EXPECT_TRUE((*b)["labels_per_person_hour"].is_null());  // no labels, no rate
  EXPECT_TRUE((*b)["self_acc_routed"].is_null());
  EXPECT_EQ(j["summary"][0]["per_pass"].size(), 2u);
  std::ifstream csv(File("p.csv"));
  std::string head;
  std::getline(csv, head);
  for (const char* c :
       {"steps_per_episode", "rollbacks", "human_min", "labels_per_person_hour", "p2_sr", "p1_tl"})
    EXPECT_TRUE(Contains(head, c)) << c << ": " << head;
}

TEST_F(BenchCliTest, PlotsAreNonEmptyPngsWithTheirDataBeside) {
  if (!GnuplotOnPath()) GTEST_SKIP() << "gnuplot is not installed (Debian package gnuplot-nox)";
  const std::string dir = File("plots");
  std::string out;
  ASSERT_EQ(
      Run({"--methods", "base,atena", "--passes", "2", "--sweep-budget", "0.2,0.6", "--plots", dir}, &out),
      app::kExitOk)
      << out;
  ASSERT_EQ(Run({"--methods", "atena", "--sweep-lambda", "0.25,0.75", "--plots", dir + "/lambda"}, &out),
            app::kExitOk)
      << out;
  for (const std::string& name :
       {std::string("running_sr"), std::string("sweep_budget"), std::string("per_pass"),
        std::string("reliability"), std::string("lambda/running_sr"), std::string("lambda/sweep_lambda"),
        std::string("lambda/reliability")}) {
    const fs::path png = dir + "/" + name + ".png";
    ASSERT_TRUE(fs::exists(png)) << png << "\n" << out;
    EXPECT_GT(fs::file_size(png), 1000u) << png;
    std::ifstream in(png, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
    const fs::path dat = dir + "/" + name + ".dat";
    ASSERT_TRUE(fs::exists(dat)) << dat;
    EXPECT_GT(fs::file_size(dat), 0u) << dat;
  }
  EXPECT_TRUE(fs::exists(dir + "/plots.gp"));
  EXPECT_FALSE(fs::exists(dir + "/sweep_lambda.png"));     // only the sweeps that ran
  EXPECT_FALSE(fs::exists(dir + "/lambda/per_pass.png"));  // one pass: no per-pass chart
}

TEST_F(BenchCliTest, AMissingGnuplotIsARuntimeErrorNamingThePackageBeforeAnyRun) {
  std::string out;
  EXPECT_EQ(Run({"--methods", "base", "--plots", File("np"), "--gnuplot", File("no/such/gnuplot")}, &out),
            app::kExitRuntime);
  EXPECT_TRUE(Contains(out, "gnuplot-nox")) << out;
  EXPECT_FALSE(fs::exists(File("np")));  // stopped before anything was run or written
  EXPECT_EQ(Run({"--methods", "base", "--plots", File("np"), "--gnuplot", "atena-no-such-gnuplot"}, &out),
            app::kExitRuntime);
  EXPECT_TRUE(Contains(out, "not on PATH")) << out;
}

TEST_F(BenchCliTest, BadValuesAreRefusedNamingTheFlagOrField) {
  const std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>> cases = {
      {{"--passes", "0"}, {"passes"}},
      {{"--passes", "x"}, {"--passes"}},
      {{"--sweep-budget", "0.3,1.5"}, {"sweep_budget"}},
      {{"--plot-window", "-1"}, {"plot_window"}},
      {{"--gnuplot", ""}, {"gnuplot"}},
      {{"--methods", "atena", "--ablations"}, {"--ablations", "atena+"}},
      {{"--sweep-budget", "0.3", "--sweep-lambda", "0.5"}, {"--sweep-lambda", "--sweep-budget"}},
      {{"--sweep-delta", "0.3", "--sweep-lambda", "0.5"}, {"--sweep-lambda", "--sweep-delta"}},
  };
  for (const auto& [args, words] : cases) {
    std::string out;
    EXPECT_EQ(Run(args, &out), app::kExitUsage) << args[0] << "\n" << out;
    for (const auto& w : words) EXPECT_TRUE(Contains(out, w)) << args[0] << ": no '" << w << "' in\n" << out;
  }
}

}  // namespace
}  // namespace atena
