// What a learner is configured with (LearnerOptions, validated by ValidateLearnerOptions) and
// what it counts (LearnerStats for the whole learner, LabelerStats per labeler): the vocabulary
// shared by the service and the parts it is composed of (learner_service.h).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "common/core/status.h"
#include "common/model/params.h"
#include "common/service/messages.h"

namespace atena {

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

}  // namespace atena
