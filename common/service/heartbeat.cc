#include "common/service/heartbeat.h"

#include <algorithm>
#include <random>

#include "common/service/wakeup.h"

namespace atena {

namespace {
// Options are validated by the role, possibly after the heartbeat is made: keep a bad period from
// overflowing the conversion (a non-positive or NaN one beats on every call).
Heartbeat::Clock::duration Period(double s) {
  if (!(s > 0)) return Heartbeat::Clock::duration::zero();
  return std::chrono::duration_cast<Heartbeat::Clock::duration>(
      std::chrono::duration<double>(std::min(s, 1e6)));
}
}  // namespace

Heartbeat::Heartbeat(std::string id, std::string role, double period_s, Writer<StatusMsg>* writer)
    : writer_(writer), period_(Period(period_s)) {
  msg_.id = std::move(id);
  msg_.role = std::move(role);
  // Tells this process's own heartbeats from those of another process started with the same id.
  std::random_device rd;
  msg_.instance = (static_cast<uint64_t>(rd()) << 32) | rd();
}

bool Heartbeat::Due(Clock::time_point now) const {
  return writer_ != nullptr && (!last_ || now - *last_ >= period_);
}

bool Heartbeat::Beat(Clock::time_point now, const std::string& health, const std::string& detail,
                     const ModelRef& model, StatusCounters counters, bool force) {
  if (writer_ == nullptr || (!force && !Due(now))) return false;
  last_ = now;
  msg_.health = health;
  msg_.detail = detail;
  msg_.model_id = model.id;
  msg_.model_version = model.version;
  msg_.counters = std::move(counters);
  msg_.unix_ms = UnixMs();
  (void)writer_->Write(msg_);  // best effort: the next beat replaces a lost one
  return true;
}

}  // namespace atena
