// An agent's durable run: what survives a kill -9 so that a restarted agent (--resume) continues
// at the next episode under the same episode ids and loses nothing it had published.
//   run.json           agent id, run id (the upper half of every episode uid), the stream's
//                      fingerprint (a resumed run must stream the same episodes), episode count
//   outbox.log         common/core/record_log.h: each finished trajectory (synced before it is
//                      published), then an "acknowledged" record once the learner has it durably;
//                      with a house memory, the episode's observations just before its trajectory
//                      (one fdatasync covers both: the memory and the outbox never disagree on
//                      which episodes happened); compacted when acknowledged records dominate or
//                      observations pile up, the memory then kept as one state per building
//   predictions.jsonl  one prediction per durable episode, in order (atena-eval's entries)
// Without a directory the outbox lives in memory only (in-process runs, tests).
//
// The navigation thread never does I/O here: Add and MarkAcked only change memory and queue work
// for the outbox's writer thread, which appends, fdatasyncs, writes the prediction lines, appends
// acknowledgement records and compacts. A trajectory is handed to the sender (OnDurable,
// FindDurable) only after the fdatasync that covers it returned OK. See agent_outbox.cc for why
// this keeps a killed run consistent.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/core/record_log.h"
#include "common/core/status.h"
#include "common/data/predictions.h"
#include "common/memory/house_memory.h"
#include "common/service/messages.h"

namespace atena {

enum class OutboxStart {
  kRefuseExisting,  // a previous run's state is an error (it would be overwritten)
  kResume,          // continue it (or start fresh when there is none)
  kFresh,           // discard it and start a new run
};

class AgentOutbox {
 public:
  // `dir` "" = in memory. `stream_fingerprint` identifies the episode stream (order included).
  // `memory`: the house memory's bounds when the agent keeps one (its observations are then
  // journaled with each episode), null otherwise. A log holding memory records opened without
  // bounds is refused (the run kept a memory: resume it with one).
  static Result<std::unique_ptr<AgentOutbox>> Open(const std::string& dir, const std::string& agent_id,
                                                   uint64_t stream_fingerprint, long total_episodes,
                                                   OutboxStart start,
                                                   const memory::MemoryBounds* memory = nullptr);
  // The agent's own house memory as the durable episodes left it (per building), recovered on
  // Open; empty without a memory or a previous run.
  const std::map<std::string, memory::BuildingMemory>& recovered_memory() const { return recovered_memory_; }
  uint32_t run_id() const { return run_id_; }
  bool resumed() const { return resumed_; }
  // Episodes handed over so far, durable or not (the next one to navigate is
  // predictions().size()). Only the thread that calls Add may read it.
  const std::vector<Prediction>& predictions() const { return preds_; }
  // Hands a finished episode over; returns at once (no I/O). The writer thread makes it durable
  // (the trajectory, then its prediction line) and then reports it to OnDurable. Fails only with
  // the writer's sticky error (then nothing handed over since is durable: the run must stop).
  // `seen`: the episode's observations for the house memory (null without one), journaled in the
  // same durable step as the trajectory.
  Status Add(TrajectoryMsg m, const Prediction& p,
             std::shared_ptr<const memory::EpisodeObservations> seen = nullptr);
  // Called with the uids that just became durable, in episode order, on the writer thread (in
  // memory: at once, on the caller's). Replaced (or cleared with {}) safely at any time: a call in
  // progress finishes first.
  void SetOnDurable(std::function<void(const std::vector<uint64_t>&)> on_durable);
  // The learner has the episode durably: it need not be resent. The record is written by the
  // writer thread, not synced (a lost mark costs one resend, answered as a duplicate).
  Status MarkAcked(uint64_t uid);
  bool IsUnacked(uint64_t uid) const;
  // The trajectory, while it is durable and unacknowledged; null otherwise (also while it is not
  // yet durable: it must not be published before).
  std::shared_ptr<const TrajectoryMsg> FindDurable(uint64_t uid) const;
  // Durable unacknowledged episode uids, oldest first.
  std::vector<uint64_t> Unacked() const;
  // Unacknowledged episodes, durable or not (what the backlog bound counts).
  size_t unacked() const;
  const std::string& dir() const { return dir_; }
  // Waits until everything handed over is durable and every acknowledgement record is written;
  // the writer's sticky error if that failed.
  Status Flush();
  // Every episode is done and acknowledged: the next start begins a new run (this one is moved
  // to <dir>.previous).
  Status MarkFinished();
  // Tests: runs on the writer thread after a batch is appended and before its fdatasync (a slow
  // disk, or a kill between the append and the sync).
  void SetBeforeSyncHookForTest(std::function<void()> hook);

 private:
  // Open's steps: run.json (this run's id, or the interrupted one's), the predictions file (its
  // torn tail cut), and the log's records replayed (`logged`: the prediction of every trajectory).
  Status OpenRun(const std::string& agent_id, uint64_t stream_fingerprint, long total_episodes);
  Status OpenPredictions(const std::string& preds_path);
  Status ReplayLog(std::map<uint64_t, Prediction>* logged);
  struct Entry {
    std::shared_ptr<const TrajectoryMsg> m;
    bool durable = false;
  };
  struct Pending {
    std::shared_ptr<const TrajectoryMsg> m;
    Prediction p;
    std::shared_ptr<const memory::EpisodeObservations> seen;
  };
  AgentOutbox() = default;
  void WriterLoop();
  // Writer thread, no lock held: one batch made durable (acks, trajectories, sync, lines).
  Status WriteBatch(const std::vector<Pending>& batch, const std::vector<uint64_t>& acks);
  Status Compact(const std::vector<std::shared_ptr<const TrajectoryMsg>>& keep);
  // Feeds one durable episode's observations into memory_ (the store's bounds on buildings too).
  void FeedMemory(const memory::EpisodeObservations& e);

  std::string dir_;
  uint32_t run_id_ = 0;
  bool resumed_ = false;
  nlohmann::json run_json_;
  std::vector<Prediction> preds_;  // the Add caller's thread only
  // The files: the writer thread only, once Open has returned.
  std::unique_ptr<RecordLog> log_;
  int preds_fd_ = -1;
  long acked_records_ = 0;  // in the log since the last compaction
  // The house memory (writer thread once Open has returned): its bounds, the own state the
  // durable records amount to (what a compaction writes), observation records since then.
  bool has_memory_ = false;
  memory::MemoryBounds memory_bounds_;
  std::map<std::string, memory::BuildingMemory> memory_;
  long memory_records_ = 0;
  std::map<std::string, memory::BuildingMemory> recovered_memory_;

  mutable std::mutex mu_;  // guards what follows; never held during I/O
  std::condition_variable writer_cv_, idle_cv_;
  std::map<uint64_t, Entry> unacked_;  // uid order = episode order within a run
  std::vector<Pending> pending_;       // handed over, not yet taken by the writer
  std::vector<uint64_t> pending_acks_;
  bool busy_ = false;  // the writer is working on a batch taken from the queues
  bool writer_stop_ = false;
  Status failed_;  // sticky
  std::function<void()> before_sync_hook_;
  std::mutex cb_mu_;  // held while OnDurable runs, so a replaced callback is never called after
  std::function<void(const std::vector<uint64_t>&)> on_durable_;
  std::thread writer_;

 public:
  ~AgentOutbox();
  AgentOutbox(const AgentOutbox&) = delete;
  AgentOutbox& operator=(const AgentOutbox&) = delete;
};

// Identifies an agent's episode stream: the episode ids in order, the dataset and the split.
uint64_t StreamFingerprint(const std::vector<std::string>& instr_ids, const std::string& dataset,
                           const std::string& split);

}  // namespace atena
