// Synthetic per-view image features for the generated houses, so the image-feature path runs end
// to end without licensed data. What a view "shows" is a content vector: the objects truly
// visible in it (exact views, not the noisy BBox annotations), the type of the room the viewpoint
// is in, for a view that faces a navigable neighbour that neighbour's room and an open-passage
// cue, and the view's elevation. A fixed random projection (one per world seed) maps it to D
// dimensions, standing in for a frozen image encoder; sensor noise is added to every value.
// The camera shift (knob `camera`) makes unseen houses noisier and adds a per-house appearance
// offset (another building's lighting and materials) — see world_options.h.
#pragma once

#include <vector>

#include "common/data/view_features.h"
#include "common/world/world_generator.h"

namespace atena::world {

class ViewFeatureSynth {
 public:
  // REQUIRES dim >= 1.
  ViewFeatureSynth(const WorldOptions& options, int dim);
  int dim() const { return dim_; }
  // One record per included viewpoint of `g`, in viewpoint order. Deterministic: the house's own
  // stream, MixSeed(seed, "features/<scan>").
  std::vector<ViewFeatureRecord> ForHouse(const GeneratedHouse& g) const;

  static constexpr int kContentDim = 48;

 private:
  std::vector<float> Embedding(const std::string& label) const;  // unit, kContentDim
  WorldOptions options_;
  int dim_;
  std::vector<float> projection_;  // dim × kContentDim, row-major
};

}  // namespace atena::world
