#include "common/model/layers/attention.h"

#include <cmath>
#include <limits>

#include "common/core/check.h"

namespace atena::model {

template <typename T>
MultiHeadAttention<T>::MultiHeadAttention(ParamSet<T>* params, const std::string& name, int dim,
                                          int num_heads)
    : in_weight_(params->Add(name + ".in_proj_weight", 3 * dim, dim, Init::kXavierUniform)),
      in_bias_(params->Add(name + ".in_proj_bias", 1, 3 * dim, Init::kZeros)),
      out_proj_(params, name + ".out_proj", dim, dim),
      dim_(dim),
      num_heads_(num_heads) {
  ATENA_CHECK(num_heads > 0 && dim % num_heads == 0);
}

template <typename T>
void MultiHeadAttention<T>::Encode(const MatRef<T>& kv, const Mask& key_mask, Memory* memory) const {
  ATENA_CHECK(kv.cols() == dim_);
  ATENA_CHECK(key_mask.size() == 0 || key_mask.size() == kv.rows());
  const Eigen::Index n = kv.rows();
  memory->input = kv;
  memory->kv.resize(n, 2 * dim_);
  memory->kv.noalias() = memory->input * in_weight_->value.bottomRows(2 * dim_).transpose();
  memory->kv.rowwise() += in_bias_->value.rightCols(2 * dim_).row(0);
  memory->key_bias.setZero(n);
  memory->num_valid = static_cast<int>(n);
  if (key_mask.size() != 0) {
    memory->num_valid = static_cast<int>(key_mask.count());
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!key_mask(j)) memory->key_bias(j) = -std::numeric_limits<T>::infinity();
    }
  }
}

template <typename T>
const Mat<T>& MultiHeadAttention<T>::Attend(const MatRef<T>& query, const Memory& memory,
                                            AttendCache* cache) const {
  ATENA_CHECK(query.cols() == dim_);
  const Eigen::Index m = query.rows();
  const Eigen::Index n = memory.kv.rows();
  const int dh = dim_ / num_heads_;
  const T scale = T(1) / std::sqrt(static_cast<T>(dh));
  cache->query = query;
  cache->q.resize(m, dim_);
  cache->q.noalias() = cache->query * in_weight_->value.topRows(dim_).transpose();
  cache->q.rowwise() += in_bias_->value.leftCols(dim_).row(0);

  Mat<T>& probs = cache->probs;
  probs.resize(num_heads_ * m, n);
  cache->context.resize(m, dim_);
  if (memory.num_valid == 0 || n == 0) {
    probs.setZero();
    cache->context.setZero();
  } else {
    for (int h = 0; h < num_heads_; ++h) {
      probs.middleRows(h * m, m).noalias() =
          cache->q.middleCols(h * dh, dh) * memory.kv.middleCols(h * dh, dh).transpose();
    }
    if (memory.num_valid < n) probs.rowwise() += memory.key_bias;
    // The 1/sqrt(dh) scale is folded into the exponent: as a factor of the product above it would
    // make Eigen's m = 1 GEMV copy the scaled operand into a heap temporary on every call.
    for (Eigen::Index r = 0; r < probs.rows(); ++r) {
      auto row = probs.row(r).array();
      row = ((row - row.maxCoeff()) * scale).exp();
      row *= T(1) / row.sum();
    }
    for (int h = 0; h < num_heads_; ++h) {
      cache->context.middleCols(h * dh, dh).noalias() =
          probs.middleRows(h * m, m) * memory.kv.middleCols(dim_ + h * dh, dh);
    }
  }
  out_proj_.Apply(cache->context, &cache->out);
  return cache->out;
}

template <typename T>
void MultiHeadAttention<T>::BackwardAttend(const AttendCache& cache, const Memory& memory,
                                           const MatRef<T>& dout, Mat<T>* dquery, MemoryGrad* dmemory) {
  const Eigen::Index m = cache.query.rows();
  const Eigen::Index n = memory.kv.rows();
  ATENA_CHECK(dout.rows() == m && dout.cols() == dim_);
  ATENA_CHECK(dmemory->dkv.rows() == n && dmemory->dkv.cols() == 2 * dim_);
  const int dh = dim_ / num_heads_;
  const T scale = T(1) / std::sqrt(static_cast<T>(dh));

  out_proj_.BackwardWithInput(cache.context, dout, &cache.dcontext);
  Mat<T>& dq = cache.dq;
  dq.setZero(m, dim_);
  if (memory.num_valid > 0 && n > 0) {
    Mat<T>& ds = cache.dscores;
    ds.resize(num_heads_ * m, n);
    for (int h = 0; h < num_heads_; ++h) {
      const auto dctx_h = cache.dcontext.middleCols(h * dh, dh);
      ds.middleRows(h * m, m).noalias() = dctx_h * memory.kv.middleCols(dim_ + h * dh, dh).transpose();
      dmemory->dkv.middleCols(dim_ + h * dh, dh).noalias() +=
          cache.probs.middleRows(h * m, m).transpose() * dctx_h;
    }
    // Softmax backward, row-wise: dS = P ⊙ (dP − ⟨P, dP⟩); masked keys have P = 0 and get nothing.
    for (Eigen::Index r = 0; r < ds.rows(); ++r) {
      const auto p = cache.probs.row(r).array();
      auto d = ds.row(r).array();
      const T dot = (p * d).sum();
      d = scale * p * (d - dot);
    }
    for (int h = 0; h < num_heads_; ++h) {
      const auto ds_h = ds.middleRows(h * m, m);
      dq.middleCols(h * dh, dh).noalias() = ds_h * memory.kv.middleCols(h * dh, dh);
      dmemory->dkv.middleCols(h * dh, dh).noalias() += ds_h.transpose() * cache.q.middleCols(h * dh, dh);
    }
  }
  in_weight_->grad.topRows(dim_).noalias() += dq.transpose() * cache.query;
  in_bias_->grad.leftCols(dim_) += dq.colwise().sum();
  if (dquery != nullptr) {
    dquery->resize(m, dim_);
    dquery->noalias() = dq * in_weight_->value.topRows(dim_);
  }
}

template <typename T>
void MultiHeadAttention<T>::BackwardEncode(const Memory& memory, const MemoryGrad& dmemory, Mat<T>* dkv) {
  ATENA_CHECK(dmemory.dkv.rows() == memory.kv.rows() && dmemory.dkv.cols() == 2 * dim_);
  in_weight_->grad.bottomRows(2 * dim_).noalias() += dmemory.dkv.transpose() * memory.input;
  in_bias_->grad.rightCols(2 * dim_) += dmemory.dkv.colwise().sum();
  if (dkv != nullptr) {
    dkv->resize(memory.input.rows(), dim_);
    dkv->noalias() = dmemory.dkv * in_weight_->value.bottomRows(2 * dim_);
  }
}

template <typename T>
const Mat<T>& MultiHeadAttention<T>::Forward(const MatRef<T>& query, const MatRef<T>& kv,
                                             const Mask& key_mask, Cache* cache) const {
  Encode(kv, key_mask, &cache->memory);
  return Attend(query, cache->memory, &cache->attend);
}

template <typename T>
void MultiHeadAttention<T>::Backward(const Cache& cache, const MatRef<T>& dout, Mat<T>* dquery, Mat<T>* dkv) {
  cache.memory_grad.Reset(cache.memory);
  BackwardAttend(cache.attend, cache.memory, dout, dquery, &cache.memory_grad);
  BackwardEncode(cache.memory, cache.memory_grad, dkv);
}

template class MultiHeadAttention<float>;
template class MultiHeadAttention<double>;

}  // namespace atena::model
