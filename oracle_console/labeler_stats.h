// How a labeler works, measured by the console itself: decisions, undos, and the time a person
// takes per decision — from the moment an episode is in front of them (selected in the queue, or
// its detail opened) to the key that decides it. Gold accuracy is not measured here (the console
// does not know which episodes are checks); the learner reports it in its Status and the console
// shows it beside these. No clock of its own: callers pass `now`.
#pragma once

#include <chrono>
#include <deque>
#include <optional>
#include <string>

#include "common/core/status.h"
#include "oracle_console/arrival_stats.h"
#include "oracle_console/label_desk.h"

namespace atena::console {

class LabelerStats {
 public:
  explicit LabelerStats(Clock::time_point started) : started_(started) {}

  // The episode now in front of the labeler (none: an empty queue or the help screen). A change
  // of episode restarts its clock; the same one again keeps it running.
  void Focus(const std::optional<Key>& key, Clock::time_point now);
  // A decision for `key` (the episode in focus, or not: then its time is not counted).
  void Decided(const Key& key, Clock::time_point now);
  void Undone() { ++undos_; }

  long decisions() const { return decisions_; }
  long undos() const { return undos_; }
  double undo_rate() const { return decisions_ ? static_cast<double>(undos_) / decisions_ : 0.0; }
  // Over the newest kWindow decision times; NaN before the first.
  double median_decision_s() const { return Quantile(0.5); }
  double p90_decision_s() const { return Quantile(0.9); }
  // Decisions per minute since the start (undone ones included: they took the person's time).
  double decisions_per_minute(Clock::time_point now) const;

  // Writes the session's figures as JSON (atomically: a temp file renamed over `path`), with the
  // learner-reported gold figures when known (gold_checked < 0: none) and, when given, the
  // requests' publication → screen times.
  Status WriteSummary(const std::string& path, const std::string& labeler_id, long confirmed,
                      long gold_checked, double gold_accuracy, Clock::time_point now,
                      const ArrivalStats* arrivals = nullptr) const;

  static constexpr size_t kWindow = 1000;

 private:
  double Quantile(double q) const;
  Clock::time_point started_;
  std::optional<Key> focus_;
  Clock::time_point focus_since_{};
  std::deque<double> seconds_;  // the newest kWindow decision times
  long decisions_ = 0, undos_ = 0;
};

}  // namespace atena::console
