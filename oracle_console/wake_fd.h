// A file descriptor that becomes readable when a reader's callback pokes it, so that the console's
// loop can wait for a key and for new samples in one poll(2): a request that arrives while the
// person is idle is drawn at once instead of after the key wait.
#pragma once

namespace atena::console {

class WakeFd {
 public:
  WakeFd();  // an eventfd; fd() < 0 if the kernel refused one (then the loop just polls stdin)
  ~WakeFd();
  WakeFd(const WakeFd&) = delete;
  WakeFd& operator=(const WakeFd&) = delete;

  int fd() const { return fd_; }
  void Poke();   // safe from any thread (DDS listener threads)
  void Drain();  // after a wake-up, before the next wait

 private:
  int fd_ = -1;
};

}  // namespace atena::console
