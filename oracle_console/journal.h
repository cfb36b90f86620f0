// A labeler's decision journal: an append-only file of protobuf length-delimited records
// (proto/journal.proto), each followed by a 64-bit checksum of its bytes. Every append is flushed
// (fsync) before the caller acts on it. Reading stops at the first damaged or truncated record and
// reports where; the writer cuts such a tail off before appending. One process at a time: the
// writer holds an exclusive lock on the file for its lifetime.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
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
};

struct JournalScan {
  uint64_t records = 0;     // good records visited
  uint64_t good_bytes = 0;  // the good prefix's length in the file
  std::string damage;       // "" when the whole file was good; else what and where
};

// Visits the good records in order, reading the file in chunks (memory stays bounded by the
// longest record, not the file). A missing file reads as empty.
Result<JournalScan> ScanJournal(const std::string& path, const std::function<void(const JournalEntry&)>& visit);

struct JournalContents {
  std::vector<JournalEntry> entries;  // the good prefix
  uint64_t good_bytes = 0;            // its length in the file
  std::string damage;                 // "" when the whole file was good; else what and where
};
// ScanJournal collected into memory (tests, tools).
Result<JournalContents> ReadJournal(const std::string& path);

class JournalWriter {
 public:
  // Opens (creating) and locks `path`; nothing is cut. Error when another writer holds it.
  static Result<std::unique_ptr<JournalWriter>> Lock(const std::string& path);
  // Lock, then CutTail(good_bytes).
  static Result<std::unique_ptr<JournalWriter>> Open(const std::string& path, uint64_t good_bytes);
  ~JournalWriter();
  // Truncates the file to `good_bytes` (the prefix a scan kept). Error when the file is shorter.
  Status CutTail(uint64_t good_bytes);
  Status Append(const JournalEntry& e);  // written and fsync'ed, or an error naming the file

 private:
  JournalWriter() = default;
  int fd_ = -1;
  std::string path_;
};

}  // namespace atena::console
