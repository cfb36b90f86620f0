// What a restarted learner or agent reads back from its state directory: the learner's journal
// (wal.log + snapshot.pb, learner/learner_journal.h) and the agent's outbox (outbox.log,
// predictions.jsonl, run.json, agent/agent_outbox.h), both over common/core/record_log.h, and the
// records in them (common/service/records.h) as the learner's replay decodes and validates them.
//
// Input: parts (tests/fuzz/fuzz_util.h). The first part's first byte chooses:
//   bit 0  learner journal (0) or agent outbox (1)
//   bit 1  the log is framed by RecordLog itself (each further part one record: type byte, then
//          payload; so checksums hold and the decoders see the bytes) or raw (part 1 is the file)
//   bit 2  the last part is snapshot.pb (learner) / predictions.jsonl (agent)
//   bit 3  learner: give the snapshot a valid checksum, format version and fingerprint;
//          agent: the part before the optional predictions is run.json (else a valid one)
// Invariants checked: a state directory that opened once opens again after one more record
// (learner: one more entry; agent: the same episodes handed over).
#include <memory>
#include <string>
#include <vector>

#include "agent/agent_outbox.h"
#include "common/core/hash.h"
#include "common/core/record_log.h"
#include "common/service/records.h"
#include "learner/learner_journal.h"
#include "learner/validate.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
constexpr uint64_t kFingerprint = 0x5eed;
constexpr uint64_t kStreamFingerprint = 0xfeed;
constexpr char kAgent[] = "fuzz-agent";

void WriteFramedLog(const std::string& path, const std::vector<std::string>& records) {
  auto log = atena::RecordLog::Open(path, nullptr);
  if (!log.ok()) Fail("cannot create a record log: " + log.message());
  for (const std::string& r : records) {
    const uint8_t type = r.empty() ? 0 : static_cast<uint8_t>(r[0]);
    (void)(*log)->Append(type, r.empty() ? std::string_view() : std::string_view(r).substr(1));
  }
}

std::string FixedSnapshot(const std::string& bytes) {
  atena::proto::LearnerSnapshot s;
  if (!s.ParseFromString(bytes)) return bytes;
  s.set_format_version(atena::kLearnerSnapshotFormatVersion);
  s.set_fingerprint(kFingerprint);
  s.set_checksum(0);
  std::string body;
  s.SerializeToString(&body);
  s.set_checksum(atena::Checksum64(body.data(), body.size()));
  s.SerializeToString(&body);
  return body;
}

void Learner(const std::string& dir) {
  atena::JournalRecovery rec;
  auto j = atena::LearnerJournal::Open(dir, kFingerprint, &rec);
  if (!j.ok()) {
    if (j.message().empty()) Fail("a refusal without a reason");
    return;
  }
  const auto cfg = atena::fuzz::FuzzPolicyConfig();
  for (const auto& e : rec.entries) {
    if (e.kind == atena::WalKind::kTrajectory) {
      if (auto t = atena::DecodeTrajectory(e.body); t.ok()) (void)atena::ValidateTrajectoryFor(t->traj, cfg);
    } else if (e.kind == atena::WalKind::kLabel || e.kind == atena::WalKind::kTimeout) {
      (void)atena::DecodeLabel(e.body);
    }
  }
  if (!(*j)->Append(atena::WalKind::kDuplicate, "t").ok() || !(*j)->Sync().ok()) return;
  j->reset();
  atena::JournalRecovery again;
  auto k = atena::LearnerJournal::Open(dir, kFingerprint, &again);
  if (!k.ok()) Fail("a journal that opened is refused after one more record: " + k.message());
  if (again.entries.size() != rec.entries.size() + 1) Fail("one more record is not one more entry");
}

void Agent(const std::string& dir) {
  auto o = atena::AgentOutbox::Open(dir, kAgent, kStreamFingerprint, 100, atena::OutboxStart::kResume);
  if (!o.ok()) {
    if (o.message().empty()) Fail("a refusal without a reason");
    return;
  }
  const size_t episodes = (*o)->predictions().size();
  for (uint64_t uid : (*o)->Unacked()) (void)(*o)->FindDurable(uid);
  if (!(*o)->Flush().ok()) return;
  o->reset();
  auto p = atena::AgentOutbox::Open(dir, kAgent, kStreamFingerprint, 100, atena::OutboxStart::kResume);
  if (!p.ok()) Fail("an outbox that opened is refused the second time: " + p.message());
  if ((*p)->predictions().size() != episodes) Fail("a reopened outbox lost or gained episodes");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static atena::fuzz::ScratchDir scratch("records");
  std::vector<std::string> parts = atena::fuzz::SplitParts(data, size, 256);
  const uint8_t mode = parts[0].empty() ? 0 : static_cast<uint8_t>(parts[0][0]);
  parts.erase(parts.begin());
  const bool agent = mode & 1, framed = mode & 2, last_file = mode & 4, extra = mode & 8;
  const std::string dir = (scratch.Fresh() / "state").string();
  std::filesystem::create_directories(dir);

  std::string tail;
  if (last_file && !parts.empty()) {
    tail = std::move(parts.back());
    parts.pop_back();
  }
  if (agent) {
    std::string run = std::string("{\"agent_id\":\"") + kAgent +
                      "\",\"run_id\":3,\"stream_fingerprint\":" + std::to_string(kStreamFingerprint) +
                      ",\"episodes\":100}";
    if (extra && !parts.empty()) {
      run = std::move(parts.back());
      parts.pop_back();
    }
    atena::fuzz::WriteBytes(dir + "/run.json", run);
    if (last_file) atena::fuzz::WriteBytes(dir + "/predictions.jsonl", tail);
  } else if (last_file) {
    atena::fuzz::WriteBytes(dir + "/snapshot.pb", extra ? FixedSnapshot(tail) : tail);
  }
  const std::string log = dir + (agent ? "/outbox.log" : "/wal.log");
  if (framed) {
    WriteFramedLog(log, parts);
  } else if (!parts.empty()) {
    atena::fuzz::WriteBytes(log, parts[0]);
  }
  if (agent) {
    Agent(dir);
  } else {
    Learner(dir);
  }
  return 0;
}
