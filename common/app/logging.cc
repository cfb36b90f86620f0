#include "common/app/logging.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace atena::app {

Status SetupLogging(const std::string& process, const std::string& level, const std::string& file) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off")
    return Status::InvalidArgument("--log-level '" + level +
                                   "' is not one of trace, debug, info, warn, error, off");
  try {
    std::shared_ptr<spdlog::logger> logger;
    if (file.empty())
      logger = spdlog::stderr_logger_mt(process);
    else
      logger = spdlog::basic_logger_mt(process, file);
    logger->set_level(lvl);
    // Warnings reach the file at once; info lines at most kFlushPeriod later, so that a process
    // killed with SIGKILL leaves what it logged up to about a second before (a buffered line is
    // otherwise lost with the process). One write per second at most: nothing on the hot path.
    logger->flush_on(spdlog::level::warn);
    logger->set_pattern("%Y-%m-%d %H:%M:%S.%e [%n] %l: %v");
    spdlog::set_default_logger(logger);
    spdlog::flush_every(kLogFlushPeriod);
  } catch (const spdlog::spdlog_ex& e) {
    return Status::IoError("cannot open log file " + file + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace atena::app
