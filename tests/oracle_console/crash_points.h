// What the journal crash tests share: a child process that dies (_exit: no destructors, no
// flushing) wherever the test says, and the points of a rewrite (RewriteStep) to die at.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <functional>

#include "oracle_console/journal.h"

namespace atena::testing {

// Runs `body` in a child process; returns its exit code (3: the crash point was never reached).
inline int InChild(const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    body();
    ::_exit(3);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

struct CrashPoint {
  console::RewriteStep step;
  bool torn;  // the new file cut in half, as by a crash in the middle of writing it
  const char* name;
};

// Every point of a rewrite a crash can leave behind.
inline constexpr CrashPoint kRewriteCrashPoints[] = {
    {console::RewriteStep::kWritten, true, "torn new file"},
    {console::RewriteStep::kWritten, false, "written, not synced"},
    {console::RewriteStep::kSynced, false, "synced, not renamed"},
    {console::RewriteStep::kRenamed, false, "renamed, directory not synced"},
    {console::RewriteStep::kDirSynced, false, "done, old file still open"}};

}  // namespace atena::testing
