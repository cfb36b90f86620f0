// Small portable hashes for seeding: splitmix64 (a bijective 64-bit mixer) and FNV-1a over bytes.
// Used wherever randomness must be reproducible per item (episode, instr_id, object name) across
// standard libraries, which std distributions are not.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace atena {

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline uint64_t Fnv1a64(std::string_view s, uint64_t h = 1469598103934665603ULL) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// Integrity checksum over bytes, 8 bytes per lane step with four independent lanes: a tensor of
// 1.8 MB costs ~0.1 ms instead of FNV-1a's ~2 ms. Not cryptographic; detects corruption.
inline uint64_t Checksum64(const void* data, size_t n, uint64_t seed = 0) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  uint64_t lane[4] = {seed ^ 0x9e3779b97f4a7c15ULL, seed ^ 0xc2b2ae3d27d4eb4fULL,
                      seed ^ 0x165667b19e3779f9ULL, seed ^ 0x27d4eb2f165667c5ULL};
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    for (int k = 0; k < 4; ++k) {
      uint64_t w;
      std::memcpy(&w, p + i + 8 * k, 8);
      lane[k] = (lane[k] ^ w) * 0x9fb21c651e98df25ULL;
      lane[k] ^= lane[k] >> 29;
    }
  }
  uint64_t h =
      SplitMix64(lane[0]) ^ SplitMix64(lane[1] + 1) ^ SplitMix64(lane[2] + 2) ^ SplitMix64(lane[3] + 3);
  for (; i < n; ++i) h = (h ^ p[i]) * 1099511628211ULL;
  return SplitMix64(h ^ n);
}

// Uniform in [0, 1) from the top 53 bits.
inline double UnitFromBits(uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

}  // namespace atena
