// What a hostile or broken peer sends, type by type: a valid-looking wire sample and the ways it
// is spoiled, each with the reason a correct receiver refuses it for (common/service/reject.h).
// "Role" reasons (kShape for a width no model has, kUnknownId for an episode nobody sent) pass
// the wire checks (FromWire) and are the receiving role's to refuse. Used by the live flood
// (tests/system/hostile_process_test.cc) and by the checks of each kind alone
// (tests/system/wire_reject_test.cc).
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "common/dds/convert.h"
#include "common/dds/weights_parts.h"
#include "common/memory/memory_codec.h"
#include "common/service/reject.h"

namespace atena::testing {

template <typename W>
struct Spoil {
  std::string name;
  Reject reason;
  std::function<void(W*)> apply;
  bool role = false;  // refused by the receiving role, not by FromWire
};

template <typename W>
struct HostileSet {
  W base;
  std::vector<Spoil<W>> kinds;
  std::function<void(W*)> make_huge;  // a 50 MB payload (above every type's decode limit)
};

inline const std::string& BadUtf8() {
  static const std::string s("caf\xc3\x28 \xff", 7);  // a broken 2-byte sequence, then 0xff
  return s;
}
inline constexpr size_t kHugeFloats = size_t{50} << 18;  // 50 MiB of floats
inline std::string HugeText() { return std::string(size_t{50} << 20, 'a'); }

template <typename Msg, typename W>
W ToWireSample(const Msg& m) {
  W w;
  dds::ToWire(m, &w);
  return w;
}

// Trajectory (to the learner): two candidates of width 3, which no model of ours has.
inline HostileSet<wire::Trajectory> HostileTrajectories() {
  TrajectoryMsg tm;
  tm.agent_id = "intruder";
  tm.model_id = kSharedModelId;
  tm.episode_uid = 0xbad0000000000001ull;
  tm.path_ids = {"v0", "v1"};
  tm.candidate_ids = {{"v1", ""}};
  tm.instruction = "walk into the wall";
  tm.traj.instr_id = "no-such-episode";
  tm.traj.scan = "no-such-scan";
  tm.traj.tokens = {1, 2, 3};
  StepRecord st;
  st.features = RowMatrixXf::Constant(2, 3, 0.5f);
  st.probs = Eigen::VectorXf::Constant(2, 0.5f);
  st.entropy = 0.69f;
  st.state = Eigen::VectorXf::Zero(4);
  st.action = 0;
  tm.traj.steps = {st};
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  using W = wire::Trajectory;
  return {ToWireSample<TrajectoryMsg, W>(tm),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(99); }},
           {"no agent id", Reject::kMissingField, [](W* w) { w->agent_id(""); }},
           {"features not K×F", Reject::kSizeMismatch, [](W* w) { w->steps()[0].features().push_back(1); }},
           {"NaN π", Reject::kNonFinite, [=](W* w) { w->steps()[0].probs()[0] = kNaN; }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->instruction(BadUtf8()); }},
           {"unknown task", Reject::kBadValue, [](W* w) { w->dataset("mars"); }},
           {"long id", Reject::kTooLarge, [](W* w) { w->instr_id(std::string(300, 'i')); }},
           {"width no model has", Reject::kShape, [](W*) {}, true}},
          [](W* w) {
            w->steps()[0].num_candidates(static_cast<uint32_t>(kHugeFloats / 3));
            w->steps()[0].features().assign(kHugeFloats / 3 * 3, 0.5f);
          }};
}

// Label (to the learner): for an episode nobody sent.
inline HostileSet<wire::Label> HostileLabels() {
  using W = wire::Label;
  return {ToWireSample<LabelMsg, W>(LabelMsg{"agent-1", 0xbad0000000000002ull, true, "intruder", 1}),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(0); }},
           {"no labeler", Reject::kMissingField, [](W* w) { w->labeler_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->agent_id(BadUtf8()); }},
           {"long id", Reject::kTooLarge, [](W* w) { w->agent_id(std::string(300, 'a')); }},
           {"no such episode", Reject::kUnknownId, [](W*) {}, true}},
          [](W* w) { w->agent_id(HugeText()); }};
}

// Weights (to the agents): a whole one-part set for the shared model, from a learner epoch far
// ahead, with a correct checksum and a tensor no model has.
inline HostileSet<wire::Weights> HostileWeights() {
  WeightsMsg wm;
  wm.model_id = kSharedModelId;
  wm.learner_id = "intruder";
  wm.epoch = 1ull << 62;
  wm.weights.version = 1000000000;
  wm.weights.names = {"not.a.layer"};
  wm.weights.values = {model::Mat<float>::Constant(2, 2, 0.25f)};
  wm.checksum = WeightsChecksum(wm.weights);
  using W = wire::Weights;
  W base;
  dds::WeightsPartToWire(wm, dds::PlanWeightsParts(wm.weights, 1 << 20), 0, &base);
  return {base,
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(7); }},
           {"no model id", Reject::kMissingField, [](W* w) { w->model_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->model_id(BadUtf8()); }},
           {"infinity", Reject::kNonFinite,
            [](W* w) { w->tensors()[0].values()[0] = std::numeric_limits<float>::infinity(); }},
           {"rows×cols", Reject::kSizeMismatch, [](W* w) { w->tensors()[0].rows(3); }},
           {"part out of range", Reject::kBadValue, [](W* w) { w->part(5); }},
           {"checksum", Reject::kChecksum, [](W* w) { w->checksum(w->checksum() + 1); }},
           {"shape", Reject::kShape, [](W*) {}, true}},
          [](W* w) {
            w->tensors()[0].rows(static_cast<uint32_t>(kHugeFloats / 2));
            w->tensors()[0].total_rows(static_cast<uint32_t>(kHugeFloats / 2));
            w->tensors()[0].values().assign(kHugeFloats / 2 * 2, 0.25f);
          }};
}

// EpisodeAck (to the agents): for the agent's id, of an episode it never sent.
inline HostileSet<wire::EpisodeAck> HostileAcks() {
  AckMsg am;
  am.agent_id = "agent-1";
  am.episode_uid = 0xbad0000000000003ull;
  am.model_id = kSharedModelId;
  am.weights_version = 1000000000;
  am.learner_id = "intruder";
  am.learner_epoch = 1ull << 62;
  using W = wire::EpisodeAck;
  return {ToWireSample<AckMsg, W>(am),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(2); }},
           {"no agent id", Reject::kMissingField, [](W* w) { w->agent_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->model_id(BadUtf8()); }},
           {"route", Reject::kBadValue, [](W* w) { w->route(9); }},
           {"no such episode", Reject::kUnknownId, [](W*) {}, true}},
          [](W* w) { w->learner_id(HugeText()); }};
}

// LabelRequest (to the consoles and oracles): from a learner that does not exist.
inline HostileSet<wire::LabelRequest> HostileRequests() {
  LabelRequestMsg rm;
  rm.learner_id = "intruder-learner";
  rm.agent_id = "agent-1";
  rm.episode_uid = 0xbad0000000000004ull;
  rm.open = true;
  rm.instr_id = "no-such-episode";
  rm.scan = "no-such-scan";
  rm.instruction = "label me";
  rm.path_ids = {"v0", "v1"};
  rm.step_confidence = {0.5f};
  rm.mean_entropy = 1.0f;
  using W = wire::LabelRequest;
  return {ToWireSample<LabelRequestMsg, W>(rm),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(1); }},
           {"no learner", Reject::kMissingField, [](W* w) { w->learner_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->instruction(BadUtf8()); }},
           {"NaN entropy", Reject::kNonFinite, [](W* w) { w->mean_entropy(std::nanf("")); }},
           {"long path", Reject::kTooLarge, [](W* w) { w->path().assign(1100, "v"); }}},
          [](W* w) { w->path().assign(size_t{50} << 14, std::string(60, 'v')); }};
}

// LabelAck (to the consoles and oracles).
inline HostileSet<wire::LabelAck> HostileLabelAcks() {
  LabelAckMsg m;
  m.labeler_id = "intruder";
  m.agent_id = "agent-1";
  m.episode_uid = 0xbad0000000000005ull;
  m.learner_id = "intruder-learner";
  using W = wire::LabelAck;
  return {ToWireSample<LabelAckMsg, W>(m),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(3); }},
           {"no labeler", Reject::kMissingField, [](W* w) { w->labeler_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->agent_id(BadUtf8()); }},
           {"outcome", Reject::kBadValue, [](W* w) { w->outcome(9); }}},
          [](W* w) { w->learner_id(HugeText()); }};
}

// Status (to the learner's peer reader and the consoles).
inline HostileSet<wire::Status> HostileStatuses() {
  StatusMsg sm;
  sm.id = "intruder";
  sm.role = kRoleAgent;
  sm.health = "ok";
  sm.model_id = kSharedModelId;
  sm.counters = {{"episodes", 1}};
  using W = wire::Status;
  return {ToWireSample<StatusMsg, W>(sm),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(5); }},
           {"no id", Reject::kMissingField, [](W* w) { w->id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->role(BadUtf8()); }},
           {"NaN counter", Reject::kNonFinite, [](W* w) { w->counters()[0].value(std::nan("")); }},
           {"2000 counters", Reject::kTooLarge, [](W* w) { w->counters().resize(2000); }}},
          [](W* w) { w->detail(HugeText()); }};
}

// A well-formed house memory of `scan` at `version`: two visited viewpoints and a frontier one.
inline memory::BuildingMemory HostileBuilding(const std::string& scan, uint64_t version) {
  memory::EpisodeObservations ep;
  ep.episode_uid = 0xbad0000000000006ull;
  ep.scan = scan;
  ep.steps = {{"v0", {0, 0, 0}, {{"v1", {1, 0, 0}}, {"v2", {0, 1, 0}}}, {{3, "door", 0x5}}, {}, "v1"},
              {"v1", {1, 0, 0}, {{"v0", {0, 0, 0}}}, {}, {}, ""}};
  memory::BuildingMemory m(scan);
  m.Feed(ep, memory::MemoryBounds{});
  m.set_version(version);
  return m;
}

inline void SetState(wire::HouseMemory* w, const std::string& bytes) {
  w->state().assign(bytes.begin(), bytes.end());
}

// HouseMemory (to the agents): a writer nobody knows, of a building no agent has (its viewpoints
// are the receiving agent's to refuse: BuildingMemory::Validate against its graph).
inline HostileSet<wire::HouseMemory> HostileHouseMemories() {
  HouseMemoryMsg m;
  m.scan = "no-such-scan";
  m.writer_id = "intruder";
  m.version = 7;
  m.state = memory::EncodeBuildingMemory(HostileBuilding(m.scan, m.version));
  const std::string state = m.state;
  using W = wire::HouseMemory;
  return {ToWireSample<HouseMemoryMsg, W>(m),
          {{"schema", Reject::kSchemaVersion, [](W* w) { w->schema_version(3); }},
           {"no scan", Reject::kMissingField, [](W* w) { w->scan(""); }},
           {"no writer", Reject::kMissingField, [](W* w) { w->writer_id(""); }},
           {"bad UTF-8", Reject::kBadUtf8, [](W* w) { w->writer_id(BadUtf8()); }},
           {"long id", Reject::kTooLarge, [](W* w) { w->scan(std::string(300, 's')); }},
           {"no state", Reject::kMissingField, [](W* w) { w->state().clear(); }},
           {"truncated state", Reject::kBadValue, [](W* w) { w->state().resize(w->state().size() - 3); }},
           {"another building's state", Reject::kBadValue,
            [](W* w) { SetState(w, memory::EncodeBuildingMemory(HostileBuilding("other-scan", 7))); }},
           {"another version's state", Reject::kBadValue, [](W* w) { w->version(8); }},
           {"viewpoints not in the building", Reject::kUnknownId, [](W*) {}, true}},
          [](W* w) { w->state().assign(size_t{50} << 20, 0x41); }};
}

}  // namespace atena::testing
