#include "common/memory/house_memory.h"

#include <algorithm>
#include <cmath>

#include "common/core/hash.h"

namespace atena::memory {

namespace {

constexpr uint64_t kViewMask = (uint64_t{1} << kNumMemoryViews) - 1;

bool Finite(const Position& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// Two observations of one viewpoint should agree; when they do not (a hostile or damaged
// replica), the smaller value wins so that every replica picks the same one.
template <typename T>
bool KeepSmaller(T* mine, const T& other) {
  if (other < *mine) {
    *mine = other;
    return true;
  }
  return false;
}

bool InsertVisit(std::vector<uint64_t>* v, uint64_t uid) {
  auto it = std::lower_bound(v->begin(), v->end(), uid);
  if (it != v->end() && *it == uid) return false;
  v->insert(it, uid);
  return true;
}

bool UnionObject(std::vector<SeenObject>* objs, const SeenObject& o) {
  auto it = std::lower_bound(objs->begin(), objs->end(), o.obj_id,
                             [](const SeenObject& a, int32_t id) { return a.obj_id < id; });
  if (it == objs->end() || it->obj_id != o.obj_id) {
    objs->insert(it, SeenObject{o.obj_id, o.name, o.views & kViewMask});
    return true;
  }
  bool changed = KeepSmaller(&it->name, o.name);
  const uint64_t views = it->views | (o.views & kViewMask);
  changed |= views != it->views;
  it->views = views;
  return changed;
}

bool UnionEdge(std::vector<MemoryEdge>* edges, const MemoryEdge& e) {
  auto it = std::lower_bound(edges->begin(), edges->end(), e.to,
                             [](const MemoryEdge& a, const std::string& to) { return a.to < to; });
  if (it == edges->end() || it->to != e.to) {
    edges->insert(it, e);
    return true;
  }
  bool changed = KeepSmaller(&it->length, e.length);
  if (e.traversed && !it->traversed) {
    it->traversed = true;
    changed = true;
  }
  return changed;
}

bool UnionEntry(VisitedEntry* mine, const VisitedEntry& other) {
  bool changed = KeepSmaller(&mine->pos, other.pos);
  for (uint64_t u : other.visits) changed |= InsertVisit(&mine->visits, u);
  for (const auto& o : other.objects) changed |= UnionObject(&mine->objects, o);
  for (const auto& e : other.edges) changed |= UnionEdge(&mine->edges, e);
  if (mine->image_summary.empty() && !other.image_summary.empty()) {
    mine->image_summary = other.image_summary;
    changed = true;
  } else if (!other.image_summary.empty()) {
    changed |= KeepSmaller(&mine->image_summary, other.image_summary);
  }
  // A labelled entry stays labelled: provenance says what the strongest evidence was.
  if (other.provenance > mine->provenance) {
    mine->provenance = other.provenance;
    changed = true;
  }
  return changed;
}

float Length(const Position& a, const Position& b) {
  return static_cast<float>(
      std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z)));
}

template <typename T, typename Less>
void KeepFirst(std::vector<T>* v, size_t n, Less less) {
  if (v->size() <= n) return;
  std::sort(v->begin(), v->end(), less);
  v->resize(n);
}

}  // namespace

Status ValidateBounds(const MemoryBounds& b) {
  constexpr int kMax = 1 << 20;
  for (auto [name, value] : {std::pair{"max_viewpoints", b.max_viewpoints},
                             {"max_buildings", b.max_buildings},
                             {"max_visit_ids", b.max_visit_ids},
                             {"max_objects", b.max_objects},
                             {"max_neighbours", b.max_neighbours}})
    if (value < 1 || value > kMax)
      return Status::InvalidArgument(std::string("memory bounds: ") + name + " must be in [1, " +
                                     std::to_string(kMax) + "], got " + std::to_string(value));
  if (b.max_image_dim < 0 || b.max_image_dim > kMax)
    return Status::InvalidArgument("memory bounds: max_image_dim must be in [0, " + std::to_string(kMax) +
                                   "], got " + std::to_string(b.max_image_dim));
  return Status::Ok();
}

bool EntryRanksBefore(const std::string& a_id, const std::string& b_id) {
  const uint64_t ha = Fnv1a64(a_id), hb = Fnv1a64(b_id);
  if (ha != hb) return ha < hb;
  return a_id < b_id;
}

const VisitedEntry* BuildingMemory::find_visited(const std::string& vp) const {
  auto it = visited_.find(vp);
  return it == visited_.end() ? nullptr : &it->second;
}

const FrontierEntry* BuildingMemory::find_frontier(const std::string& vp) const {
  auto it = frontier_.find(vp);
  return it == frontier_.end() ? nullptr : &it->second;
}

bool BuildingMemory::Feed(const EpisodeObservations& ep, const MemoryBounds& bounds) {
  if (ep.scan != scan_) return false;
  bool changed = false;
  for (const auto& s : ep.steps) {
    if (s.vp.empty()) continue;
    VisitedEntry fresh;
    fresh.pos = s.pos;
    fresh.visits.push_back(ep.episode_uid);
    for (const auto& o : s.objects) UnionObject(&fresh.objects, o);
    for (const auto& n : s.neighbours) {
      if (n.id.empty() || n.id == s.vp) continue;
      UnionEdge(&fresh.edges, MemoryEdge{n.id, Length(s.pos, n.pos), n.id == s.moved_to});
    }
    fresh.image_summary = s.image_summary;
    auto [it, inserted] = visited_.try_emplace(s.vp);
    if (inserted) {
      it->second = std::move(fresh);
      changed = true;
    } else {
      changed |= UnionEntry(&it->second, fresh);
    }
    if (frontier_.erase(s.vp) > 0) changed = true;
  }
  for (const auto& s : ep.steps)
    for (const auto& n : s.neighbours) {
      if (n.id.empty() || visited_.count(n.id) > 0) continue;
      auto [it, inserted] = frontier_.try_emplace(n.id, FrontierEntry{n.pos, Provenance::kObserved});
      if (inserted)
        changed = true;
      else
        changed |= KeepSmaller(&it->second.pos, n.pos);
    }
  Enforce(bounds);
  if (changed) ++version_;
  return changed;
}

void BuildingMemory::MergeFrom(const BuildingMemory& other, const MemoryBounds& bounds) {
  if (other.scan_ != scan_) return;
  for (const auto& [id, v] : other.visited_) {
    auto [it, inserted] = visited_.try_emplace(id, v);
    if (!inserted) UnionEntry(&it->second, v);
    frontier_.erase(id);
  }
  for (const auto& [id, f] : other.frontier_) {
    if (visited_.count(id) > 0) continue;
    auto [it, inserted] = frontier_.try_emplace(id, f);
    if (!inserted) {
      KeepSmaller(&it->second.pos, f.pos);
      it->second.provenance = std::max(it->second.provenance, f.provenance);
    }
  }
  Enforce(bounds);
}

void BuildingMemory::Enforce(const MemoryBounds& b) {
  for (auto& [id, v] : visited_) {
    if (v.visits.size() > static_cast<size_t>(b.max_visit_ids)) v.visits.resize(b.max_visit_ids);
    KeepFirst(&v.objects, b.max_objects,
              [](const SeenObject& x, const SeenObject& y) { return x.obj_id < y.obj_id; });
    KeepFirst(&v.edges, b.max_neighbours,
              [](const MemoryEdge& x, const MemoryEdge& y) { return x.to < y.to; });
    if (v.image_summary.size() > static_cast<size_t>(b.max_image_dim)) v.image_summary.clear();
  }
  const size_t cap = static_cast<size_t>(b.max_viewpoints);
  if (entries() <= cap) return;
  std::vector<std::string> ids;
  ids.reserve(entries());
  for (const auto& kv : visited_) ids.push_back(kv.first);
  for (const auto& kv : frontier_) ids.push_back(kv.first);
  std::nth_element(ids.begin(), ids.begin() + static_cast<long>(cap), ids.end(), EntryRanksBefore);
  for (size_t i = cap; i < ids.size(); ++i) {
    visited_.erase(ids[i]);
    frontier_.erase(ids[i]);
  }
}

Status BuildingMemory::ValidateStructure(const MemoryBounds& b) const {
  const std::string where = "memory of " + (scan_.empty() ? std::string("<no scan>") : scan_);
  if (scan_.empty()) return Status::InvalidArgument("memory: the building (scan) is empty");
  if (entries() > static_cast<size_t>(b.max_viewpoints))
    return Status::InvalidArgument(where + ": " + std::to_string(entries()) +
                                   " viewpoints, more than the bound " + std::to_string(b.max_viewpoints));
  for (const auto& [id, v] : visited_) {
    const std::string at = where + ", viewpoint " + (id.empty() ? std::string("\"\"") : id);
    if (id.empty()) return Status::InvalidArgument(where + ": a viewpoint without an id");
    if (!Finite(v.pos)) return Status::InvalidArgument(at + ": position is not finite");
    if (v.visits.size() > static_cast<size_t>(b.max_visit_ids))
      return Status::InvalidArgument(at + ": " + std::to_string(v.visits.size()) +
                                     " visits, more than the bound " + std::to_string(b.max_visit_ids));
    for (size_t i = 1; i < v.visits.size(); ++i)
      if (v.visits[i - 1] >= v.visits[i])
        return Status::InvalidArgument(at + ": visits not sorted and unique");
    if (v.objects.size() > static_cast<size_t>(b.max_objects))
      return Status::InvalidArgument(at + ": " + std::to_string(v.objects.size()) +
                                     " objects, more than the bound " + std::to_string(b.max_objects));
    for (size_t i = 0; i < v.objects.size(); ++i) {
      if (i > 0 && v.objects[i - 1].obj_id >= v.objects[i].obj_id)
        return Status::InvalidArgument(at + ": objects not sorted by id and unique");
      if ((v.objects[i].views & ~kViewMask) != 0)
        return Status::InvalidArgument(at + ": object " + std::to_string(v.objects[i].obj_id) +
                                       " is visible in a view outside 0-35");
    }
    if (v.edges.size() > static_cast<size_t>(b.max_neighbours))
      return Status::InvalidArgument(at + ": " + std::to_string(v.edges.size()) +
                                     " edges, more than the bound " + std::to_string(b.max_neighbours));
    for (size_t i = 0; i < v.edges.size(); ++i) {
      const auto& e = v.edges[i];
      if (e.to.empty() || e.to == id)
        return Status::InvalidArgument(at + ": an edge to itself or to no viewpoint");
      if (i > 0 && v.edges[i - 1].to >= e.to)
        return Status::InvalidArgument(at + ": edges not sorted and unique");
      if (!std::isfinite(e.length) || e.length < 0)
        return Status::InvalidArgument(at + ": edge to " + e.to + " has length " + std::to_string(e.length));
    }
    if (v.image_summary.size() > static_cast<size_t>(b.max_image_dim))
      return Status::InvalidArgument(at + ": image summary of width " +
                                     std::to_string(v.image_summary.size()) + ", more than the bound " +
                                     std::to_string(b.max_image_dim));
    for (float x : v.image_summary)
      if (!std::isfinite(x)) return Status::InvalidArgument(at + ": image summary is not finite");
    if (v.provenance != Provenance::kObserved && v.provenance != Provenance::kLabelled)
      return Status::InvalidArgument(at + ": unknown provenance");
  }
  for (const auto& [id, f] : frontier_) {
    if (id.empty()) return Status::InvalidArgument(where + ": a frontier viewpoint without an id");
    if (visited_.count(id) > 0)
      return Status::InvalidArgument(where + ": viewpoint " + id + " is both visited and frontier");
    if (!Finite(f.pos))
      return Status::InvalidArgument(where + ", frontier " + id + ": position is not finite");
    if (f.provenance != Provenance::kObserved && f.provenance != Provenance::kLabelled)
      return Status::InvalidArgument(where + ", frontier " + id + ": unknown provenance");
  }
  return Status::Ok();
}

}  // namespace atena::memory
