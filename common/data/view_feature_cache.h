// Per-viewpoint image features kept in memory up to a byte budget, least recently used dropped
// first, over a lazily read feature file: what the observation encoder reads per step. A run
// over a few scans reads each viewpoint from disk once; a pass over all of R2R with a budget
// below the file's size rereads what fell out rather than holding the file in memory.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/core/status.h"
#include "common/data/view_features.h"

namespace atena {

class ViewFeatureCache {
 public:
  // One viewpoint: kViews rows of dim() values, then one more row, their mean (the panorama
  // summary the STOP candidate is described by). Immutable once made; shared with readers, so a
  // row stays valid after the cache drops it.
  struct Entry {
    std::vector<float> rows;  // (kViews + 1) × dim
    const float* view(int v) const { return rows.data() + static_cast<size_t>(v) * dim; }
    const float* summary() const { return view(ViewFeatures::kViews); }
    int dim = 0;
  };
  static constexpr size_t kDefaultBudgetBytes = size_t{512} << 20;

  explicit ViewFeatureCache(std::unique_ptr<ViewFeatures> file, size_t budget_bytes = kDefaultBudgetBytes);

  int dim() const { return file_->dim(); }
  const ViewFeatures& file() const { return *file_; }
  // Thread-safe. Errors are the file's (NotFound, Corruption), naming it and the key.
  Result<std::shared_ptr<const Entry>> Get(const std::string& scan, const std::string& viewpoint) const;

  struct Stats {
    uint64_t hits = 0, misses = 0, evictions = 0;
    size_t bytes = 0;  // held now
  };
  Stats stats() const;

 private:
  using Lru = std::list<std::string>;
  struct Slot {
    std::shared_ptr<const Entry> entry;
    Lru::iterator lru;
  };
  std::unique_ptr<ViewFeatures> file_;
  size_t budget_;
  mutable std::mutex mu_;
  mutable Lru lru_;  // most recent first
  mutable std::unordered_map<std::string, Slot> slots_;
  mutable Stats stats_;
};

}  // namespace atena
