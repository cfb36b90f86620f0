#include "common/memory/memory_codec.h"

#include <cmath>
#include <cstring>

namespace atena::memory {

namespace {

constexpr size_t kMaxString = 256;  // a viewpoint id, a scan or an object name
constexpr uint32_t kMaxSteps = 1024;

class Out {
 public:
  explicit Out(std::string* s) : s_(s) {}
  void U8(uint8_t v) { s_->push_back(static_cast<char>(v)); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>(v >> (8 * i)));
  }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i) U8(static_cast<uint8_t>(v >> (8 * i)));
  }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void F32(float v) {
    uint32_t b;
    std::memcpy(&b, &v, 4);
    U32(b);
  }
  void F64(double v) {
    uint64_t b;
    std::memcpy(&b, &v, 8);
    U64(b);
  }
  void Str(const std::string& v) {
    U32(static_cast<uint32_t>(v.size()));
    s_->append(v);
  }
  void Pos(const Position& p) {
    F64(p.x);
    F64(p.y);
    F64(p.z);
  }
  void Floats(const std::vector<float>& v) {
    U32(static_cast<uint32_t>(v.size()));
    for (float x : v) F32(x);
  }

 private:
  std::string* s_;
};

class In {
 public:
  In(std::string_view b, std::string what) : b_(b), what_(std::move(what)) {}
  Status error() const { return err_; }
  bool ok() const { return err_.ok(); }
  size_t left() const { return b_.size() - at_; }
  bool done() const { return at_ == b_.size(); }
  void Fail(const std::string& why) {
    if (err_.ok()) err_ = Status::Corruption(what_ + ": " + why + " at byte " + std::to_string(at_));
  }
  uint8_t U8() {
    if (!Need(1)) return 0;
    return static_cast<uint8_t>(b_[at_++]);
  }
  uint32_t U32() {
    if (!Need(4)) return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(b_[at_++])} << (8 * i);
    return v;
  }
  uint64_t U64() {
    if (!Need(8)) return 0;
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= uint64_t{static_cast<uint8_t>(b_[at_++])} << (8 * i);
    return v;
  }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  float F32() {
    const uint32_t b = U32();
    float v;
    std::memcpy(&v, &b, 4);
    return v;
  }
  double F64() {
    const uint64_t b = U64();
    double v;
    std::memcpy(&v, &b, 8);
    return v;
  }
  std::string Str(const char* field) {
    const uint32_t n = U32();
    if (!ok()) return {};
    if (n > kMaxString) {
      Fail(std::string(field) + " of " + std::to_string(n) + " bytes (at most " + std::to_string(kMaxString) +
           ")");
      return {};
    }
    if (!Need(n)) return {};
    std::string s(b_.substr(at_, n));
    at_ += n;
    return s;
  }
  Position Pos() { return {F64(), F64(), F64()}; }
  // A count of items of at least `min_bytes` each, at most `bound`.
  uint32_t Count(const char* field, uint32_t bound, size_t min_bytes) {
    const uint32_t n = U32();
    if (!ok()) return 0;
    if (n > bound) {
      Fail(std::string(field) + ": " + std::to_string(n) + " entries, more than the bound " +
           std::to_string(bound));
      return 0;
    }
    if (static_cast<uint64_t>(n) * min_bytes > left()) {
      Fail(std::string(field) + ": " + std::to_string(n) + " entries cannot fit in the " +
           std::to_string(left()) + " bytes left");
      return 0;
    }
    return n;
  }
  std::vector<float> Floats(const char* field, uint32_t bound) {
    const uint32_t n = Count(field, bound, 4);
    std::vector<float> v;
    v.reserve(n);
    for (uint32_t i = 0; i < n && ok(); ++i) v.push_back(F32());
    return v;
  }

 private:
  bool Need(size_t n) {
    if (!ok()) return false;
    if (left() < n) {
      Fail("truncated (" + std::to_string(n) + " bytes needed, " + std::to_string(left()) + " left)");
      return false;
    }
    return true;
  }
  std::string_view b_;
  size_t at_ = 0;
  std::string what_;
  Status err_;
};

void Header(Out* o, char kind) {
  o->U8('A');
  o->U8('H');
  o->U8('M');
  o->U8(static_cast<uint8_t>(kind));
  o->U8(kMemoryCodecVersion);
}

Status CheckHeader(In* in, char kind) {
  const uint8_t a = in->U8(), h = in->U8(), m = in->U8(), k = in->U8(), v = in->U8();
  if (!in->ok()) return in->error();
  if (a != 'A' || h != 'H' || m != 'M')
    return Status::Corruption("house memory: not a memory record (bad magic)");
  if (k != static_cast<uint8_t>(kind))
    return Status::Corruption(std::string("house memory: record kind '") + static_cast<char>(k) +
                              "', expected '" + kind + "'");
  if (v != kMemoryCodecVersion)
    return Status::Corruption("house memory: format version " + std::to_string(v) + ", this build reads " +
                              std::to_string(kMemoryCodecVersion));
  return Status::Ok();
}

void PutObjects(Out* o, const std::vector<SeenObject>& objs) {
  o->U32(static_cast<uint32_t>(objs.size()));
  for (const auto& x : objs) {
    o->I32(x.obj_id);
    o->Str(x.name);
    o->U64(x.views);
  }
}

std::vector<SeenObject> GetObjects(In* in, uint32_t bound) {
  const uint32_t n = in->Count("objects", bound, 16);
  std::vector<SeenObject> v;
  v.reserve(n);
  for (uint32_t i = 0; i < n && in->ok(); ++i) {
    SeenObject x;
    x.obj_id = in->I32();
    x.name = in->Str("object name");
    x.views = in->U64();
    v.push_back(std::move(x));
  }
  return v;
}

Provenance GetProvenance(In* in) {
  const uint8_t p = in->U8();
  if (p > static_cast<uint8_t>(Provenance::kLabelled)) in->Fail("unknown provenance " + std::to_string(p));
  return static_cast<Provenance>(p);
}

}  // namespace

std::string EncodeBuildingMemory(const BuildingMemory& m) {
  std::string s;
  Out o(&s);
  Header(&o, 'B');
  o.Str(m.scan());
  o.U64(m.version());
  o.U32(static_cast<uint32_t>(m.visited().size()));
  for (const auto& [id, v] : m.visited()) {
    o.Str(id);
    o.Pos(v.pos);
    o.U8(static_cast<uint8_t>(v.provenance));
    o.U32(static_cast<uint32_t>(v.visits.size()));
    for (uint64_t u : v.visits) o.U64(u);
    PutObjects(&o, v.objects);
    o.U32(static_cast<uint32_t>(v.edges.size()));
    for (const auto& e : v.edges) {
      o.Str(e.to);
      o.F32(e.length);
      o.U8(e.traversed ? 1 : 0);
    }
    o.Floats(v.image_summary);
  }
  o.U32(static_cast<uint32_t>(m.frontier().size()));
  for (const auto& [id, f] : m.frontier()) {
    o.Str(id);
    o.Pos(f.pos);
    o.U8(static_cast<uint8_t>(f.provenance));
  }
  return s;
}

Result<BuildingMemory> DecodeBuildingMemory(std::string_view bytes, const MemoryBounds& b) {
  In in(bytes, "house memory");
  ATENA_RETURN_IF_ERROR(CheckHeader(&in, 'B'));
  BuildingMemory m(in.Str("scan"));
  m.set_version(in.U64());
  const uint32_t nv = in.Count("visited viewpoints", static_cast<uint32_t>(b.max_viewpoints), 45);
  auto* visited = m.mutable_visited();
  for (uint32_t i = 0; i < nv && in.ok(); ++i) {
    std::string id = in.Str("viewpoint id");
    VisitedEntry v;
    v.pos = in.Pos();
    v.provenance = GetProvenance(&in);
    const uint32_t nu = in.Count("visits", static_cast<uint32_t>(b.max_visit_ids), 8);
    for (uint32_t j = 0; j < nu && in.ok(); ++j) v.visits.push_back(in.U64());
    v.objects = GetObjects(&in, static_cast<uint32_t>(b.max_objects));
    const uint32_t ne = in.Count("edges", static_cast<uint32_t>(b.max_neighbours), 9);
    for (uint32_t j = 0; j < ne && in.ok(); ++j) {
      MemoryEdge e;
      e.to = in.Str("edge target");
      e.length = in.F32();
      const uint8_t t = in.U8();
      if (t > 1) in.Fail("edge flag " + std::to_string(t));
      e.traversed = t == 1;
      v.edges.push_back(std::move(e));
    }
    v.image_summary = in.Floats("image summary", static_cast<uint32_t>(b.max_image_dim));
    if (in.ok() && !visited->emplace(std::move(id), std::move(v)).second) in.Fail("a viewpoint listed twice");
  }
  const uint32_t nf = in.Count("frontier viewpoints", static_cast<uint32_t>(b.max_viewpoints), 29);
  auto* frontier = m.mutable_frontier();
  for (uint32_t i = 0; i < nf && in.ok(); ++i) {
    std::string id = in.Str("frontier id");
    FrontierEntry f;
    f.pos = in.Pos();
    f.provenance = GetProvenance(&in);
    if (in.ok() && !frontier->emplace(std::move(id), f).second) in.Fail("a frontier viewpoint listed twice");
  }
  if (in.ok() && !in.done()) in.Fail(std::to_string(in.left()) + " bytes after the end");
  if (!in.ok()) return in.error();
  if (Status st = m.ValidateStructure(b); !st.ok()) return Status::Corruption(st.message());
  return m;
}

std::string EncodeEpisodeObservations(const EpisodeObservations& e) {
  std::string s;
  Out o(&s);
  Header(&o, 'E');
  o.U64(e.episode_uid);
  o.Str(e.scan);
  o.U32(static_cast<uint32_t>(e.steps.size()));
  for (const auto& st : e.steps) {
    o.Str(st.vp);
    o.Pos(st.pos);
    o.U32(static_cast<uint32_t>(st.neighbours.size()));
    for (const auto& n : st.neighbours) {
      o.Str(n.id);
      o.Pos(n.pos);
    }
    PutObjects(&o, st.objects);
    o.Floats(st.image_summary);
    o.Str(st.moved_to);
  }
  return s;
}

Result<EpisodeObservations> DecodeEpisodeObservations(std::string_view bytes, const MemoryBounds& b) {
  In in(bytes, "episode observations");
  ATENA_RETURN_IF_ERROR(CheckHeader(&in, 'E'));
  EpisodeObservations e;
  e.episode_uid = in.U64();
  e.scan = in.Str("scan");
  const uint32_t ns = in.Count("steps", kMaxSteps, 40);
  for (uint32_t i = 0; i < ns && in.ok(); ++i) {
    ViewpointObservation st;
    st.vp = in.Str("viewpoint id");
    st.pos = in.Pos();
    const uint32_t nn = in.Count("neighbours", static_cast<uint32_t>(b.max_neighbours) * 4, 28);
    for (uint32_t j = 0; j < nn && in.ok(); ++j) {
      SeenNeighbour n;
      n.id = in.Str("neighbour id");
      n.pos = in.Pos();
      st.neighbours.push_back(std::move(n));
    }
    st.objects = GetObjects(&in, static_cast<uint32_t>(b.max_objects) * 4);
    st.image_summary = in.Floats("image summary", static_cast<uint32_t>(b.max_image_dim));
    st.moved_to = in.Str("moved_to");
    e.steps.push_back(std::move(st));
  }
  if (in.ok() && !in.done()) in.Fail(std::to_string(in.left()) + " bytes after the end");
  if (!in.ok()) return in.error();
  if (e.scan.empty()) return Status::Corruption("episode observations: the building (scan) is empty");
  for (const auto& st : e.steps) {
    if (st.vp.empty()) return Status::Corruption("episode observations: a step without a viewpoint");
    for (float x : st.image_summary)
      if (!std::isfinite(x))
        return Status::Corruption("episode observations: image summary at " + st.vp + " is not finite");
    if (!std::isfinite(st.pos.x) || !std::isfinite(st.pos.y) || !std::isfinite(st.pos.z))
      return Status::Corruption("episode observations: position of " + st.vp + " is not finite");
    for (const auto& n : st.neighbours)
      if (!std::isfinite(n.pos.x) || !std::isfinite(n.pos.y) || !std::isfinite(n.pos.z))
        return Status::Corruption("episode observations: position of neighbour " + n.id + " is not finite");
  }
  return e;
}

}  // namespace atena::memory
