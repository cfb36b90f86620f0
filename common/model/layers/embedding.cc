#include "common/model/layers/embedding.h"

#include "common/core/check.h"

namespace atena::model {

template <typename T>
Embedding<T>::Embedding(ParamSet<T>* params, const std::string& name, int vocab_size, int dim,
                        int max_positions)
    : tokens_(params->Add(name + ".word_embeddings.weight", vocab_size, dim, Init::kNormal, 0.02)),
      positions_(max_positions > 0 ? params->Add(name + ".position_embeddings.weight", max_positions, dim,
                                                 Init::kNormal, 0.02)
                                   : nullptr) {}

template <typename T>
const Mat<T>& Embedding<T>::Forward(std::span<const int> ids, Cache* cache) const {
  const Eigen::Index len = static_cast<Eigen::Index>(ids.size());
  ATENA_CHECK(positions_ == nullptr || len <= positions_->value.rows());
  cache->ids.assign(ids.begin(), ids.end());
  cache->out.resize(len, dim());
  for (Eigen::Index i = 0; i < len; ++i) {
    ATENA_CHECK(ids[i] >= 0 && ids[i] < vocab_size());
    if (positions_ != nullptr) {
      cache->out.row(i) = tokens_->value.row(ids[i]) + positions_->value.row(i);
    } else {
      cache->out.row(i) = tokens_->value.row(ids[i]);
    }
  }
  return cache->out;
}

template <typename T>
void Embedding<T>::Backward(const Cache& cache, const MatRef<T>& dout) {
  const Eigen::Index len = static_cast<Eigen::Index>(cache.ids.size());
  ATENA_CHECK(dout.rows() == len && dout.cols() == dim());
  for (Eigen::Index i = 0; i < len; ++i) tokens_->grad.row(cache.ids[i]) += dout.row(i);
  if (positions_ != nullptr) positions_->grad.topRows(len) += dout;
}

template class Embedding<float>;
template class Embedding<double>;

}  // namespace atena::model
