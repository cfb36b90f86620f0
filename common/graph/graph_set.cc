#include "common/graph/graph_set.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/core/json_file.h"

namespace atena {

Result<std::vector<std::string>> ReadScanList(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto text, ReadTextFile(path));
  std::vector<std::string> scans;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    line.erase(0, line.find_first_not_of(" \t\r"));
    line.erase(line.find_last_not_of(" \t\r") + 1);
    if (!line.empty() && line[0] != '#') scans.push_back(line);
  }
  if (scans.empty()) return Status::Corruption(path + ": lists no scans");
  return scans;
}

Result<GraphSet> GraphSet::LoadDir(const std::string& dir, const std::vector<std::string>& only,
                                   int threads) {
  std::vector<std::string> scans = only;
  if (scans.empty()) {
    ATENA_ASSIGN_OR_RETURN_WITH(auto listed, ReadScanList(dir + "/scans.txt"),
                                "connectivity directory " + dir);
    scans = std::move(listed);
  }
  std::sort(scans.begin(), scans.end());
  scans.erase(std::unique(scans.begin(), scans.end()), scans.end());

  const int n = static_cast<int>(scans.size());
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, std::max(1, n));
  std::vector<std::optional<Result<NavGraph>>> out(n);
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i; (i = next.fetch_add(1)) < n;)
      out[i].emplace(LoadConnectivityFile(dir + "/" + scans[i] + "_connectivity.json", scans[i]));
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();

  GraphSet set;
  for (int i = 0; i < n; ++i) {
    if (!out[i]->ok()) return out[i]->status().WithContext("scan " + scans[i]);
    set.Add(std::move(*out[i]).value());
  }
  return set;
}

void GraphSet::Add(NavGraph g) {
  std::string scan = g.scan();
  graphs_[scan] = std::make_shared<const NavGraph>(std::move(g));
}

const NavGraph* GraphSet::find(const std::string& scan) const {
  auto it = graphs_.find(scan);
  return it == graphs_.end() ? nullptr : it->second.get();
}

Result<const NavGraph*> GraphSet::get(const std::string& scan) const {
  const NavGraph* g = find(scan);
  if (g == nullptr) return Status::NotFound("unknown scan " + scan + " (not in the connectivity set)");
  return g;
}

std::vector<std::string> GraphSet::scans() const {
  std::vector<std::string> s;
  for (const auto& [k, v] : graphs_) s.push_back(k);
  return s;
}

}  // namespace atena
