// The agent role over the channel seam: navigates a stream of episodes greedily, publishes one
// Trajectory per episode, and applies the newest Weights of the model it follows — atomically,
// between episodes, never inside one.
//   sync   after publishing, waits for the learner's EpisodeAck of that episode and, when the
//          episode produced new weights, for those weights (the paper's protocol exactly);
//   async  never waits: whatever weights have arrived are applied before the next episode.
#pragma once

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/data/predictions.h"
#include "common/nav/roles.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/wakeup.h"

namespace atena {

// What the agent reads and writes. Endpoints belong to the transport (a dds::Node or LocalTopics);
// the role only borrows them. `status` may be null (no heartbeat).
struct AgentPorts {
  Writer<TrajectoryMsg>* trajectories = nullptr;
  Reader<WeightsMsg>* weights = nullptr;
  Reader<AckMsg>* acks = nullptr;
  Writer<StatusMsg>* status = nullptr;
};

struct AgentOptions {
  std::string agent_id = "agent-1";
  std::string model_id = kSharedModelId;  // followed until the learner's acks name another
  Task dataset = Task::kR2R;              // carried in every trajectory
  bool sync = true;
  double sync_timeout_s = 60;     // per wait (ack, then weights); on expiry: counted, go on
  double status_period_s = 1.0;   // heartbeat
  double publish_timeout_s = 30;  // a blocked trajectory write is retried this long, then fails
  // Trajectories finished while no learner is matched wait here (oldest dropped beyond this,
  // counted and logged) and go out once one appears: a restarted learner gets them.
  int max_backlog = 10000;
  // After the last episode, how long to wait for a learner to appear and take held trajectories,
  // and for it to acknowledge every trajectory sent (a busy learner may be minutes behind).
  double drain_timeout_s = 120;
};
Status ValidateAgentOptions(const AgentOptions& o);

struct AgentStats {
  long episodes = 0;
  long weights_applied = 0;
  long weights_rejected = 0;  // failed validation (logged)
  long weights_stale = 0;     // older than what the agent runs
  long versions_skipped = 0;  // async: versions superseded before the agent looked
  long acks = 0, sync_timeouts = 0, publish_retries = 0;
  long backlogged = 0, backlog_dropped = 0, backlog_left = 0;  // held while no learner was matched
  uint64_t initial_version = 0;                                // weights version of the first episode
  bool unacknowledged = false;  // exited before the learner acknowledged every trajectory
  uint64_t version = 0;
  std::vector<double> nav_ms;     // per episode
  std::vector<double> wait_ms;    // sync: time blocked per episode (0 in async)
  std::vector<double> update_ms;  // sync: trajectory published → updated weights applied
};

class AgentService {
 public:
  // `core`, `graphs` and the ports' endpoints must outlive the service.
  AgentService(AgentCore* core, const GraphSet* graphs, const AgentPorts& ports, const AgentOptions& options);
  ~AgentService();
  AgentService(const AgentService&) = delete;
  AgentService& operator=(const AgentService&) = delete;
  // Runs the episodes in order until done or `stop`. `progress(done, total)` after each one.
  Result<std::vector<Prediction>> Run(const std::vector<const Episode*>& episodes,
                                      const std::atomic<bool>& stop,
                                      const std::function<void(int, int)>& progress = {});
  // Before the first episode: waits up to `timeout_s` for the current weights of the followed
  // model (durable on the wire, so a late agent starts from the learner's current version).
  void AwaitInitialWeights(double timeout_s, const std::atomic<bool>& stop);
  const AgentStats& stats() const { return stats_; }
  const std::string& model_id() const { return options_.model_id; }

 private:
  void DrainWeights();
  void DrainAcks();
  void PublishStatus(const std::string& health, bool force);
  Status Publish(const TrajectoryMsg& m, const std::atomic<bool>& stop);
  Status Write(const TrajectoryMsg& m, const std::atomic<bool>& stop);
  // Waits for the ack of `uid` (and then its weights); false on timeout or stop.
  bool AwaitUpdate(uint64_t uid, const std::atomic<bool>& stop);

  AgentCore* core_;
  const GraphSet* graphs_;
  AgentPorts ports_;
  AgentOptions options_;
  AgentStats stats_;
  Wakeup wake_;
  uint64_t uid_base_ = 0;
  // Newest acks and weights seen (taken from the readers by the drains).
  uint64_t acked_uid_ = 0;
  bool acked_ = false;
  uint64_t acked_version_ = 0;
  Heartbeat heartbeat_;
  TrajectoryMsg msg_;
  std::deque<TrajectoryMsg> backlog_;
  std::map<std::string, WeightsMsg> other_weights_;
};

}  // namespace atena
