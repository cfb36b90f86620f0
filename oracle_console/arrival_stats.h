// Time from a LabelRequest's publication (the learner's requested_unix_ms stamp) to the first
// frame the console draws with it in the queue: what a person waits for before an episode can be
// decided. Only requests new to the desk count (a learner's periodic republication of one already
// shown is not an arrival). The stamp is whole milliseconds, so a figure overstates by < 1 ms;
// both ends read the same host's clock in the tests, and across hosts it is only as good as NTP.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

namespace atena::console {

class ArrivalStats {
 public:
  // A request new to the desk arrived, stamped `requested_unix_ms`.
  void Arrived(uint64_t requested_unix_ms) { waiting_.push_back(requested_unix_ms); }
  // A frame was drawn at `drawn_unix_ms` (fractional ms): every arrival since is now on screen.
  void Drawn(double drawn_unix_ms);

  long count() const { return count_; }
  // Over the newest kWindow arrivals; NaN before the first.
  double p50_ms() const { return Quantile(0.5); }
  double p99_ms() const { return Quantile(0.99); }
  double max_ms() const { return Quantile(1.0); }

  static constexpr size_t kWindow = 10000;

 private:
  double Quantile(double q) const;
  std::vector<uint64_t> waiting_;
  std::deque<double> ms_;
  long count_ = 0;
};

}  // namespace atena::console
