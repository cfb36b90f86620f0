// Weights as parts: a set split by the writer's plan comes back bit-identical from the parts in
// any order; a tensor larger than a part is sliced by rows; every set is exactly as many parts as
// the history keeps; parts of an older set are ignored and a newer set replaces an unfinished one;
// malformed parts and sets (overlapping or missing rows, bad counts, a lying total_rows, a wrong
// checksum) are refused with a reason, never crash and never allocate what they claim.
#include "common/dds/weights_parts.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <random>

namespace atena::dds {
namespace {

WeightsMsg Make(std::vector<std::pair<int, int>> shapes, uint64_t version = 3, uint64_t epoch = 7) {
  WeightsMsg m;
  m.model_id = "shared";
  m.learner_id = "learner";
  m.epoch = epoch;
  m.weights.version = version;
  std::mt19937 rng(static_cast<uint32_t>(version * 31 + epoch));
  std::uniform_real_distribution<float> u(-1, 1);
  for (size_t i = 0; i < shapes.size(); ++i) {
    m.weights.names.push_back("t" + std::to_string(i));
    model::Mat<float> v(shapes[i].first, shapes[i].second);
    for (int k = 0; k < v.size(); ++k) v.data()[k] = u(rng);
    m.weights.values.push_back(std::move(v));
  }
  m.checksum = WeightsChecksum(m.weights);
  return m;
}

std::vector<wire::Weights> Parts(const WeightsMsg& m, const WeightsPlan& plan) {
  std::vector<wire::Weights> out(plan.size());
  for (uint32_t p = 0; p < plan.size(); ++p) WeightsPartToWire(m, plan, p, &out[p]);
  return out;
}

void ExpectSame(const WeightsMsg& a, const WeightsMsg& b) {
  EXPECT_EQ(a.model_id, b.model_id);
  EXPECT_EQ(a.learner_id, b.learner_id);
  EXPECT_EQ(a.epoch, b.epoch);
  EXPECT_EQ(a.weights.version, b.weights.version);
  EXPECT_EQ(a.checksum, b.checksum);
  ASSERT_EQ(a.weights.names, b.weights.names);
  for (size_t i = 0; i < a.weights.values.size(); ++i)
    EXPECT_EQ(a.weights.values[i], b.weights.values[i]) << i;
}

TEST(WeightsParts, ASetSplitIntoPartsComesBackIdenticalInAnyOrder) {
  // t1 (300×100 = 30,000 values) is larger than the 8,192-value budget: sliced by rows.
  const WeightsMsg m = Make({{4, 5}, {300, 100}, {0, 16}, {1, 1}, {70, 64}});
  const WeightsPlan plan = PlanWeightsParts(m.weights, 8192);
  ASSERT_GE(plan.size(), 5u);
  auto parts = Parts(m, plan);
  for (const auto& p : parts) {
    size_t values = 0;
    for (const auto& t : p.tensors()) values += t.values().size();
    EXPECT_LE(values, 8192u);
  }
  std::mt19937 rng(5);
  for (int round = 0; round < 5; ++round) {
    std::shuffle(parts.begin(), parts.end(), rng);
    WeightsAssembler a;
    for (size_t i = 0; i + 1 < parts.size(); ++i) EXPECT_FALSE(a.Add(parts[i]).has_value()) << i;
    auto whole = a.Add(parts.back());
    ASSERT_TRUE(whole.has_value());
    ASSERT_TRUE(whole->ok()) << whole->message();
    ExpectSame(**whole, m);
  }
}

TEST(WeightsParts, TheWritersPlanNeverExceedsTheHistoryDepth) {
  // ~1.8 MB, the deployed policy's size: 256 KiB parts.
  const WeightsMsg deployed = Make({{2000, 128}, {128, 512}, {512, 128}, {64, 64}});
  const WeightsPlan a = PlanWeightsParts(deployed.weights);
  EXPECT_EQ(a.size(), kWeightsPartsPerSet);
  for (const auto& part : a) {
    size_t values = 0;
    for (const auto& sl : part)
      values += sl.rows * static_cast<size_t>(deployed.weights.values[sl.tensor].cols());
    EXPECT_LE(values * sizeof(float), 256u * 1224u) << "a part of more than 256 fragments of 1224 bytes";
  }
  // 16× larger: the parts grow instead of the count.
  const WeightsMsg huge = Make({{32000, 128}, {100, 7}});
  const WeightsPlan b = PlanWeightsParts(huge.weights);
  EXPECT_EQ(b.size(), kWeightsPartsPerSet);
  WeightsAssembler as;
  std::optional<Result<WeightsMsg>> whole;
  for (const auto& p : Parts(huge, b)) whole = as.Add(p);
  ASSERT_TRUE(whole && whole->ok());
  ExpectSame(**whole, huge);
  // An empty update, and one smaller than a part, are a whole set too (the history holds one).
  for (const WeightsMsg& small : {Make({}), Make({{3, 4}})}) {
    const WeightsPlan plan = PlanWeightsParts(small.weights);
    ASSERT_EQ(plan.size(), kWeightsPartsPerSet);
    WeightsAssembler ae;
    std::optional<Result<WeightsMsg>> e;
    for (const auto& p : Parts(small, plan)) e = ae.Add(p);
    ASSERT_TRUE(e && e->ok());
    ExpectSame(**e, small);
  }
}

TEST(WeightsParts, InterleavedSetsOfOneModelAreAssembledApart) {
  const WeightsMsg v3 = Make({{100, 100}}, 3), v4 = Make({{100, 100}}, 4);
  const WeightsPlan plan = PlanWeightsParts(v3.weights, 3000);
  const auto p3 = Parts(v3, plan), p4 = Parts(v4, plan);
  ASSERT_GE(p3.size(), 3u);
  WeightsAssembler a;
  EXPECT_FALSE(a.Add(p3[0]).has_value());
  EXPECT_FALSE(a.Add(p4[0]).has_value());  // v4 starts: v3 keeps its part
  // A peer's set of one part under the same model id, sent in between: a set of its own, handed
  // out (the receiver judges it), and nothing of the others is lost.
  const WeightsMsg intruder = Make({{2, 2}}, 1000000000, 1ull << 62);
  auto lone = a.Add(Parts(intruder, PlanWeightsParts(intruder.weights, 1 << 20))[0]);
  ASSERT_TRUE(lone && lone->ok());
  EXPECT_EQ((*lone)->weights.version, 1000000000u);
  std::optional<Result<WeightsMsg>> whole3;
  for (size_t i = 1; i < p3.size(); ++i) whole3 = a.Add(p3[i]);
  ASSERT_TRUE(whole3 && whole3->ok()) << "v3 lost its parts to v4's";
  ExpectSame(**whole3, v3);
  std::optional<Result<WeightsMsg>> whole4;
  for (size_t i = 1; i < p4.size(); ++i) whole4 = a.Add(p4[i]);
  ASSERT_TRUE(whole4 && whole4->ok());
  ExpectSame(**whole4, v4);
  EXPECT_EQ(a.sets(), 0u);
  EXPECT_EQ(a.held_bytes(), 0u);
  // A restarted learner's set (new epoch), and the same set published again (a lagging agent):
  // each handed out.
  const WeightsMsg restarted = Make({{100, 100}}, 1, 8);
  for (int round = 0; round < 2; ++round) {
    std::optional<Result<WeightsMsg>> r;
    for (const auto& p : Parts(restarted, plan)) r = a.Add(p);
    ASSERT_TRUE(r && r->ok()) << round;
    EXPECT_EQ((*r)->epoch, 8u);
  }
}

TEST(WeightsParts, UnfinishedSetsPerModelAreBoundedAndTheOneInProgressSurvives) {
  const WeightsMsg genuine = Make({{100, 100}}, 5);
  const WeightsPlan plan = PlanWeightsParts(genuine.weights, 3000);
  const auto parts = Parts(genuine, plan);
  ASSERT_GE(parts.size(), 3u);
  WeightsAssembler a;
  // Between every two parts of the genuine set, first parts of many sets that never complete.
  uint64_t v = 100;
  std::optional<Result<WeightsMsg>> whole;
  for (const auto& p : parts) {
    whole = a.Add(p);
    for (size_t k = 0; k + 1 < WeightsAssembler::kSetsPerModel; ++k) {
      const WeightsMsg other = Make({{100, 100}}, ++v);
      EXPECT_FALSE(a.Add(Parts(other, plan)[0]).has_value());
      EXPECT_LE(a.sets(), WeightsAssembler::kSetsPerModel);
    }
  }
  ASSERT_TRUE(whole && whole->ok()) << "the set in progress was dropped";
  ExpectSame(**whole, genuine);
  EXPECT_EQ(a.sets(), WeightsAssembler::kSetsPerModel);  // the last three, unfinished
}

TEST(WeightsParts, MalformedPartsAndSetsAreRefusedWithAReason) {
  const WeightsMsg m = Make({{10, 10}, {10, 10}});
  const WeightsPlan plan = PlanWeightsParts(m.weights, 50);  // 4 parts, 2 per tensor
  ASSERT_EQ(plan.size(), 4u);
  const auto good = Parts(m, plan);
  auto refused = [](WeightsAssembler* a, const std::vector<wire::Weights>& parts) -> std::string {
    std::optional<Result<WeightsMsg>> r;
    for (const auto& p : parts) {
      r = a->Add(p);
      if (r && !r->ok()) return r->message();
    }
    return r ? "assembled" : "incomplete";
  };
  struct Case {
    const char* want;
    std::function<void(std::vector<wire::Weights>*)> spoil;
  };
  const std::vector<Case> cases = {
      {"schema", [](auto* p) { (*p)[1].schema_version(kWireSchemaVersion + 1); }},
      {"empty model_id", [](auto* p) { (*p)[0].model_id(""); }},
      {"bad part count", [](auto* p) { (*p)[2].parts(0); }},
      {"part index out of range", [](auto* p) { (*p)[2].part(9); }},
      {"not rows×cols", [](auto* p) { (*p)[1].tensors()[0].values().pop_back(); }},
      {"outside its rows", [](auto* p) { (*p)[1].tensors()[0].row_offset(8); }},
      {"not finite",
       [](auto* p) { (*p)[3].tensors()[0].values()[0] = std::numeric_limits<float>::quiet_NaN(); }},
      {"does not start at row 0", [](auto* p) { (*p)[0].tensors()[0].row_offset(3); }},
      {"missing rows", [](auto* p) { (*p)[1].tensors()[0].name("t0x"); }},
      {"disagree on its shape", [](auto* p) { (*p)[1].tensors()[0].total_rows(12); }},
      {"checksum mismatch", [](auto* p) { (*p)[3].tensors()[0].values()[1] += 1.0f; }},
      // A lying total_rows × 0 columns allocates nothing and is refused.
      {"missing rows",
       [](auto* p) {
         for (auto& part : *p)
           for (auto& t : part.tensors()) {
             t.cols(0);
             t.values().clear();
             t.total_rows(4000000000u);
           }
       }},
  };
  for (const auto& c : cases) {
    auto parts = good;
    c.spoil(&parts);
    WeightsAssembler a;
    const std::string why = refused(&a, parts);
    EXPECT_NE(why.find(c.want), std::string::npos) << "want '" << c.want << "', got '" << why << "'";
    // The assembler is usable afterwards.
    std::optional<Result<WeightsMsg>> r;
    for (const auto& p : good) r = a.Add(p);
    ASSERT_TRUE(r && r->ok()) << c.want << ": " << (r ? r->message() : "incomplete");
  }
}

}  // namespace
}  // namespace atena::dds
