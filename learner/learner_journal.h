// The learner's durable state on disk: a write-ahead log of what it accepted (trajectories,
// labels, label timeouts, each start) and a periodic snapshot of everything those records
// changed. The learner appends a record and syncs it before acting on it, so after a kill -9 the
// snapshot plus the log's later records rebuild exactly the state it had; since the update is a
// deterministic function of that sequence, replaying it reproduces the weights bit for bit.
//
// Files in the journal directory:
//   wal.log       common/core/record_log.h framing; each record's payload is its 8-byte sequence
//                 number (little-endian) followed by the body
//   snapshot.pb   proto::LearnerSnapshot (learner/proto/learner_state.proto), replaced atomically;
//                 records with seq <= its last_seq are already in it (a crash between writing
//                 the snapshot and compacting the log replays nothing twice)
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/record_log.h"
#include "common/core/status.h"
#include "proto/learner_state.pb.h"

namespace atena {

inline constexpr uint32_t kLearnerSnapshotFormatVersion = 1;

enum class WalKind : uint8_t {
  kStart = 1,       // body: fingerprint (8) + epoch (8)
  kTrajectory = 2,  // body: TrajectoryRecord
  kLabel = 3,       // body: LabelRecord
  kTimeout = 4,     // body: LabelRecord naming the episode (labeler "timeout")
  // A resend answered without effect; body: one byte, 't' trajectory, 'l' label, 'u' label for
  // no pending episode. Only the counters replay it (not synced on its own: the next batch's
  // sync makes it durable, so a kill can lose the last few counts, never an effect).
  kDuplicate = 5,
};

struct WalEntry {
  uint64_t seq = 0;
  WalKind kind = WalKind::kStart;
  std::string body;
};

struct JournalRecovery {
  std::optional<proto::LearnerSnapshot> snapshot;
  std::vector<WalEntry> entries;   // after the snapshot, in order
  uint64_t last_epoch = 0;         // the newest epoch any start recorded (0: a fresh journal)
  std::vector<std::string> notes;  // e.g. a torn log tail that was cut
};

class LearnerJournal {
 public:
  // Opens or creates `dir`. Refuses (FailedPrecondition) a journal written with another
  // `fingerprint` (method, hyperparameters, base policy): mixing them would replay updates the
  // settings did not make. Corruption for a snapshot that fails its checksum.
  static Result<std::unique_ptr<LearnerJournal>> Open(const std::string& dir, uint64_t fingerprint,
                                                      JournalRecovery* out);
  // Appends a record (not yet durable); returns its sequence number.
  Result<uint64_t> Append(WalKind kind, std::string_view body);
  Status Sync();
  // Writes `s` (fills format version, fingerprint, last_seq, checksum) atomically and compacts
  // the log.
  Status WriteSnapshot(proto::LearnerSnapshot* s);
  long records_since_snapshot() const { return since_snapshot_; }
  uint64_t log_bytes() const { return log_->size_bytes(); }
  const std::string& dir() const { return dir_; }

 private:
  LearnerJournal() = default;
  std::string dir_;
  uint64_t fingerprint_ = 0;
  uint64_t seq_ = 0;
  long since_snapshot_ = 0;
  std::unique_ptr<RecordLog> log_;
};

std::string EncodeStart(uint64_t fingerprint, uint64_t epoch);

}  // namespace atena
