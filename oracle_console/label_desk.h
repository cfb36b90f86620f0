// The labeling model shared by the ncurses console and the scripted oracle mode (no ncurses, no
// DDS, no clock of its own: callers pass `now`). It holds
//   the queue    open LabelRequests, oldest first; skipped ones move behind the others;
//   the outbox   decisions waiting out a grace period (undo takes the newest one back), then
//                sent and resent until the learner confirms them with a LabelAck;
//   the journal  every decision, send, confirmation, undo and cancellation, appended (and
//                flushed) before it takes effect, so that after a crash every decision the
//                learner has not confirmed is sent again.
// A decision's life: pending (in the grace period) → sent (written, waiting for the learner) →
// confirmed (a LabelAck for this labeler and episode, whatever its outcome); or pending → undone
// / cancelled (the learner closed the request first: someone else labeled it, or it timed out).
// Only confirmed decisions are done. Requests closed by the learner leave the queue; a pending
// decision for one is cancelled, so this desk never labels an episode someone else already did.
//
// LabelRequests are keyed by (learner_id, slot) and slots are reused: a slot that names another
// episode than before closes the previous one. Inside the desk everything is keyed by episode
// (agent_id, episode_uid).
//
// Memory is bounded: decided episodes leave the tables once confirmed, undone or cancelled (the
// newest `history` stay visible); closed requests are remembered (to ignore late re-deliveries)
// for `tombstone_s` or the newest `max_tombstones`, whichever is fewer.
//
// So is the journal: it is compacted (rewritten with only what a replay needs: the decisions not
// confirmed yet, and the finished ones replay still shows or remembers as closed, one record
// each) when the desk opens it and whenever it grows past `journal_compact_bytes` and twice what
// the last compaction left. Its size after a compaction is at most
//   (2 × open decisions + history + max_tombstones) × the longest record (~45 bytes + the ids),
// and between compactions at most max(journal_compact_bytes, 2 × that) plus one record.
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
  double grace_s = 5.0;  // a decision waits this long in the outbox (0: due at once)
  // An unconfirmed Label is written again this often (and at once when a learner is seen to have
  // restarted); (0, 3600].
  double resend_s = 2.0;
  std::string journal_path;       // "" = no journal (tests, scripted runs that need none)
  size_t history = 10;            // decisions kept visible
  double tombstone_s = 600;       // how long a closed request is remembered; > 0
  size_t max_tombstones = 10000;  // and at most this many; >= 1
  // The journal is compacted while running once it is this long (and twice what the last
  // compaction left); 0 = only when opened; else [4 KiB, 1 GiB].
  uint64_t journal_compact_bytes = uint64_t{4} << 20;
  RewriteHook rewrite_hook;  // tests: called between the steps of each compaction
};
Status ValidateDeskOptions(const DeskOptions& o);

struct QueuedRequest {
  LabelRequestMsg request;
  Clock::time_point received;
  bool skipped = false;
};

enum class EntryState { kPending, kSent, kConfirmed, kUndone, kCancelled };
const char* EntryStateName(EntryState s);

struct DecisionEntry {
  Key key;
  std::string instr_id;
  bool success = false;
  EntryState state = EntryState::kPending;
  Clock::time_point decided;
  Clock::time_point due;
  Clock::time_point last_sent;  // kSent: the last write (replayed: the epoch, so due at once)
  int sends = 0;                // writes by this process
  bool sent_before_restart = false;
  bool resend_now = false;              // a learner restarted since the last write
  std::optional<LabelOutcome> outcome;  // kConfirmed by a LabelAck (none: no ack channel)
  std::string closed_by;                // kSent: who the learner said closed the request
  bool kept_ours = false;  // kDuplicate, but the request was closed by this labeler: ours counted
  std::string note;        // e.g. "taken by console-2", "replayed from journal"
};
// What a screen says about a decision: "pending, undo with u", "sent, waiting for learner",
// "confirmed", "taken by another console", "learner did not know it", ... (and the note).
std::string EntryText(const DecisionEntry& e);

// How many entries each in-memory table holds (tests of bounded memory).
struct DeskSizes {
  size_t queue = 0, decisions = 0, tombstones = 0, tombstone_order = 0, taken = 0, skip_order = 0, slots = 0,
         learners = 0, confirm_times = 0, warnings = 0;
  size_t journal_digest = 0;  // what the journal's compaction keeps track of
};

// The journal's compactions in this process.
struct JournalStats {
  uint64_t compactions = 0;
  uint64_t last_before_bytes = 0, last_after_bytes = 0;  // the file's length around the last one
  uint64_t last_records = 0;                             // records it wrote
  double last_ms = 0;                                    // how long it took
};

class LabelDesk {
 public:
  // Opens (creating if needed) and locks the journal and replays it: decisions never sent come
  // back as due at once, sent but unconfirmed ones as due for a resend at once. A damaged tail is
  // cut off and reported in `warnings()`, never fatal. Error: bad options, a journal that cannot
  // be opened or is locked by another process.
  static Result<std::unique_ptr<LabelDesk>> Open(const DeskOptions& options, Clock::time_point now);

  // A LabelRequest sample: open → queued (unless known); closed → removed, and a pending
  // decision for it cancelled (unless it was this desk's own, already sent).
  void OnRequest(const LabelRequestMsg& r, Clock::time_point now);
  // A LabelAck (for any labeler: others' only tell of the learner's epoch). Confirms this
  // labeler's sent decision for the episode: journaled, then kConfirmed with the outcome, which
  // is returned. Nothing for acks of other labelers, of unknown or already confirmed decisions,
  // or when the journal write fails (a warning; the decision stays sent and is resent).
  std::optional<LabelOutcome> OnAck(const LabelAckMsg& a, Clock::time_point now);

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
  // The caller is about to write the Label for `key`: journaled first (so that a crash between
  // the two resends it rather than offering it for undo); pending → sent.
  Status MarkSent(const Key& key, Clock::time_point now);
  // Sent, unconfirmed decisions due to be written again (resend_s since the last write, or a
  // learner restarted), oldest first, as Labels; each counts as written now.
  std::vector<LabelMsg> TakeResends(Clock::time_point now);
  // For a desk wired without a LabelAck channel: a written Label counts as confirmed
  // (journaled, outcome unknown). Error unless `key` is sent.
  Status ConfirmUnacked(const Key& key, Clock::time_point now);
  // The earliest time Due() or TakeResends() has something (time_point::max() when nothing).
  Clock::time_point NextWake() const;

  // Views.
  std::vector<const QueuedRequest*> Queue() const;  // unskipped oldest first, then skipped
  const QueuedRequest* Find(const Key& key) const;
  std::vector<const DecisionEntry*> Recent() const;       // newest first, at most options.history
  size_t pending() const;                                 // decisions in the grace period
  size_t unconfirmed() const;                             // sent, waiting for the learner
  long labeled() const { return labeled_; }               // confirmed this session
  double labels_per_minute(Clock::time_point now) const;  // confirmations
  const std::vector<std::string>& warnings() const { return warnings_; }
  const DeskOptions& options() const { return options_; }
  DeskSizes sizes() const;
  const JournalStats& journal_stats() const { return journal_stats_; }
  uint64_t journal_bytes() const { return journal_ ? journal_->size() : 0; }

 private:
  struct Tombstone {
    Clock::time_point at;
    uint64_t epoch = 0;  // a request re-opened by a later learner incarnation is new again
  };
  struct SlotUse {
    Key key;
    uint64_t epoch = 0;
  };
  using SlotKey = std::pair<std::string, uint32_t>;  // (learner id, slot)

  LabelDesk() = default;
  Status Replay(Clock::time_point now);
  DigestLimits Limits() const;
  // Rewrites the journal from the digest (see the top of this file); MaybeCompact when it is due.
  Status Compact(uint64_t wall_ms);
  void MaybeCompact();
  Status Append(JournalEntry::Kind kind, const DecisionEntry& e, uint32_t outcome = 0, uint64_t epoch = 0);
  DecisionEntry* Latest(const Key& key);  // the newest decision for `key`, or null
  const DecisionEntry* Latest(const Key& key) const;
  // The learner closed `key` (closed_by: "" unknown, "timeout", a labeler id): it leaves the
  // queue, is remembered as closed, and a pending decision for it is cancelled (unless closed by
  // this labeler).
  void Close(const Key& key, const std::string& closed_by, uint64_t epoch, Clock::time_point now);
  void Confirm(DecisionEntry* e, std::optional<LabelOutcome> outcome, Clock::time_point now);
  void NoteEpoch(const std::string& learner_id, uint64_t epoch);
  void Bury(const Key& key, uint64_t epoch, Clock::time_point now);
  void Prune(Clock::time_point now);
  void Warn(std::string w);
  LabelMsg ToLabel(const DecisionEntry& e) const;

  DeskOptions options_;
  std::unique_ptr<JournalWriter> journal_;
  std::optional<JournalDigest> digest_;  // with journal_: what the journal holds that replay needs
  uint64_t compacted_bytes_ = 0;         // the journal's length after the last compaction
  JournalStats journal_stats_;
  std::map<Key, QueuedRequest> queue_;
  std::deque<DecisionEntry> decisions_;  // open ones, and the newest `history` finished
  std::map<Key, Tombstone> closed_;      // requests the learner closed (ignore re-deliveries)
  std::deque<std::pair<Clock::time_point, Key>> closed_order_;  // closed_'s insertions, oldest first
  std::map<SlotKey, SlotUse> slots_;                            // open requests' slots
  std::map<std::string, uint64_t> learner_epoch_;               // newest epoch seen per learner
  std::deque<Clock::time_point> confirm_times_;                 // the last minute's, for labels per minute
  std::optional<Clock::time_point> first_confirm_;
  std::vector<std::string> warnings_;
  size_t warnings_dropped_ = 0;
  std::map<Key, QueuedRequest> taken_;  // requests of pending decisions, for Undo to put back
  std::map<Key, uint64_t> skip_order_;  // queued skipped requests: when skipped (orders them)
  uint64_t skips_ = 0;
  long labeled_ = 0;
  uint64_t seq_ = 0;
};

}  // namespace atena::console
