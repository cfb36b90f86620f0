// The house memory: what agents observed in one building, kept across episodes. It is fed only
// the agent's own observations (ViewpointObservation: what it saw standing somewhere) and holds no
// handle to the navigation graph or the object index, so nothing it offers the policy can come
// from a part of the building no agent has seen.
//
// Per building (scan):
//   visited   viewpoints an agent stood at: their position, the episodes that stood there (by
//             episode uid, so a resent episode counts once), the objects seen there with the
//             views they are visible in, the navigable neighbours seen as candidates (edge length,
//             and whether an agent took that edge), a summary of the image features if any;
//   frontier  neighbours seen as candidates but never stood at: id and position only, never
//             their objects.
// Every entry records its provenance (`observed`; `labelled` is reserved for goals a person marks).
//
// Bounded: MemoryBounds caps every list. Over a bound, what is kept is fixed by the items' ids
// alone (viewpoints by EntryRanksBefore, a hash of the id; visits, objects and edges by smallest
// id), never by their contents, so that bounded merging stays a union: two replicas that merged the
// same states hold the same entries whatever the order of the merges, and an evicted entry never
// comes back (the ids a building holds only grow, so the kept set's threshold only falls).
// Merging is a union: commutative, associative and idempotent (the merge of the same state twice
// is that state), which is what lets a fleet's replicas converge.
//
// No I/O, no logging, no DDS (memory_codec.h converts to and from bytes).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace atena::memory {

enum class Provenance : uint8_t { kObserved = 0, kLabelled = 1 };

struct Position {
  double x = 0, y = 0, z = 0;
  bool operator==(const Position&) const = default;
  auto operator<=>(const Position&) const = default;
};

inline constexpr int kNumMemoryViews = 36;  // 12 headings × 3 elevations

struct SeenObject {
  int32_t obj_id = -1;
  std::string name;
  uint64_t views = 0;  // bit v: visible in view v (0 ≤ v < 36)
  bool operator==(const SeenObject&) const = default;
};

struct SeenNeighbour {
  std::string id;
  Position pos;
  bool operator==(const SeenNeighbour&) const = default;
};

// What an agent observed standing at one viewpoint.
struct ViewpointObservation {
  std::string vp;
  Position pos;
  std::vector<SeenNeighbour> neighbours;  // navigable candidates seen there
  std::vector<SeenObject> objects;        // objects visible there (BBox annotations)
  std::vector<float> image_summary;       // mean of the 36 views' image features; empty if none
  std::string moved_to;                   // the neighbour taken from here; "" where it stopped
};

// One episode's observations, in path order (the final viewpoint included).
struct EpisodeObservations {
  uint64_t episode_uid = 0;
  std::string scan;
  std::vector<ViewpointObservation> steps;
};

struct MemoryBounds {
  int max_viewpoints = 4096;  // visited + frontier entries per building
  int max_buildings = 256;    // buildings per replica (a store)
  int max_visit_ids = 32;     // episode uids kept per viewpoint (the smallest)
  int max_objects = 256;      // objects kept per viewpoint (the smallest ids)
  int max_neighbours = 32;    // edges kept per viewpoint (the smallest ids)
  int max_image_dim = 4096;   // image summary width
};
// InvalidArgument naming the field when a bound is < 1 (image dim: < 0) or absurdly large.
Status ValidateBounds(const MemoryBounds& b);

struct MemoryEdge {
  std::string to;
  float length = 0;  // metres, from the two observed positions
  bool traversed = false;
  bool operator==(const MemoryEdge&) const = default;
};

struct VisitedEntry {
  Position pos;
  std::vector<uint64_t> visits;     // episode uids, sorted ascending, unique
  std::vector<SeenObject> objects;  // sorted by obj_id, unique ids
  std::vector<MemoryEdge> edges;    // sorted by `to`, unique
  std::vector<float> image_summary;
  Provenance provenance = Provenance::kObserved;
  bool operator==(const VisitedEntry&) const = default;
};

struct FrontierEntry {
  Position pos;
  Provenance provenance = Provenance::kObserved;
  bool operator==(const FrontierEntry&) const = default;
};

// One building's memory: one writer's own observations, or the merge of several writers'.
class BuildingMemory {
 public:
  BuildingMemory() = default;
  explicit BuildingMemory(std::string scan) : scan_(std::move(scan)) {}

  const std::string& scan() const { return scan_; }
  const std::map<std::string, VisitedEntry>& visited() const { return visited_; }
  const std::map<std::string, FrontierEntry>& frontier() const { return frontier_; }
  const VisitedEntry* find_visited(const std::string& vp) const;
  const FrontierEntry* find_frontier(const std::string& vp) const;
  bool empty() const { return visited_.empty() && frontier_.empty(); }
  size_t entries() const { return visited_.size() + frontier_.size(); }
  // Episodes fed into this state that changed it (a writer's version; 0 for a fresh memory).
  uint64_t version() const { return version_; }
  void set_version(uint64_t v) { version_ = v; }

  // Adds one episode's observations (its scan must be this memory's). Feeding the same episode
  // again changes nothing (every visit is keyed by the episode uid, every other part is a union).
  // Returns whether anything changed (then the version is bumped).
  bool Feed(const EpisodeObservations& ep, const MemoryBounds& bounds);
  // The union with `other` (same scan), then the bounds. Does not change the version.
  void MergeFrom(const BuildingMemory& other, const MemoryBounds& bounds);
  // Applies the bounds (after a decode, or a change of bounds).
  void Enforce(const MemoryBounds& bounds);

  // Checks what a decoded state must satisfy: lists sorted and unique, views within 36 bits,
  // finite positions and lengths, within `bounds`, and every viewpoint id known to `known_vp`
  // (the receiving agent's graph of this scan; null: not checked). Errors name the entry.
  template <typename KnownVp>
  Status Validate(const MemoryBounds& bounds, const KnownVp& known_vp) const;
  Status ValidateStructure(const MemoryBounds& bounds) const;

  // Raw access for decoding (then Validate): fills the lists as they are.
  std::map<std::string, VisitedEntry>* mutable_visited() { return &visited_; }
  std::map<std::string, FrontierEntry>* mutable_frontier() { return &frontier_; }

  bool operator==(const BuildingMemory&) const = default;

 private:
  std::string scan_;
  std::map<std::string, VisitedEntry> visited_;
  std::map<std::string, FrontierEntry> frontier_;
  uint64_t version_ = 0;
};

// The fixed order viewpoints are kept by when a building is over its bound (visited and
// frontier alike): a 64-bit hash of the id, then the id. True when `a` ranks before `b`.
bool EntryRanksBefore(const std::string& a_id, const std::string& b_id);

template <typename KnownVp>
Status BuildingMemory::Validate(const MemoryBounds& bounds, const KnownVp& known_vp) const {
  ATENA_RETURN_IF_ERROR(ValidateStructure(bounds));
  for (const auto& [id, v] : visited_) {
    if (!known_vp(id))
      return Status::NotFound("memory of " + scan_ + ": viewpoint " + id + " is not in the building");
    for (const auto& e : v.edges)
      if (!known_vp(e.to))
        return Status::NotFound("memory of " + scan_ + ": viewpoint " + id + " has an edge to " + e.to +
                                ", which is not in the building");
  }
  for (const auto& [id, f] : frontier_)
    if (!known_vp(id))
      return Status::NotFound("memory of " + scan_ + ": frontier " + id + " is not in the building");
  return Status::Ok();
}

}  // namespace atena::memory
