// The dataset and result files a user points the tools at (common/graph, common/data,
// common/metrics): connectivity, R2R and REVERIE episodes, REVERIE object boxes (a BBox
// directory or one BBoxes.json), predictions, and atena-eval's whole evaluation over them.
//
// Input: the first byte picks the loader; the rest is one file, or parts (fuzz_util.h) for the
// evaluation: scan name, its connectivity file, episodes, predictions[, BBoxes.json].
// Invariants checked: loaded episodes and predictions written back by the project's writers load
// again to as many entries.
#include <cctype>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/predictions.h"
#include "common/graph/nav_graph.h"
#include "common/metrics/eval_files.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
namespace fs = std::filesystem;

// A scan name that is safe as part of a file name.
std::string ScanName(const std::string& raw) {
  std::string s;
  for (char c : raw)
    if (std::isalnum(static_cast<unsigned char>(c)) && s.size() < 32) s.push_back(c);
  return s.empty() ? "scan" : s;
}

void Connectivity(const fs::path& dir, const std::string& bytes) {
  const std::string path = (dir / "scan_connectivity.json").string();
  atena::fuzz::WriteBytes(path, bytes);
  auto g = atena::LoadConnectivityFile(path, "scan");
  if (!g.ok() || g->size() == 0) return;
  (void)g->shortest_path(0, g->size() - 1);
  (void)g->index_of(g->id(g->size() - 1));
}

void Episodes(const fs::path& dir, const std::string& bytes, atena::Task task) {
  const std::string path = (dir / "episodes.json").string();
  atena::fuzz::WriteBytes(path, bytes);
  auto e = atena::LoadEpisodes(path, task);
  if (!e.ok()) return;
  auto again = atena::ParseEpisodes(atena::EpisodesToJson(e->paths, task), task, "written back");
  if (!again.ok()) Fail("episodes written back do not load: " + again.message());
  if (again->paths.size() != e->paths.size()) Fail("episodes written back changed their number");
}

void Objects(const fs::path& dir, const std::string& bytes, bool one_file) {
  std::string path;
  if (one_file) {
    path = (dir / "BBoxes.json").string();
  } else {
    path = (dir / "BBox").string();
    fs::create_directories(path);
  }
  atena::fuzz::WriteBytes(one_file ? fs::path(path) : fs::path(path) / "scan_vp.json", bytes);
  auto idx = atena::ObjectIndex::Load(path);
  if (!idx.ok()) return;
  (void)idx->names();
  for (const auto& o : idx->objects_at("scan", "vp")) (void)idx->goal_viewpoints("scan", o.obj_id);
}

void Predictions(const fs::path& dir, const std::string& bytes) {
  const std::string path = (dir / "preds.json").string();
  atena::fuzz::WriteBytes(path, bytes);
  auto p = atena::LoadPredictions(path);
  if (!p.ok()) return;
  auto again = atena::ParsePredictions(atena::PredictionsToJson(*p), "written back");
  if (!again.ok()) Fail("predictions written back do not load: " + again.message());
  if (again->size() != p->size()) Fail("predictions written back changed their number");
}

void Evaluate(const fs::path& dir, std::vector<std::string> parts, atena::Task task) {
  parts.resize(5);
  const fs::path conn = dir / "connectivity";
  fs::create_directories(conn);
  atena::fuzz::WriteBytes(conn / (ScanName(parts[0]) + "_connectivity.json"), parts[1]);
  atena::EvalFiles f;
  f.connectivity_dir = conn.string();
  f.episodes = (dir / "episodes.json").string();
  f.predictions = (dir / "preds.json").string();
  f.task = task;
  atena::fuzz::WriteBytes(f.episodes, parts[2]);
  atena::fuzz::WriteBytes(f.predictions, parts[3]);
  if (task == atena::Task::kReverie) {
    f.bbox = (dir / "BBoxes.json").string();
    atena::fuzz::WriteBytes(f.bbox, parts[4]);
  }
  (void)atena::EvaluateFiles(f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static atena::fuzz::ScratchDir scratch("json");
  if (size < 1) return 0;
  const fs::path& dir = scratch.Fresh();
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 8) {
    case 0:
      Connectivity(dir, rest);
      break;
    case 1:
      Episodes(dir, rest, atena::Task::kR2R);
      break;
    case 2:
      Episodes(dir, rest, atena::Task::kReverie);
      break;
    case 3:
      Objects(dir, rest, false);
      break;
    case 4:
      Objects(dir, rest, true);
      break;
    case 5:
      Predictions(dir, rest);
      break;
    case 6:
    case 7: {
      const auto parts = atena::fuzz::SplitParts(data + 1, size - 1, 5);
      Evaluate(dir, parts, data[0] % 8 == 6 ? atena::Task::kR2R : atena::Task::kReverie);
      break;
    }
  }
  return 0;
}
