// SIGINT / SIGTERM → a stop flag. Construct first in main, before any thread exists (Fast DDS
// starts threads with the participant): the signals are blocked in every thread and received by
// one dedicated thread with sigwait, so no handler runs in an arbitrary thread.
#pragma once

#include <atomic>
#include <thread>

namespace atena::app {

class SignalStop {
 public:
  SignalStop();
  ~SignalStop();
  SignalStop(const SignalStop&) = delete;
  SignalStop& operator=(const SignalStop&) = delete;
  const std::atomic<bool>& flag() const { return stop_; }
  // Which signal arrived (0: none yet).
  int signal() const { return signal_.load(); }
  void Request() { stop_.store(true); }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<int> signal_{0};
  std::atomic<bool> quitting_{false};
  std::thread waiter_;
};

}  // namespace atena::app
