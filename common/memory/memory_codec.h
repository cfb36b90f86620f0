// The house memory as bytes: one format for the agent's state directory (record_log payloads) and
// for the HouseMemory DDS sample, so there is one decoder to trust and to fuzz.
//
//   magic "AHM" + kind byte ('B' a building's state, 'E' one episode's observations) + u8 format
//   version (1), then the fields, little-endian, strings and lists length-prefixed (u32).
// Decoding never trusts a length: every count is checked against the bytes left and against the
// bounds before anything is allocated, and a decoded state must pass ValidateStructure. Errors are
// Corruption naming what is wrong and where.
#pragma once

#include <string>
#include <string_view>

#include "common/core/status.h"
#include "common/memory/house_memory.h"

namespace atena::memory {

inline constexpr uint8_t kMemoryCodecVersion = 1;

std::string EncodeBuildingMemory(const BuildingMemory& m);
Result<BuildingMemory> DecodeBuildingMemory(std::string_view bytes, const MemoryBounds& bounds);

std::string EncodeEpisodeObservations(const EpisodeObservations& e);
Result<EpisodeObservations> DecodeEpisodeObservations(std::string_view bytes, const MemoryBounds& bounds);

}  // namespace atena::memory
