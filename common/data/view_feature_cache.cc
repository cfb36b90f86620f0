#include "common/data/view_feature_cache.h"

#include <algorithm>

namespace atena {

ViewFeatureCache::ViewFeatureCache(std::unique_ptr<ViewFeatures> file, size_t budget_bytes)
    : file_(std::move(file)), budget_(budget_bytes) {}

Result<std::shared_ptr<const ViewFeatureCache::Entry>> ViewFeatureCache::Get(
    const std::string& scan, const std::string& viewpoint) const {
  std::string key = ViewFeatures::Key(scan, viewpoint);
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = slots_.find(key);
    if (it != slots_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      ++stats_.hits;
      return it->second.entry;
    }
  }
  // Read outside the lock: threads missing different viewpoints read in parallel; two missing
  // the same one both read it and the second insert finds the first's.
  auto e = std::make_shared<Entry>();
  e->dim = file_->dim();
  ATENA_RETURN_IF_ERROR(file_->Read(scan, viewpoint, &e->rows));
  const size_t d = static_cast<size_t>(e->dim);
  e->rows.resize((ViewFeatures::kViews + 1) * d);
  float* mean = e->rows.data() + ViewFeatures::kViews * d;
  std::fill(mean, mean + d, 0.0f);
  for (int v = 0; v < ViewFeatures::kViews; ++v)
    for (size_t i = 0; i < d; ++i) mean[i] += e->rows[v * d + i];
  for (size_t i = 0; i < d; ++i) mean[i] /= static_cast<float>(ViewFeatures::kViews);
  const size_t bytes = e->rows.size() * sizeof(float) + key.size() + 64;
  std::lock_guard<std::mutex> lock(mu_);
  auto it = slots_.find(key);
  if (it != slots_.end()) return it->second.entry;
  ++stats_.misses;
  lru_.push_front(key);
  slots_.emplace(std::move(key), Slot{e, lru_.begin()});
  stats_.bytes += bytes;
  // The entry just read always stays, even over budget: a budget below one viewpoint still works.
  while (stats_.bytes > budget_ && lru_.size() > 1) {
    auto victim = slots_.find(lru_.back());
    stats_.bytes -= victim->second.entry->rows.size() * sizeof(float) + victim->first.size() + 64;
    slots_.erase(victim);
    lru_.pop_back();
    ++stats_.evictions;
  }
  return std::shared_ptr<const Entry>(std::move(e));
}

ViewFeatureCache::Stats ViewFeatureCache::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

}  // namespace atena
