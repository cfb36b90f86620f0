// Two people at once: atena-learner + an async atena-agent as processes and two atena-console
// processes (console-a, console-b) in their own tmux sessions on the same learner. Both must see
// the same queue; an episode one of them decides leaves the other's queue once the grace period
// is over and the learner closes its request (not before); when both decide the same episode
// within the grace period the second reads as taken by the first; and the learner applies each
// episode's label exactly once, from the console that decided it first. Skips without tmux.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "common/core/json_file.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"
#include "tests/support/tmux_util.h"

namespace atena {
namespace {

using testing::Tmux;
using Seconds = std::chrono::duration<double>;

constexpr int kEpisodes = 4;
constexpr double kGrace = 3;  // each console's grace period, s

// The queue's rows, top to bottom: (instr_id, selected). A queue row is "> " or "  ", the
// instr_id, the agent id, the entropy, the step count (the decision rows name no agent).
std::vector<std::pair<std::string, bool>> QueueRows(const std::string& screen) {
  std::vector<std::pair<std::string, bool>> out;
  static const std::regex row(R"(^(>|·| )?\s*(\S+)\s+agent-t\s+-?\d+\.\d+\s+\d+\s)");
  std::istringstream in(screen);
  std::string line;
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, row)) out.emplace_back(m[2], m[1] == ">");
  return out;
}

std::set<std::string> QueueIds(const std::string& screen) {
  std::set<std::string> out;
  for (const auto& [id, sel] : QueueRows(screen)) out.insert(id);
  return out;
}

std::string Selected(const std::string& screen) {
  for (const auto& [id, sel] : QueueRows(screen))
    if (sel) return id;
  return "";
}

// The "last decisions" row of `instr` ("", when there is none): its glyph and text.
std::string DecisionRow(const std::string& screen, const std::string& instr) {
  std::istringstream in(screen);
  std::string line;
  while (std::getline(in, line))
    if (line.find(instr) != std::string::npos && line.find("agent-t") == std::string::npos &&
        (line.find("success") != std::string::npos || line.find("failure") != std::string::npos))
      return line;
  return "";
}

// Moves the console's selection onto `instr`; false if it is not in its queue.
bool Select(Tmux& t, const std::string& instr) {
  for (int i = 0; i <= kEpisodes; ++i) {
    std::string s;
    if (t.Await([&](const std::string& screen) { return Selected(screen) == instr; }, 0.5, &s)) return true;
    if (QueueIds(s).count(instr) == 0) return false;
    t.Keys("j");
  }
  return false;
}

// The console's command line in its tmux pane (kept open after it exits, for the screen).
std::string ConsoleCommand(const testing::TempDir& dir, const std::string& id, const std::string& world) {
  return "cd " + dir.path() + " && LANG=C.UTF-8 ATENA_DOMAIN_ID=164 ATENA_STATE_DIR=" + dir.file("state") +
         " " + std::string(ATENA_BIN_DIR) + "/atena-console --id " + id + " --grace " +
         std::to_string(kGrace) + " --world " + world + "; sleep 30";
}

TEST(ConsoleTwoTmux, TwoConsolesShareTheQueueAndNothingIsLabeledTwice) {
  if (!testing::HaveTmux()) GTEST_SKIP() << "tmux is not installed";
  const auto started = std::chrono::steady_clock::now();
  testing::TempDir dir;
  const std::string world = dir.file("world"), ckpt = dir.file("policy.ckpt");
  testing::MakeWorldAndCheckpoint(world, ckpt);
  // Its own state directory: journals must not outlive the test (nor meet another run's).
  const std::vector<std::string> env{"ATENA_DOMAIN_ID=164", "ATENA_STATE_DIR=" + dir.file("state")};
  testing::Process learner, agent;
  // Every episode goes to a person and waits for one.
  ASSERT_TRUE(learner.Start("atena-learner",
                            {"--checkpoint", ckpt, "--sampling", "all", "--label-timeout", "120", "--summary",
                             dir.file("l.json"), "--log-level", "info"},
                            dir.file("l.log"), env));
  const std::string tag = std::to_string(::getpid());
  Tmux a("atena_console_a_" + tag), b("atena_console_b_" + tag);
  ASSERT_TRUE(a.Start(ConsoleCommand(dir, "console-a", world)));
  ASSERT_TRUE(b.Start(ConsoleCommand(dir, "console-b", world)));
  // Async: all its episodes are in the queue at once.
  ASSERT_TRUE(agent.Start("atena-agent",
                          {"--checkpoint", ckpt, "--world", world, "--id", "agent-t", "--mode", "async",
                           "--max-episodes", std::to_string(kEpisodes), "--summary", dir.file("a.json")},
                          dir.file("a.log"), env));

  // Both see the whole queue, the same episodes.
  std::string sa, sb;
  auto full = [](const std::string& s) { return QueueIds(s).size() == kEpisodes; };
  ASSERT_TRUE(a.Await(full, 60, &sa)) << "console-a:\n" << sa;
  ASSERT_TRUE(b.Await(full, 20, &sb)) << "console-b:\n" << sb;
  ASSERT_EQ(QueueIds(sa), QueueIds(sb)) << "console-a:\n" << sa << "\nconsole-b:\n" << sb;
  std::vector<std::string> ids;
  for (const auto& [id, sel] : QueueRows(sa)) ids.push_back(id);
  std::map<std::string, std::pair<std::string, bool>>
      decided;  // instr → (console, success): the first decision

  // 1. console-a decides ids[0]: console-b keeps it through the grace period, then it leaves.
  ASSERT_TRUE(Select(a, ids[0]));
  const auto typed = std::chrono::steady_clock::now();
  a.Keys("s");
  decided[ids[0]] = {"console-a", true};
  EXPECT_EQ(QueueIds(b.Screen()).count(ids[0]), 1u) << "gone from console-b within the grace period";
  std::this_thread::sleep_for(Seconds(kGrace / 2));
  sb = b.Screen();
  EXPECT_EQ(QueueIds(sb).count(ids[0]), 1u) << "gone from console-b within the grace period:\n" << sb;
  ASSERT_TRUE(b.Await([&](const std::string& s) { return QueueIds(s).count(ids[0]) == 0; }, 20, &sb)) << sb;
  const double gone_after = Seconds(std::chrono::steady_clock::now() - typed).count();
  EXPECT_GE(gone_after, kGrace - 0.2);
  EXPECT_EQ(QueueIds(sb).size(), kEpisodes - 1u) << sb;
  a.WaitFor("✓", 10);

  // 2. Both decide ids[1] within the grace period, console-a a second first: console-b's reads
  // as taken by console-a (cancelled before it was sent, or answered as a duplicate if it was).
  auto pending = [](const std::string& instr) {
    return
        [instr](const std::string& s) { return DecisionRow(s, instr).find("pending") != std::string::npos; };
  };
  ASSERT_TRUE(Select(a, ids[1]));
  ASSERT_TRUE(Select(b, ids[1]));
  a.Keys("f");
  decided[ids[1]] = {"console-a", false};
  ASSERT_TRUE(a.Await(pending(ids[1]), 5, &sa)) << "console-a:\n" << sa;
  std::this_thread::sleep_for(Seconds(1));
  b.Keys("s");
  ASSERT_TRUE(b.Await(pending(ids[1]), 5, &sb)) << "console-b:\n" << sb;
  std::string row_b;
  ASSERT_TRUE(b.Await(
      [&](const std::string& s) {
        row_b = DecisionRow(s, ids[1]);
        return row_b.find("taken by") != std::string::npos;
      },
      kGrace + 15, &sb))
      << "console-b:\n"
      << sb;
  EXPECT_TRUE(std::regex_search(row_b, std::regex("taken by (console-a|another console)"))) << row_b;
  const bool b_sent_it = row_b.find("cancelled") == std::string::npos;
  auto confirmed = [&](const std::string& s) {
    return DecisionRow(s, ids[1]).find("confirmed") != std::string::npos;
  };
  ASSERT_TRUE(a.Await(confirmed, 15, &sa)) << "console-a:\n" << sa;

  // 3. The rest split between them, each on its own episode.
  ASSERT_TRUE(Select(b, ids[3]));
  b.Keys("f");
  decided[ids[3]] = {"console-b", false};
  ASSERT_TRUE(Select(a, ids[2]));
  a.Keys("s");
  decided[ids[2]] = {"console-a", true};
  auto empty = [](const std::string& s) { return QueueIds(s).empty(); };
  EXPECT_TRUE(a.Await(empty, kGrace + 15, &sa)) << "console-a:\n" << sa;
  EXPECT_TRUE(b.Await(empty, kGrace + 15, &sb)) << "console-b:\n" << sb;

  EXPECT_EQ(agent.Wait(60), 0) << agent.Output();
  a.Keys("q");
  b.Keys("q");
  EXPECT_EQ(learner.Stop(), 0);

  // The learner applied each episode once, the first decision's label, from its console.
  const std::string log = learner.Output();
  std::map<std::string, std::pair<std::string, bool>> applied;
  std::map<std::string, int> times;
  const std::regex line(R"(label (success|failure) for (\S+) \(agent-t episode \d+\) from (console-[ab]))");
  for (std::sregex_iterator it(log.begin(), log.end(), line), end; it != end; ++it) {
    applied[(*it)[2]] = {(*it)[3], (*it)[1] == "success"};
    ++times[(*it)[2]];
  }
  EXPECT_EQ(applied, decided) << log;
  for (const auto& [instr, n] : times) EXPECT_EQ(n, 1) << instr << " labeled " << n << " times";
  auto l = ReadJsonFile(dir.file("l.json"));
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ((*l)["human_answered"], static_cast<int>(decided.size()));
  EXPECT_EQ((*l)["updates"], kEpisodes);
  EXPECT_EQ((*l)["labels_unmatched"], 0);
  EXPECT_EQ((*l)["duplicate_labels"], b_sent_it ? 1 : 0) << "console-b's row: " << row_b;
  const double took = Seconds(std::chrono::steady_clock::now() - started).count();
  EXPECT_LT(took, 60);
  RecordProperty("seconds", static_cast<int>(took));
  RecordProperty("gone_from_other_after_ms", static_cast<int>(gone_after * 1000));
  RecordProperty("second_decision_was_sent", b_sent_it ? 1 : 0);
  RecordProperty("second_decision_row", row_b);
}

}  // namespace
}  // namespace atena
