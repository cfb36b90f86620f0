// Weights travel as kWeightsPartsPerSet samples ("parts"), assembled again by the reader; roles
// see whole WeightsMsg values either way.
//
// Why: Fast DDS 2.9 asks for a sample's missing fragments with one NACK_FRAG, which names at most
// 256 fragments counted from the lowest one missing. A 1.8 MB Weights sample is ~1,500 fragments of
// a 1400-byte datagram, so on a lossy link its repair crawled through six windows, one round trip
// each, while the lost fragments of the current window were resent 6-11 times. Measured between two
// namespaces at 20 % loss + 50 ms each way (deploy/loss-test.sh and deploy/netdiag/fragment-bench.sh):
// write → acknowledged 954-979 ms as one sample, 337-363 ms as six.
#pragma once

#include <cstdint>
#include <list>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/service/messages.h"
#include "common/service/reject.h"
#include "idl/atena.h"

namespace atena::dds {

// A set is always this many parts (empty ones for a small model): the Weights histories keep the
// last 8 samples per model (deploy/dds/profiles.xml, KEEP_LAST depth 8), so they hold exactly the
// latest set, which is what a late reader gets. (With fewer parts per set the history held
// several older versions, and a late agent started from the oldest of them.) The deployed policy
// (1.8 MB) gives parts of ~230 KB, ~190 fragments of a 1400-byte datagram; a model above ~2.5 MB
// has parts of more than 256 fragments, repaired more slowly on a lossy link.
inline constexpr uint32_t kWeightsPartsPerSet = 8;
// What a reader accepts (a hostile part count must not size anything).
inline constexpr uint32_t kMaxWeightsParts = 1024;

// Rows [row_begin, row_begin + rows) of tensor `tensor` of a WeightsUpdate.
struct WeightsSlice {
  size_t tensor = 0;
  uint32_t row_begin = 0;
  uint32_t rows = 0;
};
using WeightsPlan = std::vector<std::vector<WeightsSlice>>;

// Splits `w` into parts of at most `budget_floats` values (a single row larger than that is a
// part of its own); always at least one part, so that an empty update still arrives.
WeightsPlan PlanWeightsParts(const WeightsUpdate& w, size_t budget_floats);
// The writer's plan: exactly kWeightsPartsPerSet parts of about equal size.
WeightsPlan PlanWeightsParts(const WeightsUpdate& w);

// Part `part` of `plan` for `m`.
void WeightsPartToWire(const WeightsMsg& m, const WeightsPlan& plan, uint32_t part, wire::Weights* out);

// Collects parts per model and hands out each set (epoch, version, checksum, part count) once all
// its parts are in. Sets of one model are assembled apart: a part of another set — a newer one, or
// a peer's sent in between (found by flooding a running agent: a single hostile part under the
// agent's model id used to drop the learner's half-received set, and the agent waited 120 s for
// weights that never completed) — costs an unfinished set nothing. Which set is newest is the
// receiver's decision (it orders by (epoch, version)): a well-formed set from anyone is handed out.
// Memory is bounded whatever peers send: at most kSetsPerModel unfinished sets per model (the
// least recently touched goes: the writer's history keeps only the latest parts, so an older
// unfinished set would seldom complete), kMaxModels models (a model that never completed a valid
// set is forgotten first), kMaxSetBytes per set and kMaxHeldBytes over all unfinished sets (the
// least recently touched other set is dropped).
class WeightsAssembler {
 public:
  static constexpr size_t kMaxModels = 16;
  static constexpr size_t kSetsPerModel = 4;
  static constexpr size_t kMaxSetBytes = size_t{128} << 20;
  static constexpr size_t kMaxHeldBytes = size_t{256} << 20;

  // Nothing while the set is incomplete; the whole message when this part completes its set; an
  // error naming what is wrong with a malformed part or set (and `why`, when given, set to its
  // kind).
  std::optional<Result<WeightsMsg>> Add(const wire::Weights& part, Reject* why = nullptr);
  // Bytes of parts held for unfinished sets.
  size_t held_bytes() const { return held_; }
  size_t models() const { return models_.size(); }
  // Unfinished sets held, over all models.
  size_t sets() const;

 private:
  struct Set {
    uint64_t epoch = 0, version = 0, checksum = 0;
    std::vector<std::optional<wire::Weights>> parts;
    size_t have = 0, bytes = 0;
    uint64_t touched = 0;
  };
  struct Model {
    std::list<Set> sets;     // unfinished (a list: dropping one leaves the others in place)
    bool delivered = false;  // has completed a valid set
    uint64_t touched = 0;
  };
  void Drop(Model* m, std::list<Set>::iterator set);
  void MakeRoom();
  bool Evict(const Set* keep);
  std::map<std::string, Model> models_;  // by model id
  size_t held_ = 0;
  uint64_t clock_ = 0;
};

}  // namespace atena::dds
