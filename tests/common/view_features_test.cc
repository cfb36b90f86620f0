// Per-view image features (common/data/view_features.h): the R2R TSV layout read lazily, and every
// way a file can be wrong named by its line or key. Base64 against Python's b64encode.
#include "common/data/view_features.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <thread>

#include "common/core/base64.h"
#include "common/data/view_features_hdf5.h"
#include "tests/support/sanitizer.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::vector<float> Values(int dim, float base) {
  std::vector<float> v(static_cast<size_t>(ViewFeatures::kViews) * dim);
  for (size_t i = 0; i < v.size(); ++i) v[i] = base + 0.25f * static_cast<float>(i);
  return v;
}

TEST(Base64, MatchesPythonsEncodingAndRefusesWhatIsNotBase64) {
  // python3 -c 'import base64; print(base64.b64encode(b"..."))'
  EXPECT_EQ(Base64Encode("", 0), "");
  EXPECT_EQ(Base64Encode("f", 1), "Zg==");
  EXPECT_EQ(Base64Encode("fo", 2), "Zm8=");
  EXPECT_EQ(Base64Encode("foo", 3), "Zm9v");
  EXPECT_EQ(Base64Encode("foobar", 6), "Zm9vYmFy");
  const float one = 1.0f;  // little-endian 00 00 80 3f
  EXPECT_EQ(Base64Encode(&one, 4), "AACAPw==");
  for (const char* s : {"Zg==", "Zm8=", "Zm9v", "Zm9vYmFy", "AACAPw=="}) {
    auto d = Base64Decode(s);
    ASSERT_TRUE(d.has_value()) << s;
    EXPECT_EQ(Base64Encode(d->data(), d->size()), s);
  }
  std::string why;
  EXPECT_FALSE(Base64Decode("Zm9", &why));
  EXPECT_TRUE(Contains(why, "not a multiple of 4")) << why;
  EXPECT_FALSE(Base64Decode("Zm*v", &why));
  EXPECT_TRUE(Contains(why, "character 2")) << why;
  EXPECT_FALSE(Base64Decode("Z=9v", &why));  // padding only at the end
  EXPECT_FALSE(Base64Decode("Zg=v", &why));
}

TEST(ViewFeatures, TsvWrittenAndReadBackLazily) {
  testing::TempDir dir;
  const int dim = 5;
  std::vector<ViewFeatureRecord> recs = {{"scanA", "vp1", Values(dim, 0)},
                                         {"scanA", "vp2", Values(dim, 100)},
                                         {"scanB", "vp1", Values(dim, -50)}};
  ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("f.tsv"), recs, dim).ok());
  auto f = ViewFeatures::Open(dir.file("f.tsv"));
  ASSERT_TRUE(f.ok()) << f.message();
  EXPECT_EQ((*f)->dim(), dim);
  EXPECT_EQ((*f)->size(), 3u);
  EXPECT_TRUE((*f)->Has("scanB", "vp1"));
  EXPECT_FALSE((*f)->Has("scanB", "vp2"));
  std::vector<float> got;
  for (const auto& r : recs) {
    ASSERT_TRUE((*f)->Read(r.scan, r.viewpoint, &got).ok());
    EXPECT_EQ(got, r.values) << r.scan << " " << r.viewpoint;
  }
  auto missing = (*f)->Read("scanB", "vp2", &got);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(missing.message(), "no features for viewpoint scanB_vp2")) << missing.message();
  EXPECT_TRUE((*f)->CheckCovers({{"scanA", "vp1"}, {"scanB", "vp1"}}).ok());
  auto uncovered = (*f)->CheckCovers({{"scanA", "vp1"}, {"scanC", "vp9"}, {"scanD", "vp1"}});
  EXPECT_TRUE(Contains(uncovered.message(), "scanC_vp9")) << uncovered.message();  // the first missing
  // A header line (some tools write one) is skipped.
  {
    std::ifstream in(dir.file("f.tsv"));
    std::ofstream out(dir.file("h.tsv"));
    out << "scanId\tviewpointId\timage_w\timage_h\tvfov\tfeatures\n" << in.rdbuf();
  }
  auto h = ViewFeatures::Open(dir.file("h.tsv"));
  ASSERT_TRUE(h.ok()) << h.message();
  EXPECT_EQ((*h)->size(), 3u);
}

TEST(ViewFeatures, EveryMalformedFileIsRefusedNamingWhere) {
  testing::TempDir dir;
  const int dim = 4;
  std::vector<ViewFeatureRecord> recs = {{"s", "a", Values(dim, 0)}, {"s", "b", Values(dim, 1)}};
  ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("good.tsv"), recs, dim).ok());
  std::string good;
  {
    std::ifstream in(dir.file("good.tsv"), std::ios::binary);
    good.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string line1 = good.substr(0, good.find('\n') + 1);
  const std::string b64_4 = Base64Encode(Values(4, 0).data(), 36 * 4 * 4);
  const std::string b64_3 = Base64Encode(Values(3, 0).data(), 36 * 3 * 4);
  struct Case {
    const char* name;
    std::string text;
    std::string want;
  };
  const std::vector<Case> cases = {
      {"truncated mid-record", good.substr(0, good.size() - 37), "line 2 (s_b)"},
      {"fields", line1 + "s\tb\t640\t480\t60\n", "line 2: 5 fields; expected 6"},
      {"number", "s\ta\t640\tx\t60\t" + b64_4 + "\n", "line 1 (s_a): image_h 'x' is not a number"},
      {"not 36 views", "s\ta\t640\t480\t60\tAACAPw==\n", "decode to 4 bytes, not 36 views"},
      {"dims differ", line1 + "s\tb\t640\t480\t60\t" + b64_3 + "\n",
       "line 2 (s_b): 36 × 3 features; the file's first record has 36 × 4"},
      {"twice", line1 + line1, "line 2 (s_a): viewpoint listed twice"},
      {"empty", "\n\n", "no feature records"},
      {"empty id", "\ta\t640\t480\t60\t" + b64_4 + "\n", "empty scanId"},
  };
  for (const auto& c : cases) {
    const std::string p = dir.file(std::string("bad_") + std::to_string(&c - cases.data()) + ".tsv");
    {
      std::ofstream out(p, std::ios::binary);
      out << c.text;
    }
    auto f = ViewFeatures::Open(p);
    ASSERT_FALSE(f.ok()) << c.name;
    EXPECT_TRUE(Contains(f.message(), p)) << c.name << ": " << f.message();
    EXPECT_TRUE(Contains(f.message(), c.want)) << c.name << ": " << f.message();
  }
  // Decodable shape, bad content: found when read (CheckCovers reads every record it is given).
  std::vector<float> nan = Values(dim, 0);
  nan[2 * dim + 1] = std::numeric_limits<float>::quiet_NaN();
  ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("nan.tsv"), {{"s", "a", nan}}, dim).ok());
  auto f = ViewFeatures::Open(dir.file("nan.tsv"));
  ASSERT_TRUE(f.ok()) << f.message();
  auto st = (*f)->CheckCovers({{"s", "a"}});
  EXPECT_TRUE(Contains(st.message(), "s_a: view 2, value 1 is not finite")) << st.message();
  {
    std::ofstream out(dir.file("alpha.tsv"), std::ios::binary);
    std::string bad = b64_4;
    bad[10] = '*';
    out << "s\ta\t640\t480\t60\t" << bad << "\n";
  }
  auto g = ViewFeatures::Open(dir.file("alpha.tsv"));
  ASSERT_TRUE(g.ok()) << g.message();
  std::vector<float> v;
  auto rd = (*g)->Read("s", "a", &v);
  EXPECT_TRUE(Contains(rd.message(), "s_a: base64: character 10")) << rd.message();
  // Files that are not there or not of a known kind.
  EXPECT_EQ(ViewFeatures::Open(dir.file("absent.tsv")).status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(ViewFeatures::Open(dir.file("f.npy")).message(), "expected .tsv, .hdf5 or .h5"));
  // The writer refuses what it could not write faithfully.
  EXPECT_FALSE(WriteViewFeaturesTsv(dir.file("w.tsv"), {{"s", "a", Values(dim, 0)}}, dim + 1).ok());
  EXPECT_FALSE(WriteViewFeaturesTsv(dir.file("w.tsv"), {{"s\t", "a", Values(dim, 0)}}, dim).ok());
  EXPECT_FALSE(WriteViewFeaturesTsv(dir.file("w.tsv"), {}, 0).ok());
}

// Writes one dataset named `name` of `dims` and `type` (values from `data`, converted from float).
void WriteRawDataset(hid_t file, const std::string& name, std::vector<hsize_t> dims, hid_t type,
                     const std::vector<float>& data) {
  hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  hid_t ds = H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(ds, 0) << name;
  ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0) << name;
  H5Dclose(ds);
  H5Sclose(space);
}

TEST(ViewFeatures, Hdf5WrittenAndReadBackLazily) {
  testing::TempDir dir;
  const int dim = 6;
  std::vector<ViewFeatureRecord> recs = {{"scanA", "vp1", Values(dim, 0)},
                                         {"scanA", "vp2", Values(dim, 100)},
                                         {"scanB", "vp1", Values(dim, -50)}};
  const std::string path = dir.file("f.h5");
  ASSERT_TRUE(WriteViewFeaturesHdf5(path, recs, dim).ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  auto f = ViewFeatures::Open(path);
  ASSERT_TRUE(f.ok()) << f.message();
  EXPECT_EQ((*f)->dim(), dim);
  EXPECT_EQ((*f)->size(), 3u);
  std::vector<float> got;
  for (const auto& r : recs) {
    ASSERT_TRUE((*f)->Read(r.scan, r.viewpoint, &got).ok());
    EXPECT_EQ(got, r.values) << r.scan << " " << r.viewpoint;
  }
  auto missing = (*f)->Read("scanB", "vp2", &got);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(missing.message(), "no features for viewpoint scanB_vp2")) << missing.message();
  auto uncovered = (*f)->CheckCovers({{"scanA", "vp1"}, {"scanC", "vp9"}});
  EXPECT_TRUE(Contains(uncovered.message(), "scanC_vp9")) << uncovered.message();
  // Also under .hdf5; and float64 or float16 storage is converted (what some feature extractors
  // write), while the values stay the file's.
  std::filesystem::copy_file(path, dir.file("f.hdf5"));
  EXPECT_TRUE(ViewFeatures::Open(dir.file("f.hdf5")).ok());
  {
    hid_t file = H5Fcreate(dir.file("f64.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    WriteRawDataset(file, "s_a", {36, 3}, H5T_IEEE_F64LE, Values(3, 1));
    H5Fclose(file);
  }
  auto f64 = ViewFeatures::Open(dir.file("f64.h5"));
  ASSERT_TRUE(f64.ok()) << f64.message();
  ASSERT_TRUE((*f64)->Read("s", "a", &got).ok());
  EXPECT_EQ(got, Values(3, 1));
  // Chunked and deflate-compressed (what h5py writes with compression="gzip") reads back too.
  {
    hid_t file = H5Fcreate(dir.file("gz.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[2] = {36, 3}, chunk[2] = {12, 3};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 6);
    hid_t ds = H5Dcreate2(file, "s_a", H5T_IEEE_F32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    const std::vector<float> v = Values(3, 2);
    H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(file);
  }
  auto gz = ViewFeatures::Open(dir.file("gz.h5"));
  ASSERT_TRUE(gz.ok()) << gz.message();
  ASSERT_TRUE((*gz)->Read("s", "a", &got).ok());
  EXPECT_EQ(got, Values(3, 2));
  // The same records give the same bytes, whenever written: no creation times in the file (the
  // embedded world's determinism test compares its files byte for byte).
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("again.h5"), recs, dim).ok());
  auto bytes_of = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  EXPECT_TRUE(bytes_of(path) == bytes_of(dir.file("again.h5"))) << "the HDF5 writer is not deterministic";
  // The writer refuses a key twice and values of the wrong size, and leaves no file behind.
  EXPECT_TRUE(Contains(WriteViewFeaturesHdf5(dir.file("w.h5"), {recs[0], recs[0]}, dim).message(), "twice"));
  EXPECT_FALSE(WriteViewFeaturesHdf5(dir.file("w.h5"), {recs[0]}, dim + 1).ok());
  EXPECT_FALSE(WriteViewFeaturesHdf5(dir.file("w.h5"), {{"s/x", "a", Values(dim, 0)}}, dim).ok());
  EXPECT_FALSE(std::filesystem::exists(dir.file("w.h5")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("w.h5.tmp")));
}

TEST(ViewFeatures, MalformedHdf5IsRefusedNamingTheKey) {
  testing::TempDir dir;
  struct Case {
    const char* name;
    std::function<void(hid_t)> make;
    std::string want;
  };
  const std::vector<Case> cases = {
      {"wrong rows",
       [](hid_t f) {
         WriteRawDataset(f, "s_a", {35, 4}, H5T_IEEE_F32LE, Values(4, 0));
       },
       "s_a: shape 35 × 4; expected 36 × D"},
      {"rank 3",
       [](hid_t f) {
         WriteRawDataset(f, "s_a", {36, 2, 2}, H5T_IEEE_F32LE, Values(4, 0));
       },
       "s_a: rank 3; expected 36 × D"},
      {"integers",
       [](hid_t f) {
         WriteRawDataset(f, "s_a", {36, 4}, H5T_STD_I32LE, Values(4, 0));
       },
       "s_a: holds integer values; expected float32"},
      {"dims differ",
       [](hid_t f) {
         WriteRawDataset(f, "s_a", {36, 4}, H5T_IEEE_F32LE, Values(4, 0));
         WriteRawDataset(f, "s_b", {36, 3}, H5T_IEEE_F32LE, Values(3, 0));
       },
       "s_b: 36 × 3; the file's other datasets are 36 × 4"},
      {"a group", [](hid_t f) { H5Gclose(H5Gcreate2(f, "s_a", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT)); },
       "s_a: not a dataset"},
      {"a plugin filter",
       [](hid_t f) {
         // Filter 32001 (Blosc) is a plugin: optional, so libhdf5 writes without it but records it.
         const hsize_t dims[2] = {36, 4}, chunk[2] = {36, 4};
         hid_t space = H5Screate_simple(2, dims, nullptr);
         hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
         H5Pset_chunk(dcpl, 2, chunk);
         H5Pset_filter(dcpl, 32001, H5Z_FLAG_OPTIONAL, 0, nullptr);
         hid_t ds = H5Dcreate2(f, "s_a", H5T_IEEE_F32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
         const std::vector<float> v = Values(4, 0);
         H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
         H5Dclose(ds);
         H5Pclose(dcpl);
         H5Sclose(space);
       },
       "s_a: compressed with filter 32001"},
      {"empty", [](hid_t) {}, "no feature datasets"},
  };
  for (const auto& c : cases) {
    const std::string p = dir.file(std::string("bad_") + std::to_string(&c - cases.data()) + ".h5");
    hid_t file = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    c.make(file);
    H5Fclose(file);
    auto f = ViewFeatures::Open(p);
    ASSERT_FALSE(f.ok()) << c.name;
    EXPECT_EQ(f.status().code(), StatusCode::kCorruption) << c.name;
    EXPECT_TRUE(Contains(f.message(), p)) << c.name << ": " << f.message();
    EXPECT_TRUE(Contains(f.message(), c.want)) << c.name << ": " << f.message();
  }
  // A NaN is found when read, named by view and index.
  std::vector<float> nan = Values(4, 0);
  nan[3 * 4 + 2] = std::numeric_limits<float>::quiet_NaN();
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("nan.h5"), {{"s", "a", nan}}, 4).ok());
  auto f = ViewFeatures::Open(dir.file("nan.h5"));
  ASSERT_TRUE(f.ok()) << f.message();
  std::vector<float> v;
  EXPECT_TRUE(Contains((*f)->Read("s", "a", &v).message(), "s_a: view 3, value 2 is not finite"));
  // Not HDF5 at all, though named so.
  {
    std::ofstream out(dir.file("text.h5"));
    out << "scanId\tviewpointId\n";
  }
  EXPECT_TRUE(Contains(ViewFeatures::Open(dir.file("text.h5")).message(), "not an HDF5 file"));
  EXPECT_EQ(ViewFeatures::Open(dir.file("absent.h5")).status().code(), StatusCode::kNotFound);
}

// A file cut short at every eighth of its length: refused on open or on read, with an error that
// names the file — never a crash, never values that are not the file's.
TEST(ViewFeatures, TruncatedHdf5IsRefusedAtEveryLength) {
  testing::TempDir dir;
  const int dim = 64;
  std::vector<ViewFeatureRecord> recs;
  for (int i = 0; i < 20; ++i) recs.push_back({"scan", "vp" + std::to_string(i), Values(dim, 10.0f * i)});
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("full.h5"), recs, dim).ok());
  std::string bytes;
  {
    std::ifstream in(dir.file("full.h5"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  int refused_on_open = 0, refused_on_read = 0;
  for (int eighth = 0; eighth < 8; ++eighth) {
    const std::string p = dir.file("cut" + std::to_string(eighth) + ".h5");
    {
      std::ofstream out(p, std::ios::binary);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() * eighth / 8));
    }
    auto f = ViewFeatures::Open(p);
    if (!f.ok()) {
      ++refused_on_open;
      EXPECT_TRUE(Contains(f.message(), p)) << f.message();
      continue;
    }
    bool all_good = true;
    std::vector<float> v;
    for (const auto& r : recs) {
      auto st = (*f)->Read(r.scan, r.viewpoint, &v);
      if (!st.ok()) {
        all_good = false;
        EXPECT_TRUE(Contains(st.message(), p)) << st.message();
      } else {
        EXPECT_EQ(v, r.values) << eighth << " " << r.viewpoint;
      }
    }
    refused_on_read += all_good ? 0 : 1;
    EXPECT_FALSE(all_good) << "cut at " << eighth << "/8 read back whole";
  }
  EXPECT_EQ(refused_on_open + refused_on_read, 8);
}

// Files the features fuzz harness found that take libhdf5 1.10 itself down (tests/fuzz/crashes/
// features/, first byte the harness's format pick): one whose stored size disagrees with its
// shape (H5Dread then copies past its own buffer), one on which H5Fopen allocates without end
// (24 GB in 50 s before the probe), one that makes it allocate ~1.6 GB and fail. Each must be
// refused with an error naming the file, the process's memory untouched by the probe's.
TEST(ViewFeatures, DamagedHdf5ThatBreaksLibhdf5IsRefusedWithinBounds) {
  testing::TempDir dir;
  const std::string crashes = std::string(ATENA_SOURCE_DIR) + "/tests/fuzz/crashes/features/";
  struct Case {
    const char* file;
    std::string want;
  };
  for (const Case& c : {Case{"h5_stored_size_short", "scan_vp0: stores 1 bytes; its shape needs 576"},
                        Case{"h5_unbounded_alloc", "libhdf5 needed more than 2048 MiB"},
                        Case{"h5_large_alloc", "cannot be read"}}) {
#ifdef ATENA_SANITIZER_ALLOCATOR
    // Last in the list, so the cases above are still checked under a sanitizer.
    if (std::string(c.file) == "h5_large_alloc")
      GTEST_SKIP() << "h5_large_alloc skipped: built with a sanitizer, whose allocator replaces "
                      "glibc's malloc. The expected refusal (libhdf5's own failure, \"cannot be "
                      "read\") relies on glibc leaving the ~1.6 GB block libhdf5 asks for mostly "
                      "non-resident; under the sanitizer's allocator the probe's resident memory "
                      "passes its 2048 MiB bound first (measured under TSan), so the file is "
                      "refused, but with another message";
#endif
    std::ifstream in(crashes + c.file, std::ios::binary);
    ASSERT_TRUE(in) << crashes + c.file;
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const std::string p = dir.file(std::string(c.file) + ".h5");
    {
      std::ofstream out(p, std::ios::binary);
      out.write(bytes.data() + 1, static_cast<std::streamsize>(bytes.size() - 1));
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto f = ViewFeatures::Open(p);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_FALSE(f.ok()) << c.file;
    EXPECT_EQ(f.status().code(), StatusCode::kCorruption) << c.file;
    EXPECT_TRUE(Contains(f.message(), p)) << f.message();
    EXPECT_TRUE(Contains(f.message(), c.want)) << c.file << ": " << f.message();
    EXPECT_LT(s, 60) << c.file;
  }
}

}  // namespace
}  // namespace atena
