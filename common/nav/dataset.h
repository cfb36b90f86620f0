// A dataset as the tools load it: the graphs, one task's episode splits and (REVERIE) the object
// boxes, from either an embedded-world directory or explicit real-data paths. Optionally holds
// out scans of the train split as an "unseen" split (the real data has no unseen split).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/data/view_feature_cache.h"
#include "common/graph/graph_set.h"

namespace atena {

struct DatasetSpec {
  Task task = Task::kR2R;
  std::string connectivity_dir;                    // <dir>/scans.txt + connectivity files
  std::map<std::string, std::string> split_files;  // split name → episode file
  std::string bbox;                                // BBox dir or BBoxes.json ("" = none)
  // Per-view image features (.h5/.hdf5/.tsv; "" = none): every viewpoint of every scan the
  // episodes use must be in the file (checked when loading, by key; values are read lazily).
  std::string features;
  size_t features_cache_bytes = ViewFeatureCache::kDefaultBudgetBytes;
  int holdout_scans = 0;  // move the episodes of this many train scans into split "holdout"
  uint64_t holdout_seed = 1;
};

struct Dataset {
  Task task = Task::kR2R;
  GraphSet graphs;
  std::map<std::string, EpisodeSet> splits;
  ObjectIndex objects;
  bool has_objects = false;
  std::vector<std::string> holdout;                  // scans held out of train
  std::shared_ptr<const ViewFeatureCache> features;  // null without DatasetSpec::features
  const EpisodeSet* split(const std::string& name) const;
  const ObjectIndex* objects_or_null() const { return has_objects ? &objects : nullptr; }
  const ViewFeatureCache* features_or_null() const { return features.get(); }
};

// The world layout written by atena-world: connectivity/, <TASK>_<split>.json, BBox/.
DatasetSpec WorldSpec(const std::string& dir, Task task, const std::vector<std::string>& splits);
Result<Dataset> LoadDataset(const DatasetSpec& spec);

// The split an episode file holds, by its name: R2R_val_unseen.json → val_unseen,
// REVERIE_val_seen.json → val_seen, my_split.json → my_split (a leading R2R_, R4R_ or REVERIE_
// and a trailing .json dropped).
std::string SplitNameOfFile(const std::string& file);
// Adds `entries` ("FILE" or "SPLIT=FILE", as data.episodes holds them) to spec.split_files.
// Errors name the entry: an empty file or split name, a split name that is not a plain word, or a
// split already given (by another entry or by the spec).
Status AddEpisodeFiles(const std::vector<std::string>& entries, DatasetSpec* spec);

}  // namespace atena
