#include "common/service/reject.h"

namespace atena {

const char* RejectName(Reject r) {
  switch (r) {
    case Reject::kUndecodable:
      return "undecodable";
    case Reject::kTooLarge:
      return "too_large";
    case Reject::kSchemaVersion:
      return "schema_version";
    case Reject::kMissingField:
      return "missing_field";
    case Reject::kSizeMismatch:
      return "size_mismatch";
    case Reject::kNonFinite:
      return "non_finite";
    case Reject::kBadUtf8:
      return "bad_utf8";
    case Reject::kBadValue:
      return "bad_value";
    case Reject::kChecksum:
      return "checksum";
    case Reject::kShape:
      return "shape";
    case Reject::kUnknownId:
      return "unknown_id";
    case Reject::kResourceLimit:
      return "resource_limit";
    case Reject::kCount:
      break;
  }
  return "?";
}

bool RejectLogDue(long n) {
  if (n <= 10) return n > 0;
  while (n % 10 == 0) n /= 10;
  return n == 1;
}

std::string RejectPrefix(const std::string& topic) {
  return "rejected/" + topic.substr(topic.find('/') + 1) + "/";
}

void AddRejectCounter(std::vector<std::pair<std::string, double>>* out, const std::string& name, long n) {
  if (n <= 0) return;
  for (auto& [k, v] : *out)
    if (k == name) {
      v += static_cast<double>(n);
      return;
    }
  out->emplace_back(name, static_cast<double>(n));
}

long RejectCounts::Total() const {
  long t = 0;
  for (const auto& c : counts_) t += c.load(std::memory_order_relaxed);
  return t;
}

void RejectCounts::AppendTo(const std::string& prefix,
                            std::vector<std::pair<std::string, double>>* out) const {
  for (size_t i = 0; i < kRejectReasons; ++i) {
    AddRejectCounter(out, prefix + RejectName(static_cast<Reject>(i)),
                     counts_[i].load(std::memory_order_relaxed));
  }
}

}  // namespace atena
