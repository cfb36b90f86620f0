// Validates a set of predictions against an episode file and scores every one of them with the
// DUET metrics (metrics.h). Any bad prediction is an error naming its instr_id and the problem;
// nothing is silently skipped.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"

namespace atena {

// Every metric of either task; a task reports only its own (see MetricNames).
struct Scores {
  double tl = 0.0;
  double ne = 0.0;
  double sr = 0.0;
  double osr = 0.0;
  double spl = 0.0;
  double ndtw = 0.0;
  double sdtw = 0.0;
  double cls = 0.0;
  double rgs = 0.0;
  double rgspl = 0.0;
};

struct EpisodeScores {
  std::string instr_id;
  Scores scores;  // fractions (SR ∈ {0, 1}) and metres, as metrics.h computes them
};

struct EvalResult {
  Task task = Task::kR2R;
  int count = 0;                        // number of predictions scored
  Scores mean;                          // rates in percent, lengths (tl, ne) in metres
  std::vector<EpisodeScores> episodes;  // in prediction order
};

// Metric keys reported for `task`: r2r → tl ne sr osr spl ndtw sdtw cls;
// reverie → tl sr osr spl rgs rgspl.
const std::vector<std::string>& MetricNames(Task task);
// The subset a one-line report or a results table shows, in reading order: r2r → sr spl ne tl
// osr ndtw; reverie → sr spl tl osr rgs rgspl (atena-eval --line, atena-bench's table).
const std::vector<std::string>& HeadlineMetricNames(Task task);

// Scores `preds` (one per instr_id, any subset of the episodes, at least one). Each trajectory
// must start at its episode's start viewpoint and move only along edges of the scan's graph
// (consecutive repeats allowed). REVERIE needs `objects` for the goal viewpoints. Errors: unknown
// instr_id, duplicate prediction, empty trajectory, wrong start, unknown viewpoint, a move that is
// not an edge, and data problems of the episode itself (scan not loaded, broken reference path,
// object without goal viewpoints).
Result<EvalResult> Evaluate(const GraphSet& graphs, const EpisodeSet& episodes,
                            const std::vector<Prediction>& preds, const ObjectIndex* objects = nullptr);

// {<metric>: mean…, "count": n} with the task's keys; `per_episode` adds
// "episodes": [{"instr_id", <metric>: value…}] (per-episode values unscaled, as in EpisodeScores).
nlohmann::json EvalResultToJson(const EvalResult& result, bool per_episode);

}  // namespace atena
