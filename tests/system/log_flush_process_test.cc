// Logs survive a crash: a process killed with SIGKILL leaves in its log file every info line it
// wrote up to about a second before (spdlog buffers a file sink; warnings are flushed at once,
// info lines by the once-a-second background flush of common/app/logging.h).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "common/app/logging.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using Clock = std::chrono::system_clock;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The wall-clock time a log line stamps itself with ("%Y-%m-%d %H:%M:%S.%e", local time).
Clock::time_point Stamp(const std::string& line) {
  std::tm tm{};
  const char* rest = strptime(line.c_str(), "%Y-%m-%d %H:%M:%S", &tm);
  if (rest == nullptr || *rest != '.') return Clock::time_point{};
  tm.tm_isdst = -1;
  const int ms = std::atoi(rest + 1);
  return Clock::from_time_t(std::mktime(&tm)) + std::chrono::milliseconds(ms);
}

TEST(LogFlushProcessTest, AnInfoLineIsInTheFileOfAProcessKilledASecondLater) {
  testing::TempDir dir;
  testing::MakeWorldAndCheckpoint(dir.file("world"), dir.file("policy.ckpt"));
  const std::string log = dir.file("learner.log");
  testing::Process learner;
  ASSERT_TRUE(learner.Start(
      "atena-learner", {"--checkpoint", dir.file("policy.ckpt"), "--log-file", log, "--log-level", "info"},
      dir.file("learner.out"), {"ATENA_DOMAIN_ID=176", "ATENA_STATE_DIR=" + dir.file("state")}));
  // Its last line at start is an info line; nothing comes after it while no agent is there, so
  // only the periodic flush can bring it to the file.
  const std::string marker = "waiting for trajectories";
  std::string line;
  Clock::time_point seen;
  for (auto give_up = Clock::now() + std::chrono::seconds(30); Clock::now() < give_up && learner.Running();) {
    const std::string text = ReadAll(log);
    const size_t at = text.find(marker);
    if (at != std::string::npos) {
      seen = Clock::now();
      const size_t begin = text.rfind('\n', at);
      line = text.substr(begin == std::string::npos ? 0 : begin + 1, text.find('\n', at) - begin);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(line.empty()) << "the info line never reached " << log << " while the learner ran:\n"
                             << ReadAll(log) << learner.Output();
  const Clock::time_point written = Stamp(line);
  ASSERT_NE(written, Clock::time_point{}) << line;
  // Seen within the flush period (plus the polling and a scheduling margin on a loaded machine).
  EXPECT_LE(std::chrono::duration<double>(seen - written).count(),
            std::chrono::duration<double>(app::kLogFlushPeriod).count() + 1.0)
      << line;
  std::this_thread::sleep_until(written + std::chrono::seconds(1));
  learner.Signal(SIGKILL);
  EXPECT_EQ(learner.Wait(10), 128 + SIGKILL);
  EXPECT_NE(ReadAll(log).find(line), std::string::npos) << ReadAll(log);
}

}  // namespace
}  // namespace atena
