// The learner role over the channel seam. One worker thread (Run) does everything; the readers'
// callbacks only enqueue and wake it. Per trajectory: validate against the model, route (feedback
// sampler: human or self), and
//   self   apply the update now, send the EpisodeAck, and after the batch the changed Weights;
//   human  publish a LabelRequest and park the trajectory; other episodes keep flowing. When its
//          Label arrives the update is applied with the current weights; after `label_timeout_s`
//          the episode falls back to the self label, or is skipped (counted and logged).
// One shared model by default; with `model_per_agent` each agent gets its own copy of the base
// policy, adapted only by its own episodes, published as Weights instance <agent id>.
//
// Durable (`journal_dir` set): every trajectory, label and timeout is appended to the learner's
// write-ahead log and synced before it has any effect or is acknowledged (learner/learner_journal.h);
// a restarted learner rebuilds exactly the state it had, republishes its weights and the open
// label requests under a new epoch, and the agents resend what it never acknowledged.
// Exactly once: each (agent, episode uid) is applied at most once and each episode's label used
// at most once; a duplicate trajectory is acknowledged again with what became of it, a duplicate
// label answered with LabelAck kDuplicate (counted in `duplicate_*`).
//
// The parts it composes, each in its own file: LearnerOptions/LearnerStats (learner_options.h);
// the open label requests, gold checks and labeler filter (label_requests.h); the exactly-once
// record of finished episodes and the ids it may answer (episode_ledger.h); the snapshot's parts
// and the journal fingerprint (learner_snapshot.h); the write-ahead log (learner_journal.h). This
// file keeps the routing, the updates and what is published.
#pragma once

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "common/nav/roles.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/reject.h"
#include "common/service/wakeup.h"
#include "learner/episode_ledger.h"
#include "learner/label_requests.h"
#include "learner/learner_journal.h"
#include "learner/learner_options.h"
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
  Writer<LabelAckMsg>* label_acks = nullptr;  // may be null (no label confirmations: tests)
  Writer<StatusMsg>* status = nullptr;
  Reader<StatusMsg>* peers = nullptr;  // agents' heartbeats: a lagging agent gets its weights again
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
  // The worker loop: returns once `stop` is set. Durable: a final snapshot keeps the episodes
  // still waiting for a label for the next start; otherwise they are abandoned (logged, counted).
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
  // Every labeler seen so far, by id.
  std::map<std::string, LabelerStats> labelers() const;
  // Refused samples by topic and reason (rejected/<topic>/<reason>): the readers' and the
  // learner's own (shape, unknown episode).
  StatusCounters rejected_counters() const;

 private:
  struct Model {
    std::unique_ptr<LearnerCore> core;
    int seen = 0;  // episodes routed so far (the sampler's stream index)
    WeightsMsg msg;
    bool dirty = false;  // updated since its weights were last published
    std::chrono::steady_clock::time_point published{};
  };
  using Key = EpisodeKey;
  using Pending = LabelRequests::Pending;
  using Done = EpisodeLedger::Done;

  explicit LearnerService(const LearnerOptions& options, Writer<StatusMsg>* status);
  void HandlePeer(const StatusMsg& s);
  void CloseRequest(const Pending& p, const std::string& by);
  void ExpireHuman(std::chrono::steady_clock::time_point now);
  void TakeLabels();
  // One round of TakeLabels: journals (one sync) and applies the labels of `incoming` for
  // distinct pending episodes, answers the ones for no pending episode, and leaves a second label
  // for an episode of this round in `*next`. False when the journal failed.
  bool TakeLabelRound(std::vector<LabelMsg>* incoming, std::vector<LabelMsg>* next);
  void TakeTrajectories();
  // The model serving `agent_id`'s episodes, and its id.
  Result<Model*> ModelFor(const std::string& agent_id);
  std::string ModelIdFor(const std::string& agent_id) const;
  uint64_t VersionOf(const std::string& model_id) const;  // 0 if the model does not exist (yet)
  // Applies the update (its weights go out with the batch: PublishChanged) and acks the agent.
  void Finish(Model* m, const std::string& model_id, const TrajectoryMsg& t, std::optional<bool> label,
              AckRoute route, double human_lr_scale = 1.0);
  // Every trajectory is acknowledged (applied, skipped, rejected, or pending a label), so that
  // an agent never waits for an update that will not come. Failures are logged and counted.
  void Acknowledge(const TrajectoryMsg& t, const std::string& model_id, uint64_t weights_version,
                   bool updated, AckRoute route, bool pending = false, bool duplicate = false);
  // Acks and label requests must not be lost: retried while a KEEP_ALL writer is full.
  template <typename T>
  Status WriteReliably(Writer<T>* w, const T& m, const std::string& what);
  void PublishWeights(Model* m, const std::string& model_id);
  // Once per processed batch, each changed model's latest weights: a Weights sample is the whole
  // policy (1.8 MB), and an agent applies only the newest one it has, so publishing every
  // intermediate version of a batch cost each agent a copy it discards (8 async agents: the
  // learner spent most of its time pushing those copies).
  void PublishChanged();
  void PublishStatus(bool force);
  StatusCounters StatusCountersNow(const LearnerStats& st, const ModelRef& model) const;
  double NowMs() const;

  // Rebuilds the state from the journal (snapshot, then the log) without sending anything.
  Status Recover(const JournalRecovery& rec);
  Status ReplayEntry(const WalEntry& e);
  Status RestoreSnapshot(const proto::LearnerSnapshot& s);
  proto::LearnerSnapshot MakeSnapshot() const;
  void MaybeSnapshot(bool force);
  // Appends to the journal (when durable); a failure stops the learner acknowledging anything.
  bool Log(WalKind kind, const std::string& body);
  bool SyncLog();
  // What the learner knows of an episode (pending, done, forgotten), as the ack of a duplicate.
  bool AckIfKnown(const TrajectoryMsg& t);
  // A trajectory that failed decoding (only its identity is known): acknowledged as not
  // applied, so that its agent goes on instead of waiting out its timeout.
  void AnswerRejected(const TrajectoryMsg& t);
  // Counts a resend answered without effect ('t' trajectory, 'l' label, 'u' unmatched label),
  // journaled so that the counts survive a kill.
  void CountDuplicate(char what);
  void ProcessTrajectory(TrajectoryMsg&& t);
  // A trajectory whose model cannot be made (only in a journal written before trajectories were
  // checked first): remembered and acknowledged as rejected.
  void RejectUnmodelled(const TrajectoryMsg& t, const Status& why);
  void ProcessLabel(const LabelMsg& l);
  void ProcessTimeout(const Key& key);
  void SendLabelAck(const LabelMsg& l, LabelOutcome outcome, bool verified = true);
  // A trajectory the model cannot take: answered (as not applied) but neither journaled nor
  // remembered, so that a peer's garbage costs no disk and the same bytes get the same answer.
  void RefuseTrajectory(const TrajectoryMsg& t, Reject why, const std::string& message);
  // Whether an answer may go to `id` (AnsweredIds); a refusal is counted, the first one logged.
  bool MayAnswer(AnsweredIds* answered, const std::string& id, bool verified);
  void PublishRequest(const Pending& p);

  std::unique_ptr<model::Policy<float>> base_;
  uint64_t fingerprint_ = 0;
  std::unique_ptr<LearnerJournal> journal_;
  bool replaying_ = false;  // rebuilding from the journal: nothing is sent
  bool journal_failed_ = false;
  bool snapshots_exact_ = false;
  adapt::AdaptConfig adapt_;
  adapt::SamplingConfig sampling_;
  LearnerPorts ports_;
  LearnerOptions options_;
  LabelRequests requests_{options_};
  EpisodeLedger ledger_{options_.remember_episodes};
  Wakeup wake_;
  std::map<std::string, Model> models_;
  mutable std::mutex stats_mu_;
  LearnerStats stats_;
  RejectCounts trajectory_rejects_, label_rejects_;  // the learner's own refusals
  long duplicate_labels_seen_ = 0;                   // by this process (its log lines are rate-limited)
  AnsweredIds answered_agents_, answered_labelers_;  // ids the ack writers hold
  bool unanswered_logged_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  Heartbeat heartbeat_;
  const std::atomic<bool>* stop_ = nullptr;  // Run's, so that a retried write gives up on stop
};

}  // namespace atena
