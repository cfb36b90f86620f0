#include "common/world/view_feature_synth.h"

#include <cmath>

#include "common/graph/geometry.h"
#include "common/world/random.h"
#include "common/world/room_catalog.h"

namespace atena::world {
namespace {

// How strongly each part of the content shows (the object part has norm ~1 per object).
constexpr float kRoomWeight = 0.8f;
constexpr float kNeighbourRoomWeight = 0.6f;
constexpr float kPassageWeight = 0.5f;
constexpr float kElevationWeight = 0.4f;

void AddScaled(std::vector<float>* acc, const std::vector<float>& v, float w) {
  for (size_t i = 0; i < v.size(); ++i) (*acc)[i] += w * v[i];
}

}  // namespace

ViewFeatureSynth::ViewFeatureSynth(const WorldOptions& options, int dim) : options_(options), dim_(dim) {
  Rng rng(MixSeed(options.seed, "features/projection"));
  projection_.resize(static_cast<size_t>(dim) * kContentDim);
  for (float& p : projection_) p = static_cast<float>(rng.Normal());
}

std::vector<float> ViewFeatureSynth::Embedding(const std::string& label) const {
  Rng rng(MixSeed(options_.seed, "features/embedding/" + label));
  std::vector<float> v(kContentDim);
  double norm = 0;
  for (float& x : v) {
    x = static_cast<float>(rng.Normal());
    norm += static_cast<double>(x) * x;
  }
  const float inv = static_cast<float>(1.0 / std::sqrt(std::max(norm, 1e-12)));
  for (float& x : v) x *= inv;
  return v;
}

std::vector<ViewFeatureRecord> ViewFeatureSynth::ForHouse(const GeneratedHouse& g) const {
  const world::House& h = g.house;
  const ShiftStrengths s = StrengthsFor(options_.shift, g.unseen);
  Rng rng(MixSeed(options_.seed, "features/" + h.scan));
  std::vector<float> offset(dim_, 0.0f);
  for (float& b : offset) b = static_cast<float>(rng.Normal(0.0, s.appearance_shift_sd));

  std::vector<std::vector<int>> neighbours(h.vps.size());
  for (const auto& [a, b] : h.edges) {
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  std::vector<std::vector<float>> elevation(kNumElevations);
  for (int e = 0; e < kNumElevations; ++e) elevation[e] = Embedding("elevation/" + std::to_string(e));
  const std::vector<float> passage = Embedding("passage");
  auto room_embedding = [&](int room) {
    return Embedding("room/" + (room >= 0 ? RoomInfo(h.rooms[room].type).name : std::string("none")));
  };

  std::vector<ViewFeatureRecord> out;
  std::vector<std::vector<float>> content(kNumViews, std::vector<float>(kContentDim));
  std::vector<std::vector<float>> objects(kNumViews, std::vector<float>(kContentDim));
  for (size_t v = 0; v < h.vps.size(); ++v) {
    const HouseViewpoint& vp = h.vps[v];
    if (!vp.included) continue;
    const std::vector<float> own_room = room_embedding(vp.room);
    for (int view = 0; view < kNumViews; ++view) {
      std::fill(content[view].begin(), content[view].end(), 0.0f);
      std::fill(objects[view].begin(), objects[view].end(), 0.0f);
      AddScaled(&content[view], own_room, kRoomWeight);
      AddScaled(&content[view], elevation[view / kNumHeadings], kElevationWeight);
    }
    std::vector<int> objects_in(kNumViews, 0);
    for (const ObjectView& o : g.views[v]) {
      const std::vector<float> e = Embedding("object/" + o.name);
      for (int view : o.visible_pos) {
        if (view < 0 || view >= kNumViews) continue;
        AddScaled(&objects[view], e, 1.0f);
        ++objects_in[view];
      }
    }
    for (int n : neighbours[v]) {
      if (!h.vps[n].included) continue;
      const int view =
          ViewIndex(HeadingTo(vp.position, h.vps[n].position), ElevationTo(vp.position, h.vps[n].position));
      AddScaled(&content[view], passage, kPassageWeight);
      if (h.vps[n].room != vp.room)
        AddScaled(&content[view], room_embedding(h.vps[n].room), kNeighbourRoomWeight);
    }
    ViewFeatureRecord r;
    r.scan = h.scan;
    r.viewpoint = vp.image_id;
    r.values.resize(static_cast<size_t>(kNumViews) * dim_);
    for (int view = 0; view < kNumViews; ++view) {
      // Many objects in a view should not drown the room: their sum is scaled to grow like √count.
      if (objects_in[view] > 0)
        AddScaled(&content[view], objects[view], 1.0f / std::sqrt(static_cast<float>(objects_in[view])));
      float* f = r.values.data() + static_cast<size_t>(view) * dim_;
      for (int i = 0; i < dim_; ++i) {
        const float* p = projection_.data() + static_cast<size_t>(i) * kContentDim;
        float acc = 0.0f;
        for (int c = 0; c < kContentDim; ++c) acc += p[c] * content[view][c];
        f[i] = acc + offset[i] + static_cast<float>(rng.Normal(0.0, s.feature_noise_sd));
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace atena::world
