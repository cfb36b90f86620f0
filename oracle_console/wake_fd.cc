#include "oracle_console/wake_fd.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cstdint>

namespace atena::console {

WakeFd::WakeFd() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}

WakeFd::~WakeFd() {
  if (fd_ >= 0) ::close(fd_);
}

void WakeFd::Poke() {
  if (fd_ < 0) return;
  const uint64_t one = 1;
  // Only fails when the counter is saturated or the fd is gone: either way a wake-up is due.
  [[maybe_unused]] const ssize_t n = ::write(fd_, &one, sizeof one);
}

void WakeFd::Drain() {
  if (fd_ < 0) return;
  uint64_t v = 0;
  [[maybe_unused]] const ssize_t n = ::read(fd_, &v, sizeof v);
}

}  // namespace atena::console
