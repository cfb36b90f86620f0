// What durability costs: Append+Sync of one record (a trajectory is ~60 KB) on the disk under the
// temp directory, with the per-call p50/p99 as counters (the mean hides fdatasync's tail), Append
// alone (into the page cache), and Open's recovery scan of a 60 MB log.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "common/core/record_log.h"

namespace atena {
namespace {

namespace fs = std::filesystem;

std::string BenchPath(const char* name) {
  const fs::path dir = fs::temp_directory_path() / ("atena_record_log_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / name).string();
  fs::remove(path);
  return path;
}

std::unique_ptr<RecordLog> OpenOrDie(const std::string& path) {
  auto log = RecordLog::Open(path, nullptr);
  if (!log.ok()) std::abort();
  return std::move(log).value();
}

void SetPercentiles(benchmark::State& state, std::vector<double> us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[std::min(us.size() - 1, us.size() * 99 / 100)];
}

void BM_AppendSync(benchmark::State& state) {
  const std::string path = BenchPath("append_sync.log");
  auto log = OpenOrDie(path);
  const std::string payload(static_cast<size_t>(state.range(0)), 'p');
  std::vector<double> us;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!log->Append(1, payload).ok() || !log->Sync().ok()) std::abort();
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  SetPercentiles(state, std::move(us));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
  log.reset();
  fs::remove_all(fs::path(path).parent_path());
}
BENCHMARK(BM_AppendSync)->Arg(1 << 10)->Arg(60 << 10)->Unit(benchmark::kMicrosecond)->Iterations(300);

void BM_AppendOnly(benchmark::State& state) {
  const std::string path = BenchPath("append_only.log");
  auto log = OpenOrDie(path);
  const std::string payload(static_cast<size_t>(state.range(0)), 'p');
  for (auto _ : state) {
    if (!log->Append(1, payload).ok()) std::abort();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
  log.reset();
  fs::remove_all(fs::path(path).parent_path());
}
BENCHMARK(BM_AppendOnly)->Arg(60 << 10)->Unit(benchmark::kMicrosecond)->Iterations(1000);

void BM_OpenScan60MB(benchmark::State& state) {
  const std::string path = BenchPath("scan.log");
  {
    auto log = OpenOrDie(path);
    const std::string payload(60 << 10, 's');
    for (int i = 0; i < 1000; ++i) {
      if (!log->Append(1, payload).ok()) std::abort();
    }
    if (!log->Sync().ok()) std::abort();
  }
  for (auto _ : state) {
    std::vector<LogRecord> records;
    auto log = RecordLog::Open(path, &records);
    if (!log.ok() || records.size() != 1000) std::abort();
    benchmark::DoNotOptimize(records.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * 1000 * (60 << 10));
  fs::remove_all(fs::path(path).parent_path());
}
BENCHMARK(BM_OpenScan60MB)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
