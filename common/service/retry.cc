#include "common/service/retry.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <thread>

namespace atena {

Status RetryFor(const std::function<Status()>& attempt, const RetryOptions& options, long* retries) {
  using Clock = std::chrono::steady_clock;
  constexpr auto kFirstBackoff = std::chrono::milliseconds(1);
  constexpr auto kMaxBackoff = std::chrono::milliseconds(50);
  const auto start = Clock::now();
  const auto deadline =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.timeout_s));
  Clock::duration backoff = kFirstBackoff;
  long failed = 0;
  for (;;) {
    Status st = attempt();
    if (st.ok()) {
      if (failed > 0)
        spdlog::info("{}: written after {} retries ({:.0f} ms)", options.what, failed,
                     std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      return st;
    }
    ++failed;
    if (retries != nullptr) ++*retries;
    const auto now = Clock::now();
    if ((options.stop != nullptr && options.stop->load()) || now >= deadline) return st;
    if (failed == 1)
      spdlog::warn("{}: not written yet ({}); retrying for up to {} s", options.what, st.message(),
                   options.timeout_s);
    std::this_thread::sleep_for(std::min<Clock::duration>(backoff, deadline - now));
    backoff = std::min<Clock::duration>(2 * backoff, kMaxBackoff);
  }
}

}  // namespace atena
