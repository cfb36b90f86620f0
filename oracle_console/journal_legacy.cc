#include "oracle_console/journal_legacy.h"

#include "common/core/hash.h"

namespace atena::console::journal_internal {

namespace {

constexpr size_t kChecksumBytes = 8;

// Decodes a base-128 varint at data[*pos, n). Returns false (pos unchanged) when it runs off the
// end (`*truncated` set) or is longer than 10 bytes / overflows 64 bits (`*truncated` clear).
bool ReadVarint(const unsigned char* data, size_t n, size_t* pos, uint64_t* value, bool* truncated) {
  uint64_t v = 0;
  size_t p = *pos;
  for (int i = 0; i < 10; ++i) {
    if (p >= n) {
      *truncated = true;
      return false;
    }
    const unsigned char b = data[p++];
    if (i == 9 && b > 1) break;  // bits beyond 64
    v |= static_cast<uint64_t>(b & 0x7f) << (7 * i);
    if ((b & 0x80) == 0) {
      *pos = p;
      *value = v;
      return true;
    }
  }
  *truncated = false;
  return false;
}

uint64_t LoadLe64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

Frame ParseLegacyFrame(const unsigned char* data, size_t n) {
  Frame out;
  size_t p = 0;
  uint64_t len = 0;
  bool truncated = false;
  if (!ReadVarint(data, n, &p, &len, &truncated)) {
    out.what = truncated ? Frame::kNeedMore : Frame::kBad;
    out.why = truncated ? "truncated record length" : "malformed record length";
    return out;
  }
  if (len > kMaxRecordBytes) {
    out.why = "absurd record length " + std::to_string(len);
    return out;
  }
  if (n - p < len) {
    out.what = Frame::kNeedMore;
    out.why = "truncated record (" + std::to_string(len) + " bytes announced, " + std::to_string(n - p) +
              " present)";
    return out;
  }
  const unsigned char* body = data + p;
  p += len;
  if (n - p < kChecksumBytes) {
    out.what = Frame::kNeedMore;
    out.why = "truncated checksum";
    return out;
  }
  if (LoadLe64(data + p) != Checksum64(body, len)) {
    out.why = "checksum mismatch";
    return out;
  }
  out.what = Frame::kRecord;
  out.consumed = p + kChecksumBytes;
  out.body = body;
  out.body_len = static_cast<size_t>(len);
  return out;
}

}  // namespace atena::console::journal_internal
