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
    auto got = images->Get(g.scan(), o.vp);
    if (!got.ok()) return got.status();
    o.image_summary.assign((*got)->summary(), (*got)->summary() + images->dim());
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
    auto o = ObserveViewpoint(enc, g, traj.path[i]);
    if (!o.ok()) return o.status().WithContext("episode " + traj.instr_id);
    if (i + 1 < traj.path.size()) o->moved_to = g.id(traj.path[i + 1]);
    ep.steps.push_back(std::move(o).value());
  }
  return ep;
}

}  // namespace atena
