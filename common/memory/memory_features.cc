#include "common/memory/memory_features.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <set>
#include <unordered_set>

#include "common/world/phrasings.h"

namespace atena::memory {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Where the instruction names `name` (the name or a seen phrasing): the end of its last mention
// (a word index + 1), 0 when it is not named.
size_t LastMention(const std::vector<world::TextWord>& words, const std::unordered_set<std::string>& stems,
                   const std::string& name) {
  size_t last = 0;
  auto consider = [&](const std::string& phrase) {
    const auto pw = world::SplitWords(phrase);
    if (pw.empty() || stems.count(pw.front().stem) == 0) return;
    for (const auto& m : world::FindPhrase(words, phrase)) last = std::max(last, m.last);
  };
  consider(name);
  for (const auto& p : world::ObjectPhrasings(name, /*include_unseen=*/false)) consider(p);
  return last;
}

}  // namespace

EpisodeMemory::EpisodeMemory(const BuildingMemory* view, const std::string& instruction,
                             const MemoryLayout& layout, const NameEmbedder* embed,
                             const std::vector<std::string>* extra_vocabulary)
    : view_(view != nullptr && !view->empty() ? view : nullptr), layout_(layout), embed_(embed) {
  if (view_ == nullptr) return;
  const auto words = world::SplitWords(instruction);
  std::unordered_set<std::string> stems;
  for (const auto& w : words) stems.insert(w.stem);
  // Every name the memory holds or the label set has, with the end of its last mention.
  std::unordered_map<std::string, size_t> mention;
  auto note = [&](const std::string& name) {
    auto [it, fresh] = mention.try_emplace(name, 0);
    if (fresh) it->second = LastMention(words, stems, name);
  };
  for (const auto& [id, v] : view_->visited())
    for (const auto& o : v.objects) note(o.name);
  if (extra_vocabulary != nullptr)
    for (const auto& n : *extra_vocabulary) note(n);
  size_t goal_end = 0;
  for (const auto& [name, end] : mention) goal_end = std::max(goal_end, end);
  if (goal_end == 0) return;               // the instruction names no object: nothing to steer toward
  std::set<std::string> goals, landmarks;  // sorted: the lists do not depend on hash order
  for (const auto& [name, end] : mention) {
    if (end == 0) continue;
    landmarks.insert(name);
    if (end == goal_end) goals.insert(name);
  }
  goal_names_.assign(goals.begin(), goals.end());
  landmark_names_.assign(landmarks.begin(), landmarks.end());

  // Per visited viewpoint: goal phrase seen there, share of the named objects seen there.
  std::vector<std::string> sources;
  for (const auto& [id, v] : view_->visited()) {
    bool goal = false;
    std::set<std::string> named;
    for (const auto& o : v.objects) {
      if (mention[o.name] == 0) continue;
      named.insert(o.name);
      goal |= goals.count(o.name) > 0;
    }
    if (!named.empty())
      landmark_at_[id] = static_cast<float>(named.size()) / static_cast<float>(landmarks.size());
    if (goal) {
      goal_at_[id] = true;
      sources.push_back(id);
    }
  }
  if (sources.empty()) return;

  // Multi-source Dijkstra from the goal-phrase viewpoints over the explored subgraph.
  std::unordered_map<std::string, int> index;
  std::vector<const std::string*> names;
  auto node = [&](const std::string& id) {
    auto [it, fresh] = index.try_emplace(id, static_cast<int>(names.size()));
    if (fresh) names.push_back(&it->first);
    return it->second;
  };
  std::vector<std::vector<std::pair<int, double>>> adj;
  for (const auto& [id, v] : view_->visited()) {
    const int a = node(id);
    for (const auto& e : v.edges) {
      const int b = node(e.to);
      if (static_cast<int>(adj.size()) <= std::max(a, b)) adj.resize(std::max(a, b) + 1);
      adj[a].push_back({b, e.length});
      adj[b].push_back({a, e.length});
    }
  }
  adj.resize(names.size());
  std::vector<double> dist(names.size(), kInf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  for (const auto& s : sources) {
    const int i = node(s);
    if (static_cast<int>(dist.size()) <= i) dist.resize(i + 1, kInf), adj.resize(i + 1);
    dist[i] = 0;
    pq.push({0.0, i});
  }
  while (!pq.empty()) {
    auto [d, u] = pq.top();
    pq.pop();
    if (d > dist[u]) continue;
    for (auto [w, len] : adj[u])
      if (d + len < dist[w]) {
        dist[w] = d + len;
        pq.push({dist[w], w});
      }
  }
  for (size_t i = 0; i < names.size(); ++i)
    if (std::isfinite(dist[i])) goal_dist_.emplace(*names[i], dist[i]);
}

double EpisodeMemory::goal_distance(const std::string& vp) const {
  auto it = goal_dist_.find(vp);
  return it == goal_dist_.end() ? kInf : it->second;
}

void EpisodeMemory::Fill(
    const std::string& current, const std::vector<std::string>& cand_ids,
    const std::vector<double>& cand_lengths,
    Eigen::Ref<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> block) const {
  block.setZero();
  const int k = static_cast<int>(cand_ids.size()) + 1;
  const float familiarity =
      view_ == nullptr ? 0.0f : static_cast<float>(std::log1p(view_->visited().size()) / std::log(257.0));
  double d_cur = goal_distance(current);
  for (size_t j = 0; j < cand_ids.size(); ++j)
    d_cur = std::min(d_cur, cand_lengths[j] + goal_distance(cand_ids[j]));
  const bool reachable = std::isfinite(d_cur);
  const VisitedEntry* here = view_ != nullptr ? view_->find_visited(current) : nullptr;
  for (int j = 0; j < k; ++j) {
    const bool stop = j == k - 1;
    const std::string& c = stop ? current : cand_ids[j];
    auto row = block.row(j);
    const VisitedEntry* v = view_ != nullptr ? view_->find_visited(c) : nullptr;
    const bool frontier = v == nullptr && view_ != nullptr && view_->find_frontier(c) != nullptr;
    row[0] = v != nullptr ? 1.0f : 0.0f;
    row[1] = v != nullptr ? static_cast<float>(std::log1p(v->visits.size()) / std::log(33.0)) : 0.0f;
    row[2] = frontier ? 1.0f : 0.0f;
    row[3] = v == nullptr && !frontier ? 1.0f : 0.0f;
    if (auto it = goal_at_.find(c); it != goal_at_.end()) row[4] = 1.0f;
    if (auto it = landmark_at_.find(c); it != landmark_at_.end()) row[5] = it->second;
    const double d_c = stop ? d_cur : goal_distance(c);
    if (!stop && reachable && std::isfinite(d_c))
      row[6] = static_cast<float>(std::clamp((d_cur - d_c) / 3.0, -1.0, 1.0));
    row[7] = reachable ? 1.0f : 0.0f;
    row[8] = std::isfinite(d_c) ? static_cast<float>(std::exp(-d_c / 5.0)) : 0.0f;
    row[9] = familiarity;
    if (!stop && here != nullptr)
      for (const auto& e : here->edges)
        if (e.to == c && e.traversed) row[10] = 1.0f;
    if (v == nullptr) continue;
    int col = kMemoryScalarCols;
    if (layout_.object_cols > 0 && embed_ != nullptr && !v->objects.empty()) {
      auto it = bag_.find(c);
      if (it == bag_.end()) {
        Eigen::VectorXf sum = Eigen::VectorXf::Zero(layout_.object_cols);
        for (const auto& o : v->objects) sum += (*embed_)(o.name);
        sum /= static_cast<float>(v->objects.size());
        it = bag_.emplace(c, std::move(sum)).first;
      }
      row.segment(col, layout_.object_cols) = it->second.transpose();
    }
    col += layout_.object_cols;
    if (layout_.image_cols > 0 && static_cast<int>(v->image_summary.size()) == layout_.image_cols)
      row.segment(col, layout_.image_cols) =
          Eigen::Map<const Eigen::RowVectorXf>(v->image_summary.data(), layout_.image_cols);
  }
}

}  // namespace atena::memory
