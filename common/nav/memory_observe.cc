#include "common/nav/memory_observe.h"

namespace atena {

memory::Position MemoryPosition(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

Result<memory::ViewpointObservation> ObserveViewpoint(const ObservationEncoder& enc, const NavGraph& g,
                                                      int vp) {
  memory::ViewpointObservation o;
  o.vp = g.id(vp);
  o.pos = MemoryPosition(g.position(vp));
  for (int n : g.neighbors(vp)) o.neighbours.push_back({g.id(n), MemoryPosition(g.position(n))});
  if (const ObjectIndex* objects = enc.objects(); objects != nullptr)
    for (const auto& ov : objects->objects_at(g.scan(), o.vp)) {
      memory::SeenObject so;
      so.obj_id = ov.obj_id;
      so.name = ov.name;
      for (int v : ov.visible_pos)
        if (v >= 0 && v < memory::kNumMemoryViews) so.views |= uint64_t{1} << v;
      if (so.views != 0) o.objects.push_back(std::move(so));
    }
  if (const ViewFeatureCache* images = enc.images(); images != nullptr) {
    ATENA_ASSIGN_OR_RETURN(auto got, images->Get(g.scan(), o.vp));
    o.image_summary.assign(got->summary(), got->summary() + images->dim());
  }
  return o;
}

Result<memory::EpisodeObservations> ObserveEpisode(const ObservationEncoder& enc, const NavGraph& g,
                                                   const Trajectory& traj, uint64_t episode_uid) {
  memory::EpisodeObservations ep;
  ep.episode_uid = episode_uid;
  ep.scan = traj.scan;
  ep.steps.reserve(traj.path.size());
  for (size_t i = 0; i < traj.path.size(); ++i) {
    ATENA_ASSIGN_OR_RETURN_WITH(auto o, ObserveViewpoint(enc, g, traj.path[i]), "episode " + traj.instr_id);
    if (i + 1 < traj.path.size()) o.moved_to = g.id(traj.path[i + 1]);
    ep.steps.push_back(std::move(o));
  }
  return ep;
}

}  // namespace atena
