#include "common/model/layers/softmax.h"

#include <cmath>
#include <limits>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
const Vec<T>& MaskedSoftmax(const VecRef<T>& logits, const Mask& mask, SoftmaxCache<T>* cache) {
  const Eigen::Index k = logits.size();
  ATENA_CHECK(mask.size() == 0 || mask.size() == k);
  if (mask.size() == 0) {
    cache->mask.setConstant(k, true);
  } else {
    cache->mask = mask;
  }
  const Mask& valid = cache->mask;
  cache->num_valid = static_cast<int>(valid.count());
  cache->probs.setZero(k);
  cache->log_probs.setZero(k);
  if (cache->num_valid == 0) return cache->probs;
  // select() keeps masked logits (possibly NaN) out of the max and the sum.
  const T max = valid.select(logits.array(), -std::numeric_limits<T>::infinity()).maxCoeff();
  const T sum = valid.select((logits.array() - max).exp(), T(0)).sum();
  // (z − max) − log Σ rather than z − (max + log Σ): the latter cancels digits when |max| is large.
  cache->log_probs.array() = valid.select((logits.array() - max) - std::log(sum), T(0));
  cache->probs.array() = valid.select(cache->log_probs.array().exp(), T(0));
  return cache->probs;
}

template <typename T>
void MaskedSoftmaxBackward(const SoftmaxCache<T>& cache, const VecRef<T>& dprobs, Vec<T>* dlogits) {
  ATENA_CHECK(dprobs.size() == cache.probs.size());
  const auto p = cache.probs.array();
  const T dot = cache.mask.select(p * dprobs.array(), T(0)).sum();
  dlogits->resize(p.size());
  dlogits->array() = cache.mask.select(p * (dprobs.array() - dot), T(0));
}

template <typename T>
T MaskedEntropy(const SoftmaxCache<T>& cache) {
  return -(cache.probs.array() * cache.log_probs.array()).sum();
}

template <typename T>
void MaskedEntropyBackward(const SoftmaxCache<T>& cache, T dentropy, Vec<T>* dlogits) {
  const T h = MaskedEntropy(cache);
  dlogits->resize(cache.probs.size());
  // Masked entries have p = 0 and log p = 0 stored, so the formula gives exactly 0 there.
  dlogits->array() = -dentropy * cache.probs.array() * (cache.log_probs.array() + h);
}

#define ATENA_INSTANTIATE(T)                                                                 \
  template const Vec<T>& MaskedSoftmax<T>(const VecRef<T>&, const Mask&, SoftmaxCache<T>*);  \
  template void MaskedSoftmaxBackward<T>(const SoftmaxCache<T>&, const VecRef<T>&, Vec<T>*); \
  template T MaskedEntropy<T>(const SoftmaxCache<T>&);                                       \
  template void MaskedEntropyBackward<T>(const SoftmaxCache<T>&, T, Vec<T>*);
ATENA_INSTANTIATE(float)
ATENA_INSTANTIATE(double)
#undef ATENA_INSTANTIATE

}  // namespace atena::model
