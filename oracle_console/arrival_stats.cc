#include "oracle_console/arrival_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/app/percentiles.h"

namespace atena::console {

void ArrivalStats::Drawn(double drawn_unix_ms) {
  for (uint64_t stamp : waiting_) {
    // A stamp from a clock ahead of ours would read negative: the clocks disagree, not the wait.
    ms_.push_back(std::max(0.0, drawn_unix_ms - static_cast<double>(stamp)));
    if (ms_.size() > kWindow) ms_.pop_front();
    ++count_;
  }
  waiting_.clear();
}

double ArrivalStats::Quantile(double q) const {
  if (ms_.empty()) return std::numeric_limits<double>::quiet_NaN();
  return app::Percentile(std::vector<double>(ms_.begin(), ms_.end()), 100 * q);
}

}  // namespace atena::console
