// What the policy reads from the house memory: a block of columns appended to every candidate's
// feature row, [base row | memory block]. Computed from the building's memory as it was when the
// episode began (the episode's own observations enter the memory when it ends), the instruction,
// and the current observation's candidate ids and edge lengths — never from the navigation graph
// or the object index: distances are shortest paths on the explored subgraph (visited viewpoints,
// their observed edges, and the frontier they lead to) joined to the current viewpoint's edges.
//
// Layout version 1, per candidate c (STOP: c = the current viewpoint):
//   0  c was stood at in an earlier episode
//   1  log(1 + visits of c) / log(33)
//   2  c is frontier (seen as a candidate, never stood at)
//   3  c is unknown to the memory
//   4  an object remembered at c is named by the instruction's goal phrase (its last object mention)
//   5  share of the instruction's named objects remembered at c
//   6  explored-graph distance to the nearest goal-phrase viewpoint gained by going to c, / 3 m,
//      clipped to [-1, 1] (0 for STOP and where either distance is unknown)
//   7  a goal-phrase viewpoint is reachable on the explored graph from here
//   8  exp(-distance from c to the nearest goal-phrase viewpoint / 5 m) (0 when unreachable)
//   9  log(1 + visited viewpoints of the building) / log(257): how well the building is known
//  10  an agent took the edge from here to c before
//  11-12  reserved for goals a person labelled (0 in version 1)
//  then object_cols: the mean category embedding of the objects remembered at c (0 if none), and
//  image_cols: the image summary remembered at c (0 if none).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/memory/house_memory.h"

namespace atena::memory {

inline constexpr uint32_t kMemoryLayoutVersion = 1;
inline constexpr int kMemoryScalarCols = 13;
inline constexpr int kLabelledGoalCols[2] = {11, 12};

struct MemoryLayout {
  uint32_t version = 0;  // 0: no memory block
  int object_cols = 0;   // visual_dim when the candidate input has objects
  int image_cols = 0;    // image_dim when it has image features
  int cols() const { return version == 0 ? 0 : kMemoryScalarCols + object_cols + image_cols; }
};

// A category's frozen embedding (the encoder's), object_cols wide.
using NameEmbedder = std::function<Eigen::VectorXf(const std::string&)>;

class EpisodeMemory {
 public:
  // `view` may be null (nothing remembered yet). Neither `view` nor `embed` is owned; both must
  // outlive this object. `extra_vocabulary`: object names recognised in instructions besides the
  // names the memory holds (the detector's fixed label set, not anything of this building).
  EpisodeMemory(const BuildingMemory* view, const std::string& instruction, const MemoryLayout& layout,
                const NameEmbedder* embed, const std::vector<std::string>* extra_vocabulary = nullptr);

  // Fills `block` (K × layout.cols(), K = cand_ids.size() + 1, STOP last) for the agent standing
  // at `current` with neighbour candidates `cand_ids` at edge lengths `cand_lengths` (metres).
  void Fill(const std::string& current, const std::vector<std::string>& cand_ids,
            const std::vector<double>& cand_lengths,
            Eigen::Ref<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> block) const;

  // For tests and diagnostics.
  const std::vector<std::string>& goal_names() const { return goal_names_; }
  const std::vector<std::string>& landmark_names() const { return landmark_names_; }
  // Explored-graph distance from `vp` to the nearest goal-phrase viewpoint (infinity if none).
  double goal_distance(const std::string& vp) const;

 private:
  const BuildingMemory* view_;
  MemoryLayout layout_;
  const NameEmbedder* embed_;
  std::vector<std::string> goal_names_, landmark_names_;
  std::unordered_map<std::string, bool> goal_at_;       // visited vp → goal phrase object there
  std::unordered_map<std::string, float> landmark_at_;  // visited vp → share of named objects
  std::unordered_map<std::string, double> goal_dist_;   // explored node → distance to the goal set
  mutable std::unordered_map<std::string, Eigen::VectorXf> bag_;  // pooled embeddings, lazily
};

}  // namespace atena::memory
