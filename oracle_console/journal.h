// A labeler's decision journal: a common/core/record_log.h file whose records (one record type,
// kJournalRecordType) each hold one proto/journal.proto JournalRecord, appended to and now and
// then compacted. Every append is flushed (fdatasync) before the caller acts on it. Reading stops
// at the first damaged or truncated record and reports where; the writer cuts such a tail off
// before appending. Compaction (JournalWriter::Rewrite) replaces the file by a new one holding
// only what a replay needs (JournalDigest): written beside it, fsync'ed, renamed over it, the
// directory fsync'ed, so that a crash at any point leaves either the old or the new journal, each
// complete.
// Older journals are in the first format (oracle_console/journal_legacy.h: no header, varint
// framing): the readers accept both, and the writer rewrites such a file in the record-log format
// (the same way, atomically) before it appends to it, so a journal is converted on its first open.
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

#include "common/core/record_log.h"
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

// The record type of every record in a record-log journal: the JournalRecord inside says what
// kind of record it is (one decoder for both formats; another type would be another encoding).
inline constexpr uint8_t kJournalRecordType = 1;

struct JournalScan {
  uint64_t records = 0;     // good records visited
  uint64_t good_bytes = 0;  // the good prefix's length in the file (the record-log header included)
  std::string damage;       // "" when the whole file was good; else what and where
  bool legacy = false;      // the file is in the first format (a missing or empty file is not)
};

// Visits the good records in order, reading the file in chunks (memory stays bounded by the
// longest record, not the file), in either format; takes no lock and changes nothing. A missing
// file reads as empty. Error: the file cannot be read, or is a record log of another version.
Result<JournalScan> ScanJournal(const std::string& path,
                                const std::function<void(const JournalEntry&)>& visit);

struct JournalContents {
  std::vector<JournalEntry> entries;  // the good prefix
  uint64_t good_bytes = 0;            // its length in the file
  std::string damage;                 // "" when the whole file was good; else what and where
  bool legacy = false;                // the file is in the first format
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

  // Opens (creating an empty file) and locks `path`; nothing is cut or converted. Error when
  // another writer holds it (also one that replaced the file meanwhile): FailedPrecondition. The
  // lock holder removes a TempPath left by a rewrite that crashed before its rename (the journal
  // itself is complete then): see removed_temp().
  static Result<std::unique_ptr<JournalWriter>> Lock(const std::string& path);
  // Lock, then CutTail(good_bytes).
  static Result<std::unique_ptr<JournalWriter>> Open(const std::string& path, uint64_t good_bytes);
  ~JournalWriter();
  // Keeps the file's first `good_bytes` (the prefix a scan kept, in the file's format; a record
  // that does not end within it goes). Error (FailedPrecondition) when the file is shorter. The
  // first call after Lock rewrites the kept records into a new record-log file, as Rewrite does
  // (`hook`, tests, called after each step), and so converts a first-format journal; the
  // appends then go to that file. A later call with nothing to cut does nothing.
  Status CutTail(uint64_t good_bytes, const RewriteHook& hook = nullptr);
  // Written and fdatasync'ed, or an error naming the file (then the record is not in the file).
  // After Lock alone, CutTail(size()) first. A failed sync fails every later Append too (the
  // kernel may have dropped what it held: see record_log.h); a writer opened anew recovers.
  Status Append(const JournalEntry& e);
  // Replaces the journal by one holding `records` (crash-safe, see the top of this file); appends
  // go to the new file from then on. On an error before the rename the old journal stays as it
  // was (and in use); after it (the directory could not be fsync'ed) the new one is in use and
  // every later Append fsyncs the directory first, failing until it can. `hook` (tests) is called
  // after each step. The new file is a RecordLog opened on TempPath and renamed over `path`
  // (RecordLog::Rewrite has no steps to stop a test between).
  Status Rewrite(const std::vector<JournalEntry>& records, const RewriteHook& hook = nullptr);

  uint64_t size() const { return size_; }          // the file's length in bytes
  uint64_t rewrites() const { return rewrites_; }  // Rewrites that replaced the file (not CutTail's)
  bool removed_temp() const { return removed_temp_; }

 private:
  JournalWriter() = default;
  Status SyncDir();
  // A new, locked, empty record log at TempPath (a leftover there removed first).
  Result<std::unique_ptr<RecordLog>> StartRewrite(const char* what);
  // Syncs `next`, renames it over the journal, makes it the append target and syncs the
  // directory; on an error before the rename removes it (the journal is unchanged).
  // `count`: a Rewrite (counted in rewrites()).
  Status FinishRewrite(std::unique_ptr<RecordLog> next, const char* what, const RewriteHook& hook,
                       bool count);
  Status Abandon(std::unique_ptr<RecordLog> next, const char* what, const Status& why);
  // The append target's error as the journal's: its code, the journal's name (not TempPath's).
  Status Named(const Status& st) const;
  Result<uint64_t> FileSize() const;

  int lock_fd_ = -1;                // Lock's hold on the file it found, until the first rewrite
  std::unique_ptr<RecordLog> log_;  // from then on: the journal (opened as TempPath, renamed)
  std::string path_;
  uint64_t size_ = 0;
  uint64_t rewrites_ = 0;
  bool dir_unsynced_ = false;
  bool removed_temp_ = false;
};

}  // namespace atena::console
