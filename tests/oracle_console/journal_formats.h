// The console journal's two formats byte by byte, for tests that write journals by hand: today's
// (common/core/record_log.h framing, oracle_console/journal.h) and the first one, which readers
// still accept and the writer converts (oracle_console/journal_legacy.h). LegacyJournalBytes is a
// self-contained copy of the first format's writer (varint length, JournalRecord, Checksum64), so
// the conversion tests read files exactly as a console before the change wrote them.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "common/core/hash.h"
#include "oracle_console/journal.h"
#include "proto/journal.pb.h"

namespace atena::testing {

inline const std::string kLogHeader = std::string("ATENALOG") + '\1';  // record_log.h's header
inline constexpr uint64_t kLogFrameOverhead = 4 + 1 + 8;               // u32 length, u8 type, u64 checksum

inline bool IsRecordLogFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(kLogHeader.size(), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  return in.gcount() == static_cast<std::streamsize>(head.size()) && head == kLogHeader;
}

// A record's bytes, as both formats hold them.
inline std::string RecordBody(const console::JournalEntry& e) {
  proto::JournalRecord rec;
  rec.set_kind(static_cast<proto::JournalKind>(e.kind));
  rec.set_seq(e.seq);
  rec.set_agent_id(e.agent_id);
  rec.set_episode_uid(e.episode_uid);
  rec.set_instr_id(e.instr_id);
  rec.set_success(e.success);
  rec.set_unix_ms(e.unix_ms);
  rec.set_outcome(e.outcome);
  rec.set_learner_epoch(e.learner_epoch);
  rec.set_compacted(e.compacted);
  return rec.SerializeAsString();
}

inline void AppendLe(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

// First format: varint length, the bytes, their Checksum64 (8 bytes, little-endian).
inline std::string LegacyFrame(const std::string& body) {
  std::string out;
  uint64_t n = body.size();
  while (n >= 0x80) {
    out.push_back(static_cast<char>((n & 0x7f) | 0x80));
    n >>= 7;
  }
  out.push_back(static_cast<char>(n));
  out += body;
  AppendLe(Checksum64(body.data(), body.size()), 8, &out);
  return out;
}

// Record-log format: u32 length, u8 type, the bytes, Checksum64 over the bytes seeded with that of
// the length and type.
inline std::string LogFrame(const std::string& body, uint8_t type = console::kJournalRecordType) {
  std::string head;
  AppendLe(body.size(), 4, &head);
  head.push_back(static_cast<char>(type));
  std::string out = head + body;
  AppendLe(Checksum64(body.data(), body.size(), Checksum64(head.data(), head.size())), 8, &out);
  return out;
}

inline std::string LegacyJournalBytes(const std::vector<console::JournalEntry>& entries) {
  std::string out;
  for (const console::JournalEntry& e : entries) out += LegacyFrame(RecordBody(e));
  return out;
}

inline void WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

}  // namespace atena::testing
