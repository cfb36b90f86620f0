// Training the self-prediction head before deployment, on episodes whose outcome is known, and
// measuring how well it knows: discrimination (rank AUC), calibration (Brier score, ECE, a
// reliability diagram) and the accuracy of the confident predictions the adapter acts on
// (AdaptConfig::self_margin keeps a self-label only when |p − 0.5| >= margin).
//
// Numerics only: the rollouts that produce the data live in common/nav/self_head_data.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/adapt/self_head.h"
#include "common/core/status.h"

namespace atena::adapt {

// Episodes as the head sees them: one s_avg (adapt::MeanState of the replayed episode) per row.
struct HeadData {
  model::Mat<float> states;      // N × D
  std::vector<uint8_t> success;  // N outcomes, 1 = success
  int size() const { return static_cast<int>(success.size()); }
};

// The rows of `d` listed in `rows`, in that order.
HeadData SelectRows(const HeadData& d, const std::vector<int>& rows);
// Appends `more`'s rows to `to` (same width, or `to` empty).
void AppendRows(HeadData* to, const HeadData& more);

// Splits rows into (fit, validation) by group (e.g. the path an instruction describes, so that
// two instructions of one path never fall on both sides): a seeded shuffle of the distinct
// groups, the first round(fraction · groups) of which are validation. Returns 1 per validation row.
std::vector<uint8_t> CarveByGroup(const std::vector<int>& groups, double fraction, uint64_t seed);

enum class ClassBalance {
  kNone,      // every episode weighs 1: the head learns the training split's base rate
  kReweight,  // each class weighs half of the loss (w_c = N / (2·N_c)): a 50 % prior
};
const char* ClassBalanceName(ClassBalance b);
Result<ClassBalance> ParseClassBalance(const std::string& name);

struct HeadTrainOptions {
  int max_epochs = 60;
  // Stops after this many epochs without a lower validation loss; the best epoch's weights are
  // the result.
  int patience = 8;
  int batch_size = 256;
  double lr = 1e-3;           // Adam
  double weight_decay = 0.0;  // AdamW's decoupled decay (0: plain Adam)
  // Default kReweight: the training split's success rate is far above what unseen buildings give
  // (embedded world, greedy: 97 % on the training scans, 39 % on unseen ones); a head that learned
  // the training prior says "success" on most unseen episodes. Balanced classes put its prior at
  // 50 %, nearer the deployment's, whatever that turns out to be.
  ClassBalance balance = ClassBalance::kReweight;
  uint64_t seed = 1;  // initialisation and batch order
};
Status ValidateHeadTrainOptions(const HeadTrainOptions& o);

struct HeadEpoch {
  int epoch = 0;            // 1-based
  double train_loss = 0.0;  // weighted BCE, mean over the epoch's minibatches
  double val_loss = 0.0;    // the stopping criterion (see TrainSelfHead)
  double val_auc = 0.0;
};

struct HeadTrainReport {
  int best_epoch = 0;  // 1-based: the epoch whose weights the head holds
  double best_val_loss = 0.0;
  double positive_weight = 1.0, negative_weight = 1.0;  // per-episode loss weights used
  std::vector<HeadEpoch> epochs;
  bool stopped_early = false;
};

// Trains `head` (re-initialised from options.seed; width = train.states.cols()) with minibatch
// Adam on the weighted BCE. After each epoch the loss on `val` (class-balanced with val's own
// counts under kReweight, plain mean under kNone) picks the epoch whose weights are kept.
// Deterministic for the same data and options. Errors (InvalidArgument): empty data, widths that
// differ from the head's, a class absent from train (nothing to balance, nothing to learn) or
// from val under kReweight, bad options.
Result<HeadTrainReport> TrainSelfHead(const HeadData& train, const HeadData& val,
                                      const HeadTrainOptions& options, SelfHead<float>* head);

// (1/B) Σ_{i ∈ rows} weights[i] · BCE(head(states_i), success_i) with B = rows.size(); with
// `backward` its gradient is added to the head's grads. Exposed for its finite-difference test.
template <typename T>
double WeightedHeadLoss(SelfHead<T>* head, const model::Mat<T>& states, const std::vector<uint8_t>& success,
                        const std::vector<double>& weights, const std::vector<int>& rows, bool backward);

// σ(head(s)) per row of `states`: what the adapter computes as self_prob.
std::vector<double> PredictSuccess(const SelfHead<float>& head, const model::Mat<float>& states);

// ---- Metrics -------------------------------------------------------------------------------------

struct ReliabilityBin {
  double lo = 0.0, hi = 0.0;  // predicted probabilities in [lo, hi) (the last bin includes 1)
  int count = 0;
  double mean_predicted = 0.0;  // 0 when empty
  double observed = 0.0;        // success rate of its episodes; 0 when empty
};

struct MarginAccuracy {
  double margin = 0.0;
  int kept = 0;             // episodes with |p − 0.5| >= margin
  double kept_share = 0.0;  // kept / count
  double accuracy = 0.0;    // of the kept ones (NaN when none is kept)
};

struct HeadMetrics {
  int count = 0, positives = 0;
  double base_rate = 0.0;                // positives / count
  double predicted_positive_rate = 0.0;  // share with p > 0.5
  double accuracy = 0.0;                 // (p > 0.5) == success, as the adapter labels
  double auc = 0.0;                      // rank AUC, ties counted half; NaN when a class is absent
  double brier = 0.0;                    // mean (p − y)²
  double log_loss = 0.0;                 // mean BCE of p (clamped to [1e-7, 1 − 1e-7])
  double ece = 0.0;                      // Σ_b (n_b / N)·|mean_predicted_b − observed_b|
  std::vector<ReliabilityBin> bins;
  std::vector<MarginAccuracy> margins;
};

// Errors (InvalidArgument): sizes that differ, no episodes, a probability outside [0, 1] or NaN,
// fewer than one bin.
Result<HeadMetrics> EvaluateHeadPredictions(const std::vector<double>& p, const std::vector<uint8_t>& success,
                                            const std::vector<double>& margins = {0.1, 0.2, 0.3},
                                            int num_bins = 10);

// Mann–Whitney rank AUC with mid-ranks for ties; NaN when a class is absent.
double RankAuc(const std::vector<double>& p, const std::vector<uint8_t>& success);

}  // namespace atena::adapt
