#include "common/config/state_dir.h"

#include <cstdlib>
#include <filesystem>

namespace atena::config {

std::string ResolveStateDir(const std::string& configured) {
  std::string dir = configured;
  if (dir.empty())
    if (const char* env = std::getenv("ATENA_STATE_DIR"); env != nullptr && *env != '\0') dir = env;
  if (dir.empty()) dir = std::string(ATENA_SOURCE_DIR) + "/data/state";
  std::filesystem::path p = std::filesystem::absolute(dir).lexically_normal();
  if (!p.has_filename() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();  // "a/b/" → "a/b"
  return p.string();
}

Status CreateStateDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError("cannot create the state directory " + dir + ": " + ec.message());
  return Status::Ok();
}

std::string PathOrDefault(const std::string& configured, const std::string& state_dir,
                          const std::string& default_name) {
  if (!configured.empty()) return configured;
  return (std::filesystem::path(state_dir) / default_name).string();
}

}  // namespace atena::config
