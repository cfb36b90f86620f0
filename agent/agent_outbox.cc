#include "agent/agent_outbox.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "common/service/records.h"
#include "common/service/wakeup.h"

namespace atena {

namespace {

constexpr uint8_t kRecTrajectory = 1;
constexpr uint8_t kRecAcked = 2;

std::string U64(uint64_t v) {
  std::string s(8, '\0');
  for (int i = 0; i < 8; ++i) s[i] = static_cast<char>((v >> (8 * i)) & 0xff);
  return s;
}
uint64_t GetU64(const std::string& s) {
  uint64_t v = 0;
  for (int i = 0; i < 8 && i < static_cast<int>(s.size()); ++i)
    v |= static_cast<uint64_t>(static_cast<unsigned char>(s[i])) << (8 * i);
  return v;
}

Status WriteAll(int fd, const std::string& bytes, const std::string& path) {
  size_t off = 0;
  while (off < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Status::IoError(path + ": write failed: " + std::strerror(errno));
    off += static_cast<size_t>(n);
  }
  return Status::Ok();
}

Prediction PredictionOf(const TrajectoryMsg& m) {
  Prediction p;
  p.instr_id = m.traj.instr_id;
  p.trajectory = m.path_ids;
  p.pred_obj_id = m.traj.pred_obj_id;
  return p;
}

}  // namespace

uint64_t StreamFingerprint(const std::vector<std::string>& instr_ids, const std::string& dataset,
                           const std::string& split) {
  std::string k = dataset + "|" + split;
  for (const auto& id : instr_ids) k += "|" + id;
  return Checksum64(k.data(), k.size());
}

AgentOutbox::~AgentOutbox() {
  if (preds_fd_ >= 0) ::close(preds_fd_);
}

Result<std::unique_ptr<AgentOutbox>> AgentOutbox::Open(const std::string& dir, const std::string& agent_id,
                                                       uint64_t stream_fingerprint, long total_episodes,
                                                       OutboxStart start) {
  std::unique_ptr<AgentOutbox> o(new AgentOutbox());
  o->dir_ = dir;
  std::random_device rd;
  o->run_id_ = static_cast<uint32_t>(rd());
  if (dir.empty()) return o;

  namespace fs = std::filesystem;
  const std::string run_path = dir + "/run.json";
  std::error_code ec;
  if (fs::exists(run_path)) {
    // A finished run (every episode done and acknowledged) is history, not something to resume.
    auto old = ReadJsonFile(run_path);
    const bool finished = old.ok() && old->value("finished", false);
    if (finished) start = OutboxStart::kFresh;
    if (start == OutboxStart::kRefuseExisting)
      return Status::AlreadyExists("agent state of '" + agent_id + "' exists in " + dir +
                                   ": pass --resume to continue that run or --fresh to start over");
    if (start == OutboxStart::kFresh) {
      const std::string aside = dir + (finished ? ".previous" : ".discarded-" + std::to_string(UnixMs()));
      fs::remove_all(aside, ec);
      fs::rename(dir, aside, ec);
      if (ec) return Status::IoError(dir + ": cannot move the old run aside: " + ec.message());
    }
  }
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create the agent state directory: " + ec.message());
  if (fs::exists(run_path)) {
    auto j = ReadJsonFile(run_path);
    if (!j.ok()) return j.status();
    try {
      if (j->at("agent_id").get<std::string>() != agent_id)
        return Status::FailedPrecondition(run_path + " belongs to agent '" +
                                          j->at("agent_id").get<std::string>() + "', not '" + agent_id + "'");
      if (j->at("stream_fingerprint").get<uint64_t>() != stream_fingerprint)
        return Status::FailedPrecondition(
            run_path +
            ": the interrupted run streamed other episodes (seed, split, data or --max-episodes "
            "changed); resume with the same settings, or pass --fresh");
      o->run_id_ = j->at("run_id").get<uint32_t>();
    } catch (const std::exception& e) {
      return Status::Corruption(run_path + ": " + e.what());
    }
    o->resumed_ = true;
    o->run_json_ = std::move(j).value();
  } else {
    nlohmann::json j{{"agent_id", agent_id},
                     {"run_id", o->run_id_},
                     {"stream_fingerprint", stream_fingerprint},
                     {"episodes", total_episodes},
                     {"created_unix_ms", UnixMs()}};
    ATENA_RETURN_IF_ERROR(WriteFileAtomically(run_path, j.dump(2) + "\n"));
    o->run_json_ = std::move(j);
  }

  // Predictions: every complete line; a torn last line (kill -9 mid-write) is cut.
  const std::string preds_path = dir + "/predictions.jsonl";
  uint64_t good = 0;
  if (fs::exists(preds_path)) {
    std::ifstream in(preds_path, std::ios::binary);
    std::string line;
    nlohmann::json arr = nlohmann::json::array();
    uint64_t off = 0;
    while (std::getline(in, line)) {
      const bool complete = !in.eof();
      off += line.size() + 1;
      if (!complete) break;
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded()) break;
      arr.push_back(std::move(j));
      good = off;
    }
    auto preds = ParsePredictions(arr, preds_path);
    if (!preds.ok()) return preds.status();
    o->preds_ = std::move(preds).value();
  }
  o->preds_fd_ = ::open(preds_path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (o->preds_fd_ < 0) return Status::IoError(preds_path + ": cannot open: " + std::strerror(errno));
  if (::ftruncate(o->preds_fd_, static_cast<off_t>(good)) != 0 || ::lseek(o->preds_fd_, 0, SEEK_END) < 0)
    return Status::IoError(preds_path + ": cannot cut a torn tail: " + std::strerror(errno));

  std::vector<LogRecord> records;
  auto log = RecordLog::Open(dir + "/outbox.log", &records);
  if (!log.ok()) return log.status();
  o->log_ = std::move(log).value();
  std::map<uint64_t, Prediction> logged;  // episode index → prediction, for every trajectory in the log
  for (const auto& r : records) {
    if (r.type == kRecTrajectory) {
      auto m = DecodeTrajectory(r.payload);
      if (!m.ok()) return m.status().WithContext(dir + "/outbox.log");
      const uint64_t uid = m->episode_uid;
      logged[m->episode_index] = PredictionOf(*m);
      o->unacked_[uid] = std::move(m).value();
    } else if (r.type == kRecAcked) {
      o->unacked_.erase(GetU64(r.payload));
      ++o->acked_records_;
    } else {
      return Status::Corruption(dir + "/outbox.log: unknown record type " + std::to_string(r.type));
    }
  }
  // A trajectory made durable just before a kill (or a power loss), whose prediction line never
  // was: the prediction follows from the trajectory.
  for (auto it = logged.find(o->preds_.size()); it != logged.end(); it = logged.find(o->preds_.size())) {
    ATENA_RETURN_IF_ERROR(
        WriteAll(o->preds_fd_, PredictionsToJson({it->second})[0].dump() + "\n", preds_path));
    o->preds_.push_back(it->second);
  }
  if (::fdatasync(o->preds_fd_) != 0)
    return Status::IoError(preds_path + ": sync failed: " + std::strerror(errno));
  return o;
}

Status AgentOutbox::Add(const TrajectoryMsg& m, const Prediction& p) {
  unacked_[m.episode_uid] = m;
  preds_.push_back(p);
  if (dir_.empty()) return Status::Ok();
  ATENA_RETURN_IF_ERROR(log_->Append(kRecTrajectory, EncodeTrajectory(m)));
  ATENA_RETURN_IF_ERROR(log_->Sync());
  // Not synced: until the outbox is compacted the trajectory above is the durable copy, and a
  // start rebuilds a lost line from it (one fsync per episode instead of two).
  return WriteAll(preds_fd_, PredictionsToJson({p})[0].dump() + "\n", dir_ + "/predictions.jsonl");
}

Status AgentOutbox::MarkAcked(uint64_t uid) {
  if (unacked_.erase(uid) == 0) return Status::Ok();
  if (dir_.empty()) return Status::Ok();
  ATENA_RETURN_IF_ERROR(log_->Append(kRecAcked, U64(uid)));
  ++acked_records_;
  if (acked_records_ >= 256 && acked_records_ > 4 * static_cast<long>(unacked_.size())) return Compact();
  return Status::Ok();
}

Status AgentOutbox::Compact() {
  // The trajectories dropped below are the durable copies of their predictions until now.
  if (::fdatasync(preds_fd_) != 0)
    return Status::IoError(dir_ + "/predictions.jsonl: sync failed: " + std::strerror(errno));
  std::vector<LogRecord> keep;
  keep.reserve(unacked_.size());
  for (const auto& [uid, m] : unacked_) keep.push_back(LogRecord{kRecTrajectory, EncodeTrajectory(m)});
  ATENA_RETURN_IF_ERROR(log_->Rewrite(keep));
  acked_records_ = 0;
  return Status::Ok();
}

Status AgentOutbox::MarkFinished() {
  if (dir_.empty()) return Status::Ok();
  run_json_["finished"] = true;
  return WriteFileAtomically(dir_ + "/run.json", run_json_.dump(2) + "\n");
}

const TrajectoryMsg* AgentOutbox::Find(uint64_t uid) const {
  auto it = unacked_.find(uid);
  return it == unacked_.end() ? nullptr : &it->second;
}

std::vector<uint64_t> AgentOutbox::Unacked() const {
  std::vector<uint64_t> out;
  out.reserve(unacked_.size());
  for (const auto& [uid, m] : unacked_) out.push_back(uid);
  return out;
}

}  // namespace atena
