#include "common/metrics/eval_files.h"

#include <algorithm>

#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/graph_set.h"

namespace atena {

Result<EvalResult> EvaluateFiles(const EvalFiles& files) {
  if (files.task == Task::kReverie && files.bbox.empty())
    return Status::InvalidArgument("REVERIE evaluation needs the object boxes (--bbox)");
  ATENA_ASSIGN_OR_RETURN(auto episodes, LoadEpisodes(files.episodes, files.task));
  ATENA_ASSIGN_OR_RETURN(auto preds, LoadPredictions(files.predictions));

  // Unknown instr_ids contribute no scan here; Evaluate reports them.
  std::vector<std::string> scans;
  for (const Prediction& p : preds)
    if (const Episode* ep = episodes.find(p.instr_id)) scans.push_back(ep->scan);
  std::sort(scans.begin(), scans.end());
  scans.erase(std::unique(scans.begin(), scans.end()), scans.end());

  // No known instr_id at all: Evaluate reports the problem without anything loaded (an empty
  // `only` list would mean "every scan" to LoadDir).
  Result<GraphSet> graphs = GraphSet();
  if (!scans.empty()) graphs = GraphSet::LoadDir(files.connectivity_dir, scans);
  if (!graphs.ok()) return graphs.status();
  ObjectIndex objects;
  if (files.task == Task::kReverie && !scans.empty()) {
    ATENA_ASSIGN_OR_RETURN(auto loaded, ObjectIndex::Load(files.bbox, scans));
    objects = std::move(loaded);
  }
  auto result = Evaluate(*graphs, episodes, preds, files.task == Task::kReverie ? &objects : nullptr);
  if (!result.ok()) return result.status().WithContext(files.predictions);
  return result;
}

}  // namespace atena
