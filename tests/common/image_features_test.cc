// Image features as the policy's input, end to end in one process: the feature cache, the
// candidate encoder's [objects | image | geometry] rows, the checkpoint's record of its input and
// the refusals that keep a policy from reading features of another kind, the dataset's coverage
// check, the embedded world's synthetic features, and a torn feature file met mid-run.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/data/view_feature_cache.h"
#include "common/data/view_features_hdf5.h"
#include "common/graph/geometry.h"
#include "common/nav/pretrain.h"
#include "common/nav/roles.h"
#include "common/world/view_feature_synth.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::vector<float> Values(int dim, float base) {
  std::vector<float> v(static_cast<size_t>(ViewFeatures::kViews) * dim);
  for (size_t i = 0; i < v.size(); ++i) v[i] = base + static_cast<float>(i % 7) - 0.5f * (i % 3);
  return v;
}

TEST(ViewFeatureCache, KeepsWithinItsBudgetAndSummarisesThePanorama) {
  testing::TempDir dir;
  const int dim = 8;
  std::vector<ViewFeatureRecord> recs;
  for (int i = 0; i < 6; ++i) recs.push_back({"s", "v" + std::to_string(i), Values(dim, 3.0f * i)});
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("f.h5"), recs, dim).ok());
  auto file = ViewFeatures::Open(dir.file("f.h5"));
  ASSERT_TRUE(file.ok()) << file.message();
  const size_t entry = (ViewFeatures::kViews + 1) * dim * sizeof(float);
  ViewFeatureCache cache(std::move(file).value(), 2 * entry + 300);  // room for two entries
  auto first = cache.Get("s", "v0");
  ASSERT_TRUE(first.ok()) << first.message();
  for (int v = 0; v < ViewFeatures::kViews; ++v)
    for (int i = 0; i < dim; ++i) EXPECT_EQ((*first)->view(v)[i], recs[0].values[v * dim + i]);
  for (int i = 0; i < dim; ++i) {
    double mean = 0;
    for (int v = 0; v < ViewFeatures::kViews; ++v) mean += recs[0].values[v * dim + i];
    EXPECT_NEAR((*first)->summary()[i], mean / ViewFeatures::kViews, 1e-5);
  }
  for (const auto& r : recs) ASSERT_TRUE(cache.Get(r.scan, r.viewpoint).ok());
  ASSERT_TRUE(cache.Get("s", "v5").ok());  // the most recent: a hit
  const auto st = cache.stats();
  EXPECT_EQ(st.misses, 6u);
  EXPECT_EQ(st.hits, 2u);  // v0 again right after the first read, and v5
  EXPECT_EQ(st.evictions, 4u);
  EXPECT_LE(st.bytes, 2 * entry + 300);
  // What a reader holds outlives its eviction.
  EXPECT_EQ((*first)->view(0)[0], recs[0].values[0]);
  auto missing = cache.Get("s", "nope");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(missing.message(), "s_nope")) << missing.message();
}

// One small world with features, shared by the tests below.
class ImageWorld : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    ASSERT_TRUE(testing::WriteGeneratedWorld(dir_->file("world")).ok());
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string World() { return dir_->file("world"); }
  static std::string Features() { return dir_->file("world") + "/features/views.h5"; }
  static Result<Dataset> Load(const std::string& features,
                              const std::vector<std::string>& splits = {"train"}) {
    DatasetSpec spec = WorldSpec(World(), Task::kR2R, splits);
    spec.features = features;
    return LoadDataset(spec);
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ImageWorld::dir_ = nullptr;

TEST_F(ImageWorld, TheWorldsFeaturesCoverEveryViewpointAndAreDeterministic) {
  auto ds = Load(Features(), {"train", "val_unseen"});
  ASSERT_TRUE(ds.ok()) << ds.message();
  ASSERT_NE(ds->features_or_null(), nullptr);
  EXPECT_EQ(ds->features->dim(), world::WorldOptions{}.feature_dim);
  size_t viewpoints = 0;
  for (const auto& scan : ds->graphs.scans()) viewpoints += ds->graphs.find(scan)->size();
  EXPECT_EQ(ds->features->file().size(), viewpoints);
  // Same seed, same values; and the camera knob changes unseen houses only.
  auto opts = testing::MakeWorldOptions();
  auto w = world::GenerateWorld(opts);
  ASSERT_TRUE(w.ok());
  world::ViewFeatureSynth synth(opts, opts.feature_dim);
  auto no_camera = opts;
  no_camera.shift.camera = false;
  world::ViewFeatureSynth synth_off(no_camera, opts.feature_dim);
  int unseen_changed = 0, seen_changed = 0;
  for (const auto& g : w->houses) {
    const auto a = synth.ForHouse(g), b = synth.ForHouse(g), c = synth_off.ForHouse(g);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].values, b[i].values);
    (g.unseen ? unseen_changed : seen_changed) += a.front().values != c.front().values ? 1 : 0;
    std::vector<float> file_values;
    ASSERT_TRUE(ds->features->file().Read(a.front().scan, a.front().viewpoint, &file_values).ok());
    EXPECT_EQ(file_values, a.front().values) << "the file holds what the synthesiser makes";
  }
  EXPECT_EQ(seen_changed, 0);
  EXPECT_EQ(unseen_changed, opts.unseen_houses);
}

TEST_F(ImageWorld, CandidateRowsHoldTheFacingViewAndThePanoramaSummary) {
  auto ds = Load(Features());
  ASSERT_TRUE(ds.ok()) << ds.message();
  const ViewFeatureCache* images = ds->features_or_null();
  const int d = images->dim();
  const ObservationEncoder objects(ds->objects_or_null(), 8);
  const ObservationEncoder image(ds->objects_or_null(), 8, CandidateInput::kImage, images);
  const ObservationEncoder both(ds->objects_or_null(), 8, CandidateInput::kImageAndObjects, images);
  EXPECT_EQ(objects.feature_dim(), 8 + 7);
  EXPECT_EQ(image.feature_dim(), d + 7);
  EXPECT_EQ(both.feature_dim(), 8 + d + 7);
  const NavGraph& g = *ds->graphs.find(ds->graphs.scans().front());
  int checked = 0;
  for (int vp = 0; vp < g.size() && checked < 5; ++vp) {
    if (g.neighbors(vp).empty()) continue;
    auto o = objects.Encode(g, vp, 0.3);
    auto i = image.Encode(g, vp, 0.3);
    auto b = both.Encode(g, vp, 0.3);
    ASSERT_TRUE(o.ok() && i.ok() && b.ok());
    std::vector<float> raw;
    ASSERT_TRUE(images->file().Read(g.scan(), g.id(vp), &raw).ok());
    const int k = static_cast<int>(g.neighbors(vp).size()) + 1;
    ASSERT_EQ(i->features.rows(), k);
    for (int j = 0; j + 1 < k; ++j) {
      const int nb = g.neighbors(vp)[j];
      const int view =
          ViewIndex(HeadingTo(g.position(vp), g.position(nb)), ElevationTo(g.position(vp), g.position(nb)));
      for (int c = 0; c < d; ++c) {
        EXPECT_EQ(i->features(j, c), raw[view * d + c]);
        EXPECT_EQ(b->features(j, 8 + c), raw[view * d + c]);
      }
      // Geometry is the same whatever the input; the object part of `both` is the object bag.
      for (int c = 1; c < 7; ++c) EXPECT_EQ(i->features(j, d + c), o->features(j, 8 + c));
      for (int c = 0; c < 8 + 7; ++c) EXPECT_EQ(b->features(j, c < 8 ? c : d + c), o->features(j, c));
    }
    for (int c = 0; c < d; ++c) {
      double mean = 0;
      for (int v = 0; v < ViewFeatures::kViews; ++v) mean += raw[v * d + c];
      EXPECT_NEAR(i->features(k - 1, c), mean / ViewFeatures::kViews, 1e-4);
    }
    EXPECT_EQ(i->features(k - 1, d + 6), 1.0f);  // STOP flag
    EXPECT_EQ(i->features(k - 1, d), 0.0f);      // no object count without objects
    ++checked;
  }
  EXPECT_EQ(checked, 5);
}

TEST_F(ImageWorld, TheCheckpointRecordsItsInputAndRefusesAnother) {
  auto with = Load(Features());
  auto without = Load("");
  ASSERT_TRUE(with.ok() && without.ok());
  const Tokenizer tok = testing::TokenizerOf(*with->split("train"));
  const ObservationEncoder image(with->objects_or_null(), testing::kVisualDim, CandidateInput::kImage,
                                 with->features_or_null());
  const model::Policy<float> policy(testing::MakePolicyConfig({}, tok, image));
  CheckpointMeta meta;
  meta.input = CandidateInput::kImage;
  meta.image_dim = image.image_dim();
  testing::TempDir dir;
  ASSERT_TRUE(SaveCheckpoint(dir.file("image.ckpt"), policy, tok, meta).ok());
  auto loaded = LoadCheckpoint(dir.file("image.ckpt"));
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(loaded->meta.input, CandidateInput::kImage);
  EXPECT_EQ(loaded->meta.image_dim, image.image_dim());
  EXPECT_TRUE(app::MakeEncoder(*with, *loaded, "image.ckpt").ok());
  auto no_file = app::MakeEncoder(*without, *loaded, "image.ckpt");
  EXPECT_TRUE(Contains(no_file.message(), "image.ckpt was trained on image features")) << no_file.message();
  EXPECT_TRUE(Contains(no_file.message(), "--features FILE")) << no_file.message();
  // Another D: a TSV of the same viewpoints, 16 wide.
  {
    std::vector<ViewFeatureRecord> recs;
    for (const auto& scan : with->graphs.scans()) {
      const NavGraph* g = with->graphs.find(scan);
      for (int v = 0; v < g->size(); ++v) recs.push_back({scan, g->id(v), Values(16, 0)});
    }
    ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("d16.tsv"), recs, 16).ok());
  }
  auto d16 = Load(dir.file("d16.tsv"));
  ASSERT_TRUE(d16.ok()) << d16.message();
  auto wrong_d = app::MakeEncoder(*d16, *loaded, "image.ckpt");
  EXPECT_TRUE(Contains(wrong_d.message(), "D = " + std::to_string(image.image_dim()))) << wrong_d.message();
  EXPECT_TRUE(Contains(wrong_d.message(), "has D = 16")) << wrong_d.message();
  // An object-bag checkpoint is refused the feature file rather than silently ignoring it.
  testing::WriteCheckpoint(*without, dir.file("objects.ckpt"));
  auto objects = LoadCheckpoint(dir.file("objects.ckpt"));
  ASSERT_TRUE(objects.ok());
  EXPECT_EQ(objects->meta.input, CandidateInput::kObjects);
  auto refused = app::MakeEncoder(*with, *objects, "objects.ckpt");
  EXPECT_TRUE(Contains(refused.message(), "objects.ckpt was trained on object bags")) << refused.message();
  EXPECT_TRUE(app::MakeEncoder(*without, *objects, "objects.ckpt").ok());
  // A meta that contradicts the policy's width is refused when saving.
  meta.image_dim = image.image_dim() + 1;
  auto bad = SaveCheckpoint(dir.file("bad.ckpt"), policy, tok, meta);
  EXPECT_TRUE(Contains(bad.message(), "candidate_dim")) << bad.message();
}

TEST_F(ImageWorld, AFeatureFileMissingAViewpointIsRefusedNamingIt) {
  auto ds = Load("");
  ASSERT_TRUE(ds.ok());
  std::vector<ViewFeatureRecord> recs;
  std::string dropped;
  for (const auto& scan : ds->graphs.scans()) {
    const NavGraph* g = ds->graphs.find(scan);
    for (int v = 0; v < g->size(); ++v) {
      if (dropped.empty() && v == 3) {
        dropped = ViewFeatures::Key(scan, g->id(v));
        continue;
      }
      recs.push_back({scan, g->id(v), Values(4, 0)});
    }
  }
  testing::TempDir dir;
  ASSERT_TRUE(WriteViewFeaturesHdf5(dir.file("short.h5"), recs, 4).ok());
  auto refused = Load(dir.file("short.h5"));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(refused.message(), "no features for viewpoint " + dropped)) << refused.message();
  EXPECT_TRUE(Contains(refused.message(), "(1 of")) << refused.message();
  EXPECT_TRUE(Contains(Load(dir.file("absent.h5")).message(), "absent.h5"));
}

// A record that turns out unreadable while the agent runs (here a NaN, found when first read) is an
// error naming the key for that episode — not a crash, and not features made up.
TEST_F(ImageWorld, AnUnreadableRecordMidRunIsAnErrorForThatEpisode) {
  auto base = Load("", {"val_unseen"});
  ASSERT_TRUE(base.ok());
  const EpisodeSet& split = *base->split("val_unseen");
  const Episode& ep = split.episodes.front();
  std::vector<ViewFeatureRecord> recs;
  for (const auto& scan : base->graphs.scans()) {
    const NavGraph* g = base->graphs.find(scan);
    for (int v = 0; v < g->size(); ++v) {
      auto values = Values(4, 1);
      if (scan == ep.scan && g->id(v) == ep.path.front()) values[5] = std::numeric_limits<float>::infinity();
      recs.push_back({scan, g->id(v), values});
    }
  }
  testing::TempDir dir;
  ASSERT_TRUE(WriteViewFeaturesTsv(dir.file("inf.tsv"), recs, 4).ok());
  auto ds = Load(dir.file("inf.tsv"), {"val_unseen"});
  ASSERT_TRUE(ds.ok()) << ds.message();
  const Tokenizer tok = testing::TokenizerOf(split, 1);
  const ObservationEncoder enc(nullptr, 8, CandidateInput::kImage, ds->features_or_null());
  const model::Policy<float> policy(testing::MakePolicyConfig(testing::kTinyPolicy, tok, enc));
  AgentCore agent(policy, NavContext{&enc, &tok}, &ds->graphs, 10);
  auto traj = agent.Navigate(ep);
  ASSERT_FALSE(traj.ok());
  EXPECT_EQ(traj.status().code(), StatusCode::kCorruption);
  EXPECT_TRUE(Contains(traj.message(), "episode " + ep.instr_id)) << traj.message();
  EXPECT_TRUE(Contains(traj.message(), ep.scan + "_" + ep.path.front() + ": view 1, value 1 is not finite"))
      << traj.message();
  // Episodes that do not meet the record run.
  int navigated = 0;
  for (const auto& other : split.episodes)
    if (other.scan != ep.scan && agent.Navigate(other).ok()) ++navigated;
  EXPECT_GT(navigated, 0);
}

// Imitation learning works through the image input alone: the loss falls on the world's features.
TEST_F(ImageWorld, PretrainingOnImageFeaturesLowersTheLoss) {
  auto ds = Load(Features(), {"train"});
  ASSERT_TRUE(ds.ok()) << ds.message();
  const Tokenizer tok = testing::TokenizerOf(*ds->split("train"));
  const ObservationEncoder enc(nullptr, 8, CandidateInput::kImage, ds->features_or_null());
  model::Policy<float> policy(testing::MakePolicyConfig(testing::kTinyPolicy, tok, enc));
  PretrainOptions po;
  po.threads = 2;
  po.batch_size = 4;
  po.lr = 3e-3;
  po.teacher_prob_start = po.teacher_prob_end = 1.0;  // the same teacher paths every epoch
  const int epochs = 20;
  Pretrainer t(&policy, NavContext{&enc, &tok}, &ds->graphs, ds->split("train"), nullptr, po, epochs);
  std::vector<double> losses;
  for (int e = 0; e < epochs; ++e) {
    auto st = t.RunEpoch(e);
    ASSERT_TRUE(st.ok()) << st.message();
    losses.push_back(st->loss);
    if (e == epochs - 1) std::printf("imitation loss %.3f -> %.3f\n", losses.front(), losses.back());
  }
  EXPECT_LT(losses.back(), 0.6 * losses.front()) << losses.front() << " → " << losses.back();
}

}  // namespace
}  // namespace atena
