// The learner's exactly-once memory: what became of each (agent, episode uid) it finished, so that
// a resent trajectory is answered with the same ack instead of being applied again, and a resent
// label is told it is a duplicate. Bounded: the newest `remember` episodes are kept one by one;
// older ones of an agent's run are remembered as "every index below N was done" (an agent numbers
// its episodes in order within a run, uid = run << 32 | index). Saved in and restored from the
// learner's snapshot. No I/O, no locking (the service's worker owns it).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <utility>

#include "common/service/messages.h"
#include "proto/learner_state.pb.h"

namespace atena {

using EpisodeKey = std::pair<std::string, uint64_t>;  // (agent id, episode uid)

class EpisodeLedger {
 public:
  struct Done {
    std::string model_id;
    uint64_t weights_version = 0;
    bool updated = false;
    AckRoute route = AckRoute::kNone;
    bool human = false;  // its label came from a person: a later label is a duplicate
  };

  explicit EpisodeLedger(long remember) : remember_(remember) {}

  // Records (or replaces) what became of `key`; forgets the oldest beyond the bound.
  void Remember(const EpisodeKey& key, Done d);
  // The record of a finished episode still remembered one by one, or null.
  const Done* Find(const EpisodeKey& key) const;
  Done* FindMutable(const EpisodeKey& key);
  // Whether `key` was finished so long ago that only its run's "below N" bound remembers it.
  bool Forgotten(const EpisodeKey& key) const;

  void SaveTo(proto::LearnerSnapshot* s) const;
  // Corruption when a record's route is unknown (`what` names the file).
  Status RestoreFrom(const proto::LearnerSnapshot& s, const std::string& what);

 private:
  long remember_;
  std::map<EpisodeKey, Done> done_;
  std::deque<EpisodeKey> order_;                                          // oldest first
  std::map<std::pair<std::string, uint32_t>, uint64_t> forgotten_below_;  // (agent, run) → index
};

// Which ids the learner may answer. The ack writers hold one instance per id answered, for the
// writer's life, and refuse new ids beyond their limit (deploy/dds/profiles.xml): so ids the
// learner has no business with (refused trajectories, labels for no episode) get answers only
// until kMaxUnverified ids have been answered, and ids with real business always.
class AnsweredIds {
 public:
  static constexpr size_t kMaxUnverified = 32;
  // Whether an answer may go to `id` (`verified`: the id has real business with the learner);
  // records it when it may.
  bool MayAnswer(const std::string& id, bool verified);
  size_t size() const { return ids_.size(); }

 private:
  std::set<std::string> ids_;
};

}  // namespace atena
