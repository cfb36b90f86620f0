// A labeler's decision journal: a file of protobuf length-delimited records (proto/journal.proto),
// each followed by a 64-bit checksum of its bytes, appended to and now and then compacted. Every
// append is flushed (fsync) before the caller acts on it. Reading stops at the first damaged or
// truncated record and reports where; the writer cuts such a tail off before appending.
// Compaction (JournalWriter::Rewrite) replaces the file by a new one holding only what a replay
// needs (JournalDigest): written beside it, fsync'ed, renamed over it, the directory fsync'ed, so
// that a crash at any point leaves either the old or the new journal, each complete.
// One process at a time: the writer holds an exclusive lock on the file for its lifetime, moved to
// the new file before it is renamed into place.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/core/status.h"

namespace atena::console {

struct JournalEntry {
  enum class Kind { kDecided = 1, kUndone = 2, kSent = 3, kConfirmed = 4, kCancelled = 5 };
  Kind kind = Kind::kDecided;
  uint64_t seq = 0;
  std::string agent_id;
  uint64_t episode_uid = 0;
  std::string instr_id;
  bool success = false;
  uint64_t unix_ms = 0;
  uint32_t outcome = 0;  // kConfirmed: 1 + LabelOutcome, 0 = confirmed without an acknowledgement
  uint64_t learner_epoch = 0;
  bool compacted = false;  // kConfirmed / kCancelled standing alone for a finished decision (a compaction's)
};

struct JournalScan {
  uint64_t records = 0;     // good records visited
  uint64_t good_bytes = 0;  // the good prefix's length in the file
  std::string damage;       // "" when the whole file was good; else what and where
};

// Visits the good records in order, reading the file in chunks (memory stays bounded by the
// longest record, not the file). A missing file reads as empty.
Result<JournalScan> ScanJournal(const std::string& path,
                                const std::function<void(const JournalEntry&)>& visit);

struct JournalContents {
  std::vector<JournalEntry> entries;  // the good prefix
  uint64_t good_bytes = 0;            // its length in the file
  std::string damage;                 // "" when the whole file was good; else what and where
};
// ScanJournal collected into memory (tests, tools).
Result<JournalContents> ReadJournal(const std::string& path);

// What a replay needs of a journal, kept up to date record by record (memory bounded like the
// desk's): the decisions not finished (decided, perhaps sent), in the order they were decided, and
// the newest finished ones (confirmed, or cancelled before they were sent), in the order they
// finished. An undone decision leaves nothing. A replay shows the newest `history` finished ones
// and remembers, as closed requests, those of the newest `max_tombstones` finished within
// `tombstone_ms` of wall time; nothing else of a finished decision is needed again.
struct DigestLimits {
  size_t history = 10;
  size_t max_tombstones = 10000;
  uint64_t tombstone_ms = 600000;
};

class JournalDigest {
 public:
  using Key = std::pair<std::string, uint64_t>;  // (agent id, episode uid)
  struct Open {
    JournalEntry decided;
    std::optional<JournalEntry> sent;  // its SENT record: written, maybe not received
    uint64_t position = 0;             // the DECIDED record's place in the journal
  };
  struct Finished {
    JournalEntry record;     // the CONFIRMED / CANCELLED record, with the decision's instr_id and success
    uint64_t position = 0;   // its place in the journal
    bool shown = false;      // among the newest `history`
    bool tombstone = false;  // among the newest `max_tombstones`, and recent (as of the wall time asked)
  };

  explicit JournalDigest(DigestLimits limits) : limits_(limits) {}
  void Add(const JournalEntry& e);  // the journal's records, in order

  std::vector<const Open*> open() const;  // by position
  // The finished decisions a replay at wall time `wall_ms` keeps (shown, or a tombstone, or both),
  // in the order they finished.
  std::vector<Finished> Kept(uint64_t wall_ms) const;
  // A journal that replays (at `wall_ms`) as this one: each open decision's DECIDED and SENT
  // records, each kept finished decision as one record marked compacted, in journal order,
  // numbered consecutively up to the highest seq seen (or from 1 when there are more records).
  std::vector<JournalEntry> Compacted(uint64_t wall_ms) const;
  // Drops the finished decisions Kept(wall_ms) would not keep (after a compaction wrote it).
  void Forget(uint64_t wall_ms);

  uint64_t max_seq() const { return max_seq_; }
  size_t size() const { return open_.size() + finished_.size(); }  // entries held

 private:
  void Finish(std::map<Key, Open>::iterator it, const JournalEntry& e);

  DigestLimits limits_;
  std::map<Key, Open> open_;
  std::deque<Finished> finished_;  // oldest first, at most max(history, max_tombstones)
  uint64_t records_ = 0;
  uint64_t max_seq_ = 0;
};

// The steps of a rewrite, for tests that crash between them.
enum class RewriteStep {
  kWritten,    // the new file is written beside the journal, not yet fsync'ed
  kSynced,     // ... and fsync'ed
  kRenamed,    // ... and renamed over the journal, the directory not yet fsync'ed
  kDirSynced,  // ... and the directory fsync'ed; the old file still open and locked
};
using RewriteHook = std::function<void(RewriteStep step, const std::string& temp_path)>;

class JournalWriter {
 public:
  // Where a rewrite writes the new file before renaming it over `path`.
  static std::string TempPath(const std::string& path) { return path + ".compacting"; }

  // Opens (creating) and locks `path`; nothing is cut. Error when another writer holds it (also
  // one that replaced the file meanwhile). The lock holder removes a TempPath left by a rewrite
  // that crashed before its rename (the journal itself is complete then): see removed_temp().
  static Result<std::unique_ptr<JournalWriter>> Lock(const std::string& path);
  // Lock, then CutTail(good_bytes).
  static Result<std::unique_ptr<JournalWriter>> Open(const std::string& path, uint64_t good_bytes);
  ~JournalWriter();
  // Truncates the file to `good_bytes` (the prefix a scan kept). Error when the file is shorter.
  Status CutTail(uint64_t good_bytes);
  Status Append(const JournalEntry& e);  // written and fsync'ed, or an error naming the file
  // Replaces the journal by one holding `records` (crash-safe, see the top of this file); appends
  // go to the new file from then on. On an error before the rename the old journal stays as it
  // was (and in use); after it (the directory could not be fsync'ed) the new one is in use and
  // every later Append fsyncs the directory first, failing until it can. `hook` (tests) is called
  // after each step.
  Status Rewrite(const std::vector<JournalEntry>& records, const RewriteHook& hook = nullptr);

  uint64_t size() const { return size_; }          // the file's length in bytes
  uint64_t rewrites() const { return rewrites_; }  // rewrites that replaced the file
  bool removed_temp() const { return removed_temp_; }

 private:
  JournalWriter() = default;
  Status SyncDir();
  int fd_ = -1;
  std::string path_;
  uint64_t size_ = 0;
  uint64_t rewrites_ = 0;
  bool dir_unsynced_ = false;
  bool removed_temp_ = false;
};

}  // namespace atena::console
