#include "common/world/episode_sampler.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "common/world/object_catalog.h"
#include "common/world/random.h"

namespace atena::world {

namespace {

// Hops along the reader's shortest path, or cap + 1 when longer (or unreachable).
int Hops(const NavGraph& g, int a, int b, int cap) {
  int hops = 0;
  while (a != b) {
    a = g.next_hop(a, b);
    if (a < 0 || ++hops > cap) return cap + 1;
  }
  return hops;
}

std::vector<int> ToHousePath(const HouseGraph& g, int a, int b) {
  std::vector<int> path;
  for (int v : g.graph.shortest_path(a, b)) path.push_back(g.to_vp[v]);
  return path;
}

}  // namespace

Result<HouseGraph> BuildHouseGraph(const House& h) {
  HouseGraph g;
  g.to_graph.assign(h.vps.size(), -1);
  std::vector<Viewpoint> vps;
  for (size_t i = 0; i < h.vps.size(); ++i) {
    if (!h.vps[i].included) continue;
    g.to_graph[i] = static_cast<int>(vps.size());
    g.to_vp.push_back(static_cast<int>(i));
    vps.push_back({h.vps[i].image_id, h.vps[i].position, h.vps[i].camera_height});
  }
  std::vector<std::pair<int, int>> edges;
  for (auto [a, b] : h.edges)
    if (g.to_graph[a] >= 0 && g.to_graph[b] >= 0) edges.emplace_back(g.to_graph[a], g.to_graph[b]);
  ATENA_ASSIGN_OR_RETURN(auto built, NavGraph::Build(h.scan, std::move(vps), edges));
  g.graph = std::move(built);
  return g;
}

std::vector<std::vector<SampledPath>> SampleR2RPaths(const House& h, const HouseGraph& g,
                                                     const std::vector<int>& counts, Rng& rng) {
  struct Pair {
    double key;
    int a, b;
  };
  const int n = g.graph.size();
  std::vector<Pair> pairs;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      const int hops = Hops(g.graph, a, b, kMaxHops);
      if (hops < kMinHops || hops > kMaxHops) continue;
      const bool same_room = h.vps[g.to_vp[a]].room == h.vps[g.to_vp[b]].room;
      const double w = same_room ? 0.15 : 1.0;
      // Weighted sampling without replacement (Efraimidis–Spirakis): keep the largest log(u)/w.
      const double u = std::max(rng.Uniform(), 1e-300);
      pairs.push_back({std::log(u) / w, a, b});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
    return std::tie(y.key, x.a, x.b) < std::tie(x.key, y.a, y.b);
  });
  std::vector<std::vector<SampledPath>> out(counts.size());
  size_t next = 0;
  for (size_t k = 0; k < counts.size(); ++k) {
    for (int i = 0; i < counts[k] && next < pairs.size(); ++i, ++next)
      out[k].push_back({ToHousePath(g, pairs[next].a, pairs[next].b), -1});
  }
  return out;
}

std::vector<int> NameableTargets(const House& h) {
  std::map<std::tuple<int, RoomType, int>, int> count;
  auto key = [&](const HouseObject& o) {
    return std::make_tuple(o.category, h.rooms[o.room].type, h.rooms[o.room].level);
  };
  for (const HouseObject& o : h.objects) ++count[key(o)];
  std::vector<int> out;
  for (const HouseObject& o : h.objects)
    if (count[key(o)] == 1 && ObjectCategories()[o.category].nameable) out.push_back(o.obj_id);
  return out;
}

std::vector<std::vector<SampledPath>> SampleReveriePaths(
    const House& h, const HouseGraph& g, const std::vector<std::vector<ObjectView>>& annotations,
    const std::vector<int>& counts, double atypical_target_rate, Rng& rng) {
  struct Target {
    int obj;
    int goal;                 // graph index
    std::vector<int> starts;  // graph indices, shuffled; consumed from the back
  };
  std::vector<Target> targets;
  for (int obj : NameableTargets(h)) {
    const HouseObject& o = h.objects[obj];
    int goal = -1;
    double best = 1e18;
    bool best_in_room = false;
    for (size_t v = 0; v < annotations.size(); ++v) {
      const auto& objs = annotations[v];
      const bool listed =
          std::any_of(objs.begin(), objs.end(), [&](const ObjectView& ov) { return ov.obj_id == obj; });
      if (!listed || g.to_graph[v] < 0) continue;
      // A goal inside the object's room beats a closer one seen through a doorway.
      const bool in_room = h.vps[v].room == o.room;
      const double d = (h.vps[v].position - o.centre).head<2>().norm();
      if ((in_room && !best_in_room) || (in_room == best_in_room && d < best)) {
        goal = g.to_graph[v];
        best = d;
        best_in_room = in_room;
      }
    }
    if (goal < 0) continue;
    Target t{obj, goal, {}};
    for (int s = 0; s < g.graph.size(); ++s) {
      const int hops = Hops(g.graph, s, goal, kMaxHops);
      if (hops >= kMinHops && hops <= kMaxHops) t.starts.push_back(s);
    }
    if (t.starts.empty()) continue;
    rng.Shuffle(t.starts);
    targets.push_back(std::move(t));
  }
  std::vector<std::vector<SampledPath>> out(counts.size());
  for (size_t k = 0; k < counts.size(); ++k) {
    for (int i = 0; i < counts[k]; ++i) {
      std::vector<int> all, atypical;
      for (size_t t = 0; t < targets.size(); ++t) {
        if (targets[t].starts.empty()) continue;
        all.push_back(static_cast<int>(t));
        if (h.objects[targets[t].obj].atypical) atypical.push_back(static_cast<int>(t));
      }
      if (all.empty()) break;
      const bool pick_atypical = rng.Bernoulli(atypical_target_rate);
      Target& t = targets[rng.Pick(pick_atypical && !atypical.empty() ? atypical : all)];
      const int start = t.starts.back();
      t.starts.pop_back();
      out[k].push_back({ToHousePath(g, start, t.goal), t.obj});
    }
  }
  return out;
}

}  // namespace atena::world
