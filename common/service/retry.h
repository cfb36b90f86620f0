// Retrying a write that may fail for a while: a KEEP_ALL writer refuses samples while its readers
// are behind (or none is there yet), and the sample must not be lost. One loop for every role, so
// that none spins a core or floods the log while it waits.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "common/core/status.h"
#include "common/service/channel.h"

namespace atena {

struct RetryOptions {
  double timeout_s = 10;                    // give up this long after the first try
  const std::atomic<bool>* stop = nullptr;  // give up once set (null: only the timeout)
  std::string what;                         // names the sample in the log ("agent-1: trajectory e3")
};

// Calls `attempt` until it returns ok, `timeout_s` has passed or `stop` is set. Between tries it
// sleeps 1 ms, doubling up to 50 ms (short enough to notice a reader catching up, or `stop`, at
// once; long enough not to burn a core on a writer that fails without blocking). Logs one warning
// when a stall begins and one line when it ends in success — never one per try; giving up is the
// caller's to report (it gets the last attempt's error). `*retries` (if given) grows by the
// number of failed tries.
Status RetryFor(const std::function<Status()>& attempt, const RetryOptions& options, long* retries = nullptr);

template <typename T>
Status WriteWithRetry(Writer<T>* writer, const T& sample, const RetryOptions& options,
                      long* retries = nullptr) {
  return RetryFor([&] { return writer->Write(sample); }, options, retries);
}

}  // namespace atena
