// The agent role over the channel seam: navigates a stream of episodes greedily, publishes one
// Trajectory per episode, and applies the newest Weights of the model it follows — atomically,
// between episodes, never inside one.
//   sync   after publishing, waits for the learner's EpisodeAck of that episode and, when the
//          episode produced new weights, for those weights (the paper's protocol exactly);
//   async  never waits: whatever weights have arrived are applied before the next episode.
//
// Nothing finished is lost: each trajectory goes into the AgentOutbox (durable with a state
// directory) before it is published, and stays there until the learner acknowledges that episode
// (it has it in its write-ahead log). A sender thread does every DDS write, so navigation never
// waits on a full writer or an absent learner; when a learner of a new epoch appears (a restart
// or a replacement) every unacknowledged trajectory is sent again, and the learner answers the
// ones it already had as duplicates. Weights are ordered by (learner epoch, version).
//
// With a house memory (options.memory local or shared; the policy must read one), each episode
// navigates with its building's memory as it is then and adds what it observed, journaled with
// the trajectory in the outbox (so a resumed run starts from exactly the memory the interrupted
// one had). Shared: once an episode is durable the building's own state is published on
// atena/house_memory, every peer's state is merged before each episode, and a peer's state that
// names a building or viewpoints this agent's graphs do not have is refused and counted.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "agent/agent_outbox.h"
#include "common/data/predictions.h"
#include "common/memory/memory_store.h"
#include "common/nav/roles.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/reader_pump.h"
#include "common/service/reject.h"
#include "common/service/wakeup.h"

namespace atena {

// What the agent reads and writes. Endpoints belong to the transport (a dds::Node or LocalTopics);
// the role only borrows them. `status` may be null (no heartbeat).
struct AgentPorts {
  Writer<TrajectoryMsg>* trajectories = nullptr;
  Reader<WeightsMsg>* weights = nullptr;
  Reader<AckMsg>* acks = nullptr;
  Writer<StatusMsg>* status = nullptr;
  Reader<StatusMsg>* peers = nullptr;  // heartbeats: another live agent with this id is refused
  // The shared house memory (memory kShared only; both null otherwise).
  Writer<HouseMemoryMsg>* memory_out = nullptr;
  Reader<HouseMemoryMsg>* memory_in = nullptr;
};

struct AgentOptions {
  std::string agent_id = "agent-1";
  std::string model_id = kSharedModelId;  // followed until the learner's acks name another
  Task dataset = Task::kR2R;              // carried in every trajectory
  bool sync = true;
  double sync_timeout_s = 60;     // per wait (ack, then weights); on expiry: counted, go on
  double status_period_s = 1.0;   // heartbeat
  double publish_timeout_s = 30;  // a blocked trajectory write is retried this long, then fails
  // Unacknowledged trajectories the outbox may hold; at the limit navigation pauses until the
  // learner catches up (nothing is ever dropped). Counted in `outbox_full_waits`.
  int max_backlog = 10000;
  // Before the first episode, how long to listen for another live agent with this id.
  double unique_check_s = 1.5;
  // After the last episode, how long to wait for a learner to appear and take held trajectories,
  // and for it to acknowledge every trajectory sent (a busy learner may be minutes behind).
  // Only time with a learner matched counts: an agent partitioned from every learner keeps its
  // trajectories and waits (until stopped) instead of giving up on a learner it cannot reach.
  double drain_timeout_s = 120;
  // A learner matched, trajectories unacknowledged, and no ack at all for this long (or for four
  // times the learner's usual answer time, when it is behind): the oldest of them (up to 64) go
  // out again. Acks are volatile: one written before the agent's
  // reader matched the learner's writer (after a restart, or a partition longer than the
  // participant lease) is never delivered, and the learner answers a resend without applying it
  // twice. A sync agent waiting for a person's label also asks again at this interval.
  double resend_s = 10;
  memory::MemoryMode memory = memory::MemoryMode::kOff;
  memory::MemoryBounds memory_bounds;
  int max_peer_writers = 256;
  std::vector<std::string> memory_ignore_writers;  // peer writers dropped and ignored (an operator's call)
};
Status ValidateAgentOptions(const AgentOptions& o);

struct AgentStats {
  long episodes = 0;
  long weights_applied = 0;
  long weights_rejected = 0;  // failed validation (logged)
  long weights_stale = 0;     // older than what the agent runs
  long versions_skipped = 0;  // async: versions superseded before the agent looked
  long acks = 0, sync_timeouts = 0, publish_retries = 0;
  long resent = 0;             // trajectories sent again (a new learner epoch)
  long duplicate_acks = 0;     // the learner had the episode already
  long outbox_full_waits = 0;  // episodes that waited for room in the outbox
  long backlog_left = 0;       // unacknowledged at exit (kept in the outbox for --resume)
  long resumed_at = 0;         // first episode navigated by this process
  // House memory: own states published, peer states merged, refused (unknown building or
  // viewpoint, undecodable: also in rejected_counters), ignored (memory_ignore_writers).
  long memory_published = 0, memory_peer_states = 0, memory_refused = 0, memory_ignored = 0;
  long memory_restored_viewpoints = 0;
  long memory_published_bytes = 0;  // the states' bytes (memory_codec) of every sample published  // visited
                                    // viewpoints of the own states the state directory gave back
  // The longest `stall_ms` (kept for the summaries that read it).
  double max_stall_ms = 0;
  uint64_t initial_version = 0;  // weights version of the first episode
  bool unacknowledged = false;   // exited before the learner acknowledged every trajectory
  uint64_t version = 0;
  std::vector<double> nav_ms;     // per episode
  std::vector<double> wait_ms;    // sync: time blocked per episode (0 in async)
  std::vector<double> update_ms;  // sync: trajectory published → updated weights applied
  // The navigation thread's time outside Navigate, one sample per episode: from the end of its
  // navigation to the start of the next one's (or the end of the loop). "Async means never
  // blocked" is about this time, so it is wall time, whatever spent it:
  std::vector<double> gap_ms;      // all of it (sync: includes the wait for the update)
  std::vector<double> stall_ms;    // gap_ms less backlog pauses and the sync wait: what no
                                   // documented rule explains: the time "never blocked" bounds
  std::vector<double> handoff_ms;  // handing the finished episode to the outbox and the sender
  std::vector<double> weights_ms;  // reading acks and weights and applying new weights
  std::vector<double> backlog_ms;  // one sample per pause at max_backlog (its whole length)
  // Of stall_ms (Linux, from the thread's schedstat): time runnable but waiting for a CPU (a
  // loaded machine), and what is left once that and the thread's own CPU time are taken off:
  // time it could not run at all (a lock, I/O, a blocking call).
  std::vector<double> cpu_wait_ms;
  std::vector<double> blocked_ms;
};

class AgentService {
 public:
  // `core`, `graphs`, `outbox` and the ports' endpoints must outlive the service.
  AgentService(AgentCore* core, const GraphSet* graphs, const AgentPorts& ports, const AgentOptions& options,
               AgentOutbox* outbox);
  ~AgentService();
  AgentService(const AgentService&) = delete;
  AgentService& operator=(const AgentService&) = delete;
  // Runs the episodes in order, from the outbox's next one, until done or `stop`; returns every
  // prediction of the run (earlier processes' included). `progress(done, total)` after each one.
  // FailedPrecondition when another agent with this id is live.
  Result<std::vector<Prediction>> Run(const std::vector<const Episode*>& episodes,
                                      const std::atomic<bool>& stop,
                                      const std::function<void(int, int)>& progress = {});
  // Before the first episode: waits up to `timeout_s` for the current weights of the followed
  // model (durable on the wire, so a late agent starts from the learner's current version).
  void AwaitInitialWeights(double timeout_s, const std::atomic<bool>& stop);
  AgentStats stats() const {
    AgentStats s = stats_;
    s.weights_rejected += weights_misfit_.load(std::memory_order_relaxed);
    s.memory_published = stats_published_memory_.load(std::memory_order_relaxed);
    s.memory_published_bytes = published_memory_bytes_.load(std::memory_order_relaxed);
    return s;
  }
  // Refused samples by topic and reason (rejected/<topic>/<reason>): the readers' and the
  // agent's own (weights that do not fit the model, acks for episodes it never sent).
  StatusCounters rejected_counters() const;
  const std::string& model_id() const { return options_.model_id; }
  // The house memory (null when off). The navigation thread's: read it after Run returns.
  const memory::MemoryStore* memory() const { return memory_.get(); }

 private:
  // Shared memory: merges the peer states that arrived (validated against the graphs).
  void DrainMemory();
  // Publishes the own state queued for `uid` (once it is durable), if any.
  void PublishMemoryFor(uint64_t uid);
  void DrainWeights();
  void DrainAcks();
  void PublishStatus(const std::string& health, bool force);
  Status CheckUnique(const std::atomic<bool>& stop);
  // Hands `uids` to the sender thread (in order).
  void Enqueue(const std::vector<uint64_t>& uids);
  void SenderLoop();
  // The learner epoch seen grew: everything unacknowledged goes out again.
  void OnEpoch(uint64_t epoch);
  // Whether the weights applied are at least (epoch, version).
  bool HaveWeights(uint64_t epoch, uint64_t version) const;
  // Waits for the final ack of `uid` (and then its weights); false on timeout or stop.
  bool AwaitUpdate(uint64_t uid, const std::atomic<bool>& stop);
  // Run's steps. A resumed run's unacknowledged trajectories first (sync: their updates awaited),
  // and the remembered memory republished.
  void ResumeUnacked(const std::atomic<bool>& stop);
  // Waits while the outbox holds max_backlog unacknowledged trajectories; the ms paused.
  double PauseForBacklog(const std::atomic<bool>& stop);
  // The episode's observations fed to the house memory (null without one); a shared building's
  // new state is queued to go out once the episode is durable.
  Result<std::shared_ptr<const memory::EpisodeObservations>> Remember(const Episode& ep,
                                                                      const Trajectory& traj, uint64_t uid);
  TrajectoryMsg MakeTrajectoryMsg(const Episode& ep, int index, uint64_t uid, Trajectory&& traj) const;
  // Sync mode: waits for the episode's update (timing it); false when stopped meanwhile.
  bool AwaitEpisodeUpdate(const Episode& ep, uint64_t uid, std::chrono::steady_clock::time_point t_end,
                          std::chrono::steady_clock::time_point t_pub, const std::atomic<bool>& stop,
                          double* waited_ms);
  // After the last episode: waits for the learner to acknowledge what is left.
  void DrainToLearner(const std::atomic<bool>& stop);
  void FinalStats();

  AgentCore* core_;
  const GraphSet* graphs_;
  AgentPorts ports_;
  AgentOptions options_;
  AgentStats stats_;
  AgentOutbox* outbox_;
  Wakeup wake_;
  // Acks (this agent's, this run's) and Weights sets taken off the transport as they arrive.
  static constexpr size_t kMaxQueuedAcks = 4096, kMaxQueuedWeights = 8;
  std::unique_ptr<ReaderPump<AckMsg>> ack_pump_;
  std::unique_ptr<ReaderPump<WeightsMsg>> weights_pump_;
  // Final acks seen (uid → the (epoch, version) its update produced), until the sync wait takes it.
  struct Final {
    uint64_t epoch = 0, version = 0;
  };
  std::map<uint64_t, Final> finals_;
  uint64_t weights_epoch_ = 0;  // learner epoch of the weights applied
  uint64_t epoch_seen_ = 0;     // newest learner epoch seen (weights or acks)
  Heartbeat heartbeat_;
  std::map<std::string, WeightsMsg> other_weights_;  // a few other models' newest weights
  uint64_t next_index_ = 0;              // episodes of this run published so far (indices below it are known)
  std::atomic<long> weights_misfit_{0};  // sets that do not fit the network (the pump's thread counts)
  RejectCounts weights_rejects_, ack_rejects_;  // the agent's own refusals (the readers count theirs)
  std::unique_ptr<memory::MemoryStore> memory_;
  RejectCounts memory_rejects_;
  std::set<std::string> memory_ignored_;
  // The sender thread: writes queued trajectories (durable ones, read from the outbox).
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<uint64_t> send_q_;
  std::set<uint64_t> unsent_;  // given up while no learner was matched
  // Own memory states to publish once their episode is durable (uid → the building's state then).
  std::map<uint64_t, HouseMemoryMsg> memory_pending_;
  bool sender_stop_ = false;
  std::atomic<bool> sender_abort_{false};
  std::atomic<long> sent_{0}, publish_retries_{0}, probed_{0}, stats_published_memory_{0};
  std::atomic<long> published_memory_bytes_{0};
  // Steady-clock time of the last ack for this agent (any kind), read by the sender's probe.
  std::atomic<int64_t> last_ack_ns_{0};
  std::chrono::steady_clock::time_point last_probe_{};
  // Under mu_: first send of each unacknowledged trajectory, and a moving average of the time
  // from a send to its first ack (the probe waits at least four times that).
  std::map<uint64_t, std::chrono::steady_clock::time_point> sent_at_;
  double ack_latency_ns_ = 0;
  // Sender thread: resends the oldest unacknowledged trajectories when acks stopped (resend_s).
  void MaybeProbe(std::unique_lock<std::mutex>& lock);
  std::thread sender_;
};

}  // namespace atena
