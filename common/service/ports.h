// What each role reads and writes. Endpoints belong to the transport (a dds::Node or LocalTopics);
// the roles only borrow them. `status` / `peers` may be null (no heartbeat).
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "common/service/channel.h"
#include "common/service/messages.h"

namespace atena {

struct AgentPorts {
  Writer<TrajectoryMsg>* trajectories = nullptr;
  Reader<WeightsMsg>* weights = nullptr;
  Reader<AckMsg>* acks = nullptr;
  Writer<StatusMsg>* status = nullptr;
};

struct LearnerPorts {
  Reader<TrajectoryMsg>* trajectories = nullptr;
  Reader<LabelMsg>* labels = nullptr;
  Writer<LabelRequestMsg>* requests = nullptr;
  Writer<WeightsMsg>* weights = nullptr;
  Writer<AckMsg>* acks = nullptr;
  Writer<StatusMsg>* status = nullptr;
  Reader<StatusMsg>* peers = nullptr;  // agents' heartbeats: a lagging agent gets its weights again
};

struct OraclePorts {
  Reader<LabelRequestMsg>* requests = nullptr;
  Writer<LabelMsg>* labels = nullptr;
  Writer<StatusMsg>* status = nullptr;
};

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
