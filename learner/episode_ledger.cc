#include "learner/episode_ledger.h"

#include <algorithm>

namespace atena {

namespace {
uint32_t RunOf(uint64_t uid) { return static_cast<uint32_t>(uid >> 32); }
uint64_t IndexOf(uint64_t uid) { return uid & 0xffffffffu; }
}  // namespace

void EpisodeLedger::Remember(const EpisodeKey& key, Done d) {
  auto [it, fresh] = done_.insert_or_assign(key, std::move(d));
  if (fresh) order_.push_back(key);
  while (static_cast<long>(order_.size()) > remember_) {
    const EpisodeKey old = order_.front();
    order_.pop_front();
    done_.erase(old);
    uint64_t& below = forgotten_below_[{old.first, RunOf(old.second)}];
    below = std::max(below, IndexOf(old.second) + 1);
  }
}

const EpisodeLedger::Done* EpisodeLedger::Find(const EpisodeKey& key) const {
  auto it = done_.find(key);
  return it == done_.end() ? nullptr : &it->second;
}

EpisodeLedger::Done* EpisodeLedger::FindMutable(const EpisodeKey& key) {
  auto it = done_.find(key);
  return it == done_.end() ? nullptr : &it->second;
}

bool EpisodeLedger::Forgotten(const EpisodeKey& key) const {
  auto f = forgotten_below_.find({key.first, RunOf(key.second)});
  return f != forgotten_below_.end() && IndexOf(key.second) < f->second;
}

void EpisodeLedger::SaveTo(proto::LearnerSnapshot* s) const {
  for (const EpisodeKey& k : order_) {
    const Done& d = done_.at(k);
    proto::DoneEpisode* de = s->add_done();
    de->set_agent_id(k.first);
    de->set_episode_uid(k.second);
    de->set_model_id(d.model_id);
    de->set_weights_version(d.weights_version);
    de->set_updated(d.updated);
    de->set_route(static_cast<uint32_t>(d.route));
    de->set_human(d.human);
  }
  for (const auto& [k, below] : forgotten_below_) {
    proto::ForgottenBelow* f = s->add_forgotten();
    f->set_agent_id(k.first);
    f->set_run_id(k.second);
    f->set_below(below);
  }
}

Status EpisodeLedger::RestoreFrom(const proto::LearnerSnapshot& s, const std::string& what) {
  for (const auto& de : s.done()) {
    if (de.route() > 2) return Status::Corruption(what + ": unknown route");
    Remember(EpisodeKey{de.agent_id(), de.episode_uid()},
             Done{de.model_id(), de.weights_version(), de.updated(), static_cast<AckRoute>(de.route()),
                  de.human()});
  }
  for (const auto& f : s.forgotten()) forgotten_below_[{f.agent_id(), f.run_id()}] = f.below();
  return Status::Ok();
}

bool AnsweredIds::MayAnswer(const std::string& id, bool verified) {
  if (ids_.count(id)) return true;
  if (!verified && ids_.size() >= kMaxUnverified) return false;
  ids_.insert(id);
  return true;
}

}  // namespace atena
