// The console as a person uses it: atena-learner + atena-agent as processes and atena-console in
// a tmux pane; the test reads the screen with capture-pane and types with send-keys, then checks
// that the learner received and applied exactly the labels typed (an undone one included).
// Skips when tmux is not installed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "common/core/json_file.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"
#include "tests/support/tmux_util.h"

namespace atena {
namespace {

using testing::Shell;
using testing::Tmux;

// The instr_id on the selected (">") queue row.
std::string Selected(const std::string& screen) {
  std::smatch m;
  if (std::regex_search(screen, m, std::regex(R"(>\s+(\S+)\s+agent-t)"))) return m[1];
  return "";
}

TEST(ConsoleTmux, LabelsTypedInTheConsoleAreExactlyTheOnesApplied) {
  if (!testing::HaveTmux()) GTEST_SKIP() << "tmux is not installed";
  testing::TempDir dir;
  const std::string world = dir.file("world"), ckpt = dir.file("policy.ckpt");
  testing::MakeWorldAndCheckpoint(world, ckpt);
  // Its own state directory: journals (learner, console) must not outlive the test (nor meet another run's).
  const std::vector<std::string> env{"ATENA_DOMAIN_ID=160", "ATENA_STATE_DIR=" + dir.file("state")};
  testing::Process learner, agent;
  // Every episode goes to a person (--sampling all) and waits for them.
  ASSERT_TRUE(learner.Start("atena-learner",
                            {"--checkpoint", ckpt, "--sampling", "all", "--label-timeout", "120", "--summary",
                             dir.file("l.json"), "--log-level", "info"},
                            dir.file("l.log"), env));
  Tmux tmux("atena_console_test_" + std::to_string(::getpid()));
  // Its own state directory: the journal and log must not outlive the test (nor meet another run's).
  ASSERT_TRUE(tmux.Start("cd " + dir.path() + " && LANG=C.UTF-8 ATENA_DOMAIN_ID=160 ATENA_STATE_DIR=" +
                         dir.file("state") + " " + std::string(ATENA_BIN_DIR) +
                         "/atena-console --id console-t --grace 1 --world " + world + "; sleep 30"));
  ASSERT_TRUE(agent.Start("atena-agent",
                          {"--checkpoint", ckpt, "--world", world, "--id", "agent-t", "--max-episodes", "3",
                           "--summary", dir.file("a.json"), "--sync-timeout", "120"},
                          dir.file("a.log"), env));

  // Episode 1: success. Episode 2: success, undone within the grace period, then failure.
  // Episode 3: open the detail, back, failure.
  std::vector<std::pair<std::string, bool>> typed;
  std::string s = tmux.WaitFor(R"(>\s+\S+\s+agent-t)", 60);
  typed.emplace_back(Selected(s), true);
  tmux.Keys("s");
  tmux.WaitFor("✓", 15);  // sent after the 1 s grace
  s = tmux.WaitFor(R"(>\s+\S+\s+agent-t)", 60);
  const std::string second = Selected(s);
  ASSERT_NE(second, typed[0].first);
  tmux.Keys("s");
  tmux.WaitFor("pending", 5);
  tmux.Keys("u");
  tmux.WaitFor("undone", 5);
  tmux.Keys("f");
  typed.emplace_back(second, false);
  s = tmux.WaitFor(R"(✗)", 15);
  s = tmux.WaitFor(R"(>\s+\S+\s+agent-t)", 60);
  const std::string third = Selected(s);
  ASSERT_NE(third, second);
  tmux.Keys("Enter");
  tmux.WaitFor("confidence per step", 5);
  tmux.Keys("Escape");
  tmux.WaitFor(R"(>\s+\S+\s+agent-t)", 5);
  tmux.Keys("f");
  typed.emplace_back(third, false);
  ASSERT_EQ(agent.Wait(120), 0) << agent.Output();
  tmux.Keys("q");
  EXPECT_EQ(learner.Stop(), 0);

  const std::string log = learner.Output();
  std::vector<std::pair<std::string, bool>> applied;
  std::regex line(R"(label (success|failure) for (\S+) \(agent-t episode \d+\) from console-t)");
  for (std::sregex_iterator it(log.begin(), log.end(), line), end; it != end; ++it)
    applied.emplace_back((*it)[2], (*it)[1] == "success");
  EXPECT_EQ(applied, typed) << log;
  auto l = ReadJsonFile(dir.file("l.json"));
  ASSERT_TRUE(l.ok());
  EXPECT_EQ((*l)["human_answered"], 3);
  EXPECT_EQ((*l)["updates"], 3);
  EXPECT_EQ((*l)["labels_unmatched"], 0);  // nothing labeled twice
}

}  // namespace
}  // namespace atena

namespace atena {
namespace {

using testing::Shell;

// One keymap drives the handler, the help screen and the console's documentation
// (docs/console.md): its table must be exactly what the binary prints.
TEST(ConsoleKeys, ReadmeListsTheKeymap) {
  const std::string keys = Shell(std::string(ATENA_BIN_DIR) + "/atena-console --print-keys");
  ASSERT_NE(keys.find("| `s` |"), std::string::npos) << keys;
  std::ifstream in(std::string(ATENA_SOURCE_DIR) + "/docs/console.md");
  std::stringstream readme;
  readme << in.rdbuf();
  EXPECT_NE(readme.str().find(keys), std::string::npos) << "docs/console.md's key list differs from:\n"
                                                        << keys;
}

}  // namespace
}  // namespace atena
