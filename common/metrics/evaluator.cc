#include "common/metrics/evaluator.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <span>
#include <string_view>
#include <unordered_map>

#include "common/metrics/metrics.h"

namespace atena {

namespace {

struct MetricDef {
  const char* name;
  double Scores::*field;
  bool rate;  // reported ×100 in the means
};

constexpr MetricDef kR2RMetrics[] = {
    {"tl", &Scores::tl, false},    {"ne", &Scores::ne, false},  {"sr", &Scores::sr, true},
    {"osr", &Scores::osr, true},   {"spl", &Scores::spl, true}, {"ndtw", &Scores::ndtw, true},
    {"sdtw", &Scores::sdtw, true}, {"cls", &Scores::cls, true},
};
constexpr MetricDef kReverieMetrics[] = {
    {"tl", &Scores::tl, false},  {"sr", &Scores::sr, true},   {"osr", &Scores::osr, true},
    {"spl", &Scores::spl, true}, {"rgs", &Scores::rgs, true}, {"rgspl", &Scores::rgspl, true},
};

std::span<const MetricDef> MetricsOf(Task task) {
  if (task == Task::kR2R) return kR2RMetrics;
  return kReverieMetrics;
}

Scores FromR2R(const R2RScores& s) {
  Scores o;
  o.tl = s.tl;
  o.ne = s.ne;
  o.sr = s.sr;
  o.osr = s.osr;
  o.spl = s.spl;
  o.ndtw = s.ndtw;
  o.sdtw = s.sdtw;
  o.cls = s.cls;
  return o;
}

Scores FromReverie(const ReverieScores& s) {
  Scores o;
  o.tl = s.tl;
  o.sr = s.sr;
  o.osr = s.osr;
  o.spl = s.spl;
  o.rgs = s.rgs;
  o.rgspl = s.rgspl;
  return o;
}

// Buffers reused across predictions so scoring thousands of episodes allocates almost nothing.
struct Workspace {
  std::vector<int> path;
  std::vector<int> ref;
  std::vector<int> goals;
  MetricScratch metric;
  std::unordered_map<std::string_view, const NavGraph*> graphs;  // keys view EpisodeSet strings
};

class PredictionScorer {
 public:
  PredictionScorer(Task task, const GraphSet& graphs, const ObjectIndex* objects, Workspace* ws)
      : task_(task), graphs_(graphs), objects_(objects), ws_(*ws) {}

  Status Score(const Episode& ep, const Prediction& pred, Scores* out) {
    if (pred.trajectory.empty()) return Status::Corruption("empty trajectory");
    if (pred.trajectory.front() != ep.path.front())
      return Status::Corruption("trajectory starts at " + pred.trajectory.front() +
                                ", not at the episode's start " + ep.path.front());
    const NavGraph* g = Graph(ep.scan);
    if (g == nullptr) return Status::Corruption("scan " + ep.scan + " is not loaded");
    ATENA_RETURN_IF_ERROR(ToIndices(*g, pred.trajectory, "trajectory", &ws_.path));
    for (size_t k = 1; k < ws_.path.size(); ++k) {
      const int a = ws_.path[k - 1], b = ws_.path[k];
      if (a != b && !g->adjacent(a, b))
        return Status::Corruption("trajectory steps " + std::to_string(k - 1) + "->" + std::to_string(k) +
                                  ": " + pred.trajectory[k - 1] + " -> " + pred.trajectory[k] +
                                  " is not an edge of scan " + ep.scan);
    }
    // The reference is data, not prediction, but a broken one would give infinite lengths: refuse it.
    ATENA_RETURN_IF_ERROR(ToIndices(*g, ep.path, "reference path", &ws_.ref));
    for (size_t k = 1; k < ws_.ref.size(); ++k) {
      if (g->distance(ws_.ref[k - 1], ws_.ref[k]) == kUnreachable)
        return Status::Corruption("reference path: " + ep.path[k] + " is unreachable from " + ep.path[k - 1] +
                                  " in scan " + ep.scan);
    }
    if (task_ == Task::kR2R) {
      *out = FromR2R(ScoreR2R(*g, ws_.path, ws_.ref, &ws_.metric));
      return Status::Ok();
    }
    ATENA_RETURN_IF_ERROR(Goals(*g, ep));
    const bool grounded = pred.pred_obj_id >= 0 && pred.pred_obj_id == ep.obj_id;
    *out = FromReverie(ScoreReverie(*g, ws_.path, ws_.ref, ws_.goals, grounded));
    return Status::Ok();
  }

 private:
  const NavGraph* Graph(const std::string& scan) {
    auto it = ws_.graphs.find(scan);
    if (it != ws_.graphs.end()) return it->second;
    const NavGraph* g = graphs_.find(scan);
    ws_.graphs.emplace(scan, g);
    return g;
  }

  static Status ToIndices(const NavGraph& g, const std::vector<std::string>& ids, const char* what,
                          std::vector<int>* out) {
    out->clear();
    for (size_t k = 0; k < ids.size(); ++k) {
      const int i = g.index_of(ids[k]);
      if (i < 0)
        return Status::Corruption(std::string(what) + " step " + std::to_string(k) + ": viewpoint " + ids[k] +
                                  " is not in scan " + g.scan());
      out->push_back(i);
    }
    return Status::Ok();
  }

  Status Goals(const NavGraph& g, const Episode& ep) {
    if (objects_ == nullptr)
      return Status::InvalidArgument("REVERIE episode but no object annotations were given");
    ws_.goals.clear();
    // A goal viewpoint missing from the graph can never be reached, so dropping it changes nothing.
    for (const std::string& vp : objects_->goal_viewpoints(ep.scan, ep.obj_id)) {
      const int i = g.index_of(vp);
      if (i >= 0) ws_.goals.push_back(i);
    }
    if (ws_.goals.empty())
      return Status::Corruption("object " + std::to_string(ep.obj_id) + " of scan " + ep.scan +
                                " is visible from no viewpoint of the object annotations");
    std::sort(ws_.goals.begin(), ws_.goals.end());
    return Status::Ok();
  }

  const Task task_;
  const GraphSet& graphs_;
  const ObjectIndex* objects_;
  Workspace& ws_;
};

}  // namespace

const std::vector<std::string>& MetricNames(Task task) {
  auto names_of = [](Task t) {
    std::vector<std::string> names;
    for (const MetricDef& m : MetricsOf(t)) names.push_back(m.name);
    return names;
  };
  static const std::vector<std::string> kR2R = names_of(Task::kR2R);
  static const std::vector<std::string> kReverie = names_of(Task::kReverie);
  return task == Task::kR2R ? kR2R : kReverie;
}

const std::vector<std::string>& HeadlineMetricNames(Task task) {
  static const std::vector<std::string> kR2R = {"sr", "spl", "ne", "tl", "osr", "ndtw"};
  static const std::vector<std::string> kReverie = {"sr", "spl", "tl", "osr", "rgs", "rgspl"};
  return task == Task::kR2R ? kR2R : kReverie;
}

Result<EvalResult> Evaluate(const GraphSet& graphs, const EpisodeSet& episodes,
                            const std::vector<Prediction>& preds, const ObjectIndex* objects) {
  const bool reverie = episodes.task == Task::kReverie;
  if (reverie && objects == nullptr)
    return Status::InvalidArgument("REVERIE evaluation needs the object annotations");
  if (preds.empty()) return Status::InvalidArgument("no predictions to score");

  EvalResult result;
  result.task = episodes.task;
  result.episodes.reserve(preds.size());
  std::vector<char> seen(episodes.episodes.size(), 0);
  Workspace ws;
  PredictionScorer scorer(episodes.task, graphs, objects, &ws);
  for (size_t i = 0; i < preds.size(); ++i) {
    const Prediction& pred = preds[i];
    auto fail = [&](const std::string& what) {
      return Status::Corruption("prediction " + std::to_string(i) + " (instr_id " + pred.instr_id +
                                "): " + what);
    };
    const auto it = episodes.by_instr_id.find(pred.instr_id);
    if (it == episodes.by_instr_id.end()) return fail("unknown instr_id (not in the episodes file)");
    if (seen[it->second]) return fail("duplicate prediction for this instr_id");
    seen[it->second] = 1;
    EpisodeScores& row = result.episodes.emplace_back();
    row.instr_id = pred.instr_id;
    Status st = scorer.Score(episodes.episodes[it->second], pred, &row.scores);
    if (!st.ok()) return fail(st.message());
  }

  result.count = static_cast<int>(result.episodes.size());
  for (const MetricDef& m : MetricsOf(result.task)) {
    double sum = 0.0;
    for (const EpisodeScores& e : result.episodes) sum += e.scores.*m.field;
    result.mean.*m.field = sum / result.count * (m.rate ? 100.0 : 1.0);
  }
  return result;
}

nlohmann::json EvalResultToJson(const EvalResult& result, bool per_episode) {
  nlohmann::json j = nlohmann::json::object();
  const auto metrics = MetricsOf(result.task);
  for (const MetricDef& m : metrics) j[m.name] = result.mean.*m.field;
  j["count"] = result.count;
  if (per_episode) {
    nlohmann::json rows = nlohmann::json::array();
    for (const EpisodeScores& e : result.episodes) {
      nlohmann::json row = nlohmann::json::object();
      row["instr_id"] = e.instr_id;
      for (const MetricDef& m : metrics) row[m.name] = e.scores.*m.field;
      rows.push_back(std::move(row));
    }
    j["episodes"] = std::move(rows);
  }
  return j;
}

}  // namespace atena
