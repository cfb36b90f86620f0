#include "common/nav/oracle.h"

#include <algorithm>
#include <cmath>

#include "common/core/hash.h"

namespace atena {

Status ValidateOracleConfig(const OracleConfig& c) {
  if (!(c.flip_rate >= 0 && c.flip_rate <= 1))
    return Status::InvalidArgument("oracle flip rate must be in [0, 1]");
  if (!(c.latency_mean_s >= 0) || !std::isfinite(c.latency_mean_s))
    return Status::InvalidArgument("oracle latency must be a finite number >= 0");
  if (!(c.latency_max_s >= 0)) return Status::InvalidArgument("oracle latency cap must be >= 0");
  return Status::Ok();
}

ScriptedOracle::ScriptedOracle(const GraphSet* graphs, const EpisodeSet* episodes, const ObjectIndex* objects,
                               const OracleConfig& config)
    : graphs_(graphs), episodes_(episodes), objects_(objects), cfg_(config) {}

Result<bool> ScriptedOracle::Truth(const Trajectory& traj) const {
  const Episode* ep = episodes_->find(traj.instr_id);
  if (ep == nullptr) return Status::NotFound("oracle: unknown instr_id " + traj.instr_id);
  ATENA_ASSIGN_OR_RETURN_WITH(auto g, graphs_->get(ep->scan), "oracle: episode " + traj.instr_id);
  if (traj.path.empty())
    return Status::InvalidArgument("oracle: episode " + traj.instr_id + " has an empty path");
  const int final_vp = traj.path.back();
  if (final_vp < 0 || final_vp >= g->size())
    return Status::InvalidArgument("oracle: episode " + traj.instr_id + ": final viewpoint out of range");
  if (episodes_->task == Task::kR2R) {
    const int goal = g->index_of(ep->path.back());
    if (goal < 0) return Status::Corruption("oracle: episode " + traj.instr_id + ": goal not in scan");
    return g->distance(final_vp, goal) < 3.0;
  }
  if (objects_ == nullptr) return Status::FailedPrecondition("oracle: REVERIE needs object annotations");
  const auto& goals = objects_->goal_viewpoints(ep->scan, ep->obj_id);
  return std::binary_search(goals.begin(), goals.end(), g->id(final_vp));
}

Result<OracleAnswer> ScriptedOracle::Answer(const Trajectory& traj, int attempt) const {
  ATENA_ASSIGN_OR_RETURN(auto truth, Truth(traj));
  OracleAnswer a;
  a.truth = truth;
  uint64_t h = SplitMix64(cfg_.seed ^ Fnv1a64(traj.instr_id) ^ (static_cast<uint64_t>(attempt) << 40));
  a.success = UnitFromBits(h) < cfg_.flip_rate ? !a.truth : a.truth;
  if (cfg_.latency_mean_s > 0) {
    h = SplitMix64(h);
    a.latency_s = std::min(cfg_.latency_max_s, -cfg_.latency_mean_s * std::log(1.0 - UnitFromBits(h)));
  }
  return a;
}

}  // namespace atena
