#include "learner/learner_journal.h"

#include <chrono>
#include <cstring>
#include <filesystem>

#include "common/core/hash.h"
#include "common/core/json_file.h"

namespace atena {

namespace {

void PutU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
uint64_t GetU64(std::string_view s) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(static_cast<unsigned char>(s[i])) << (8 * i);
  return v;
}

uint64_t SnapshotChecksum(proto::LearnerSnapshot s) {
  s.set_checksum(0);
  std::string bytes;
  s.SerializeToString(&bytes);
  return Checksum64(bytes.data(), bytes.size());
}

std::string Hex(uint64_t v) {
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

std::string EncodeStart(uint64_t fingerprint, uint64_t epoch) {
  std::string s;
  PutU64(&s, fingerprint);
  PutU64(&s, epoch);
  return s;
}

Result<std::unique_ptr<LearnerJournal>> LearnerJournal::Open(const std::string& dir, uint64_t fingerprint,
                                                             JournalRecovery* out) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError("learner journal " + dir + ": cannot create the directory: " + ec.message());
  std::unique_ptr<LearnerJournal> j(new LearnerJournal());
  j->dir_ = dir;
  j->fingerprint_ = fingerprint;
  JournalRecovery rec;
  const std::string snap_path = dir + "/snapshot.pb";
  const auto mismatch = [&](uint64_t found) {
    return Status::FailedPrecondition("learner journal " + dir +
                                      " was written by a learner with other settings (fingerprint " +
                                      Hex(found) + ", this learner's is " + Hex(fingerprint) +
                                      ": method, hyperparameters, sampling or checkpoint differ); move it "
                                      "away or give another state directory");
  };
  if (std::filesystem::exists(snap_path)) {
    ATENA_ASSIGN_OR_RETURN(auto bytes, ReadTextFile(snap_path));
    proto::LearnerSnapshot s;
    if (!s.ParseFromString(bytes))
      return Status::Corruption(snap_path + ": not a learner snapshot (protobuf parse failed)");
    if (s.format_version() != kLearnerSnapshotFormatVersion)
      return Status::Corruption(snap_path + ": snapshot format version " +
                                std::to_string(s.format_version()) + ", this build reads " +
                                std::to_string(kLearnerSnapshotFormatVersion));
    if (SnapshotChecksum(s) != s.checksum()) return Status::Corruption(snap_path + ": checksum mismatch");
    if (s.fingerprint() != fingerprint) return mismatch(s.fingerprint());
    j->seq_ = s.last_seq();
    rec.last_epoch = s.epoch();
    rec.snapshot = std::move(s);
  }
  std::vector<LogRecord> records;
  LogOpenReport report;
  auto log = RecordLog::Open(dir + "/wal.log", &records, &report);
  if (!log.ok()) return log.status();
  j->log_ = std::move(log).value();
  if (report.torn_bytes > 0)
    rec.notes.push_back("cut " + std::to_string(report.torn_bytes) + " bytes of a torn log tail (" +
                        report.detail + "); those records were never acknowledged");
  const uint64_t after = rec.snapshot ? rec.snapshot->last_seq() : 0;
  for (auto& r : records) {
    if (r.payload.size() < 8)
      return Status::Corruption(dir + "/wal.log: a record without its sequence number");
    WalEntry e;
    e.seq = GetU64(r.payload);
    e.kind = static_cast<WalKind>(r.type);
    e.body = r.payload.substr(8);
    if (e.kind < WalKind::kStart || e.kind > WalKind::kDuplicate)
      return Status::Corruption(dir + "/wal.log: record " + std::to_string(e.seq) + " of unknown kind " +
                                std::to_string(r.type));
    j->seq_ = std::max(j->seq_, e.seq);
    if (e.kind == WalKind::kStart) {
      if (e.body.size() != 16) return Status::Corruption(dir + "/wal.log: a start record of the wrong size");
      if (GetU64(e.body) != fingerprint) return mismatch(GetU64(e.body));
      rec.last_epoch = std::max(rec.last_epoch, GetU64(std::string_view(e.body).substr(8)));
    }
    if (e.seq <= after) continue;  // already in the snapshot
    rec.entries.push_back(std::move(e));
  }
  j->since_snapshot_ = static_cast<long>(rec.entries.size());
  if (out) *out = std::move(rec);
  return j;
}

Result<uint64_t> LearnerJournal::Append(WalKind kind, std::string_view body) {
  std::string payload;
  payload.reserve(8 + body.size());
  PutU64(&payload, seq_ + 1);
  payload.append(body);
  ATENA_RETURN_IF_ERROR(log_->Append(static_cast<uint8_t>(kind), payload));
  ++since_snapshot_;
  return ++seq_;
}

Status LearnerJournal::Sync() { return log_->Sync(); }

Status LearnerJournal::WriteSnapshot(proto::LearnerSnapshot* s) {
  s->set_format_version(kLearnerSnapshotFormatVersion);
  s->set_fingerprint(fingerprint_);
  s->set_last_seq(seq_);
  s->set_saved_unix_ms(static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                 std::chrono::system_clock::now().time_since_epoch())
                                                 .count()));
  s->set_checksum(SnapshotChecksum(*s));
  std::string bytes;
  if (!s->SerializeToString(&bytes)) return Status::Internal(dir_ + ": snapshot serialization failed");
  ATENA_RETURN_IF_ERROR(WriteFileAtomically(dir_ + "/snapshot.pb", bytes));
  // The snapshot holds every record so far: the log restarts empty. A crash before this rewrite
  // leaves records the next start skips by sequence number.
  ATENA_RETURN_IF_ERROR(log_->Rewrite({}));
  since_snapshot_ = 0;
  return Status::Ok();
}

}  // namespace atena
