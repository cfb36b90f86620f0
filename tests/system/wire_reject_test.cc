// Each malformation the hostile flood sends (tests/support/hostile_samples.h), alone: the wire
// checks refuse it for the reason it is sent under, or — for the kinds only a role can judge —
// let it through to the role's own check, which refuses it for that reason. Plus the pieces the
// refusals stand on: the UTF-8 check, the decode limit per type, the log pacing, and the bounds
// of the Weights assembler against a peer that opens sets under ever new model ids.
#include <gtest/gtest.h>

#include "common/core/utf8.h"
#include "common/dds/convert.h"
#include "common/dds/weights_parts.h"
#include "learner/validate.h"
#include "tests/support/hostile_samples.h"
#include "tests/support/small_policy.h"

namespace atena {
namespace {

template <typename Msg>
void ExpectEveryKindRefusedForItsReason(const testing::HostileSet<typename dds::WireOf<Msg>::Type>& set) {
  using W = typename dds::WireOf<Msg>::Type;
  {
    W w = set.base;
    Reject why = Reject::kCount;
    EXPECT_TRUE(dds::FromWire(w, &why).ok()) << "the base sample itself must pass the wire checks";
  }
  for (const auto& k : set.kinds) {
    W w = set.base;
    k.apply(&w);
    Reject why = Reject::kCount;
    auto m = dds::FromWire(w, &why);
    if (k.role) {
      EXPECT_TRUE(m.ok()) << k.name << ": " << m.message();
      continue;
    }
    ASSERT_FALSE(m.ok()) << k.name;
    EXPECT_EQ(RejectName(why), std::string(RejectName(k.reason))) << k.name << ": " << m.message();
    EXPECT_TRUE(IsValidUtf8(m.message())) << k.name << ": the error must be printable";
  }
  // 50 MB: above the type's decode limit, so the type support refuses it before decoding.
  W huge = set.base;
  set.make_huge(&huge);
  typename dds::WireOf<Msg>::PubSub type;
  EXPECT_GT(type.getSerializedSizeProvider(&huge)(), dds::WireOf<Msg>::PubSub::kMaxSerializedBytes);
}

TEST(WireReject, EveryTrajectoryMalformationHasItsReason) {
  const auto set = testing::HostileTrajectories();
  ExpectEveryKindRefusedForItsReason<TrajectoryMsg>(set);
  // The role's kind: a width no model has.
  auto m = dds::FromWire(set.base);
  ASSERT_TRUE(m.ok());
  Reject why = Reject::kCount;
  EXPECT_FALSE(ValidateTrajectoryFor(m->traj, testing::SmallPolicyConfig(), &why).ok());
  EXPECT_EQ(why, Reject::kShape);
}

TEST(WireReject, EveryLabelAckRequestAndStatusMalformationHasItsReason) {
  ExpectEveryKindRefusedForItsReason<LabelMsg>(testing::HostileLabels());
  ExpectEveryKindRefusedForItsReason<AckMsg>(testing::HostileAcks());
  ExpectEveryKindRefusedForItsReason<LabelRequestMsg>(testing::HostileRequests());
  ExpectEveryKindRefusedForItsReason<LabelAckMsg>(testing::HostileLabelAcks());
  ExpectEveryKindRefusedForItsReason<StatusMsg>(testing::HostileStatuses());
}

TEST(WireReject, EveryHouseMemoryMalformationHasItsReason) {
  const auto set = testing::HostileHouseMemories();
  ExpectEveryKindRefusedForItsReason<HouseMemoryMsg>(set);
  // The role's kind: viewpoints the receiving agent's graph of the building does not have.
  auto m = dds::FromWire(set.base);
  ASSERT_TRUE(m.ok()) << m.message();
  auto state = memory::DecodeBuildingMemory(m->state, memory::MemoryBounds{});
  ASSERT_TRUE(state.ok()) << state.message();
  EXPECT_FALSE(state->Validate(memory::MemoryBounds{}, [](const std::string&) { return false; }).ok());
}

TEST(WireReject, EveryWeightsMalformationHasItsReason) {
  const auto set = testing::HostileWeights();
  for (const auto& k : set.kinds) {
    wire::Weights w = set.base;
    k.apply(&w);
    dds::WeightsAssembler a;
    Reject why = Reject::kCount;
    auto whole = a.Add(w, &why);
    ASSERT_TRUE(whole.has_value()) << k.name << ": a one-part set is whole or refused at once";
    if (k.role) {
      EXPECT_TRUE(whole->ok()) << k.name << ": " << whole->message();  // the agent's model refuses it
      continue;
    }
    ASSERT_FALSE(whole->ok()) << k.name;
    EXPECT_EQ(RejectName(why), std::string(RejectName(k.reason))) << k.name << ": " << whole->message();
  }
  wire::Weights huge = set.base;
  set.make_huge(&huge);
  dds::WireOf<WeightsMsg>::PubSub type;
  EXPECT_GT(type.getSerializedSizeProvider(&huge)(), dds::WireOf<WeightsMsg>::PubSub::kMaxSerializedBytes);
}

TEST(WireReject, Utf8IsCheckedByTheStandardsRules) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plain ascii"));
  EXPECT_TRUE(IsValidUtf8("café → 90° 🙂"));
  EXPECT_FALSE(IsValidUtf8(std::string("\xc3", 1)));              // cut short
  EXPECT_FALSE(IsValidUtf8(std::string("\xc3\x28", 2)));          // not a continuation
  EXPECT_FALSE(IsValidUtf8(std::string("\xc0\xaf", 2)));          // overlong '/'
  EXPECT_FALSE(IsValidUtf8(std::string("\xe0\x80\xaf", 3)));      // overlong, 3 bytes
  EXPECT_FALSE(IsValidUtf8(std::string("\xed\xa0\x80", 3)));      // a surrogate
  EXPECT_FALSE(IsValidUtf8(std::string("\xf4\x90\x80\x80", 4)));  // above U+10FFFF
  EXPECT_FALSE(IsValidUtf8(std::string("\xff", 1)));
  EXPECT_FALSE(IsValidUtf8(std::string("\x80", 1)));
  EXPECT_TRUE(IsValidUtf8(std::string("\xf4\x8f\xbf\xbf", 4)));  // U+10FFFF itself
}

TEST(WireReject, RefusalsAreLoggedAtTheFirstTenThenEveryPowerOfTen) {
  std::vector<long> logged;
  for (long n = 1; n <= 100000; ++n)
    if (RejectLogDue(n)) logged.push_back(n);
  EXPECT_EQ(logged, (std::vector<long>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 100, 1000, 10000, 100000}));
}

TEST(WireReject, CountersByReasonMergeAndNameTheTopic) {
  RejectCounts c;
  c.Add(Reject::kNonFinite, 3);
  c.Add(Reject::kBadUtf8);
  std::vector<std::pair<std::string, double>> out{{"rejected/trajectory/bad_utf8", 2}};
  c.AppendTo(RejectPrefix("atena/trajectory"), &out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0], (std::pair<std::string, double>{"rejected/trajectory/bad_utf8", 3}));
  EXPECT_EQ(out[1], (std::pair<std::string, double>{"rejected/trajectory/non_finite", 3}));
  EXPECT_EQ(c.Total(), 4);
}

// A set whose one part holds `floats` values of model `id`, checksum correct.
wire::Weights OnePartSet(const std::string& id, uint64_t version, size_t floats) {
  WeightsMsg m;
  m.model_id = id;
  m.learner_id = "l";
  m.epoch = 1;
  m.weights.version = version;
  m.weights.names = {"t"};
  m.weights.values = {model::Mat<float>::Constant(static_cast<Eigen::Index>(floats), 1, 0.5f)};
  m.checksum = WeightsChecksum(m.weights);
  wire::Weights w;
  dds::WeightsPartToWire(m, dds::PlanWeightsParts(m.weights, floats + 1), 0, &w);
  w.parts(2);  // one of two: the set stays open
  return w;
}

TEST(WireReject, TheWeightsAssemblerForgetsNewModelIdsBeforeOneThatCompletedASet) {
  dds::WeightsAssembler a;
  // "shared" completes a set once.
  {
    WeightsMsg m;
    m.model_id = kSharedModelId;
    m.epoch = 1;
    m.weights.version = 1;
    m.weights.names = {"t"};
    m.weights.values = {model::Mat<float>::Constant(4, 1, 0.5f)};
    m.checksum = WeightsChecksum(m.weights);
    wire::Weights w;
    dds::WeightsPartToWire(m, dds::PlanWeightsParts(m.weights, 100), 0, &w);
    auto whole = a.Add(w);
    ASSERT_TRUE(whole && whole->ok());
  }
  // Its next set is under way when a peer opens sets under 100 new ids.
  ASSERT_FALSE(a.Add(OnePartSet(kSharedModelId, 2, 16)).has_value());
  for (int i = 0; i < 100; ++i)
    ASSERT_FALSE(a.Add(OnePartSet("intruder-" + std::to_string(i), 1, 16)).has_value());
  EXPECT_LE(a.models(), dds::WeightsAssembler::kMaxModels);
  // The shared set is still there: its second part completes it.
  wire::Weights second = OnePartSet(kSharedModelId, 2, 16);
  second.part(1);
  second.tensors().clear();
  auto whole = a.Add(second);
  ASSERT_TRUE(whole.has_value());
  EXPECT_TRUE(whole->ok()) << whole->message();
}

TEST(WireReject, TheWeightsAssemblerHoldsABoundedNumberOfBytes) {
  dds::WeightsAssembler a;
  // Unfinished sets of 16 MiB each under new ids: what it holds stays below its limit.
  const size_t floats = size_t{4} << 20;
  for (int i = 0; i < 40; ++i) {
    ASSERT_FALSE(a.Add(OnePartSet("m" + std::to_string(i), 1, floats)).has_value());
    EXPECT_LE(a.held_bytes(), dds::WeightsAssembler::kMaxHeldBytes) << i;
  }
  EXPECT_GT(a.held_bytes(), 0u);
}

}  // namespace
}  // namespace atena
