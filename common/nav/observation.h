// What the policy sees at a viewpoint, built the same way from real and synthetic data.
// Candidates are the navigable neighbours plus STOP (always last). A neighbour is described by the
// view bin facing it, STOP by the whole viewpoint, through one or both of:
//  - objects: the objects visible in that view (BBox annotations; for STOP, all visible from the
//    viewpoint), pooled through frozen per-category "visual" embeddings (visual_dim wide);
//  - image: that view's precomputed image feature (for STOP, the mean of the 36 views: the
//    panorama summary), image_dim wide (the feature file's D).
// then 7 geometry columns: log(1 + object count), sin/cos of relative heading and of elevation,
// the distance and the STOP flag. Row layout: [objects | image | geometry]; with objects only it
// is the layout every checkpoint before image features was trained on. A policy trained with the
// house memory reads a memory block after the geometry (common/memory/memory_features.h): the
// encoder leaves those columns zero and the rollout fills them.
#pragma once

#include <Eigen/Core>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/core/status.h"
#include "common/data/candidate_input.h"
#include "common/data/objects.h"
#include "common/data/view_feature_cache.h"
#include "common/graph/nav_graph.h"
#include "common/memory/memory_features.h"
#include "common/model/trajectory.h"

namespace atena {

struct Observation {
  std::vector<int> cand_vp;  // graph index per candidate; -1 for STOP (the last row)
  RowMatrixXf features;      // K × feature_dim
  int stop_index() const { return static_cast<int>(cand_vp.size()) - 1; }
};

// Objects at the current viewpoint offered to the REVERIE grounding head.
struct ObjectCandidates {
  std::vector<int> obj_ids;
  RowMatrixXf features;  // M × object_feature_dim
};

class ObservationEncoder {
 public:
  // `objects` may be null (no annotations: object features are zero). `images` is required when
  // `input` uses images (else ignored). Neither is owned; both must outlive the encoder.
  explicit ObservationEncoder(const ObjectIndex* objects, int visual_dim = 32,
                              CandidateInput input = CandidateInput::kObjects,
                              const ViewFeatureCache* images = nullptr);
  // The name embedder refers to this object: not copied or moved.
  ObservationEncoder(const ObservationEncoder&) = delete;
  ObservationEncoder& operator=(const ObservationEncoder&) = delete;

  CandidateInput input() const { return input_; }
  int visual_dim() const { return visual_dim_; }
  int image_dim() const { return image_dim_; }  // 0 when the input has no image part
  int feature_dim() const { return base_dim() + memory_.cols(); }
  // The row without the memory block: [objects | image | geometry].
  int base_dim() const { return object_cols() + image_dim_ + kGeomDims; }
  // Adds the memory block of layout `version` (0: none) to every row.
  void set_memory_version(uint32_t version);
  const memory::MemoryLayout& memory_layout() const { return memory_; }
  // The frozen category embedding as the memory's lookahead columns use it.
  const memory::NameEmbedder& name_embedder() const { return embedder_; }
  const ObjectIndex* objects() const { return objects_; }
  const ViewFeatureCache* images() const { return images_; }
  int object_feature_dim() const { return visual_dim_ + 1; }

  // `heading` is the agent's current heading (radians, Matterport convention). Errors: the
  // feature file's, for a viewpoint it lacks or cannot read (named by key).
  Result<Observation> Encode(const NavGraph& g, int vp, double heading) const;
  ObjectCandidates EncodeObjects(const NavGraph& g, int vp) const;

  // Frozen embedding of an object category: a unit vector drawn deterministically from the name,
  // standing in for a frozen image encoder (so words and visual features live in different spaces).
  Eigen::VectorXf CategoryEmbedding(const std::string& name) const;

 private:
  // log(1 + object count), sin/cos relative heading, sin/cos elevation, distance, is-stop flag.
  static constexpr int kGeomDims = 7;
  int object_cols() const { return UsesObjects(input_) ? visual_dim_ : 0; }
  // Embedding of `name`, from the table built at construction (computed on a miss).
  const Eigen::VectorXf& Embed(const std::string& name) const;
  const ObjectIndex* objects_;
  int visual_dim_;
  CandidateInput input_;
  const ViewFeatureCache* images_;
  int image_dim_;
  memory::MemoryLayout memory_;
  memory::NameEmbedder embedder_;
  std::unordered_map<std::string, Eigen::VectorXf> table_;  // read-only after construction
};

}  // namespace atena
