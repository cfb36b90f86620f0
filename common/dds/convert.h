// Domain messages (common/service/messages.h) ↔ wire types (idl/atena.idl). FromWire checks what
// the bytes alone can prove — schema version, sizes that must agree and stay below their caps, finite
// values, well-formed UTF-8 in every string, checksum —
// and names the first problem; checks that need the receiver's model (dimensions, vocabulary)
// are the role's (learner/validate.h).
#pragma once

#include <optional>

#include "common/core/status.h"
#include "common/dds/key_locked_type.h"
#include "common/service/messages.h"
#include "common/service/reject.h"
#include "idl/atena.h"
#include "idl/atenaPubSubTypes.h"

namespace atena::dds {

// Per message type: its wire type, type support (the generated one, with getKey serialised and a
// size limit on what it decodes: see key_locked_type.h), topic and QoS profile base name (the XML
// holds <profile>_writer and <profile>_reader). The limits are far above what the roles send
// (atena-wire-bench's Trajectory is 17.5 KB, a Weights part of the deployed policy ~240 KB) and
// bound what a peer can make a reader decode.
template <typename T>
struct WireOf;
template <>
struct WireOf<TrajectoryMsg> {
  using Type = wire::Trajectory;
  using PubSub = KeyLocked<wire::TrajectoryPubSubType, (16 << 20)>;
  static constexpr const char* kTopic = "atena/trajectory";
  static constexpr const char* kProfile = "atena_trajectory";
  static constexpr bool kDeliverRejected = true;
};
template <>
struct WireOf<LabelRequestMsg> {
  using Type = wire::LabelRequest;
  using PubSub = KeyLocked<wire::LabelRequestPubSubType, (1 << 20)>;
  static constexpr const char* kTopic = "atena/label_request";
  static constexpr const char* kProfile = "atena_label_request";
  static constexpr bool kDeliverRejected = false;
};
template <>
struct WireOf<LabelMsg> {
  using Type = wire::Label;
  using PubSub = KeyLocked<wire::LabelPubSubType, (64 << 10)>;
  static constexpr const char* kTopic = "atena/label";
  static constexpr const char* kProfile = "atena_label";
  static constexpr bool kDeliverRejected = false;
};
template <>
struct WireOf<WeightsMsg> {
  using Type = wire::Weights;
  using PubSub = KeyLocked<wire::WeightsPubSubType, (16 << 20)>;
  static constexpr const char* kTopic = "atena/weights";
  static constexpr const char* kProfile = "atena_weights";
  static constexpr bool kDeliverRejected = false;
};
template <>
struct WireOf<AckMsg> {
  using Type = wire::EpisodeAck;
  using PubSub = KeyLocked<wire::EpisodeAckPubSubType, (64 << 10)>;
  static constexpr const char* kTopic = "atena/ack";
  static constexpr const char* kProfile = "atena_ack";
  static constexpr bool kDeliverRejected = false;
};
template <>
struct WireOf<LabelAckMsg> {
  using Type = wire::LabelAck;
  using PubSub = KeyLocked<wire::LabelAckPubSubType, (64 << 10)>;
  static constexpr const char* kTopic = "atena/label_ack";
  static constexpr const char* kProfile = "atena_label_ack";
  static constexpr bool kDeliverRejected = false;
};
template <>
struct WireOf<StatusMsg> {
  using Type = wire::Status;
  using PubSub = KeyLocked<wire::StatusPubSubType, (1 << 20)>;
  static constexpr const char* kTopic = "atena/status";
  static constexpr const char* kProfile = "atena_status";
  static constexpr bool kDeliverRejected = false;
};
// 16 MiB: the codec's bounds (default MemoryBounds) allow a state of ~371 MiB in theory (4096
// viewpoints, each with 256 objects of 256-byte names, 32 edges, 32 visits and a 4096-float image
// summary), far beyond any building and beyond what a reader should be made to decode. The largest
// Matterport3D scan has 348 viewpoints with at most 15 navigable neighbours and REVERIE annotates
// at most 61 objects at one viewpoint: every viewpoint visited, with a 4096-wide image summary, is
// ~7.2 MB (~4.4 MB with 2048-wide ResNet features). A writer's state above the limit cannot be
// published (the writer must check kMaxSerializedBytes).
template <>
struct WireOf<HouseMemoryMsg> {
  using Type = wire::HouseMemory;
  using PubSub = KeyLocked<wire::HouseMemoryPubSubType, (16 << 20)>;
  static constexpr const char* kTopic = "atena/house_memory";
  static constexpr const char* kProfile = "atena_house_memory";
  static constexpr bool kDeliverRejected = false;
};

// ToWire reuses `out`'s buffers (sequences keep their capacity across calls).
void ToWire(const TrajectoryMsg& m, wire::Trajectory* out);
void ToWire(const LabelRequestMsg& m, wire::LabelRequest* out);
void ToWire(const LabelMsg& m, wire::Label* out);
void ToWire(const AckMsg& m, wire::EpisodeAck* out);
void ToWire(const StatusMsg& m, wire::Status* out);
void ToWire(const LabelAckMsg& m, wire::LabelAck* out);
void ToWire(const HouseMemoryMsg& m, wire::HouseMemory* out);

// An error names the sample and its first problem; `why`, when given, is set to its kind.
Result<TrajectoryMsg> FromWire(const wire::Trajectory& w, Reject* why = nullptr);
Result<LabelRequestMsg> FromWire(const wire::LabelRequest& w, Reject* why = nullptr);
Result<LabelMsg> FromWire(const wire::Label& w, Reject* why = nullptr);
Result<AckMsg> FromWire(const wire::EpisodeAck& w, Reject* why = nullptr);
Result<StatusMsg> FromWire(const wire::Status& w, Reject* why = nullptr);
Result<LabelAckMsg> FromWire(const wire::LabelAck& w, Reject* why = nullptr);
// The state must decode (memory::DecodeBuildingMemory with the default MemoryBounds) to the key's
// building at the sample's version. What the agent checks against its own graph (every viewpoint
// in the building: BuildingMemory::Validate) is the role's.
Result<HouseMemoryMsg> FromWire(const wire::HouseMemory& w, Reject* why = nullptr);

// A sample that failed FromWire, for a topic with kDeliverRejected: its identity when it has a
// current schema and a sender to answer (else nothing: an error is all the reader can say).
std::optional<TrajectoryMsg> RejectedIdentity(const wire::Trajectory& w);

// Key fields only (for disposed instances).
void KeyFromWire(const wire::Trajectory& w, TrajectoryMsg* m);
void KeyFromWire(const wire::LabelRequest& w, LabelRequestMsg* m);
void KeyFromWire(const wire::Label& w, LabelMsg* m);
void KeyFromWire(const wire::Weights& w, WeightsMsg* m);
void KeyFromWire(const wire::EpisodeAck& w, AckMsg* m);
void KeyFromWire(const wire::Status& w, StatusMsg* m);
void KeyFromWire(const wire::LabelAck& w, LabelAckMsg* m);
void KeyFromWire(const wire::HouseMemory& w, HouseMemoryMsg* m);

}  // namespace atena::dds
