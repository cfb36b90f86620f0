// The console's decision journal: an append-only file of protobuf length-delimited records
// (proto/journal.proto), each followed by a 64-bit checksum of its bytes. Every append is flushed
// (fsync) before the caller acts on it. Reading stops at the first damaged or truncated record and
// reports where; the writer cuts such a tail off before appending.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace atena::console {

struct JournalEntry {
  enum class Kind { kDecided = 1, kUndone = 2, kSent = 3 };
  Kind kind = Kind::kDecided;
  uint64_t seq = 0;
  std::string agent_id;
  uint64_t episode_uid = 0;
  std::string instr_id;
  bool success = false;
  uint64_t unix_ms = 0;
};

struct JournalContents {
  std::vector<JournalEntry> entries;  // the good prefix
  uint64_t good_bytes = 0;            // its length in the file
  std::string damage;                 // "" when the whole file was good; else what and where
};

// A missing file reads as empty.
Result<JournalContents> ReadJournal(const std::string& path);

class JournalWriter {
 public:
  // Opens for appending after truncating the file to `good_bytes` (the prefix ReadJournal kept).
  static Result<std::unique_ptr<JournalWriter>> Open(const std::string& path, uint64_t good_bytes);
  ~JournalWriter();
  Status Append(const JournalEntry& e);  // written and fsync'ed, or an error naming the file

 private:
  JournalWriter() = default;
  int fd_ = -1;
  std::string path_;
};

}  // namespace atena::console
