// What an agent observes standing at a viewpoint, as the house memory is fed it: the viewpoint's
// position, its navigable neighbours (id and position), the objects its BBox annotation lists
// with their views, and the image summary when the encoder reads image features. This is the one
// place where the graph and the object index are read for the memory: the memory itself only
// ever sees these records.
#pragma once

#include <cstdint>

#include "common/graph/nav_graph.h"
#include "common/memory/house_memory.h"
#include "common/model/trajectory.h"
#include "common/nav/observation.h"

namespace atena {

memory::Position MemoryPosition(const Eigen::Vector3d& p);

// Errors: the feature file's, for a viewpoint it cannot read.
Result<memory::ViewpointObservation> ObserveViewpoint(const ObservationEncoder& enc, const NavGraph& g,
                                                      int vp);

// The observations of every viewpoint on the trajectory's path (the final one included), in order,
// each with the neighbour taken from it.
Result<memory::EpisodeObservations> ObserveEpisode(const ObservationEncoder& enc, const NavGraph& g,
                                                   const Trajectory& traj, uint64_t episode_uid);

}  // namespace atena
