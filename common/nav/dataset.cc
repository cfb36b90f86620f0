#include "common/nav/dataset.h"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "common/core/label.h"
#include "common/model/layers/rng.h"

namespace atena {

const EpisodeSet* Dataset::split(const std::string& name) const {
  auto it = splits.find(name);
  return it == splits.end() ? nullptr : &it->second;
}

DatasetSpec WorldSpec(const std::string& dir, Task task, const std::vector<std::string>& splits) {
  DatasetSpec s;
  s.task = task;
  s.connectivity_dir = dir + "/connectivity";
  const std::string prefix = task == Task::kR2R ? "R2R_" : "REVERIE_";
  for (const auto& sp : splits) s.split_files[sp] = dir + "/" + prefix + sp + ".json";
  if (std::filesystem::exists(dir + "/BBox")) s.bbox = dir + "/BBox";
  return s;
}

namespace {

// Rebuilds an EpisodeSet from a subset of another's paths (keeps instr_id conventions).
EpisodeSet Subset(const EpisodeSet& src, const std::function<bool(const PathEntry&)>& keep) {
  std::vector<PathEntry> paths;
  for (const auto& p : src.paths)
    if (keep(p)) paths.push_back(p);
  auto set = ParseEpisodes(EpisodesToJson(paths, src.task), src.task, "subset");
  return set.ok() ? std::move(set).value() : EpisodeSet{};
}

}  // namespace

Result<Dataset> LoadDataset(const DatasetSpec& spec) {
  Dataset ds;
  ds.task = spec.task;
  if (spec.split_files.empty()) return Status::InvalidArgument("dataset: no episode files given");
  std::set<std::string> scans;
  for (const auto& [name, file] : spec.split_files) {
    ATENA_ASSIGN_OR_RETURN(auto eps, LoadEpisodes(file, spec.task));
    for (const auto& p : eps.paths) scans.insert(p.scan);
    ds.splits[name] = std::move(eps);
  }
  ATENA_ASSIGN_OR_RETURN(auto graphs, GraphSet::LoadDir(spec.connectivity_dir, {scans.begin(), scans.end()}));
  ds.graphs = std::move(graphs);
  for (const auto& [name, set] : ds.splits)
    for (const auto& ep : set.episodes) {
      const NavGraph* g = ds.graphs.find(ep.scan);
      for (const auto& vp : ep.path)
        if (g->index_of(vp) < 0)
          return Status::Corruption(spec.split_files.at(name) + ": episode " + ep.instr_id + ": viewpoint " +
                                    vp + " is not in scan " + ep.scan);
    }
  if (!spec.bbox.empty()) {
    ATENA_ASSIGN_OR_RETURN(auto objs, ObjectIndex::Load(spec.bbox, {scans.begin(), scans.end()}));
    ds.objects = std::move(objs);
    ds.has_objects = true;
  } else if (spec.task == Task::kReverie) {
    return Status::InvalidArgument("dataset: REVERIE needs object boxes (--bbox)");
  }
  if (!spec.features.empty()) {
    ATENA_ASSIGN_OR_RETURN(auto file, ViewFeatures::Open(spec.features));
    // Any viewpoint of a scan can be visited, not only those on the episodes' paths.
    int missing = 0;
    std::string first;
    for (const auto& scan : scans) {
      const NavGraph* g = ds.graphs.find(scan);
      for (int v = 0; v < g->size(); ++v)
        if (!file->Has(scan, g->id(v)) && missing++ == 0) first = ViewFeatures::Key(scan, g->id(v));
    }
    if (missing > 0)
      return Status::NotFound(spec.features + ": no features for viewpoint " + first + " (" +
                              std::to_string(missing) + " of the episodes' scans' viewpoints are missing)");
    ds.features = std::make_shared<ViewFeatureCache>(std::move(file), spec.features_cache_bytes);
  }
  if (spec.holdout_scans > 0) {
    auto it = ds.splits.find("train");
    if (it == ds.splits.end()) return Status::InvalidArgument("dataset: --holdout-scans needs a train split");
    std::vector<std::string> train_scans;
    for (const auto& p : it->second.paths)
      if (std::find(train_scans.begin(), train_scans.end(), p.scan) == train_scans.end())
        train_scans.push_back(p.scan);
    std::sort(train_scans.begin(), train_scans.end());
    if (spec.holdout_scans >= static_cast<int>(train_scans.size()))
      return Status::InvalidArgument("dataset: cannot hold out " + std::to_string(spec.holdout_scans) +
                                     " of " + std::to_string(train_scans.size()) + " train scans");
    model::Rng rng(spec.holdout_seed);
    for (int i = static_cast<int>(train_scans.size()) - 1; i > 0; --i)
      std::swap(train_scans[i], train_scans[rng.UniformInt(i + 1)]);
    ds.holdout.assign(train_scans.begin(), train_scans.begin() + spec.holdout_scans);
    std::sort(ds.holdout.begin(), ds.holdout.end());
    auto held = [&](const PathEntry& p) {
      return std::binary_search(ds.holdout.begin(), ds.holdout.end(), p.scan);
    };
    EpisodeSet train = std::move(it->second);
    ds.splits["holdout"] = Subset(train, held);
    ds.splits["train"] = Subset(train, [&](const PathEntry& p) { return !held(p); });
  }
  return ds;
}

std::string SplitNameOfFile(const std::string& file) {
  std::string name = std::filesystem::path(file).filename().string();
  if (name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0) name.resize(name.size() - 5);
  for (const char* prefix : {"R2R_", "R4R_", "REVERIE_"}) {
    const std::string p = prefix;
    if (name.size() > p.size() && name.compare(0, p.size(), p) == 0) return name.substr(p.size());
  }
  return name;
}

Status AddEpisodeFiles(const std::vector<std::string>& entries, DatasetSpec* spec) {
  for (const std::string& entry : entries) {
    auto [split, file] = SplitLabel(entry);
    if (file.empty()) return Status::InvalidArgument("episodes '" + entry + "': no file named");
    if (split.empty()) split = SplitNameOfFile(file);
    if (split.empty() || split == "." || split == "..")
      return Status::InvalidArgument("episodes '" + entry + "': no split name; give it as SPLIT=FILE");
    auto [it, fresh] = spec->split_files.emplace(split, file);
    if (!fresh)
      return Status::InvalidArgument("episodes '" + entry + "': split '" + split + "' is already given (" +
                                     it->second + "); name one of them SPLIT=FILE");
  }
  return Status::Ok();
}

}  // namespace atena
