// The episodes waiting for a person's label, and what the learner knows of the people labelling.
// Owns: the open requests (each with its LabelRequest slot — the lowest free one, so instances stay
// bounded by the peak number open — and its deadline), the gold checks (which episodes are drawn to
// score labelers, decided by a hash so that a replay or a resend decides the same) and the labeler
// filter (per labeler: gold record, and whether its labels are weighted down or dropped). Builds the
// LabelRequest messages; the service writes them. Saved in and restored from the snapshot.
// Used by the service's worker only, except labelers(), which other threads may call.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "learner/episode_ledger.h"
#include "learner/learner_options.h"
#include "proto/learner_state.pb.h"

namespace atena {

class LabelRequests {
 public:
  using Clock = std::chrono::steady_clock;
  struct Pending {
    TrajectoryMsg traj;
    std::string model_id;
    uint32_t slot = 0;  // LabelRequest instance
    Clock::time_point deadline;
    bool gold = false, truth = false;
    bool score_only = false;        // self-routed gold: adapted on already, the label is scored only
    std::set<std::string> refused;  // labelers the drop filter refused for this episode
  };
  // What a label's labeler is allowed: `refused` (the drop filter turned it away: the episode
  // waits for another labeler) or applied with the learning rate scaled by `lr_scale`.
  struct Verdict {
    bool refused = false;
    bool dropped_now = false;  // refused by this very label (counted), not a resend of a refused one
    double lr_scale = 1.0;
  };
  enum class GoldDraw { kNo, kGold, kUnknown };

  explicit LabelRequests(const LearnerOptions& options) : options_(options) {}

  // Opens a request for `t` (the caller checked none is open for its key), deadline now + timeout.
  Pending& Open(TrajectoryMsg&& t, const std::string& model_id, bool gold, bool truth, bool score_only);
  Pending* Find(const EpisodeKey& key);
  // Removes an open request and frees its slot.
  Pending Close(const EpisodeKey& key);
  std::vector<EpisodeKey> Due(Clock::time_point now) const;
  Clock::time_point NextDeadline(Clock::time_point cap) const;
  const std::map<EpisodeKey, Pending>& open() const { return pending_; }
  size_t size() const { return pending_.size(); }
  bool empty() const { return pending_.empty(); }

  // Whether `t` is drawn for a gold check, and its truth when it is (kUnknown: drawn, but the
  // dataset does not know the episode; `quiet` during a replay: nothing logged).
  GoldDraw DrawGold(const TrajectoryMsg& t, bool* truth, bool quiet);
  // Records `l` against its labeler (received, gold score, filter) and says what may be done with
  // it. REQUIRES: `p` is the open request `l` answers.
  Verdict Judge(const LabelMsg& l, Pending* p, bool quiet);

  LabelRequestMsg RequestMessage(const Pending& p, uint64_t epoch) const;
  LabelRequestMsg CloseMessage(uint32_t slot, const std::string& agent_id, uint64_t uid,
                               const std::string& by, uint64_t epoch) const;

  std::map<std::string, LabelerStats> labelers() const;
  // The most recently active labelers' gold record (labeler/<id>/...), bounded by
  // `labelers_listed` so that a Status stays small however many people have labelled.
  void AppendLabelerCounters(StatusCounters* c) const;

  void SaveTo(proto::LearnerSnapshot* s) const;
  // Restores the open requests (their deadlines start again from now) and labeler records.
  Status RestoreFrom(const proto::LearnerSnapshot& s, const std::string& what);

 private:
  uint32_t AcquireSlot();
  void ScoreGold(LabelerStats* ls, const std::string& labeler_id, bool success, bool truth, bool quiet);
  double HumanLrScale(const LabelerStats& ls) const;
  Clock::time_point Deadline() const;

  const LearnerOptions& options_;
  std::map<EpisodeKey, Pending> pending_;
  std::vector<bool> slots_;  // LabelRequest slots in use
  bool gold_unknown_logged_ = false;
  mutable std::mutex mu_;  // guards labelers_ (read from other threads)
  std::map<std::string, LabelerStats> labelers_;
  uint64_t labeler_clock_ = 0;
};

}  // namespace atena
