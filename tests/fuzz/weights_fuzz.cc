// Weights as an agent's reader receives them: a sequence of parts (the input's parts, each a
// serialized wire::Weights payload with its CDR encapsulation header) fed in order to one
// WeightsAssembler (common/dds/weights_parts.h), as DdsReader::TryTake does.
// Invariant checked: a set the assembler hands out, split again by the writer's plan and
// reassembled, comes out whole with the same checksum.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>

#include "common/dds/convert.h"
#include "common/dds/weights_parts.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
namespace dds = atena::dds;

void CheckResplit(const atena::WeightsMsg& m) {
  const dds::WeightsPlan plan = dds::PlanWeightsParts(m.weights);
  dds::WeightsAssembler again;
  std::optional<atena::Result<atena::WeightsMsg>> out;
  for (uint32_t p = 0; p < plan.size(); ++p) {
    atena::wire::Weights w;
    dds::WeightsPartToWire(m, plan, p, &w);
    out = again.Add(w);
    if (out.has_value() && p + 1 < plan.size()) Fail("a resplit set came out before its last part");
  }
  if (!out.has_value()) Fail("a resplit set never came out");
  if (!out->ok()) Fail("a resplit set is refused: " + out->message());
  if ((*out)->checksum != m.checksum) Fail("a resplit set changed its checksum");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static dds::WireOf<atena::WeightsMsg>::PubSub type;
  dds::WeightsAssembler assembler;
  for (const std::string& bytes : atena::fuzz::SplitParts(data, size, 64)) {
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
    if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
    payload.length = static_cast<uint32_t>(bytes.size());
    atena::wire::Weights w;
    if (!type.deserialize(&payload, &w)) continue;
    eprosima::fastrtps::rtps::InstanceHandle_t handle;
    type.getKey(&w, &handle, false);
    atena::WeightsMsg keys;
    dds::KeyFromWire(w, &keys);
    auto whole = assembler.Add(w);
    if (!whole.has_value()) continue;
    if (!whole->ok()) {
      if (whole->message().empty()) Fail("a rejection without a reason");
      continue;
    }
    CheckResplit(**whole);
  }
  return 0;
}
