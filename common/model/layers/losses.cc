#include "common/model/layers/losses.h"

#include <algorithm>
#include <cmath>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
T MaskedCrossEntropy(const SoftmaxCache<T>& softmax, int target, Vec<T>* dlogits) {
  ATENA_CHECK(target >= 0 && target < softmax.probs.size() && softmax.mask(target));
  if (dlogits != nullptr) {
    *dlogits = softmax.probs;
    (*dlogits)(target) -= T(1);
  }
  return -softmax.log_probs(target);
}

template <typename T>
T MaskedCrossEntropy(const VecRef<T>& logits, const Mask& mask, int target, Vec<T>* dlogits) {
  SoftmaxCache<T> softmax;
  MaskedSoftmax<T>(logits, mask, &softmax);
  return MaskedCrossEntropy<T>(softmax, target, dlogits);
}

template <typename T>
T BceWithLogits(T logit, T target, T* dlogit) {
  if (dlogit != nullptr) *dlogit = T(1) / (T(1) + std::exp(-logit)) - target;
  return std::max(logit, T(0)) - logit * target + std::log1p(std::exp(-std::abs(logit)));
}

template <typename T>
T BceWithLogits(const VecRef<T>& logits, const VecRef<T>& targets, const Mask& mask, Vec<T>* dlogits) {
  ATENA_CHECK(targets.size() == logits.size() && (mask.size() == 0 || mask.size() == logits.size()));
  if (dlogits != nullptr) dlogits->setZero(logits.size());
  T loss = T(0);
  for (Eigen::Index i = 0; i < logits.size(); ++i) {
    if (mask.size() != 0 && !mask(i)) continue;
    loss += BceWithLogits<T>(logits(i), targets(i), dlogits != nullptr ? &(*dlogits)(i) : nullptr);
  }
  return loss;
}

#define ATENA_INSTANTIATE(T)                                                     \
  template T MaskedCrossEntropy<T>(const VecRef<T>&, const Mask&, int, Vec<T>*); \
  template T MaskedCrossEntropy<T>(const SoftmaxCache<T>&, int, Vec<T>*);        \
  template T BceWithLogits<T>(T, T, T*);                                         \
  template T BceWithLogits<T>(const VecRef<T>&, const VecRef<T>&, const Mask&, Vec<T>*);
ATENA_INSTANTIATE(float)
ATENA_INSTANTIATE(double)
#undef ATENA_INSTANTIATE

}  // namespace atena::model
