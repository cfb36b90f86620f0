// Per-view image features (common/data/view_features.h): the R2R TSV layout read lazily, and every
// way a file can be wrong named by its line or key. Base64 against Python's b64encode.
#include "common/data/view_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "common/core/base64.h"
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

}  // namespace
}  // namespace atena
