// Process logs: spdlog to stderr, or to a file (--log-file) so that nothing reaches a terminal UI.
#pragma once

#include <string>

#include "common/core/status.h"

namespace atena::app {

// level: trace | debug | info | warn | error | off.
Status SetupLogging(const std::string& process, const std::string& level, const std::string& file);

}  // namespace atena::app
