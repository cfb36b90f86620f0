#include "common/core/json_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace atena {

namespace {
Status OsError(const std::string& what) {
  const int e = errno;
  const std::string m = what + " (" + std::strerror(e) + ")";
  return e == ENOENT ? Status::NotFound(m) : Status::IoError(m);
}
}  // namespace

Result<std::string> ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return OsError(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::IoError(path + ": read error");
  return ss.str();
}

Result<nlohmann::json> ReadJsonFile(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto text, ReadTextFile(path));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    // Re-parse with exceptions only to recover the position for the message.
    try {
      nlohmann::json again = nlohmann::json::parse(text);
      (void)again;
    } catch (const nlohmann::json::parse_error& e) {
      return Status::Corruption(path + ": malformed JSON at byte " + std::to_string(e.byte));
    } catch (const nlohmann::json::exception& e) {
      // A number too large for a double ("1e400") is out_of_range, not a parse_error: it escaped
      // and ended the process reading the file (found by tests/fuzz/json_loaders_fuzz.cc).
      return Status::Corruption(path + ": malformed JSON (" + e.what() + ")");
    }
    return Status::Corruption(path + ": malformed JSON");
  }
  return j;
}

Status WriteFileAtomically(const std::string& path, const std::string& bytes, bool durable) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return OsError(tmp + ": cannot create");
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      Status st = OsError(tmp + ": write failed");
      ::close(fd);
      return st;
    }
    done += static_cast<size_t>(n);
  }
  if (durable && ::fsync(fd) != 0) {
    Status st = OsError(tmp + ": fsync failed");
    ::close(fd);
    return st;
  }
  ::close(fd);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return OsError(path + ": rename failed");
  if (!durable) return Status::Ok();
  // The rename itself must survive a crash: sync the directory entry too.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

Status WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent) {
  std::string text = j.dump(indent);
  if (indent >= 0) text += '\n';
  return WriteFileAtomically(path, text, /*durable=*/false);
}

}  // namespace atena
