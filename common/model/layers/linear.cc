#include "common/model/layers/linear.h"

namespace atena::model {

template <typename T>
Linear<T>::Linear(ParamSet<T>* params, const std::string& name, int in_dim, int out_dim, bool bias)
    : weight_(params->Add(name + ".weight", out_dim, in_dim, Init::kXavierUniform)),
      bias_(bias ? params->Add(name + ".bias", 1, out_dim, Init::kZeros) : nullptr) {}

template <typename T>
void Linear<T>::Apply(const MatRef<T>& x, Mat<T>* y) const {
  ATENA_CHECK(x.cols() == in_dim());
  y->resize(x.rows(), out_dim());
  y->noalias() = x * weight_->value.transpose();
  if (bias_ != nullptr) y->rowwise() += bias_->value.row(0);
}

template <typename T>
void Linear<T>::BackwardWithInput(const MatRef<T>& x, const MatRef<T>& dy, Mat<T>* dx) {
  ATENA_CHECK(dy.rows() == x.rows() && dy.cols() == out_dim());
  weight_->grad.noalias() += dy.transpose() * x;
  if (bias_ != nullptr) bias_->grad += dy.colwise().sum();
  if (dx != nullptr) {
    dx->resize(dy.rows(), in_dim());
    dx->noalias() = dy * weight_->value;
  }
}

template <typename T>
const Mat<T>& Linear<T>::Forward(const MatRef<T>& x, Cache* cache) const {
  cache->x = x;
  Apply(cache->x, &cache->y);
  return cache->y;
}

template <typename T>
void Linear<T>::Backward(const Cache& cache, const MatRef<T>& dy, Mat<T>* dx) {
  BackwardWithInput(cache.x, dy, dx);
}

template class Linear<float>;
template class Linear<double>;

}  // namespace atena::model
