#include "common/model/layers/scorer.h"

#include <cmath>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
DotScorer<T>::DotScorer(ParamSet<T>* params, const std::string& name, int state_dim, int candidate_dim,
                        bool bias)
    : proj_(params, name + ".proj", state_dim, candidate_dim, bias),
      scale_(T(1) / std::sqrt(static_cast<T>(candidate_dim))) {}

template <typename T>
const Vec<T>& DotScorer<T>::Forward(const MatRef<T>& state, const MatRef<T>& candidates, Cache* c) const {
  ATENA_CHECK(state.rows() == 1 && candidates.cols() == candidate_dim());
  const Mat<T>& u = proj_.Forward(state, &c->proj);
  c->candidates = candidates;
  c->logits.resize(candidates.rows());
  // Scaling after the product keeps Eigen's GEMV free of a temporary for a scaled operand.
  c->logits.noalias() = c->candidates * u.row(0).transpose();
  c->logits *= scale_;
  return c->logits;
}

template <typename T>
void DotScorer<T>::Backward(const Cache& c, const VecRef<T>& dlogits, Mat<T>* dstate, Mat<T>* dcandidates) {
  ATENA_CHECK(dlogits.size() == c.candidates.rows());
  c.dproj.resize(1, candidate_dim());
  c.dproj.row(0).noalias() = dlogits.transpose() * c.candidates;
  c.dproj *= scale_;
  if (dcandidates != nullptr) {
    dcandidates->resize(c.candidates.rows(), c.candidates.cols());
    dcandidates->noalias() = dlogits * c.proj.y.row(0);
    *dcandidates *= scale_;
  }
  proj_.Backward(c.proj, c.dproj, dstate);
}

template class DotScorer<float>;
template class DotScorer<double>;

}  // namespace atena::model
