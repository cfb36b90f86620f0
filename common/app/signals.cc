#include "common/app/signals.h"

#include <pthread.h>
#include <signal.h>

namespace atena::app {

namespace {
sigset_t StopSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  return set;
}
}  // namespace

SignalStop::SignalStop() {
  sigset_t set = StopSignals();
  // A shell starts background jobs with SIGINT ignored, and an ignored signal is discarded rather
  // than left pending for sigwait: restore the default disposition (harmless while blocked).
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::signal(sig, SIG_DFL);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  waiter_ = std::thread([this, set] {
    for (;;) {
      int sig = 0;
      if (sigwait(&set, &sig) != 0) continue;
      if (quitting_.load()) return;
      signal_.store(sig);
      stop_.store(true);
    }
  });
}

SignalStop::~SignalStop() {
  quitting_.store(true);
  pthread_kill(waiter_.native_handle(), SIGTERM);  // blocked here too: sigwait takes it
  waiter_.join();
}

}  // namespace atena::app
