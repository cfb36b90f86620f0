#include "oracle_console/labeler_stats.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/core/json_file.h"

namespace atena::console {

void LabelerStats::Focus(const std::optional<Key>& key, Clock::time_point now) {
  if (key == focus_) return;
  focus_ = key;
  focus_since_ = now;
}

void LabelerStats::Decided(const Key& key, Clock::time_point now) {
  ++decisions_;
  if (focus_ != key) return;
  seconds_.push_back(std::chrono::duration<double>(now - focus_since_).count());
  if (seconds_.size() > kWindow) seconds_.pop_front();
  focus_.reset();  // the next episode's clock starts when it comes into focus
}

double LabelerStats::decisions_per_minute(Clock::time_point now) const {
  const double min = std::chrono::duration<double>(now - started_).count() / 60.0;
  return min > 0 ? decisions_ / min : 0.0;
}

double LabelerStats::Quantile(double q) const {
  if (seconds_.empty()) return std::nan("");
  std::vector<double> v(seconds_.begin(), seconds_.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::floor(q * (v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

Status LabelerStats::WriteSummary(const std::string& path, const std::string& labeler_id, long confirmed,
                                  long gold_checked, double gold_accuracy, Clock::time_point now,
                                  const ArrivalStats* arrivals) const {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j{
      {"labeler_id", labeler_id},
      {"session_s", std::chrono::duration<double>(now - started_).count()},
      {"decisions", decisions_},
      {"undos", undos_},
      {"undo_rate", undo_rate()},
      {"confirmed", confirmed},
      {"decisions_per_minute", decisions_per_minute(now)},
      {"timed_decisions", seconds_.size()},
      {"median_decision_s", num(median_decision_s())},
      {"p90_decision_s", num(p90_decision_s())},
      {"gold_checked", gold_checked >= 0 ? nlohmann::json(gold_checked) : nlohmann::json(nullptr)},
      {"gold_accuracy", gold_checked > 0 ? num(gold_accuracy) : nlohmann::json(nullptr)}};
  if (arrivals != nullptr)
    j["request_to_screen_ms"] = {{"n", arrivals->count()},
                                 {"p50", num(arrivals->p50_ms())},
                                 {"p99", num(arrivals->p99_ms())},
                                 {"max", num(arrivals->max_ms())}};
  return WriteJsonFile(path, j, 2);
}

}  // namespace atena::console
