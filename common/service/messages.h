// The messages the roles exchange, as domain structs. The Fast DDS implementation of the channel
// seam maps them to the wire types in idl/atena.idl (common/dds/convert.*); the in-process one
// passes them as they are. Keys (what identifies an instance on the wire) are marked.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/data/episodes.h"
#include "common/model/layers/tensor.h"
#include "common/model/trajectory.h"

namespace atena {

// The adapted tensors, as a Weights message carries them.
struct WeightsUpdate {
  uint64_t version = 0;
  std::vector<std::string> names;
  std::vector<model::Mat<float>> values;
};

// Wire schema version carried by every sample (see idl/atena.idl).
// 4: Trajectory.memory_version and the HouseMemory topic (every process upgrades together).
inline constexpr uint32_t kWireSchemaVersion = 4;

// StatusMsg::role of each process kind: peers filter heartbeats by it (the learner re-sends
// weights to lagging agents, the console shows the learners it hears).
inline constexpr char kRoleAgent[] = "agent";
inline constexpr char kRoleLearner[] = "learner";
inline constexpr char kRoleOracle[] = "oracle";
inline constexpr char kRoleConsole[] = "console";

// The model every agent follows unless the learner runs one model per agent (then the agent's
// own id names its model).
inline constexpr char kSharedModelId[] = "shared";

// Episode ids are deterministic: the agent's run id (kept in its state directory, so a resumed
// run keeps it) above the episode's index in the stream. (agent id, uid) names an episode
// everywhere: the learner's exactly-once tables, label requests, acks and journals.
inline uint64_t EpisodeUid(uint32_t run_id, uint64_t index) {
  return (static_cast<uint64_t>(run_id) << 32) | (index & 0xffffffffu);
}

struct TrajectoryMsg {
  std::string agent_id;  // key
  std::string model_id;
  uint64_t episode_uid = 0;  // EpisodeUid(run id, episode_index)
  uint64_t episode_index = 0;
  Task dataset = Task::kR2R;  // on the wire as TaskName() (common/dds/convert.cc)
  std::string instruction;
  std::vector<std::string> path_ids;  // viewpoint ids of traj.path
  // Per step, the viewpoint id of each candidate ("" for STOP); traj.steps[i].cand_vp is not sent.
  std::vector<std::vector<std::string>> candidate_ids;
  Trajectory traj;
  uint64_t sent_ns = 0;
};

// Keyed by (learner id, slot): a learner reuses the slots of closed requests, so the DDS histories
// and every reader's instance table hold at most the peak number of requests open at once, not
// one instance per request ever made. A reader that sees a slot change episode treats the
// previous one as closed (it may miss the closing sample under KEEP_LAST 1).
struct LabelRequestMsg {
  std::string learner_id;  // key
  uint32_t slot = 0;       // key
  std::string agent_id;
  uint64_t episode_uid = 0;
  bool open = true;  // false: answered (closed_by = labeler id) or timed out ("timeout")
  std::string closed_by;
  uint64_t learner_epoch = 0;
  Task dataset = Task::kR2R;
  std::string instr_id;
  std::string scan;
  std::string instruction;
  std::vector<std::string> path_ids;
  double start_heading = 0;  // radians: the heading the agent started with (Trajectory::start_heading)
  std::vector<float> step_confidence;
  float mean_entropy = 0;
  int pred_obj_id = -1;
  uint64_t policy_version = 0;
  uint64_t requested_unix_ms = 0;
};

struct LabelMsg {
  std::string agent_id;      // key
  uint64_t episode_uid = 0;  // key
  bool success = false;
  std::string labeler_id;
  uint64_t decided_unix_ms = 0;
};

struct WeightsMsg {
  std::string model_id;  // key
  std::string learner_id;
  // The learner's incarnation (grows on every start, and across a replacement learner: it is
  // max(previous + 1, unix ms)). Agents order weights by (epoch, version), so they follow a
  // restarted or replacement learner even when its version numbering is lower.
  uint64_t epoch = 0;
  WeightsUpdate weights;  // version, names, values
  uint64_t checksum = 0;  // WeightsChecksum(weights)
};

enum class AckRoute : uint8_t { kNone = 0, kHuman = 1, kSelf = 2 };

// "This episode is durable with the learner" (its trajectory is in the learner's log; when it was
// applied, the update is too). Sent again for a resent episode (duplicate = true), so an agent
// can drop its copy.
struct AckMsg {
  std::string agent_id;  // key
  uint64_t episode_uid = 0;
  std::string model_id;
  uint64_t weights_version = 0;  // the model's version after this episode (0: not applied yet)
  bool updated = false;
  AckRoute route = AckRoute::kNone;
  bool pending = false;    // accepted and waiting for a person's label: keep waiting, stop resending
  bool duplicate = false;  // seen before: nothing was applied again
  std::string learner_id;
  uint64_t learner_epoch = 0;
};

// The learner's answer to a Label (learner → consoles), sent once the label's effect is durable:
// a console marks a decision sent only when this arrives, and resends until it does.
enum class LabelOutcome : uint8_t {
  kApplied = 0,    // this label was used
  kDuplicate = 1,  // the episode was labelled already (this label again, or another console's)
  kUnknown = 2,    // no such episode is waiting for a label (never requested, or timed out)
  // Not used: the learner's labeler filter (drop) refuses this labeler's labels for now (its gold
  // accuracy is below the threshold); the episode stays open for another labeler.
  kRejected = 3,
};
struct LabelAckMsg {
  std::string labeler_id;  // key
  std::string agent_id;
  uint64_t episode_uid = 0;
  LabelOutcome outcome = LabelOutcome::kApplied;
  std::string learner_id;
  uint64_t learner_epoch = 0;
};

struct StatusMsg {
  std::string id;         // key
  uint64_t instance = 0;  // random per process: tells two processes started with one id apart
  std::string role;
  std::string health;
  std::string detail;
  std::string model_id;
  uint64_t model_version = 0;
  std::vector<std::pair<std::string, double>> counters;
  uint64_t unix_ms = 0;
  double counter(const std::string& name, double fallback = 0) const {
    for (const auto& [n, v] : counters)
      if (n == name) return v;
    return fallback;
  }
};

// One writer's house memory of one building (agent → agents, atena/house_memory): the whole
// bounded state that writer observed there, so a late joiner gets everything from the durable
// instance (TRANSIENT_LOCAL, KEEP_LAST 1 per instance). Keyed by (scan, writer): a writer's
// instance holds only its own observations, so dropping it retracts exactly what it said.
struct HouseMemoryMsg {
  std::string scan;       // key
  std::string writer_id;  // key: the publishing agent's id
  uint64_t version = 0;   // the writer's state version (newer replaces older)
  std::string state;      // memory::EncodeBuildingMemory bytes (common/memory/memory_codec.h)
};

// Checksum of a weights update: names, shapes and values (order-sensitive).
uint64_t WeightsChecksum(const WeightsUpdate& w);

}  // namespace atena
