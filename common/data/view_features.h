// Precomputed per-view image features, the input real VLN agents use: for each viewpoint, 36
// views (12 headings × 3 elevations, view index 12·elevation + heading as in the Matterport3D
// simulator), one D-vector each (D = 2048 for R2R's ResNet-152, 768 for ViT-B/16, 512 for CLIP).
// On-disk layouts, chosen by the file's extension:
//   .tsv        R2R's: scanId \t viewpointId \t image_w \t image_h \t vfov \t features, features the
//               base64 of 36 × D float32 (little-endian), one viewpoint per line, no header;
//   .hdf5, .h5  one dataset per "<scan>_<viewpoint>" in the root group, 36 × D floating point
//               (float32 as written by the field's tools; float16/float64 are converted on read).
// Lazy: opening reads the file once to index where each viewpoint's record is and to check its
// shape; values are read and decoded only when asked for, so a file of many GB never has to fit
// in memory (what opening keeps is ~100 bytes per viewpoint).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/core/status.h"

namespace atena {

class ViewFeatures {
 public:
  static constexpr int kViews = 36;

  virtual ~ViewFeatures() = default;
  // Errors name the file, the line or key and what is wrong with it.
  static Result<std::unique_ptr<ViewFeatures>> Open(const std::string& path);

  int dim() const { return dim_; }
  const std::string& path() const { return path_; }
  size_t size() const { return index_.size(); }
  // Every "<scan>_<viewpoint>" key in the file, sorted.
  std::vector<std::string> Keys() const;
  bool Has(const std::string& scan, const std::string& viewpoint) const {
    return index_.count(Key(scan, viewpoint)) > 0;
  }
  // The viewpoint's kViews × dim() values, view after view. Errors: not in the file, a record that
  // does not decode, a value that is not finite (each named with its key).
  virtual Status Read(const std::string& scan, const std::string& viewpoint,
                      std::vector<float>* out) const = 0;
  // Every listed (scan, viewpoint) is in the file and reads back finite; else the first that is
  // not, by key. Reads each one: the cost of a pass over those records.
  Status CheckCovers(const std::vector<std::pair<std::string, std::string>>& viewpoints) const;

  static std::string Key(const std::string& scan, const std::string& viewpoint) {
    return scan + "_" + viewpoint;
  }

 protected:
  // The first non-finite value, by view and index, as Corruption naming `key`.
  Status CheckFinite(const std::string& key, const std::vector<float>& values) const;
  struct Where {
    uint64_t offset = 0;  // of the record's bytes in the file
    uint64_t length = 0;
  };
  explicit ViewFeatures(std::string path) : path_(std::move(path)) {}
  std::string path_;
  int dim_ = 0;
  std::unordered_map<std::string, Where> index_;  // "<scan>_<viewpoint>" → record
};

struct ViewFeatureRecord {
  std::string scan, viewpoint;
  std::vector<float> values;  // ViewFeatures::kViews × D, view after view
};
// Writes `records` as an R2R feature TSV (what the embedded world and the tests write), in order.
// Errors: a record whose size is not kViews × dim, dim < 1, an id with a tab or newline, I/O.
Status WriteViewFeaturesTsv(const std::string& path, const std::vector<ViewFeatureRecord>& records, int dim);
}  // namespace atena
