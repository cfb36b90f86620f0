// The synthetic world generator: determinism, validity of every written file as the project's
// own loaders read it, coverage (room types, categories, spacing) and the shift knobs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "common/core/json_file.h"
#include "common/data/episodes.h"
#include "common/data/objects.h"
#include "common/graph/graph_set.h"
#include "common/graph/nav_graph.h"
#include "common/world/dataset_writer.h"
#include "common/world/lexicon.h"
#include "common/world/object_catalog.h"
#include "common/world/path_description.h"
#include "common/world/random.h"
#include "common/world/room_catalog.h"
#include "common/world/world_generator.h"
#include "common/world/world_stats.h"

namespace atena::world {
namespace {

namespace fs = std::filesystem;

WorldOptions SmallOptions(uint64_t seed = 7) {
  WorldOptions o;
  o.seed = seed;
  o.train_houses = 8;
  o.unseen_houses = 3;
  o.r2r = {8, 3, 8};
  o.reverie = {6, 3, 6};
  return o;
}

fs::path TempDir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("atena_world_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Relative path → contents of every file under `root`.
std::map<std::string, std::string> Tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) out[fs::relative(e.path(), root).string()] = Slurp(e.path());
  return out;
}

World Generate(const WorldOptions& o) {
  auto w = GenerateWorld(o);
  EXPECT_TRUE(w.ok()) << w.message();
  return std::move(w).value();
}

bool IsHex32(const std::string& s) {
  return s.size() == 32 && s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

// One small world written once and read back through the project's loaders.
class WrittenWorldTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(TempDir("written"));
    world_ = new World(Generate(SmallOptions()));
    const Status st = WriteWorld(*world_, dir_->string(), false);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete world_;
  }
  static std::string Path(const std::string& rel) { return (*dir_ / rel).string(); }
  static fs::path* dir_;
  static World* world_;
};
fs::path* WrittenWorldTest::dir_ = nullptr;
World* WrittenWorldTest::world_ = nullptr;

TEST(WorldDeterminismTest, SameSeedGivesByteIdenticalFilesOtherSeedDiffers) {
  const fs::path a = TempDir("det_a"), b = TempDir("det_b"), c = TempDir("det_c");
  ASSERT_TRUE(WriteWorld(Generate(SmallOptions(11)), a.string(), false).ok());
  // A different thread count must not change a byte.
  auto again = GenerateWorld(SmallOptions(11), /*threads=*/1);
  ASSERT_TRUE(again.ok());
  ASSERT_TRUE(WriteWorld(*again, b.string(), false).ok());
  ASSERT_TRUE(WriteWorld(Generate(SmallOptions(12)), c.string(), false).ok());
  const auto ta = Tree(a), tb = Tree(b), tc = Tree(c);
  EXPECT_GT(ta.size(), 100u);
  EXPECT_TRUE(ta == tb) << "same seed produced different files";
  EXPECT_NE(Slurp(a / "R2R_train.json"), Slurp(c / "R2R_train.json"));
  EXPECT_NE(Slurp(a / "connectivity" / "scans.txt"), Slurp(c / "connectivity" / "scans.txt"));
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST_F(WrittenWorldTest, ScanIdsAndImageIdsHaveTheRealShape) {
  auto scans = ReadScanList(Path("connectivity/scans.txt"));
  ASSERT_TRUE(scans.ok()) << scans.message();
  EXPECT_EQ(scans->size(), 11u);
  for (const auto& s : *scans) {
    EXPECT_EQ(s.size(), 11u) << s;
    EXPECT_EQ(s.rfind("syn", 0), 0u) << s;
  }
  for (const auto& g : world_->houses)
    for (const auto& v : g.house.vps) EXPECT_TRUE(IsHex32(v.image_id)) << v.image_id;
}

TEST_F(WrittenWorldTest, ConnectivityLoadsConnectedWithTwoMetreSpacing) {
  auto scans = ReadScanList(Path("connectivity/scans.txt"));
  ASSERT_TRUE(scans.ok());
  double total = 0.0;
  int64_t edges = 0;
  for (const auto& scan : *scans) {
    auto g = LoadConnectivityFile(Path("connectivity/" + scan + "_connectivity.json"), scan);
    ASSERT_TRUE(g.ok()) << g.message();
    EXPECT_GE(g->size(), 10);
    EXPECT_LE(g->size(), 300);
    for (int v = 1; v < g->size(); ++v) ASSERT_NE(g->distance(0, v), kUnreachable) << scan << " disconnected";
    for (int a = 0; a < g->size(); ++a) {
      for (int b : g->neighbors(a)) {
        if (b < a) continue;
        total += g->euclidean(a, b);
        ++edges;
      }
    }
  }
  ASSERT_GT(edges, 0);
  const double mean = total / static_cast<double>(edges);
  EXPECT_GT(mean, 1.5);
  EXPECT_LT(mean, 2.5);
}

TEST_F(WrittenWorldTest, R2RPathsAreWalkableShortestAndMeasured) {
  auto graphs = GraphSet::LoadDir(Path("connectivity"));
  ASSERT_TRUE(graphs.ok()) << graphs.message();
  int turns = 0, total = 0;
  for (const char* split : kSplitNames) {
    auto eps = LoadEpisodes(Path(std::string("R2R_") + split + ".json"), Task::kR2R);
    ASSERT_TRUE(eps.ok()) << eps.message();
    ASSERT_FALSE(eps->paths.empty()) << split;
    for (const PathEntry& p : eps->paths) {
      const NavGraph* g = graphs->find(p.scan);
      ASSERT_NE(g, nullptr) << p.scan;
      const int hops = static_cast<int>(p.path.size()) - 1;
      EXPECT_GE(hops, 4);
      EXPECT_LE(hops, 7);
      double length = 0.0;
      for (size_t i = 0; i + 1 < p.path.size(); ++i) {
        const int a = g->index_of(p.path[i]), b = g->index_of(p.path[i + 1]);
        ASSERT_GE(a, 0);
        ASSERT_GE(b, 0);
        ASSERT_TRUE(g->adjacent(a, b)) << "path " << p.path_id << " step " << i;
        length += g->euclidean(a, b);
      }
      EXPECT_NEAR(p.distance, length, 0.01) << "path " << p.path_id;
      EXPECT_NEAR(g->distance(g->index_of(p.path.front()), g->index_of(p.path.back())), length, 1e-6);
      EXPECT_GE(p.heading, 0.0);
      EXPECT_LT(p.heading, 2 * 3.14159265358979);
      ASSERT_EQ(p.instructions.size(), 3u);
      for (const std::string& text : p.instructions) {
        EXPECT_EQ(text.back(), '.');
        ++total;
        turns += text.find("left") != std::string::npos || text.find("right") != std::string::npos;
      }
    }
  }
  // Directions carry most of what a follower needs.
  EXPECT_GT(turns, total / 2);
}

TEST_F(WrittenWorldTest, ReverieTargetsAreVisibleFromTheirGoals) {
  auto objects = ObjectIndex::Load(Path("BBox"));
  ASSERT_TRUE(objects.ok()) << objects.message();
  auto graphs = GraphSet::LoadDir(Path("connectivity"));
  ASSERT_TRUE(graphs.ok());
  size_t included = 0;
  for (const auto& scan : graphs->scans()) included += static_cast<size_t>(graphs->find(scan)->size());
  EXPECT_EQ(objects->num_viewpoints(), included) << "one BBox file per included viewpoint";
  for (const char* split : kSplitNames) {
    auto eps = LoadEpisodes(Path(std::string("REVERIE_") + split + ".json"), Task::kReverie);
    ASSERT_TRUE(eps.ok()) << eps.message();
    ASSERT_FALSE(eps->paths.empty()) << split;
    for (const PathEntry& p : eps->paths) {
      EXPECT_EQ(p.id, std::to_string(p.path_id) + "_" + std::to_string(p.obj_id));
      const NavGraph* g = graphs->find(p.scan);
      ASSERT_NE(g, nullptr);
      for (size_t i = 0; i + 1 < p.path.size(); ++i)
        ASSERT_TRUE(g->adjacent(g->index_of(p.path[i]), g->index_of(p.path[i + 1])));
      const auto& goals = objects->goal_viewpoints(p.scan, p.obj_id);
      EXPECT_TRUE(std::find(goals.begin(), goals.end(), p.path.back()) != goals.end())
          << "REVERIE " << p.id << ": target not visible from the goal";
    }
  }
}

TEST_F(WrittenWorldTest, BoxesAreInsideTheImageAndMatchTheirViews) {
  auto objects = ObjectIndex::Load(Path("BBox"));
  ASSERT_TRUE(objects.ok());
  std::set<std::string> names;
  for (const auto& g : world_->houses) {
    for (const auto& v : g.house.vps) {
      if (!v.included) continue;
      for (const ObjectView& o : objects->objects_at(g.house.scan, v.image_id)) {
        names.insert(o.name);
        ASSERT_EQ(o.visible_pos.size(), o.bbox2d.size());
        for (size_t i = 0; i < o.visible_pos.size(); ++i) {
          EXPECT_GE(o.visible_pos[i], 0);
          EXPECT_LT(o.visible_pos[i], 36);
          if (i > 0) {
            EXPECT_LT(o.visible_pos[i - 1], o.visible_pos[i]);
          }
          const auto& b = o.bbox2d[i];
          EXPECT_GE(b[0], 0);
          EXPECT_GE(b[1], 0);
          EXPECT_LE(b[0] + b[2], 640);
          EXPECT_LE(b[1] + b[3], 480);
        }
      }
    }
  }
  EXPECT_GE(names.size(), 60u);
}

TEST_F(WrittenWorldTest, RefusesToOverwriteUnlessAsked) {
  const Status refused = WriteWorld(*world_, dir_->string(), false);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("--overwrite"), std::string::npos) << refused.message();
  const Status replaced = WriteWorld(*world_, dir_->string(), true);
  EXPECT_TRUE(replaced.ok()) << replaced.message();
}

TEST(WorldCoverageTest, ManyRoomTypesAndCategoriesInSensiblePlaces) {
  WorldOptions o = SmallOptions(3);
  o.train_houses = 20;
  const World w = Generate(o);
  const WorldStats s = ComputeStats(w);
  EXPECT_GE(s.train_houses.room_types.size(), 12u);
  EXPECT_GE(s.train_houses.categories.size(), 60u);
  EXPECT_EQ(s.train_houses.atypical_objects, 0);
  // Every kitchen has a fridge and every bathroom a toilet in train houses (signatures), and
  // houses have 1–3 floors.
  for (const GeneratedHouse& g : w.houses) {
    if (g.unseen) continue;
    EXPECT_GE(g.house.num_levels, 1);
    EXPECT_LE(g.house.num_levels, 3);
    for (size_t r = 0; r < g.house.rooms.size(); ++r) {
      const RoomType t = g.house.rooms[r].type;
      if (t != RoomType::kKitchen && t != RoomType::kBathroom) continue;
      const int want = CategoryIndex(t == RoomType::kKitchen ? "refrigerator" : "toilet");
      bool found = false;
      for (const HouseObject& obj : g.house.objects)
        found |= obj.room == static_cast<int>(r) && obj.category == want;
      EXPECT_TRUE(found) << g.house.scan << " room " << r;
    }
  }
}

TEST(WorldShiftTest, SeverityZeroMatchesTrainAndFiveShiftsEveryKnob) {
  WorldOptions o = SmallOptions(5);
  o.unseen_houses = 4;
  o.shift.severity = 0;
  const WorldStats s0 = ComputeStats(Generate(o));
  o.shift.severity = 5;
  const WorldStats s5 = ComputeStats(Generate(o));
  // (b) synonyms
  EXPECT_EQ(s0.splits.at("val_unseen").unseen_synonym_rate, 0.0);
  EXPECT_GT(s5.splits.at("val_unseen").unseen_synonym_rate, 0.6);
  EXPECT_EQ(s5.splits.at("val_seen").unseen_synonym_rate, 0.0);
  EXPECT_EQ(s5.splits.at("train").unseen_synonym_rate, 0.0);
  EXPECT_GT(s5.splits.at("val_unseen").unseen_word_rate, s0.splits.at("val_unseen").unseen_word_rate + 0.3);
  // (a) co-occurrence
  EXPECT_EQ(s0.unseen_houses.atypical_objects, 0);
  EXPECT_GT(s5.unseen_houses.atypical_objects, s5.unseen_houses.objects / 5);
  // (c) layout
  const double vp0 = double(s0.unseen_houses.viewpoints) / s0.unseen_houses.houses;
  const double vp5 = double(s5.unseen_houses.viewpoints) / s5.unseen_houses.houses;
  EXPECT_GT(vp5, 1.3 * vp0);
  // (d) detector
  EXPECT_EQ(s0.unseen_houses.annotation_records, s0.unseen_houses.exact_records);
  EXPECT_EQ(s0.unseen_houses.mislabelled_records + s0.unseen_houses.hallucinated_records, 0);
  EXPECT_GT(s5.unseen_houses.mislabelled_records, 0);
  EXPECT_GT(s5.unseen_houses.hallucinated_records, 0);
  EXPECT_LT(s5.unseen_houses.annotation_records - s5.unseen_houses.hallucinated_records,
            s5.unseen_houses.exact_records);
}

TEST(WorldShiftTest, KnobsCanBeSwitchedOffOneByOne) {
  WorldOptions o = SmallOptions(5);
  o.shift.severity = 5;
  ASSERT_TRUE(ParseShiftKnobs("synonyms", &o.shift).ok());
  const WorldStats s = ComputeStats(Generate(o));
  EXPECT_GT(s.splits.at("val_unseen").unseen_synonym_rate, 0.6);
  EXPECT_EQ(s.unseen_houses.atypical_objects, 0);
  EXPECT_EQ(s.unseen_houses.mislabelled_records + s.unseen_houses.hallucinated_records, 0);
  EXPECT_FALSE(ParseShiftKnobs("synonyms,colour", &o.shift).ok());
}

// Every unseen-only phrasing must hold a word no train instruction can contain; otherwise the
// synonym shift would not be unseen.
TEST(LexiconTest, UnseenPhrasingsHoldAWordTrainNeverUses) {
  std::set<std::string> train_vocab;
  const World w = Generate(SmallOptions(9));
  for (const char* split : {"train", "val_seen"}) {
    for (const auto* files : {&w.r2r, &w.reverie})
      for (const PathEntry& p : files->at(split))
        for (const auto& text : p.instructions)
          for (auto& t : Tokenize(text)) train_vocab.insert(t);
  }
  std::vector<const Phrase*> phrases;
  for (const auto& r : RoomTypes()) phrases.push_back(&r.words);
  for (const auto& c : ObjectCategories()) phrases.push_back(&c.words);
  for (int v = 0; v <= static_cast<int>(VerbSlot::kFind); ++v)
    phrases.push_back(&Verb(static_cast<VerbSlot>(v)));
  for (const auto& k : ActionKeys()) phrases.push_back(&Action(k));
  std::set<std::string> seen_words;
  for (const Phrase* p : phrases)
    for (const auto& s : p->seen)
      for (auto& t : Tokenize(s)) seen_words.insert(t);
  for (const Phrase* p : phrases) {
    for (const auto& s : p->unseen) {
      bool novel = false;
      for (const auto& t : Tokenize(s)) novel |= !train_vocab.count(t) && !seen_words.count(t);
      EXPECT_TRUE(novel) << "unseen phrasing '" << s << "' only uses train words";
    }
  }
}

TEST(GeometryTest, TurnsFollowTheClockwiseHeadingConvention) {
  EXPECT_EQ(ClassifyTurn(0.1), Turn::kStraight);
  EXPECT_EQ(ClassifyTurn(1.5), Turn::kRight);
  EXPECT_EQ(ClassifyTurn(-1.5), Turn::kLeft);
  EXPECT_EQ(ClassifyTurn(3.0), Turn::kAround);
}

TEST(RandomTest, DrawsAreFixedForASeed) {
  Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) {
    const int x = a.UniformInt(-3, 9);
    EXPECT_EQ(x, b.UniformInt(-3, 9));
    EXPECT_GE(x, -3);
    EXPECT_LE(x, 9);
  }
  // mt19937_64 is specified bit for bit: the standard fixes its 10000th output for seed 5489.
  Rng c(5489);
  for (int i = 0; i < 9999; ++i) c.Next();
  EXPECT_EQ(c.Next(), 9981545732273789042ULL);
  EXPECT_NE(MixSeed(1, "a"), MixSeed(1, "b"));
}

TEST(WorldOptionsTest, RejectsOutOfRangeValues) {
  WorldOptions o;
  EXPECT_TRUE(Validate(o).ok());
  o.shift.severity = 6;
  EXPECT_NE(Validate(o).message().find("--shift-severity"), std::string::npos);
  o = WorldOptions();
  o.train_houses = 0;
  EXPECT_NE(Validate(o).message().find("--train-houses"), std::string::npos);
  o = WorldOptions();
  o.reverie.val_unseen = 0;
  EXPECT_FALSE(Validate(o).ok());
  EXPECT_FALSE(GenerateWorld(o).ok());
}

TEST(WorldWriterTest, UncreatableDirectoryIsAnError) {
  const fs::path file = TempDir("blocker");
  std::ofstream(file.string()) << "x";
  WorldOptions o = SmallOptions();
  o.train_houses = 1;
  o.unseen_houses = 1;
  const Status st = WriteWorld(Generate(o), (file / "sub").string(), false);
  EXPECT_FALSE(st.ok());
  fs::remove_all(file);
}

std::string Tool() { return std::string(ATENA_BIN_DIR) + "/atena-world"; }

int RunTool(const std::string& args) {
  const int rc = std::system((Tool() + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(WorldCliTest, ExitCodes) {
  if (!fs::exists(Tool())) GTEST_SKIP() << Tool() << " not built";
  const fs::path dir = TempDir("cli");
  EXPECT_EQ(RunTool("--out " + dir.string() + " --shift-severity 7"), 2);
  EXPECT_EQ(RunTool("--out " + dir.string() + " --train-houses 0"), 2);
  EXPECT_EQ(RunTool("--out " + dir.string() + " --shifts bogus"), 2);
  EXPECT_EQ(RunTool("--seed 3"), 2);  // --out is required
  const std::string small =
      " --train-houses 2 --unseen-houses 1 --r2r-train 2 --r2r-val-seen 1 --r2r-val-unseen 2"
      " --reverie-train 2 --reverie-val-seen 1 --reverie-val-unseen 2 --quiet";
  EXPECT_EQ(RunTool("--out " + dir.string() + small), 0);
  EXPECT_TRUE(fs::exists(dir / "R2R_val_unseen.json"));
  EXPECT_EQ(RunTool("--out " + dir.string() + small), 1) << "existing dataset without --overwrite";
  EXPECT_EQ(RunTool("--out " + dir.string() + small + " --overwrite"), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace atena::world
