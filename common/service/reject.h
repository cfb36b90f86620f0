// Why a received sample was refused. Every reader counts its refusals by reason, and every process
// reports the counts in its heartbeat and summary as rejected/<topic>/<reason>, so that a hostile
// or broken peer shows up as what it sends, not as one opaque number.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace atena {

enum class Reject : uint8_t {
  kUndecodable = 0,  // the bytes are not a sample of the type (the transport dropped it)
  kTooLarge,         // the serialized sample, a string or a sequence is above its limit
  kSchemaVersion,    // a wire schema this build does not speak
  kMissingField,     // an id or field that must be set is empty
  kSizeMismatch,     // sizes that must agree do not (K×F features, π over K, rows×cols)
  kNonFinite,        // NaN or infinity where a number must be finite
  kBadUtf8,          // a string that is not well-formed UTF-8
  kBadValue,         // a value outside its domain (route, outcome, dataset, action index)
  kChecksum,         // a Weights set whose values do not match its checksum
  kShape,            // dimensions that do not fit the receiver's model
  kUnknownId,        // names an episode, agent, learner or model the receiver does not have
  kResourceLimit,    // the transport's history had no room (too many instances): sent again later
  kCount,
};
inline constexpr size_t kRejectReasons = static_cast<size_t>(Reject::kCount);

const char* RejectName(Reject r);
// "rejected/<topic>/" for a DDS topic name ("atena/label" → "rejected/label/").
std::string RejectPrefix(const std::string& topic);
// Whether the n-th refusal of a kind is logged: the first ten, then every power of ten, so that a
// peer sending garbage by the thousand cannot fill the disk with warnings.
bool RejectLogDue(long n);
// Adds `n` (if positive) to the counter `name` in `out`, appending it when absent: a reader and
// the role behind it both count refusals of one topic.
void AddRejectCounter(std::vector<std::pair<std::string, double>>* out, const std::string& name, long n);

// Counts per reason; safe to add from one thread and read from another.
class RejectCounts {
 public:
  void Add(Reject r, long n = 1) { counts_[static_cast<size_t>(r)].fetch_add(n, std::memory_order_relaxed); }
  long Get(Reject r) const { return counts_[static_cast<size_t>(r)].load(std::memory_order_relaxed); }
  long Total() const;
  // ("<prefix><reason>", count) for every reason counted at least once.
  void AppendTo(const std::string& prefix, std::vector<std::pair<std::string, double>>* out) const;

 private:
  std::array<std::atomic<long>, kRejectReasons> counts_{};
};

}  // namespace atena
