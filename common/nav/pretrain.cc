#include "common/nav/pretrain.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <numeric>
#include <optional>
#include <thread>

#include "common/core/check.h"
#include "common/core/hash.h"
#include "common/nav/memory_observe.h"
#include "common/world/phrasings.h"

namespace atena {

struct Pretrainer::Worker {
  std::unique_ptr<model::Policy<float>> policy;
  model::Policy<float>::EpisodeCache cache;
  Trajectory traj, greedy;
  std::vector<int> teacher;
  model::Policy<float>::StepGrads grads;
  double loss = 0;
  Status error;  // the first rollout error of this batch
};

Pretrainer::Pretrainer(model::Policy<float>* policy, const NavContext& ctx, const GraphSet* graphs,
                       const EpisodeSet* train, const ObjectIndex* objects, const PretrainOptions& opt,
                       int total_epochs)
    : policy_(policy),
      ctx_(ctx),
      graphs_(graphs),
      train_(train),
      objects_(objects),
      opt_(opt),
      total_epochs_(std::max(1, total_epochs)) {
  model::AdamOptions ao;
  ao.lr = opt.lr;
  adam_ = std::make_unique<model::Adam<float>>(&policy_->params(), std::string(model::kGroupAll), ao);
  for (int t = 0; t < std::max(1, opt.threads); ++t) {
    auto w = std::make_unique<Worker>();
    w->policy = std::make_unique<model::Policy<float>>(policy_->config());
    workers_.push_back(std::move(w));
  }
  const long per_epoch = (static_cast<long>(EpochEpisodes(0).size()) + opt.batch_size - 1) / opt.batch_size;
  total_steps_ = per_epoch * total_epochs_;
  ATENA_CHECK(!opt.memory || ctx.encoder->memory_layout().cols() > 0);
}

Pretrainer::~Pretrainer() = default;

std::vector<int> Pretrainer::EpochEpisodes(int epoch) const {
  const int n = static_cast<int>(train_->episodes.size());
  std::vector<int> out;
  if (!opt_.memory) {
    out.resize(n);
    std::iota(out.begin(), out.end(), 0);
    return out;
  }
  // Instructions of each path, in file order; the j-th is used in epochs j, j + m, ...
  std::map<std::pair<std::string, int>, std::vector<int>> by_path;
  for (int i = 0; i < n; ++i) {
    const Episode& e = train_->episodes[i];
    // By path id: REVERIE has several entries (one per target object) on one path.
    by_path[{e.scan, train_->paths[e.path_index].path_id}].push_back(i);
  }
  for (const auto& [key, eps] : by_path) {
    const uint64_t h = SplitMix64(static_cast<uint64_t>(key.second) * 0x9e3779b97f4a7c15ULL ^ opt_.seed);
    out.push_back(eps[(h + static_cast<uint64_t>(epoch)) % eps.size()]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

double Pretrainer::TrainEpisode(Worker* w, int index, int epoch, double teacher_prob,
                                const memory::BuildingMemory* house, memory::EpisodeObservations* seen) {
  const Episode& ep = train_->episodes[index];
  const NavGraph* g = graphs_->find(ep.scan);
  model::Rng rng(opt_.seed * 1000003ULL + static_cast<uint64_t>(epoch) * 7919ULL +
                 static_cast<uint64_t>(index));
  RolloutOptions ro;
  ro.max_steps = opt_.max_steps;
  std::optional<memory::EpisodeMemory> em;
  if (opt_.memory) {
    em.emplace(house, ep.instruction, ctx_.encoder->memory_layout(), &ctx_.encoder->name_embedder(),
               &world::CatalogObjectNames());
    ro.memory = &*em;
    // What the building will remember of this episode: where the policy itself goes (greedy).
    RolloutOptions greedy = ro;
    greedy.record = false;
    greedy.ground = false;
    if (Status st = Rollout(*w->policy, ctx_, *g, ep, greedy, nullptr, &w->cache, &w->greedy); !st.ok()) {
      if (w->error.ok()) w->error = st;
      return 0.0;
    }
    auto obs = ObserveEpisode(*ctx_.encoder, *g, w->greedy, static_cast<uint64_t>(index) + 1);
    if (!obs.ok()) {
      if (w->error.ok()) w->error = obs.status();
      return 0.0;
    }
    *seen = std::move(obs).value();
  }
  ro.mode = ActionMode::kTeacherMix;
  ro.teacher_prob = teacher_prob;
  if (Status st = Rollout(*w->policy, ctx_, *g, ep, ro, &rng, &w->cache, &w->traj, &w->teacher); !st.ok()) {
    if (w->error.ok()) w->error = st;
    return 0.0;
  }
  const int n = static_cast<int>(w->traj.steps.size());
  w->grads.dlogits.resize(n);
  w->grads.dstate.clear();
  double loss = 0;
  const auto& steps = w->cache.steps;
  for (int t = 0; t < n; ++t) {
    loss += model::MaskedCrossEntropy(steps[t].softmax, w->teacher[t], &w->grads.dlogits[t]) / n;
    w->grads.dlogits[t] /= static_cast<float>(n);
  }
  w->grads.dground.resize(0);
  if (objects_ != nullptr && ep.obj_id >= 0 && !w->traj.obj_ids.empty()) {
    auto it = std::find(w->traj.obj_ids.begin(), w->traj.obj_ids.end(), ep.obj_id);
    if (it != w->traj.obj_ids.end()) {
      const int target = static_cast<int>(it - w->traj.obj_ids.begin());
      loss += opt_.ground_weight * model::MaskedCrossEntropy<float>(w->cache.ground.scorer.logits,
                                                                    model::Mask(), target, &w->grads.dground);
      w->grads.dground *= static_cast<float>(opt_.ground_weight);
    }
  }
  w->policy->Backward(w->cache, w->grads);
  return loss;
}

Result<EpochStats> Pretrainer::RunEpoch(int epoch, const std::function<void(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<int> order = EpochEpisodes(epoch);
  const int n = static_cast<int>(order.size());
  model::Rng shuffle_rng(opt_.seed * 31ULL + static_cast<uint64_t>(epoch));
  for (int i = n - 1; i > 0; --i) std::swap(order[i], order[shuffle_rng.UniformInt(i + 1)]);
  const double frac = total_epochs_ > 1 ? static_cast<double>(epoch) / (total_epochs_ - 1) : 1.0;
  const double teacher_prob =
      opt_.teacher_prob_start + (opt_.teacher_prob_end - opt_.teacher_prob_start) * frac;

  EpochStats stats;
  stats.epoch = epoch;
  stats.teacher_prob = teacher_prob;
  double loss_sum = 0;
  const int nw = static_cast<int>(workers_.size());
  std::map<std::string, memory::BuildingMemory> houses;  // this epoch's memories, by scan
  std::vector<memory::EpisodeObservations> seen(opt_.memory ? opt_.batch_size : 0);
  std::vector<const memory::BuildingMemory*> house_of(opt_.memory ? opt_.batch_size : 0);
  for (int b = 0; b < n; b += opt_.batch_size) {
    const int e = std::min(n, b + opt_.batch_size);
    for (auto& w : workers_) {
      w->policy->params().CopyValuesFrom(policy_->params());
      w->policy->params().ZeroGrad();
      w->loss = 0;
    }
    if (opt_.memory)
      for (int i = b; i < e; ++i) {
        const std::string& scan = train_->episodes[order[i]].scan;
        house_of[i - b] = &houses.try_emplace(scan, memory::BuildingMemory(scan)).first->second;
      }
    auto run = [&](int wi) {
      for (int i = b + wi; i < e; i += nw)
        workers_[wi]->loss +=
            TrainEpisode(workers_[wi].get(), order[i], epoch, teacher_prob,
                         opt_.memory ? house_of[i - b] : nullptr, opt_.memory ? &seen[i - b] : nullptr);
    };
    std::vector<std::thread> pool;
    for (int wi = 1; wi < nw; ++wi) pool.emplace_back(run, wi);
    run(0);
    for (auto& t : pool) t.join();
    for (auto& w : workers_)
      if (!w->error.ok()) return w->error.WithContext("epoch " + std::to_string(epoch));
    // The batch's own paths enter the memories only now, in stream order: no episode of the
    // batch saw another's (the memories are read-only while the workers run).
    if (opt_.memory)
      for (int i = b; i < e; ++i) houses[seen[i - b].scan].Feed(seen[i - b], opt_.memory_bounds);
    // Mean over the batch, summed in worker order so results do not depend on thread timing.
    auto& params = policy_->params();
    const float inv = 1.0f / static_cast<float>(e - b);
    for (int i = 0; i < params.size(); ++i) {
      auto& grad = params.at(i).grad;
      grad.setZero();
      for (auto& w : workers_) grad += w->policy->params().at(i).grad;
      grad *= inv;
    }
    for (auto& w : workers_) loss_sum += w->loss;
    model::ClipGradNorm(&params, model::kGroupAll, opt_.clip_norm);
    const double warm = std::min(1.0, (step_ + 1) / 100.0);
    const double decay =
        1.0 - (1.0 - opt_.lr_final_fraction) * static_cast<double>(step_) / std::max(1L, total_steps_);
    adam_->set_lr(opt_.lr * warm * decay);
    adam_->Step();
    ++step_;
    if (progress) progress(e, n);
  }
  stats.episodes = n;
  stats.loss = loss_sum / std::max(1, n);
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace atena
