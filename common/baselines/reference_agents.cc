#include "common/baselines/reference_agents.h"

#include <algorithm>
#include <functional>

#include "common/core/hash.h"
#include "common/graph/geometry.h"

namespace atena {

Result<ReferenceAgent> ParseReferenceAgent(const std::string& name) {
  if (name == "reference") return ReferenceAgent::kReferencePath;
  if (name == "random") return ReferenceAgent::kRandomWalk;
  if (name == "heuristic") return ReferenceAgent::kObjectRich;
  return Status::InvalidArgument("unknown reference agent '" + name +
                                 "' (expected reference, random or heuristic)");
}

namespace {

// Number of annotated objects visible in the view bin facing each neighbour of `vp`.
int ObjectsFacing(const NavGraph& g, const ObjectIndex& objects, int vp, int nb) {
  const int view =
      ViewIndex(HeadingTo(g.position(vp), g.position(nb)), ElevationTo(g.position(vp), g.position(nb)));
  int n = 0;
  for (const auto& o : objects.objects_at(g.scan(), g.id(vp)))
    n += std::find(o.visible_pos.begin(), o.visible_pos.end(), view) != o.visible_pos.end();
  return n;
}

}  // namespace

Result<std::vector<Prediction>> RunReferenceAgent(ReferenceAgent agent, const GraphSet& graphs,
                                                  const EpisodeSet& episodes, const RandomWalkOptions& opt,
                                                  const ObjectIndex* objects) {
  if (agent == ReferenceAgent::kObjectRich && objects == nullptr)
    return Status::InvalidArgument("the object-rich heuristic needs object annotations (--bbox)");
  if (opt.min_steps < 0 || opt.max_steps < opt.min_steps)
    return Status::InvalidArgument("random walk: need 0 <= min_steps <= max_steps");
  std::vector<Prediction> out;
  out.reserve(episodes.episodes.size());
  for (const auto& ep : episodes.episodes) {
    Prediction p;
    p.instr_id = ep.instr_id;
    if (agent == ReferenceAgent::kReferencePath) {
      p.trajectory = ep.path;
      p.pred_obj_id = ep.obj_id;
      out.push_back(std::move(p));
      continue;
    }
    ATENA_ASSIGN_OR_RETURN_WITH(auto g, graphs.get(ep.scan), "episode " + ep.instr_id);
    const NavGraph& graph = *g;
    int cur = graph.index_of(ep.path.front());
    if (cur < 0)
      return Status::Corruption("episode " + ep.instr_id + ": start viewpoint " + ep.path.front() +
                                " not in scan " + ep.scan);
    uint64_t state = SplitMix64(opt.seed ^ Fnv1a64(ep.instr_id));
    auto next = [&] { return state = SplitMix64(state); };
    if (agent == ReferenceAgent::kObjectRich) {
      std::vector<int> visited = {cur};
      p.trajectory.push_back(graph.id(cur));
      for (int s = 0; s < opt.heuristic_hops; ++s) {
        int best = -1, best_n = -1;
        for (int v : graph.neighbors(cur)) {
          if (std::find(visited.begin(), visited.end(), v) != visited.end()) continue;
          const int n = ObjectsFacing(graph, *objects, cur, v);
          if (n > best_n) best = v, best_n = n;
        }
        if (best < 0) break;
        cur = best;
        visited.push_back(cur);
        p.trajectory.push_back(graph.id(cur));
      }
      out.push_back(std::move(p));
      continue;
    }
    const int span = opt.max_steps - opt.min_steps + 1;
    const int steps = opt.min_steps + static_cast<int>(next() % span);
    int prev = -1;
    p.trajectory.push_back(graph.id(cur));
    for (int s = 0; s < steps; ++s) {
      const auto& nb = graph.neighbors(cur);
      if (nb.empty()) break;
      std::vector<int> options;
      for (int v : nb)
        if (v != prev) options.push_back(v);
      if (options.empty()) options = nb;
      prev = cur;
      cur = options[next() % options.size()];
      p.trajectory.push_back(graph.id(cur));
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace atena
