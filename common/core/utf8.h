// Whether bytes are well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing above
// U+10FFFF). Strings that arrive from peers are checked before they reach a terminal, a log or a
// JSON writer: nlohmann::json::dump throws on ill-formed UTF-8, and a terminal misreads it.
#pragma once

#include <string_view>

namespace atena {

bool IsValidUtf8(std::string_view s);

}  // namespace atena
