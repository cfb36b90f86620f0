// The learner role over the channel seam. One worker thread (Run) does everything; the readers'
// callbacks only enqueue and wake it. Per trajectory: validate against the model, route (feedback
// sampler: human or self), and
//   self   apply the update now, publish Weights (when they changed) and the EpisodeAck;
//   human  publish a LabelRequest and park the trajectory; other episodes keep flowing. When its
//          Label arrives the update is applied with the current weights; after `label_timeout_s`
//          the episode falls back to the self label, or is skipped (counted and logged).
// One shared model by default; with `model_per_agent` each agent gets its own copy of the base
// policy, adapted only by its own episodes, published as Weights instance <agent id>.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "common/nav/roles.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/wakeup.h"
#include "learner/learner_state.h"

namespace atena {

// What the learner reads and writes. Endpoints belong to the transport (a dds::Node or LocalTopics);
// the role only borrows them. `status` / `peers` may be null (no heartbeat).
struct LearnerPorts {
  Reader<TrajectoryMsg>* trajectories = nullptr;
  Reader<LabelMsg>* labels = nullptr;
  Writer<LabelRequestMsg>* requests = nullptr;
  Writer<WeightsMsg>* weights = nullptr;
  Writer<AckMsg>* acks = nullptr;
  Writer<StatusMsg>* status = nullptr;
  Reader<StatusMsg>* peers = nullptr;  // agents' heartbeats: a lagging agent gets its weights again
};

struct LearnerOptions {
  std::string learner_id = kRoleLearner;
  bool model_per_agent = false;
  double label_timeout_s = 300;  // how long a human-routed episode waits for its Label
  bool timeout_to_self = true;   // on timeout: true = self label, false = skip the episode
  double status_period_s = 1.0;
  // Agents that lag behind the published version this long get the weights again.
  double republish_after_s = 2.0;
  // > 0: Run returns once this many trajectories are finished (updated, skipped or rejected) and
  // none waits for a label — for scripted benchmarks. 0 = run until stopped.
  long exit_after = 0;
};
Status ValidateLearnerOptions(const LearnerOptions& o);

struct LearnerStats {
  long received = 0;         // trajectories decoded
  long rejected = 0;         // failed validation against the model (never applied)
  long decode_rejected = 0;  // failed decoding / unknown schema (reported by the reader)
  long self_labeled = 0, human_requested = 0, human_answered = 0;
  long timeouts_self = 0, timeouts_skipped = 0;
  long labels_rejected = 0, labels_unmatched = 0;  // bad / for no pending episode (late, duplicate)
  long updates = 0, weights_published = 0, weights_republished = 0, publish_errors = 0;
  long pending_human = 0;              // gauge
  double weights_bytes = 0;            // payload of the last Weights message (tensor values only)
  double first_ms = -1, last_ms = -1;  // learner clock at the first trajectory / last processed
  double adapt_ms_total = 0;
  long finished() const {
    return self_labeled + human_answered + timeouts_self + timeouts_skipped + rejected;
  }
  double episodes_per_s() const {
    const long done = self_labeled + human_answered + timeouts_self + timeouts_skipped;
    return (last_ms > first_ms && done > 1) ? 1000.0 * (done - 1) / (last_ms - first_ms) : 0.0;
  }
  double human_share() const {
    const long routed = self_labeled + human_requested;
    return routed ? static_cast<double>(human_requested) / routed : 0.0;
  }
};

class LearnerService {
 public:
  ~LearnerService();
  // The ports' endpoints must outlive the service.
  static Result<std::unique_ptr<LearnerService>> Create(const model::Policy<float>& base,
                                                        const adapt::AdaptConfig& adapt,
                                                        const adapt::SamplingConfig& sampling,
                                                        const LearnerPorts& ports,
                                                        const LearnerOptions& options);
  // The worker loop: returns once `stop` is set (pending human episodes are abandoned, counted).
  void Run(const std::atomic<bool>& stop);
  // Processes whatever is queued now, without waiting (tests, in-process drivers).
  void Poll();
  LearnerStats stats() const;
  // Shared model only: continue where `state` stopped (the base given to Create must be the
  // state's policy): its version numbering, the sampler's position and the method's own tensors;
  // publishes the weights, so agents running an older version catch up.
  Status ResumeShared(const LearnerState& state);
  // Episodes routed so far by the model serving `model_id` (0 if none): the sampler's position.
  long episodes_routed(const std::string& model_id) const;
  // The model serving `model_id` (nullptr if none yet).
  const LearnerCore* model(const std::string& model_id) const;

 private:
  struct Model {
    std::unique_ptr<LearnerCore> core;
    int seen = 0;  // episodes routed so far (the sampler's stream index)
    WeightsMsg msg;
    std::chrono::steady_clock::time_point published{};
  };
  struct Pending {
    TrajectoryMsg traj;
    std::string model_id;
    uint32_t slot = 0;  // LabelRequest instance
    std::chrono::steady_clock::time_point deadline;
  };
  using Key = std::pair<std::string, uint64_t>;

  explicit LearnerService(const LearnerOptions& options, Writer<StatusMsg>* status);
  void HandleTrajectory(TrajectoryMsg&& m);
  void HandleLabel(const LabelMsg& l);
  void HandlePeer(const StatusMsg& s);
  // The lowest free LabelRequest slot (bounded by the peak number of open requests).
  uint32_t AcquireSlot();
  void CloseRequest(uint32_t slot, const std::string& agent_id, uint64_t uid, const std::string& by);
  void ExpireHuman(std::chrono::steady_clock::time_point now);
  // The model serving `agent_id`'s episodes, and its id.
  Result<Model*> ModelFor(const std::string& agent_id);
  std::string ModelIdFor(const std::string& agent_id) const;
  // Applies the update, publishes weights if they changed, acks the agent.
  void Finish(Model* m, const std::string& model_id, const TrajectoryMsg& t, std::optional<bool> label,
              AckRoute route);
  // Every trajectory is acknowledged once (applied, skipped or rejected), so that a sync agent
  // never waits for an update that will not come. Failures are logged and counted.
  void Acknowledge(const TrajectoryMsg& t, const std::string& model_id, uint64_t weights_version,
                   bool updated, AckRoute route);
  // Acks and label requests must not be lost: retried while a KEEP_ALL writer is full.
  template <typename T>
  Status WriteReliably(Writer<T>* w, const T& m, const std::string& what);
  void PublishWeights(Model* m, const std::string& model_id);
  void PublishStatus(bool force);
  double NowMs() const;

  std::unique_ptr<model::Policy<float>> base_;
  adapt::AdaptConfig adapt_;
  adapt::SamplingConfig sampling_;
  LearnerPorts ports_;
  LearnerOptions options_;
  Wakeup wake_;
  std::map<std::string, Model> models_;
  std::map<Key, Pending> pending_;
  std::vector<bool> slots_;  // LabelRequest slots in use
  mutable std::mutex stats_mu_;
  LearnerStats stats_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  Heartbeat heartbeat_;
  const std::atomic<bool>* stop_ = nullptr;  // Run's, so that a retried write gives up on stop
};

}  // namespace atena
