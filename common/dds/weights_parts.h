// Weights travel as several samples ("parts") of at most kWeightsPartFloats values each, and are
// assembled again by the reader; roles see whole WeightsMsg values either way.
//
// Why: Fast DDS 2.9 asks for a sample's missing fragments with one NACK_FRAG, which names at most
// 256 fragments counted from the lowest one missing. A 1.8 MB Weights sample is ~1,500 fragments of
// a 1400-byte datagram, so on a lossy link its repair crawled through six windows, one round trip
// each, while the lost fragments of the current window were resent 6-11 times. Measured between two
// namespaces at 20 % loss + 50 ms each way (deploy/loss-test.sh and deploy/netdiag/fragment-bench.sh):
// write → acknowledged 954-979 ms as one sample, 337-363 ms as six. 256 KiB of floats is ~214
// fragments at that datagram size; on loopback (32 KiB datagrams) a part is 8 fragments.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/service/messages.h"
#include "idl/atena.h"

namespace atena::dds {

inline constexpr size_t kWeightsPartFloats = 64 * 1024;
// The writer never splits a set into more parts than this: the Weights histories keep the last
// 8 samples per model (deploy/dds/profiles.xml, KEEP_LAST depth 8), and a set split wider would
// lose its first parts to its last ones. Larger models get larger parts instead.
inline constexpr uint32_t kWeightsPartsPerSet = 8;
// What a reader accepts (a hostile part count must not size anything).
inline constexpr uint32_t kMaxWeightsParts = 1024;

// Rows [row_begin, row_begin + rows) of tensor `tensor` of a WeightsUpdate.
struct WeightsSlice {
  size_t tensor = 0;
  uint32_t row_begin = 0;
  uint32_t rows = 0;
};
using WeightsPlan = std::vector<std::vector<WeightsSlice>>;

// Splits `w` into parts of at most `budget_floats` values (a single row larger than that is a
// part of its own); always at least one part, so that an empty update still arrives.
WeightsPlan PlanWeightsParts(const WeightsUpdate& w, size_t budget_floats);
// The writer's plan: kWeightsPartFloats per part, or larger parts where that would need more
// than kWeightsPartsPerSet.
WeightsPlan PlanWeightsParts(const WeightsUpdate& w);

// Part `part` of `plan` for `m`.
void WeightsPartToWire(const WeightsMsg& m, const WeightsPlan& plan, uint32_t part, wire::Weights* out);

// Collects parts per model and hands out each (epoch, version) once all its parts are in. Parts
// of a newer (epoch, version) replace an unfinished older set (the writer's history keeps only
// the latest parts); parts of an older one are ignored. Memory: one set per model.
class WeightsAssembler {
 public:
  // Nothing while the set is incomplete or the part is stale; the whole message when this part
  // completes its set; an error naming what is wrong with a malformed part or set.
  std::optional<Result<WeightsMsg>> Add(const wire::Weights& part);

 private:
  struct Set {
    uint64_t epoch = 0, version = 0, checksum = 0;
    std::vector<std::optional<wire::Weights>> parts;
    size_t have = 0;
  };
  std::map<std::string, Set> sets_;  // by model id
};

}  // namespace atena::dds
