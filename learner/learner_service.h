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
#include "learner/learner_journal.h"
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

// What the learner does with labels of a labeler whose gold accuracy is below the threshold.
enum class LabelerFilter { kOff, kWeight, kDrop };

// Ground truth of an episode (the task's success rule on the dataset's episode, as ScriptedOracle
// computes it); an error = unknown (instr_id or scan not in the dataset): not a gold check. Given
// the message: over DDS the trajectory's path holds no graph indices, only `path_ids`.
using GoldTruth = std::function<Result<bool>(const TrajectoryMsg&)>;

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
  // "" = not durable (in-process runs). Else the journal directory (learner/learner_journal.h).
  std::string journal_dir;
  // Snapshot (and compact the log) after this many records. Methods whose optimiser state lives
  // outside the policy and method tensors (tent, fstta, a persistent optimiser) are never
  // snapshotted: their log is replayed from the start.
  long snapshot_every = 1000;
  // Episodes remembered individually for duplicate acks; older ones of a run are remembered as
  // "everything below index N", which keeps the table bounded.
  long remember_episodes = 4096;
  // Sync the log before acting (false only for benchmarks of what the sync costs).
  bool sync_journal = true;
  // The checkpoint's pre-trained self head (atena-train-head), or null for the fresh head of
  // head_seed; must outlive the service.
  const model::ParamSet<float>* pretrained_head = nullptr;
  // Gold checks: each episode is one with this probability, decided by a hash of (gold_seed,
  // agent, episode uid), so a replay or a resend decides the same. Needs `gold_truth` when > 0.
  // Routed to a person: scored and applied as any label. Routed to self: adapted on as today and
  // also published as an ordinary LabelRequest whose answer is scored only.
  double gold_rate = 0;
  uint64_t gold_seed = 1;
  GoldTruth gold_truth;
  LabelerFilter labeler_filter = LabelerFilter::kOff;
  double labeler_min_gold_accuracy = 0.7;
  long labeler_min_gold_checks = 20;      // no judgement before that many gold checks
  double labeler_gold_hysteresis = 0.05;  // filtered until accuracy >= threshold + this
  int labelers_listed = 32;               // Status lists the most recently active labelers only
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
  long duplicate_trajectories = 0, duplicate_labels = 0;  // seen before: acknowledged, not applied
  long rollbacks = 0;                                     // collapse guard: last good weights restored
  long self_gated = 0;                                    // self-labels left without update by the margin
  long replayed = 0;                                      // log records replayed at start
  long gold_episodes = 0;                                 // episodes that became gold checks (either route)
  long gold_requested = 0;  // of them self-routed: published as label requests to be scored
  long gold_unknown = 0;    // drawn for gold but their truth is unknown (not gold)
  long gold_answered = 0;   // of them answered (scored only)
  long gold_timeouts = 0;   // self-routed gold requests nobody answered (nothing scored)
  long labels_dropped = 0;  // refused by the drop filter
  long unanswered = 0;      // refusals left unanswered: their sender was one id too many (MayAnswer)
  uint64_t epoch = 0;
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

// One labeler's record (LabelMsg::labeler_id).
struct LabelerStats {
  long gold_checked = 0, gold_correct = 0;
  long received = 0;  // labels that reached an open request
  long applied = 0;   // used for an update
  long dropped = 0;   // refused by the drop filter
  uint64_t last_active = 0;
  bool below = false;  // judged (enough gold checks) and below the accuracy threshold
  double gold_accuracy() const {
    return gold_checked ? static_cast<double>(gold_correct) / static_cast<double>(gold_checked) : 0.0;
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
  struct Pending {
    TrajectoryMsg traj;
    std::string model_id;
    uint32_t slot = 0;  // LabelRequest instance
    std::chrono::steady_clock::time_point deadline;
    bool gold = false, truth = false;
    bool score_only = false;        // self-routed gold: adapted on already, the label is scored only
    std::set<std::string> refused;  // labelers the drop filter refused for this episode
  };
  using Key = std::pair<std::string, uint64_t>;

  explicit LearnerService(const LearnerOptions& options, Writer<StatusMsg>* status);
  void HandlePeer(const StatusMsg& s);
  // The lowest free LabelRequest slot (bounded by the peak number of open requests).
  uint32_t AcquireSlot();
  void CloseRequest(uint32_t slot, const std::string& agent_id, uint64_t uid, const std::string& by);
  void ExpireHuman(std::chrono::steady_clock::time_point now);
  void TakeLabels();
  void TakeTrajectories();
  // The model serving `agent_id`'s episodes, and its id.
  Result<Model*> ModelFor(const std::string& agent_id);
  std::string ModelIdFor(const std::string& agent_id) const;
  // Applies the update (its weights go out with the batch: PublishChanged) and acks the agent.
  void Finish(Model* m, const std::string& model_id, const TrajectoryMsg& t, std::optional<bool> label,
              AckRoute route, double human_lr_scale = 1.0);
  // Whether the episode is drawn for a gold check (and its truth, when it is known).
  bool DrawGold(const TrajectoryMsg& t, bool* truth);
  // Scores `l` against a gold episode's truth; logs a labeler crossing the threshold.
  void ScoreGold(LabelerStats* ls, const std::string& labeler_id, bool success, bool truth);
  // Whether the filter acts on `ls` now (judged and below the threshold, filter on).
  bool Filtered(const LabelerStats& ls) const;
  // The weight filter's lr_human multiplier for `ls` (1 when not filtered).
  double HumanLrScale(const LabelerStats& ls) const;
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
  double NowMs() const;

  struct Done {
    std::string model_id;
    uint64_t weights_version = 0;
    bool updated = false;
    AckRoute route = AckRoute::kNone;
    bool human = false;
  };
  // Rebuilds the state from the journal (snapshot, then the log) without sending anything.
  Status Recover(const JournalRecovery& rec);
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
  void Remember(const Key& key, Done d);
  // Counts a resend answered without effect ('t' trajectory, 'l' label, 'u' unmatched label),
  // journaled so that the counts survive a kill.
  void CountDuplicate(char what);
  void ProcessTrajectory(TrajectoryMsg&& t);
  void ProcessLabel(const LabelMsg& l);
  void ProcessTimeout(const Key& key);
  void SendLabelAck(const LabelMsg& l, LabelOutcome outcome, bool verified = true);
  // A trajectory the model cannot take: answered (as not applied) but neither journaled nor
  // remembered, so that a peer's garbage costs no disk and the same bytes get the same answer.
  void RefuseTrajectory(const TrajectoryMsg& t, Reject why, const std::string& message);
  // Whether an answer may go to `id`. The ack writers hold one instance per id answered, for the
  // writer's life, and refuse new ids beyond their limit (deploy/dds/profiles.xml): so ids the
  // learner has no business with (refused trajectories, labels for no episode) get answers only
  // until kMaxUnverifiedAnswered ids have been answered, and ids with real business always.
  bool MayAnswer(std::set<std::string>* answered, const std::string& id, bool verified);
  void PublishRequest(const Pending& p);

  std::unique_ptr<model::Policy<float>> base_;
  uint64_t fingerprint_ = 0;
  std::unique_ptr<LearnerJournal> journal_;
  bool replaying_ = false;  // rebuilding from the journal: nothing is sent
  bool journal_failed_ = false;
  bool snapshots_exact_ = false;
  std::map<Key, Done> done_;
  std::deque<Key> done_order_;
  std::map<std::pair<std::string, uint32_t>, uint64_t> forgotten_below_;  // (agent, run) → index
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
  std::map<std::string, LabelerStats> labelers_;  // guarded by stats_mu_
  uint64_t labeler_clock_ = 0;
  bool gold_unknown_logged_ = false;
  RejectCounts trajectory_rejects_, label_rejects_;            // the learner's own refusals
  std::set<std::string> answered_agents_, answered_labelers_;  // ids the ack writers hold
  bool unanswered_logged_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  Heartbeat heartbeat_;
  const std::atomic<bool>* stop_ = nullptr;  // Run's, so that a retried write gives up on stop
};

}  // namespace atena
