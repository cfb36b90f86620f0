#include "common/graph/nav_graph.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <queue>

#include "common/core/json_file.h"

namespace atena {

namespace {

// Dijkstra from `src` writing one row of distances and, for each target, the predecessor of the
// target on the tree rooted at `src`. Because edges are undirected, pred_row[a] (tree rooted at b)
// is the first hop from a towards b, which is what next_hop needs.
void Dijkstra(const std::vector<std::vector<std::pair<int, double>>>& wadj, int src, double* dist_row,
              int32_t* pred_row) {
  const int n = static_cast<int>(wadj.size());
  std::fill(dist_row, dist_row + n, kUnreachable);
  std::fill(pred_row, pred_row + n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  dist_row[src] = 0.0;
  pred_row[src] = src;
  pq.emplace(0.0, src);
  while (!pq.empty()) {
    auto [d, u] = pq.top();
    pq.pop();
    if (d > dist_row[u]) continue;
    for (auto [v, w] : wadj[u]) {
      const double nd = d + w;
      if (nd < dist_row[v] - 1e-12) {
        dist_row[v] = nd;
        pred_row[v] = u;
        pq.emplace(nd, v);
      } else if (nd <= dist_row[v] + 1e-12 && u < pred_row[v]) {
        pred_row[v] = u;  // equal-length paths: prefer the smaller index so paths are deterministic
      }
    }
  }
}

}  // namespace

Result<NavGraph> NavGraph::Build(std::string scan, std::vector<Viewpoint> vps,
                                 const std::vector<std::pair<int, int>>& edges) {
  NavGraph g;
  g.scan_ = std::move(scan);
  g.vps_ = std::move(vps);
  const int n = g.size();
  g.index_.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (!g.index_.emplace(g.vps_[i].id, i).second)
      return Status::Corruption("scan " + g.scan_ + ": duplicate viewpoint " + g.vps_[i].id);
  }
  g.adj_.assign(n, {});
  std::vector<std::vector<std::pair<int, double>>> wadj(n);
  for (auto [a, b] : edges) {
    if (a < 0 || b < 0 || a >= n || b >= n)
      return Status::Corruption("scan " + g.scan_ + ": edge (" + std::to_string(a) + ", " +
                                std::to_string(b) + ") out of range");
    if (a == b) continue;
    g.adj_[a].push_back(b);
    g.adj_[b].push_back(a);
  }
  for (int i = 0; i < n; ++i) {
    auto& v = g.adj_[i];
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    g.num_edges_ += static_cast<int64_t>(v.size());
    for (int j : v) wadj[i].emplace_back(j, g.euclidean(i, j));
  }
  g.num_edges_ /= 2;
  g.dist_.resize(static_cast<size_t>(n) * n);
  std::vector<int32_t> pred(static_cast<size_t>(n) * n);
  for (int s = 0; s < n; ++s) Dijkstra(wadj, s, &g.dist_[size_t(s) * n], &pred[size_t(s) * n]);
  // next_[a][b] = predecessor of a in the tree rooted at b.
  g.next_.resize(static_cast<size_t>(n) * n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) g.next_[size_t(a) * n + b] = pred[size_t(b) * n + a];
  return g;
}

int NavGraph::index_of(std::string_view id) const {
  auto it = index_.find(std::string(id));
  return it == index_.end() ? -1 : it->second;
}

bool NavGraph::adjacent(int a, int b) const {
  const auto& v = adj_[a];
  return std::binary_search(v.begin(), v.end(), b);
}

std::vector<int> NavGraph::shortest_path(int a, int b) const {
  std::vector<int> path;
  if (next_hop(a, b) < 0) return path;
  path.push_back(a);
  while (a != b) {
    a = next_hop(a, b);
    path.push_back(a);
  }
  return path;
}

Result<NavGraph> LoadConnectivityFile(const std::string& path, const std::string& scan) {
  ATENA_ASSIGN_OR_RETURN(auto parsed, ReadJsonFile(path));
  const nlohmann::json& j = parsed;
  if (!j.is_array()) return Status::Corruption(path + ": expected a JSON array of viewpoints");
  const int total = static_cast<int>(j.size());
  std::vector<int> file_to_graph(total, -1);
  std::vector<Viewpoint> vps;
  for (int i = 0; i < total; ++i) {
    const auto& e = j[i];
    auto where = [&](const std::string& what) {
      std::string id = e.is_object() && e.contains("image_id") && e["image_id"].is_string()
                           ? e["image_id"].get<std::string>()
                           : "?";
      return Status::Corruption(path + ": entry " + std::to_string(i) + " (image_id " + id + "): " + what);
    };
    if (!e.is_object()) return where("not an object");
    if (!e.contains("image_id") || !e["image_id"].is_string()) return where("missing string image_id");
    if (!e.contains("included") || !e["included"].is_boolean()) return where("missing boolean 'included'");
    if (!e.contains("pose") || !e["pose"].is_array()) return where("missing array 'pose'");
    if (e["pose"].size() != 16)
      return where("pose has " + std::to_string(e["pose"].size()) + " numbers, expected 16");
    for (const auto& x : e["pose"])
      if (!x.is_number() || !std::isfinite(x.get<double>())) return where("pose has a non-finite entry");
    for (const char* key : {"unobstructed", "visible"}) {
      if (e.contains(key)) {
        if (!e[key].is_array()) return where(std::string("'") + key + "' is not an array");
        if (static_cast<int>(e[key].size()) != total)
          return where(std::string("'") + key + "' has " + std::to_string(e[key].size()) +
                       " entries, expected " + std::to_string(total));
      } else if (std::string(key) == "unobstructed") {
        return where("missing array 'unobstructed'");
      }
    }
    if (!e["included"].get<bool>()) continue;
    Viewpoint vp;
    vp.id = e["image_id"].get<std::string>();
    const auto& p = e["pose"];
    vp.position = {p[3].get<double>(), p[7].get<double>(), p[11].get<double>()};
    if (e.contains("height") && e["height"].is_number()) vp.height = e["height"].get<double>();
    file_to_graph[i] = static_cast<int>(vps.size());
    vps.push_back(std::move(vp));
  }
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < total; ++i) {
    if (file_to_graph[i] < 0) continue;
    const auto& un = j[i]["unobstructed"];
    for (int k = i + 1; k < total; ++k) {
      if (!un[k].is_boolean())
        return Status::Corruption(path + ": entry " + std::to_string(i) + ": unobstructed[" +
                                  std::to_string(k) + "] is not a boolean");
      const bool fwd = un[k].get<bool>();
      const auto& back = j[k]["unobstructed"][i];
      if (!back.is_boolean())
        return Status::Corruption(path + ": entry " + std::to_string(k) + ": unobstructed[" +
                                  std::to_string(i) + "] is not a boolean");
      if (fwd != back.get<bool>())
        return Status::Corruption(path + ": asymmetric edge between entry " + std::to_string(i) + " (" +
                                  j[i]["image_id"].get<std::string>() + ") and entry " + std::to_string(k) +
                                  " (" + j[k]["image_id"].get<std::string>() + ")");
      if (fwd && file_to_graph[k] >= 0) edges.emplace_back(file_to_graph[i], file_to_graph[k]);
    }
  }
  auto g = NavGraph::Build(scan, std::move(vps), edges);
  if (!g.ok()) return g.status().WithContext(path);
  return g;
}

}  // namespace atena
