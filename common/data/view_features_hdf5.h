// Per-view feature files in HDF5 (the format of the published VLN feature releases): the writer
// the embedded world and the tests use, and the reader ViewFeatures::Open picks for .hdf5/.h5.
// libhdf5 stays behind this header: its types and locking are view_features_hdf5.cc's business.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/data/view_features.h"

namespace atena {

// The same records as HDF5 (one float32 dataset of kViews × dim per "<scan>_<viewpoint>"), written
// to a temporary name and renamed: a crash leaves no half file under `path`. Errors as above, and
// a key given twice.
Status WriteViewFeaturesHdf5(const std::string& path, const std::vector<ViewFeatureRecord>& records, int dim);

// The HDF5 writer one record at a time (a world's features need not be in memory at once). The
// file appears under `path` only at Finish; destroyed before that, it removes its temporary file.
class Hdf5FeatureWriter {
 public:
  static Result<std::unique_ptr<Hdf5FeatureWriter>> Create(const std::string& path, int dim);
  ~Hdf5FeatureWriter();
  Status Add(const ViewFeatureRecord& r);
  Status Finish();

 private:
  Hdf5FeatureWriter(std::string path, int dim) : path_(std::move(path)), dim_(dim) {}
  std::string path_;
  int dim_;
  int64_t file_ = -1, space_ = -1;  // hid_t, kept out of this header
};
// Opens an HDF5 feature file; ViewFeatures::Open calls it by extension.
Result<std::unique_ptr<ViewFeatures>> OpenHdf5ViewFeatures(const std::string& path);

}  // namespace atena
