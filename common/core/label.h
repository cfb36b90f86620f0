// "NAME=REST" → (NAME, REST) when NAME is a label: letters, digits, '_', '-', '.', not empty;
// else ("", text), so that a path which merely contains '=' keeps it. Used for labelled paths
// such as data.episodes' SPLIT=FILE.
#pragma once

#include <cctype>
#include <string>
#include <utility>

namespace atena {

inline std::pair<std::string, std::string> SplitLabel(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) return {"", text};
  for (size_t i = 0; i < eq; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (!(std::isalnum(c) || c == '_' || c == '-' || c == '.')) return {"", text};
  }
  return {text.substr(0, eq), text.substr(eq + 1)};
}

}  // namespace atena
