#include "learner/learner_snapshot.h"

#include <cstring>

#include "common/core/hash.h"

namespace atena {

namespace {

void ToTensor(const model::Param<float>& p, proto::NamedTensor* t) {
  t->set_name(p.name);
  t->set_rows(static_cast<int>(p.value.rows()));
  t->set_cols(static_cast<int>(p.value.cols()));
  t->mutable_data()->Add(p.value.data(), p.value.data() + p.value.size());
}

Status FromTensors(const google::protobuf::RepeatedPtrField<proto::NamedTensor>& ts,
                   model::ParamSet<float>* ps, const std::string& what) {
  if (ts.empty()) return Status::Ok();
  if (ps == nullptr || ps->size() != ts.size())
    return Status::Corruption(what + ": holds " + std::to_string(ts.size()) + " tensors, the model has " +
                              std::to_string(ps ? ps->size() : 0));
  for (const auto& t : ts) {
    auto* p = ps->Find(t.name());
    if (p == nullptr) return Status::Corruption(what + ": unknown tensor " + t.name());
    if (p->value.rows() != t.rows() || p->value.cols() != t.cols() || t.data_size() != p->value.size())
      return Status::Corruption(what + ": tensor " + t.name() + " has the wrong shape");
  }
  for (const auto& t : ts)
    std::memcpy(ps->Find(t.name())->value.data(), t.data().data(), sizeof(float) * t.data_size());
  return Status::Ok();
}

}  // namespace

uint64_t LearnerFingerprint(const model::Policy<float>& base, const adapt::AdaptConfig& a,
                            const adapt::SamplingConfig& s, const LearnerOptions& o) {
  std::string k = std::string(adapt::MethodName(a.method));
  for (double v : {a.lambda, a.gamma, a.lr_human, a.lr_self, a.weight_decay, a.tent_lr, a.fstta_slow_lr,
                   a.fstta_ema, a.fstta_lr_clamp_lo, a.fstta_lr_clamp_hi, s.delta, s.fraction})
    k += "|" + std::to_string(v);
  // The safeguards: only when one is on, so that journals of the paper's settings stay valid.
  if (a.self_margin != 0 || a.anchor != 0 || a.failure_lr_scale != 1 || a.guard_window != 0 ||
      s.kind == adapt::Sampling::kBudget)
    for (double v :
         {a.self_margin, a.anchor, a.failure_lr_scale, a.guard_z, static_cast<double>(a.guard_window),
          s.human_budget, static_cast<double>(s.budget_window)})
      k += "|" + std::to_string(v);
  k += "|" + a.group + "|" + std::to_string(a.persistent_optimizer) + std::to_string(a.detach_state) + "|" +
       std::to_string(a.head_seed) + "|" + std::to_string(a.fstta_fast_steps) + "|" +
       std::to_string(a.fstta_slow_episodes) + "|" + adapt::SamplingName(s.kind) + "|" +
       std::to_string(s.total_episodes) + "|" + std::to_string(s.seed) + "|" +
       std::to_string(o.model_per_agent) + "|" + std::to_string(o.timeout_to_self);
  // Gold checks and the labeler filter decide what a replayed label does: only when on, so that
  // journals made without them stay valid.
  if (o.gold_rate != 0 || o.labeler_filter != LabelerFilter::kOff)
    k += "|gold " + std::to_string(o.gold_rate) + "|" + std::to_string(o.gold_seed) + "|" +
         std::to_string(static_cast<int>(o.labeler_filter)) + "|" +
         std::to_string(o.labeler_min_gold_accuracy) + "|" + std::to_string(o.labeler_min_gold_checks) + "|" +
         std::to_string(o.labeler_gold_hysteresis);
  uint64_t h = Checksum64(k.data(), k.size());
  auto add = [&h](const model::ParamSet<float>& ps) {
    for (int i = 0; i < ps.size(); ++i) {
      const auto& p = ps.at(i);
      h = Checksum64(p.name.data(), p.name.size(), h);
      h = Checksum64(p.value.data(), sizeof(float) * static_cast<size_t>(p.value.size()), h);
    }
  };
  add(base.params());
  if (o.pretrained_head != nullptr) add(*o.pretrained_head);
  return h;
}

bool SnapshotsExact(const adapt::AdaptConfig& a) {
  switch (a.method) {
    case adapt::Method::kBase:
      return true;
    case adapt::Method::kAtena:
    case adapt::Method::kAtenaPlus:
    case adapt::Method::kMeoAl:
      return !a.persistent_optimizer;
    default:
      return false;
  }
}

void SaveModel(const std::string& model_id, const LearnerCore& core, int episodes_routed,
               proto::ModelSnapshot* ms) {
  ms->set_model_id(model_id);
  ms->set_weights_version(core.version());
  ms->set_episodes_routed(episodes_routed);
  const auto& ps = core.policy().params();
  for (int i = 0; i < ps.size(); ++i) ToTensor(ps.at(i), ms->add_policy());
  if (const auto* mp = core.method_params())
    for (int i = 0; i < mp->size(); ++i) ToTensor(mp->at(i), ms->add_method_state());
  for (double h : core.sampler().history()) ms->add_sampler_history(h);
  const GuardState& g = core.guard();
  proto::GuardSnapshot* gs = ms->mutable_guard();
  gs->set_labels(g.labels);
  gs->set_successes(g.successes);
  gs->set_reference(g.reference);
  gs->set_windows(g.windows);
  gs->set_rollbacks(g.rollbacks);
  gs->set_good_version(g.good_version);
  for (const auto& t : g.good) {
    proto::NamedTensor* nt = gs->add_good();
    nt->set_rows(static_cast<int>(t.rows()));
    nt->set_cols(static_cast<int>(t.cols()));
    nt->mutable_data()->Add(t.data(), t.data() + t.size());
  }
}

Status RestoreModel(const proto::ModelSnapshot& ms, LearnerCore* core, int* episodes_routed,
                    const std::string& what) {
  model::Policy<float>* policy = core->mutable_policy();
  ATENA_RETURN_IF_ERROR(FromTensors(ms.policy(), &policy->params(), what + " model " + ms.model_id()));
  ATENA_RETURN_IF_ERROR(FromTensors(ms.method_state(), core->method_params(), what + " method state"));
  core->ResumeAt(ms.weights_version());
  *episodes_routed = static_cast<int>(ms.episodes_routed());
  Status hs =
      core->mutable_sampler()->RestoreHistory({ms.sampler_history().begin(), ms.sampler_history().end()});
  if (!hs.ok()) return Status::Corruption(what + ": " + hs.message());
  GuardState g;
  const proto::GuardSnapshot& gs = ms.guard();
  g.labels = gs.labels();
  g.successes = gs.successes();
  g.reference = ms.has_guard() ? gs.reference() : -1.0;
  g.windows = gs.windows();
  g.rollbacks = gs.rollbacks();
  g.good_version = gs.good_version();
  for (const auto& nt : gs.good()) {
    if (nt.rows() < 0 || nt.cols() < 0 || static_cast<long>(nt.rows()) * nt.cols() != nt.data_size())
      return Status::Corruption(what + ": a guard tensor's size does not match its shape");
    g.good.emplace_back(Eigen::Map<const model::Mat<float>>(nt.data().data(), nt.rows(), nt.cols()));
  }
  if (Status gst = core->RestoreGuard(std::move(g)); !gst.ok())
    return Status::Corruption(what + ": " + gst.message());
  return Status::Ok();
}

void SaveCounters(const LearnerStats& st, proto::LearnerCounters* c) {
  c->set_received(st.received);
  c->set_rejected(st.rejected);
  c->set_self_labeled(st.self_labeled);
  c->set_human_requested(st.human_requested);
  c->set_human_answered(st.human_answered);
  c->set_timeouts_self(st.timeouts_self);
  c->set_timeouts_skipped(st.timeouts_skipped);
  c->set_updates(st.updates);
  c->set_duplicate_trajectories(st.duplicate_trajectories);
  c->set_duplicate_labels(st.duplicate_labels);
  c->set_labels_unmatched(st.labels_unmatched);
  c->set_rollbacks(st.rollbacks);
  c->set_self_gated(st.self_gated);
  c->set_gold_episodes(st.gold_episodes);
  c->set_gold_requested(st.gold_requested);
  c->set_gold_unknown(st.gold_unknown);
  c->set_gold_answered(st.gold_answered);
  c->set_gold_timeouts(st.gold_timeouts);
  c->set_labels_dropped(st.labels_dropped);
}

void RestoreCounters(const proto::LearnerCounters& c, LearnerStats* st) {
  st->received = c.received();
  st->rejected = c.rejected();
  st->self_labeled = c.self_labeled();
  st->human_requested = c.human_requested();
  st->human_answered = c.human_answered();
  st->timeouts_self = c.timeouts_self();
  st->timeouts_skipped = c.timeouts_skipped();
  st->updates = c.updates();
  st->duplicate_trajectories = c.duplicate_trajectories();
  st->duplicate_labels = c.duplicate_labels();
  st->rollbacks = c.rollbacks();
  st->self_gated = c.self_gated();
  st->labels_unmatched = c.labels_unmatched();
  st->gold_episodes = c.gold_episodes();
  st->gold_requested = c.gold_requested();
  st->gold_unknown = c.gold_unknown();
  st->gold_answered = c.gold_answered();
  st->gold_timeouts = c.gold_timeouts();
  st->labels_dropped = c.labels_dropped();
}

}  // namespace atena
