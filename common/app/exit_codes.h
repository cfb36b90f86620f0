// The one exit convention of every ATENA binary, stated in each --help and in the README:
//   0  done;
//   1  a runtime or data error (a file missing or malformed, a peer that never came, I/O);
//   2  a usage error (a flag, a configuration field or a value out of range).
#pragma once

#include "common/core/status.h"

namespace atena::app {

inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;
inline constexpr int kExitUsage = 2;

// What a main returns for an error it cannot go on from.
inline int ExitCodeFor(const Status& s) {
  if (s.ok()) return kExitOk;
  return s.code() == StatusCode::kInvalidArgument ? kExitUsage : kExitRuntime;
}

// The footer every --help ends with.
inline constexpr const char* kExitCodeHelp =
    "Exit codes: 0 done, 1 runtime or data error, 2 usage error (flags or configuration).";

}  // namespace atena::app
