// What reading per-view image features costs (common/data/view_features.h): opening an R2R feature
// TSV (one pass to index and check every record) and reading one viewpoint's 36 × D block, on a
// file of realistic size written first — by default R2R's 10,567 viewpoints at D = 768 (ViT-B/16),
// 1.6 GB; ATENA_FEATURES_BENCH_VIEWPOINTS and ATENA_FEATURES_BENCH_DIM change it. The counters
// give the file's size, the index's resident memory (VmRSS after opening minus before) and MB/s.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/data/view_features.h"

namespace atena {
namespace {

long EnvOr(const char* name, long fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && std::atol(v) > 0 ? std::atol(v) : fallback;
}

double RssMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return -1;
}

struct File {
  std::string path;
  long viewpoints = 0;
  int dim = 0;
  double mb = 0;
  File() {
    viewpoints = EnvOr("ATENA_FEATURES_BENCH_VIEWPOINTS", 10567);
    dim = static_cast<int>(EnvOr("ATENA_FEATURES_BENCH_DIM", 768));
    path = (std::filesystem::temp_directory_path() / "atena_features_bench.tsv").string();
    // Written in slices: the records of the whole file would not fit the memory this measures.
    std::mt19937 rng(1);
    std::normal_distribution<float> n(0, 1);
    std::ofstream(path, std::ios::trunc);  // empty it
    const long slice = 256;
    for (long first = 0; first < viewpoints; first += slice) {
      std::vector<ViewFeatureRecord> recs;
      for (long i = first; i < std::min(viewpoints, first + slice); ++i) {
        ViewFeatureRecord r{"scan" + std::to_string(i / 117), "vp" + std::to_string(i), {}};
        r.values.resize(static_cast<size_t>(ViewFeatures::kViews) * dim);
        for (float& x : r.values) x = n(rng);
        recs.push_back(std::move(r));
      }
      const std::string part = path + ".part";
      if (!WriteViewFeaturesTsv(part, recs, dim).ok()) std::abort();
      std::ofstream out(path, std::ios::binary | std::ios::app);
      std::ifstream in(part, std::ios::binary);
      out << in.rdbuf();
      std::filesystem::remove(part);
    }
    mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
  }
  ~File() { std::filesystem::remove(path); }
};

File& TheFile() {
  static File f;
  return f;
}

void BM_OpenTsv(benchmark::State& state) {
  File& f = TheFile();
  double rss = 0;
  for (auto _ : state) {
    const double before = RssMiB();
    auto v = ViewFeatures::Open(f.path);
    if (!v.ok()) {
      state.SkipWithError(v.message().c_str());
      return;
    }
    rss = RssMiB() - before;
    benchmark::DoNotOptimize((*v)->size());
  }
  state.counters["viewpoints"] = static_cast<double>(f.viewpoints);
  state.counters["dim"] = f.dim;
  state.counters["file_MB"] = f.mb;
  state.counters["index_rss_MiB"] = rss;
  state.counters["MB/s"] =
      benchmark::Counter(f.mb * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OpenTsv)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_ReadViewpoint(benchmark::State& state) {
  File& f = TheFile();
  auto v = ViewFeatures::Open(f.path);
  if (!v.ok()) {
    state.SkipWithError(v.message().c_str());
    return;
  }
  std::mt19937 rng(2);
  std::uniform_int_distribution<long> pick(0, f.viewpoints - 1);
  std::vector<float> out;
  for (auto _ : state) {
    const long i = pick(rng);
    if (!(*v)->Read("scan" + std::to_string(i / 117), "vp" + std::to_string(i), &out).ok()) {
      state.SkipWithError("read failed");
      return;
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * ViewFeatures::kViews * f.dim * 4);
}
BENCHMARK(BM_ReadViewpoint)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
