// Standard base64 (RFC 4648, '+' '/', '=' padding), as Python's base64.b64encode writes it: the
// R2R image-feature TSV stores each viewpoint's 36 × D float32 block this way.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace atena {

std::string Base64Encode(const void* data, size_t n);
// The decoded bytes, or nullopt with *error saying what is wrong (a length that is not a multiple
// of 4, a character outside the alphabet and where, padding before the end).
std::optional<std::vector<uint8_t>> Base64Decode(std::string_view text, std::string* error = nullptr);

}  // namespace atena
