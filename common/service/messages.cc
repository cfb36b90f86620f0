#include "common/service/messages.h"

#include "common/core/hash.h"

namespace atena {

uint64_t WeightsChecksum(const WeightsUpdate& w) {
  uint64_t h = Checksum64(&w.version, sizeof(w.version));
  for (size_t i = 0; i < w.names.size() && i < w.values.size(); ++i) {
    const auto& v = w.values[i];
    const int64_t shape[2] = {static_cast<int64_t>(v.rows()), static_cast<int64_t>(v.cols())};
    h = Checksum64(w.names[i].data(), w.names[i].size(), h);
    h = Checksum64(shape, sizeof(shape), h);
    h = Checksum64(v.data(), sizeof(float) * static_cast<size_t>(v.size()), h);
  }
  return h;
}

}  // namespace atena
