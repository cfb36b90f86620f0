// The messages the roles exchange, as domain structs. The Fast DDS implementation of the channel
// seam maps them to the wire types in idl/atena.idl (common/dds/convert.*); the in-process one
// passes them as they are. Keys (what identifies an instance on the wire) are marked.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/data/episodes.h"
#include "common/model/trajectory.h"
#include "common/nav/roles.h"

namespace atena {

// Wire schema version carried by every sample (see idl/atena.idl).
inline constexpr uint32_t kWireSchemaVersion = 1;

// StatusMsg::role of each process kind: peers filter heartbeats by it (the learner re-sends
// weights to lagging agents, the console shows the learners it hears).
inline constexpr char kRoleAgent[] = "agent";
inline constexpr char kRoleLearner[] = "learner";
inline constexpr char kRoleOracle[] = "oracle";
inline constexpr char kRoleConsole[] = "console";

// The model every agent follows unless the learner runs one model per agent (then the agent's
// own id names its model).
inline constexpr char kSharedModelId[] = "shared";

struct TrajectoryMsg {
  std::string agent_id;  // key
  std::string model_id;
  uint64_t episode_uid = 0;
  uint64_t episode_index = 0;
  Task dataset = Task::kR2R;  // on the wire as TaskName() (common/dds/convert.cc)
  std::string instruction;
  std::vector<std::string> path_ids;  // viewpoint ids of traj.path
  // Per step, the viewpoint id of each candidate ("" for STOP); traj.steps[i].cand_vp is not sent.
  std::vector<std::vector<std::string>> candidate_ids;
  Trajectory traj;
  uint64_t sent_ns = 0;
};

struct LabelRequestMsg {
  std::string agent_id;      // key
  uint64_t episode_uid = 0;  // key
  bool open = true;          // false: answered (closed_by = labeler id) or timed out ("timeout")
  std::string closed_by;
  std::string learner_id;
  Task dataset = Task::kR2R;
  std::string instr_id;
  std::string scan;
  std::string instruction;
  std::vector<std::string> path_ids;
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
  WeightsUpdate weights;  // version, names, values
  uint64_t checksum = 0;  // WeightsChecksum(weights)
};

enum class AckRoute : uint8_t { kNone = 0, kHuman = 1, kSelf = 2 };

struct AckMsg {
  std::string agent_id;  // key
  uint64_t episode_uid = 0;
  std::string model_id;
  uint64_t weights_version = 0;  // the model's version after this episode
  bool updated = false;
  AckRoute route = AckRoute::kNone;
};

struct StatusMsg {
  std::string id;  // key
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

// Checksum of a weights update: names, shapes and values (order-sensitive).
uint64_t WeightsChecksum(const WeightsUpdate& w);

}  // namespace atena
