// What reading per-view image features costs (common/data/view_features.h): opening a feature file
// (TSV: one pass to index and check every record; HDF5: every dataset's shape and type, no
// values) and reading one viewpoint's 36 × D block, on files of realistic size written first — by
// default R2R's 10,567 viewpoints at D = 768 (ViT-B/16): 1.6 GB as TSV, 1.2 GB as HDF5;
// ATENA_FEATURES_BENCH_VIEWPOINTS and ATENA_FEATURES_BENCH_DIM change it. Argument 0 is the TSV,
// 1 the HDF5. The counters give the file's size, the index's resident memory (VmRSS after opening
// minus before) and MB/s; BM_CacheHit is what the encoder pays per step once a viewpoint is held.
// ATENA_FEATURES_BENCH_KEEP=1 keeps the files in $TMPDIR and reuses them when present, so that a
// second run (e.g. --benchmark_filter=BM_Open/1 after dropping the page cache) measures opening
// in a process that never wrote them.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>

#include "common/data/view_feature_cache.h"
#include "common/data/view_features.h"
#include "common/data/view_features_hdf5.h"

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
  explicit File(bool hdf5) {
    viewpoints = EnvOr("ATENA_FEATURES_BENCH_VIEWPOINTS", 10567);
    dim = static_cast<int>(EnvOr("ATENA_FEATURES_BENCH_DIM", 768));
    path = (std::filesystem::temp_directory_path() /
            (hdf5 ? "atena_features_bench.h5" : "atena_features_bench.tsv"))
               .string();
    keep = std::getenv("ATENA_FEATURES_BENCH_KEEP") != nullptr;
    if (keep && std::filesystem::exists(path)) {
      mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
      return;
    }
    std::unique_ptr<Hdf5FeatureWriter> writer;
    if (hdf5) {
      auto w = Hdf5FeatureWriter::Create(path, dim);
      if (!w.ok()) std::abort();
      writer = std::move(w).value();
    }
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
      if (writer) {
        for (const auto& r : recs)
          if (!writer->Add(r).ok()) std::abort();
        continue;
      }
      const std::string part = path + ".part";
      if (!WriteViewFeaturesTsv(part, recs, dim).ok()) std::abort();
      std::ofstream out(path, std::ios::binary | std::ios::app);
      std::ifstream in(part, std::ios::binary);
      out << in.rdbuf();
      std::filesystem::remove(part);
    }
    if (writer && !writer->Finish().ok()) std::abort();
    mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
  }
  ~File() {
    if (!keep) std::filesystem::remove(path);
  }
  bool keep = false;
};

// One file at a time on disk: asking for the other format removes the first.
File& TheFile(bool hdf5) {
  static std::unique_ptr<File> f[2];
  if (!f[hdf5]) {
    f[!hdf5].reset();
    f[hdf5] = std::make_unique<File>(hdf5);
  }
  return *f[hdf5];
}

void BM_Open(benchmark::State& state) {
  File& f = TheFile(state.range(0) == 1);
  double rss = 0;
  for (auto _ : state) {
    const double before = RssMiB();
    auto v = ViewFeatures::Open(f.path);
    if (!v.ok()) {
      state.SkipWithError(v.message().c_str());
      return;
    }
    rss = std::max(rss, RssMiB() - before);  // the first open: later ones reuse freed pages
    benchmark::DoNotOptimize((*v)->size());
  }
  state.counters["viewpoints"] = static_cast<double>(f.viewpoints);
  state.counters["dim"] = f.dim;
  state.counters["file_MB"] = f.mb;
  state.counters["index_rss_MiB"] = rss;
  state.counters["MB/s"] =
      benchmark::Counter(f.mb * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Open)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_ReadViewpoint(benchmark::State& state) {
  File& f = TheFile(state.range(0) == 1);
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
BENCHMARK(BM_ReadViewpoint)->Arg(0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Open)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_ReadViewpoint)->Arg(1)->Unit(benchmark::kMicrosecond);

// A held viewpoint: a lock, a hash lookup and a list splice.
void BM_CacheHit(benchmark::State& state) {
  File& f = TheFile(true);
  auto v = ViewFeatures::Open(f.path);
  if (!v.ok()) {
    state.SkipWithError(v.message().c_str());
    return;
  }
  ViewFeatureCache cache(std::move(v).value());
  std::vector<std::pair<std::string, std::string>> vps;
  for (long i = 0; i < 64; ++i) {
    vps.emplace_back("scan" + std::to_string(i / 117), "vp" + std::to_string(i));
    if (!cache.Get(vps.back().first, vps.back().second).ok()) std::abort();
  }
  size_t i = 0;
  for (auto _ : state) {
    const auto& [scan, vp] = vps[i++ % vps.size()];
    benchmark::DoNotOptimize(cache.Get(scan, vp));
  }
}
BENCHMARK(BM_CacheHit)->Unit(benchmark::kNanosecond);

}  // namespace
}  // namespace atena

BENCHMARK_MAIN();
