// Image features keyed by the real Matterport3D ids (skipped without ../shared/vln): a feature
// file for every viewpoint of R2R val_seen's scans, written here from random values (no image
// features ship with the data), loads against the real connectivity, names a missing real key,
// and an image policy navigates real episodes through it. What the values mean is not tested —
// only that real ids, real graphs and the file's keys meet.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "common/data/view_features_hdf5.h"
#include "common/nav/dataset.h"
#include "common/nav/roles.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(RealDataFeatures, ARealIdFileLoadsNamesAMissingKeyAndCarriesAnImagePolicy) {
  if (!testing::HaveRealData()) GTEST_SKIP() << "no real data in " << testing::RealDataDir();
  const std::string vln = testing::RealDataDir();
  DatasetSpec spec;
  spec.connectivity_dir = vln + "/matterport3d/connectivity";
  spec.split_files = {{"val_seen", vln + "/r2r/R2R_val_seen.json"}};
  auto plain = LoadDataset(spec);
  ASSERT_TRUE(plain.ok()) << plain.message();
  const int dim = 8;
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0, 1);
  std::vector<ViewFeatureRecord> recs;
  for (const auto& scan : plain->graphs.scans()) {
    const NavGraph* g = plain->graphs.find(scan);
    for (int v = 0; v < g->size(); ++v) {
      ViewFeatureRecord r{scan, g->id(v), std::vector<float>(ViewFeatures::kViews * dim)};
      for (float& x : r.values) x = n(rng);
      recs.push_back(std::move(r));
    }
  }
  testing::TempDir dir;
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("real.h5"), recs, dim).ok());
  const ViewFeatureRecord dropped = recs[recs.size() / 2];
  recs.erase(recs.begin() + static_cast<long>(recs.size() / 2));
  ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("short.tsv"), recs, dim).ok());

  spec.features = dir.file("short.tsv");
  auto refused = LoadDataset(spec);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(Contains(refused.message(), dropped.scan + "_" + dropped.viewpoint)) << refused.message();

  spec.features = dir.file("real.h5");
  auto ds = LoadDataset(spec);
  ASSERT_TRUE(ds.ok()) << ds.message();
  std::cout << recs.size() + 1 << " real viewpoints in the feature file\n";
  const EpisodeSet& split = *ds->split("val_seen");
  const Tokenizer tok = testing::TokenizerOf(split);
  const ObservationEncoder enc(nullptr, 8, CandidateInput::kImage, ds->features_or_null());
  const model::Policy<float> policy(testing::MakePolicyConfig(testing::kTinyPolicy, tok, enc));
  AgentCore agent(policy, NavContext{&enc, &tok}, &ds->graphs, 15);
  int navigated = 0;
  for (size_t i = 0; i < split.episodes.size(); i += split.episodes.size() / 40) {
    auto t = agent.Navigate(split.episodes[i]);
    ASSERT_TRUE(t.ok()) << t.message();
    ASSERT_FALSE(t->steps.empty());
    EXPECT_EQ(t->steps.front().features.cols(), dim + 7);
    ++navigated;
  }
  EXPECT_GE(navigated, 40);
}

}  // namespace
}  // namespace atena
