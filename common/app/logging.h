// Process logs: spdlog to stderr, or to a file (--log-file) so that nothing reaches a terminal UI.
#pragma once

#include <chrono>
#include <string>

#include "common/core/status.h"

namespace atena::app {

// How long an info line may stay buffered: warnings and errors are flushed as they are written,
// everything else by a background flush at this period.
inline constexpr std::chrono::seconds kLogFlushPeriod{1};

// level: trace | debug | info | warn | error | off. Flushes as kLogFlushPeriod says.
Status SetupLogging(const std::string& process, const std::string& level, const std::string& file);

}  // namespace atena::app
