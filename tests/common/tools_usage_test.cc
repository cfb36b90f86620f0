// The offline tools' usage errors (common/app/exit_codes.h): a bad flag value exits 2 with a message
// naming the flag, whether CLI11 refuses it while parsing or the tool's own checks after parsing
// (an InvalidArgument of its validation) do, and before any data is loaded or work is done.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "common/app/exit_codes.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

struct Case {
  std::vector<std::string> args;
  std::string flag;  // what the message must name
};

class ToolsUsageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const Status written = testing::WriteGeneratedWorld(dir_->file("world"), {});
    ASSERT_TRUE(written.ok()) << written.message();
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& name) { return dir_->file(name); }

  // Runs `bin` with `common` + each case's arguments: exit 2, the flag named, nothing written.
  void ExpectUsageErrors(const std::string& bin, const std::vector<std::string>& common,
                         const std::vector<Case>& cases) {
    for (const Case& c : cases) {
      std::vector<std::string> args = common;
      args.insert(args.end(), c.args.begin(), c.args.end());
      std::string shown;
      for (const auto& a : c.args) shown += a + " ";
      SCOPED_TRACE(bin + " " + shown);
      testing::Process p;
      ASSERT_TRUE(p.Start(bin, args, File("run" + std::to_string(runs_++) + ".log"),
                          {"ATENA_STATE_DIR=" + File("state")}));
      const int code = p.Wait(60);
      const std::string out = p.Output();
      EXPECT_EQ(code, app::kExitUsage) << out;
      EXPECT_NE(out.find(c.flag), std::string::npos) << "no '" << c.flag << "' in\n" << out;
      EXPECT_FALSE(std::filesystem::exists(File("out.ckpt"))) << out;
    }
  }

  static testing::TempDir* dir_;
  int runs_ = 0;
};
testing::TempDir* ToolsUsageTest::dir_ = nullptr;

TEST_F(ToolsUsageTest, AtenaBenchRefusesABadValueNamingItsFlag) {
  ExpectUsageErrors(
      "atena-bench", {"--world", File("world"), "--checkpoint", File("none.ckpt")},
      {
          {{"--threads", "many"}, "--threads"},                                  // CLI11 / the flag table
          {{"--passes", "0"}, "--passes"},                                       // the configuration's range
          {{"--memory", "episode", "--memory-agents", "2"}, "--memory-agents"},  // its own check
          {{"--sweep-delta", "0.1", "--sweep-lambda", "1"}, "--sweep-delta"},
      });
}

TEST_F(ToolsUsageTest, AtenaTrainHeadRefusesABadValueNamingItsFlag) {
  const std::string in = File("policy.ckpt");
  ExpectUsageErrors("atena-train-head", {"--world", File("world"), "--checkpoint", in},
                    {
                        {{"--out", File("out.ckpt"), "--epochs", "0"}, "--epochs"},
                        {{"--out", File("out.ckpt"), "--val-fraction", "0.9"}, "--val-fraction"},
                        {{"--out", File("out.ckpt"), "--balance", "evenly"}, "--balance"},
                        {{"--out", in}, "--out"},
                        {{"--out", File("no/such/dir/out.ckpt")}, "--out"},
                    });
}

TEST_F(ToolsUsageTest, AtenaPretrainRefusesABadValueNamingItsFlag) {
  ExpectUsageErrors("atena-pretrain", {"--world", File("world"), "--out", File("out.ckpt"), "--epochs", "1"},
                    {
                        {{"--dim", "7"}, "--dim"},
                        {{"--heads", "3"}, "--heads"},
                        {{"--task", "vln"}, "--task"},
                        {{"--input", "pixels"}, "--input"},
                        {{"--input", "image"}, "--input"},
                        {{"--holdout-seed", "-1"}, "--holdout-seed"},
                    });
}

// The data tools: atena-world, atena-predict and atena-eval refuse a bad value the same way.
TEST_F(ToolsUsageTest, TheDataToolsRefuseABadValueNamingItsFlag) {
  ExpectUsageErrors("atena-world", {"--out", File("world2")},
                    {{{"--shift-severity", "9"}, "--shift-severity"}, {{"--shifts", "bogus"}, "--shifts"}});
  EXPECT_FALSE(std::filesystem::exists(File("world2")));
  const std::vector<std::string> data{"--connectivity", File("world") + "/connectivity", "--episodes",
                                      File("world") + "/R2R_val_unseen.json"};
  std::vector<std::string> predict = data;
  predict.insert(predict.end(), {"--out", File("preds.json")});
  ExpectUsageErrors("atena-predict", predict, {{{"--agent", "bogus"}, "--agent"}});
  EXPECT_FALSE(std::filesystem::exists(File("preds.json")));
  std::vector<std::string> eval = data;
  eval.insert(eval.end(), {"--predictions", File("preds.json")});
  ExpectUsageErrors("atena-eval", eval, {{{"--task", "bogus"}, "--task"}});
}

}  // namespace
}  // namespace atena
