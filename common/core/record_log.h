// A crash-safe, append-only file of typed records: the learner's write-ahead log and the agent's
// outbox. A crash at any point (kill -9 mid-write, power loss before a Sync) leaves a file whose
// valid prefix Open recovers; every record appended before an OK Sync is in that prefix.
//
// File format (all integers little-endian, written byte by byte, so it is the same on any host):
//   header  : 8 bytes "ATENALOG", then 1 byte format version (1)                 = 9 bytes
//   record  : u32 length (of the payload), u8 type, payload[length],
//             u64 checksum = Checksum64(payload, length, seed = Checksum64(length ‖ type, 5))
// The valid prefix ends at the first record whose header or body runs past the end of the file,
// whose length exceeds kMaxLogPayload, or whose checksum does not match; Open cuts everything from
// there on (there is no resynchronisation past a damaged record: what follows it cannot be trusted
// to be whole records).
//
// Errors: Append/Rewrite refuse a payload over kMaxLogPayload (InvalidArgument, nothing written).
// A failed write is cut back to the last whole record (ftruncate) and reported; the log stays
// usable. If that cut fails, or a Sync (fdatasync) fails, the error is sticky: every later call
// returns it, because after a failed fdatasync the kernel may already have dropped the dirty pages
// and nothing appended since can be trusted to be durable. Destroy the log and Open it again: the
// file's valid prefix is recovered from disk.
//
// One writer per file: Open takes an exclusive flock and refuses (FailedPrecondition) a file that
// another open RecordLog holds, in this process or another, because its torn-tail cut would
// destroy a record that writer is appending.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace atena {

inline constexpr uint64_t kMaxLogPayload = 256ull << 20;  // 256 MiB

struct LogRecord {
  uint8_t type = 0;     // caller-defined record kind
  std::string payload;  // opaque bytes
};

struct LogOpenReport {
  long records = 0;         // valid records found
  uint64_t torn_bytes = 0;  // bytes cut off a damaged/torn tail (0 = clean)
  std::string detail;       // why the tail was cut ("" when clean), e.g. "checksum mismatch at byte 1234"
};

class RecordLog {
 public:
  // Opens or creates `path` (its directory must exist; a new file appears atomically with its
  // header, so a crash never leaves a half-made header). Reads every valid record into `existing`
  // (may be null: then they are only counted), cuts a torn or corrupt tail (ftruncate + fsync),
  // removes a temp file left by a Rewrite that crashed before its rename, and positions for
  // appending. A file that is not a record log (bad magic, unknown version, shorter than the
  // header) is refused with Corruption and left untouched. Errors name the path.
  static Result<std::unique_ptr<RecordLog>> Open(const std::string& path, std::vector<LogRecord>* existing,
                                                 LogOpenReport* report = nullptr);
  ~RecordLog();  // closes (no implicit sync)
  RecordLog(const RecordLog&) = delete;
  RecordLog& operator=(const RecordLog&) = delete;

  // Appends one record in a single writev (in the kernel's cache, not durable until Sync).
  Status Append(uint8_t type, std::string_view payload);
  // fdatasync: every record appended before is durable after an OK return.
  Status Sync();
  // Atomically replaces the whole log with `records` (temp file `path + ".tmp"`, fsync, rename,
  // fsync of the directory): compaction after a snapshot. The result is durable on an OK return;
  // Append continues on the new file. If it fails before the rename the old file and this log are
  // unchanged; a failure of the directory fsync after the rename is sticky.
  Status Rewrite(const std::vector<LogRecord>& records);

  uint64_t size_bytes() const { return size_; }  // header included
  long records() const { return records_; }      // records in the file now
  const std::string& path() const { return path_; }

 private:
  RecordLog(std::string path, int fd, uint64_t size, long records)
      : path_(std::move(path)), fd_(fd), size_(size), records_(records) {}

  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
  long records_ = 0;
  Status failed_;  // sticky error (see the file comment); OK while usable
};

}  // namespace atena
