// One navigated episode as the agent records it: per step the candidates' features and ids, π, H(π),
// the state s_t and the chosen action — everything a learner needs to recompute the forward pass
// with its own weights — plus the path for the oracle, the console and the evaluator.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace atena {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct StepRecord {
  RowMatrixXf features;      // K × feature_dim (STOP last)
  std::vector<int> cand_vp;  // graph index per candidate, -1 for STOP
  Eigen::VectorXf probs;     // π over the K candidates
  float entropy = 0.0f;      // H(π)
  Eigen::VectorXf state;     // s_t (D)
  int action = -1;           // chosen candidate index
};

struct Trajectory {
  std::string instr_id;
  uint64_t policy_version = 0;  // weights version the agent navigated with
  // Version of the house memory the episode navigated with (0: none); its memory inputs are in
  // each step's features (the memory block), so a learner's replay needs nothing else.
  uint64_t memory_version = 0;
  std::string scan;
  std::vector<int> tokens;
  std::vector<StepRecord> steps;
  std::vector<int> path;  // graph indices, start first (consecutive entries differ)
  // The heading the episode started with (radians, Matterport convention): with the path it fixes
  // every heading the agent had, which the console's step-by-step account needs.
  double start_heading = 0.0;
  bool stopped = false;  // chose STOP (false: hit the step limit)
  // REVERIE grounding at the final viewpoint.
  std::vector<int> obj_ids;
  RowMatrixXf objects;
  Eigen::VectorXf ground_probs;
  int pred_obj_id = -1;

  float mean_entropy() const {
    if (steps.empty()) return 0.0f;
    double s = 0;
    for (const auto& st : steps) s += st.entropy;
    return static_cast<float>(s / steps.size());
  }
};

}  // namespace atena
