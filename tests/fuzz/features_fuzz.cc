// Feature files a user points --features at (common/data/view_features.h): the R2R TSV layout,
// and HDF5 — whose parsing is libhdf5's, so this harness also asks whether a hostile .h5 can
// take the process down through it.
//
// Input: the first byte picks the layout (even: .tsv, odd: .h5); the rest is the file.
// Invariants checked: a file that opens reads every key it lists as either an error or exactly
// kViews × dim() finite values, and a cache over it serves the same values.
#include <cmath>
#include <string>
#include <vector>

#include "common/data/view_feature_cache.h"
#include "common/data/view_features.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static atena::fuzz::ScratchDir scratch("features");
  if (size < 1) return 0;
  const auto& dir = scratch.Fresh();
  const std::string path = (dir / (data[0] % 2 == 0 ? "f.tsv" : "f.h5")).string();
  atena::fuzz::WriteBytes(path, std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  auto f = atena::ViewFeatures::Open(path);
  if (!f.ok()) return 0;
  const int dim = (*f)->dim();
  if (dim < 1 || (*f)->size() == 0) Fail("a file that opens has no records or no width");
  atena::ViewFeatureCache cache(std::move(f).value(), 1 << 16);
  std::vector<float> v;
  for (const std::string& key : cache.file().Keys()) {
    const size_t at = key.find('_');
    if (at == std::string::npos) continue;  // such a key is not <scan>_<viewpoint>: unreachable
    const std::string scan = key.substr(0, at), vp = key.substr(at + 1);
    if (!cache.file().Has(scan, vp)) continue;  // a scan id with '_' splits elsewhere
    const atena::Status st = cache.file().Read(scan, vp, &v);
    if (!st.ok()) continue;
    if (v.size() != static_cast<size_t>(atena::ViewFeatures::kViews) * dim) Fail("a read of the wrong size");
    for (float x : v)
      if (!std::isfinite(x)) Fail("a read that passed holds a non-finite value");
    auto e = cache.Get(scan, vp);
    if (!e.ok()) Fail("the cache refused what the file read: " + e.message());
    for (size_t i = 0; i < v.size(); ++i)
      if ((*e)->rows[i] != v[i]) Fail("the cache serves other values than the file");
  }
  return 0;
}
