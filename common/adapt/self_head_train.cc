#include "common/adapt/self_head_train.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "common/core/check.h"
#include "common/model/layers/losses.h"
#include "common/model/layers/rng.h"
#include "common/model/optimizer.h"

namespace atena::adapt {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int Positives(const std::vector<uint8_t>& y) { return static_cast<int>(std::count(y.begin(), y.end(), 1)); }

// Per-row loss weights: each class carries half of the total under kReweight.
std::vector<double> RowWeights(const std::vector<uint8_t>& y, ClassBalance b, double* wpos, double* wneg) {
  const double n = static_cast<double>(y.size());
  const int pos = Positives(y);
  *wpos = *wneg = 1.0;
  if (b == ClassBalance::kReweight) {
    *wpos = n / (2.0 * pos);
    *wneg = n / (2.0 * (n - pos));
  }
  std::vector<double> w(y.size());
  for (size_t i = 0; i < y.size(); ++i) w[i] = y[i] ? *wpos : *wneg;
  return w;
}

Status CheckData(const HeadData& d, int dim, const char* what) {
  if (d.size() == 0)
    return Status::InvalidArgument(std::string("self head training: no ") + what + " episodes");
  if (d.states.rows() != d.size())
    return Status::InvalidArgument(std::string("self head training: ") + what + " has " +
                                   std::to_string(d.states.rows()) + " states for " +
                                   std::to_string(d.size()) + " outcomes");
  if (d.states.cols() != dim)
    return Status::InvalidArgument(std::string("self head training: ") + what + " states are " +
                                   std::to_string(d.states.cols()) + " wide, the head takes " +
                                   std::to_string(dim));
  for (uint8_t v : d.success)
    if (v > 1)
      return Status::InvalidArgument(std::string("self head training: ") + what + " outcome not 0/1");
  return Status::Ok();
}

}  // namespace

HeadData SelectRows(const HeadData& d, const std::vector<int>& rows) {
  HeadData out;
  out.states.resize(static_cast<Eigen::Index>(rows.size()), d.states.cols());
  out.success.reserve(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    out.states.row(static_cast<Eigen::Index>(i)) = d.states.row(rows[i]);
    out.success.push_back(d.success[rows[i]]);
  }
  return out;
}

void AppendRows(HeadData* to, const HeadData& more) {
  if (to->size() == 0) {
    *to = more;
    return;
  }
  ATENA_CHECK(to->states.cols() == more.states.cols());
  model::Mat<float> states(to->size() + more.size(), to->states.cols());
  states << to->states, more.states;
  to->states = std::move(states);
  to->success.insert(to->success.end(), more.success.begin(), more.success.end());
}

std::vector<uint8_t> CarveByGroup(const std::vector<int>& groups, double fraction, uint64_t seed) {
  std::vector<int> distinct = groups;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  model::Rng rng(seed);
  for (int i = static_cast<int>(distinct.size()) - 1; i > 0; --i)
    std::swap(distinct[i], distinct[rng.UniformInt(i + 1)]);
  const size_t k = std::min(distinct.size(), static_cast<size_t>(std::llround(fraction * distinct.size())));
  std::vector<int> held(distinct.begin(), distinct.begin() + k);
  std::sort(held.begin(), held.end());
  std::vector<uint8_t> out(groups.size());
  for (size_t i = 0; i < groups.size(); ++i) out[i] = std::binary_search(held.begin(), held.end(), groups[i]);
  return out;
}

const char* ClassBalanceName(ClassBalance b) { return b == ClassBalance::kNone ? "none" : "reweight"; }

Result<ClassBalance> ParseClassBalance(const std::string& name) {
  if (name == "none") return ClassBalance::kNone;
  if (name == "reweight") return ClassBalance::kReweight;
  return Status::InvalidArgument("class balance '" + name + "': expected none or reweight");
}

Status ValidateHeadTrainOptions(const HeadTrainOptions& o) {
  if (o.max_epochs < 1) return Status::InvalidArgument("self head training: max_epochs must be >= 1");
  if (o.patience < 1) return Status::InvalidArgument("self head training: patience must be >= 1");
  if (o.batch_size < 1) return Status::InvalidArgument("self head training: batch_size must be >= 1");
  if (!(o.lr > 0) || !std::isfinite(o.lr))
    return Status::InvalidArgument("self head training: lr must be > 0");
  if (!(o.weight_decay >= 0) || !std::isfinite(o.weight_decay))
    return Status::InvalidArgument("self head training: weight_decay must be >= 0");
  return Status::Ok();
}

template <typename T>
double WeightedHeadLoss(SelfHead<T>* head, const model::Mat<T>& states, const std::vector<uint8_t>& success,
                        const std::vector<double>& weights, const std::vector<int>& rows, bool backward) {
  if (rows.empty()) return 0.0;
  const double inv_b = 1.0 / static_cast<double>(rows.size());
  typename SelfHead<T>::Cache cache;
  double loss = 0.0;
  for (int i : rows) {
    const T z = head->Forward(states.row(i), &cache);
    T dz = 0;
    const T l = model::BceWithLogits<T>(z, success[i] ? T(1) : T(0), &dz);
    loss += weights[i] * static_cast<double>(l);
    if (backward) head->Backward(cache, static_cast<T>(weights[i] * inv_b) * dz, nullptr);
  }
  return loss * inv_b;
}

template double WeightedHeadLoss<float>(SelfHead<float>*, const model::Mat<float>&,
                                        const std::vector<uint8_t>&, const std::vector<double>&,
                                        const std::vector<int>&, bool);
template double WeightedHeadLoss<double>(SelfHead<double>*, const model::Mat<double>&,
                                         const std::vector<uint8_t>&, const std::vector<double>&,
                                         const std::vector<int>&, bool);

std::vector<double> PredictSuccess(const SelfHead<float>& head, const model::Mat<float>& states) {
  std::vector<double> p(static_cast<size_t>(states.rows()));
  SelfHead<float>::Cache cache;
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    const float z = head.Forward(states.row(i), &cache);
    p[i] = 1.0f / (1.0f + std::exp(-z));  // in float, exactly as the adapter's self_prob
  }
  return p;
}

Result<HeadTrainReport> TrainSelfHead(const HeadData& train, const HeadData& val, const HeadTrainOptions& o,
                                      SelfHead<float>* head) {
  ATENA_RETURN_IF_ERROR(ValidateHeadTrainOptions(o));
  const auto* fc1 = head->params().Find("self_head.fc1.weight");
  if (fc1 == nullptr) return Status::Internal("self head training: the head has no self_head.fc1.weight");
  const int dim = static_cast<int>(fc1->value.cols());
  ATENA_RETURN_IF_ERROR(CheckData(train, dim, "training"));
  ATENA_RETURN_IF_ERROR(CheckData(val, dim, "validation"));
  const int pos = Positives(train.success);
  if (pos == 0 || pos == train.size())
    return Status::InvalidArgument("self head training: the training episodes are all " +
                                   std::string(pos == 0 ? "failures" : "successes") + " (" +
                                   std::to_string(train.size()) + "): nothing to learn");
  const int vpos = Positives(val.success);
  if (o.balance == ClassBalance::kReweight && (vpos == 0 || vpos == val.size()))
    return Status::InvalidArgument("self head training: the validation episodes are all " +
                                   std::string(vpos == 0 ? "failures" : "successes") +
                                   ": a class-balanced validation loss needs both");

  HeadTrainReport report;
  const std::vector<double> w =
      RowWeights(train.success, o.balance, &report.positive_weight, &report.negative_weight);
  double vwp = 1, vwn = 1;
  const std::vector<double> vw = RowWeights(val.success, o.balance, &vwp, &vwn);
  std::vector<int> val_rows(val.size());
  std::iota(val_rows.begin(), val_rows.end(), 0);

  head->params().Initialize(o.seed);
  model::AdamOptions ao;
  ao.lr = o.lr;
  ao.weight_decay = o.weight_decay;
  model::Adam<float> adam(&head->params(), std::string(model::kGroupAll), ao);
  model::Rng rng(o.seed ^ 0x5e1f4eadULL);
  std::vector<int> order(train.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> batch;
  model::Vec<float> best = head->params().FlattenValues();
  report.best_val_loss = std::numeric_limits<double>::infinity();
  int since_best = 0;
  for (int e = 1; e <= o.max_epochs; ++e) {
    for (int i = train.size() - 1; i > 0; --i) std::swap(order[i], order[rng.UniformInt(i + 1)]);
    double sum = 0;
    int batches = 0;
    for (int start = 0; start < train.size(); start += o.batch_size) {
      batch.assign(order.begin() + start, order.begin() + std::min(train.size(), start + o.batch_size));
      head->params().ZeroGrad();
      sum += WeightedHeadLoss(head, train.states, train.success, w, batch, /*backward=*/true);
      adam.Step();
      ++batches;
    }
    HeadEpoch row;
    row.epoch = e;
    row.train_loss = sum / batches;
    row.val_loss = WeightedHeadLoss(head, val.states, val.success, vw, val_rows, /*backward=*/false);
    row.val_auc = RankAuc(PredictSuccess(*head, val.states), val.success);
    report.epochs.push_back(row);
    if (row.val_loss < report.best_val_loss) {
      report.best_val_loss = row.val_loss;
      report.best_epoch = e;
      best = head->params().FlattenValues();
      since_best = 0;
    } else if (++since_best >= o.patience) {
      report.stopped_early = e < o.max_epochs;
      break;
    }
  }
  head->params().UnflattenValues(model::kGroupAll, best);
  head->params().ZeroGrad();
  return report;
}

double RankAuc(const std::vector<double>& p, const std::vector<uint8_t>& success) {
  const size_t n = p.size();
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  double rank_sum = 0;  // of the positives, 1-based mid-ranks
  long pos = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && p[idx[j]] == p[idx[i]]) ++j;
    const double mid = 0.5 * static_cast<double>(i + 1 + j);  // mean of ranks i+1 .. j
    for (size_t k = i; k < j; ++k)
      if (success[idx[k]]) rank_sum += mid, ++pos;
    i = j;
  }
  const long neg = static_cast<long>(n) - pos;
  if (pos == 0 || neg == 0) return kNaN;
  return (rank_sum - 0.5 * pos * (pos + 1)) / (static_cast<double>(pos) * neg);
}

Result<HeadMetrics> EvaluateHeadPredictions(const std::vector<double>& p, const std::vector<uint8_t>& success,
                                            const std::vector<double>& margins, int num_bins) {
  if (p.size() != success.size())
    return Status::InvalidArgument("head metrics: " + std::to_string(p.size()) + " predictions for " +
                                   std::to_string(success.size()) + " outcomes");
  if (p.empty()) return Status::InvalidArgument("head metrics: no episodes");
  if (num_bins < 1) return Status::InvalidArgument("head metrics: need at least one bin");
  for (double v : p)
    if (!(v >= 0.0 && v <= 1.0)) return Status::InvalidArgument("head metrics: a probability outside [0, 1]");
  for (double m : margins)
    if (!(m >= 0.0 && m <= 0.5)) return Status::InvalidArgument("head metrics: margins must be in [0, 0.5]");
  HeadMetrics r;
  r.count = static_cast<int>(p.size());
  r.bins.resize(num_bins);
  for (int b = 0; b < num_bins; ++b) {
    r.bins[b].lo = static_cast<double>(b) / num_bins;
    r.bins[b].hi = static_cast<double>(b + 1) / num_bins;
  }
  int correct = 0, predicted = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const double y = success[i] ? 1.0 : 0.0;
    const bool says = p[i] > 0.5;
    r.positives += success[i] ? 1 : 0;
    predicted += says;
    correct += says == static_cast<bool>(success[i]);
    r.brier += (p[i] - y) * (p[i] - y);
    const double q = std::clamp(p[i], 1e-7, 1.0 - 1e-7);
    r.log_loss -= y * std::log(q) + (1.0 - y) * std::log(1.0 - q);
    ReliabilityBin& bin = r.bins[std::min(num_bins - 1, static_cast<int>(p[i] * num_bins))];
    ++bin.count;
    bin.mean_predicted += p[i];
    bin.observed += y;
  }
  const double n = r.count;
  r.base_rate = r.positives / n;
  r.predicted_positive_rate = predicted / n;
  r.accuracy = correct / n;
  r.brier /= n;
  r.log_loss /= n;
  for (auto& bin : r.bins) {
    if (bin.count == 0) continue;
    bin.mean_predicted /= bin.count;
    bin.observed /= bin.count;
    r.ece += bin.count / n * std::abs(bin.mean_predicted - bin.observed);
  }
  r.auc = RankAuc(p, success);
  for (double m : margins) {
    MarginAccuracy a;
    a.margin = m;
    int right = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      if (std::abs(p[i] - 0.5) < m) continue;  // the adapter's gate: such a self-label is not used
      ++a.kept;
      right += (p[i] > 0.5) == static_cast<bool>(success[i]);
    }
    a.kept_share = a.kept / n;
    a.accuracy = a.kept > 0 ? static_cast<double>(right) / a.kept : kNaN;
    r.margins.push_back(a);
  }
  return r;
}

}  // namespace atena::adapt
