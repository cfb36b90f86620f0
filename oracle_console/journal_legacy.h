// The console journal's first on-disk format, read only (oracle_console/journal.h writes the
// record-log format since): no header; each record a base-128 varint length, that many bytes of a
// proto::JournalRecord, then a fixed 8-byte little-endian Checksum64 of those bytes. ScanJournal
// still reads such a file, and the JournalWriter rewrites it in the record-log format when it
// opens it. Internal to journal.cc (and its fuzz and unit tests through ScanJournal).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace atena::console::journal_internal {

// A record longer than this is damage, not data (in either format).
inline constexpr uint64_t kMaxRecordBytes = 1 << 20;

// One frame parsed from the front of a buffer.
struct Frame {
  enum What { kRecord, kNeedMore, kBad } what = kBad;
  size_t consumed = 0;                  // kRecord: the frame's length
  const unsigned char* body = nullptr;  // kRecord: the record's bytes (inside the buffer)
  size_t body_len = 0;
  std::string why;  // kNeedMore: what is missing should the file end here; kBad: what is wrong
};

// Parses a first-format frame at data[0, n): kRecord (checksum verified, body not yet parsed),
// kNeedMore (the buffer ends inside the frame), or kBad.
Frame ParseLegacyFrame(const unsigned char* data, size_t n);

}  // namespace atena::console::journal_internal
