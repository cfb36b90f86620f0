// atena-eval end to end: small connectivity / episode / prediction / bbox files in a temp dir,
// exit codes (0 scored, 1 bad data, 2 bad usage), the JSON printed, and the messages on stderr.
// With the real data present, also one full R2R val_seen run through the binary.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code = -1;
  std::string out;
  std::string err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void Write(const fs::path& p, const nlohmann::json& j) { std::ofstream(p) << j.dump(); }

std::set<std::string> Keys(const nlohmann::json& j) {
  std::set<std::string> k;
  for (const auto& [key, v] : j.items()) k.insert(key);
  return k;
}

const std::set<std::string> kR2RKeys = {"tl", "ne", "sr", "osr", "spl", "ndtw", "sdtw", "cls", "count"};
const std::set<std::string> kReverieKeys = {"tl", "sr", "osr", "spl", "rgs", "rgspl", "count"};

class EvalCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("atena_eval_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "conn");
    fs::create_directories(dir_ / "bbox");
    WriteConnectivity();
    Write(dir_ / "r2r.json", nlohmann::json::parse(R"([
      {"scan": "line", "path_id": 7, "path": ["A", "B", "C", "D"], "heading": 0.0, "distance": 6.0,
       "instructions": ["go to D", "walk to D"]}])"));
    Write(dir_ / "reverie.json", nlohmann::json::parse(R"([
      {"scan": "line", "path_id": 3, "objId": 42, "path": ["A", "B", "C", "D"], "heading": 0.0,
       "instructions": ["find the lamp"]}])"));
    // Object 42 is seen from D and F.
    for (const char* vp : {"D", "F"})
      Write(dir_ / "bbox" / (std::string("line_") + vp + ".json"),
            {{vp, {{"42", {{"name", "lamp"}, {"visible_pos", {3}}, {"bbox2d", {{1, 2, 3, 4}}}}}}}});
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Scan "line": A - B - C - D - E 2 m apart on x, F 3 m off C, plus X (not included).
  void WriteConnectivity() {
    struct Vp {
      const char* id;
      double x, y;
      bool included;
    };
    const std::vector<Vp> vps = {{"A", 0, 0, true}, {"B", 2, 0, true}, {"C", 4, 0, true}, {"D", 6, 0, true},
                                 {"E", 8, 0, true}, {"F", 4, 3, true}, {"X", 9, 9, false}};
    const std::set<std::pair<int, int>> edges = {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {2, 5}};
    nlohmann::json arr = nlohmann::json::array();
    for (int i = 0; i < static_cast<int>(vps.size()); ++i) {
      std::vector<bool> un(vps.size(), false);
      for (int k = 0; k < static_cast<int>(vps.size()); ++k)
        un[k] = edges.count({std::min(i, k), std::max(i, k)}) > 0;
      const std::vector<double> pose = {1, 0, 0, vps[i].x, 0, 1, 0, vps[i].y, 0, 0, 1, 1.5, 0, 0, 0, 1};
      arr.push_back({{"image_id", vps[i].id},
                     {"pose", pose},
                     {"included", vps[i].included},
                     {"visible", un},
                     {"unobstructed", un},
                     {"height", 1.5}});
    }
    Write(dir_ / "conn" / "line_connectivity.json", arr);
    std::ofstream(dir_ / "conn" / "scans.txt") << "line\n";
  }

  fs::path Predictions(const nlohmann::json& preds) {
    const fs::path p = dir_ / ("preds_" + std::to_string(n_preds_++) + ".json");
    Write(p, preds);
    return p;
  }

  CliRun Eval(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd =
        std::string(ATENA_BIN_DIR) + "/atena-eval " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  std::string R2RArgs(const fs::path& preds) {
    return "--connectivity " + (dir_ / "conn").string() + " --episodes " + (dir_ / "r2r.json").string() +
           " --predictions " + preds.string();
  }
  std::string ReverieArgs(const fs::path& preds) {
    return "--connectivity " + (dir_ / "conn").string() + " --episodes " + (dir_ / "reverie.json").string() +
           " --predictions " + preds.string() + " --task reverie";
  }

  fs::path dir_;
  int n_preds_ = 0;
};

TEST_F(EvalCliTest, R2RPrintsOneJsonObject) {
  const auto preds = Predictions(nlohmann::json::parse(R"([
    {"instr_id": "7_0", "trajectory": [["A", 0, 0], ["B", 0, 0], ["C", 0, 0], ["D", 0, 0]]},
    {"instr_id": "7_1", "trajectory": [["A", 0, 0]]}])"));
  const CliRun r = Eval(R2RArgs(preds));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(Keys(j), kR2RKeys);
  EXPECT_EQ(j["count"], 2);
  EXPECT_DOUBLE_EQ(j["sr"].get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(j["tl"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(j["ne"].get<double>(), 3.0);
}

TEST_F(EvalCliTest, PerEpisodeAddsEpisodes) {
  const auto preds = Predictions(nlohmann::json::parse(R"([
    {"instr_id": "7_1", "trajectory": [["A", 0, 0], ["B", 0, 0], ["C", 0, 0], ["F", 0, 0]]}])"));
  const CliRun r = Eval(R2RArgs(preds) + " --per-episode");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  auto keys = kR2RKeys;
  keys.insert("episodes");
  EXPECT_EQ(Keys(j), keys);
  ASSERT_EQ(j["episodes"].size(), 1u);
  const auto& e = j["episodes"][0];
  EXPECT_EQ(e["instr_id"], "7_1");
  EXPECT_DOUBLE_EQ(e["tl"].get<double>(), 7.0);
  EXPECT_DOUBLE_EQ(e["ne"].get<double>(), 5.0);
  EXPECT_EQ(e["sr"].get<double>(), 0.0);
  EXPECT_EQ(e["osr"].get<double>(), 1.0);  // C is 2 m from D
}

TEST_F(EvalCliTest, ReverieWithBboxDirectory) {
  const auto preds = Predictions(nlohmann::json::parse(R"([
    {"instr_id": "3_42_0", "trajectory": [["A", 0, 0], ["B", 0, 0], ["C", 0, 0], ["F", 0, 0]],
     "predObjId": 42}])"));
  const CliRun r = Eval(ReverieArgs(preds) + " --bbox " + (dir_ / "bbox").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(Keys(j), kReverieKeys);
  EXPECT_DOUBLE_EQ(j["sr"].get<double>(), 100.0);
  EXPECT_DOUBLE_EQ(j["rgs"].get<double>(), 100.0);
  EXPECT_NEAR(j["spl"].get<double>(), 100.0 * 6 / 7, 1e-9);
  EXPECT_NEAR(j["rgspl"].get<double>(), 100.0 * 6 / 7, 1e-9);
}

TEST_F(EvalCliTest, ReverieWithoutBboxIsUsageError) {
  const auto preds =
      Predictions(nlohmann::json::parse(R"([{"instr_id": "3_42_0", "trajectory": [["A", 0, 0]]}])"));
  const CliRun r = Eval(ReverieArgs(preds));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--bbox"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST_F(EvalCliTest, UsageErrorsExitTwo) {
  const auto preds =
      Predictions(nlohmann::json::parse(R"([{"instr_id": "7_0", "trajectory": [["A", 0, 0]]}])"));
  EXPECT_EQ(Eval("--episodes " + (dir_ / "r2r.json").string()).code, 2);  // required options missing
  EXPECT_EQ(Eval(R2RArgs(preds) + " --task soon").code, 2);
  EXPECT_EQ(Eval(R2RArgs(preds) + " --no-such-flag").code, 2);
  EXPECT_EQ(Eval("--help").code, 0);
}

TEST_F(EvalCliTest, BadPredictionExitsOneNamingInstrId) {
  struct Case {
    const char* preds;
    const char* instr_id;
    const char* problem;
  };
  const std::vector<Case> cases = {
      {R"([{"instr_id": "7_5", "trajectory": [["A", 0, 0]]}])", "7_5", "unknown instr_id"},
      {R"([{"instr_id": "7_0", "trajectory": []}])", "7_0", "empty trajectory"},
      {R"([{"instr_id": "7_0", "trajectory": [["B", 0, 0]]}])", "7_0", "not at the episode's start"},
      {R"([{"instr_id": "7_0", "trajectory": [["A", 0, 0], ["X", 0, 0]]}])", "7_0",
       "viewpoint X is not in scan"},
      {R"([{"instr_id": "7_0", "trajectory": [["A", 0, 0], ["C", 0, 0]]}])", "7_0", "is not an edge"},
      {R"([{"instr_id": "7_0", "trajectory": [["A", 0, 0]]}, {"instr_id": "7_0", "trajectory": [["A", 0, 0]]}])",
       "7_0", "duplicate prediction"},
  };
  for (const Case& c : cases) {
    const auto preds = Predictions(nlohmann::json::parse(c.preds));
    const CliRun r = Eval(R2RArgs(preds));
    EXPECT_EQ(r.code, 1) << c.problem;
    EXPECT_TRUE(r.out.empty()) << c.problem;
    EXPECT_NE(r.err.find(std::string("instr_id ") + c.instr_id), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.problem), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(preds.string()), std::string::npos) << "names the file: " << r.err;
  }
}

TEST_F(EvalCliTest, BadFilesExitOneNamingTheFile) {
  const auto preds =
      Predictions(nlohmann::json::parse(R"([{"instr_id": "7_0", "trajectory": [["A", 0, 0]]}])"));
  const std::string missing = (dir_ / "nope.json").string();
  CliRun r = Eval("--connectivity " + (dir_ / "conn").string() + " --episodes " +
                  (dir_ / "r2r.json").string() + " --predictions " + missing);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;

  r = Eval("--connectivity " + (dir_ / "conn").string() + " --episodes " + missing + " --predictions " +
           preds.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;

  r = Eval("--connectivity " + (dir_ / "bbox").string() + " --episodes " + (dir_ / "r2r.json").string() +
           " --predictions " + preds.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("line_connectivity.json"), std::string::npos) << r.err;

  std::ofstream(dir_ / "broken.json") << "[{\"instr_id\": ";
  r = Eval(R2RArgs(dir_ / "broken.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("broken.json"), std::string::npos) << r.err;
}

// ---- Real data (skipped when ../shared/vln is absent) ----

const std::string kVln = ATENA_SOURCE_DIR "/../shared/vln";

TEST_F(EvalCliTest, RealR2RValSeenReferencePathsScorePerfectly) {
  const std::string episodes = kVln + "/r2r/R2R_val_seen.json";
  if (!fs::exists(episodes)) GTEST_SKIP() << "no real data at " << kVln;
  // Predictions = the reference paths, written to the temp dir (never into the repository).
  std::ifstream in(episodes);
  const auto data = nlohmann::json::parse(in);
  nlohmann::json preds = nlohmann::json::array();
  for (const auto& e : data) {
    nlohmann::json traj = nlohmann::json::array();
    for (const auto& vp : e["path"]) traj.push_back({vp, 0.0, 0.0});
    for (size_t k = 0; k < e["instructions"].size(); ++k)
      preds.push_back({{"instr_id", std::to_string(e["path_id"].get<int>()) + "_" + std::to_string(k)},
                       {"trajectory", traj}});
  }
  const auto t0 = std::chrono::steady_clock::now();
  const CliRun r = Eval("--connectivity " + kVln + "/matterport3d/connectivity --episodes " + episodes +
                        " --predictions " + Predictions(preds).string());
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["count"].get<size_t>(), preds.size());
  for (const char* k : {"sr", "osr", "spl", "ndtw", "sdtw", "cls"})
    EXPECT_NEAR(j[k].get<double>(), 100.0, 1e-9) << k;
  EXPECT_NEAR(j["ne"].get<double>(), 0.0, 1e-12);
  std::cout << "atena-eval on R2R val_seen: " << secs << " s end to end\n";
}

}  // namespace
