// Helpers shared by the test binaries: temp directories and the optional real-data location.
#pragma once

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace atena::testing {

// A fresh directory removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("atena_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string path() const { return path_.string(); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::filesystem::create_directories((path_ / name).parent_path());
    std::ofstream(path_ / name) << text;
  }

 private:
  std::filesystem::path path_;
};

// ../shared/vln beside the source tree (licensed data: present on development machines only).
inline std::string RealDataDir() { return std::string(ATENA_SOURCE_DIR) + "/../shared/vln"; }
inline bool HaveRealData() {
  return std::filesystem::exists(RealDataDir() + "/matterport3d/connectivity/scans.txt");
}

}  // namespace atena::testing
