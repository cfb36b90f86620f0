#include "learner/label_requests.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "common/core/hash.h"
#include "common/service/records.h"
#include "common/service/wakeup.h"

namespace atena {

LabelRequests::Clock::time_point LabelRequests::Deadline() const {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.label_timeout_s));
}

uint32_t LabelRequests::AcquireSlot() {
  for (uint32_t i = 0; i < slots_.size(); ++i)
    if (!slots_[i]) {
      slots_[i] = true;
      return i;
    }
  slots_.push_back(true);
  return static_cast<uint32_t>(slots_.size() - 1);
}

LabelRequests::Pending& LabelRequests::Open(TrajectoryMsg&& t, const std::string& model_id, bool gold,
                                            bool truth, bool score_only) {
  Pending& p = pending_[EpisodeKey{t.agent_id, t.episode_uid}];
  p.slot = AcquireSlot();
  p.model_id = model_id;
  p.deadline = Deadline();
  p.gold = gold;
  p.truth = truth;
  p.score_only = score_only;
  p.traj = std::move(t);
  return p;
}

LabelRequests::Pending* LabelRequests::Find(const EpisodeKey& key) {
  auto it = pending_.find(key);
  return it == pending_.end() ? nullptr : &it->second;
}

LabelRequests::Pending LabelRequests::Close(const EpisodeKey& key) {
  auto it = pending_.find(key);
  Pending p = std::move(it->second);
  pending_.erase(it);
  if (p.slot < slots_.size()) slots_[p.slot] = false;
  return p;
}

std::vector<EpisodeKey> LabelRequests::Due(Clock::time_point now) const {
  std::vector<EpisodeKey> due;
  for (const auto& [k, p] : pending_)
    if (p.deadline <= now) due.push_back(k);
  return due;
}

LabelRequests::Clock::time_point LabelRequests::NextDeadline(Clock::time_point cap) const {
  for (const auto& [k, p] : pending_) cap = std::min(cap, p.deadline);
  return cap;
}

LabelRequests::GoldDraw LabelRequests::DrawGold(const TrajectoryMsg& t, bool* truth, bool quiet) {
  if (options_.gold_rate <= 0) return GoldDraw::kNo;
  const uint64_t h =
      SplitMix64(options_.gold_seed ^ Fnv1a64(t.agent_id) ^ SplitMix64(t.episode_uid + 0x9e37));
  if (UnitFromBits(h) >= options_.gold_rate) return GoldDraw::kNo;
  Result<bool> r = options_.gold_truth(t);
  if (!r.ok()) {
    if (!quiet && !gold_unknown_logged_) {
      gold_unknown_logged_ = true;
      spdlog::debug("learner: episode {} cannot be a gold check: {} (further ones are only counted)",
                    t.traj.instr_id, r.message());
    }
    return GoldDraw::kUnknown;
  }
  *truth = *r;
  return GoldDraw::kGold;
}

double LabelRequests::HumanLrScale(const LabelerStats& ls) const {
  if (options_.labeler_filter != LabelerFilter::kWeight || !ls.below) return 1.0;
  return std::clamp((ls.gold_accuracy() - 0.5) / 0.5, 0.0, 1.0);
}

void LabelRequests::ScoreGold(LabelerStats* ls, const std::string& labeler_id, bool success, bool truth,
                              bool quiet) {
  ++ls->gold_checked;
  if (success == truth) ++ls->gold_correct;
  // Filtered below the threshold, let back only above it plus the hysteresis.
  const double bar =
      options_.labeler_min_gold_accuracy + (ls->below ? options_.labeler_gold_hysteresis : 0.0);
  const bool below = ls->gold_checked >= options_.labeler_min_gold_checks && ls->gold_accuracy() < bar;
  if (below == ls->below) return;
  ls->below = below;
  if (quiet) return;
  const char* action = options_.labeler_filter == LabelerFilter::kOff ? "filter off: labels still applied"
                       : options_.labeler_filter == LabelerFilter::kWeight ? "its labels are weighted down"
                                                                           : "its labels are dropped";
  if (below)
    spdlog::warn("learner: labeler {} gold accuracy {:.3f} after {} checks is below {:.2f}: {}", labeler_id,
                 ls->gold_accuracy(), ls->gold_checked, options_.labeler_min_gold_accuracy, action);
  else
    spdlog::info(
        "learner: labeler {} gold accuracy {:.3f} after {} checks is back at or above {:.2f} ({:.2f} + "
        "{:.2f})",
        labeler_id, ls->gold_accuracy(), ls->gold_checked, bar, options_.labeler_min_gold_accuracy,
        options_.labeler_gold_hysteresis);
}

LabelRequests::Verdict LabelRequests::Judge(const LabelMsg& l, Pending* p, bool quiet) {
  Verdict v;
  if (p->refused.count(l.labeler_id)) {  // its resend: answered the same, counted nothing
    v.refused = true;
    return v;
  }
  std::lock_guard<std::mutex> lock(mu_);
  LabelerStats& ls = labelers_[l.labeler_id];
  ++ls.received;
  ls.last_active = ++labeler_clock_;
  // Judged on its record before this label: the truth of this episode decides nothing about it.
  const bool drop = options_.labeler_filter == LabelerFilter::kDrop && ls.below && !p->score_only;
  v.lr_scale = HumanLrScale(ls);
  if (p->gold) ScoreGold(&ls, l.labeler_id, l.success, p->truth, quiet);
  if (drop) {
    ++ls.dropped;
    p->refused.insert(l.labeler_id);
    v.refused = v.dropped_now = true;
    if (!quiet)
      spdlog::info(
          "learner: label from {} for {} episode {} dropped (gold accuracy {:.3f} below {:.2f}); "
          "the episode waits for another labeler",
          l.labeler_id, l.agent_id, l.episode_uid, ls.gold_accuracy(), options_.labeler_min_gold_accuracy);
  } else if (!p->score_only) {
    ++ls.applied;
  }
  return v;
}

LabelRequestMsg LabelRequests::RequestMessage(const Pending& p, uint64_t epoch) const {
  const TrajectoryMsg& t = p.traj;
  LabelRequestMsg req;
  req.learner_id = options_.learner_id;
  req.slot = p.slot;
  req.learner_epoch = epoch;
  req.agent_id = t.agent_id;
  req.episode_uid = t.episode_uid;
  req.dataset = t.dataset;
  req.instr_id = t.traj.instr_id;
  req.scan = t.traj.scan;
  req.instruction = t.instruction;
  req.path_ids = t.path_ids;
  req.start_heading = t.traj.start_heading;
  for (const auto& s : t.traj.steps) req.step_confidence.push_back(s.probs[s.action]);
  req.mean_entropy = t.traj.mean_entropy();
  req.pred_obj_id = t.traj.pred_obj_id;
  req.policy_version = t.traj.policy_version;
  req.requested_unix_ms = UnixMs();
  return req;
}

LabelRequestMsg LabelRequests::CloseMessage(uint32_t slot, const std::string& agent_id, uint64_t uid,
                                            const std::string& by, uint64_t epoch) const {
  LabelRequestMsg closed;
  closed.slot = slot;
  closed.agent_id = agent_id;
  closed.episode_uid = uid;
  closed.open = false;
  closed.closed_by = by;
  closed.learner_id = options_.learner_id;
  closed.learner_epoch = epoch;
  return closed;
}

std::map<std::string, LabelerStats> LabelRequests::labelers() const {
  std::lock_guard<std::mutex> lock(mu_);
  return labelers_;
}

void LabelRequests::AppendLabelerCounters(StatusCounters* c) const {
  const bool filter_on = options_.labeler_filter != LabelerFilter::kOff;
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::pair<uint64_t, const std::string*>> recent;
  for (const auto& [id, ls] : labelers_) recent.emplace_back(ls.last_active, &id);
  std::sort(recent.begin(), recent.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (static_cast<int>(recent.size()) > options_.labelers_listed) recent.resize(options_.labelers_listed);
  for (const auto& [unused, id] : recent) {
    const LabelerStats& ls = labelers_.at(*id);
    const std::string k = "labeler/" + *id + "/";
    // gold_accuracy only once there is a check.
    c->emplace_back(k + "gold_checked", static_cast<double>(ls.gold_checked));
    if (ls.gold_checked > 0) c->emplace_back(k + "gold_accuracy", ls.gold_accuracy());
    c->emplace_back(k + "filtered", filter_on && ls.below ? 1.0 : 0.0);
  }
}

void LabelRequests::SaveTo(proto::LearnerSnapshot* s) const {
  for (const auto& [k, p] : pending_) {
    proto::PendingEpisode* pe = s->add_pending();
    pe->set_trajectory(EncodeTrajectory(p.traj));
    pe->set_model_id(p.model_id);
    pe->set_slot(p.slot);
    pe->set_gold(p.gold);
    pe->set_truth(p.truth);
    pe->set_score_only(p.score_only);
    for (const auto& r : p.refused) pe->add_refused(r);
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [id, ls] : labelers_) {
    proto::LabelerRecord* r = s->add_labelers();
    r->set_labeler_id(id);
    r->set_gold_checked(ls.gold_checked);
    r->set_gold_correct(ls.gold_correct);
    r->set_received(ls.received);
    r->set_applied(ls.applied);
    r->set_dropped(ls.dropped);
    r->set_last_active(ls.last_active);
    r->set_below(ls.below);
  }
  s->set_labeler_clock(labeler_clock_);
}

Status LabelRequests::RestoreFrom(const proto::LearnerSnapshot& s, const std::string& what) {
  for (const auto& pe : s.pending()) {
    ATENA_ASSIGN_OR_RETURN_WITH(TrajectoryMsg t, DecodeTrajectory(pe.trajectory()), what);
    Pending& p = pending_[EpisodeKey{t.agent_id, t.episode_uid}];
    p.model_id = pe.model_id();
    p.slot = pe.slot();
    p.gold = pe.gold();
    p.truth = pe.truth();
    p.score_only = pe.score_only();
    p.refused = {pe.refused().begin(), pe.refused().end()};
    if (p.slot >= slots_.size()) slots_.resize(p.slot + 1, false);
    slots_[p.slot] = true;
    p.deadline = Deadline();
    p.traj = std::move(t);
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& r : s.labelers()) {
    LabelerStats& ls = labelers_[r.labeler_id()];
    ls.gold_checked = r.gold_checked();
    ls.gold_correct = r.gold_correct();
    ls.received = r.received();
    ls.applied = r.applied();
    ls.dropped = r.dropped();
    ls.last_active = r.last_active();
    ls.below = r.below();
  }
  labeler_clock_ = s.labeler_clock();
  return Status::Ok();
}

}  // namespace atena
