// One agent's view of the fleet's house memory: its own observations per building (what it
// publishes and persists), the latest state each peer writer published per building, and the
// merged view the policy navigates with. The merge over writers is computed in writer-id order
// from the states alone, so every agent holding the same states navigates with the same memory.
//
// A peer's state replaces that writer's previous one only when its version is newer (a late or
// repeated sample changes nothing). Peer states are not re-published: a writer's instance holds
// only what that writer observed, so an operator can drop one writer (DropWriter) and every
// replica forgets exactly what it said.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/memory/house_memory.h"

namespace atena::memory {

enum class MemoryMode { kOff, kLocal, kShared };

// A writer's own state of `scan` among its buildings, made when absent; beyond `max_buildings`
// the building with the fewest entries (then the largest scan id) goes first (its scan in
// `evicted`, else ""). One rule for the live store and for the state directory's replay.
BuildingMemory& OwnBuildingFor(std::map<std::string, BuildingMemory>* own, const std::string& scan,
                               int max_buildings, std::string* evicted = nullptr);
const char* MemoryModeName(MemoryMode m);

struct StoreCounters {
  long peer_states = 0;      // accepted peer states
  long stale_states = 0;     // a peer state no newer than the one held (ignored)
  long refused_states = 0;   // over the writer bound (see PutPeer)
  long dropped_writers = 0;  // DropWriter calls that removed something
};

class MemoryStore {
 public:
  // `max_peer_writers`: distinct peer writers held at once (a peer inventing writer ids must not
  // grow a process without end).
  MemoryStore(std::string writer_id, MemoryMode mode, MemoryBounds bounds, int max_peer_writers = 256);

  const std::string& writer_id() const { return writer_id_; }
  MemoryMode mode() const { return mode_; }
  const MemoryBounds& bounds() const { return bounds_; }

  // Adds one of this agent's episodes. Returns the building's own state when it changed (to
  // publish), else null. The store's own buildings are bounded by bounds.max_buildings: a new
  // building beyond it evicts the one with the fewest entries (then the largest scan id).
  const BuildingMemory* FeedOwn(const EpisodeObservations& ep);
  const BuildingMemory* own(const std::string& scan) const;
  const std::map<std::string, BuildingMemory>& own_all() const { return own_; }
  // Restores the own state of a building (from the state directory). Replaces what was there.
  void RestoreOwn(BuildingMemory m);

  // A peer writer's state of a building (already validated by the caller). Ignored when it is
  // this store's own writer id, or not newer than the one held; refused (false) when it would be
  // a writer beyond max_peer_writers. Returns whether it was taken.
  bool PutPeer(const std::string& writer, BuildingMemory m);
  // Forgets a writer's states (all buildings when `scan` is empty). Returns how many were removed.
  int DropWriter(const std::string& writer, const std::string& scan = "");
  size_t peer_writers() const;

  // What the policy navigates with in `scan`: kLocal, the own state; kShared, the merge of the
  // own and every peer state; null when there is nothing (or kOff). Valid until the next call
  // that changes the store.
  const BuildingMemory* View(const std::string& scan);

  const StoreCounters& counters() const { return counters_; }

 private:
  std::string writer_id_;
  MemoryMode mode_;
  MemoryBounds bounds_;
  int max_peer_writers_;
  std::map<std::string, BuildingMemory> own_;                           // by scan
  std::map<std::pair<std::string, std::string>, BuildingMemory> peer_;  // (scan, writer)
  std::map<std::string, std::unique_ptr<BuildingMemory>> merged_;       // by scan; absent = stale
  StoreCounters counters_;
  void Invalidate(const std::string& scan) { merged_.erase(scan); }
};

}  // namespace atena::memory
