// The labeling model shared by the ncurses console and the scripted oracle mode (no ncurses, no
// DDS, no clock of its own: callers pass `now`). It holds
//   the queue    open LabelRequests, oldest first; skipped ones move behind the others;
//   the outbox   decisions waiting out a grace period (undo takes the newest one back) before
//                they are due to be sent;
//   the journal  every decision, undo and send, appended (and flushed) before it takes effect, so
//                that after a crash the unsent decisions are sent on restart.
// Requests closed by the learner (answered elsewhere, timed out) leave the queue; a pending
// decision for one is cancelled, so this desk never labels an episode someone else already did.
#pragma once

#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/service/messages.h"
#include "oracle_console/journal.h"

namespace atena::console {

using Clock = std::chrono::steady_clock;
using Key = std::pair<std::string, uint64_t>;  // (agent id, episode uid)

struct DeskOptions {
  std::string labeler_id = "console";
  double grace_s = 5.0;      // a decision waits this long in the outbox (0: due at once)
  std::string journal_path;  // "" = no journal (tests, scripted runs that need none)
  size_t history = 10;       // decisions kept visible
};
Status ValidateDeskOptions(const DeskOptions& o);

struct QueuedRequest {
  LabelRequestMsg request;
  Clock::time_point received;
  bool skipped = false;
};

enum class EntryState { kPending, kSent, kUndone, kCancelled };
const char* EntryStateName(EntryState s);

struct DecisionEntry {
  Key key;
  std::string instr_id;
  bool success = false;
  EntryState state = EntryState::kPending;
  Clock::time_point decided;
  Clock::time_point due;
  std::string note;  // e.g. "taken by console-2", "replayed from journal"
};

class LabelDesk {
 public:
  // Opens (creating if needed) the journal and replays it: decisions never marked sent come back
  // as due at once. A damaged tail is cut off and reported in `warnings()`, never fatal.
  static Result<std::unique_ptr<LabelDesk>> Open(const DeskOptions& options, Clock::time_point now);

  // A LabelRequest sample: open → queued (unless known); closed → removed, and a pending
  // decision for it cancelled (unless it was this desk's own, already sent).
  void OnRequest(const LabelRequestMsg& r, Clock::time_point now);

  // Records a decision for a queued request: journaled, then pending until now + grace.
  // Errors: unknown or already decided key; journal write failure (nothing changes then).
  Status Decide(const Key& key, bool success, Clock::time_point now);
  // Leaves a request for later (or for another labeler): it moves behind the unskipped ones.
  Status Skip(const Key& key);
  // Takes back the newest pending decision; its request returns to the queue. Error when no
  // decision is pending any more (sent ones cannot be taken back).
  Result<Key> Undo(Clock::time_point now);

  // Decisions whose grace has expired and that are not sent yet, oldest first, as Labels.
  std::vector<LabelMsg> Due(Clock::time_point now) const;
  // The caller sent the Label for `key`: journaled; the entry becomes kSent.
  Status MarkSent(const Key& key, Clock::time_point now);

  // Views.
  std::vector<const QueuedRequest*> Queue() const;  // unskipped oldest first, then skipped
  const QueuedRequest* Find(const Key& key) const;
  std::vector<const DecisionEntry*> Recent() const;  // newest first, at most options.history
  size_t pending() const;                            // decisions not yet sent
  long labeled() const { return labeled_; }          // sent this session
  double labels_per_minute(Clock::time_point now) const;
  const std::vector<std::string>& warnings() const { return warnings_; }
  const DeskOptions& options() const { return options_; }

 private:
  LabelDesk() = default;
  Status Append(JournalEntry::Kind kind, const DecisionEntry& e);
  DecisionEntry* Latest(const Key& key);  // the newest decision for `key`, or null
  const DecisionEntry* Latest(const Key& key) const;

  DeskOptions options_;
  std::unique_ptr<JournalWriter> journal_;
  std::map<Key, QueuedRequest> queue_;
  std::deque<DecisionEntry> decisions_;        // every decision of this session (and replayed)
  std::map<Key, Clock::time_point> closed_;    // requests the learner closed (ignore re-deliveries)
  std::vector<Clock::time_point> sent_times_;  // for labels per minute
  std::vector<std::string> warnings_;
  std::map<Key, QueuedRequest> taken_;  // requests of pending decisions, for Undo to put back
  std::map<Key, uint64_t> skip_order_;  // queued skipped requests: when skipped (orders them)
  uint64_t skips_ = 0;
  long labeled_ = 0;
  uint64_t seq_ = 0;
};

}  // namespace atena::console
