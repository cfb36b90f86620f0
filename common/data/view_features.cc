#include "common/data/view_features.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include "common/core/base64.h"
#include "common/data/view_features_hdf5.h"

namespace atena {
namespace {

static_assert(sizeof(float) == 4, "feature files hold IEEE float32");

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool IsNumber(const std::string& s) {
  if (s.empty()) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

// Bytes that the `n` base64 characters at the end of `text` decode to (n a multiple of 4).
uint64_t DecodedBytes(uint64_t n, const std::string& text) {
  uint64_t pad = 0;
  if (n >= 1 && text[text.size() - 1] == '=') ++pad;
  if (n >= 2 && text[text.size() - 2] == '=') ++pad;
  return n / 4 * 3 - pad;
}

// R2R's TSV: one viewpoint per line.
class TsvViewFeatures final : public ViewFeatures {
 public:
  static Result<std::unique_ptr<ViewFeatures>> Open(const std::string& path) {
    std::unique_ptr<TsvViewFeatures> f(new TsvViewFeatures(path));
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::NotFound(path + ": cannot open the feature file");
    std::string line;
    uint64_t line_start = 0;
    for (long n = 1; std::getline(in, line); ++n, line_start = static_cast<uint64_t>(in.tellg())) {
      const bool had_newline = !in.eof();
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      const std::string where = path + " line " + std::to_string(n);
      std::vector<size_t> tabs;
      for (size_t i = 0; i < line.size(); ++i)
        if (line[i] == '\t') tabs.push_back(i);
      if (tabs.size() != 5)
        return Status::Corruption(
            where + ": " + std::to_string(tabs.size() + 1) +
            " fields; expected 6 (scanId, viewpointId, image_w, image_h, vfov, features)");
      auto field = [&](size_t k) {
        const size_t b = k == 0 ? 0 : tabs[k - 1] + 1;
        return line.substr(b, (k < tabs.size() ? tabs[k] : line.size()) - b);
      };
      const std::string scan = field(0), vp = field(1);
      if (n == 1 && scan == "scanId") continue;  // a header some tools write
      if (scan.empty() || vp.empty()) return Status::Corruption(where + ": empty scanId or viewpointId");
      const std::string key = Key(scan, vp);
      const std::string at = where + " (" + key + ")";
      for (size_t k : {2u, 3u, 4u})
        if (!IsNumber(field(k)))
          return Status::Corruption(at + ": " +
                                    (k == 2   ? "image_w"
                                     : k == 3 ? "image_h"
                                              : "vfov") +
                                    " '" + field(k) + "' is not a number");
      const size_t b = tabs[4] + 1;
      const uint64_t chars = line.size() - b;
      if (chars == 0 || chars % 4 != 0)
        return Status::Corruption(at + ": features are " + std::to_string(chars) + " base64 characters" +
                                  (had_newline ? "" : " and the line has no end (a truncated file?)") +
                                  "; expected a multiple of 4");
      const uint64_t bytes = DecodedBytes(chars, line);
      const uint64_t per_view = 4ull * kViews;
      if (bytes % per_view != 0)
        return Status::Corruption(at + ": features decode to " + std::to_string(bytes) + " bytes, not " +
                                  std::to_string(kViews) + " views × D float32" +
                                  (had_newline ? "" : " (the line has no end: a truncated file?)"));
      const int d = static_cast<int>(bytes / per_view);
      if (f->dim_ == 0) f->dim_ = d;
      if (d != f->dim_)
        return Status::Corruption(at + ": " + std::to_string(kViews) + " × " + std::to_string(d) +
                                  " features; the file's first record has " + std::to_string(kViews) + " × " +
                                  std::to_string(f->dim_) + (had_newline ? "" : " (a truncated file?)"));
      if (!f->index_.emplace(key, Where{line_start + b, chars}).second)
        return Status::Corruption(at + ": viewpoint listed twice");
    }
    if (f->index_.empty()) return Status::Corruption(path + ": no feature records");
    f->fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (f->fd_ < 0) return Status::IoError(path + ": cannot open the feature file: " + std::strerror(errno));
    return std::unique_ptr<ViewFeatures>(std::move(f));
  }

  Status Read(const std::string& scan, const std::string& vp, std::vector<float>* out) const override {
    const std::string key = Key(scan, vp);
    auto it = index_.find(key);
    if (it == index_.end()) return Status::NotFound(path_ + ": no features for viewpoint " + key);
    // pread on one descriptor: no seek state, so concurrent reads need no lock.
    std::string text(it->second.length, '\0');
    size_t got = 0;
    while (got < text.size()) {
      const ssize_t r =
          ::pread(fd_, text.data() + got, text.size() - got, static_cast<off_t>(it->second.offset + got));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0)
        return Status::Corruption(path_ + ": " + key +
                                  ": the record cannot be read back (the file changed?)");
      got += static_cast<size_t>(r);
    }
    std::string why;
    auto bytes = Base64Decode(text, &why);
    if (!bytes) return Status::Corruption(path_ + ": " + key + ": " + why);
    const size_t n = static_cast<size_t>(kViews) * static_cast<size_t>(dim_);
    if (bytes->size() != n * 4)
      return Status::Corruption(path_ + ": " + key + ": wrong size (the file changed?)");
    out->resize(n);
    std::memcpy(out->data(), bytes->data(), n * 4);  // little-endian hosts only (x86-64, arm64)
    return CheckFinite(key, *out);
  }
  ~TsvViewFeatures() override {
    if (fd_ >= 0) ::close(fd_);
  }

 private:
  explicit TsvViewFeatures(std::string path) : ViewFeatures(std::move(path)) {}
  int fd_ = -1;
};

}  // namespace

Result<std::unique_ptr<ViewFeatures>> ViewFeatures::Open(const std::string& path) {
  if (EndsWith(path, ".tsv")) return TsvViewFeatures::Open(path);
  if (EndsWith(path, ".hdf5") || EndsWith(path, ".h5")) return OpenHdf5ViewFeatures(path);
  return Status::InvalidArgument(path + ": unknown feature file type (expected .tsv, .hdf5 or .h5)");
}

std::vector<std::string> ViewFeatures::Keys() const {
  std::vector<std::string> keys;
  keys.reserve(index_.size());
  for (const auto& [key, where] : index_) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  return keys;
}

Status ViewFeatures::CheckFinite(const std::string& key, const std::vector<float>& values) const {
  // x·0 is 0 for finite x and NaN otherwise: one vectorisable pass, then a search only on failure.
  float probe = 0.0f;
  for (float v : values) probe += v * 0.0f;
  if (std::isfinite(probe)) return Status::Ok();
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      return Status::Corruption(path_ + ": " + key + ": view " + std::to_string(i / dim_) + ", value " +
                                std::to_string(i % dim_) + " is not finite");
  return Status::Ok();
}

Status ViewFeatures::CheckCovers(const std::vector<std::pair<std::string, std::string>>& viewpoints) const {
  std::vector<float> buf;
  for (const auto& [scan, vp] : viewpoints) ATENA_RETURN_IF_ERROR(Read(scan, vp, &buf));
  return Status::Ok();
}

Status WriteViewFeaturesTsv(const std::string& path, const std::vector<ViewFeatureRecord>& records, int dim) {
  if (dim < 1) return Status::InvalidArgument("feature dimension must be >= 1, got " + std::to_string(dim));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Status::Internal("cannot write " + path);
  for (const auto& r : records) {
    if (r.values.size() != static_cast<size_t>(ViewFeatures::kViews) * static_cast<size_t>(dim))
      return Status::InvalidArgument(ViewFeatures::Key(r.scan, r.viewpoint) + ": " +
                                     std::to_string(r.values.size()) + " values, expected " +
                                     std::to_string(ViewFeatures::kViews) + " × " + std::to_string(dim));
    for (const std::string* id : {&r.scan, &r.viewpoint})
      if (id->empty() || id->find_first_of("\t\r\n") != std::string::npos)
        return Status::InvalidArgument("feature record id '" + *id + "' is empty or holds a tab or newline");
    out << r.scan << '\t' << r.viewpoint << "\t640\t480\t60\t"
        << Base64Encode(r.values.data(), r.values.size() * 4) << '\n';
  }
  out.flush();
  if (!out) return Status::Internal("writing " + path + " failed");
  return Status::Ok();
}

}  // namespace atena
