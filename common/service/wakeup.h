// What every role's worker shares: the wake-up its readers' callbacks poke, and the wall clock in
// the units the messages carry.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace atena {

// A worker's wake-up: readers' notify callbacks Poke() it; the worker Wait()s with a deadline.
class Wakeup {
 public:
  void Poke() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++pokes_;
    }
    cv_.notify_all();
  }
  // Returns when poked since the last Wait, or at `deadline`.
  void WaitUntil(std::chrono::steady_clock::time_point deadline) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, deadline, [&] { return pokes_ != seen_; });
    seen_ = pokes_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  unsigned long pokes_ = 0, seen_ = 0;
};

inline uint64_t UnixMs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace atena
