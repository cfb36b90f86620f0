#include "common/dds/weights_parts.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "common/core/utf8.h"

namespace atena::dds {

namespace {
constexpr size_t kMaxTensorsPerSet = 4096;
// A tensor's declared size is checked against what its slices carry before anything is
// allocated, so a hostile total_rows cannot make the reader reserve gigabytes.

bool AllFinite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

std::string Who(const wire::Weights& w) {
  const std::string id = w.model_id().size() <= 64 && IsValidUtf8(w.model_id()) ? w.model_id() : "?";
  return "Weights '" + id + "' v" + std::to_string(w.version()) + " part " + std::to_string(w.part()) + "/" +
         std::to_string(w.parts());
}

Status Refuse(Reject* why, Reject r, std::string message) {
  if (why != nullptr) *why = r;
  return Status::Corruption(std::move(message));
}

bool GoodId(const std::string& s) { return s.size() <= 256 && IsValidUtf8(s); }

Status CheckPart(const wire::Weights& w, Reject* why) {
  if (w.schema_version() != kWireSchemaVersion)
    return Refuse(why, Reject::kSchemaVersion,
                  "Weights has wire schema " + std::to_string(w.schema_version()) + " (this build speaks " +
                      std::to_string(kWireSchemaVersion) + ")");
  const std::string who = Who(w);
  if (w.model_id().empty()) return Refuse(why, Reject::kMissingField, who + ": empty model_id");
  if (!GoodId(w.model_id()) || !GoodId(w.learner_id()))
    return Refuse(
        why, IsValidUtf8(w.model_id()) && IsValidUtf8(w.learner_id()) ? Reject::kTooLarge : Reject::kBadUtf8,
        who + ": model_id or learner_id is not a short UTF-8 string");
  if (w.parts() == 0 || w.parts() > kMaxWeightsParts)
    return Refuse(why, Reject::kBadValue, who + ": bad part count");
  if (w.part() >= w.parts()) return Refuse(why, Reject::kBadValue, who + ": part index out of range");
  if (w.tensors().size() > kMaxTensorsPerSet)
    return Refuse(why, Reject::kTooLarge, who + ": too many tensors");
  for (const auto& t : w.tensors()) {
    if (!GoodId(t.name()))
      return Refuse(why, Reject::kBadUtf8, who + ": a tensor name is not a short UTF-8 string");
    if (static_cast<uint64_t>(t.rows()) * t.cols() != t.values().size())
      return Refuse(why, Reject::kSizeMismatch, who + ": tensor " + t.name() + " is not rows×cols");
    if (static_cast<uint64_t>(t.row_offset()) + t.rows() > t.total_rows())
      return Refuse(why, Reject::kSizeMismatch,
                    who + ": tensor " + t.name() + " slice lies outside its rows");
    if (!AllFinite(t.values()))
      return Refuse(why, Reject::kNonFinite, who + ": tensor " + t.name() + " is not finite");
  }
  return Status::Ok();
}

size_t PartBytes(const wire::Weights& w) {
  size_t n = sizeof(wire::Weights);
  for (const auto& t : w.tensors())
    n += sizeof(wire::Tensor) + t.name().size() + sizeof(float) * t.values().size();
  return n;
}

// The parts of one set, in order, as whole tensors (slices must follow each other row by row).
Result<WeightsMsg> Join(const std::vector<std::optional<wire::Weights>>& parts, Reject* why) {
  const wire::Weights& first = *parts.front();
  const std::string who = "Weights '" + first.model_id() + "' v" + std::to_string(first.version());
  // Pass 1: the layout, without allocating.
  struct Layout {
    std::string name;
    uint32_t cols = 0, total_rows = 0, filled = 0;
  };
  std::vector<Layout> layout;
  std::vector<size_t> target;  // per slice, in order: its tensor in `layout`
  for (const auto& p : parts)
    for (const auto& t : p->tensors()) {
      const bool continues = !layout.empty() && layout.back().name == t.name() &&
                             layout.back().filled < layout.back().total_rows &&
                             t.row_offset() == layout.back().filled;
      if (continues) {
        if (t.cols() != layout.back().cols || t.total_rows() != layout.back().total_rows)
          return Refuse(why, Reject::kSizeMismatch,
                        who + ": slices of tensor " + t.name() + " disagree on its shape");
        layout.back().filled += t.rows();
        target.push_back(layout.size() - 1);
        continue;
      }
      if (!layout.empty() && layout.back().filled != layout.back().total_rows)
        return Refuse(why, Reject::kSizeMismatch,
                      who + ": tensor " + layout.back().name + " is missing rows");
      if (t.row_offset() != 0)
        return Refuse(why, Reject::kSizeMismatch, who + ": tensor " + t.name() + " does not start at row 0");
      if (layout.size() >= kMaxTensorsPerSet)
        return Refuse(why, Reject::kTooLarge, who + ": too many tensors");
      layout.push_back({t.name(), t.cols(), t.total_rows(), t.rows()});
      target.push_back(layout.size() - 1);
    }
  if (!layout.empty() && layout.back().filled != layout.back().total_rows)
    return Refuse(why, Reject::kSizeMismatch, who + ": tensor " + layout.back().name + " is missing rows");
  // Pass 2: copy (pass 1 checked that the slices cover every row of every tensor once).
  WeightsMsg m;
  m.model_id = first.model_id();
  m.learner_id = first.learner_id();
  m.epoch = first.epoch();
  m.weights.version = first.version();
  m.checksum = first.checksum();
  for (const auto& l : layout) {
    m.weights.names.push_back(l.name);
    m.weights.values.emplace_back(l.total_rows, l.cols);
  }
  size_t k = 0;
  for (const auto& p : parts)
    for (const auto& t : p->tensors()) {
      model::Mat<float>& dst = m.weights.values[target[k++]];
      if (!t.values().empty())
        std::memcpy(dst.data() + static_cast<size_t>(t.row_offset()) * t.cols(), t.values().data(),
                    sizeof(float) * t.values().size());
    }
  if (WeightsChecksum(m.weights) != m.checksum)
    return Refuse(why, Reject::kChecksum, who + ": checksum mismatch");
  return m;
}
}  // namespace

WeightsPlan PlanWeightsParts(const WeightsUpdate& w, size_t budget_floats) {
  budget_floats = std::max<size_t>(budget_floats, 1);
  WeightsPlan plan(1);
  size_t room = budget_floats;
  for (size_t i = 0; i < w.values.size(); ++i) {
    const auto& v = w.values[i];
    const size_t rows = static_cast<size_t>(v.rows()), cols = static_cast<size_t>(v.cols());
    if (rows == 0 || cols == 0) {
      plan.back().push_back({i, 0, static_cast<uint32_t>(rows)});
      continue;
    }
    size_t r = 0;
    while (r < rows) {
      if (room < cols && !plan.back().empty()) {
        plan.emplace_back();
        room = budget_floats;
      }
      const size_t take = std::min(rows - r, std::max<size_t>(1, room / cols));
      plan.back().push_back({i, static_cast<uint32_t>(r), static_cast<uint32_t>(take)});
      room -= std::min(room, take * cols);
      r += take;
    }
  }
  return plan;
}

WeightsPlan PlanWeightsParts(const WeightsUpdate& w) {
  size_t total = 0, widest_row = 1;
  for (const auto& v : w.values) {
    total += static_cast<size_t>(v.size());
    widest_row = std::max(widest_row, static_cast<size_t>(v.cols()));
  }
  // Rows do not split, so parts of an even budget can overflow into one more: grow until the
  // set fits, then pad with empty parts.
  size_t budget = std::max<size_t>(1, (total + kWeightsPartsPerSet - 1) / kWeightsPartsPerSet);
  for (;;) {
    WeightsPlan plan = PlanWeightsParts(w, budget);
    if (plan.size() <= kWeightsPartsPerSet) {
      plan.resize(kWeightsPartsPerSet);
      return plan;
    }
    budget += std::max(widest_row, budget / 8);
  }
}

void WeightsPartToWire(const WeightsMsg& m, const WeightsPlan& plan, uint32_t part, wire::Weights* out) {
  out->schema_version(kWireSchemaVersion);
  out->model_id(m.model_id);
  out->learner_id(m.learner_id);
  out->epoch(m.epoch);
  out->version(m.weights.version);
  out->checksum(m.checksum);
  out->part(part);
  out->parts(static_cast<uint32_t>(plan.size()));
  const auto& slices = plan[part];
  out->tensors().resize(slices.size());
  for (size_t k = 0; k < slices.size(); ++k) {
    const WeightsSlice& s = slices[k];
    const auto& v = m.weights.values[s.tensor];
    wire::Tensor& t = out->tensors()[k];
    t.name(m.weights.names[s.tensor]);
    t.rows(s.rows);
    t.cols(static_cast<uint32_t>(v.cols()));
    t.row_offset(s.row_begin);
    t.total_rows(static_cast<uint32_t>(v.rows()));
    const float* from = v.data() + static_cast<size_t>(s.row_begin) * static_cast<size_t>(v.cols());
    t.values().assign(from, from + static_cast<size_t>(s.rows) * static_cast<size_t>(v.cols()));
  }
}

std::optional<Result<WeightsMsg>> WeightsAssembler::Add(const wire::Weights& part, Reject* why) {
  if (Status st = CheckPart(part, why); !st.ok()) return Result<WeightsMsg>(st);
  const size_t bytes = PartBytes(part);
  if (bytes > kMaxSetBytes)
    return Result<WeightsMsg>(Refuse(why, Reject::kTooLarge, Who(part) + ": a part above the set limit"));
  auto it = models_.find(part.model_id());
  if (it == models_.end()) {
    MakeRoom();
    it = models_.emplace(part.model_id(), Model{}).first;
  }
  Model& m = it->second;
  m.touched = ++clock_;
  auto si = m.sets.begin();
  while (si != m.sets.end() && !(si->epoch == part.epoch() && si->version == part.version() &&
                                 si->checksum == part.checksum() && si->parts.size() == part.parts()))
    ++si;
  if (si == m.sets.end()) {
    if (m.sets.size() >= kSetsPerModel)
      Drop(&m, std::min_element(m.sets.begin(), m.sets.end(),
                                [](const Set& a, const Set& b) { return a.touched < b.touched; }));
    Set fresh;
    fresh.epoch = part.epoch();
    fresh.version = part.version();
    fresh.checksum = part.checksum();
    fresh.parts.resize(part.parts());
    si = m.sets.insert(m.sets.end(), std::move(fresh));
  }
  Set& s = *si;
  s.touched = clock_;
  auto& slot = s.parts[part.part()];
  if (slot) {
    s.bytes -= PartBytes(*slot);
    held_ -= PartBytes(*slot);
  } else {
    ++s.have;
  }
  if (s.bytes + bytes > kMaxSetBytes) {
    Drop(&m, si);
    return Result<WeightsMsg>(Refuse(why, Reject::kTooLarge, Who(part) + ": the set grows above its limit"));
  }
  slot = part;  // a republished set: the same bytes again
  s.bytes += bytes;
  held_ += bytes;
  while (held_ > kMaxHeldBytes && Evict(&s)) {
  }
  if (s.have < s.parts.size()) return std::nullopt;
  Result<WeightsMsg> whole = Join(s.parts, why);
  if (whole.ok()) m.delivered = true;
  Drop(&m, si);  // handed out (or refused): a republish starts a new set
  return whole;
}

size_t WeightsAssembler::sets() const {
  size_t n = 0;
  for (const auto& [id, m] : models_) n += m.sets.size();
  return n;
}

void WeightsAssembler::Drop(Model* m, std::list<Set>::iterator set) {
  held_ -= set->bytes;
  m->sets.erase(set);
}

void WeightsAssembler::MakeRoom() {
  while (models_.size() >= kMaxModels) {
    // A model that never completed a valid set goes first: parts a peer sends under ever new ids
    // cannot push out a model that agents follow. Then the least recently touched.
    auto victim = models_.begin();
    for (auto it = models_.begin(); it != models_.end(); ++it)
      if (std::make_pair(it->second.delivered, it->second.touched) <
          std::make_pair(victim->second.delivered, victim->second.touched))
        victim = it;
    for (const Set& s : victim->second.sets) held_ -= s.bytes;
    models_.erase(victim);
  }
}

bool WeightsAssembler::Evict(const Set* keep) {
  Model* vm = nullptr;
  std::list<Set>::iterator vi;
  for (auto& [id, m] : models_)
    for (auto j = m.sets.begin(); j != m.sets.end(); ++j) {
      if (&*j == keep || j->bytes == 0) continue;
      if (vm == nullptr ||
          std::make_pair(m.delivered, j->touched) < std::make_pair(vm->delivered, vi->touched)) {
        vm = &m;
        vi = j;
      }
    }
  if (vm == nullptr) return false;
  Drop(vm, vi);
  return true;
}

}  // namespace atena::dds
