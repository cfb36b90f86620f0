// A process's heartbeat: the one place a StatusMsg is assembled and paced. Every role (agent,
// learner, oracle, console) owns one and calls Beat() from its worker loop as often as it likes;
// a Status goes out when the period has passed since the last one, or when forced (start, stop).
// Best effort: a heartbeat lost is replaced by the next one. One thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/service/channel.h"
#include "common/service/messages.h"

namespace atena {

// The model a process runs, as its heartbeat reports it ("" / 0 when it runs none).
struct ModelRef {
  std::string id;
  uint64_t version = 0;
};

using StatusCounters = std::vector<std::pair<std::string, double>>;

class Heartbeat {
 public:
  using Clock = std::chrono::steady_clock;
  // `writer` may be null (no heartbeat: Beat() does nothing). `role` is one of kRole*.
  Heartbeat(std::string id, std::string role, double period_s, Writer<StatusMsg>* writer);

  // True when Beat() would publish now without `force`: lets a caller skip assembling costly
  // counters between beats.
  bool Due(Clock::time_point now) const;
  // Publishes {id, role, health, detail, model, counters, wall clock} if `force` or Due(now).
  // Returns whether it published (the write itself is best effort: its error is not reported).
  bool Beat(Clock::time_point now, const std::string& health, const std::string& detail,
            const ModelRef& model, StatusCounters counters, bool force = false);
  // Random per Heartbeat (StatusMsg::instance): a process ignores its own beats by it.
  uint64_t instance() const { return msg_.instance; }

 private:
  Writer<StatusMsg>* writer_;
  Clock::duration period_;
  std::optional<Clock::time_point> last_;  // none before the first beat: the first is always due
  StatusMsg msg_;                          // reused: id and role never change
};

}  // namespace atena
