#include "agent/agent_outbox.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>

#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "common/memory/memory_codec.h"
#include "common/memory/memory_store.h"
#include "common/service/records.h"
#include "common/service/wakeup.h"

namespace atena {

namespace {

constexpr uint8_t kRecTrajectory = 1;
constexpr uint8_t kRecAcked = 2;
constexpr uint8_t kRecObservations = 3;  // one episode's observations (memory_codec 'E')
constexpr uint8_t kRecMemoryState = 4;   // one building's own memory at a compaction ('B')
// Observation records (each a few KB) a log may hold before it is compacted into states.
constexpr long kCompactObservations = 1024;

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
  if (writer_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      writer_stop_ = true;
    }
    writer_cv_.notify_all();
    writer_.join();  // after what was handed over is written: a clean exit loses nothing
  }
  if (preds_fd_ >= 0) ::close(preds_fd_);
}

namespace {
// A finished run (every episode done and acknowledged) is history, not something to resume; an
// unfinished one is resumed, refused, or moved aside, as `start` says. Creates the directory.
Status PrepareRunDir(const std::string& dir, const std::string& agent_id, OutboxStart start) {
  namespace fs = std::filesystem;
  const std::string run_path = dir + "/run.json";
  std::error_code ec;
  if (fs::exists(run_path)) {
    auto old = ReadJsonFile(run_path);
    // Checked by type: json::value() throws on a run.json that is not an object (a number, a
    // string: found by tests/fuzz/records_fuzz.cc) or whose "finished" is not a bool, and an
    // exception here ended the agent instead of reporting the file.
    const bool finished = old.ok() && old->is_object() && old->contains("finished") &&
                          (*old)["finished"].is_boolean() && (*old)["finished"].get<bool>();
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
  return Status::Ok();
}
}  // namespace

Status AgentOutbox::OpenRun(const std::string& agent_id, uint64_t stream_fingerprint, long total_episodes) {
  const std::string run_path = dir_ + "/run.json";
  if (std::filesystem::exists(run_path)) {
    ATENA_ASSIGN_OR_RETURN(auto j, ReadJsonFile(run_path));
    try {
      if (j.at("agent_id").get<std::string>() != agent_id)
        return Status::FailedPrecondition(run_path + " belongs to agent '" +
                                          j.at("agent_id").get<std::string>() + "', not '" + agent_id + "'");
      if (j.at("stream_fingerprint").get<uint64_t>() != stream_fingerprint)
        return Status::FailedPrecondition(
            run_path +
            ": the interrupted run streamed other episodes (seed, split, data or --max-episodes "
            "changed); resume with the same settings, or pass --fresh");
      run_id_ = j.at("run_id").get<uint32_t>();
    } catch (const std::exception& e) {
      return Status::Corruption(run_path + ": " + e.what());
    }
    resumed_ = true;
    run_json_ = std::move(j);
    return Status::Ok();
  }
  nlohmann::json j{{"agent_id", agent_id},
                   {"run_id", run_id_},
                   {"stream_fingerprint", stream_fingerprint},
                   {"episodes", total_episodes},
                   {"created_unix_ms", UnixMs()}};
  ATENA_RETURN_IF_ERROR(WriteFileAtomically(run_path, j.dump(2) + "\n"));
  run_json_ = std::move(j);
  return Status::Ok();
}

Status AgentOutbox::OpenPredictions(const std::string& preds_path) {
  // Every complete line; a torn last line (kill -9 mid-write) is cut.
  uint64_t good = 0;
  if (std::filesystem::exists(preds_path)) {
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
    ATENA_ASSIGN_OR_RETURN(preds_, ParsePredictions(arr, preds_path));
  }
  preds_fd_ = ::open(preds_path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (preds_fd_ < 0) return Status::IoError(preds_path + ": cannot open: " + std::strerror(errno));
  if (::ftruncate(preds_fd_, static_cast<off_t>(good)) != 0 || ::lseek(preds_fd_, 0, SEEK_END) < 0)
    return Status::IoError(preds_path + ": cannot cut a torn tail: " + std::strerror(errno));
  return Status::Ok();
}

Status AgentOutbox::ReplayLog(std::map<uint64_t, Prediction>* logged) {
  const std::string where = dir_ + "/outbox.log";
  std::vector<LogRecord> records;
  ATENA_ASSIGN_OR_RETURN(log_, RecordLog::Open(where, &records));
  // An episode's observations count only with its trajectory, the record after them: a kill
  // between the two appends leaves observations of an episode that is not in the outbox, which
  // the resumed run navigates again — with a memory that must not already hold it.
  std::optional<memory::EpisodeObservations> observed;
  for (const auto& r : records) {
    if (r.type == kRecTrajectory) {
      ATENA_ASSIGN_OR_RETURN_WITH(auto m, DecodeTrajectory(r.payload), where);
      const uint64_t uid = m.episode_uid;
      if (observed.has_value() && observed->episode_uid == uid) {
        FeedMemory(*observed);
        ++memory_records_;
      }
      observed.reset();
      (*logged)[m.episode_index] = PredictionOf(m);
      unacked_[uid] = Entry{std::make_shared<const TrajectoryMsg>(std::move(m)), true};
    } else if (r.type == kRecAcked) {
      unacked_.erase(GetU64(r.payload));
      ++acked_records_;
    } else if (r.type == kRecObservations || r.type == kRecMemoryState) {
      if (!has_memory_)
        return Status::FailedPrecondition(where +
                                          ": the run kept a house memory; resume it with one "
                                          "(agent.memory local or shared)");
      if (r.type == kRecObservations) {
        ATENA_ASSIGN_OR_RETURN_WITH(observed, memory::DecodeEpisodeObservations(r.payload, memory_bounds_),
                                    where);
      } else {
        ATENA_ASSIGN_OR_RETURN_WITH(auto m, memory::DecodeBuildingMemory(r.payload, memory_bounds_), where);
        std::string scan = m.scan();
        memory_.insert_or_assign(std::move(scan), std::move(m));
      }
    } else {
      return Status::Corruption(where + ": unknown record type " + std::to_string(r.type));
    }
  }
  return Status::Ok();
}

Result<std::unique_ptr<AgentOutbox>> AgentOutbox::Open(const std::string& dir, const std::string& agent_id,
                                                       uint64_t stream_fingerprint, long total_episodes,
                                                       OutboxStart start,
                                                       const memory::MemoryBounds* memory) {
  std::unique_ptr<AgentOutbox> o(new AgentOutbox());
  o->dir_ = dir;
  if (memory != nullptr) {
    o->has_memory_ = true;
    o->memory_bounds_ = *memory;
  }
  std::random_device rd;
  o->run_id_ = static_cast<uint32_t>(rd());
  if (dir.empty()) return o;

  ATENA_RETURN_IF_ERROR(PrepareRunDir(dir, agent_id, start));
  ATENA_RETURN_IF_ERROR(o->OpenRun(agent_id, stream_fingerprint, total_episodes));
  const std::string preds_path = dir + "/predictions.jsonl";
  ATENA_RETURN_IF_ERROR(o->OpenPredictions(preds_path));
  std::map<uint64_t, Prediction> logged;  // episode index → prediction, for every trajectory in the log
  ATENA_RETURN_IF_ERROR(o->ReplayLog(&logged));
  // A trajectory made durable just before a kill (or a power loss), whose prediction line never
  // was: the prediction follows from the trajectory.
  for (auto it = logged.find(o->preds_.size()); it != logged.end(); it = logged.find(o->preds_.size())) {
    ATENA_RETURN_IF_ERROR(
        WriteAll(o->preds_fd_, PredictionsToJson({it->second})[0].dump() + "\n", preds_path));
    o->preds_.push_back(it->second);
  }
  if (::fdatasync(o->preds_fd_) != 0)
    return Status::IoError(preds_path + ": sync failed: " + std::strerror(errno));
  // A kill -9 between an append and its sync leaves records that the page cache kept but no sync
  // covered; they are about to be published (for the first time), so they must be durable first.
  ATENA_RETURN_IF_ERROR(o->log_->Sync());
  o->recovered_memory_ = o->memory_;
  o->writer_ = std::thread([p = o.get()] { p->WriterLoop(); });
  return o;
}

// Crash consistency: why a kill -9 (or a power loss) at any point leaves a run that --resume
// continues under the same ids without ever showing the learner two trajectories for one uid.
//  - Published implies durable. The sender reads trajectories only through FindDurable and
//    OnDurable, which see an episode only after the fdatasync covering its record returned OK.
//    Open syncs what it recovered before anything is sent.
//  - The durable episodes are a prefix of the handed-over ones. One thread appends, in hand-off
//    order, and RecordLog recovers a valid prefix of what was appended; so a crash leaves
//    episodes 0..k-1 for some k, and the resumed run navigates episode k next under
//    EpisodeUid(run_id, k). Episodes k.. were never durable, hence never published: navigating
//    them again (with other weights, so maybe another trajectory) under the same uid gives the
//    learner its first and only trajectory for that uid.
//  - predictions.jsonl is a prefix of the durable episodes. A line is written only after its
//    trajectory's sync, in episode order; Open cuts a torn line and rebuilds missing lines from
//    the log. Compaction drops only acknowledged trajectories (acknowledged implies published
//    implies durable implies line written) and syncs the lines before dropping them.
// Why a writer thread of the outbox's own and not the sender: the sender blocks for up to
// publish_timeout_s on a full writer and indefinitely while no learner is matched; durability
// bound to it would leave everything navigated during a learner outage lost to a kill, and the
// backlog would hold non-durable episodes. Why append and sync both there (not append on the
// navigation thread, sync here): RecordLog has one writer, and a write() into a file being
// fdatasynced can wait for that sync (the inode lock, pages under writeback), the very block this
// removes; the hand-off is a shared_ptr in a queue.
void AgentOutbox::WriterLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    writer_cv_.wait(lock, [&] { return writer_stop_ || !pending_.empty() || !pending_acks_.empty(); });
    if (pending_.empty() && pending_acks_.empty()) return;  // stopped, nothing left
    std::vector<Pending> batch;
    std::vector<uint64_t> acks;
    batch.swap(pending_);
    acks.swap(pending_acks_);
    if (!failed_.ok()) {  // nothing after a failed sync can be trusted to become durable
      idle_cv_.notify_all();
      continue;
    }
    busy_ = true;
    lock.unlock();
    Status st = WriteBatch(batch, acks);
    std::vector<uint64_t> durable;
    bool compact = false;
    std::vector<std::shared_ptr<const TrajectoryMsg>> keep;
    lock.lock();
    if (st.ok()) {
      for (const auto& b : batch) {
        auto it = unacked_.find(b.m->episode_uid);
        if (it != unacked_.end()) it->second.durable = true;
        durable.push_back(b.m->episode_uid);
      }
      // Not yet durable ones are not in the log yet: they are appended after the rewrite.
      compact = (acked_records_ >= 256 && acked_records_ > 4 * static_cast<long>(unacked_.size())) ||
                memory_records_ >= kCompactObservations;
      if (compact)
        for (const auto& [uid, e] : unacked_)
          if (e.durable) keep.push_back(e.m);
    } else {
      failed_ = st;
    }
    lock.unlock();
    if (!durable.empty()) {
      std::lock_guard<std::mutex> cb(cb_mu_);
      if (on_durable_) on_durable_(durable);
    }
    if (compact) st = Compact(keep);
    lock.lock();
    if (!st.ok() && failed_.ok()) failed_ = st;
    busy_ = false;
    idle_cv_.notify_all();
  }
}

Status AgentOutbox::WriteBatch(const std::vector<Pending>& batch, const std::vector<uint64_t>& acks) {
  // Trajectories first: an acknowledgement taken with this batch may name one of them (it cannot
  // have been published yet, but the log must not read "acked, then sent" either way).
  // An episode's observations go just before its trajectory, under the same sync below: after a
  // crash both are there or neither (RecordLog recovers a prefix, and the trajectory is last).
  for (const auto& b : batch) {
    if (b.seen != nullptr) {
      ATENA_RETURN_IF_ERROR(log_->Append(kRecObservations, memory::EncodeEpisodeObservations(*b.seen)));
      ++memory_records_;
    }
    ATENA_RETURN_IF_ERROR(log_->Append(kRecTrajectory, EncodeTrajectory(*b.m)));
  }
  for (uint64_t uid : acks) {
    ATENA_RETURN_IF_ERROR(log_->Append(kRecAcked, U64(uid)));
    ++acked_records_;
  }
  if (batch.empty()) return Status::Ok();
  std::function<void()> hook;
  {
    std::lock_guard<std::mutex> lock(mu_);
    hook = before_sync_hook_;
  }
  if (hook) hook();
  ATENA_RETURN_IF_ERROR(log_->Sync());
  for (const auto& b : batch)
    if (b.seen != nullptr) FeedMemory(*b.seen);
  // Not synced: until the outbox is compacted the trajectories above are the durable copies, and
  // a start rebuilds a lost line from them (one fsync per batch instead of two).
  std::string lines;
  for (const auto& b : batch) lines += PredictionsToJson({b.p})[0].dump() + "\n";
  return WriteAll(preds_fd_, lines, dir_ + "/predictions.jsonl");
}

Status AgentOutbox::Add(TrajectoryMsg m, const Prediction& p,
                        std::shared_ptr<const memory::EpisodeObservations> seen) {
  auto shared = std::make_shared<const TrajectoryMsg>(std::move(m));
  const uint64_t uid = shared->episode_uid;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!failed_.ok()) return failed_;
    unacked_[uid] = Entry{shared, dir_.empty()};
    if (!dir_.empty()) pending_.push_back(Pending{shared, p, has_memory_ ? std::move(seen) : nullptr});
  }
  preds_.push_back(p);
  if (!dir_.empty()) {
    writer_cv_.notify_one();
    return Status::Ok();
  }
  std::lock_guard<std::mutex> cb(cb_mu_);
  if (on_durable_) on_durable_({uid});
  return Status::Ok();
}

void AgentOutbox::SetOnDurable(std::function<void(const std::vector<uint64_t>&)> on_durable) {
  std::lock_guard<std::mutex> cb(cb_mu_);
  on_durable_ = std::move(on_durable);
}

void AgentOutbox::SetBeforeSyncHookForTest(std::function<void()> hook) {
  std::lock_guard<std::mutex> lock(mu_);
  before_sync_hook_ = std::move(hook);
}

Status AgentOutbox::MarkAcked(uint64_t uid) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (unacked_.erase(uid) == 0 || dir_.empty()) return Status::Ok();
    if (!failed_.ok()) return failed_;
    pending_acks_.push_back(uid);
  }
  writer_cv_.notify_one();
  return Status::Ok();
}

Status AgentOutbox::Flush() {
  std::unique_lock<std::mutex> lock(mu_);
  idle_cv_.wait(lock, [&] {
    return !failed_.ok() || dir_.empty() || (pending_.empty() && pending_acks_.empty() && !busy_);
  });
  return failed_;
}

Status AgentOutbox::Compact(const std::vector<std::shared_ptr<const TrajectoryMsg>>& keep) {
  // The trajectories dropped below are the durable copies of their predictions until now.
  if (::fdatasync(preds_fd_) != 0)
    return Status::IoError(dir_ + "/predictions.jsonl: sync failed: " + std::strerror(errno));
  std::vector<LogRecord> records;
  records.reserve(keep.size() + memory_.size());
  // The memory first: the observations of the kept trajectories are already in these states.
  for (const auto& [scan, m] : memory_)
    records.push_back(LogRecord{kRecMemoryState, memory::EncodeBuildingMemory(m)});
  for (const auto& m : keep) records.push_back(LogRecord{kRecTrajectory, EncodeTrajectory(*m)});
  ATENA_RETURN_IF_ERROR(log_->Rewrite(records));
  acked_records_ = 0;
  memory_records_ = 0;
  return Status::Ok();
}

void AgentOutbox::FeedMemory(const memory::EpisodeObservations& e) {
  // The same rule as the agent's MemoryStore, so the recovered state is the one it had.
  memory::OwnBuildingFor(&memory_, e.scan, memory_bounds_.max_buildings).Feed(e, memory_bounds_);
}

Status AgentOutbox::MarkFinished() {
  if (dir_.empty()) return Status::Ok();
  ATENA_RETURN_IF_ERROR(Flush());
  run_json_["finished"] = true;
  return WriteFileAtomically(dir_ + "/run.json", run_json_.dump(2) + "\n");
}

bool AgentOutbox::IsUnacked(uint64_t uid) const {
  std::lock_guard<std::mutex> lock(mu_);
  return unacked_.count(uid) > 0;
}

std::shared_ptr<const TrajectoryMsg> AgentOutbox::FindDurable(uint64_t uid) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = unacked_.find(uid);
  return it == unacked_.end() || !it->second.durable ? nullptr : it->second.m;
}

std::vector<uint64_t> AgentOutbox::Unacked() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<uint64_t> out;
  out.reserve(unacked_.size());
  for (const auto& [uid, e] : unacked_)
    if (e.durable) out.push_back(uid);
  return out;
}

size_t AgentOutbox::unacked() const {
  std::lock_guard<std::mutex> lock(mu_);
  return unacked_.size();
}

}  // namespace atena
