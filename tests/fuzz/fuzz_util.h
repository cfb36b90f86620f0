// What the harnesses share: splitting one input into several files' worth of bytes, and a
// per-process scratch directory for loaders that only take a path.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace atena::fuzz {

// Parts of one input are separated by this token (each dictionary lists it, so the fuzzer can
// add and remove parts); an input without it is one part.
inline constexpr std::string_view kPartSeparator = "\n@@part@@\n";

inline std::vector<std::string> SplitParts(const uint8_t* data, size_t size, size_t max_parts) {
  std::vector<std::string> parts;
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  while (parts.size() + 1 < max_parts) {
    const size_t at = rest.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    parts.emplace_back(rest.substr(0, at));
    rest.remove_prefix(at + kPartSeparator.size());
  }
  parts.emplace_back(rest);
  return parts;
}

// The inverse of SplitParts (the seed generator writes multi-part inputs with it).
inline std::string JoinParts(const std::vector<std::string>& parts) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += kPartSeparator;
    out += parts[i];
  }
  return out;
}

// A directory of this process's own (libFuzzer runs inputs one after another in one process, so
// one per process is enough); emptied by Fresh() before each input.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag) {
    const char* tmp = std::getenv("TMPDIR");
    root_ = std::filesystem::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
            ("atena-fuzz-" + tag + "-" + std::to_string(::getpid()));
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(root_, ec);
  }
  // An empty directory (created, or emptied when it exists).
  const std::filesystem::path& Fresh() {
    std::error_code ec;
    std::filesystem::remove_all(root_, ec);
    std::filesystem::create_directories(root_, ec);
    return root_;
  }
  const std::filesystem::path& path() const { return root_; }

 private:
  std::filesystem::path root_;
};

inline void WriteBytes(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A harness found something that must never happen (an invariant, not an input error): abort,
// so that libFuzzer saves the input.
[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz invariant broken: %s\n", what.c_str());
  std::abort();
}

}  // namespace atena::fuzz

#include "common/model/policy.h"
#include "tests/support/small_policy.h"

namespace atena::fuzz {

// The model the harnesses validate trajectories against: the one the seed generator's
// trajectories are made with.
inline model::PolicyConfig FuzzPolicyConfig() { return testing::SmallPolicyConfig(); }

}  // namespace atena::fuzz
