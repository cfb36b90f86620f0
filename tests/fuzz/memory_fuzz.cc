// The house memory's one byte format (common/memory/memory_codec.h) as its readers receive it: an
// agent's state directory (a building's state, one episode's observations) and a peer's
// HouseMemory sample. The first byte picks the path, the rest is its input:
//   0  DecodeBuildingMemory (default MemoryBounds)
//   1  DecodeEpisodeObservations (default MemoryBounds)
//   2  a serialized HouseMemory sample (CDR with its encapsulation header) as Fast DDS hands it to
//      the type support, then what common/dds/dds_channel.h does with it: the key, KeyFromWire,
//      FromWire (which decodes the state with the codec)
// Invariants checked: whatever the codec decodes, it encodes to bytes that decode to the same
// value (and encode to the same bytes again); a decoded building merged with itself is unchanged
// (merging is idempotent); a building fed the decoded observations still encodes and decodes to
// itself when it passes the structure checks (it need not: Feed turns two finite positions ~1e39
// apart into an edge of infinite length, which ValidateStructure refuses); whatever FromWire
// accepts, ToWire writes back as a sample FromWire accepts with the same fields.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <string_view>

#include "common/dds/convert.h"
#include "common/memory/memory_codec.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
namespace dds = atena::dds;
namespace memory = atena::memory;

const memory::MemoryBounds kBounds{};

void RoundTrip(const memory::BuildingMemory& m, const char* what) {
  const std::string bytes = memory::EncodeBuildingMemory(m);
  auto back = memory::DecodeBuildingMemory(bytes, kBounds);
  if (!back.ok()) Fail(std::string(what) + ": its encoding is refused: " + back.message());
  if (!(*back == m)) Fail(std::string(what) + ": its encoding decodes to another state");
  if (memory::EncodeBuildingMemory(*back) != bytes) Fail(std::string(what) + ": encoding is not stable");
}

void Building(std::string_view bytes) {
  auto m = memory::DecodeBuildingMemory(bytes, kBounds);
  if (!m.ok()) {
    if (m.message().empty()) Fail("a refusal without a reason");
    return;
  }
  RoundTrip(*m, "a decoded building");
  memory::BuildingMemory twice = *m;
  twice.MergeFrom(*m, kBounds);
  if (!(twice == *m)) Fail("a decoded building merged with itself changed");
}

void Episode(std::string_view bytes) {
  auto e = memory::DecodeEpisodeObservations(bytes, kBounds);
  if (!e.ok()) {
    if (e.message().empty()) Fail("a refusal without a reason");
    return;
  }
  const std::string again = memory::EncodeEpisodeObservations(*e);
  auto back = memory::DecodeEpisodeObservations(again, kBounds);
  if (!back.ok()) Fail("decoded observations: their encoding is refused: " + back.message());
  if (memory::EncodeEpisodeObservations(*back) != again)
    Fail("decoded observations: their encoding decodes to other observations");
  // What the agent does with its own observations read back: feed them to its building.
  memory::BuildingMemory m(e->scan);
  m.Feed(*e, kBounds);
  if (m.ValidateStructure(kBounds).ok()) RoundTrip(m, "a building fed decoded observations");
}

void Sample(const uint8_t* data, size_t size) {
  using Wire = dds::WireOf<atena::HouseMemoryMsg>::Type;
  static dds::WireOf<atena::HouseMemoryMsg>::PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  Wire w;
  if (!type.deserialize(&payload, &w)) return;
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  type.getKey(&w, &handle, false);

  atena::HouseMemoryMsg keys;
  dds::KeyFromWire(w, &keys);
  auto m = dds::FromWire(w);
  if (!m.ok()) {
    if (m.message().empty()) Fail("a rejection without a reason");
    return;
  }
  if (m->scan != keys.scan || m->writer_id != keys.writer_id) Fail("FromWire changed the key");
  Wire again;
  dds::ToWire(*m, &again);
  auto back = dds::FromWire(again);
  if (!back.ok()) Fail("ToWire(FromWire(sample)) is refused: " + back.message());
  if (back->scan != m->scan || back->writer_id != m->writer_id || back->version != m->version ||
      back->state != m->state)
    Fail("ToWire(FromWire(sample)) reads back as another sample");
  auto state = memory::DecodeBuildingMemory(m->state, kBounds);
  if (!state.ok()) Fail("an accepted sample's state does not decode: " + state.message());
  RoundTrip(*state, "an accepted sample's state");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0];
  ++data;
  --size;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  switch (kind % 3) {
    case 0:
      Building(bytes);
      break;
    case 1:
      Episode(bytes);
      break;
    case 2:
      Sample(data, size);
      break;
  }
  return 0;
}
