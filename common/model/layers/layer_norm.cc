#include "common/model/layers/layer_norm.h"

#include <cmath>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
LayerNorm<T>::LayerNorm(ParamSet<T>* params, const std::string& name, int dim, T eps)
    : gamma_(params->Add(name + ".weight", 1, dim, Init::kOnes, 0.0, std::string(kGroupNorm))),
      beta_(params->Add(name + ".bias", 1, dim, Init::kZeros, 0.0, std::string(kGroupNorm))),
      eps_(eps) {}

template <typename T>
const Mat<T>& LayerNorm<T>::Forward(const MatRef<T>& x, Cache* cache) const {
  ATENA_CHECK(x.cols() == dim());
  const Eigen::Index rows = x.rows();
  cache->xhat.resize(rows, x.cols());
  cache->rstd.resize(rows);
  cache->y.resize(rows, x.cols());
  const auto g = gamma_->value.row(0).array();
  const auto b = beta_->value.row(0).array();
  for (Eigen::Index i = 0; i < rows; ++i) {
    const T mean = x.row(i).mean();
    // Two-pass variance: the one-pass E[x²] − E[x]² loses all precision in float when |mean| ≫ std.
    auto xc = cache->xhat.row(i).array();
    xc = x.row(i).array() - mean;
    const T rstd = T(1) / std::sqrt(xc.square().mean() + eps_);
    xc *= rstd;
    cache->rstd(i) = rstd;
    cache->y.row(i).array() = xc * g + b;
  }
  return cache->y;
}

template <typename T>
void LayerNorm<T>::Backward(const Cache& cache, const MatRef<T>& dy, Mat<T>* dx) {
  ATENA_CHECK(dy.rows() == cache.xhat.rows() && dy.cols() == dim());
  gamma_->grad.row(0).array() += (dy.array() * cache.xhat.array()).colwise().sum();
  beta_->grad.row(0) += dy.colwise().sum();
  if (dx == nullptr) return;
  dx->resize(dy.rows(), dy.cols());
  const auto g = gamma_->value.row(0).array();
  for (Eigen::Index i = 0; i < dy.rows(); ++i) {
    const auto xh = cache.xhat.row(i).array();
    auto out = dx->row(i).array();
    out = dy.row(i).array() * g;  // dL/dxhat
    const T mean_d = out.mean();
    const T mean_dx = (out * xh).mean();
    out = cache.rstd(i) * (out - mean_d - xh * mean_dx);
  }
}

template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace atena::model
