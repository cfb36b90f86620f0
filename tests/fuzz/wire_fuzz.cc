// Every wire type but Weights (weights_fuzz.cc) and HouseMemory (memory_fuzz.cc, with the memory
// codec its state is in) as a reader receives it: the first byte picks the type, the rest is the
// serialized payload (CDR with its encapsulation header) that Fast DDS hands to the type support.
// Then what common/dds/dds_channel.h does with a sample: the key (the reader's history computes
// it), FromWire, RejectedIdentity for a rejected Trajectory, KeyFromWire; and what the learner
// does with an accepted Trajectory (ValidateTrajectoryFor).
// Invariant checked: whatever FromWire accepts, ToWire writes back as a sample FromWire accepts.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>

#include "common/dds/convert.h"
#include "learner/validate.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
namespace dds = atena::dds;

template <typename Msg>
void Exercise(const uint8_t* data, size_t size) {
  using Wire = typename dds::WireOf<Msg>::Type;
  static typename dds::WireOf<Msg>::PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  Wire w;
  if (!type.deserialize(&payload, &w)) return;
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  type.getKey(&w, &handle, false);

  Msg keys;
  dds::KeyFromWire(w, &keys);
  auto m = dds::FromWire(w);
  if (!m.ok()) {
    if (m.message().empty()) Fail("a rejection without a reason");
    if constexpr (std::is_same_v<Msg, atena::TrajectoryMsg>) (void)dds::RejectedIdentity(w);
    return;
  }
  if constexpr (std::is_same_v<Msg, atena::TrajectoryMsg>) {
    (void)atena::ValidateTrajectoryFor(m->traj, atena::fuzz::FuzzPolicyConfig());
  }
  Wire again;
  dds::ToWire(*m, &again);
  auto back = dds::FromWire(again);
  if (!back.ok()) Fail("ToWire(FromWire(sample)) is refused: " + back.message());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0];
  ++data;
  --size;
  switch (kind % 6) {
    case 0:
      Exercise<atena::TrajectoryMsg>(data, size);
      break;
    case 1:
      Exercise<atena::LabelRequestMsg>(data, size);
      break;
    case 2:
      Exercise<atena::LabelMsg>(data, size);
      break;
    case 3:
      Exercise<atena::AckMsg>(data, size);
      break;
    case 4:
      Exercise<atena::LabelAckMsg>(data, size);
      break;
    case 5:
      Exercise<atena::StatusMsg>(data, size);
      break;
  }
  return 0;
}
