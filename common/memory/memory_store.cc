#include "common/memory/memory_store.h"

#include <set>

namespace atena::memory {

const char* MemoryModeName(MemoryMode m) {
  switch (m) {
    case MemoryMode::kOff:
      return "off";
    case MemoryMode::kLocal:
      return "local";
    case MemoryMode::kShared:
      return "shared";
  }
  return "off";
}

BuildingMemory& OwnBuildingFor(std::map<std::string, BuildingMemory>* own, const std::string& scan,
                               int max_buildings, std::string* evicted) {
  if (evicted != nullptr) evicted->clear();
  auto it = own->find(scan);
  if (it != own->end()) return it->second;
  if (own->size() >= static_cast<size_t>(max_buildings) && !own->empty()) {
    auto victim = own->begin();
    for (auto j = own->begin(); j != own->end(); ++j)
      if (j->second.entries() < victim->second.entries() ||
          (j->second.entries() == victim->second.entries() && j->first > victim->first))
        victim = j;
    if (evicted != nullptr) *evicted = victim->first;
    own->erase(victim);
  }
  return own->emplace(scan, BuildingMemory(scan)).first->second;
}

MemoryStore::MemoryStore(std::string writer_id, MemoryMode mode, MemoryBounds bounds, int max_peer_writers)
    : writer_id_(std::move(writer_id)), mode_(mode), bounds_(bounds), max_peer_writers_(max_peer_writers) {}

const BuildingMemory* MemoryStore::FeedOwn(const EpisodeObservations& ep) {
  if (mode_ == MemoryMode::kOff || ep.scan.empty()) return nullptr;
  std::string evicted;
  BuildingMemory& m = OwnBuildingFor(&own_, ep.scan, bounds_.max_buildings, &evicted);
  if (!evicted.empty()) Invalidate(evicted);
  if (!m.Feed(ep, bounds_)) return nullptr;
  Invalidate(ep.scan);
  return &m;
}

const BuildingMemory* MemoryStore::own(const std::string& scan) const {
  auto it = own_.find(scan);
  return it == own_.end() ? nullptr : &it->second;
}

void MemoryStore::RestoreOwn(BuildingMemory m) {
  std::string scan = m.scan();
  Invalidate(scan);
  own_.insert_or_assign(std::move(scan), std::move(m));
}

size_t MemoryStore::peer_writers() const {
  std::set<std::string> w;
  for (const auto& [k, v] : peer_) w.insert(k.second);
  return w.size();
}

bool MemoryStore::PutPeer(const std::string& writer, BuildingMemory m) {
  if (writer == writer_id_) return false;
  const auto key = std::make_pair(m.scan(), writer);
  auto it = peer_.find(key);
  if (it != peer_.end()) {
    if (m.version() <= it->second.version()) {
      ++counters_.stale_states;
      return false;
    }
  } else {
    bool known_writer = false;
    for (const auto& [k, v] : peer_)
      if (k.second == writer) known_writer = true;
    if (!known_writer && peer_writers() >= static_cast<size_t>(max_peer_writers_)) {
      ++counters_.refused_states;
      return false;
    }
    size_t buildings_of_writer = 0;
    for (const auto& [k, v] : peer_)
      if (k.second == writer) ++buildings_of_writer;
    if (buildings_of_writer >= static_cast<size_t>(bounds_.max_buildings)) {
      ++counters_.refused_states;
      return false;
    }
  }
  m.Enforce(bounds_);
  Invalidate(key.first);
  peer_.insert_or_assign(key, std::move(m));
  ++counters_.peer_states;
  return true;
}

int MemoryStore::DropWriter(const std::string& writer, const std::string& scan) {
  int removed = 0;
  for (auto it = peer_.begin(); it != peer_.end();) {
    if (it->first.second == writer && (scan.empty() || it->first.first == scan)) {
      Invalidate(it->first.first);
      it = peer_.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  if (removed > 0) ++counters_.dropped_writers;
  return removed;
}

const BuildingMemory* MemoryStore::View(const std::string& scan) {
  if (mode_ == MemoryMode::kOff) return nullptr;
  const BuildingMemory* mine = own(scan);
  if (mode_ == MemoryMode::kLocal) return mine;
  auto cached = merged_.find(scan);
  if (cached != merged_.end()) return cached->second.get();
  auto merged = std::make_unique<BuildingMemory>(scan);
  bool any = false;
  // Writer-id order, own state at its own id's place: the result does not depend on who asks.
  std::map<std::string, const BuildingMemory*> states;
  if (mine != nullptr) states.emplace(writer_id_, mine);
  for (auto it = peer_.lower_bound({scan, std::string()}); it != peer_.end() && it->first.first == scan; ++it)
    states.emplace(it->first.second, &it->second);
  uint64_t version = 0;
  for (const auto& [w, s] : states) {
    merged->MergeFrom(*s, bounds_);
    version += s->version();
    any = true;
  }
  if (!any) return nullptr;
  merged->set_version(version);
  return merged_.emplace(scan, std::move(merged)).first->second.get();
}

}  // namespace atena::memory
