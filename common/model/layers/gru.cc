#include "common/model/layers/gru.h"

#include "common/core/check.h"

namespace atena::model {

template <typename T>
GRUCell<T>::GRUCell(ParamSet<T>* params, const std::string& name, int input_dim, int hidden_dim)
    : w_ih_(params->Add(name + ".weight_ih", 3 * hidden_dim, input_dim, Init::kXavierUniform)),
      w_hh_(params->Add(name + ".weight_hh", 3 * hidden_dim, hidden_dim, Init::kXavierUniform)),
      b_ih_(params->Add(name + ".bias_ih", 1, 3 * hidden_dim, Init::kZeros)),
      b_hh_(params->Add(name + ".bias_hh", 1, 3 * hidden_dim, Init::kZeros)) {}

template <typename T>
const Mat<T>& GRUCell<T>::Forward(const MatRef<T>& x, const MatRef<T>& h_prev, Cache* c) const {
  const int hd = hidden_dim();
  ATENA_CHECK(x.cols() == input_dim() && h_prev.cols() == hd && x.rows() == h_prev.rows());
  const Eigen::Index b = x.rows();
  c->x = x;
  c->h_prev = h_prev;
  // dgi/dgh double as the gate pre-activation buffers here; Backward overwrites them.
  Mat<T>& gi = c->dgi;
  Mat<T>& gh = c->dgh;
  gi.resize(b, 3 * hd);
  gh.resize(b, 3 * hd);
  gi.noalias() = c->x * w_ih_->value.transpose();
  gi.rowwise() += b_ih_->value.row(0);
  gh.noalias() = c->h_prev * w_hh_->value.transpose();
  gh.rowwise() += b_hh_->value.row(0);
  c->r = (gi.leftCols(hd) + gh.leftCols(hd)).array().logistic();
  c->z = (gi.middleCols(hd, hd) + gh.middleCols(hd, hd)).array().logistic();
  c->gh_n = gh.rightCols(hd);
  c->n = (gi.rightCols(hd).array() + c->r.array() * c->gh_n.array()).tanh();
  c->h = c->n + (c->z.array() * (c->h_prev - c->n).array()).matrix();
  return c->h;
}

template <typename T>
void GRUCell<T>::Backward(const Cache& c, const MatRef<T>& dh, Mat<T>* dx, Mat<T>* dh_prev) {
  const int hd = hidden_dim();
  const Eigen::Index b = c.h.rows();
  ATENA_CHECK(dh.rows() == b && dh.cols() == hd);
  Mat<T>& dgi = c.dgi;
  Mat<T>& dgh = c.dgh;
  dgi.resize(b, 3 * hd);
  dgh.resize(b, 3 * hd);
  const auto r = c.r.array();
  const auto z = c.z.array();
  const auto n = c.n.array();
  const auto d = dh.array();
  // n gate: d(pre_n) = dh ⊙ (1 − z) ⊙ (1 − n²); the hidden half is gated by r.
  dgi.rightCols(hd).array() = d * (T(1) - z) * (T(1) - n.square());
  dgh.rightCols(hd).array() = dgi.rightCols(hd).array() * r;
  // r gate: d(pre_r) = d(pre_n) ⊙ gh_n ⊙ r(1 − r).
  dgi.leftCols(hd).array() = dgi.rightCols(hd).array() * c.gh_n.array() * r * (T(1) - r);
  // z gate: d(pre_z) = dh ⊙ (h_prev − n) ⊙ z(1 − z).
  dgi.middleCols(hd, hd).array() = d * (c.h_prev.array() - n) * z * (T(1) - z);
  dgh.leftCols(2 * hd) = dgi.leftCols(2 * hd);

  w_ih_->grad.noalias() += dgi.transpose() * c.x;
  w_hh_->grad.noalias() += dgh.transpose() * c.h_prev;
  b_ih_->grad += dgi.colwise().sum();
  b_hh_->grad += dgh.colwise().sum();
  if (dx != nullptr) {
    dx->resize(b, input_dim());
    dx->noalias() = dgi * w_ih_->value;
  }
  if (dh_prev != nullptr) {
    dh_prev->resize(b, hd);
    *dh_prev = (d * z).matrix();
    dh_prev->noalias() += dgh * w_hh_->value;
  }
}

template class GRUCell<float>;
template class GRUCell<double>;

}  // namespace atena::model
