// An agent's durable run: what survives a kill -9 so that a restarted agent (--resume) continues
// at the next episode under the same episode ids and loses nothing it had done.
//   run.json           agent id, run id (the upper half of every episode uid), the stream's
//                      fingerprint (a resumed run must stream the same episodes), episode count
//   outbox.log         common/core/record_log.h: each finished trajectory (synced before it is
//                      published), then an "acknowledged" record once the learner has it durably;
//                      compacted when acknowledged records dominate
//   predictions.jsonl  one prediction per finished episode, in order (atena-eval's entries)
// Without a directory the outbox lives in memory only (in-process runs, tests).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/core/record_log.h"
#include "common/core/status.h"
#include "common/data/predictions.h"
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
  static Result<std::unique_ptr<AgentOutbox>> Open(const std::string& dir, const std::string& agent_id,
                                                   uint64_t stream_fingerprint, long total_episodes,
                                                   OutboxStart start);
  uint32_t run_id() const { return run_id_; }
  bool resumed() const { return resumed_; }
  // Episodes finished so far (the next one to navigate is predictions().size()).
  const std::vector<Prediction>& predictions() const { return preds_; }
  // Durably records a finished episode: the trajectory, then its prediction.
  Status Add(const TrajectoryMsg& m, const Prediction& p);
  // The learner has the episode durably: it need not be resent. Not synced (a lost mark costs one
  // resend, which the learner answers as a duplicate).
  Status MarkAcked(uint64_t uid);
  bool IsUnacked(uint64_t uid) const { return unacked_.count(uid) > 0; }
  const TrajectoryMsg* Find(uint64_t uid) const;
  // Unacknowledged episode uids, oldest first.
  std::vector<uint64_t> Unacked() const;
  size_t unacked() const { return unacked_.size(); }
  const std::string& dir() const { return dir_; }
  // Every episode is done and acknowledged: the next start begins a new run (this one is moved
  // to <dir>.previous).
  Status MarkFinished();

 private:
  AgentOutbox() = default;
  Status Compact();

  std::string dir_;
  uint32_t run_id_ = 0;
  bool resumed_ = false;
  std::unique_ptr<RecordLog> log_;
  int preds_fd_ = -1;
  std::vector<Prediction> preds_;
  std::map<uint64_t, TrajectoryMsg> unacked_;  // uid order = episode order within a run
  long acked_records_ = 0;                     // in the log since the last compaction
  nlohmann::json run_json_;

 public:
  ~AgentOutbox();
  AgentOutbox(const AgentOutbox&) = delete;
  AgentOutbox& operator=(const AgentOutbox&) = delete;
};

// Identifies an agent's episode stream: the episode ids in order, the dataset and the split.
uint64_t StreamFingerprint(const std::vector<std::string>& instr_ids, const std::string& dataset,
                           const std::string& split);

}  // namespace atena
