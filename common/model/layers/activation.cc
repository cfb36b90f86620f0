#include "common/model/layers/activation.h"

#include "common/core/check.h"

namespace atena::model {
namespace {

template <typename T>
constexpr T kGeluC = T(0.7978845608028653558798921198687637);  // sqrt(2/π)
template <typename T>
constexpr T kGeluA = T(0.044715);

}  // namespace

template <typename T>
void ApplyActivation(ActivationKind kind, const MatRef<T>& x, Mat<T>* y) {
  y->resize(x.rows(), x.cols());
  const auto xa = x.array();
  auto ya = y->array();
  switch (kind) {
    case ActivationKind::kIdentity:
      ya = xa;
      return;
    case ActivationKind::kRelu:
      ya = xa.max(T(0));
      return;
    case ActivationKind::kGelu:
      ya = T(0.5) * xa * (T(1) + (kGeluC<T> * (xa + kGeluA<T> * xa.cube())).tanh());
      return;
    case ActivationKind::kTanh:
      ya = xa.tanh();
      return;
    case ActivationKind::kSigmoid:
      // logistic() is Eigen's overflow-safe vectorised sigmoid.
      ya = xa.logistic();
      return;
  }
}

template <typename T>
void ActivationBackward(ActivationKind kind, const MatRef<T>& x, const MatRef<T>& y, const MatRef<T>& dy,
                        Mat<T>* dx) {
  ATENA_CHECK(x.rows() == dy.rows() && x.cols() == dy.cols());
  dx->resize(dy.rows(), dy.cols());
  const auto xa = x.array();
  const auto ya = y.array();
  const auto da = dy.array();
  auto out = dx->array();
  switch (kind) {
    case ActivationKind::kIdentity:
      out = da;
      return;
    case ActivationKind::kRelu:
      out = (xa > T(0)).select(da, T(0));
      return;
    case ActivationKind::kGelu: {
      // Recomputing tanh is cheaper than caching it: the FFN GEMMs dominate and the cache stays small.
      const auto t = (kGeluC<T> * (xa + kGeluA<T> * xa.cube())).tanh();
      out = da * (T(0.5) * (T(1) + t) +
                  T(0.5) * xa * (T(1) - t.square()) * kGeluC<T> * (T(1) + T(3) * kGeluA<T> * xa.square()));
      return;
    }
    case ActivationKind::kTanh:
      out = da * (T(1) - ya.square());
      return;
    case ActivationKind::kSigmoid:
      out = da * ya * (T(1) - ya);
      return;
  }
}

template <typename T>
const Mat<T>& Activation<T>::Forward(const MatRef<T>& x, Cache* cache) const {
  cache->x = x;
  ApplyActivation<T>(kind_, cache->x, &cache->y);
  return cache->y;
}

template <typename T>
void Activation<T>::Backward(const Cache& cache, const MatRef<T>& dy, Mat<T>* dx) const {
  ActivationBackward<T>(kind_, cache.x, cache.y, dy, dx);
}

template void ApplyActivation<float>(ActivationKind, const MatRef<float>&, Mat<float>*);
template void ApplyActivation<double>(ActivationKind, const MatRef<double>&, Mat<double>*);
template void ActivationBackward<float>(ActivationKind, const MatRef<float>&, const MatRef<float>&,
                                        const MatRef<float>&, Mat<float>*);
template void ActivationBackward<double>(ActivationKind, const MatRef<double>&, const MatRef<double>&,
                                         const MatRef<double>&, Mat<double>*);
template class Activation<float>;
template class Activation<double>;

}  // namespace atena::model
