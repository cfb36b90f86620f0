// Agents that need no learning, so every reported number has a floor and a ceiling:
// the reference path itself (an evaluator sanity check), a seeded random walk, and a heuristic
// that walks towards the most object-rich view (the view bin facing a neighbour with the most
// annotated objects, never revisiting) for a fixed number of hops, then stops.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"

namespace atena {

enum class ReferenceAgent { kReferencePath, kRandomWalk, kObjectRich };
Result<ReferenceAgent> ParseReferenceAgent(const std::string& name);

struct RandomWalkOptions {
  int min_steps = 4;  // the walk takes a uniformly drawn number of moves in [min_steps, max_steps]
  int max_steps = 7;  // (R2R reference paths have 4–6 moves)
  uint64_t seed = 1;
  int heuristic_hops = 4;  // object-rich heuristic: moves before stopping
};

// One prediction per episode. The random walk never steps straight back to where it came from
// unless it is at a dead end, and is deterministic for (seed, instr_id).
// `objects` is required by the object-rich heuristic.
Result<std::vector<Prediction>> RunReferenceAgent(ReferenceAgent agent, const GraphSet& graphs,
                                                  const EpisodeSet& episodes,
                                                  const RandomWalkOptions& opt = {},
                                                  const ObjectIndex* objects = nullptr);

}  // namespace atena
