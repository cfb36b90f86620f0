#include "common/model/policy.h"

#include <cmath>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
Policy<T>::Policy(const PolicyConfig& c) : config_(c), params_(c.seed) {
  const int d = c.dim;
  embed_ = Embedding<T>(&params_, "embed", c.vocab_size, d, c.max_tokens);
  TransformerOptions topt;
  topt.dim = d;
  topt.num_heads = c.num_heads;
  topt.ffn_dim = c.ffn_dim;
  topt.activation = ActivationKind::kGelu;
  for (int l = 0; l < c.num_layers; ++l)
    encoder_.emplace_back(&params_, "encoder." + std::to_string(l), topt);
  cand_lin_ = Linear<T>(&params_, "cand.proj", c.candidate_dim, d);
  cand_ln_ = LayerNorm<T>(&params_, "cand.norm", d);
  h0_lin_ = Linear<T>(&params_, "state.init", d, d);
  gru_ = GRUCell<T>(&params_, "state.gru", 2 * d, d);
  cross_attn_ = MultiHeadAttention<T>(&params_, "xattn", d, c.num_heads);
  state_lin_ = Linear<T>(&params_, "state.fuse", 2 * d, d);
  state_ln_ = LayerNorm<T>(&params_, "state.norm", d);
  scorer_ = DotScorer<T>(&params_, "action_head", d, d);
  params_.SetGroup("action_head", kGroupHead);
  if (c.object_dim > 0) {
    obj_lin_ = Linear<T>(&params_, "ground.obj_proj", c.object_dim, d);
    obj_ln_ = LayerNorm<T>(&params_, "ground.obj_norm", d);
    ground_scorer_ = DotScorer<T>(&params_, "ground.head", d, d);
    params_.SetGroup("ground", kGroupHead);
  }
}

template <typename T>
void Policy<T>::Begin(std::span<const int> tokens, EpisodeCache* ep) const {
  ATENA_CHECK(!tokens.empty() && static_cast<int>(tokens.size()) <= config_.max_tokens);
  embed_.Forward(tokens, &ep->emb);
  ep->enc.resize(encoder_.size());
  const Mask none;
  const Mat<T>* x = &ep->emb.out;
  for (size_t l = 0; l < encoder_.size(); ++l) x = &encoder_[l].Forward(*x, none, &ep->enc[l]);
  cross_attn_.Encode(*x, none, &ep->memory);
  const Mat<T>& init = h0_lin_.Forward(x->row(0), &ep->h0_lin);
  ep->h0 = init.array().tanh().matrix();
  ep->num_steps = 0;
  ep->ground.active = false;
}

template <typename T>
const typename Policy<T>::StepCache& Policy<T>::Step(const MatRef<T>& features, const Mask& mask,
                                                     EpisodeCache* ep) const {
  const int d = config_.dim;
  const int t = ep->num_steps++;
  if (static_cast<int>(ep->steps.size()) <= t) ep->steps.resize(t + 1);
  StepCache& s = ep->steps[t];
  const int k = static_cast<int>(features.rows());
  cand_lin_.Forward(features, &s.cand_lin);
  const Mat<T>& cands = cand_ln_.Forward(s.cand_lin.y, &s.cand_ln);

  s.gru_in.resize(1, 2 * d);
  if (t == 0) {
    s.gru_in.leftCols(d).setZero();
  } else {
    const StepCache& prev = ep->steps[t - 1];
    ATENA_CHECK(prev.action >= 0);
    s.gru_in.leftCols(d) = prev.cand_ln.y.row(prev.action);
  }
  s.gru_in.rightCols(d) = cands.row(k - 1);
  const Mat<T>& h_prev = t == 0 ? ep->h0 : ep->steps[t - 1].gru.h;
  const Mat<T>& h = gru_.Forward(s.gru_in, h_prev, &s.gru);
  const Mat<T>& ctx = cross_attn_.Attend(h, ep->memory, &s.attn);

  s.state_in.resize(1, 2 * d);
  s.state_in.leftCols(d) = h;
  s.state_in.rightCols(d) = ctx;
  state_lin_.Forward(s.state_in, &s.state_lin);
  s.state_tanh = s.state_lin.y.array().tanh().matrix();
  const Mat<T>& state = state_ln_.Forward(s.state_tanh, &s.state_ln);

  const Vec<T>& logits = scorer_.Forward(state, cands, &s.scorer);
  MaskedSoftmax<T>(logits, mask, &s.softmax);
  s.entropy = MaskedEntropy(s.softmax);
  s.action = -1;
  return s;
}

template <typename T>
void Policy<T>::SetAction(int action, EpisodeCache* ep) const {
  ATENA_CHECK(ep->num_steps > 0);
  ep->steps[ep->num_steps - 1].action = action;
}

template <typename T>
const Vec<T>& Policy<T>::Ground(const MatRef<T>& objects, EpisodeCache* ep) const {
  ATENA_CHECK(config_.object_dim > 0 && ep->num_steps > 0);
  GroundCache& g = ep->ground;
  obj_lin_.Forward(objects, &g.obj_lin);
  const Mat<T>& o = obj_ln_.Forward(g.obj_lin.y, &g.obj_ln);
  g.active = true;
  return ground_scorer_.Forward(ep->steps[ep->num_steps - 1].state_ln.y, o, &g.scorer);
}

template <typename T>
void Policy<T>::Backward(const EpisodeCache& ep, const StepGrads& grads) {
  const int d = config_.dim;
  const int n = ep.num_steps;
  if (n == 0) return;
  typename MultiHeadAttention<T>::MemoryGrad mem_grad;
  mem_grad.Reset(ep.memory);
  for (int t = 0; t < n; ++t) {
    const StepCache& s = ep.steps[t];
    s.dcands.setZero(s.cand_ln.y.rows(), d);
  }
  Mat<T> ds, dtmp, du, dq, dgru_in, dh_prev, dh_next = Mat<T>::Zero(1, d), dground_state;
  if (ep.ground.active && grads.dground.size() > 0) {
    Mat<T> dobj, dobj_lin;
    ground_scorer_.Backward(ep.ground.scorer, grads.dground, &dground_state, &dobj);
    obj_ln_.Backward(ep.ground.obj_ln, dobj, &dobj_lin);
    obj_lin_.Backward(ep.ground.obj_lin, dobj_lin, nullptr);
  }
  for (int t = n - 1; t >= 0; --t) {
    const StepCache& s = ep.steps[t];
    const int k = static_cast<int>(s.cand_ln.y.rows());
    ds.setZero(1, d);
    if (t < static_cast<int>(grads.dlogits.size()) && grads.dlogits[t].size() > 0) {
      Mat<T> dc;
      scorer_.Backward(s.scorer, grads.dlogits[t], &ds, &dc);
      s.dcands += dc;
    }
    if (t < static_cast<int>(grads.dstate.size()) && grads.dstate[t].size() > 0) ds += grads.dstate[t];
    if (t == n - 1 && dground_state.size() > 0) ds += dground_state;

    state_ln_.Backward(s.state_ln, ds, &dtmp);
    dtmp.array() *= (T(1) - s.state_tanh.array().square());
    state_lin_.Backward(s.state_lin, dtmp, &du);
    Mat<T> dh = du.leftCols(d) + dh_next;
    cross_attn_.BackwardAttend(s.attn, ep.memory, du.rightCols(d), &dq, &mem_grad);
    dh += dq;
    gru_.Backward(s.gru, dh, &dgru_in, &dh_prev);
    dh_next = dh_prev;
    s.dcands.row(k - 1) += dgru_in.rightCols(d);
    if (t > 0) {
      const StepCache& prev = ep.steps[t - 1];
      prev.dcands.row(prev.action) += dgru_in.leftCols(d);
    }
    Mat<T> dcl;
    cand_ln_.Backward(s.cand_ln, s.dcands, &dcl);
    cand_lin_.Backward(s.cand_lin, dcl, nullptr);  // features are observations: no gradient needed
  }
  // h₋₁ = tanh(W₀ X[0]).
  Mat<T> dinit = dh_next.array() * (T(1) - ep.h0.array().square());
  Mat<T> dx0;
  h0_lin_.Backward(ep.h0_lin, dinit, &dx0);
  Mat<T> dx;
  cross_attn_.BackwardEncode(ep.memory, mem_grad, &dx);
  dx.row(0) += dx0;
  for (int l = static_cast<int>(encoder_.size()) - 1; l >= 0; --l) {
    Mat<T> dprev;
    encoder_[l].Backward(ep.enc[l], dx, &dprev);
    dx.swap(dprev);
  }
  embed_.Backward(ep.emb, dx);
}

template class Policy<float>;
template class Policy<double>;

}  // namespace atena::model
