#include "common/nav/rollout.h"

#include <optional>

#include "common/core/check.h"
#include "common/graph/geometry.h"

namespace atena {

int TeacherAction(const NavGraph& g, const Observation& obs, int vp, int goal) {
  if (vp == goal) return obs.stop_index();
  const int hop = g.next_hop(vp, goal);
  for (int j = 0; j < obs.stop_index(); ++j)
    if (obs.cand_vp[j] == hop) return j;
  return obs.stop_index();  // unreachable goal: stopping is the only sensible teacher
}

namespace {

int Argmax(const Eigen::VectorXf& p) {
  int best = 0;
  for (int j = 1; j < p.size(); ++j)
    if (p[j] > p[best]) best = j;
  return best;
}

int Sample(const Eigen::VectorXf& p, model::Rng* rng) {
  double u = rng->Uniform(), acc = 0;
  for (int j = 0; j < p.size(); ++j) {
    acc += p[j];
    if (u < acc) return j;
  }
  return static_cast<int>(p.size()) - 1;
}

}  // namespace

Status Rollout(const model::Policy<float>& policy, const NavContext& ctx, const NavGraph& g,
               const Episode& episode, const RolloutOptions& opt, model::Rng* rng,
               model::Policy<float>::EpisodeCache* ep, Trajectory* out, std::vector<int>* teacher) {
  out->instr_id = episode.instr_id;
  out->scan = episode.scan;
  out->tokens = ctx.tokenizer->Encode(episode.instruction);
  out->steps.clear();
  out->path.clear();
  out->stopped = false;
  out->obj_ids.clear();
  out->pred_obj_id = -1;
  if (teacher) teacher->clear();
  int vp = g.index_of(episode.path.front());
  const int goal = g.index_of(episode.path.back());
  ATENA_CHECK(vp >= 0 && goal >= 0);
  double heading = episode.heading;
  out->start_heading = episode.heading;
  out->path.push_back(vp);
  policy.Begin(out->tokens, ep);
  const model::Mask all_valid;
  const memory::MemoryLayout& layout = ctx.encoder->memory_layout();
  std::optional<memory::EpisodeMemory> empty_memory;
  const memory::EpisodeMemory* mem = opt.memory;
  if (layout.cols() > 0 && mem == nullptr)
    mem = &empty_memory.emplace(nullptr, episode.instruction, layout, &ctx.encoder->name_embedder());
  std::vector<std::string> cand_ids;
  std::vector<double> cand_lengths;
  for (int t = 0; t < opt.max_steps; ++t) {
    ATENA_ASSIGN_OR_RETURN_WITH(auto encoded, ctx.encoder->Encode(g, vp, heading),
                                "episode " + episode.instr_id);
    Observation obs = std::move(encoded);
    if (layout.cols() > 0) {
      cand_ids.clear();
      cand_lengths.clear();
      for (int j = 0; j < obs.stop_index(); ++j) {
        cand_ids.push_back(g.id(obs.cand_vp[j]));
        cand_lengths.push_back(g.euclidean(vp, obs.cand_vp[j]));
      }
      mem->Fill(g.id(vp), cand_ids, cand_lengths, obs.features.rightCols(layout.cols()));
    }
    const auto& step = policy.Step(obs.features, all_valid, ep);
    const int expert = TeacherAction(g, obs, vp, goal);
    if (teacher) teacher->push_back(expert);
    const Eigen::VectorXf& probs = step.softmax.probs;
    int a = Argmax(probs);
    if (opt.mode == ActionMode::kSample) {
      a = Sample(probs, rng);
    } else if (opt.mode == ActionMode::kTeacherMix) {
      a = rng->Uniform() < opt.teacher_prob ? expert : Sample(probs, rng);
    }
    policy.SetAction(a, ep);
    const bool stop = a == obs.stop_index();
    const int next = stop ? vp : obs.cand_vp[a];
    if (opt.record) {
      StepRecord rec;
      rec.probs = probs;
      rec.entropy = step.entropy;
      rec.state = step.state_ln.y.row(0).transpose();
      rec.action = a;
      rec.cand_vp = std::move(obs.cand_vp);
      rec.features = std::move(obs.features);
      out->steps.push_back(std::move(rec));
    }
    if (stop) {
      out->stopped = true;
      break;
    }
    heading = HeadingTo(g.position(vp), g.position(next));
    vp = next;
    out->path.push_back(vp);
  }
  if (opt.ground && policy.config().object_dim > 0) {
    ObjectCandidates oc = ctx.encoder->EncodeObjects(g, vp);
    if (!oc.obj_ids.empty()) {
      const auto& logits = policy.Ground(oc.features, ep);
      int best = 0;
      for (int j = 1; j < logits.size(); ++j)
        if (logits[j] > logits[best]) best = j;
      out->pred_obj_id = oc.obj_ids[best];
      out->ground_probs = (logits.array() - logits.maxCoeff()).exp();
      out->ground_probs /= out->ground_probs.sum();
      out->obj_ids = std::move(oc.obj_ids);
      out->objects = std::move(oc.features);
    }
  }
  return Status::Ok();
}

}  // namespace atena
